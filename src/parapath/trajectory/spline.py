"""The spline trajectory value objects: :class:`SplineTrajectory` and its samples."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import BSpline

from ..core.errors import ParapathInputError
from .basis import (
    _MIN_CTRL,
    DEGREE,
    FloatArray,
    _basis,
    _check_derivative,
    _readonly,
    basis_matrices,
    knot_vector,
    uniform_basis_matrices,
    uniform_grid,
)

# --------------------------------------------------------------------------------------------
# Value objects
# --------------------------------------------------------------------------------------------
#: Most samples :meth:`SplineTrajectory.sample` takes (10 kHz over a 1000 s move), and most
#: values per output array (batch x N x J float64: 1 GiB).
MAX_SAMPLE_POINTS = 10**7
MAX_SAMPLE_VALUES = 1 << 27


@dataclass(frozen=True, eq=False)
class TrajectorySamples:
    """Joint trajectory sampled on a time grid.

    Attributes
    ----------
    t : ndarray, shape (..., N)
        Sample times in s (per individual of the batch).
    alpha : ndarray, shape (..., N, J)
        Joint angles in rad.
    alpha_dot : ndarray, shape (..., N, J)
        Joint velocities in rad/s.
    alpha_ddot : ndarray, shape (..., N, J)
        Joint accelerations in rad/s^2.
    alpha_dddot : ndarray, shape (..., N, J)
        Joint jerks in rad/s^3.
    """

    t: FloatArray
    alpha: FloatArray
    alpha_dot: FloatArray
    alpha_ddot: FloatArray
    alpha_dddot: FloatArray

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """Leading batch shape ``(...)``."""
        return self.t.shape[:-1]

    @property
    def n_samples(self) -> int:
        """Number of samples ``N``."""
        return self.t.shape[-1]


@dataclass(frozen=True, eq=False, repr=False)
class SplineTrajectory:
    """A (batch of) clamped uniform quartic B-spline joint trajectories.

    Parameters
    ----------
    control_points : array_like, shape (..., J, m)
        Control points in rad; ``J >= 1`` joints (3 for CaPaMan), ``m >= 5`` control points per
        joint. Leading dimensions are batch dimensions (e.g. the population of an optimiser).
    duration : array_like, shape (...)
        Motion duration ``T`` in s, finite and > 0; must broadcast against
        ``control_points.shape[:-2]``.

    Notes
    -----
    After construction both arrays are read-only float64 copies broadcast to the common batch
    shape, so ``control_points.shape == batch_shape + (J, m)`` and
    ``duration.shape == batch_shape``.

    ``alpha(t) = sum_i N_{i,4}(t / T) p_i`` with the knots of :func:`knot_vector`; consequently
    ``alpha(0) = p_0``, ``alpha(T) = p_{m-1}`` and ``d^j alpha / dt^j = (B_j @ P) / T^j``.
    """

    control_points: FloatArray
    duration: FloatArray

    def __post_init__(self) -> None:
        cp = np.asarray(self.control_points, dtype=float)
        if cp.ndim < 2:
            raise ParapathInputError(
                f"control_points must have shape (..., J, m), got shape {cp.shape}"
            )
        n_joints, m = cp.shape[-2:]
        if n_joints < 1:
            raise ParapathInputError(
                f"control_points must have at least 1 joint, got J={n_joints}"
            )
        if m < _MIN_CTRL:
            raise ParapathInputError(
                f"number of control points m must be >= {_MIN_CTRL} for a degree-{DEGREE} "
                f"clamped spline, got m={m}"
            )
        if not np.all(np.isfinite(cp)):
            raise ParapathInputError("control_points must be finite")
        dur = np.asarray(self.duration, dtype=float)
        if not np.all(np.isfinite(dur) & (dur > 0.0)):
            bad = dur[~(np.isfinite(dur) & (dur > 0.0))]
            raise ParapathInputError(
                f"duration T must be finite and > 0 (s), got {bad.ravel()[:5]!r}"
            )
        try:
            batch = np.broadcast_shapes(cp.shape[:-2], dur.shape)
        except ValueError:
            raise ParapathInputError(
                f"duration shape {dur.shape} does not broadcast against the batch shape "
                f"{cp.shape[:-2]} of control_points {cp.shape}"
            ) from None
        cp = np.array(np.broadcast_to(cp, (*batch, n_joints, m)))
        dur = np.array(np.broadcast_to(dur, batch))
        object.__setattr__(self, "control_points", _readonly(cp))
        object.__setattr__(self, "duration", _readonly(dur))

    # --- shape information ---------------------------------------------------------------
    @property
    def batch_shape(self) -> tuple[int, ...]:
        """Leading batch shape ``(...)``; ``()`` for a single trajectory."""
        return self.duration.shape

    @property
    def n_joints(self) -> int:
        """Number of joints ``J``."""
        return self.control_points.shape[-2]

    @property
    def n_ctrl(self) -> int:
        """Number of control points ``m`` per joint."""
        return self.control_points.shape[-1]

    @property
    def is_batched(self) -> bool:
        """True if the object holds more than a single trajectory (``batch_shape != ()``)."""
        return self.duration.ndim > 0

    def __repr__(self) -> str:
        dur = self.duration if self.is_batched else float(self.duration)
        return (
            f"SplineTrajectory(batch_shape={self.batch_shape}, n_joints={self.n_joints}, "
            f"n_ctrl={self.n_ctrl}, duration={dur!r})"
        )

    # --- batch access -----------------------------------------------------------------------
    def __getitem__(self, index: Any) -> SplineTrajectory:
        """Select individuals from the batch (numpy indexing on the batch dimensions only).

        ``traj[i]`` of a batch with shape ``(P,)`` is the single trajectory ``i``.
        """
        if not self.is_batched:
            raise IndexError("cannot index an unbatched SplineTrajectory")
        dur = self.duration[index]
        core_first = np.moveaxis(self.control_points, (-2, -1), (0, 1))
        idx = index if isinstance(index, tuple) else (index,)
        cp = np.moveaxis(core_first[(slice(None), slice(None), *idx)], (0, 1), (-2, -1))
        if cp.shape[:-2] != dur.shape:
            raise IndexError(f"unsupported index {index!r} for batch shape {self.batch_shape}")
        return SplineTrajectory(cp, dur)

    # --- knots / scipy interop --------------------------------------------------------------
    def _require_unbatched(self, what: str) -> None:
        if self.is_batched:
            raise ParapathInputError(
                f"{what} needs a single trajectory, got batch shape {self.batch_shape}; "
                "select one with traj[i]"
            )

    @property
    def knots(self) -> FloatArray:
        """Knot vector in real time (s), shape ``(m + 5,)``; unbatched trajectories only."""
        self._require_unbatched("knots")
        return float(self.duration) * knot_vector(self.n_ctrl)

    def to_bspline(self) -> list[BSpline]:
        """One :class:`scipy.interpolate.BSpline` per joint, in real time.

        Returns
        -------
        splines : list of BSpline, length J
            ``splines[k](t, nu)`` is ``d^nu alpha_k / dt^nu`` at ``t`` (s). The splines are
            created with ``extrapolate=False`` (NaN outside ``[0, T]``).

        Raises
        ------
        ValueError
            For a batched trajectory.
        """
        self._require_unbatched("to_bspline")
        knots = self.knots
        return [
            BSpline(knots, self.control_points[k].copy(), DEGREE, extrapolate=False)
            for k in range(self.n_joints)
        ]

    # --- evaluation -------------------------------------------------------------------------
    def _combine(self, basis: FloatArray, derivative: int) -> FloatArray:
        """``(basis @ P^T) / T^j`` for basis (..., N, m) broadcasting against the batch."""
        values = basis @ np.swapaxes(self.control_points, -1, -2)
        if derivative:
            values = values / self.duration[..., None, None] ** derivative
        return values

    def sample(self, n_samples: int) -> TrajectorySamples:
        """Sample angle, velocity, acceleration and jerk on a uniform grid.

        Parameters
        ----------
        n_samples : int
            Number of samples ``N`` in ``[2, 10^7]``; ``t = u * T`` with ``u = linspace(0, 1,
            N)``, both ends included. At most 2^27 values (1 GiB) per array: batch x N x J.

        Returns
        -------
        TrajectorySamples
            ``t`` with shape ``(..., N)`` and ``alpha .. alpha_dddot`` with shape ``(..., N, J)``.
            Derivatives with respect to real time follow from the chain rule
            ``d^j alpha / dt^j = (B_j @ P) / T^j``; the evaluation is vectorised over the batch.
        """
        from ..core.validation import check_int

        n_samples = check_int(
            "n_samples", n_samples, 2, MAX_SAMPLE_POINTS, reason="memory grows with N"
        )
        total = math.prod(self.batch_shape) * n_samples * self.n_joints
        if total > MAX_SAMPLE_VALUES:
            raise ParapathInputError(
                f"n_samples = {n_samples} for a batch of {math.prod(self.batch_shape)} "
                f"trajectories of {self.n_joints} joints is {total} values per array, over "
                f"the {MAX_SAMPLE_VALUES} allowed (1 GiB): sample fewer points or fewer "
                "trajectories at a time"
            )
        basis = uniform_basis_matrices(self.n_ctrl, n_samples, 3)
        derivs = [self._combine(basis[j], j) for j in range(4)]
        t = uniform_grid(n_samples) * self.duration[..., None]
        return TrajectorySamples(t, *derivs)

    def evaluate_normalized(self, u: ArrayLike, derivative: int = 0) -> FloatArray:
        """Evaluate a derivative at normalised times ``u = t / T``.

        Parameters
        ----------
        u : array_like, shape (N,)
            Normalised times in ``[0, 1]``, shared by every individual of the batch.
        derivative : int, optional
            Derivative order ``j`` with respect to real time, ``0..4``. Default 0.

        Returns
        -------
        values : ndarray, shape (..., N, J)
            ``d^j alpha / dt^j`` at ``t = u * T`` in rad/s^j.
        """
        d = _check_derivative(derivative)
        basis = basis_matrices(self.n_ctrl, u, d)[d]
        return self._combine(basis, d)

    def evaluate(self, t: ArrayLike, derivative: int = 0) -> FloatArray:
        """Evaluate a derivative at real times ``t``.

        Parameters
        ----------
        t : array_like, shape (N,) or (..., N)
            Times in s within ``[0, T]`` of each individual; must broadcast against
            ``batch_shape + (N,)``.
        derivative : int, optional
            Derivative order ``j``, ``0..4``. Default 0.

        Returns
        -------
        values : ndarray, shape (..., N, J)
            ``d^j alpha / dt^j`` in rad/s^j.

        Raises
        ------
        ValueError
            If a time lies outside ``[0, T]`` or is not finite.
        """
        d = _check_derivative(derivative)
        tt = np.asarray(t, dtype=float)
        if tt.ndim < 1:
            raise ParapathInputError(f"t must have shape (N,) or (..., N), got shape {tt.shape}")
        if not np.all(np.isfinite(tt)):
            raise ParapathInputError(f"t must be finite, got {tt!r}")
        T = self.duration[..., None]
        try:
            tt, T = np.broadcast_arrays(tt, T)
        except ValueError:
            raise ParapathInputError(
                f"t shape {tt.shape} does not broadcast against batch shape {self.batch_shape}"
            ) from None
        outside = (tt < 0.0) | (tt > T)
        if np.any(outside):
            raise ParapathInputError(
                f"t must lie in [0, T]; got t={tt[outside].ravel()[:5]!r} s outside "
                f"for T={T[outside].ravel()[:5]!r} s"
            )
        u = tt / T  # t <= T implies t / T <= 1 in floating point
        basis = _basis(self.n_ctrl, u, d)  # (..., N, m)
        return self._combine(basis, d)
