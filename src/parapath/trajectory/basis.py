"""The clamped uniform quartic B-spline basis: knots, basis matrices, the uniform grid.

Derivations: ``docs/trajectory.md``.
"""

from __future__ import annotations

import functools
import math
import operator
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import BSpline

from ..core.errors import ParapathInputError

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
# Banded basis
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class BandedBasis:
    """The non-zero part of the basis: at each sample the ``DEGREE + 1`` functions of its span.

    A degree-4 B-spline has at most 5 non-zero basis functions at any ``u``: those of the
    control points ``start[n] .. start[n] + 4``. So a sampled joint angle is
    ``alpha(u_n) = sum_k values[0, n, k] p[start[n] + k]``, whatever the number of control
    points: the cost per sample does not grow with ``n_ctrl``, and a control point moves only
    the samples of the 5 spans it supports (the sparsity of the exact derivatives).

    Attributes
    ----------
    n_ctrl : int
        Number of control points ``m`` of the spline.
    start : ndarray of int, shape (N,)
        Index of the first non-zero basis function at each sample, in ``[0, m - 5]``.
    values : ndarray, shape (max_derivative + 1, N, 5)
        ``values[j, n, k] = d^j N_{start[n] + k, 4} / du^j (u[n])``.
    """

    n_ctrl: int
    start: npt.NDArray[np.intp]
    values: FloatArray

    def dense(self) -> FloatArray:
        """The same basis as a dense array of shape (max_derivative + 1, N, m)."""
        d, n, w = self.values.shape
        out = np.zeros((d, n, self.n_ctrl))
        cols = self.start[:, None] + np.arange(w)
        np.put_along_axis(out, np.broadcast_to(cols, (d, n, w)), self.values, axis=2)
        return out


def banded_basis(n_ctrl: int, u: ArrayLike, max_derivative: int = 3) -> BandedBasis:
    """The B-spline basis at ``u`` in banded form (see :class:`BandedBasis`).

    The non-zero basis functions of each sample's knot span and their derivatives, by the
    triangular Cox-de Boor table of Piegl & Tiller (*The NURBS Book*, 2nd ed., algorithm
    A2.3), vectorised over the samples: O(N) work and memory for any ``n_ctrl``. It agrees
    with :func:`basis_matrices` (same span convention at the knots: an interior knot belongs to
    the span on its right, ``u = 1`` to the last span) to rounding (``tests/test_trajectory.py``).

    Parameters
    ----------
    n_ctrl : int
        Number of control points ``m`` (``m >= 5``).
    u : array_like, shape (N,)
        Normalised times in ``[0, 1]`` (dimensionless).
    max_derivative : int, optional
        Highest derivative order, ``0 <= max_derivative <= 4``. Default 3 (jerk).

    Returns
    -------
    BandedBasis
    """
    m = _as_int(n_ctrl, "n_ctrl", _MIN_CTRL)
    dmax = _check_derivative(max_derivative)
    uu = _check_unit_interval(u)
    if uu.ndim != 1:
        raise ParapathInputError(f"u must be 1-D, got shape {uu.shape}")
    p = DEGREE
    knots = knot_vector(m)
    n_spans = m - p
    # Knot span: the interior knots are breaks[i] = i / n_spans, so span index floor(u * n);
    # searchsorted on the knots keeps the convention exact at a knot (right span; u = 1: last).
    span = np.searchsorted(knots, uu, side="right") - 1
    span = np.clip(span, p, n_spans + p - 1)  # knot-vector index of the span's left knot
    n = uu.size
    left = np.empty((p + 1, n))
    right = np.empty((p + 1, n))
    ndu = np.empty((p + 1, p + 1, n))
    ndu[0, 0] = 1.0
    for j in range(1, p + 1):
        left[j] = uu - knots[span + 1 - j]
        right[j] = knots[span + j] - uu
        saved = np.zeros(n)
        for r in range(j):
            ndu[j, r] = right[r + 1] + left[j - r]  # lower triangle: knot differences
            temp = ndu[r, j - 1] / ndu[j, r]
            ndu[r, j] = saved + right[r + 1] * temp  # upper triangle: basis values
            saved = left[j - r] * temp
        ndu[j, j] = saved
    ders = np.zeros((dmax + 1, p + 1, n))
    ders[0] = ndu[:, p]
    for r in range(p + 1):
        a = np.zeros((2, p + 1, n))
        s1, s2 = 0, 1
        a[0, 0] = 1.0
        for k in range(1, dmax + 1):
            d = np.zeros(n)
            rk, pk = r - k, p - k
            if r >= k:
                a[s2, 0] = a[s1, 0] / ndu[pk + 1, rk]
                d = a[s2, 0] * ndu[rk, pk]
            j1 = 1 if rk >= -1 else -rk
            j2 = k - 1 if r - 1 <= pk else p - r
            for j in range(j1, j2 + 1):
                a[s2, j] = (a[s1, j] - a[s1, j - 1]) / ndu[pk + 1, rk + j]
                d = d + a[s2, j] * ndu[rk + j, pk]
            if r <= pk:
                a[s2, k] = -a[s1, k - 1] / ndu[pk + 1, r]
                d = d + a[s2, k] * ndu[r, pk]
            ders[k, r] = d
            s1, s2 = s2, s1
    factor = float(p)
    for k in range(1, dmax + 1):
        ders[k] *= factor
        factor *= p - k
    start = (span - p).astype(np.intp)
    return BandedBasis(
        n_ctrl=m,
        start=_readonly(start),
        values=_readonly(np.ascontiguousarray(ders.transpose(0, 2, 1))),
    )
