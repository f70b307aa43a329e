"""The clamped uniform quartic B-spline basis: knots, basis matrices, the uniform grid.

Derivations: ``docs/trajectory.md``.
"""

from __future__ import annotations

import functools
import math
import operator
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import BSpline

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
        raise ValueError(f"{name} must be >= {minimum}, got {ivalue}")
    return ivalue


def _check_derivative(derivative: Any, maximum: int = DEGREE) -> int:
    d = _as_int(derivative, "derivative", 0)
    if d > maximum:
        raise ValueError(f"derivative must be in [0, {maximum}], got {d}")
    return d


def _check_unit_interval(u: ArrayLike, name: str = "u") -> FloatArray:
    arr = np.asarray(u, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr!r}")
    if arr.size and (arr.min() < 0.0 or arr.max() > 1.0):
        raise ValueError(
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
        raise ValueError(f"u must be 1-D, got shape {uu.shape}")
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
