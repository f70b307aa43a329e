"""Compiled pieces of the exact derivatives (``parapath.problem.derivatives``).

Two robot-independent halves, both on arrays (this package never imports the problem):

* **the per-state partials** of a robot with a compiled kernel: :func:`stencil_partials`
  runs the robot's state loop (:attr:`.driver.Drivers.block`, single-threaded: a
  derivative call is one design, too small for the parallel driver's start-up) on the
  difference stencil of every sample, 1 + 5 n states, without building the stencil in
  memory, and returns the efforts, passive coordinates, singularity measure and
  assembly flag of the base states with their differences: central in q and q_dot,
  forward in q_ddot (the efforts are affine in it: exact for any step, one state fewer
  per joint). The stencil loop is a template copied per robot with its state loop bound as a
  global (like the drivers of :mod:`.driver`);
* **the chain through the banded basis and the T scaling**: :func:`band_gradient` (the
  weighted sum over samples into a gradient) and :func:`band_rows` (one CSR block of a
  sparse Jacobian, a row per sample), from the per-state partials dY/dz_{d,k} (R, 4, n)
  of each row::

      dY_r / dp[k, start_r + w] = sum_d dY_r/dz_{d,k} B_d[r, w] / T^d,
      dY_r / dT                 = -sum_{d,k} d dY_r/dz_{d,k} z_{d,k,r} / T.

The numpy forms in ``parapath.problem.derivatives`` stay the reference; the tests hold
these to them to 1e-12 (``tests/test_derivatives_compiled.py``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .driver import _copy_of
from .fused import BL, ROWS
from .numba_jit import jit, kernel_digest

if TYPE_CHECKING:
    from .driver import Drivers

__all__ = ["band_gradient", "band_rows", "stencil_partials"]

# The per-robot globals of the stencil template, bound by _stencil_of (placeholders here).
N_JOINTS = 0
N_PASSIVE = 0


def _block(c, w, nb):  # pragma: no cover - the robot's state loop, bound per robot
    raise NotImplementedError


def _fill(w, z, lo, nb, row, h):  # pragma: no cover - compiled
    """States lo .. lo + nb of z (4, n, L) into the work block, with h added to input
    row ``row`` (d n + k; -1: none)."""
    n = N_JOINTS
    for r in range(3 * n):
        d, k = r // n, r % n
        add = h if r == row else 0.0
        for i in range(nb):
            w[r * BL + i] = z[d, k, lo + i] + add


def _stencil(c, z, steps, tau, passive, ok, sing, dtau, dpassive, dsing):  # pragma: no cover
    """Base outputs and differences of every sample of z (4, n, L), central in q and
    q_dot, forward in q_ddot (1 + 5 n states per sample); see :func:`stencil_partials`
    for the shapes. 0 where a difference is not finite."""
    n = N_JOINTS
    n_p = N_PASSIVE
    r_ok = 5 * n + n_p
    n_all = z.shape[2]
    w = np.zeros(ROWS * BL)
    keep = np.empty((n + n_p + 1, BL))
    for lo in range(0, n_all, BL):
        nb = min(BL, n_all - lo)
        _fill(w, z, lo, nb, -1, 0.0)
        _block(c, w, nb)
        for i in range(nb):
            for j in range(n):
                tau[j, lo + i] = w[(4 * n + j) * BL + i]
            for j in range(n_p):
                passive[j, lo + i] = w[(5 * n + j) * BL + i]
            ok[lo + i] = w[r_ok * BL + i] != 0.0
            sing[lo + i] = w[(r_ok + 1) * BL + i]
        for d in range(3):
            for k in range(n):
                h = steps[d, k]
                _fill(w, z, lo, nb, d * n + k, h)
                _block(c, w, nb)
                if d == 2:  # affine in q_ddot: the forward difference is exact
                    for j in range(n):
                        for i in range(nb):
                            v = (w[(4 * n + j) * BL + i] - tau[j, lo + i]) / h
                            dtau[j, d, k, lo + i] = v if np.isfinite(v) else 0.0
                    continue
                for j in range(n):
                    for i in range(nb):
                        keep[j, i] = w[(4 * n + j) * BL + i]
                for j in range(n_p):
                    for i in range(nb):
                        keep[n + j, i] = w[(5 * n + j) * BL + i]
                for i in range(nb):
                    keep[n + n_p, i] = w[(r_ok + 1) * BL + i]
                _fill(w, z, lo, nb, d * n + k, -h)
                _block(c, w, nb)
                two_h = 2.0 * h
                for j in range(n):
                    for i in range(nb):
                        v = (keep[j, i] - w[(4 * n + j) * BL + i]) / two_h
                        dtau[j, d, k, lo + i] = v if np.isfinite(v) else 0.0
                if d == 0:
                    for j in range(n_p):
                        for i in range(nb):
                            v = (keep[n + j, i] - w[(5 * n + j) * BL + i]) / two_h
                            dpassive[j, k, lo + i] = v if np.isfinite(v) else 0.0
                    for i in range(nb):
                        v = (keep[n + n_p, i] - w[(r_ok + 1) * BL + i]) / two_h
                        dsing[0, k, lo + i] = v if np.isfinite(v) else 0.0


_STENCILS: dict[str, Any] = {}


def _stencil_of(drivers: Drivers) -> Any:
    """The stencil loop of a robot (jitted once per robot and kernel version)."""
    key = drivers.name
    fn = _STENCILS.get(key)
    if fn is None:
        ns = {
            **globals(),
            "N_JOINTS": drivers.n_joints,
            "N_PASSIVE": drivers.n_passive,
            "_block": drivers.block,
        }
        prefix = f"{drivers.name}_{kernel_digest()[:8]}"
        ns["_fill"] = _copy_of(_fill, ns, f"{prefix}._fill")
        fn = _copy_of(_stencil, ns, f"{prefix}._stencil")
        _STENCILS[key] = fn
    return fn


def stencil_partials(
    drivers: Drivers, consts: np.ndarray, z: np.ndarray, steps: np.ndarray
) -> dict[str, np.ndarray]:
    """The robot's per-state outputs and their differences (central in q and q_dot,
    forward in q_ddot), compiled.

    Parameters
    ----------
    drivers : Drivers
        The robot's drivers (``CompiledKernel.drivers``).
    consts : ndarray (K,)
        The robot's packed constants.
    z : ndarray (4, n, L)
        q, q_dot, q_ddot (q_dddot unused) of L states, SI.
    steps : ndarray (3, n)
        The step of each (derivative order d = q, q_dot, q_ddot; joint k).

    Returns
    -------
    dict
        ``tau`` (n, L), ``passive`` (n_p, L), ``ok`` (L,) bool, ``singularity`` (L,) of
        the base states; ``dtau`` (n, 3, n, L) d tau_j / d z_{d,k}; ``dpassive`` (n_p, n,
        L) and ``dsing`` (1, n, L) d / d q_k; each ``(Y(+h) - Y(-h)) / (2 h)`` (in
        q_ddot ``(Y(+h) - Y) / h``), 0 where not finite (the same arithmetic as the
        numpy stencil of ``parapath.problem.linearisation``).
    """
    n, n_p = drivers.n_joints, drivers.n_passive
    L = z.shape[2]
    out = {
        "tau": np.empty((n, L)),
        "passive": np.empty((n_p, L)),
        "ok": np.empty(L, dtype=np.bool_),
        "singularity": np.empty(L),
        "dtau": np.empty((n, 3, n, L)),
        "dpassive": np.empty((n_p, n, L)),
        "dsing": np.empty((1, n, L)),
    }
    _stencil_of(drivers)(
        np.ascontiguousarray(consts, dtype=float),
        np.ascontiguousarray(z, dtype=float),
        np.ascontiguousarray(steps, dtype=float),
        *out.values(),
    )
    return out


# ------------------------------------------------------------------ the chain


@jit()
def _band_rows(partials, values, start, z, T, var, t_col, factor, sample):  # pragma: no cover
    n_rows, n_d, n = partials.shape
    width = values.shape[2]
    scale = np.empty(n_d)
    for d in range(n_d):
        scale[d] = T ** (-float(d))
    indptr = np.zeros(n_rows + 1, dtype=np.int64)
    indices = np.empty(n_rows * (n * width + 1), dtype=np.int64)
    data = np.empty(n_rows * (n * width + 1))
    m = 0
    for r in range(n_rows):
        f = factor[r]
        s = sample[r]
        if f != 0.0:
            for k in range(n):
                for wi in range(width):
                    col = var[k, start[s] + wi]
                    if col < 0:
                        continue
                    v = 0.0
                    for d in range(n_d):
                        v += (partials[r, d, k] * f) * values[d, s, wi] * scale[d]
                    if v != 0.0:
                        indices[m] = col
                        data[m] = v
                        m += 1
            if t_col >= 0:
                v = 0.0
                for d in range(n_d):
                    for k in range(n):
                        v += (partials[r, d, k] * f) * z[d, k, s] * float(d)
                v = -v / T
                if v != 0.0:
                    indices[m] = t_col
                    data[m] = v
                    m += 1
        indptr[r + 1] = m
    return indptr, indices[:m].copy(), data[:m].copy()


def band_rows(
    partials: np.ndarray,
    values: np.ndarray,
    start: np.ndarray,
    z: np.ndarray | None,
    T: float,
    var: np.ndarray,
    t_col: int,
    factor: np.ndarray | None = None,
    sample: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One CSR block of a Jacobian: a row per sample, its non-zero entries only.

    Parameters
    ----------
    partials : ndarray (R, 4, n)
        dY_r / dz_{d,k} of each row (d = q .. q_dddot).
    values : ndarray (4, S, W)
        The banded basis at S samples (derivatives in u; ``BandedBasis.values``).
    start : ndarray (S,) int
        The first control point of each sample's span.
    z : ndarray (4, n, S) or None
        The states at the samples (for d/dT); None: Y does not depend on T.
    T : float, s
    var : ndarray (n, m) int
        The design-vector index of every control point, -1 where it is fixed.
    t_col : int
        The design-vector index of T.
    factor : ndarray (R,), optional
        A factor of each row's partials (0: the row is empty); default 1.
    sample : ndarray (R,) int, optional
        The sample of each row; default row r at sample r (S = R).

    Returns
    -------
    (indptr (R + 1,), indices, data): the block in CSR form, in each row the control
    points of joint 0 .. n - 1 in order, then T; exact zeros left out.
    """
    p = np.ascontiguousarray(partials, dtype=float)
    zz = np.zeros((0, 0, 0)) if z is None else np.ascontiguousarray(z, dtype=float)
    sample = np.arange(p.shape[0]) if sample is None else np.asarray(sample, dtype=np.int64)
    if sample.size != p.shape[0] or (
        sample.size and not 0 <= sample.min() <= sample.max() < values.shape[1]
    ):
        raise ValueError(
            f"band_rows: {p.shape[0]} rows need one sample each in [0, {values.shape[1]}), "
            f"got {sample.size} samples"
        )
    return _band_rows(
        p,
        np.ascontiguousarray(values, dtype=float),
        np.ascontiguousarray(start, dtype=np.int64),
        zz,
        float(T),
        np.ascontiguousarray(var, dtype=np.int64),
        -1 if z is None else int(t_col),
        np.ones(p.shape[0]) if factor is None else np.ascontiguousarray(factor, dtype=float),
        np.ascontiguousarray(sample),
    )


@jit()
def _band_gradient(partials, values, start, z, T, var, weights, grad):  # pragma: no cover
    n_rows, n_d, n = partials.shape
    width = values.shape[2]
    scale = np.empty(n_d)
    for d in range(n_d):
        scale[d] = T ** (-float(d))
    dT = 0.0
    for r in range(n_rows):
        for k in range(n):
            for wi in range(width):
                col = var[k, start[r] + wi]
                if col >= 0:
                    v = 0.0
                    for d in range(n_d):
                        v += partials[r, d, k] * values[d, r, wi] * scale[d]
                    grad[col] += v * weights[r]
        v = 0.0
        for d in range(n_d):
            for k in range(n):
                v += partials[r, d, k] * z[d, k, r] * float(d)
        dT += weights[r] * (-v / T)
    return dT


def band_gradient(
    partials: np.ndarray,
    values: np.ndarray,
    start: np.ndarray,
    z: np.ndarray,
    T: float,
    var: np.ndarray,
    weights: np.ndarray,
    grad: np.ndarray,
) -> float:
    """The weighted sum over rows of :func:`band_rows`' entries, into ``grad``.

    Adds ``sum_r weights[r] dY_r / dp`` to ``grad`` (n_var,) in place (at the control
    points' columns, :func:`band_rows`) and returns ``sum_r weights[r] dY_r / dT``.
    The arguments are those of :func:`band_rows` (``values`` (4, R, W), ``z`` (4, n, R)
    required), with ``weights`` (R,) the quadrature weights.
    """
    return float(
        _band_gradient(
            np.ascontiguousarray(partials, dtype=float),
            np.ascontiguousarray(values, dtype=float),
            np.ascontiguousarray(start, dtype=np.int64),
            np.ascontiguousarray(z, dtype=float),
            float(T),
            np.ascontiguousarray(var, dtype=np.int64),
            np.ascontiguousarray(weights, dtype=float),
            grad,
        )
    )
