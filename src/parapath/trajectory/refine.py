"""Refinement of a clamped uniform quartic spline to more control points.

Two spline spaces on the clamped uniform knots of :func:`~.basis.knot_vector` are nested
when the finer one's span count is a multiple of the coarser one's: every coarse knot is then
a fine knot, and knot insertion (Boehm 1980) gives the coarse spline exactly in the finer
space. Otherwise the finer space does not contain the coarse spline, and
:func:`refine_control_points` returns its least-squares projection (end points and the
rest-to-rest pattern kept). Derivations: ``docs/trajectory.md``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..core.errors import ParapathInputError
from .basis import DEGREE, FloatArray, _as_int, basis_matrices, knot_vector

__all__ = ["insert_knot", "is_nested", "refine_control_points"]


def is_nested(n_ctrl: int, n_ctrl_fine: int) -> bool:
    """Whether the space of ``n_ctrl_fine`` control points contains that of ``n_ctrl``.

    True when ``(n_ctrl_fine - 4)`` is a positive multiple of ``(n_ctrl - 4)`` (the coarse
    breakpoints are fine breakpoints).
    """
    coarse, fine = int(n_ctrl) - DEGREE, int(n_ctrl_fine) - DEGREE
    return coarse >= 1 and fine >= coarse and fine % coarse == 0


def insert_knot(knots: FloatArray, ctrl: FloatArray, u: float) -> tuple[FloatArray, FloatArray]:
    """Insert one knot ``u`` (Boehm's algorithm, degree 4), the curve unchanged.

    Parameters
    ----------
    knots : ndarray (m + 5,)
        Non-decreasing knot vector.
    ctrl : ndarray (..., m)
        Control points along the last axis.
    u : float
        New knot, strictly inside ``(knots[4], knots[-5])``.

    Returns
    -------
    knots : ndarray (m + 6,)
    ctrl : ndarray (..., m + 1)
    """
    p = DEGREE
    # the span k with knots[k] <= u < knots[k + 1]
    k = int(np.searchsorted(knots, u, side="right")) - 1
    new = np.empty((*ctrl.shape[:-1], ctrl.shape[-1] + 1))
    new[..., : k - p + 1] = ctrl[..., : k - p + 1]
    new[..., k + 1 :] = ctrl[..., k:]
    for i in range(k - p + 1, k + 1):
        a = (u - knots[i]) / (knots[i + p] - knots[i])
        new[..., i] = (1.0 - a) * ctrl[..., i - 1] + a * ctrl[..., i]
    return np.insert(knots, k + 1, u), new


def refine_control_points(
    ctrl: ArrayLike, n_ctrl_fine: int, n_fixed_per_end: int = 1
) -> FloatArray:
    """Control points of the same spline (or its best approximation) with more points.

    Parameters
    ----------
    ctrl : array_like (..., m)
        Control points of a clamped uniform quartic spline (:func:`~.basis.knot_vector`).
    n_ctrl_fine : int
        Control points of the finer spline, ``>= m``.
    n_fixed_per_end : int
        Leading (trailing) control points that the projection keeps equal to the first
        (last) coarse one: 2 for rest to rest, 3 with zero end accelerations. Knot insertion
        keeps them by itself.

    Returns
    -------
    ndarray (..., n_ctrl_fine)
        Nested spaces (:func:`is_nested`): knot insertion, the same spline to rounding.
        Otherwise: the least-squares fit at 8 points per span of the union of both knot
        sets, with the fixed end pattern imposed (an approximation of order h^5).
    """
    c = np.asarray(ctrl, dtype=float)
    m = c.shape[-1]
    mf = _as_int(n_ctrl_fine, "n_ctrl_fine", m)
    if m < DEGREE + 1:
        raise ParapathInputError(f"ctrl has {m} control points; a quartic needs >= 5")
    if mf == m:
        return c.copy()
    if is_nested(m, mf):
        knots = knot_vector(m)
        fine_breaks = knot_vector(mf)[DEGREE + 1 : -DEGREE - 1]
        have = knots[DEGREE + 1 : -DEGREE - 1]
        for u in fine_breaks:
            if np.min(np.abs(have - u), initial=np.inf) > 1e-12:
                knots, c = insert_knot(knots, c, float(u))
        return c
    return _project(c, mf, n_fixed_per_end)


def _project(c: FloatArray, mf: int, k: int) -> FloatArray:
    """Least-squares projection onto the finer space with k fixed points at each end."""
    m = c.shape[-1]
    breaks = np.union1d(knot_vector(m), knot_vector(mf))
    nodes = np.polynomial.legendre.leggauss(8)[0]
    mid, half = 0.5 * (breaks[1:] + breaks[:-1]), 0.5 * np.diff(breaks)
    keep = half > 0
    u = (mid[keep, None] + half[keep, None] * nodes[None, :]).ravel()
    y = c @ basis_matrices(m, u, 0)[0].T  # (..., U)
    b = basis_matrices(mf, u, 0)[0]  # (U, mf)
    out = np.empty((*c.shape[:-1], mf))
    out[..., :k] = c[..., :1]
    out[..., mf - k :] = c[..., -1:]
    free = slice(k, mf - k)
    rhs = y - out[..., :k] @ b[:, :k].T - out[..., mf - k :] @ b[:, mf - k :].T
    sol, *_ = np.linalg.lstsq(b[:, free], rhs.reshape(-1, u.size).T, rcond=None)
    out[..., free] = sol.T.reshape(*c.shape[:-1], mf - 2 * k)
    return out
