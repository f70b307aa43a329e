"""The design vector and its samples: control points, basis, sampled joint states.

A design vector holds the free control points of every actuated joint's spline (joint-major,
SI) followed by the travel time T (s). :class:`Sampling` maps a population of them to the
joint states q, q_dot, q_ddot, q_dddot on the uniform quadrature grid (and the extra
constraint points of the continuous-time refinement) by the banded spline basis (5
non-zero basis functions per sample, :func:`parapath.trajectory.banded_basis`: a gather of 5
control points per sample, whatever ``n_ctrl``); it is the only place that applies the basis
to control points. The grid
settings (``n_ctrl``, ``samples_per_span``, ``n_samples``, ``constraint_points``) are
checked here too (docs/problem.md, "Quadrature").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.errors import ParapathInputError
from ..core.validation import check_n_ctrl, check_n_samples
from ..trajectory import (
    DEGREE,
    BandedBasis,
    RestToRest,
    banded_basis,
    polynomial_guess,
)

__all__ = [
    "DEFAULT_SAMPLES_PER_SPAN",
    "MAX_SAMPLES_PER_SPAN",
    "MIN_SAMPLES_PER_SPAN",
    "Sampling",
    "check_constraint_points",
    "check_n_ctrl_for",
    "check_samples_per_span",
    "grid_size",
    "guess_design",
    "resolve_n_samples",
    "states_of",
]

#: Samples per knot span of the default quadrature grid (101 samples at n_ctrl = 8).
DEFAULT_SAMPLES_PER_SPAN = 25
#: Fewest samples per knot span a grid may have (docs/problem.md, "Quadrature").
MIN_SAMPLES_PER_SPAN = 8
MAX_SAMPLES_PER_SPAN = 1000


def grid_size(n_spans: int, samples_per_span: int) -> int:
    """Uniform sample count with ``samples_per_span`` (or one more) per knot span.

    The number of intervals is a multiple of ``n_spans`` (every knot is a sample) and even
    (composite Simpson): 101 for 4 spans at 25 per span.
    """
    per = int(samples_per_span)
    if (per * int(n_spans)) % 2:
        per += 1
    return per * int(n_spans) + 1


def check_n_ctrl_for(n_ctrl: object, zero_acceleration: bool) -> int:
    """Control points per joint: an integer with at least one free point (>= 5, or >= 7
    with zero end accelerations) and below the upper limit."""
    min_ctrl = 7 if zero_acceleration else 5
    if isinstance(n_ctrl, bool) or not isinstance(n_ctrl, int | np.integer):
        raise ParapathInputError(f"n_ctrl = {n_ctrl!r} must be an integer")
    if n_ctrl < min_ctrl:
        raise ParapathInputError(
            f"n_ctrl = {n_ctrl} is too small: need >= {min_ctrl} control points per "
            f"crank (with zero_acceleration={zero_acceleration}) so that at least "
            "one is free"
        )
    check_n_ctrl(n_ctrl, min_ctrl)  # the upper limit, with its reason
    return int(n_ctrl)


def check_samples_per_span(sps: object) -> int:
    """Samples per knot span of the default grid, in [MIN_, MAX_SAMPLES_PER_SPAN]."""
    if isinstance(sps, bool) or not isinstance(sps, int | np.integer):
        raise ParapathInputError(f"samples_per_span = {sps!r} must be an integer")
    if not (MIN_SAMPLES_PER_SPAN <= sps <= MAX_SAMPLES_PER_SPAN):
        raise ParapathInputError(
            f"samples_per_span = {sps} is not allowed: need an integer in "
            f"[{MIN_SAMPLES_PER_SPAN}, {MAX_SAMPLES_PER_SPAN}] (below {MIN_SAMPLES_PER_SPAN}"
            " the quadrature no longer resolves the spline; docs/problem.md)"
        )
    return int(sps)


def resolve_n_samples(n_samples: int | None, n_ctrl: int, samples_per_span: int) -> int:
    """The quadrature grid size N: ``samples_per_span`` per knot span when ``n_samples`` is
    None, else the given odd count, refused below ``MIN_SAMPLES_PER_SPAN`` per span."""
    n_spans = n_ctrl - DEGREE
    sps = samples_per_span
    if n_samples is None:
        auto = grid_size(n_spans, sps)
        check_n_samples(auto, f"n_samples (samples_per_span = {sps} x {n_spans} spans)")
        return auto
    n_min = grid_size(n_spans, MIN_SAMPLES_PER_SPAN)
    ns = check_n_samples(n_samples)
    if ns < n_min:
        raise ParapathInputError(
            f"n_samples = {ns} is not allowed with n_ctrl = {n_ctrl}: need an odd "
            f"integer >= {n_min} ({MIN_SAMPLES_PER_SPAN} per knot span of the "
            f"{n_spans} spans, composite Simpson); leave it out to get "
            f"{grid_size(n_spans, sps)}"
        )
    return int(ns)


def check_constraint_points(points: object) -> tuple[float, ...]:
    """Extra constraint points: normalised times in [0, 1], as a tuple of floats."""
    u_extra = np.asarray(points, dtype=float).ravel()
    if not np.all(np.isfinite(u_extra)) or np.any((u_extra < 0.0) | (u_extra > 1.0)):
        raise ParapathInputError(
            "constraint_points must be normalised times in [0, 1]; got "
            f"{np.round(u_extra, 6).tolist()}"
        )
    return tuple(float(u) for u in u_extra)


def guess_design(
    rest: RestToRest, start: np.ndarray, end: np.ndarray, guess_shape: float, time_guess: float
) -> np.ndarray:
    """Design vector (n_var,) of the guess polynomial 3u^2 - 2u^3 + c u^2 (1 - u)^2 from the
    joint values ``start`` to ``end`` (n,), at the travel time ``time_guess`` (s)."""
    guess_cp = polynomial_guess(start, end, rest.n_ctrl, guess_shape)
    if rest.zero_acceleration:
        # The guess polynomial has nonzero end accelerations: set the two extra fixed
        # control points (p2 = p0, p_{m-3} = p_{m-1}) to the endpoints (docs/problem.md).
        full = np.array(guess_cp, dtype=float)
        full[:, 2] = full[:, 0]
        full[:, -3] = full[:, -1]
        guess_cp = rest.control_points(rest.free_points(full))
    return np.concatenate([rest.free_points(guess_cp).ravel(), [time_guess]])


@dataclass(frozen=True, eq=False)
class Sampling:
    """Design vectors -> control points -> sampled joint states (SI).

    Attributes
    ----------
    rest : RestToRest
        The rest-to-rest parametrisation (fixed and free control points).
    constraint_points : tuple of float
        Extra normalised times at which the limits are also sampled (after the grid).
    """

    rest: RestToRest
    constraint_points: tuple[float, ...] = ()
    _cache: dict[tuple[int, bool], BandedBasis] = field(
        default_factory=dict, init=False, repr=False
    )

    @property
    def n_ctrl(self) -> int:
        """Control points per joint, m."""
        return int(self.rest.n_ctrl)

    def control_points(self, x: np.ndarray) -> np.ndarray:
        """Control points (P, n, m) of design vectors (P, n_var)."""
        free = x[:, :-1].reshape(-1, self.rest.n_joints, self.rest.n_free)
        return self.rest.control_points(free)

    def normalised_times(self, n_samples: int, extra: bool) -> np.ndarray:
        """The normalised times of the samples: the uniform grid, then (with ``extra``) the
        constraint points, (N [+ K],)."""
        u = np.linspace(0.0, 1.0, n_samples)
        if extra and self.constraint_points:
            u = np.concatenate([u, np.asarray(self.constraint_points)])
        return u

    def basis(self, n_samples: int, extra: bool, u: np.ndarray | None = None) -> BandedBasis:
        """Banded basis (values (4, N [+ K], 5) and start indices) on the uniform grid, then
        the extra constraint points; or at the normalised times ``u`` when given."""
        if u is not None:
            return banded_basis(self.n_ctrl, np.asarray(u, dtype=float), 3)
        key = (int(n_samples), bool(extra and self.constraint_points))
        if key not in self._cache:
            self._cache[key] = banded_basis(self.n_ctrl, self.normalised_times(*key), 3)
        return self._cache[key]

    def states(
        self, x: np.ndarray, n_samples: int, extra: bool = True, u: np.ndarray | None = None
    ) -> list[np.ndarray]:
        """Joint-first samples: q, q_dot, q_ddot, q_dddot, each (n, P, N [+ K]).

        The first N columns are the uniform grid; with ``extra`` the constraint points
        follow (K of them); with ``u`` the samples are at those normalised times instead.
        """
        return states_of(self.basis(n_samples, extra, u), self.control_points(x), x[:, -1])

    def positions_at(self, cp: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Joint positions (W, Z, n) of control points (W, n, m) at normalised times
        (W, Z), one row of times per row of control points."""
        b = banded_basis(self.n_ctrl, np.clip(u.ravel(), 0.0, 1.0), 0)
        idx = b.start.reshape(u.shape)[..., None] + np.arange(DEGREE + 1)  # (W, Z, 5)
        near = np.take_along_axis(cp[:, :, None, :], idx[:, None], axis=-1)  # (W, n, Z, 5)
        vals = b.values[0].reshape(*u.shape, DEGREE + 1)
        return np.einsum("wzr,wkzr->wzk", vals, near, optimize=False)


def states_of(basis: BandedBasis, cp: np.ndarray, T: np.ndarray) -> list[np.ndarray]:
    """Joint-first samples q, q_dot, q_ddot, q_dddot (n, P, L) of control points (P, n, m)
    and travel times T (P,), s, at the L samples of a banded basis (4 derivatives): each a
    sum over the W = 5 control points of the sample's span (any band width W works: start 0
    and W = m is the dense product), divided by T^j."""
    idx = basis.start[:, None] + np.arange(basis.values.shape[-1])  # (L, W)
    near = cp[:, :, idx]  # (P, n, L, W)
    out = []
    for j in range(4):
        vals = np.einsum("lr,pklr->kpl", basis.values[j], near, optimize=False)
        if j:
            vals = vals / (T**j)[None, :, None]
        out.append(vals)
    return out
