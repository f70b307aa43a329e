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


def continuation_front(
    problem: OptimizationProblem,
    *,
    seed: int,
    n_points: int,
    seeds_x: np.ndarray | None,
    callback: Any,
) -> tuple[list[np.ndarray], list[float | None], list[Any], dict[str, Any], EvaluationCounter]:
    """The designs of the front, their first-order optimality, the problems they belong to
    (fixed at their T), a settings record and the counter (evaluations, history).

    ``seeds_x`` (k, n_var): extra starts; each is tried at the T nearest to its own and kept
    where its polish ends lower.
    """
    from .api import SMOOTHING_SCHEDULE, _continuous_time, _local, minimize

    e_problem = energy_problem(problem, (1.0, 0.0))
    t_problem = energy_problem(problem, (0.0, 1.0))
    if e_problem is None or t_problem is None:
        raise TypeError("the continuation front needs a problem with with_weights()")
    fastest = minimize(t_problem, "hybrid", seed=seed, callback=callback)
    thriftiest = minimize(e_problem, "hybrid", seed=seed, callback=callback)
    t_lo, t_hi = float(fastest.time), float(thriftiest.time)
    counter = EvaluationCounter(e_problem, callback=callback)
    counter.n_evaluations = fastest.n_evaluations + thriftiest.n_evaluations
    counter.phase = "front"
    final = ((SMOOTHING_SCHEDULE[-1][0], 25),)
    if t_hi <= t_lo * (1.0 + 1e-9):
        times = np.array([t_lo])
    else:
        times = np.linspace(t_lo, t_hi, max(2, int(n_points)))
    extra = np.zeros((0, problem.n_var)) if seeds_x is None else np.atleast_2d(seeds_x)
    xs: list[np.ndarray] = []
    kkts: list[float | None] = []
    probs: list[Any] = []
    x_prev = np.asarray(fastest.x, dtype=float)
    for i, t in enumerate(times):
        fixed = FixedTime(e_problem, float(t))
        counter.switch_problem(fixed)
        starts = [x_prev.copy()]
        if i == len(times) - 1:
            starts.append(np.asarray(thriftiest.x, dtype=float))
        near = [s for s in extra if np.argmin(np.abs(times - s[-1])) == i]
        starts += [np.array(s, dtype=float) for s in near]
        best: tuple[bool, float, np.ndarray, float | None, Any] = (
            True,
            np.inf,
            x_prev,
            None,
            fixed,
        )
        for x0 in starts:
            x0 = np.clip(x0, fixed.lower, fixed.upper)
            x, message, kkt = _local(counter, x0, final, {})
            x, message, kkt = _continuous_time(counter, x, message, kkt, {}, {})
            here = counter.problem  # refined by the continuous-time check, at T
            ev = here.evaluate(np.atleast_2d(x))
            key = (float(ev.cv[0]) > 1e-9, float(ev.f[0]))
            if key < (best[0], best[1]):
                best = (key[0], key[1], x, kkt, here)
            if counter.stop_requested:
                break
        xs.append(best[2])
        kkts.append(best[3])
        probs.append(best[4])
        x_prev = best[2]
        counter.record()
        if counter.stop_requested:
            break
    record = {
        "method": "epsilon-constraint continuation in T",
        "ends": "minimum time (weights (0, 1)) and minimum energy (weights (1, 0)) by hybrid",
        "n_points": len(times),
        "times_s": times.tolist(),
        "start": "the neighbouring (shorter T) optimum with T moved, and the given seeds",
        "local": "SLSQP at the final smoothing to first-order optimality, then the dense check",
        "fastest_message": fastest.message,
        "thriftiest_message": thriftiest.message,
    }
    return xs, kkts, probs, record, counter
