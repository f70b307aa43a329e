"""The time integral of drive quantities: Simpson, with the switch at the rest ends resolved.

The drive model (:mod:`parapath.actuators`) regularises sgn(omega) over the motor speed
omega_s (1 rpm). A move starts and ends at rest with q_ddot != 0, so each drive's switch
(the gearbox's power-flow direction and the Coulomb friction) crosses over within
t_s = omega_s / (r |q_ddot|) of the ends: 0.05 to 3 ms on the shipped robots, below the 1 kHz
dense grid and far below the optimiser's. Composite Simpson sees that step as a jump and
misses its integral (mostly copper loss) by O(h): 5e-4 relative on the dense grid and 8e-3
on the optimiser's (CaPaMan, docs/actuators.md, "Quadrature").

The joint states (effort, speed, acceleration) are smooth there; only the drive model is
sharp. So :func:`drive_integral` integrates by composite Simpson over the interior and, over
the first and last :data:`ZONE_INTERVALS` grid intervals (which lie inside the first and
last knot span, where q_dot is a polynomial), evaluates the drive model on a sub-grid graded
geometrically towards the rest end (:func:`zone_rule`), with the states interpolated from
the grid samples of the zone (Lagrange, degree ``ZONE_INTERVALS``). The rule needs no extra
dynamics; it is exact for the states' polynomial part and resolves any t_s down to
1e-7 of the grid step (``docs/actuators.md``, "Quadrature").
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from functools import lru_cache

import numpy as np

from ..core.errors import ParapathInputError

__all__ = [
    "GAUSS_POINTS",
    "GEOMETRIC_LEVELS",
    "ZONE_INTERVALS",
    "drive_integral",
    "simpson_weights",
    "zone_correction",
    "zone_correction_partials",
    "zone_indices",
    "zone_rule",
]

#: Grid intervals at each end integrated on the graded sub-grid (even: whole Simpson panels;
#: at most the minimum samples per knot span, 8, so that the zone lies in one span).
ZONE_INTERVALS = 8
#: Halvings of the first interval towards the rest end (down to 2^-24 of the grid step).
GEOMETRIC_LEVELS = 24
#: Gauss-Legendre points per sub-interval.
GAUSS_POINTS = 3


def _zone_size(n_samples: int) -> int:
    """Intervals per end zone on a grid of n_samples: ZONE_INTERVALS, or fewer (even) on a
    grid too short for two zones."""
    k = min(ZONE_INTERVALS, (n_samples - 1) // 2)
    return k - (k % 2)


@lru_cache(maxsize=16)
def zone_rule(k: int = ZONE_INTERVALS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The graded sub-grid of an end zone of k grid intervals (units of the grid step h).

    Sub-intervals of h / 2 from h to 2 h and of h from 2 h to k h, and [h 2^-(l+1), h 2^-l]
    for l = 0 .. GEOMETRIC_LEVELS - 1 towards 0 (the rest end), and [0, h 2^-GEOMETRIC_LEVELS],
    each with GAUSS_POINTS Gauss-Legendre points (exact to degree 2 GAUSS_POINTS - 1).

    Returns
    -------
    z : ndarray (M,)
        Nodes in [0, k], distance from the rest end in grid steps.
    w : ndarray (M,)
        Weights (sum k): the integral over the zone is h * sum w f(z).
    lagrange : ndarray (M, k + 1)
        Interpolation of samples at z = 0 .. k to the nodes (degree k).
    """
    edges = np.concatenate(
        [[0.0], 2.0 ** -np.arange(GEOMETRIC_LEVELS, 0, -1), [1.0, 1.5], np.arange(2.0, k + 0.5)]
    )
    x, wx = np.polynomial.legendre.leggauss(GAUSS_POINTS)
    a, b = edges[:-1, None], edges[1:, None]
    z = (0.5 * (a + b) + 0.5 * (b - a) * x[None, :]).ravel()
    w = (0.5 * (b - a) * wx[None, :]).ravel()
    m = np.arange(k + 1, dtype=float)
    diff = z[:, None, None] - m[None, None, :]  # (M, 1, k + 1): z - m
    denom = m[:, None] - m[None, :] + np.eye(k + 1)  # j - m, 1 on the diagonal
    factors = np.where(np.eye(k + 1, dtype=bool)[None], 1.0, diff / denom[None])
    lagrange = factors.prod(axis=-1)  # (M, k + 1): prod over m != j of (z - m) / (j - m)
    for arr in (z, w, lagrange):
        arr.setflags(write=False)
    return z, w, lagrange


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


def zone_indices(n_samples: int) -> np.ndarray:
    """Grid indices of the two end zones of a grid of n_samples: the first zone from the
    start (0 .. k), then the last from the end (N - 1 .. N - 1 - k), (2 (k + 1),)."""
    k = _zone_size(n_samples)
    return np.concatenate([np.arange(k + 1), np.arange(n_samples - 1, n_samples - k - 2, -1)])


def _zone_states(
    tau: np.ndarray, q_dot: np.ndarray, q_ddot: np.ndarray, k: int, lag: np.ndarray
) -> Iterator[tuple[slice, list[np.ndarray], list[np.ndarray]]]:
    """Each end zone's slice of the zone samples, its states there and at the fine nodes
    (interpolated by ``lag`` of :func:`zone_rule`)."""
    for part in (slice(0, k + 1), slice(k + 1, 2 * k + 2)):
        st = [a[..., part] for a in (tau, q_dot, q_ddot)]
        yield part, st, [np.einsum("mj,npj->npm", lag, a, optimize=False) for a in st]


def zone_correction(
    integrand: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    tau: np.ndarray,
    q_dot: np.ndarray,
    q_ddot: np.ndarray,
    duration: np.ndarray,
    n_samples: int,
) -> np.ndarray:
    """What the graded end-zone rule adds to composite Simpson on the grid of n_samples.

    Parameters
    ----------
    integrand : callable
        As in :func:`drive_integral`.
    tau, q_dot, q_ddot : ndarray (n, P, 2 (k + 1))
        The states at the grid samples :func:`zone_indices` (both zones).
    duration : ndarray (P,), s
    n_samples : int
        The grid (N odd).

    Returns
    -------
    ndarray (..., P)
        h (graded rule - Simpson) over both zones, in the integrand's unit times s (0 on a
        grid too short for zones).
    """
    k = _zone_size(n_samples)
    h = np.asarray(duration, dtype=float) / (n_samples - 1)
    if k < 2:
        return np.zeros(np.shape(integrand(tau, q_dot, q_ddot))[:-1])
    _, w, lag = zone_rule(k)
    out = 0.0
    for _, st, fine in _zone_states(tau, q_dot, q_ddot, k, lag):
        out = out + integrand(*fine) @ w - integrand(*st) @ simpson_weights(k + 1)
    return out * h


def zone_correction_partials(
    partials: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    tau: np.ndarray,
    q_dot: np.ndarray,
    q_ddot: np.ndarray,
    n_samples: int,
) -> np.ndarray:
    """The derivative of :func:`zone_correction` / h with respect to the zone samples' states.

    The zone rule interpolates the states linearly (Lagrange) from the zone's grid samples,
    so the derivative with respect to sample j is sum_m w_m f'(z_m) L_mj - s_j f'(z_j),
    with f' the integrand's partials at the fine nodes and at the samples.

    Parameters
    ----------
    partials : callable
        ``partials(tau, q_dot, q_ddot)`` of joint-first arrays (n, P, M) returns the
        integrand's partial derivatives (3, n, P, M): with respect to tau, q_dot, q_ddot of
        each joint.
    tau, q_dot, q_ddot : ndarray (n, P, 2 (k + 1))
        The states at the grid samples :func:`zone_indices` (both zones).
    n_samples : int
        The grid (N odd).

    Returns
    -------
    ndarray (3, n, P, 2 (k + 1))
        In the order of :func:`zone_indices`; multiply by h = T / (N - 1) for the
        derivative of the correction itself (0 on a grid too short for zones).
    """
    k = _zone_size(n_samples)
    out = np.zeros((3, *np.shape(tau)))
    if k < 2:
        return out
    _, w, lag = zone_rule(k)
    wl = w[:, None] * lag  # (M, k + 1)
    for part, st, fine in _zone_states(tau, q_dot, q_ddot, k, lag):
        out[..., part] = np.einsum("cnpm,mj->cnpj", partials(*fine), wl, optimize=False)
        out[..., part] -= partials(*st) * simpson_weights(k + 1)
    return out


def drive_integral(
    integrand: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    tau: np.ndarray,
    q_dot: np.ndarray,
    q_ddot: np.ndarray,
    duration: np.ndarray,
) -> np.ndarray:
    """Integral over [0, T] of a drive quantity of sampled rest-to-rest moves.

    Parameters
    ----------
    integrand : callable
        ``integrand(tau, q_dot, q_ddot)`` of joint-first arrays (n, P, M) returns
        (..., P, M) (e.g. :meth:`parapath.actuators.ActuatorSet.supply_power`, W).
    tau, q_dot, q_ddot : ndarray (n, P, N)
        Joint effort, speed and acceleration (SI) at N uniform samples over [0, T], N odd,
        at rest at both ends.
    duration : ndarray (P,), s

    Returns
    -------
    ndarray (..., P)
        Composite Simpson plus :func:`zone_correction`: Simpson over the interior and the
        graded rule of :func:`zone_rule` over each end zone (the integrand's unit times s).
    """
    n_t = tau.shape[-1]
    h = np.asarray(duration, dtype=float) / (n_t - 1)
    simpson = (integrand(tau, q_dot, q_ddot) @ simpson_weights(n_t)) * h
    idx = zone_indices(n_t)
    zt, zqd, zqdd = (a[..., idx] for a in (tau, q_dot, q_ddot))
    return simpson + zone_correction(integrand, zt, zqd, zqdd, duration, n_t)
