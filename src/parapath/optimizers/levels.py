"""The resolution levels around a solve (docs/optimizers.md, 2.1).

The coarse start: a problem with coarser nested spline spaces is solved there first, each
finer level from the coarser optimum carried over exactly (knot insertion), last at its own
n_ctrl. The refinement ladder after a solve: the finer control-point counts, given or
chosen here (the automatic ladder of minimum time at default settings), and its grid.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from ..core.validation import METHOD_OPTIONS
from .base import EvaluationCounter

__all__ = [
    "AUTO_SAMPLES_PER_SPAN",
    "AUTO_SPAN_FACTORS",
    "AUTO_STALL_WINDOW",
    "COARSE_MIN_N_CTRL",
    "REFINE_RTOL",
    "auto_grid",
    "auto_ladder_follows",
    "carry",
    "coarse_levels",
    "coarse_start",
    "level_record",
    "refinement_ladder",
]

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

#: Automatic refinement of the spline (a problem whose ``auto_refine`` is true, option
#: ``refine = "auto"``): the span count is multiplied by each of AUTO_SPAN_FACTORS in turn
#: (nested spaces: knot insertion carries the design over exactly; from the default 8
#: control points, 4 spans: 12 and 28) while f improves by more than REFINE_RTOL
#: (relative). Measured on benchmarks/bench_time_optimal.py (12 cases, docs/time_optimal.md):
#: the old ladder 8 -> 12 -> 20 -> 36 met the targets (T <= 1.001x TOPP-RA's retiming of the
#: found path) at 20 in 11 of 12 cases (2/1.2x: 1.0012) and spent 4-30 CPU-s at 36 (median
#: 8.8 s); 24 spans end within 1.0003x in all 12 at a third of the cost.
REFINE_RTOL = 1e-4
AUTO_SPAN_FACTORS = (2, 3)
#: The automatic ladder's finer levels sample AUTO_SAMPLES_PER_SPAN per knot span (the
#: problem's samples_per_span if lower): SLSQP's QP costs O(rows x n_var^2) a step and a
#: minimum-time optimum has hundreds of torque rows within 1e-6 of the limit, so 25 per
#: span (601 samples at 28 control points, 8,099 rows) made the QP 92 % of the solve.
#: Between the samples the continuous-time check imposes every peak (docs/problem.md), so
#: the limits hold on the dense grid as before; measured: the same T to 1e-6 relative in
#: 12 of 12 cases, half the CPU time.
AUTO_SAMPLES_PER_SPAN = 8
#: The polish's stall window on the automatic ladder's finer levels (api.STALL_WINDOW
#: elsewhere): there a polish run that stalls (degenerate active set: more rows at the
#: limit than variables) spent 50 iterations of 0.1-0.2 CPU-s at a constant T before
#: the continuous-time rounds, which then converge in a few iterations.
AUTO_STALL_WINDOW = 10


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


def refinement_ladder(problem: Any, opts: dict[str, Any]) -> tuple[tuple[int, ...], bool]:
    """The control-point counts to refine through, and whether to stop on no improvement."""
    choice = opts.get("refine", "auto")
    if not hasattr(problem, "refine_design") or choice == "off":
        return (), False
    n = int(problem.n_ctrl)
    if choice == "auto":
        if not getattr(problem, "auto_refine", False):
            return (), False
        ladder = []
        for factor in AUTO_SPAN_FACTORS:
            n = factor * (n - 4) + 4  # a multiple of the spans: the coarse knots stay knots
            ladder.append(n)
        return tuple(ladder), True
    return tuple(c for c in choice if c > n), False


def auto_ladder_follows(problem: Any, method: str, opts: dict[str, Any]) -> bool:
    """Whether the automatic ladder refines the solve (then the continuous-time check of
    docs/problem.md runs at its last level only: the finer levels start from a coarser
    optimum on its samples, and the last one imposes every peak between them; measured on
    bench_time_optimal.py's 12 cases: the same T to 1e-6 relative, about 20 % less CPU)."""
    if "refine" not in METHOD_OPTIONS[method]:
        return False
    ladder, until_flat = refinement_ladder(problem, opts)
    return bool(ladder) and until_flat


def auto_grid(problem: Any) -> Any:
    """The problem on the automatic ladder's grid: AUTO_SAMPLES_PER_SPAN per span (n_samples
    then follows the spans), unchanged if it samples no more densely or has no such field."""
    sps = getattr(problem, "samples_per_span", None)
    fields = {f.name for f in dataclasses.fields(problem)} if _is_instance(problem) else set()
    if not {"samples_per_span", "n_samples"} <= fields or not isinstance(sps, int):
        return problem
    if sps <= AUTO_SAMPLES_PER_SPAN:
        return problem
    return dataclasses.replace(problem, samples_per_span=AUTO_SAMPLES_PER_SPAN, n_samples=None)


def _is_instance(obj: Any) -> bool:
    """Whether obj is a dataclass instance (not a dataclass type)."""
    return dataclasses.is_dataclass(obj) and not isinstance(obj, type)
