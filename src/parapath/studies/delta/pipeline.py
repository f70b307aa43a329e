"""The Delta cycle study: solve out and back for each weighting, the front, one folder.

:func:`run_delta_study` solves the outbound and the return move of the Adept cycle
(:func:`.settings.study_problem`, :func:`parapath.problem.return_problem`) for every
weighting of :data:`.settings.STUDY_WEIGHTS`, each move by its own optimiser run. Without
friction the efforts are invariant under time reversal (``docs/robots.md``, section 5), so
the reversed optimum of one move is a design of the other with the same cost, energy, time
and peaks: the better of the two runs is kept for both moves (:func:`reversed_result`) and
the cycle is symmetric. The energy-time front is NSGA-II's on the outbound move, doubled for
the cycle by the same symmetry. Everything is written into one folder, assembled under a
temporary name and renamed into place at the end (``docs/outputs.md``), so an interrupted or
failed run leaves nothing behind.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ...optimizers import ParetoResult, Result, pareto
from ...problem import TrajectoryProblem, cycle_summary, return_problem
from ..common import run_record, solve, write_guess_folder, write_result_folder
from .cases import (
    PARETO_COLUMNS,
    DeltaCase,
    DeltaStudyRun,
    Move,
    case_folder,
    case_label,
    case_row,
    cycles_csv,
    cycles_markdown,
    pareto_rows,
    reversed_result,
    table_csv,
)
from .settings import STUDY_WEIGHTS, DeltaStudySettings, settings_command, study_problem

__all__ = ["run_delta_study"]


def _solve_case(weights: tuple[float, float], st: DeltaStudySettings, progress: bool) -> DeltaCase:
    out_problem = study_problem(weights)
    problems: dict[Move, TrajectoryProblem] = {
        "out": out_problem,
        "back": return_problem(out_problem),
    }
    own: dict[Move, Result] = {}
    for name, problem in problems.items():
        own[name] = solve(problem, st, progress=progress)
    a, b = own["out"], own["back"]
    # Feasible on the dense grid first, then the lower f; a tie keeps the outbound run.
    kept: Move = "back" if (not b.feasible, b.f) < (not a.feasible, a.f) else "out"
    other: Move = "back" if kept == "out" else "out"
    moves = {kept: own[kept], other: reversed_result(own[kept], problems[other], source=kept)}
    return DeltaCase(
        weights=weights,
        out=moves["out"],
        back=moves["back"],
        kept=kept,
        own_f={k: float(v.f) for k, v in own.items()},
        summary=cycle_summary([moves["out"], moves["back"]]),
    )


def run_delta_study(
    out_dir: str | Path = "results/delta",
    settings: DeltaStudySettings | None = None,
    *,
    progress: bool = False,
    log: Callable[[str], None] | None = None,
    force: bool = False,
) -> DeltaStudyRun:
    """Solve the Delta cycle for every study weighting and write the folder ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Destination folder (replaced as a whole when the run succeeds).
    settings : DeltaStudySettings, optional
    progress : bool
        Show progress lines while optimising.
    log : callable, optional
        Receives one-line status messages.
    force : bool
        Write into a folder that holds files parapath did not write, keeping them
        (``docs/outputs.md``, "Output folders").

    Returns
    -------
    DeltaStudyRun
    """
    from ...reporting.files import atomic_write_text
    from ...reporting.folders import check_output_dir, output_files, staged_output_dir
    from ...reporting.outputs import write_json
    from .report import write_figures_and_report

    st = settings or DeltaStudySettings()
    check_output_dir(out_dir, force=force)  # before the work, not after it
    say = log or (lambda msg: None)
    t0 = time.perf_counter()
    cases: list[DeltaCase] = []
    for w in STUDY_WEIGHTS:
        case = _solve_case(w, st, progress)
        cases.append(case)
        say(f"{case_label(w):16s} {case.summary.line()}; kept the {case.kept} run")
    front = _study_front(st, cases, progress)
    say(
        f"Pareto front ({front.settings['method']}, outbound move): "
        f"{len(front.energy)} non-dominated points"
    )
    rows = [case_row(c) for c in cases]
    guess_problem = study_problem(STUDY_WEIGHTS[0])

    files: list[Path] = []
    with staged_output_dir(out_dir, force=force) as tmp:
        atomic_write_text(tmp / "cycles.csv", cycles_csv(rows))
        atomic_write_text(tmp / "cycles.md", cycles_markdown(rows, st))
        atomic_write_text(tmp / "pareto.csv", table_csv(PARETO_COLUMNS, pareto_rows(front)))
        for case in cases:
            for name, res in case.moves.items():
                write_result_folder(tmp / case_folder(case.weights) / name, res)
        write_guess_folder(tmp / "guess", guess_problem)
        write_json(tmp / "run.json", _run_json(st, cases, front))
        wall = time.perf_counter() - t0
        write_figures_and_report(
            tmp, cases=cases, rows=rows, front=front, settings=st, wall_time=wall
        )
        files = output_files(tmp)
    out = Path(out_dir)
    return DeltaStudyRun(
        out_dir=out,
        settings=st,
        cases=cases,
        pareto=front,
        rows=rows,
        wall_time=time.perf_counter() - t0,
        files=[out / f for f in files],
    )


def _study_front(st: DeltaStudySettings, cases: list[DeltaCase], progress: bool) -> ParetoResult:
    """The outbound move's energy-time front, seeded with the cases' outbound optima."""
    return pareto(
        study_problem(STUDY_WEIGHTS[0]),
        seed=st.seed,
        method=st.pareto_method,  # type: ignore[arg-type]
        n_points=st.pareto_points,
        pop_size=st.pareto_pop,
        generations=st.pareto_generations,
        seeds_x=np.vstack([c.out.x for c in cases]),
        progress=progress,
    )


def _run_json(st: DeltaStudySettings, cases: list[DeltaCase], front: ParetoResult) -> dict:
    """The study's ``run.json`` record: settings, how to reproduce, the cases and the front."""
    return run_record(
        "parapath delta",
        st,
        reproduce=settings_command(st),
        cases=[
            {
                "weights": list(c.weights),
                "folder": case_folder(c.weights),
                "kept": c.kept,
                "own_f": c.own_f,
                "cycle": c.summary.to_dict(),
            }
            for c in cases
        ],
        pareto={
            "move": "out",
            "cycle_rule": "cycle = 2 x the outbound move (time-reversal symmetry)",
            "energy_j": front.energy,
            "time_s": front.time,
            "settings": front.settings,
            "n_evaluations": front.n_evaluations,
        },
    )
