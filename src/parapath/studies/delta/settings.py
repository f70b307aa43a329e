"""Settings of the Delta cycle study, its task and the command that reproduces a run."""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from typing import Any

from ...problem import TrajectoryProblem
from ..common import StudySettings

__all__ = [
    "DELTA_CYCLE_CONFIG",
    "QUICK_SETTINGS",
    "STUDY_WEIGHTS",
    "DeltaStudySettings",
    "settings_command",
    "study_problem",
]

#: The outbound move of the Adept cycle, exactly ``examples/delta_pick_place.toml`` (a test
#: compares the two problems), held here so that the command runs from an installed package.
DELTA_CYCLE_CONFIG: dict[str, Any] = {
    "robot": {"kind": "delta"},
    "task": {
        "position_start_mm": [-152.5, 0.0, -1100.0],
        "position_end_mm": [152.5, 0.0, -1100.0],
    },
    "objective": {"weights": [0.2, 0.8], "energy_measure": "absolute"},
    "time": {"guess_s": 0.5, "min_s": 0.1, "max_s": 1.0},
    "path": {
        "keep_out_mm": [[-127.5, -200.0, -1300.0], [127.5, 200.0, -1080.0]],
        "keep_out_margin_mm": 5.0,
    },
}

#: The weightings (w1, w2) of the study, from the energy-optimal end (1, 0): T then sits at
#: its 1 s upper bound) to the example's time-heavy (0.2, 0.8). The time-optimal end (0, 1)
#: is left out: without torque limits it drives T to its 0.1 s lower bound with any shape,
#: so its energy is undetermined (docs/delta.md, "The cycle study").
STUDY_WEIGHTS: tuple[tuple[float, float], ...] = ((1.0, 0.0), (0.8, 0.2), (0.5, 0.5), (0.2, 0.8))


def study_problem(weights: tuple[float, float] = (0.2, 0.8)) -> TrajectoryProblem:
    """The outbound move of the cycle with the given weighting (w1, w2)."""
    from ...config import problem_from_config
    from ...core.validation import check_weights

    w = check_weights(weights)
    cfg = copy.deepcopy(DELTA_CYCLE_CONFIG)
    problem = problem_from_config(cfg)[0]
    return dataclasses.replace(problem, weights=w)


@dataclass(frozen=True)
class DeltaStudySettings(StudySettings):
    """Settings of a cycle-study run: :class:`~parapath.studies.common.StudySettings`, with

    Attributes
    ----------
    budget : int or None
        Evaluation budget per move (default 2000; None: the method's own, about 3000-8000
        evaluations and 2-4 times the run time).
    """

    budget: int | None = 2000


#: Settings ``parapath delta --quick`` changes (for tests and smoke runs: a few seconds).
#: The quick front is NSGA-II's: the continuation solves each point to first-order
#: optimality on the numpy kernel (the Delta's path keep-out), 25 CPU-s for 4 points
#: against 2 for the small NSGA-II run (measured 2026-12-21, after the keep-out minima's
#: vertex step; 100 CPU-s before it).
QUICK_SETTINGS: dict[str, Any] = {
    "budget": 300,
    "pareto_method": "nsga2",
    "pareto_pop": 16,
    "pareto_generations": 6,
    "pareto_points": 4,
}


def settings_command(st: DeltaStudySettings) -> str:
    """The command that reproduces a run with these settings."""
    cli = f"parapath delta --seed {st.seed} --method {st.method}"
    pareto = (st.pareto_method, st.pareto_pop, st.pareto_generations, st.pareto_points)
    for flag, ref in (
        ("", DeltaStudySettings()),
        (" --quick", DeltaStudySettings(**QUICK_SETTINGS)),
    ):
        if st.budget is not None and pareto == (
            ref.pareto_method,
            ref.pareto_pop,
            ref.pareto_generations,
            ref.pareto_points,
        ):
            budget = "" if st.budget == ref.budget else f" --budget {st.budget}"
            return cli + budget + flag
    return f"python -c 'import parapath.studies.delta as d; d.run_delta_study(\"OUT\", d.{st!r})'"
