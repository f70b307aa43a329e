"""Continuous-time checks: limits and cost on a grid that resolves the spline.

An optimiser sees a trajectory only at its quadrature samples; a controller samples it at
its own rate. :class:`DenseCheck` is the verdict on a dense grid (at least
:data:`DENSE_RATE_HZ` and :data:`DENSE_SAMPLES_PER_SPAN` per knot span, whichever is
denser): the cost there, and for every limit the worst value. Every nearly active local
maximum of the dense grid is then sampled again on a grid 16 times finer over the two
intervals around it, so that a peak between the samples is seen. Where a limit is broken,
the places of those peaks are returned as *hotspots*: normalised times that the problem
adds to its constraint set before the solve continues (``docs/problem.md``,
"Continuous-time guarantee").

The first half of the module is robot-free: it works on arrays of normalised limit values.
The second half runs the check on a problem (:func:`dense_checks`) and merges the hotspots
into its constraint points (:func:`refined_points`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..core.errors import ParapathInputError
from .dynamics import dynamics
from .energy import joint_power, sampled_energy

if TYPE_CHECKING:
    from .trajectory_problem import TrajectoryProblem

__all__ = [
    "DENSE_RATE_HZ",
    "DENSE_RTOL",
    "DENSE_SAMPLES_PER_SPAN",
    "MAX_CONSTRAINT_POINTS",
    "NEAR_ACTIVE",
    "ZOOM_POINTS",
    "DenseCheck",
    "LimitCheck",
    "LimitSeries",
    "dense_checks",
    "dense_grid_size",
    "hotspots",
    "limit_series",
    "peak_windows",
    "refined_points",
    "summarise_limits",
    "worse",
    "zoom_grid",
]

#: The dense grid has at least this many samples per second ...
DENSE_RATE_HZ = 1000.0
#: ... and at least this many per knot span, whichever is denser.
DENSE_SAMPLES_PER_SPAN = 32
#: A limit holds on the dense grid if its worst value exceeds it by at most this fraction.
DENSE_RTOL = 1e-6
#: Local maxima within this fraction of a limit are added to the constraint set when the
#: check fails, so that a peak about to become active is imposed too.
NEAR_ACTIVE = 1e-3
#: Samples of the fine grid laid over each nearly active peak (two dense steps wide): 16x
#: the dense rate there, so the continuous peak is found to (h / 16)^2.
ZOOM_POINTS = 33
#: Most extra constraint points the continuous-time refinement may add.
MAX_CONSTRAINT_POINTS = 2000


def dense_grid_size(duration: float, n_spans: int) -> int:
    """Odd sample count of the dense grid for a trajectory of ``duration`` s.

    The number of intervals is at least ``DENSE_RATE_HZ * duration`` and
    ``DENSE_SAMPLES_PER_SPAN * n_spans``, a multiple of ``n_spans`` (so that every knot is a
    sample) and of 4 (composite Simpson on the grid and on every other sample of it, for
    the quadrature error estimate).
    """
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f"duration = {duration!r} s must be finite and > 0")
    spans = max(int(n_spans), 1)
    need = max(math.ceil(DENSE_RATE_HZ * duration - 1e-9), DENSE_SAMPLES_PER_SPAN * spans)
    per = math.ceil(need / spans)
    while (per * spans) % 4:
        per += 1
    return per * spans + 1


@dataclass(frozen=True)
class LimitSeries:
    """One limit sampled on a grid, as ratios: 1 means at the limit.

    Attributes
    ----------
    name : str
        E.g. ``"torque_max"``, ``"stroke_min"``, ``"jerk"``.
    unit : str
        Unit of ``values`` and ``bound``.
    values : ndarray, shape (k, P, N)
        The limited quantity per joint (k rows), individual and sample.
    bound : ndarray, shape (k,)
        The limit of each row.
    upper : bool
        True for ``values <= bound``, False for ``values >= bound``.
    scale : float
        Normalisation of the excess where a bound is zero (else ``|bound|`` is used).
    """

    name: str
    unit: str
    values: np.ndarray
    bound: np.ndarray
    upper: bool
    scale: float

    def ratios(self) -> np.ndarray:
        """(k, P, N): 1 + excess / |bound| (<= 1 where the limit holds)."""
        b = self.bound[:, None, None]
        s = np.where(np.abs(b) > 0.0, np.abs(b), self.scale)
        excess = (self.values - b) if self.upper else (b - self.values)
        return 1.0 + excess / s


@dataclass(frozen=True)
class LimitCheck:
    """The worst value of one limit on the dense grid.

    Attributes
    ----------
    name, unit : str
    worst : float
        The most critical value on the grid (unit ``unit``).
    limit : float
        The bound it is compared with.
    ratio : float
        1 + excess / |limit|: at most 1 + DENSE_RTOL to pass (worst / limit for a positive
        upper bound).
    joint : int
        1-based joint (crank) of the worst value; 0 for a limit of the whole robot.
    time : float, s
        When it occurs.
    """

    name: str
    unit: str
    worst: float
    limit: float
    ratio: float
    joint: int
    time: float

    @property
    def passed(self) -> bool:
        """The limit holds to DENSE_RTOL."""
        return self.ratio <= 1.0 + DENSE_RTOL

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "worst": self.worst,
            "limit": self.limit,
            "unit": self.unit,
            "ratio": self.ratio,
            "joint": self.joint,
            "time_s": self.time,
            "passed": self.passed,
        }


@dataclass(frozen=True, eq=False)
class DenseCheck:
    """The continuous-time verdict on one design.

    Attributes
    ----------
    n_samples : int
        Dense grid size (uniform over [0, T], both ends included).
    rate_hz : float
        Samples per second of that grid, (N - 1) / T.
    samples_per_span : float
        (N - 1) / (number of knot spans).
    f, energy : float
        Cost and energy on the dense grid (composite Simpson): the reported, true values.
    f_grid : float
        The cost on the problem's own quadrature grid (what the optimiser minimised).
    f_error : float
        Estimated error of ``f``: |f - f_half|, with f_half the cost on every other dense
        sample. An upper bound wherever the error falls at least linearly with h (the
        regularised switches where a drive reverses mid-move: first order; the kinks of |p|
        and max(p, 0): second; smooth integrands: fourth), tested against a 16x finer grid
        for every measure on CaPaMan and the Delta (``tests/test_quadrature.py``).
    assembled : bool
        The mechanism assembles at every dense sample.
    limits : dict of str to LimitCheck
    hotspots : tuple of float
        Normalised times of broken or nearly active local maxima (for refinement).
    """

    n_samples: int
    rate_hz: float
    samples_per_span: float
    f: float
    energy: float
    f_grid: float
    f_error: float
    assembled: bool
    limits: dict[str, LimitCheck]
    hotspots: tuple[float, ...] = field(default=(), repr=False)

    @property
    def passed(self) -> bool:
        """Assembled everywhere and every limit held to DENSE_RTOL."""
        return self.assembled and all(c.passed for c in self.limits.values())

    @property
    def worst_ratio(self) -> float:
        """The largest ratio over all limits (<= 1 + DENSE_RTOL to pass)."""
        return max((c.ratio for c in self.limits.values()), default=0.0)

    @property
    def f_relative_difference(self) -> float:
        """|f_grid - f| / |f|: the quadrature error of the optimiser's grid."""
        return abs(self.f_grid - self.f) / max(abs(self.f), 1e-300)

    def failures(self) -> list[str]:
        """One short phrase per broken limit, e.g. ``"torque_max 1.0007 (crank 2)"``."""
        out = [] if self.assembled else ["assembly lost"]
        out += [
            f"{c.name} {c.ratio:.7g}" + (f" (joint {c.joint})" if c.joint else "")
            for c in self.limits.values()
            if not c.passed
        ]
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record (``result.json``, ``docs/outputs.md``)."""
        return {
            "passed": self.passed,
            "grid": {
                "n_samples": self.n_samples,
                "rate_hz": self.rate_hz,
                "samples_per_span": self.samples_per_span,
                "rule": (
                    f">= {DENSE_RATE_HZ:g} Hz and >= {DENSE_SAMPLES_PER_SPAN} samples per "
                    "knot span"
                ),
            },
            "tolerance": DENSE_RTOL,
            "f": self.f,
            "energy": self.energy,
            "f_error_estimate": self.f_error,
            "f_grid": self.f_grid,
            "f_relative_difference": self.f_relative_difference,
            "assembled": self.assembled,
            "worst_ratio": self.worst_ratio,
            "limits": {k: c.to_dict() for k, c in self.limits.items()},
        }


def summarise_limits(
    series: Sequence[LimitSeries], ok: np.ndarray, times: np.ndarray
) -> list[dict[str, LimitCheck]]:
    """The worst value of every limit for each individual.

    Parameters
    ----------
    series : sequence of LimitSeries
        Values at N samples (any spacing).
    ok : ndarray, shape (P, N), bool
        Assembled samples; others are left out (assembly is checked separately).
    times : ndarray, shape (P, N), s
        The time of each sample.

    Returns
    -------
    list of dict, one per individual
    """
    n_pop, n = ok.shape
    out: list[dict[str, LimitCheck]] = [{} for _ in range(n_pop)]
    for s in series:
        r = np.where(ok[None], s.ratios(), -np.inf)  # (k, P, N)
        flat = r.transpose(1, 0, 2).reshape(n_pop, -1)
        idx = np.argmax(flat, axis=1)
        joint, sample = np.divmod(idx, n)
        for p in range(n_pop):
            j, i = int(joint[p]), int(sample[p])
            ratio = float(flat[p, idx[p]])
            worst = float(s.values[j, p, i]) if math.isfinite(ratio) else math.nan
            out[p][s.name] = LimitCheck(
                name=s.name,
                unit=s.unit,
                worst=worst,
                limit=float(s.bound[j]),
                ratio=ratio if math.isfinite(ratio) else math.nan,
                joint=j + 1 if s.values.shape[0] > 1 else 0,
                time=float(times[p, i]),
            )
    return out


def worse(a: LimitCheck, b: LimitCheck) -> LimitCheck:
    """The more critical of two checks of the same limit (NaN counts as not critical)."""
    if math.isnan(b.ratio):
        return a
    if math.isnan(a.ratio) or b.ratio > a.ratio:
        return b
    return a


def peak_windows(
    series: Sequence[LimitSeries], ok: np.ndarray, near: float = NEAR_ACTIVE
) -> list[np.ndarray]:
    """Sample indices of the nearly active interior local maxima, per individual.

    Parameters
    ----------
    series : sequence of LimitSeries
        On a uniform grid of N samples.
    ok : ndarray, shape (P, N), bool
    near : float
        Local maxima with a ratio above ``1 - near`` are returned.

    Returns
    -------
    list of ndarray of int, one per individual
        Sorted unique indices i (1 <= i <= N - 2): the continuous peak lies in
        [u_{i-1}, u_{i+1}], where :func:`zoom_grid` samples it finely.
    """
    n_pop, _ = ok.shape
    found: list[list[np.ndarray]] = [[] for _ in range(n_pop)]
    for s in series:
        r = np.where(ok[None], s.ratios(), -np.inf)  # (k, P, N)
        mid = r[..., 1:-1]
        is_max = (mid >= r[..., :-2]) & (mid >= r[..., 2:]) & (mid > 1.0 - near)
        _, ps, js = np.nonzero(is_max)
        for p in np.unique(ps):
            found[p].append(js[ps == p] + 1)
    return [np.unique(np.concatenate(f)) if f else np.zeros(0, int) for f in found]


def zoom_grid(indices: np.ndarray, n: int, points: int = ZOOM_POINTS) -> np.ndarray:
    """Fine normalised times around the given samples of a uniform N-grid.

    Returns ``(len(indices), points)``: ``linspace(u_{i-1}, u_{i+1}, points)`` per index
    (points odd, so that u_i itself is included).
    """
    h = 1.0 / (n - 1)
    base = np.asarray(indices, dtype=float)[:, None] * h
    return np.clip(base + np.linspace(-h, h, points)[None, :], 0.0, 1.0)


def hotspots(
    series: Sequence[LimitSeries], ok: np.ndarray, u: np.ndarray, near: float = NEAR_ACTIVE
) -> tuple[float, ...]:
    """Where each zoom window of one individual peaks, for every nearly active limit.

    Parameters
    ----------
    series : sequence of LimitSeries
        Values at the zoom samples of one individual, (k, 1, W * Z).
    ok : ndarray, shape (1, W * Z), bool
    u : ndarray, shape (W, Z)
        The zoom samples (:func:`zoom_grid`).

    Returns
    -------
    tuple of float
        Sorted normalised times: the argmax of each window whose maximum is above
        ``1 - near``, per limit and joint.
    """
    n_win, z = u.shape
    found: set[float] = set()
    for s in series:
        r = np.where(ok[None], s.ratios(), -np.inf).reshape(-1, n_win, z)  # (k, W, Z)
        best = np.argmax(r, axis=-1)
        top = np.take_along_axis(r, best[..., None], axis=-1)[..., 0]
        ks, ws = np.nonzero(top > 1.0 - near)
        found.update(u[ws, best[ks, ws]].tolist())
    return tuple(sorted(found))


# ----------------------------------------------------------------- the check of a problem


def limit_series(problem: TrajectoryProblem, d: dict[str, np.ndarray]) -> list[LimitSeries]:
    """Every per-sample limit of the problem as sampled ratios (:class:`LimitSeries`);
    the singularity bound only where it is active (min_singularity > 0). Via points
    (``over = "some"``) are checked by :func:`_via_checks`."""
    return [
        c.series(d)
        for c in problem.constraints
        if c.over == "every" and (c.name != "singularity" or problem.limits.min_singularity > 0.0)
    ]


def dense_checks(problem: TrajectoryProblem, x: np.ndarray) -> list[DenseCheck]:
    """The continuous-time verdict on a batch of designs (P, n_var), one per design.

    Each design is checked on its own dense grid (designs with the same grid size are
    evaluated together), so a verdict never depends on the rest of the batch.
    """
    x = problem.check_x(x)
    T = x[:, -1]
    if np.any(T <= 0.0):
        raise ParapathInputError(
            f"travel time T = {float(T.min())!r} s must be > 0 for a dense check"
        )
    sizes = np.array([problem.dense_samples(float(t)) for t in T])
    out: list[DenseCheck | None] = [None] * x.shape[0]
    for n in np.unique(sizes):
        rows = np.flatnonzero(sizes == n)
        for i, c in zip(rows, _dense_group(problem, x[rows], int(n)), strict=True):
            out[i] = c
    return out  # type: ignore[return-value]


def _dense_group(problem: TrajectoryProblem, x: np.ndarray, n: int) -> list[DenseCheck]:
    """Dense checks of designs (P, n_var) on one grid of n samples."""
    T = x[:, -1]
    d = dynamics(problem, x, n, singularity=True, extra=False)
    power, tau, ok = joint_power(d)
    measure, act = problem.energy_measure, problem.actuators
    motion = (d["q_dot"], d["q_ddot"])
    energy = sampled_energy(measure, power, tau, T, 0.0, act, motion)
    f = problem.cost(energy, T)
    half = sampled_energy(
        measure,
        power[..., ::2],
        tau[..., ::2],
        T,
        0.0,
        act,
        (motion[0][..., ::2], motion[1][..., ::2]),
    )
    f_err = np.abs(problem.weights[0] * (energy - half) / problem.energy_guess)
    f_grid = problem.evaluate(x).f
    series = limit_series(problem, d)
    u = np.linspace(0.0, 1.0, n)
    worst = summarise_limits(series, ok, u[None, :] * T[:, None])
    windows = peak_windows(series, ok)
    path = problem.path
    spots: list[tuple[float, ...]] = []
    for p in range(x.shape[0]):
        found: set[float] = set(u[~ok[p]][:: max(1, int((~ok[p]).sum()) // 20)].tolist())
        if windows[p].size:
            found.update(_zoom_peaks(problem, x[p : p + 1], windows[p], n, worst[p]))
        if path is not None and path.points.size:
            via = _via_checks(problem, d, p, float(T[p]))
            worst[p].update(via)
            found.update(c.time / T[p] for c in via.values() if c.ratio > 1.0 - NEAR_ACTIVE)
        spots.append(tuple(sorted(found)))
    for p in range(x.shape[0]):
        worst[p].update(_time_checks(problem, float(T[p])))
    assembled = ok.all(axis=-1)
    return [
        DenseCheck(
            n_samples=n,
            rate_hz=float((n - 1) / T[p]),
            samples_per_span=(n - 1) / problem.n_spans,
            f=float(f[p]),
            energy=float(energy[p]),
            f_grid=float(f_grid[p]),
            f_error=float(f_err[p]),
            assembled=bool(np.asarray(assembled)[p]),
            limits=worst[p],
            hotspots=spots[p],
        )
        for p in range(x.shape[0])
    ]


def _zoom_peaks(
    problem: TrajectoryProblem,
    x: np.ndarray,
    windows: np.ndarray,
    n: int,
    worst: dict[str, LimitCheck],
) -> tuple[float, ...]:
    """The continuous peaks of one design (1, n_var): a fine grid over each nearly active
    local maximum of its dense grid (``windows``: sample indices); updates ``worst`` in
    place and returns the hotspots."""
    uz = zoom_grid(windows, n)
    dz = dynamics(problem, x, 0, singularity=True, u=uz.ravel())
    _, _, okz = joint_power(dz)
    sz = limit_series(problem, dz)
    zoomed = summarise_limits(sz, okz, uz.reshape(1, -1) * x[0, -1])[0]
    worst.update({k: worse(v, zoomed[k]) for k, v in worst.items()})
    return hotspots(sz, okz, uz)


def _time_checks(problem: TrajectoryProblem, t: float) -> dict[str, LimitCheck]:
    """The travel time against its bounds."""
    lim = problem.limits
    out = {}
    for name, b, upper in (
        ("time_max", lim.time_max, True),
        ("time_min", lim.time_min, False),
    ):
        ratio = 1.0 + ((t - b) if upper else (b - t)) / b
        out[name] = LimitCheck(name, "s", t, b, ratio, 0, t)
    return out


def _via_checks(
    problem: TrajectoryProblem, d: dict[str, np.ndarray], p: int, T: float
) -> dict[str, LimitCheck]:
    """The closest approach to every via point of design p on a dense evaluation
    (continuous minima already, :func:`.path.path_samples`)."""
    out = {}
    tol = problem.path.via_tolerance if problem.path is not None else math.nan
    for c in problem.constraints:
        if c.over != "some":
            continue
        dist = d[c.key][0, p]
        j = int(np.argmin(dist))
        best = float(dist[j])
        ratio = best / tol
        ok = math.isfinite(ratio)
        out[c.name] = LimitCheck(
            c.name,
            "m",
            best if ok else math.nan,
            tol,
            ratio if ok else math.nan,
            0,
            float(d[f"{c.key}_u"][0, p, j]) * T,
        )
    return out


def refined_points(problem: TrajectoryProblem, points: Sequence[float]) -> tuple[float, ...]:
    """The problem's constraint points with ``points`` (normalised times) added, sorted.

    Points closer than 1e-9 to one already present or to a grid sample are dropped;
    raises ParapathInputError past :data:`MAX_CONSTRAINT_POINTS`.
    """
    have = list(problem.constraint_points)
    grid = np.linspace(0.0, 1.0, problem.n_grid)
    for u in sorted(float(v) for v in points):
        near_grid = np.min(np.abs(grid - u)) < 1e-9
        if not near_grid and all(abs(u - h) >= 1e-9 for h in have):
            have.append(u)
    if len(have) > MAX_CONSTRAINT_POINTS:
        raise ParapathInputError(
            f"{len(have)} constraint points exceed the maximum of "
            f"{MAX_CONSTRAINT_POINTS}; raise samples_per_span instead"
        )
    return tuple(sorted(have))
