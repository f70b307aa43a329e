"""The energy-time front by epsilon-constraint continuation in the travel time T.

The front's ends are the minimum-time design (weights (0, 1)) and the minimum-energy design
(weights (1, 0)), each by :func:`~.api.minimize`. Between them, the energy is minimised at
fixed travel times T_1 < ... < T_k (T fixed by its bounds: :class:`FixedTime`), each solve
starting from its neighbour's optimum with T moved (a short SLSQP polish to first-order
optimality, no global phase), then checked on the dense grid like every
:func:`~.api.minimize` result. Each point is a KKT point of "min E subject to the limits
and T = T_i", so it is on the front up to the local phase's tolerance. Docs:
``docs/optimizers.md``, section "pareto".
"""

from __future__ import annotations

import dataclasses
import inspect
from typing import Any

import numpy as np

from .base import EvaluationCounter, OptimizationProblem

__all__ = ["FixedTime", "continuation_front", "energy_problem"]


class FixedTime:
    """A problem with its travel time (the last design variable) fixed by its bounds.

    Everything else is the wrapped problem's: ``evaluate`` (with ``smoothing`` and
    ``n_samples`` if it takes them), the exact derivatives, the dense check; ``refined``
    returns the refined problem fixed at the same T.
    """

    def __init__(self, problem: Any, duration: float) -> None:
        self.inner = problem
        self.duration = float(duration)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    @property
    def n_var(self) -> int:
        return int(self.inner.n_var)

    @property
    def lower(self) -> np.ndarray:
        lo = np.array(self.inner.lower, dtype=float)
        lo[-1] = self.duration
        return lo

    @property
    def upper(self) -> np.ndarray:
        hi = np.array(self.inner.upper, dtype=float)
        hi[-1] = self.duration
        return hi

    @property
    def x_guess(self) -> np.ndarray:
        x = np.array(self.inner.x_guess, dtype=float)
        x[-1] = self.duration
        return x

    def evaluate(self, x: np.ndarray, **kwargs: Any) -> Any:
        return self.inner.evaluate(x, **kwargs)

    def refined(self, points: Any) -> FixedTime:
        return FixedTime(self.inner.refined(points), self.duration)


def takes_smoothing(problem: Any) -> bool:
    """Whether ``problem.evaluate`` (of the wrapped problem, for :class:`FixedTime`) takes
    a ``smoothing`` keyword."""
    target = problem.inner if isinstance(problem, FixedTime) else problem
    try:
        return "smoothing" in inspect.signature(target.evaluate).parameters
    except (TypeError, ValueError):
        return False


def energy_problem(problem: Any, weights: tuple[float, float]) -> Any:
    """The problem with another weighting: ``with_weights`` if it has one, else a dataclass
    copy with ``weights`` replaced; None if neither applies."""
    if hasattr(problem, "with_weights"):
        return problem.with_weights(weights)
    if dataclasses.is_dataclass(problem) and "weights" in {
        f.name for f in dataclasses.fields(problem)
    }:
        return dataclasses.replace(problem, weights=weights)  # type: ignore[type-var]
    return None


#: A polish from another start replaces a front point only when it lowers its energy by
#: more than this (relative): below it, the two are the same optimum up to the local phase's
#: tolerance, and the backward sweep stops there (:func:`continuation_front`).
BRANCH_RTOL = 1e-6


@dataclasses.dataclass
class _Point:
    """One front point: its key (violated, f), design, first-order optimality, problem."""

    key: tuple[bool, float]
    x: np.ndarray
    kkt: float | None
    problem: Any


def _lower(a: tuple[bool, float], b: tuple[bool, float]) -> bool:
    """Whether key ``a`` beats key ``b``: feasible first, then f lower by BRANCH_RTOL."""
    if a[0] != b[0]:
        return not a[0]
    return a[1] < b[1] - BRANCH_RTOL * max(abs(b[1]), 1e-300)


def _best_end(problem: Any, seed: int, n_starts: int, callback: Any) -> tuple[Any, int]:
    """The best (feasible first, then lowest f) of ``n_starts`` hybrid solves of
    ``problem`` from seeds ``seed``, ``seed + 1``, ...; and their evaluations."""
    from .api import minimize

    runs = [minimize(problem, "hybrid", seed=seed + k, callback=callback) for k in range(n_starts)]
    best = min(runs, key=lambda r: (not r.feasible, r.f))
    return best, sum(r.n_evaluations for r in runs)


class _Sweeps:
    """The fixed-T polishes of the front through one counter (:func:`continuation_front`)."""

    def __init__(self, counter: EvaluationCounter, e_problem: Any, times: np.ndarray) -> None:
        from .api import SMOOTHING_SCHEDULE

        self.counter, self.e_problem, self.times = counter, e_problem, times
        self.final = ((SMOOTHING_SCHEDULE[-1][0], 25),)

    def polish(self, i: int, x0: np.ndarray) -> _Point:
        """The energy minimised at T = times[i] from x0 (T moved), then the dense check."""
        from .api import _continuous_time, _local

        fixed = FixedTime(self.e_problem, float(self.times[i]))
        self.counter.switch_problem(fixed)
        x0 = np.clip(x0, fixed.lower, fixed.upper)
        x, message, kkt = _local(self.counter, x0, self.final, {})
        x, message, kkt = _continuous_time(self.counter, x, message, kkt, {}, {})
        here = self.counter.problem  # refined by the continuous-time check, at T
        ev = here.evaluate(np.atleast_2d(x))
        return _Point((float(ev.cv[0]) > 1e-9, float(ev.f[0])), x, kkt, here)

    def forward(
        self, x_fast: np.ndarray, x_thrift: np.ndarray, extra: np.ndarray
    ) -> tuple[list[_Point], list[int]]:
        """Each T from its shorter neighbour's optimum, the ``extra`` rows at the T nearest
        to theirs and ``x_thrift`` at the last: the points, and the T indices where a start
        other than the neighbour's won."""
        times, counter = self.times, self.counter
        points: list[_Point] = []
        branch_starts: list[int] = []
        x_prev = np.asarray(x_fast, dtype=float)
        for i in range(len(times)):
            others = [np.asarray(x_thrift, dtype=float)] if i == len(times) - 1 else []
            others += [
                np.array(s, dtype=float) for s in extra if np.argmin(np.abs(times - s[-1])) == i
            ]
            best = self.polish(i, x_prev)
            for x0 in others:
                if counter.stop_requested:
                    break
                cand = self.polish(i, x0)
                if _lower(cand.key, best.key):
                    best = cand
                    if not branch_starts or branch_starts[-1] != i:
                        branch_starts.append(i)
            points.append(best)
            x_prev = best.x
            counter.record()
            if counter.stop_requested:
                break
        return points, branch_starts

    def backward(self, points: list[_Point], branch_starts: list[int]) -> int:
        """From each winning start (the longest T first) down to the shorter T while the
        polish from the longer neighbour lowers the point; replaces ``points`` in place and
        returns how many it replaced."""
        improved = 0
        for i in reversed(branch_starts):
            for j in range(i - 1, -1, -1):
                if self.counter.stop_requested or points[j + 1].x.shape != points[j].x.shape:
                    break
                cand = self.polish(j, points[j + 1].x)
                if not _lower(cand.key, points[j].key):
                    break  # the two branches meet here
                points[j] = cand
                improved += 1
                self.counter.record()
        return improved


def continuation_front(
    problem: OptimizationProblem,
    *,
    seed: int,
    n_points: int,
    seeds_x: np.ndarray | None,
    callback: Any,
    n_starts: int = 1,
) -> tuple[list[np.ndarray], list[float | None], list[Any], dict[str, Any], EvaluationCounter]:
    """The designs of the front, their first-order optimality, the problems they belong to
    (fixed at their T), a settings record and the counter (evaluations, history).

    The ends are the best of ``n_starts`` hybrid solves each (seeds ``seed``, ``seed + 1``,
    ...). The forward sweep polishes each T from its shorter neighbour's optimum;
    ``seeds_x`` (k, n_var) are extra starts, each tried at the T nearest to its own, and the
    minimum-energy end is one at the longest T. Where a start other than the neighbour's
    wins (another branch of a multimodal problem), a backward sweep carries it to the
    shorter T while it lowers their energy by more than :data:`BRANCH_RTOL`.
    """
    e_problem = energy_problem(problem, (1.0, 0.0))
    t_problem = energy_problem(problem, (0.0, 1.0))
    if e_problem is None or t_problem is None:
        raise TypeError("the continuation front needs a problem with with_weights()")
    fastest, n_fast = _best_end(t_problem, seed, n_starts, callback)
    thriftiest, n_thrift = _best_end(e_problem, seed, n_starts, callback)
    t_lo, t_hi = float(fastest.time), float(thriftiest.time)
    counter = EvaluationCounter(e_problem, callback=callback)
    counter.n_evaluations = n_fast + n_thrift
    counter.phase = "front"
    if t_hi <= t_lo * (1.0 + 1e-9):
        times = np.array([t_lo])
    else:
        times = np.linspace(t_lo, t_hi, max(2, int(n_points)))
    extra = np.zeros((0, problem.n_var)) if seeds_x is None else np.atleast_2d(seeds_x)
    sweeps = _Sweeps(counter, e_problem, times)
    points, branch_starts = sweeps.forward(fastest.x, thriftiest.x, extra)
    improved = sweeps.backward(points, branch_starts)
    record = {
        "method": "epsilon-constraint continuation in T",
        "ends": (
            "minimum time (weights (0, 1)) and minimum energy (weights (1, 0)), each the best "
            f"of {n_starts} hybrid solve(s) from seeds {seed}..{seed + n_starts - 1}"
        ),
        "n_starts": int(n_starts),
        "n_points": len(times),
        "times_s": times.tolist(),
        "start": (
            "the neighbouring (shorter T) optimum with T moved, the given seeds, and the "
            "minimum-energy end at the longest T; a backward sweep from a start that wins"
        ),
        "backward_improved": improved,
        "local": "SLSQP at the final smoothing to first-order optimality, then the dense check",
        "fastest_message": fastest.message,
        "thriftiest_message": thriftiest.message,
    }
    xs, kkts, probs = ([getattr(p, k) for p in points] for k in ("x", "kkt", "problem"))
    return xs, kkts, probs, record, counter
