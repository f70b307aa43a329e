"""The time integral of drive quantities: Simpson, with the drive model's switches resolved.

The drive model (:mod:`parapath.actuators`) regularises sgn(omega) over the motor speed
omega_s (1 rpm): the gearbox's power-flow direction and the Coulomb friction switch within
t_s = omega_s / (r |q_ddot|) of every instant where a joint's speed q_dot changes sign. A move
starts and ends at rest with q_ddot != 0, so every drive switches at both rest ends, and a
drive that reverses mid-move switches there too. t_s is 0.05 to 3 ms on the shipped robots,
below the 1 kHz dense grid and far below the optimiser's; composite Simpson sees each switch
as a jump and misses its integral (mostly copper loss) by O(h): 5e-4 relative on the dense
grid and 8e-3 on the optimiser's (CaPaMan, docs/actuators.md, "Quadrature"). The model also
has *kinks* (a jump of the slope: max(p, 0) of the regeneration modes, the gearbox factor
where the effort changes sign), which Simpson misses by O(h^2): 1e-5 on the Delta's dense
grid.

The joint states (effort, speed, acceleration) are smooth there; only the drive model is
sharp. So :func:`drive_integral` integrates by composite Simpson and corrects it over
*windows* of whole Simpson panels (:func:`drive_windows`): the first and last zone of
:data:`ZONE_INTERVALS` grid intervals (or :data:`ZONE_FRACTION` of the move, whichever is
more) at the rest ends, as far on each side of every panel where a joint's q_dot changes sign,
and the panel of every kink; windows that touch are merged. A window's sub-grid has its grid
points as edges, the edges :data:`SWITCH_OFFSETS` around every switch (graded geometrically
from both sides, down to 2^-24 of the grid step) and one edge at every kink, each located by
regula falsi on the interpolant of its grid samples; :data:`GAUSS_POINTS` Gauss-Legendre
points per sub-interval. The states at the nodes are interpolated from the nearest grid
samples (Lagrange, degree :data:`INTERPOLATION_DEGREE`): no extra dynamics. The correction is
that rule minus Simpson over the window (docs/actuators.md, "Quadrature").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
from scipy import sparse

from ..core.errors import ParapathInputError

__all__ = [
    "FINE_GAUSS_POINTS",
    "GAUSS_POINTS",
    "GEOMETRIC_LEVELS",
    "GRADING_MARGIN",
    "INTERPOLATION_DEGREE",
    "SWITCH_OFFSETS",
    "ZONE_FRACTION",
    "ZONE_INTERVALS",
    "DriveWindows",
    "KinkValues",
    "drive_integral",
    "drive_windows",
    "kink_locator",
    "lagrange_basis",
    "sign_changes",
    "simpson_weights",
]

#: ``kinks(tau, q_dot, q_ddot)``: the values whose sign changes are kinks of an integrand.
KinkValues = Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, ...]]

#: Fewest grid intervals at each end integrated on the graded sub-grid (even: whole Simpson
#: panels), and reached on each side of a mid-move switch. Beyond, Simpson integrates the
#: rest of the switch (1 - |sgn| ~ (t_s / t)^2 / 2 away from it).
ZONE_INTERVALS = 16
#: ... and at least this fraction of the move: on fine grids the zone keeps its length in
#: time, so that what Simpson integrates beyond it, and its error, is the same function on
#: a grid and on one twice as fine (the dense check's error estimate holds).
ZONE_FRACTION = 1.0 / 32.0
#: Degree of the interpolation of the states at the sub-grid's nodes (the k + 1 nearest
#: samples).
INTERPOLATION_DEGREE = 8
#: Halvings of the grid step towards a switch (down to 2^-24 of the grid step).
GEOMETRIC_LEVELS = 24
#: With the drives' switch speeds known (``switch_speed``), the grading around a switch
#: stops at its switch time t_s / GRADING_MARGIN (the regularised sign is smooth below that
#: scale: its poles are at +-i t_s).
GRADING_MARGIN = 64.0
#: Gauss-Legendre points per sub-interval ...
GAUSS_POINTS = 3
#: ... and per sub-interval shorter than half a grid step (the geometric grading at a
#: switch, where the regularised sign varies within t_s: with 3 points its error is of the
#: order 1e-8 and does not fall with h, the grading being self-similar) or ending at a kink
#: (the kink's edge moves with the design, and the rule's dependence on it is the Gauss error
#: of these two sub-intervals, which the exact derivatives leave out; module docstring).
FINE_GAUSS_POINTS = 4
_SIDE = np.concatenate([2.0 ** -np.arange(GEOMETRIC_LEVELS, 0, -1), [1.0, 1.5, 2.0]])
#: Sub-grid edges around a switch at c, in grid steps from c: 0, +-2^-l (l = 1 ..
#: GEOMETRIC_LEVELS), +-1, +-1.5, +-2 (the window's grid points are edges as well).
SWITCH_OFFSETS = np.concatenate([-_SIDE[::-1], [0.0], _SIDE])
SWITCH_OFFSETS.setflags(write=False)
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


def _degree(n_samples: int) -> int:
    """The interpolation degree on a grid of n_samples: INTERPOLATION_DEGREE, or fewer."""
    return min(INTERPOLATION_DEGREE, n_samples - 1)


def _zone_size(n_samples: int) -> int:
    """Intervals per end zone on a grid of n_samples: ZONE_INTERVALS or ZONE_FRACTION of the
    grid, whichever is more, or fewer (even) on a grid too short for two zones."""
    k = max(ZONE_INTERVALS, int(ZONE_FRACTION * (n_samples - 1)))
    k = min(k, (n_samples - 1) // 2)
    return k - (k % 2)


@lru_cache(maxsize=32)
def simpson_weights(n_samples: int) -> np.ndarray:
    """Composite Simpson weights for n (odd) uniform samples with unit spacing, (n,).

    (1, 4, 2, 4, ..., 2, 4, 1) / 3; the same rule as ``scipy.integrate.simpson`` for odd n
    (checked in the tests), as a vector so that the quadrature is one matrix product.
    """
    if n_samples < 3 or n_samples % 2 == 0:
        raise ParapathInputError(f"n_samples = {n_samples} must be odd and >= 3 for Simpson")
    w = np.full(n_samples, 2.0)
    w[1::2] = 4.0
    w[0] = w[-1] = 1.0
    w /= 3.0
    w.setflags(write=False)
    return w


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
    _, design, c = _changes(values, k, rounding, at)
    return design, c


def _changes(
    values: np.ndarray | tuple[np.ndarray, ...],
    k: int,
    rounding: float = _ROUNDING,
    at: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`sign_changes`, with the row (C,) of each change first."""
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


@dataclass(frozen=True, eq=False)
class DriveWindows:
    """The graded windows of the drive quadrature of P sampled moves on one grid
    (:func:`drive_windows`), over every window of every design at once.

    Attributes
    ----------
    n_samples : int
        The grid (N odd).
    n_designs : int
        P.
    design, sample : ndarray (Q,) of int
        Design and grid index of the samples the windows use (their own and those their
        nodes are interpolated from): the states :meth:`correction` takes.
    simpson : ndarray (Q,)
        Composite Simpson weights of those samples within their windows (unit spacing;
        0 outside).
    node_design : ndarray (K,) of int
        The design of every node of the graded sub-grids.
    node_weight : ndarray (K,)
        Its weight (unit spacing: the integral is h sum w f).
    node_samples : ndarray (K, k + 1) of int
        The window samples (indices into the Q) each node is interpolated from ...
    node_basis : ndarray (K, k + 1)
        ... and their Lagrange weights (degree k): the states at the nodes are linear in the
        samples' (:attr:`interpolation`).
    positions : ndarray (C, 2)
        The mid-move switches and kinks found: design and position (grid steps).
    """

    n_samples: int
    n_designs: int
    design: np.ndarray
    sample: np.ndarray
    simpson: np.ndarray
    node_design: np.ndarray
    node_weight: np.ndarray
    node_samples: np.ndarray
    node_basis: np.ndarray
    positions: np.ndarray

    @property
    def interpolation(self) -> sparse.csr_matrix:
        """The states at the nodes from those at the window samples, (K, Q)."""
        return self._interpolation

    @cached_property
    def _interpolation(self) -> sparse.csr_matrix:
        k1 = self.node_basis.shape[1]
        return sparse.csr_matrix(
            (
                self.node_basis.ravel(),
                self.node_samples.ravel(),
                np.arange(0, self.node_basis.size + 1, k1),
            ),
            shape=(self.node_weight.size, self.sample.size),
        )

    def gather(self, a: np.ndarray) -> np.ndarray:
        """The window samples (n, Q) of grid states a (n, P, N)."""
        return a[:, self.design, self.sample]

    def node_states(
        self, tau: np.ndarray, q_dot: np.ndarray, q_ddot: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The states (n, K) at the nodes from those (n, Q) at the window samples."""
        n = tau.shape[0]
        stacked = np.concatenate([tau, q_dot, q_ddot], axis=0)  # (3 n, Q)
        at_nodes = np.asarray(self._interpolation @ stacked.T).T  # (3 n, K)
        return at_nodes[:n], at_nodes[n : 2 * n], at_nodes[2 * n :]

    def correction(
        self,
        integrand: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
        tau: np.ndarray,
        q_dot: np.ndarray,
        q_ddot: np.ndarray,
        duration: np.ndarray,
    ) -> np.ndarray:
        """What the graded windows add to composite Simpson, (..., P).

        Parameters
        ----------
        integrand : callable
            As in :func:`drive_integral` (pointwise in the samples).
        tau, q_dot, q_ddot : ndarray (n, Q)
            The joint states at the window samples (:meth:`gather`).
        duration : ndarray (P,), s

        Returns
        -------
        ndarray (..., P)
            h (graded rule - Simpson) summed over each design's windows, in the integrand's
            unit times s.
        """
        h = np.asarray(duration, dtype=float) / (self.n_samples - 1)
        f_samples = integrand(tau[:, None], q_dot[:, None], q_ddot[:, None])[..., 0, :]
        nodes = self.node_states(tau, q_dot, q_ddot)
        f_nodes = integrand(*(a[:, None] for a in nodes))[..., 0, :]
        graded = _sum_by(self.node_design, f_nodes * self.node_weight, self.n_designs)
        simpson = _sum_by(self.design, f_samples * self.simpson, self.n_designs)
        return (graded - simpson) * h

    def correction_partials(
        self,
        partials: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
        tau: np.ndarray,
        q_dot: np.ndarray,
        q_ddot: np.ndarray,
    ) -> np.ndarray:
        """The derivative of :meth:`correction` / h with respect to the window samples'
        states (the windows held fixed: moving a switch's edges changes the rule's error
        only).

        The nodes' states are linear in the samples' (``interpolation``), so the derivative
        with respect to sample q is sum_m w_m f'(z_m) L_mq - s_q f'(q).

        Parameters
        ----------
        partials : callable
            ``partials(tau, q_dot, q_ddot)`` of joint-first arrays (n, P, M) returns the
            integrand's partial derivatives (3, n, P, M) with respect to each joint's tau,
            q_dot and q_ddot (pointwise in the samples).
        tau, q_dot, q_ddot : ndarray (n, Q)
            The states at the window samples (:meth:`gather`).

        Returns
        -------
        ndarray (3, n, Q)
            Multiply by h = T / (N - 1) of the sample's design for the derivative of the
            correction itself.
        """
        at_samples = partials(tau[:, None], q_dot[:, None], q_ddot[:, None])[:, :, 0]
        nodes = self.node_states(tau, q_dot, q_ddot)
        at_nodes = partials(*(a[:, None] for a in nodes))[:, :, 0]  # (3, n, K)
        weighted = (at_nodes * self.node_weight).reshape(-1, self.node_weight.size)
        graded = np.asarray(self.interpolation.T @ weighted.T).T.reshape(at_samples.shape)
        return graded - at_samples * self.simpson


def _sum_by(ids: np.ndarray, values: np.ndarray, n: int) -> np.ndarray:
    """Sums of values (..., K) over the groups ids (K,) in [0, n): (..., n)."""
    lead = values.shape[:-1]
    flat = values.reshape(int(np.prod(lead, dtype=int)), ids.size)
    out = [np.bincount(ids, weights=row, minlength=n) for row in flat]  # the leading terms
    return np.array(out).reshape(*lead, n)


def _grading_floor(
    q_dot: np.ndarray,
    switch_speed: np.ndarray | None,
    row: np.ndarray,
    design: np.ndarray,
    position: np.ndarray,
) -> np.ndarray:
    """The smallest offset (grid steps) of the grading around each switch of
    :func:`drive_windows`, in its order (both rest ends of every design, then the sign
    changes of q_dot (n, P, N): rows, designs, positions (C,)), as a column (2 P + C, 1): t_s /
    GRADING_MARGIN, with t_s = switch_speed / |slope| and the slope of q_dot per grid step
    from its samples; the sharpest joint at a rest end. 0 (every level) without
    switch_speed."""
    n, n_pop, n_t = q_dot.shape
    if switch_speed is None or n_t < 2:
        return np.zeros((2 * n_pop + row.size, 1))
    speed = np.asarray(switch_speed, dtype=float).reshape(n, 1)

    def t_s(v: np.ndarray, slope: np.ndarray) -> np.ndarray:  # inf where q_dot is flat
        out = np.divide(v, slope, out=np.full(slope.shape, np.inf), where=slope > 0.0)
        return np.where(v == 0.0, 0.0, out)

    start = t_s(speed, np.abs(q_dot[..., 1] - q_dot[..., 0])).min(axis=0)  # (P,)
    end = t_s(speed, np.abs(q_dot[..., -1] - q_dot[..., -2])).min(axis=0)
    i = np.clip(position.astype(int), 0, n_t - 2)
    mid = t_s(speed[row, 0], np.abs(q_dot[row, design, i + 1] - q_dot[row, design, i]))
    return np.concatenate([start, end, mid])[:, None] / GRADING_MARGIN


def _gauss_nodes(
    a: np.ndarray, b: np.ndarray, win: np.ndarray, points: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes, weights and windows (S points,) of sub-intervals [a, b] (S,)
    of the windows win (S,)."""
    x, wx = np.polynomial.legendre.leggauss(points)
    half = 0.5 * (b - a)[:, None]
    z = (0.5 * (a + b)[:, None] + half * x).ravel()
    return z, (half * wx).ravel(), np.repeat(win, points)


def _runs(flag: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The runs of True panels of flag (P, n_panels): design, first and last + 1 panel, in
    design order."""
    step = np.diff(np.pad(flag, ((0, 0), (1, 1))).astype(np.int8), axis=1)
    design, first = np.nonzero(step == 1)
    return design, first, np.nonzero(step == -1)[1]


def drive_windows(
    q_dot: np.ndarray,
    kinks: tuple[np.ndarray, ...] = (),
    at: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None,
    switch_speed: np.ndarray | None = None,
) -> DriveWindows:
    """The graded windows of :func:`drive_integral` for sampled moves.

    Parameters
    ----------
    q_dot : ndarray (n, P, N)
        Joint speeds on the grid: the drive model's switches are at its sign changes (and
        at the rest ends).
    kinks : tuple of ndarray (S, P, N)
        Sampled values whose sign changes are kinks of the integrand
        (:meth:`parapath.actuators.ActuatorSet.kink_values`).
    at : callable, optional
        ``at(row, design, position)``: the kink values between the samples (rows numbered
        through ``kinks``; :func:`kink_locator`), so that each kink is located where the
        integrand has it.
    switch_speed : ndarray (n,), optional
        The joint speed (SI) over which each drive's switch crosses over (omega_s / r): the
        grading around a switch stops at 1/:data:`GRADING_MARGIN` of its switch time
        t_s = switch_speed / |q_ddot| (in grid steps, from the samples' slope), instead of
        2^-GEOMETRIC_LEVELS of the grid step (its default: t_s unknown).

    Returns
    -------
    DriveWindows
        The end zones' panels, :data:`WINDOW_PANELS` panels on each side of every switch's
        panel, and the panel of every kink, merged into windows (module docstring).
    """
    _, n_pop, n_t = q_dot.shape
    zone, k = _zone_size(n_t), _degree(n_t)
    reach = max(1, zone // 2)  # panels on each side of a switch's panel
    sw_row, sw_design, sw_pos = _changes(q_dot, k)
    kn_design, kn_pos = sign_changes(tuple(kinks), k, at=at)
    n_pan = (n_t - 1) // 2
    flag = np.zeros((n_pop, n_pan), dtype=bool)
    if zone >= 2:
        flag[:, : zone // 2] = True
        flag[:, n_pan - zone // 2 :] = True
        for d in range(-reach, reach + 1):
            flag[sw_design, np.clip((sw_pos // 2).astype(int) + d, 0, n_pan - 1)] = True
        flag[kn_design, np.clip((kn_pos // 2).astype(int), 0, n_pan - 1)] = True
    w_design, first, last = _runs(flag)
    lo_w, hi_w = 2 * first, 2 * last  # grid indices of the window ends
    # The samples of each window, and those its nodes are interpolated from (k / 2 beyond).
    lo_s, hi_s = np.maximum(lo_w - k // 2, 0), np.minimum(hi_w + k // 2, n_t - 1)
    count = hi_s - lo_s + 1
    offset = np.concatenate([[0], np.cumsum(count)[:-1]]).astype(int)
    sample_win = np.repeat(np.arange(count.size), count)
    sample = lo_s[sample_win] + np.arange(sample_win.size) - offset[sample_win]
    local = sample - lo_w[sample_win]
    simpson = np.where(local % 2 == 1, 4.0, 2.0) / 3.0
    simpson[(local == 0) | (local == (hi_w - lo_w)[sample_win])] = 1.0 / 3.0
    simpson[(local < 0) | (sample > hi_w[sample_win])] = 0.0
    # Edges: the window's grid points, SWITCH_OFFSETS around every switch (the rest ends and
    # the sign changes of q_dot), the kinks; clipped to the window, sorted, Gauss points.
    designs = np.arange(n_pop) if zone >= 2 else np.zeros(0, dtype=int)
    at_design = np.concatenate([designs, designs, sw_design])
    at_pos = np.concatenate([0.0 * designs, 0.0 * designs + n_t - 1.0, sw_pos])
    key = w_design * (n_t + 1.0) + lo_w
    at_win = np.searchsorted(key, at_design * (n_t + 1.0) + at_pos, side="right") - 1
    kn_win = np.searchsorted(key, kn_design * (n_t + 1.0) + kn_pos, side="right") - 1
    inside = simpson > 0.0
    graded = np.abs(SWITCH_OFFSETS) >= _grading_floor(
        q_dot, switch_speed, sw_row, sw_design, sw_pos
    )
    graded |= SWITCH_OFFSETS == 0.0  # (switches, offsets): the edges kept
    edges = np.concatenate(
        [sample[inside].astype(float), (at_pos[:, None] + SWITCH_OFFSETS)[graded], kn_pos]
    )
    at_win = np.broadcast_to(at_win[:, None], graded.shape)[graded]
    edge_win = np.concatenate([sample_win[inside], at_win, kn_win])
    edges = np.clip(edges, lo_w[edge_win], hi_w[edge_win])
    is_kink = np.zeros(edges.size, dtype=bool)
    is_kink[edges.size - kn_pos.size :] = True
    order = np.lexsort((edges, edge_win))
    edges, edge_win, is_kink = edges[order], edge_win[order], is_kink[order]
    keep = (edge_win[:-1] == edge_win[1:]) & (edges[1:] > edges[:-1])
    at_kink = (is_kink[:-1] | is_kink[1:])[keep]
    a, b, sub_win = edges[:-1][keep], edges[1:][keep], edge_win[:-1][keep]
    # The graded sub-intervals near a switch and those that end at a kink by the
    # higher-order rule (module docstring).
    fine = at_kink | (b - a < 1.0)
    parts = [
        _gauss_nodes(a[sel], b[sel], sub_win[sel], points)
        for sel, points in ((~fine, GAUSS_POINTS), (fine, FINE_GAUSS_POINTS))
    ]
    z, node_weight, node_win = (np.concatenate(t) for t in zip(*parts, strict=True))
    # Each node from the k + 1 samples nearest to it (as sign_changes locates the switches).
    start = np.clip(np.floor(z).astype(int) - k // 2, 0, n_t - 1 - k)
    cols = (offset[node_win] + start - lo_s[node_win])[:, None] + np.arange(k + 1)
    return DriveWindows(
        n_samples=n_t,
        n_designs=n_pop,
        design=w_design[sample_win],
        sample=sample,
        simpson=simpson,
        node_design=w_design[node_win],
        node_weight=node_weight,
        node_samples=cols,
        node_basis=lagrange_basis(z - start, k),
        positions=np.stack(
            [np.concatenate([sw_design, kn_design]), np.concatenate([sw_pos, kn_pos])], axis=-1
        ),
    )


def drive_integral(
    integrand: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    tau: np.ndarray,
    q_dot: np.ndarray,
    q_ddot: np.ndarray,
    duration: np.ndarray,
    kinks: KinkValues | None = None,
    switch_speed: np.ndarray | None = None,
) -> np.ndarray:
    """Integral over [0, T] of a drive quantity of sampled rest-to-rest moves.

    Parameters
    ----------
    integrand : callable
        ``integrand(tau, q_dot, q_ddot)`` of joint-first arrays (n, P, M) returns
        (..., P, M), pointwise in the samples (e.g.
        :meth:`parapath.actuators.ActuatorSet.supply_power`, W).
    tau, q_dot, q_ddot : ndarray (n, P, N)
        Joint effort, speed and acceleration (SI) at N uniform samples over [0, T], N odd,
        at rest at both ends.
    duration : ndarray (P,), s
    kinks : callable, optional
        ``kinks(tau, q_dot, q_ddot)`` returns the values whose sign changes are kinks of the
        integrand, each (S, P, M) (:meth:`parapath.actuators.ActuatorSet.kink_values`),
        found on the grid (:func:`drive_windows`).
    switch_speed : ndarray (n,), optional
        The joint speeds of the integrand's switches (:func:`drive_windows`;
        :attr:`parapath.actuators.ActuatorSet.switch_speed`).

    Returns
    -------
    ndarray (..., P)
        Composite Simpson plus :meth:`DriveWindows.correction` of :func:`drive_windows`
        (the integrand's unit times s).
    """
    n_t = tau.shape[-1]
    h = np.asarray(duration, dtype=float) / (n_t - 1)
    simpson = (integrand(tau, q_dot, q_ddot) @ simpson_weights(n_t)) * h
    if kinks is None:
        win = drive_windows(q_dot, switch_speed=switch_speed)
    else:
        at = kink_locator(tau, q_dot, q_ddot, kinks)
        win = drive_windows(q_dot, kinks(tau, q_dot, q_ddot), at, switch_speed)
    ts, qds, qdds = (win.gather(a) for a in (tau, q_dot, q_ddot))
    return simpson + win.correction(integrand, ts, qds, qdds, duration)


def kink_locator(
    tau: np.ndarray, q_dot: np.ndarray, q_ddot: np.ndarray, kinks: KinkValues
) -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    """``at(row, design, position)`` for :func:`drive_windows`: row ``row`` of the kink values
    ``kinks(...)`` (their rows numbered through the tuple) of the states (n, P, N)
    interpolated at the positions (C,) as the nodes are (the k + 1 nearest samples), so that
    a kink's edge is where the integrand at the nodes has its kink. One call of ``kinks`` on
    every position at once."""
    n_t = tau.shape[-1]
    k = _degree(n_t)

    n = tau.shape[0]
    flat = np.concatenate([tau, q_dot, q_ddot], axis=0).reshape(3 * n, -1)  # (3 n, P N)

    def at(row: np.ndarray, design: np.ndarray, position: np.ndarray) -> np.ndarray:
        start = np.clip(np.floor(position).astype(int) - k // 2, 0, n_t - 1 - k)
        lag = lagrange_basis(position - start, k)  # (C, k + 1)
        cols = (design * n_t + start)[:, None] + np.arange(k + 1)
        states = np.einsum("scj,cj->sc", np.take(flat, cols, axis=1), lag, optimize=False)
        values = kinks(*(states[i * n : (i + 1) * n, None] for i in range(3)))  # (S_j, 1, C)
        return np.concatenate(values, axis=0)[row, 0, np.arange(position.size)]

    return at
