"""Factories of spline trajectories: the exact rest-to-rest parametrisation and the guess."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core.errors import ParapathInputError
from .basis import _MIN_CTRL, _ORDER, DEGREE, FloatArray, _as_int, _readonly, knot_vector
from .spline import SplineTrajectory


# --------------------------------------------------------------------------------------------
# Factories
# --------------------------------------------------------------------------------------------
def _as_joint_vector(value: ArrayLike, name: str) -> FloatArray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 1 or arr.size < 1:
        raise ParapathInputError(f"{name} must have shape (J,), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParapathInputError(f"{name} must be finite, got {arr!r}")
    return _readonly(arr.copy())


@dataclass(frozen=True, eq=False)
class RestToRest:
    """Exact rest-to-rest parametrisation of the control points.

    With clamped knots the boundary derivatives only involve the first (last) control points:

    * ``alpha(0) = p_0`` and ``alpha(T) = p_{m-1}``;
    * ``alpha_dot(0) = 4 (m - 4) (p_1 - p_0) / T`` and symmetrically at ``T``;
    * ``alpha_ddot(0)`` is a combination of ``p_0, p_1, p_2`` which, once ``p_1 = p_0``, is a
      non-zero multiple of ``p_2 - p_0`` (see ``docs/trajectory.md``); symmetrically at ``T``.

    Fixing ``p_0 = p_1 = alpha_start`` and ``p_{m-2} = p_{m-1} = alpha_end`` (plus
    ``p_2 = alpha_start`` and ``p_{m-3} = alpha_end`` when ``zero_acceleration``) makes the
    boundary conditions hold by construction for any value of the remaining free points.

    Parameters
    ----------
    alpha_start : array_like, shape (J,)
        Joint angles at ``t = 0`` in rad.
    alpha_end : array_like, shape (J,)
        Joint angles at ``t = T`` in rad.
    n_ctrl : int
        Number of control points ``m`` per joint.
    zero_acceleration : bool, optional
        Also impose zero acceleration at both ends. Default False.

    Raises
    ------
    ValueError
        If the number of free points per joint, ``m - 4`` (``m - 6`` with zero accelerations),
        is < 1, i.e. ``m < 5`` (``m < 7``), or if the end angles have inconsistent shapes.
    """

    alpha_start: FloatArray
    alpha_end: FloatArray
    n_ctrl: int
    zero_acceleration: bool = False

    def __post_init__(self) -> None:
        a_s = _as_joint_vector(self.alpha_start, "alpha_start")
        a_e = _as_joint_vector(self.alpha_end, "alpha_end")
        if a_s.shape != a_e.shape:
            raise ParapathInputError(
                f"alpha_start and alpha_end must have the same shape, got {a_s.shape} "
                f"and {a_e.shape}"
            )
        zero_acc = bool(self.zero_acceleration)
        m = _as_int(self.n_ctrl, "n_ctrl", 0)
        n_fixed = 3 if zero_acc else 2
        if m - 2 * n_fixed < 1:
            raise ParapathInputError(
                f"rest-to-rest with zero_acceleration={zero_acc} needs n_ctrl >= "
                f"{2 * n_fixed + 1} (at least one free control point per joint), got n_ctrl={m}"
            )
        object.__setattr__(self, "alpha_start", a_s)
        object.__setattr__(self, "alpha_end", a_e)
        object.__setattr__(self, "n_ctrl", m)
        object.__setattr__(self, "zero_acceleration", zero_acc)

    @property
    def n_joints(self) -> int:
        """Number of joints ``J``."""
        return self.alpha_start.shape[0]

    @property
    def n_fixed_per_end(self) -> int:
        """Control points fixed at each end: 2, or 3 with zero end accelerations."""
        return 3 if self.zero_acceleration else 2

    @property
    def n_free(self) -> int:
        """Free control points per joint: ``m - 4`` or ``m - 6``."""
        return self.n_ctrl - 2 * self.n_fixed_per_end

    @property
    def free_slice(self) -> slice:
        """Slice of the free control points along the last axis."""
        return slice(self.n_fixed_per_end, self.n_ctrl - self.n_fixed_per_end)

    @property
    def fixed_mask(self) -> NDArray[np.bool_]:
        """Boolean mask, shape ``(m,)``: True where the control point is fixed."""
        mask = np.ones(self.n_ctrl, dtype=bool)
        mask[self.free_slice] = False
        return mask

    def control_points(self, free: ArrayLike) -> FloatArray:
        """Full control points from the free ones.

        Parameters
        ----------
        free : array_like, shape (..., J, n_free)
            Free control points in rad.

        Returns
        -------
        control_points : ndarray, shape (..., J, m)
            Control points with the fixed boundary pattern filled in.
        """
        f = np.asarray(free, dtype=float)
        expected = (self.n_joints, self.n_free)
        if f.ndim < 2 or f.shape[-2:] != expected:
            raise ParapathInputError(
                f"free must have shape (..., {expected[0]}, {expected[1]}), got shape {f.shape}"
            )
        out = np.empty((*f.shape[:-1], self.n_ctrl))
        k = self.n_fixed_per_end
        out[..., :k] = self.alpha_start[:, None]
        out[..., self.n_ctrl - k :] = self.alpha_end[:, None]
        out[..., self.free_slice] = f
        return out

    def free_points(self, control_points: ArrayLike) -> FloatArray:
        """Inverse of :meth:`control_points`: the free slice, shape ``(..., J, n_free)``.

        The fixed entries of ``control_points`` are not checked.
        """
        cp = np.asarray(control_points, dtype=float)
        expected = (self.n_joints, self.n_ctrl)
        if cp.ndim < 2 or cp.shape[-2:] != expected:
            raise ParapathInputError(
                f"control_points must have shape (..., {expected[0]}, "
                f"{expected[1]}), got shape {cp.shape}"
            )
        return cp[..., self.free_slice].copy()

    def trajectory(self, free: ArrayLike, duration: ArrayLike) -> SplineTrajectory:
        """Build the :class:`SplineTrajectory` for free points ``(..., J, n_free)`` and ``T``."""
        return SplineTrajectory(self.control_points(free), np.asarray(duration, dtype=float))


def _blossom_control_points(coef: FloatArray, n_ctrl: int) -> FloatArray:
    """Control points of the polynomial ``sum_j coef[j] u^j`` (degree <= 4) on clamped knots.

    By the blossoming (polar form) principle, ``p_i = b(t_{i+1}, ..., t_{i+4})`` where ``b`` is
    the symmetric multi-affine polar form; for ``u^j`` it is ``e_j(x_1..x_4) / C(4, j)`` with
    ``e_j`` the elementary symmetric polynomial.
    """
    knots = knot_vector(n_ctrl)
    args = np.stack([knots[i + 1 : i + 1 + DEGREE] for i in range(n_ctrl)])  # (m, 4)
    # Elementary symmetric polynomials e_0..e_4 of each row, via prod_l (1 + x_l z).
    e = np.zeros((n_ctrl, _ORDER))
    e[:, 0] = 1.0
    for col in range(DEGREE):
        x = args[:, col : col + 1]
        e[:, 1:] = e[:, 1:] + x * e[:, :-1]
    binom = np.array([1.0, 4.0, 6.0, 4.0, 1.0])
    return (e / binom) @ np.asarray(coef, dtype=float)


def polynomial_guess(
    alpha_start: ArrayLike, alpha_end: ArrayLike, n_ctrl: int, shape_c: float = 0.0
) -> FloatArray:
    """Control points of the rest-to-rest polynomial initial guess.

    ``alpha(t) = a_s + (a_e - a_s) P(t / T)`` with
    ``P(u) = 3 u^2 - 2 u^3 + c u^2 (1 - u)^2``, the general polynomial of degree <= 4 with
    ``P(0) = 0``, ``P(1) = 1``, ``P'(0) = P'(1) = 0`` (``c = 0``: the symmetric cubic).

    A polynomial of degree <= 4 lies in the degree-4 spline space for any knots, so its control
    points are computed exactly (by blossoming) and are independent of ``T``. They satisfy the
    :class:`RestToRest` pattern ``p_1 = p_0``, ``p_{m-2} = p_{m-1}``. End accelerations are
    ``(a_e - a_s) P''(0) / T^2 = 2 (3 + c) (a_e - a_s) / T^2`` and
    ``2 (c - 3) (a_e - a_s) / T^2``, so the zero-acceleration pattern is generally not met.
    ``P`` is monotone on ``[0, 1]`` for ``-3 <= c <= 3``.

    Parameters
    ----------
    alpha_start, alpha_end : array_like, shape (J,)
        Joint angles at the start and end in rad.
    n_ctrl : int
        Number of control points ``m >= 5``.
    shape_c : float, optional
        Shape parameter ``c``. Default 0.

    Returns
    -------
    control_points : ndarray, shape (J, m)
        Control points in rad.
    """
    a_s = _as_joint_vector(alpha_start, "alpha_start")
    a_e = _as_joint_vector(alpha_end, "alpha_end")
    if a_s.shape != a_e.shape:
        raise ParapathInputError(
            f"alpha_start and alpha_end must have the same shape, got {a_s.shape} and {a_e.shape}"
        )
    m = _as_int(n_ctrl, "n_ctrl", _MIN_CTRL)
    c = float(shape_c)
    if not np.isfinite(c):
        raise ParapathInputError(f"shape_c must be finite, got {shape_c!r}")
    # P(u) = (3 + c) u^2 - (2 + 2c) u^3 + c u^4, ascending coefficients
    coef = np.array([0.0, 0.0, 3.0 + c, -2.0 - 2.0 * c, c])
    shape = _blossom_control_points(coef, m)  # (m,), from 0 to 1
    return a_s[:, None] + (a_e - a_s)[:, None] * shape[None, :]


def polynomial_trajectory(
    alpha_start: ArrayLike,
    alpha_end: ArrayLike,
    duration: float,
    shape_c: float = 0.0,
    n_ctrl: int = 5,
) -> SplineTrajectory:
    """The rest-to-rest polynomial of :func:`polynomial_guess` as a trajectory of duration T.

    alpha(t) = a_s + (a_e - a_s) P(t / T), P(u) = 3u^2 - 2u^3 + c u^2 (1 - u)^2, represented
    exactly (any m >= 5 holds a degree <= 4 polynomial).
    """
    cp = polynomial_guess(alpha_start, alpha_end, n_ctrl, shape_c)
    return SplineTrajectory(cp, np.asarray(duration, dtype=float))


def control_point_bounds_hold(
    control_points: ArrayLike, lower: ArrayLike, upper: ArrayLike
) -> np.bool_ | NDArray[np.bool_]:
    """Check that all control points lie within per-joint bounds.

    By the convex-hull property (B-spline basis functions are non-negative and sum to one), the
    spline value ``alpha_k(t)`` is a convex combination of the control points ``p_{k,i}``, so
    ``lower_k <= p_{k,i} <= upper_k`` for all ``i`` implies ``lower_k <= alpha_k(t) <= upper_k``
    for all ``t`` in ``[0, T]``. The condition is sufficient, not necessary (conservative).

    Parameters
    ----------
    control_points : array_like, shape (..., J, m)
        Control points in rad.
    lower, upper : array_like, shape () or (J,) or (..., J)
        Joint bounds in rad (``lower <= upper``), broadcast against the batch.

    Returns
    -------
    ok : bool or ndarray of bool, shape (...)
        True for every trajectory whose control points all lie inside the bounds.
    """
    cp = np.asarray(control_points, dtype=float)
    if cp.ndim < 2:
        raise ParapathInputError(
            f"control_points must have shape (..., J, m), got shape {cp.shape}"
        )
    lo = np.asarray(lower, dtype=float)
    hi = np.asarray(upper, dtype=float)
    if np.any(lo > hi):
        raise ParapathInputError(f"lower must be <= upper, got lower={lo!r}, upper={hi!r}")
    inside = (cp >= lo[..., None]) & (cp <= hi[..., None])
    return np.all(inside, axis=(-2, -1))
