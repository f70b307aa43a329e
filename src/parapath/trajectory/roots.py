"""Sign changes of sampled values, located between the samples (for the drive quadrature,
:mod:`.quadrature`).

:func:`sign_changes` finds where values sampled on a uniform grid change sign: between two
samples of clear, opposite signs, and twice inside an interval whose samples have one sign
where their interpolant dips through 0. Each change is located by regula falsi on the
degree-k Lagrange interpolant of the k + 1 nearest samples (:func:`lagrange_basis`) and, when
the function between the samples is given (``at``), refined on it by safeguarded secant
steps (:func:`_refine`): all changes of all designs at once, one call of ``at`` a step.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import numpy as np

__all__ = ["lagrange_basis", "located_changes", "sign_changes"]

#: Regula falsi steps locating a switch or kink in its grid interval on the interpolant of
#: the samples, then on the kink value itself (from that root: :func:`_refine`).
_FALSI_STEPS = 12
_REFINE_STEPS = 10
#: ... until a step is below this (grid steps): the rule's value depends on a kink's
#: position to second order, its derivative to first (module docstring).
_REFINED = 1e-10
#: Samples below this fraction of the largest magnitude (of the array, per design) have no
#: sign: rounding (a joint at rest), not a switch.
_ROUNDING = 1e-9


def lagrange_basis(u: np.ndarray, k: int) -> np.ndarray:
    """The Lagrange basis of the nodes 0 .. k at the points u (...,): (..., k + 1), so that
    ``lagrange_basis(u, k) @ samples`` is the degree-k interpolant of the samples at u
    (exactly 0 and 1 at the nodes)."""
    u = np.asarray(u, dtype=float)
    out = np.empty((k + 1, *u.shape))
    out[0] = 1.0
    for j in range(1, k + 1):  # prod over m < j of (u - m)
        out[j] = out[j - 1] * (u - (j - 1))
    after = np.ones_like(u)
    for j in range(k - 1, -1, -1):  # times prod over m > j of (u - m)
        after = after * (u - (j + 1))
        out[j] *= after
    out = np.moveaxis(out, 0, -1)
    return out * _inverse_denominators(k)  # prod over m != j of (u - m) / (j - m)


@lru_cache(maxsize=8)
def _inverse_denominators(k: int) -> np.ndarray:
    """1 / prod over m != j of (j - m), j = 0 .. k: (k + 1,)."""
    j = np.arange(k + 1.0)
    return np.array([1.0 / np.prod(np.delete(j[i] - j, i)) for i in range(k + 1)])


def _horner(poly: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Polynomials (C, k + 1) (coefficients of t^0 .. t^k) at the points t (C,)."""
    out = poly[:, -1]
    for p in range(poly.shape[1] - 2, -1, -1):
        out = out * t + poly[:, p]
    return out


@lru_cache(maxsize=8)
def _lagrange_coefficients(k: int) -> np.ndarray:
    """Monomial coefficients (k + 1 powers, k + 1 basis polynomials) of the Lagrange basis
    of the nodes 0 .. k in the variable u - k / 2 (for the root search: one Horner pass per
    step)."""
    nodes = np.arange(k + 1.0) - 0.5 * k
    coef = np.empty((k + 1, k + 1))
    for j in range(k + 1):
        others = np.delete(nodes, j)
        coef[:, j] = np.polynomial.polynomial.polyfromroots(others) / np.prod(nodes[j] - others)
    coef.setflags(write=False)
    return coef


def sign_changes(
    values: np.ndarray | tuple[np.ndarray, ...],
    k: int,
    rounding: float = _ROUNDING,
    at: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Where sampled values change sign: between two samples of clear, opposite signs, and
    twice inside an interval whose samples have one sign where the interpolant dips through
    0 between them (:func:`_pair_candidates`; split at its extremum).

    Parameters
    ----------
    values : ndarray (S, P, N), or a tuple of them (S_j, P, N)
        Sampled values (each array its own unit); their rows are numbered through the tuple.
    k : int
        Degree of the interpolant of the k + 1 nearest samples, on which each change is
        located by regula falsi (Illinois).
    rounding : float
        Samples within ``rounding`` times the largest |value| of the design (in their array)
        count as 0, so a joint at rest has no sign change, nor has a value that only touches
        0 at a sample.
    at : callable, optional
        ``at(row, design, position)`` (C,) each: the function itself between the samples
        (:func:`kink_locator`). The root of the interpolant is then refined by
        :func:`_refine` on it (one call a step, for every change at once).

    Returns
    -------
    design, position : ndarray (C,)
        The design of each change and its position in grid steps.
    """
    _, design, c = located_changes(values, k, rounding, at)
    return design, c


def located_changes(
    values: np.ndarray | tuple[np.ndarray, ...],
    k: int,
    rounding: float = _ROUNDING,
    at: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`sign_changes`, with the row (C,) of each change first (rows numbered through
    the tuple)."""
    arrays = values if isinstance(values, tuple) else (values,)
    n_t = arrays[0].shape[-1] if arrays else 0
    if n_t < 4 or k < 1 or not arrays:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int), np.zeros(0)
    found, pairs = [], []
    for a in arrays:
        # Values within rounding of 0 count as 0 (no sign): a change needs two clear signs,
        # so that last-bit differences (numpy and compiled kernels) do not move a window.
        clear = np.abs(a) > rounding * np.abs(a).max(axis=(0, 2))[None, :, None]
        pos, neg = clear & (a > 0.0), clear & (a < 0.0)
        found.append((pos[..., :-1] & neg[..., 1:]) | (neg[..., :-1] & pos[..., 1:]))
        pairs.append(_pair_candidates(a, pos, neg))
    stacked = np.concatenate(arrays, axis=0) if len(arrays) > 1 else arrays[0]
    row, design, i = np.nonzero(np.concatenate(found, axis=0))
    flat = stacked.reshape(-1)  # the samples of (row, design) from (row P + design) N
    coef = _lagrange_coefficients(k)
    a, b = i.astype(float), i + 1.0
    # Two changes inside one interval (a dip of the interpolant through 0 between two samples
    # of one sign): split at the interpolant's extremum, found as the root of its derivative.
    p_row, p_design, p_i = np.nonzero(np.concatenate(pairs, axis=0))
    p_start = np.clip(p_i - k // 2, 0, n_t - 1 - k)
    p_base = (p_row * stacked.shape[1] + p_design) * n_t
    poly = np.einsum("pj,cj->cp", coef, flat[(p_base + p_start)[:, None] + np.arange(k + 1)])
    slope = poly[:, 1:] * np.arange(1.0, k + 1)  # the derivative, in u - k / 2
    u0, u1 = p_i - p_start - 0.5 * k, p_i - p_start - 0.5 * k + 1.0
    s0, s1 = _horner(slope, u0), _horner(slope, u1)
    turn = (s0 > 0.0) != (s1 > 0.0)
    ext = _falsi(slope, u0, u1, s0, s1) + p_start + 0.5 * k
    dips = turn & ((_horner(poly, ext - p_start - 0.5 * k) > 0.0) != (flat[p_base + p_i] > 0.0))
    row = np.concatenate([row, p_row[dips], p_row[dips]])
    design = np.concatenate([design, p_design[dips], p_design[dips]])
    lo = np.concatenate([a, p_i[dips].astype(float), ext[dips]])
    hi = np.concatenate([b, ext[dips], p_i[dips] + 1.0])
    i = np.floor(lo).astype(int)
    start = np.clip(i - k // 2, 0, n_t - 1 - k)
    base = (row * stacked.shape[1] + design) * n_t
    poly = np.einsum("pj,cj->cp", coef, flat[(base + start)[:, None] + np.arange(k + 1)])
    shift = start + 0.5 * k
    c = _falsi(poly, lo - shift, hi - shift, _horner(poly, lo - shift), _horner(poly, hi - shift))
    c = c + shift
    if at is not None and c.size:
        # The function at the bracket ends: the samples (the interpolated states are the
        # samples' there), and at the extremum splitting a pair.
        n_single = i.size - 2 * int(dips.sum())
        f_ext = at(p_row[dips], p_design[dips], ext[dips])
        at_i = flat[base[:n_single] + i[:n_single]]
        pair_i = p_base[dips] + p_i[dips]
        f_lo = np.concatenate([at_i, flat[pair_i], f_ext])
        f_hi = np.concatenate([flat[base[:n_single] + i[:n_single] + 1], f_ext, flat[pair_i + 1]])
        c, held = _refine(lambda sel, s: at(row[sel], design[sel], s), c, lo, hi, f_lo, f_hi)
        row, design, c = row[held], design[held], c[held]
    return row, design, c


def _pair_candidates(values: np.ndarray, pos: np.ndarray, neg: np.ndarray) -> np.ndarray:
    """The intervals (S, P, N - 1) that may hold two sign changes of sampled values (S, P, N):
    both samples of one clear sign, |value| falling towards the interval from both sides,
    and the smaller sample within the samples' curvature (second difference) of 0."""
    out = np.zeros((*values.shape[:-1], values.shape[-1] - 1), dtype=bool)
    if values.shape[-1] < 4:
        return out
    v, m = values, np.abs(values)
    same = (pos[..., 1:-2] & pos[..., 2:-1]) | (neg[..., 1:-2] & neg[..., 2:-1])
    falling = (m[..., 1:-2] < m[..., :-3]) & (m[..., 2:-1] < m[..., 3:])
    curve = np.abs(v[..., :-3] - v[..., 1:-2] - v[..., 2:-1] + v[..., 3:])
    out[..., 1:-1] = same & falling & (np.minimum(m[..., 1:-2], m[..., 2:-1]) < curve)
    return out


def _falsi(
    poly: np.ndarray, a: np.ndarray, b: np.ndarray, fa: np.ndarray, fb: np.ndarray
) -> np.ndarray:
    """Roots (C,) of polynomials poly (C, p) (coefficients of t^0 ..) bracketed by [a, b]
    with values fa, fb of opposite signs: regula falsi, Illinois variant (bracketing,
    superlinear: converged in 5 to 8 steps); where fa, fb have one sign, a or b."""
    last = np.zeros(a.size, dtype=np.int8)  # which end moved last: -1 a, +1 b
    for _ in range(_FALSI_STEPS):
        with np.errstate(divide="ignore", invalid="ignore"):  # fa == fb: converged
            c = np.clip((a * fb - b * fa) / (fb - fa), a, b)
        c = np.where(np.isfinite(c), c, a)
        fc = _horner(poly, c)
        move_a = (fc > 0.0) == (fa > 0.0)
        fb = np.where(move_a & (last == -1), 0.5 * fb, fb)
        fa = np.where(~move_a & (last == 1), 0.5 * fa, fa)
        a, fa = np.where(move_a, c, a), np.where(move_a, fc, fa)
        b, fb = np.where(move_a, b, c), np.where(move_a, fb, fc)
        last = np.where(move_a, -1, 1).astype(np.int8)
    return np.where(np.abs(fa) < np.abs(fb), a, b)


def _refine(
    func: Callable[[np.ndarray, np.ndarray], np.ndarray],
    c: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    f_lo: np.ndarray,
    f_hi: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Roots (C,) of a function in the brackets [lo, hi] (C,) (values f_lo, f_hi there), from
    the first guesses c (the roots of the samples' interpolant: close when the function is
    smooth on the grid, not next to a sharp switch): secant steps from c and c + 1e-7,
    safeguarded by the bracket (regula falsi where a step would leave it). ``func(sel, s)``
    is the function of the roots ``sel`` (indices) at s; each step evaluates only the roots
    not yet converged to rounding. Returns the roots and whether the bracket held one (the
    ends' signs differ)."""
    a, b, fa, fb = lo.copy(), hi.copy(), f_lo.copy(), f_hi.copy()
    valid = (fa > 0.0) != (fb > 0.0)
    sel = np.flatnonzero(valid)
    x0 = np.clip(c, a, b)
    x1 = np.where(x0 + 1e-7 <= b, x0 + 1e-7, x0 - 1e-7)
    f0 = np.zeros(c.size)
    f0[sel] = func(sel, x0[sel])
    x = x1.copy()
    f = np.zeros(c.size)
    for _ in range(_REFINE_STEPS + 1):
        if not sel.size:
            break
        f[sel] = func(sel, x[sel])
        left = (f[sel] > 0.0) == (fa[sel] > 0.0)  # the root is right of x: a moves
        a[sel], fa[sel] = np.where(left, x[sel], a[sel]), np.where(left, f[sel], fa[sel])
        b[sel], fb[sel] = np.where(left, b[sel], x[sel]), np.where(left, fb[sel], f[sel])
        with np.errstate(divide="ignore", invalid="ignore"):
            sec = x[sel] - f[sel] * (x[sel] - x0[sel]) / (f[sel] - f0[sel])
            falsi = (a[sel] * fb[sel] - b[sel] * fa[sel]) / (fb[sel] - fa[sel])
        inside = np.isfinite(sec) & (sec > a[sel]) & (sec < b[sel])
        new = np.where(inside, sec, np.where(np.isfinite(falsi), falsi, 0.5 * (a[sel] + b[sel])))
        x0[sel], f0[sel] = x[sel], f[sel]
        moving = np.abs(new - x[sel]) > _REFINED  # not yet converged
        x[sel] = new
        sel = sel[moving]
    root = np.where(np.abs(fa) < np.abs(fb), a, b)
    return np.where(np.abs(f) < np.minimum(np.abs(fa), np.abs(fb)), x, root), valid
