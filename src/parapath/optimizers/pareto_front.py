"""The energy-time front: :func:`pareto` and its :class:`ParetoResult`.

Two methods (``PARETO_METHODS``): an epsilon-constraint continuation in T, each point a
fixed-T :func:`parapath.optimizers.minimize` warm-started from its neighbour
(:mod:`parapath.optimizers.front`), and NSGA-II (pymoo) over the whole design space; both
dense-check the reported points (``docs/optimizers.md``, section 6).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from ..core.errors import ParapathInputError
from ..core.validation import LIMITS, check_int, check_seed
from .api import _check_problem, _progress_display, one_blas_thread
from .base import EvaluationCounter, History, OptimizationProblem, Progress, package_versions
from .front import continuation_front
from .global_search import run_pymoo

__all__ = ["PARETO_METHODS", "ParetoResult", "non_dominated", "pareto"]


@dataclass(frozen=True, eq=False)
class ParetoResult:
    """Non-dominated feasible designs in (E, T).

    Attributes
    ----------
    x : ndarray (n, n_var)
    energy, time : ndarray (n,)
        Sorted by increasing time.
    n_evaluations : int
    wall_time : float, s
    seed : int
    settings : dict
    versions : dict
    first_order_optimality : ndarray (n,) or None
        Continuation: the KKT residual of each point's fixed-T problem (NaN if not
        computed); None for NSGA-II.
    """

    x: np.ndarray
    energy: np.ndarray
    time: np.ndarray
    n_evaluations: int
    wall_time: float
    seed: int
    settings: dict[str, Any]
    history: History
    versions: dict[str, str] = field(default_factory=package_versions)
    problem: Any = None
    first_order_optimality: np.ndarray | None = None

    def distance(self, energy: float, time: float) -> float:
        """Normalised distance of a point (E, T) to the front's piecewise-linear hull.

        Energy and time are scaled by the front's ranges; 0 means on the front, negative
        values (returned as 0) would mean the point dominates it.
        """
        e_span = max(float(np.ptp(self.energy)), 1e-300)
        t_span = max(float(np.ptp(self.time)), 1e-300)
        pts = np.column_stack([self.time / t_span, self.energy / e_span])
        q = np.array([time / t_span, energy / e_span])
        if len(pts) == 1:
            return float(np.linalg.norm(pts[0] - q))
        a, b = pts[:-1], pts[1:]
        ab = b - a
        t = np.clip(((q - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-300), 0.0, 1.0)
        d = np.linalg.norm(a + t[:, None] * ab - q, axis=1)
        return float(d.min())


def _bounds(key: str) -> tuple[int, int, str]:
    lo, hi, why = LIMITS[key]
    return int(lo), int(hi), why


def _check_seeds_x(problem: OptimizationProblem, seeds_x: Any) -> np.ndarray:
    """Extra starting designs: a real, finite (k, n_var) array, k <= 10000."""
    from ..core.validation import check_design_array

    arr = check_design_array(seeds_x, problem.n_var, "seeds_x")
    if arr.shape[0] > LIMITS["pop_size"][1]:
        raise ParapathInputError(f"seeds_x has {arr.shape[0]} rows; at most 10000 are used")
    return arr


def non_dominated(energy: np.ndarray, time: np.ndarray) -> np.ndarray:
    """Boolean mask of the points not dominated in (energy, time) (both minimised)."""
    e = np.asarray(energy, float)
    t = np.asarray(time, float)
    dom = (e[None, :] <= e[:, None]) & (t[None, :] <= t[:, None])
    strict = (e[None, :] < e[:, None]) | (t[None, :] < t[:, None])
    return ~np.any(dom & strict, axis=1)


def _dense_front(
    problem: Any, xs: np.ndarray, energy: np.ndarray, time: np.ndarray
) -> tuple[np.ndarray, dict[str, Any]]:
    """The non-dominated designs that pass the dense check (mask), and a record of it.

    The front of the sampled archive is checked on the dense grid; a design that fails is
    dropped and the front of the rest is checked again, until every member passes. The
    members' energies become their dense-grid values (``energy`` is updated in place).
    """
    n = len(xs)
    if not hasattr(problem, "dense_checks"):
        return non_dominated(energy, time), {"checked": 0, "rejected": 0}
    checked = np.zeros(n, bool)
    rejected = np.zeros(n, bool)
    keep = np.zeros(n, bool)
    worst = 0.0
    while True:
        alive = np.flatnonzero(~rejected)
        keep[:] = False
        keep[alive] = non_dominated(energy[alive], time[alive])
        new = np.flatnonzero(keep & ~checked)
        if new.size == 0:
            break
        for start in range(0, new.size, 64):
            chunk = new[start : start + 64]
            for i, c in zip(chunk, problem.dense_checks(xs[chunk]), strict=True):
                energy[i] = c.energy
                checked[i] = True
                rejected[i] = not c.passed
                if c.passed:
                    worst = max(worst, c.worst_ratio)
    return keep, {
        "checked": int(checked.sum()),
        "rejected": int(rejected.sum()),
        "worst_ratio_of_members": worst,
        "rule": "members hold every limit on the dense grid; energies are dense-grid values",
    }


#: Fronts :func:`pareto` computes: epsilon-constraint continuation in T (default), NSGA-II.
PARETO_METHODS: tuple[str, ...] = ("continuation", "nsga2")


@one_blas_thread()
def pareto(
    problem: OptimizationProblem,
    *,
    method: Literal["continuation", "nsga2"] = "continuation",
    seed: int = 0,
    n_points: int = 12,
    pop_size: int = 60,
    generations: int = 80,
    seeds_x: np.ndarray | None = None,
    n_starts: int = 3,
    progress: bool = False,
    callback: Callable[[Progress], bool | None] | None = None,
) -> ParetoResult:
    """The energy-time trade-off under the problem's constraints.

    Parameters
    ----------
    problem : OptimizationProblem
        Its ``evaluate`` must return ``energy`` and ``time``; ``continuation`` also needs
        ``with_weights`` (``TrajectoryProblem`` has it).
    method : {"continuation", "nsga2"}
        ``continuation`` (default): the minimum-time and minimum-energy designs, then the
        energy minimised at ``n_points`` travel times between them, each solve warm-started
        from its neighbour (:mod:`parapath.optimizers.front`); every point is a KKT point
        of the fixed-T problem (``ParetoResult.first_order_optimality``). ``nsga2``:
        pymoo's NSGA-II (``pop_size`` x ``generations``).
    seed : int
    n_points : int
        Travel times of the continuation (2 to 200; both ends included).
    pop_size, generations : int
        NSGA-II settings (pop 60 x 80 generations by default).
    seeds_x : ndarray (k, n_var), optional
        Extra starting designs (e.g. the weighted optima): NSGA-II's initial population,
        or extra starts of the continuation at the T nearest to theirs.
    n_starts : int
        ``continuation``: hybrid solves for each end (seeds ``seed``, ``seed + 1``, ...), the
        best kept (1 to 20). A problem with several local optima (the Delta's keep-out box:
        4.41 J, 4.27 J and 6.50 J at 1 s from seeds 0, 1 and 2) needs more than one; a start
        that wins over the neighbour's optimum is carried to the shorter T by a backward
        sweep. 1 where the problem is known to have one optimum per T.

    Returns
    -------
    ParetoResult
        The feasible non-dominated set, sorted by time.
    """
    _check_problem(problem, "pareto")
    if not isinstance(method, str) or method not in PARETO_METHODS:
        raise ParapathInputError(
            f"pareto method = {method!r} is not known; use one of: {', '.join(PARETO_METHODS)}"
        )
    seed = check_seed(seed)  # parapath.core.validation: one-line errors with the ranges
    pop_size = check_int("pop_size", pop_size, *_bounds("pop_size"))
    generations = check_int("generations", generations, *_bounds("generations"))
    n_points = check_int("n_points", n_points, 2, 200, "each point is one local solve")
    n_starts = check_int("n_starts", n_starts, 1, 20, "each is one hybrid solve per end")
    if seeds_x is not None:
        seeds_x = _check_seeds_x(problem, seeds_x)
    if method == "continuation":
        return _continuation_pareto(problem, seed, n_points, n_starts, seeds_x, progress, callback)
    with _progress_display(progress, "pareto") as show:
        counter = EvaluationCounter(problem, callback=callback, on_record=show)
        counter.phase = "nsga2"
        archive: list[np.ndarray] = []
        base_eval = counter.evaluate

        def archived(x: np.ndarray, *, sample_constraints: bool = False):
            archive.append(np.atleast_2d(np.asarray(x, float)).copy())
            return base_eval(x, sample_constraints=sample_constraints)

        counter.evaluate = archived  # type: ignore[method-assign]
        extra = seeds_x
        out = run_pymoo(
            counter, "nsga2", seed=seed, n_gen=generations, pop_size=pop_size, extra_starts=extra
        )
    xs = np.vstack(archive) if archive else np.zeros((0, problem.n_var))
    ev = problem.evaluate(xs)
    feas = np.asarray(ev.cv) <= 0.0
    xs, e, t = xs[feas], np.asarray(ev.energy)[feas], np.asarray(ev.time)[feas]
    # Drop duplicates, then keep the non-dominated designs that hold on the dense grid.
    _, idx = np.unique(np.round(np.column_stack([e, t]), 12), axis=0, return_index=True)
    xs, e, t = xs[idx], e[idx], t[idx]
    keep, dense_record = _dense_front(problem, xs, e, t)
    xs, e, t = xs[keep], e[keep], t[keep]
    order = np.argsort(t, kind="stable")
    return ParetoResult(
        x=xs[order],
        energy=e[order],
        time=t[order],
        n_evaluations=counter.n_evaluations,
        wall_time=counter.wall_time,
        seed=int(seed),
        settings={
            "method": "NSGA-II (pymoo)",
            **out.settings,
            "generations": generations,
            "continuous_time": dense_record,
        },
        history=counter.history(),
        versions=package_versions(),
        problem=problem,
    )


def _continuation_pareto(
    problem: OptimizationProblem,
    seed: int,
    n_points: int,
    n_starts: int,
    seeds_x: np.ndarray | None,
    progress: bool,
    callback: Callable[[Progress], bool | None] | None,
) -> ParetoResult:
    """:func:`pareto` by epsilon-constraint continuation (``front.continuation_front``)."""
    with _progress_display(progress, "pareto") as show:

        def both(info: Progress) -> bool | None:
            if show is not None:
                show(info)
            return None if callback is None else callback(info)

        xs, kkts, probs, record, counter = continuation_front(
            problem,
            seed=seed,
            n_points=n_points,
            seeds_x=seeds_x,
            callback=both,
            n_starts=n_starts,
        )
    energy, time, passed = [], [], []
    for x, prob in zip(xs, probs, strict=True):
        ev = prob.evaluate(np.atleast_2d(x))
        dense = prob.dense_check(x) if hasattr(prob, "dense_check") else None
        energy.append(float(ev.energy[0]) if dense is None else float(dense.energy))
        time.append(float(ev.time[0]))
        passed.append(bool(ev.cv[0] <= 1e-9) if dense is None else bool(dense.passed))
    e, t = np.array(energy), np.array(time)
    ok = np.array(passed, dtype=bool)
    keep = np.zeros(len(xs), bool)
    if ok.any():
        idx = np.flatnonzero(ok)
        keep[idx] = non_dominated(e[idx], t[idx])
    order = [i for i in np.argsort(t, kind="stable") if keep[i]]
    record["rejected"] = {
        "dense_check_failed": int((~ok).sum()),
        "dominated": int((ok & ~keep).sum()),
    }
    return ParetoResult(
        x=np.array([xs[i] for i in order]).reshape(-1, problem.n_var),
        energy=e[order],
        time=t[order],
        n_evaluations=counter.n_evaluations,
        wall_time=counter.wall_time,
        seed=int(seed),
        settings=record,
        history=counter.history(),
        versions=package_versions(),
        problem=problem,
        first_order_optimality=np.array(
            [np.nan if kkts[i] is None else kkts[i] for i in order], dtype=float
        ),
    )
