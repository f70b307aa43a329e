"""Clamped uniform quartic B-spline joint trajectories.

Each joint (crank) angle of the manipulator is a B-spline of degree 4 (order 5) on the
normalised time ``u = t / T`` in ``[0, 1]`` with a clamped ("open") uniform knot vector:

.. math::

    \\alpha_k(t) = \\sum_{i=0}^{m-1} N_{i,4}(t / T)\\, p_{k,i},

where ``N_{i,4}`` are the Cox-de Boor basis functions (Eq. 11 of the reference paper) and
``p_{k,i}`` the control points of joint ``k``. On the interior spans that are far enough from the
ends the basis coincides with the paper's uniform segment basis (Eq. 14); the clamped ends make
the rest-to-rest boundary conditions exact linear constraints on the control points.

The module is robot agnostic: nothing here knows about kinematics or dynamics. It depends only on
:mod:`numpy` and :class:`scipy.interpolate.BSpline`.

Conventions
-----------
* Angles in rad, times in s; derivatives in rad/s, rad/s^2, rad/s^3.
* Control points have shape ``(..., J, m)``: leading batch dimensions (e.g. a population of an
  evolutionary optimiser), ``J`` joints (3 for CaPaMan) and ``m`` control points per joint.
* Sampled quantities have shape ``(..., N, J)`` (time along the second-to-last axis).

See ``docs/trajectory.md`` for the derivations.
"""

from __future__ import annotations

import functools
import math
import operator
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import BSpline

from .core.errors import ParapathInputError

#: Most samples :meth:`SplineTrajectory.sample` takes (10 kHz over a 1000 s move), and most
#: values per output array (batch x N x J float64: 1 GiB).
MAX_SAMPLE_POINTS = 10**7
MAX_SAMPLE_VALUES = 1 << 27

__all__ = [
    "DEGREE",
    "RestToRest",
    "SplineTrajectory",
    "TrajectorySamples",
    "basis_matrices",
    "control_point_bounds_hold",
    "knot_vector",
    "polynomial_guess",
    "polynomial_trajectory",
    "uniform_basis_matrices",
    "uniform_grid",
    "uniform_segment_basis",
    "uniform_segment_coefficients",
]

DEGREE: int = 4
"""Polynomial degree of the spline (the paper's "4th order"; order = degree + 1 = 5)."""

_ORDER = DEGREE + 1
_MIN_CTRL = DEGREE + 1  # a clamped spline of degree k needs at least k + 1 control points

FloatArray = NDArray[np.float64]


# --------------------------------------------------------------------------------------------
# Validation helpers
# --------------------------------------------------------------------------------------------
def _as_int(value: Any, name: str, minimum: int) -> int:
    """Return ``value`` as a Python int, checking ``value >= minimum``."""
    if isinstance(value, bool | np.bool_):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    try:
        ivalue = operator.index(value)
    except TypeError:
        raise TypeError(f"{name} must be an integer, got {value!r}") from None
    if ivalue < minimum:
        raise ParapathInputError(f"{name} must be >= {minimum}, got {ivalue}")
    return ivalue


def _check_derivative(derivative: Any, maximum: int = DEGREE) -> int:
    d = _as_int(derivative, "derivative", 0)
    if d > maximum:
        raise ParapathInputError(f"derivative must be in [0, {maximum}], got {d}")
    return d


def _check_unit_interval(u: ArrayLike, name: str = "u") -> FloatArray:
    arr = np.asarray(u, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ParapathInputError(f"{name} must be finite, got {arr!r}")
    if arr.size and (arr.min() < 0.0 or arr.max() > 1.0):
        raise ParapathInputError(
            f"{name} must lie in [0, 1], got values in [{arr.min()!r}, {arr.max()!r}]"
        )
    return arr


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


# --------------------------------------------------------------------------------------------
# Knots and basis
# --------------------------------------------------------------------------------------------
def knot_vector(n_ctrl: int) -> FloatArray:
    """Clamped uniform knot vector of degree 4 on the normalised time ``[0, 1]``.

    Parameters
    ----------
    n_ctrl : int
        Number of control points ``m`` per joint, ``m >= 5``.

    Returns
    -------
    knots : ndarray, shape (m + 5,)
        ``[0, 0, 0, 0, 0, 1/(m-4), 2/(m-4), ..., (m-5)/(m-4), 1, 1, 1, 1, 1]``: five repeated
        knots at each end and ``m - 5`` equally spaced interior knots, i.e. ``m - 4`` spans of
        width ``1 / (m - 4)``. Multiply by the duration ``T`` to get knots in seconds.
    """
    m = _as_int(n_ctrl, "n_ctrl", _MIN_CTRL)
    breaks = np.arange(m - DEGREE + 1) / (m - DEGREE)  # correctly rounded i / (m - 4)
    return np.concatenate([np.zeros(DEGREE), breaks, np.ones(DEGREE)])


@functools.lru_cache(maxsize=64)
def _basis_elements(n_ctrl: int, derivative: int) -> BSpline:
    """Vector-valued spline whose component ``i`` is ``d^j N_{i,4}/du^j`` (clamped knots)."""
    spl = BSpline(knot_vector(n_ctrl), np.eye(n_ctrl), DEGREE, extrapolate=False)
    return spl.derivative(derivative) if derivative else spl


def _basis(n_ctrl: int, u: FloatArray, derivative: int) -> FloatArray:
    """Basis (derivative) values at ``u`` (any shape, inside [0, 1]) -> shape u.shape + (m,)."""
    return _basis_elements(n_ctrl, derivative)(u)


def basis_matrices(n_ctrl: int, u: ArrayLike, max_derivative: int = 3) -> FloatArray:
    """B-spline basis values and their derivatives with respect to ``u``.

    The basis is evaluated with :class:`scipy.interpolate.BSpline` (de Boor's algorithm, which
    implements the Cox-de Boor recursion, Eq. 11 of the paper) on the clamped knots of
    :func:`knot_vector`.

    Parameters
    ----------
    n_ctrl : int
        Number of control points ``m`` (``m >= 5``).
    u : array_like, shape (N,)
        Normalised times in ``[0, 1]`` (dimensionless).
    max_derivative : int, optional
        Highest derivative order returned, ``0 <= max_derivative <= 4``. Default 3 (jerk).

    Returns
    -------
    B : ndarray, shape (max_derivative + 1, N, m), read-only
        ``B[j, n, i] = d^j N_{i,4} / du^j (u[n])``. At an interior knot, derivatives of order 4
        (which jump there) take the value of the span to the right; at ``u = 1`` the left span.

    Raises
    ------
    ValueError
        If ``n_ctrl < 5``, ``max_derivative`` is outside ``[0, 4]``, or ``u`` is not a finite 1-D
        array inside ``[0, 1]``.

    See Also
    --------
    uniform_basis_matrices : cached version on the uniform grid.
    """
    m = _as_int(n_ctrl, "n_ctrl", _MIN_CTRL)
    dmax = _check_derivative(max_derivative)
    uu = _check_unit_interval(u)
    if uu.ndim != 1:
        raise ParapathInputError(f"u must be 1-D, got shape {uu.shape}")
    out = np.stack([_basis(m, uu, j) for j in range(dmax + 1)])
    return _readonly(out)


def uniform_grid(n_samples: int) -> FloatArray:
    """Uniform normalised time grid including both ends.

    Parameters
    ----------
    n_samples : int
        Number of samples ``N >= 2``.

    Returns
    -------
    u : ndarray, shape (N,)
        ``numpy.linspace(0, 1, N)`` (dimensionless; real times are ``t = u * T``).
    """
    n = _as_int(n_samples, "n_samples", 2)
    return np.linspace(0.0, 1.0, n)


@functools.lru_cache(maxsize=128)
def _uniform_basis_cached(n_ctrl: int, n_samples: int, max_derivative: int) -> FloatArray:
    return basis_matrices(n_ctrl, uniform_grid(n_samples), max_derivative)


def uniform_basis_matrices(n_ctrl: int, n_samples: int, max_derivative: int = 3) -> FloatArray:
    """Cached :func:`basis_matrices` on :func:`uniform_grid`.

    Parameters
    ----------
    n_ctrl : int
        Number of control points ``m`` (``m >= 5``).
    n_samples : int
        Number of grid points ``N >= 2``.
    max_derivative : int, optional
        Highest derivative order, ``0..4``. Default 3.

    Returns
    -------
    B : ndarray, shape (max_derivative + 1, N, m), read-only
        Basis derivatives with respect to ``u`` on ``linspace(0, 1, N)``. The array is shared
        between calls (``functools.lru_cache`` keyed on ``(m, N, max_derivative)``), hence
        read-only.
    """
    m = _as_int(n_ctrl, "n_ctrl", _MIN_CTRL)
    n = _as_int(n_samples, "n_samples", 2)
    d = _check_derivative(max_derivative)
    return _uniform_basis_cached(m, n, d)


# --------------------------------------------------------------------------------------------
# The paper's uniform segment basis (Eq. 14)
# --------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=8)
def _uniform_segment_spline(derivative: int) -> BSpline:
    # Unclamped uniform knots -4, ..., 5: the base interval [t_4, t_5] = [0, 1] carries the five
    # B-splines N_{0..4} whose restrictions to [0, 1] are the segment polynomials B_0..B_4.
    knots = np.arange(-DEGREE, DEGREE + 2, dtype=float)
    spl = BSpline(knots, np.eye(_ORDER), DEGREE, extrapolate=False)
    return spl.derivative(derivative) if derivative else spl


def uniform_segment_basis(u: ArrayLike) -> FloatArray:
    """The five uniform quartic segment polynomials ``B_0..B_4`` (paper, Eq. 14).

    They are evaluated with :class:`scipy.interpolate.BSpline` on the unclamped uniform knots
    ``-4, -3, ..., 5`` (the same machinery as the trajectory), not from typed-in coefficients.

    Parameters
    ----------
    u : array_like, shape (...)
        Local segment parameter in ``[0, 1]``.

    Returns
    -------
    B : ndarray, shape (..., 5)
        ``B[..., r] = B_r(u)``; e.g. ``B_0 = (1 - u)^4 / 24`` and ``B_4 = u^4 / 24``.
        The columns sum to one.
    """
    uu = _check_unit_interval(u)
    return _uniform_segment_spline(0)(uu)


def uniform_segment_coefficients() -> FloatArray:
    """Monomial coefficients of the uniform segment basis, recovered from the implementation.

    The coefficients are recovered exactly (up to rounding) from the B-spline machinery by Taylor
    expansion at ``u = 0``: ``c[r, j] = B_r^{(j)}(0) / j!``, which is exact for polynomials of
    degree <= 4.

    Returns
    -------
    coef : ndarray, shape (5, 5)
        ``coef[r, j]`` is the coefficient of ``u**j`` (ascending powers) in ``B_r(u)``, so
        ``B_r(u) = numpy.polynomial.polynomial.polyval(u, coef[r])``.
    """
    zero = np.zeros(1)
    columns = [_uniform_segment_spline(j)(zero)[0] / math.factorial(j) for j in range(_ORDER)]
    return np.stack(columns, axis=1)


# --------------------------------------------------------------------------------------------
# Value objects
# --------------------------------------------------------------------------------------------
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
        from .core.validation import check_int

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
