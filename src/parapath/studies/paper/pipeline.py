"""Reproduction of the paper's Section 5: Table 2, Figures 5-10, and what it did not show.

:func:`reproduce_paper` solves the example for the three weightings with the paper preset
(``mean_absolute_power``) and again with ``absolute``, and writes the tables, figures,
trajectory files, result records and a self-contained HTML report into one folder. The
folder is assembled under a temporary name and renamed into place at the end, so an
interrupted or failed run leaves nothing behind.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ...config import PAPER_WEIGHTS, paper_problem
from ...optimizers import ParetoResult, Result, minimize, pareto
from ...problem import EnergyMeasure, TrajectoryProblem
from ...verification.physics import CheckResult, run_checks
from ..common import (
    kernel_threads,
    run_record,
    solve,
    write_guess_folder,
    write_result_folder,
)
from .published import PAPER_E0, PAPER_T0, PAPER_TABLE2
from .settings import PaperSettings

if TYPE_CHECKING:
    from ...reporting.worker import Worker

__all__ = [
    "TABLE2_COLUMNS",
    "PaperRun",
    "case_folder",
    "reproduce_paper",
    "table2_csv",
    "table2_markdown",
]

TABLE2_COLUMNS = (
    "energy_measure",
    "w1",
    "w2",
    "f_initial",
    "f_optimum",
    "energy_initial",
    "energy_optimum",
    "energy_unit",
    "time_initial_s",
    "time_optimum_s",
    "f_index_pct",
    "energy_index_pct",
    "time_index_pct",
)

MEASURES = (EnergyMeasure.MEAN_ABSOLUTE_POWER, EnergyMeasure.ABSOLUTE)
#: The case of Figs. 5-10 and of the front: the paper preset, (w1, w2) = (0.8, 0.2).
MAIN_CASE = (EnergyMeasure.MEAN_ABSOLUTE_POWER.value, PAPER_WEIGHTS[0])


@dataclass(frozen=True, eq=False)
class PaperRun:
    """What :func:`reproduce_paper` computed and where it wrote it."""

    out_dir: Path
    results: dict[tuple[str, tuple[float, float]], Result]
    rows: list[dict[str, Any]]
    pareto: ParetoResult
    gaot: Result
    checks: list[CheckResult]
    wall_time: float
    files: list[Path] = field(default_factory=list)


def case_folder(measure: str, weights: tuple[float, float]) -> str:
    """Folder name of one case, e.g. ``mean_absolute_power_w1_0.80_w2_0.20``."""
    return f"{measure}_w1_{weights[0]:.2f}_w2_{weights[1]:.2f}"


def _index(initial: float, optimum: float) -> float:
    """The paper's performance index: improvement relative to the initial value, %."""
    return 100.0 * (initial - optimum) / initial


def _row(problem: TrajectoryProblem, res: Result) -> dict[str, Any]:
    e0, t0 = problem.energy_guess, problem.time_guess
    return {
        "energy_measure": problem.energy_measure.value,
        "w1": problem.weights[0],
        "w2": problem.weights[1],
        "f_initial": 1.0,
        "f_optimum": res.f,
        "energy_initial": e0,
        "energy_optimum": res.energy,
        "energy_unit": problem.energy_unit,
        "time_initial_s": t0,
        "time_optimum_s": res.time,
        "f_index_pct": _index(1.0, res.f),
        "energy_index_pct": _index(e0, res.energy),
        "time_index_pct": _index(t0, res.time),
    }


def table2_csv(rows: list[dict[str, Any]]) -> str:
    """table2.csv text."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=TABLE2_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (repr(float(v)) if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def table2_markdown(rows: list[dict[str, Any]]) -> str:
    """table2.md: our results beside the paper's printed Table 2, with the caveats."""
    lines = [
        "# Table 2: the paper's values and parapath's",
        "",
        "Performance indices as the paper defines them: improvement relative to the initial",
        "(guess) value, in per cent; negative means the quantity increased.",
        "",
        "| weighting (w1, w2) | source | f | E | E unit | E/E0 | T [s] | f index | E index "
        "| T index |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for w, (f, e, t) in PAPER_TABLE2.items():
        lines.append(
            f'| ({w[0]}, {w[1]}) | paper (printed) | {f:.2f} | {e:.2f} | "Nm/s^2" | '
            f"{e / PAPER_E0:.3f} | {t:.1f} | {_index(1.0, f):.1f} % | "
            f"{_index(PAPER_E0, e):.1f} % | {_index(PAPER_T0, t):.1f} % |"
        )
        for r in rows:
            if (r["w1"], r["w2"]) != w:
                continue
            lines.append(
                f"| ({w[0]}, {w[1]}) | parapath, {r['energy_measure']} | {r['f_optimum']:.4f} | "
                f"{r['energy_optimum']:.5g} | {r['energy_unit']} | "
                f"{r['energy_optimum'] / r['energy_initial']:.3f} | "
                f"{r['time_optimum_s']:.4f} | {r['f_index_pct']:.1f} % | "
                f"{r['energy_index_pct']:.1f} % | {r['time_index_pct']:.1f} % |"
            )
    lines += [
        "",
        "## What can and cannot be compared",
        "",
        "- The paper publishes no masses or inertias (paper-notes section 6); parapath uses",
        "  documented estimates (`parapath/robots/capaman/data/capaman.toml`). Absolute",
        "  energies therefore",
        '  differ from the paper\'s (whose unit is printed as "Nm/s^2"); compare E/E0, the',
        "  performance indices and which time bound is active.",
        "- Eq. (9) taken literally (`net`) is the same for every rest-to-rest trajectory",
        "  between the same endpoints (work-energy theorem), so it cannot be what the paper",
        "  minimised. Its Table 2 energies scale as 1/T, which is what the mean absolute",
        "  actuator power gives for a gravity-dominated robot: the paper preset",
        "  `mean_absolute_power` reproduces the pattern (T at 3 s, near 2 s and at 1 s).",
        "- With `absolute` (actuator work in J, the physically meaningful default) the energy",
        "  hardly depends on T, so every weighting drives T to its lower bound: a different",
        "  answer from the paper's, and a finding rather than a bug.",
        "- With mean power, E ~ e (T0/T) E0 and the optimum is T* = T0 sqrt(w1 e / w2),",
        "  clipped to [1, 3] s. For (0.5, 0.5) the model's optimum sits at 1.962 s rather",
        "  than 2.0 s: the optimiser lowers the shape factor e to about 0.978, and at the",
        "  optimal shape e grows slightly with T (the inertial share), which gives",
        "  T* = T0 sqrt(w1 (e - T e') / w2) (docs/problem.md, section 12).",
        "",
    ]
    return "\n".join(lines)


def reproduce_paper(
    out_dir: str | Path = "results/paper",
    settings: PaperSettings | None = None,
    *,
    progress: bool = False,
    log: Callable[[str], None] | None = None,
    force: bool = False,
) -> PaperRun:
    """Solve the paper's example and write every output into ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Destination folder (replaced as a whole when the run succeeds).
    settings : PaperSettings, optional
    progress : bool
        Show progress lines while optimising.
    log : callable, optional
        Receives one-line status messages.
    force : bool
        Write into a folder that holds files parapath did not write, keeping them
        (``docs/outputs.md``, "Output folders").
    """
    from ...reporting.folders import check_output_dir, output_files, staged_output_dir
    from ...reporting.worker import Worker

    st = settings or PaperSettings()
    check_output_dir(out_dir, force=force)  # before the work, not after it
    say = log or (lambda msg: None)
    t0 = time.perf_counter()
    # The worker process draws the figures and runs the checks while this one optimises
    # (reporting.worker); it writes into the staging folder, and is stopped before the
    # folder is removed on an error.
    with (
        staged_output_dir(out_dir, force=force) as tmp,
        Worker() as worker,
        kernel_threads(1) if worker.forked else contextlib.nullcontext(),
    ):
        try:
            run = _compute(tmp, worker, st, progress=progress, say=say)
            # report.html in the worker while this process writes the tables and records.
            report_job = worker.submit(
                _write_figures_and_report,
                tmp,
                results=run.results,
                rows=run.rows,
                pareto=run.pareto,
                gaot=run.gaot,
                checks=run.checks,
                settings=st,
                wall_time=time.perf_counter() - t0,
                table2_md=table2_markdown(run.rows),
            )
            _write_records(tmp, run, st)
            report_job.result()
            worker.close()
        finally:
            _DRAWN.pop(str(tmp), None)  # drawn here (no worker process) but not reported
        files = output_files(tmp)
    out = Path(out_dir)
    return dataclasses.replace(
        run,
        out_dir=out,
        wall_time=time.perf_counter() - t0,
        files=[out / f for f in files],
    )


def _compute(
    tmp: Path,
    worker: Worker,
    st: PaperSettings,
    *,
    progress: bool,
    say: Callable[[str], None],
) -> PaperRun:
    """Every number of the run (``out_dir`` the staging folder ``tmp``, no files yet).

    This process solves Table 2's cases (the front starts from the paper preset's), the
    GAOT comparison and the front; the worker runs the checks, imports the plotting modules
    and draws Figs. 5-10 once the main case is solved. No case is solved in the worker: its
    first solve loads every kernel from numba's cache again (0.6 s there, against 0.16 s
    for the same case here), which made it the slower of the two processes.
    """
    problems = {(m.value, w): paper_problem(w, m) for m in MEASURES for w in PAPER_WEIGHTS}
    main_problem = problems[MAIN_CASE]
    if worker.forked:  # on a cold cache, half of the first compile in the worker
        _compile_first(main_problem, worker, say)
    checks_job = worker.submit(_checks, main_problem.robot, st.seed, st.mujoco)
    worker.submit(_prepare_plotting)
    results = {MAIN_CASE: solve(main_problem, st, progress=progress)}
    say(_case_line(main_problem, results[MAIN_CASE]))
    motion_job = worker.submit(
        _motion_figures,
        tmp,
        main_problem.robot,
        motion_states(main_problem, main_problem.x_guess),
        motion_states(main_problem, results[MAIN_CASE].x),
    )
    for case, problem in problems.items():
        if case not in results:
            results[case] = solve(problem, st, progress=progress)
            say(_case_line(problem, results[case]))
    gaot = minimize(
        main_problem,
        "gaot",
        seed=st.seed,
        options={"generations": st.gaot_generations},
        progress=progress,
    )
    if gaot.interrupted:  # a Ctrl-C in one optimisation stops the whole run
        raise KeyboardInterrupt
    say(
        f"gaot (the paper's GA as published), w = (0.8, 0.2): f = {gaot.f:.4f}, "
        f"{gaot.n_evaluations} evaluations"
    )
    front = _front(main_problem, results, st, progress)
    say(f"Pareto front ({front.settings['method']}): {len(front.energy)} non-dominated points")
    results = {case: results[case] for case in problems}  # Table 2's order
    checks = checks_job.result()
    say("verification: " + ", ".join(f"{c.name} {c.value:.1e}" for c in checks))
    motion_job.result()  # its error, if any, here (the figures stay in the worker)
    return PaperRun(
        out_dir=tmp,
        results=results,
        rows=[_row(problems[case], res) for case, res in results.items()],
        pareto=front,
        gaot=gaot,
        checks=checks,
        wall_time=0.0,
    )


def _front(
    problem: TrajectoryProblem,
    results: dict[tuple[str, tuple[float, float]], Result],
    st: PaperSettings,
    progress: bool,
) -> ParetoResult:
    """The energy-time front of the main problem, started from the paper preset's optima."""
    seeds = np.vstack(
        [results[(EnergyMeasure.MEAN_ABSOLUTE_POWER.value, w)].x for w in PAPER_WEIGHTS]
    )
    return pareto(
        problem,
        method=st.pareto_method,  # type: ignore[arg-type]
        seed=st.seed,
        n_points=st.pareto_points,
        pop_size=st.pareto_pop,
        generations=st.pareto_generations,
        seeds_x=seeds,
        # One hybrid solve per end: seeds 0-3 give the same ends (minimum energy 0.06271349 W
        # at T = 3 s, minimum time T = 1 s, to 8 decimals), and Table 2's optima seed the
        # continuation too.
        n_starts=1,
        progress=progress,
    )


def _write_records(tmp: Path, run: PaperRun, st: PaperSettings) -> None:
    """table2.csv, table2.md, the case and guess folders and run.json into ``tmp``."""
    from ...reporting.files import atomic_write_text
    from ...reporting.outputs import result_to_dict, write_json

    atomic_write_text(tmp / "table2.csv", table2_csv(run.rows))
    atomic_write_text(tmp / "table2.md", table2_markdown(run.rows))
    for (measure_name, w), res in run.results.items():
        write_result_folder(tmp / case_folder(measure_name, w), res)
    write_guess_folder(tmp / "guess", run.results[MAIN_CASE].problem)
    gaot, front = run.gaot, run.pareto
    write_json(
        tmp / "run.json",
        run_record(
            "parapath paper",
            st,
            gaot=result_to_dict(gaot)["result"] | {"n_evaluations": gaot.n_evaluations},
            pareto={
                "energy": front.energy,
                "time_s": front.time,
                "settings": front.settings,
                "n_evaluations": front.n_evaluations,
            },
            checks=[
                {"name": c.name, "value": c.value, "tolerance": c.tolerance} for c in run.checks
            ],
        ),
    )


def motion_states(problem: TrajectoryProblem, x: np.ndarray) -> dict[str, np.ndarray]:
    """What the motion figures show of one design: :meth:`TrajectoryProblem.states` on 401
    samples (t (N,) s; q ... tau (N, n) SI) and the platform centre ``xyz`` (N, 3), m."""
    st = problem.states(x, 401)
    st["xyz"] = problem.robot.platform_pose(st["q"])[0]
    return st


# The jobs of the worker process (reporting.worker): plotting is imported there only, so
# this process never loads matplotlib or plotly.


def _case_line(problem: TrajectoryProblem, res: Result) -> str:
    """The progress line of one weighted case."""
    w = problem.weights
    return (
        f"{problem.energy_measure.value:20s} w = ({w[0]:.1f}, {w[1]:.1f}): f = {res.f:.4f}, "
        f"E = {res.energy:.5g} {problem.energy_unit}, T = {res.time:.3f} s, "
        f"{res.n_evaluations} evaluations, {res.wall_time:.2f} s"
    )


def _compile_shared_blocks() -> bool:
    """On a cold numba cache, compile the kernel's robot-independent blocks for the paper
    problem while the main process compiles CaPaMan's state loop, which it calls first: it
    then loads them from the cache (:meth:`parapath.kernels.CompiledKernel.shared_blocks`;
    about 4 s of a first run). Returns whether it compiled; nothing on a warm cache."""
    from ...problem.compiled_eval import choose_kernel, run_compiled

    problem = paper_problem(MAIN_CASE[1], MAIN_CASE[0])
    kernel = choose_kernel(problem)[1]
    if kernel is None:
        return False
    x = np.atleast_2d(problem.x_guess)
    with kernel_threads(1):
        r, _ = run_compiled(problem, kernel.shared_blocks(), x, problem.n_grid, False, 0.0)
    return bool(r["compiled"])


def _compile_first(problem: TrajectoryProblem, worker: Worker, say: Callable[[str], None]) -> None:
    """On a cold numba cache, the main process's part of the first compile: the robot's
    state loop alone (the worker's stencil needs it in the cache), then the serial driver
    (one evaluation of the guess), then it waits for the worker's part (:func:`_compile_ahead`,
    submitted here) instead of compiling the same functions again. Nothing on a warm cache,
    in either process (the worker's check of its own took 0.3 s of its time)."""
    kernel = problem.compiled_kernel
    if kernel is None or kernel.drivers.block_cached(kernel.consts):
        return
    ahead = worker.submit(_compile_ahead)
    say("first run: compiling the kernels (numba keeps them in its cache for the next runs)")
    if not kernel.drivers.compile_block(kernel.consts):
        return
    with kernel_threads(1):
        problem.evaluate(np.atleast_2d(problem.x_guess))
    ahead.result()


#: How long the worker waits for the main process's state loop in numba's cache, s.
_BLOCK_WAIT_S = 300.0


def _compile_ahead() -> bool:
    """On a cold numba cache, compile in the worker what the main process's first solve
    would compile after the robot's state loop: the kernel's robot-independent blocks
    (:func:`_compile_shared_blocks`), the chain of the exact derivatives
    (``band_gradient``, ``band_rows``: robot-independent, so at once) and, as soon as the
    main process has the state loop in the cache (:meth:`parapath.kernels.driver.Drivers.
    compile_block`), the robot's derivative stencil. The main process then loads them from
    the cache. Returns whether it compiled; nothing on a warm cache."""
    from ...problem.compiled_eval import choose_kernel

    if not _compile_shared_blocks():
        return False
    problem = paper_problem(MAIN_CASE[1], MAIN_CASE[0])
    kernel = choose_kernel(problem)[1]
    if kernel is None:
        return False
    x = np.atleast_2d(problem.x_guess)
    try:
        _compile_derivatives(problem, kernel, x)
    except Exception:  # a speed-up lost, never a result: the main process compiles them
        return False
    return True


def _compile_derivatives(problem: TrajectoryProblem, kernel: Any, x: np.ndarray) -> None:
    """The chain of the exact derivatives at once, the stencil once the state loop is in
    numba's cache (:func:`_compile_ahead`)."""
    from ...problem.linearisation import linearise

    with kernel_threads(1):
        # The chain on the numpy kernel's partials: the same argument types as the
        # compiled kernel's (fresh arrays; the basis is the same), no state loop needed.
        reference = dataclasses.replace(problem, kernel="numpy")
        reference.objective_gradient(x[0])
        reference.constraint_jacobian(x[0])
        deadline = time.monotonic() + _BLOCK_WAIT_S
        while not kernel.drivers.block_cached(kernel.consts):
            if time.monotonic() > deadline:  # no state loop in the cache: the main one compiles
                return
            time.sleep(0.05)
        linearise(problem, x)  # the stencil, with the state loop from the cache


def _checks(robot: Any, seed: int, mujoco: bool) -> list[CheckResult]:
    """The physics checks of the robot."""
    return run_checks(robot, seed=seed, mujoco=mujoco)


#: Figs. 5-10 drawn by :func:`_motion_figures`, by staging folder, until the report takes
#: them: they stay in the process that drew them, so that this one never unpickles (and so
#: imports) the plotting modules.
_DRAWN: dict[str, Any] = {}


def _prepare_plotting() -> None:
    """Import the plotting modules (matplotlib, plotly: about 1 s) before they are needed."""
    from . import report  # noqa: F401


def _motion_figures(out: Path, *args: Any) -> None:
    """:func:`.report.motion_figures`, kept for :func:`_write_figures_and_report`."""
    from . import report

    _DRAWN[str(out)] = report.motion_figures(out, *args)


def _write_figures_and_report(out: Path, **kwargs: Any) -> list[Path]:
    """:func:`.report.write_figures_and_report`, with the motion figures drawn before."""
    from . import report

    return report.write_figures_and_report(out, motion=_DRAWN.pop(str(out), None), **kwargs)
