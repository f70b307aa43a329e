"""The resolution levels around a solve: the coarse start (docs/optimizers.md, 2.1).

A problem with coarser nested spline spaces is solved there first, each finer level from
the coarser optimum carried over exactly (knot insertion), last at its own n_ctrl.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .base import EvaluationCounter

__all__ = ["COARSE_MIN_N_CTRL", "carry", "coarse_levels", "coarse_start", "level_record"]

#: The local phase: (counter, start, smoothing schedule, settings) -> (x, message, KKT).
LocalPhase = Callable[[EvaluationCounter, np.ndarray, Any, dict], tuple[np.ndarray, str, Any]]

#: Coarse-to-fine start (hybrid and slsqp, unless ``refine = "off"``): a problem whose span
#: count halves to a level of at least COARSE_MIN_N_CTRL control points is solved there
#: first (the global phase, the smoothing schedule), then at each finer level from the
#: coarser optimum carried over exactly (knot insertion), last at its own n_ctrl. Measured
#: (docs/optimizers.md, 2.1): paper n_ctrl 50 from 27, f 0.79997 against 0.80211 direct,
#: 5.8 against 9.1 CPU-s; torque_limits n_ctrl 32 from 11 and 18, f 0.59067 against
#: 0.59074, 9.9 against 16.4 CPU-s. Table 2's n_ctrl 8 has no coarser level.
COARSE_MIN_N_CTRL = 8


def level_record(problem: Any, f: float, kkt: float | None, counter: EvaluationCounter) -> dict:
    """One resolution level of ``settings["coarse_start"]`` or ``settings["refinement"]``."""
    return {
        "n_ctrl": int(problem.n_ctrl),
        "n_var": int(problem.n_var),
        "f": f,
        "first_order_optimality": kkt,
        "n_evaluations": counter.n_evaluations,
    }


def coarse_levels(problem: Any, opts: dict[str, Any]) -> tuple[int, ...]:
    """The coarser control-point counts to solve first, coarsest first: the span count
    halved while it is even and the level keeps at least COARSE_MIN_N_CTRL points (nested
    spaces); none with ``refine = "off"`` or for a problem without ``at_n_ctrl`` and
    ``refine_design``."""
    if opts.get("refine") == "off" or not all(
        hasattr(problem, a) for a in ("at_n_ctrl", "refine_design", "n_spans", "n_ctrl")
    ):
        return ()
    spans, offset = int(problem.n_spans), int(problem.n_ctrl) - int(problem.n_spans)
    levels: list[int] = []
    while spans % 2 == 0 and spans // 2 + offset >= COARSE_MIN_N_CTRL:
        spans //= 2
        levels.insert(0, spans + offset)
    return tuple(levels)


def coarse_start(
    counter: EvaluationCounter,
    given: Any,
    x: np.ndarray,
    levels: tuple[int, ...],
    schedule: tuple,
    settings: dict[str, Any],
    local: LocalPhase,
) -> tuple[np.ndarray, bool]:
    """Solve the coarse levels (the counter is on the coarsest, x its start) by ``local``
    (the local phase, ``api._local``), each from the coarser optimum carried over by knot
    insertion; returns the last optimum carried over to ``given`` and whether a stop was
    requested."""
    record: list[dict[str, Any]] = []
    settings["coarse_start"] = {
        "rule": "span count halved while even and >= "
        f"{COARSE_MIN_N_CTRL} control points; each level from the coarser optimum",
        "levels": record,
    }
    stage = schedule
    for i, _ in enumerate(levels):
        if i > 0:
            fine, x = counter.problem.refine_design(x, levels[i])  # type: ignore[attr-defined]
            counter.switch_problem(fine)
        counter.phase = f"n_ctrl {levels[i]}"
        x, _, kkt = local(counter, x, stage, {})
        f = float(counter.problem.evaluate(np.atleast_2d(x)).f[0])
        record.append(level_record(counter.problem, f, kkt, counter))
        stage = ((schedule[-1][0], 25),) if schedule else ((0.0, 25),)
        if counter.stop_requested or counter.remaining <= 0:
            return carry(counter, given, x), True
    return carry(counter, given, x), False


def carry(counter: EvaluationCounter, given: Any, x: np.ndarray) -> np.ndarray:
    """x of the counter's problem carried over to ``given`` (the counter then on it)."""
    problem = counter.problem
    if problem is given:
        return x
    _, x_given = problem.refine_design(x, int(given.n_ctrl))  # type: ignore[attr-defined]
    counter.switch_problem(given)
    counter.phase = "local"
    return np.clip(x_given, given.lower, given.upper)
