"""The commands that solve and write a folder: ``optimize``, ``pareto``, ``paper``,
``delta``, ``sweep``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..core.errors import ParapathInputError
from .common import (
    _OPTIMIZE_FILES,
    _PARETO_FILES,
    EXIT_INTERRUPTED,
    EXIT_OS_ERROR,
    EXIT_RUNS_FAILED,
    EXIT_TERMINATED,
    _console,
    _effort_unit,
    _Infeasible,
    _interactive,
    _one_blas_thread,
    _optimizer_budget,
    _signal_name,
    _table,
)

if TYPE_CHECKING:
    from ..optimizers.base import Result
    from ..problem import TrajectoryProblem


@_one_blas_thread
def _cmd_optimize(args: argparse.Namespace) -> int:
    from ..config import load_config
    from ..optimizers import METHODS, minimize
    from ..reporting.folders import check_not_interrupted, check_output_dir, staged_output_dir
    from ..reporting.outputs import result_to_dict, write_json, write_trajectory_csv

    problem, cfg = load_config(args.config)
    dest = args.out or Path("results") / Path(args.config).stem
    keep = (args.config,)
    writes: tuple[str, ...] = _OPTIMIZE_FILES
    if args.report:
        from ..reporting.result_report import REPORT_FILES

        writes = (*writes, *REPORT_FILES)
    out = check_output_dir(dest, force=args.force, keep=keep, writes=writes)
    method = args.method or cfg.method
    if method not in METHODS:
        raise ParapathInputError(
            f"--method {method!r} is not known; use one of: {', '.join(METHODS)}"
        )
    seed = cfg.seed if args.seed is None else args.seed
    options = cfg.options
    _check_method_options(method, options)
    res = minimize(
        problem,
        method,  # type: ignore[arg-type]
        seed=seed,
        budget=_optimizer_budget(args, cfg),
        progress=_interactive(args),
        options=options or None,
    )
    check_not_interrupted()
    if res.interrupted:
        raise KeyboardInterrupt
    with staged_output_dir(out, force=args.force, keep=keep) as tmp:
        write_trajectory_csv(tmp / "trajectory.csv", problem, res.x)
        write_json(tmp / "result.json", result_to_dict(res))
        if args.report:
            from ..reporting.result_report import write_result_report

            write_result_report(tmp, problem, res, title=f"{method} on {args.config}")
    con = _console()
    dense = res.dense_check
    rows = _optimize_rows(problem, res)
    if not args.quiet:  # --quiet: nothing on stdout (errors and infeasibility on stderr)
        con.print(_table(f"{method} on {args.config}", ("quantity", "value"), rows))
        if res.stopped_early:
            con.print(f"stopped early ({res.message}): saved the best design found so far")
        con.print(
            f"wrote {out}/trajectory.csv and {out}/result.json"
            + (f" and {out}/report.html" if args.report else "")
        )
    if not res.feasible:
        bad = ", ".join(f"{k} {v:.3g}" for k, v in res.violations.items() if v > 0)
        if dense is not None and not bad:
            bad = "between the samples: " + ", ".join(dense.failures())
        raise _Infeasible(
            f"the best design found violates the constraints ({bad or f'cv {res.cv:.3g}'}); "
            f"it was written to {out} for inspection: relax the limits or raise --budget"
        )
    return 0


def _check_method_options(method: str, options: dict[str, Any]) -> None:
    """Raise naming the config key if an ``[optimizer]`` option is bad or unused by ``method``."""
    from ..core.validation import METHOD_OPTIONS, check_options

    for key in options:
        try:
            check_options(method, {key: options[key]})
        except ParapathInputError as exc:
            if key in METHOD_OPTIONS[method]:
                raise ParapathInputError(f"config 'optimizer.{key}': {exc}") from None
            users = ", ".join(m for m, keys in METHOD_OPTIONS.items() if key in keys)
            raise ParapathInputError(
                f"config 'optimizer.{key}' is not used by method {method!r}: remove it, or "
                f"choose a method that uses it ({users})"
            ) from None


def _optimize_rows(problem: TrajectoryProblem, res: Result) -> list[tuple[str, str]]:
    """The (quantity, value) rows of the ``optimize`` summary table."""
    dense = res.dense_check
    if res.feasible:
        status = "feasible"
    elif dense is not None:
        status = "INFEASIBLE (" + ", ".join(dense.failures()) + " on the dense grid)"
    else:
        status = f"INFEASIBLE (violation {res.cv:.3g})"
    rows = [
        ("f", f"{res.f:.6f}"),
        ("E", f"{res.energy:.6g} {problem.energy_unit} (E0 = {problem.energy_guess:.6g})"),
        ("T", f"{res.time:.4f} s (T0 = {problem.time_guess:g})"),
        ("status", status + (", stopped early" if res.stopped_early else "")),
        ("evaluations", str(res.n_evaluations)),
        ("wall time", f"{res.wall_time:.2f} s"),
    ]
    if res.first_order_optimality is not None:
        rows.append(("first-order optimality", f"{res.first_order_optimality:.1e}"))
    peaks = problem.evaluate(res.x).peak_torque[0]
    rows += [
        (f"peak effort, {j.label}", f"{p:.4g} {_effort_unit(j)}")
        for j, p in zip(problem.robot.actuated, peaks, strict=True)
    ]
    if dense is not None:
        rows.append(
            (
                "dense check",
                f"{'PASS' if dense.passed else 'FAIL'}: {dense.n_samples} samples "
                f"({dense.rate_hz:.0f} Hz), worst limit ratio {dense.worst_ratio:.7f}, "
                f"f on the optimiser's grid {dense.f_grid:.6f}",
            )
        )
    return rows


@_one_blas_thread
def _cmd_pareto(args: argparse.Namespace) -> int:
    from ..config import load_config
    from ..optimizers import pareto
    from ..reporting.figures import pareto_figure, save_figure
    from ..reporting.folders import check_not_interrupted, check_output_dir, staged_output_dir
    from ..reporting.outputs import write_json

    problem, cfg = load_config(args.config)
    dest = args.out or Path("results") / f"{Path(args.config).stem}_pareto"
    keep = (args.config,)
    out = check_output_dir(dest, force=args.force, keep=keep, writes=_PARETO_FILES)
    seed = cfg.seed if args.seed is None else args.seed
    front = pareto(
        problem,
        method=args.method,
        seed=seed,
        n_points=args.points,
        n_starts=args.starts,
        pop_size=args.pop,
        generations=args.generations,
        progress=_interactive(args),
    )
    check_not_interrupted()
    if len(front.energy) == 0:
        more = (
            f"raise --pop (now {args.pop}) and --generations (now {args.generations})"
            if args.method == "nsga2"
            else "check the time bounds"
        )
        raise _Infeasible(
            f"{args.method} found no feasible design (nothing was written): relax the limits "
            f"in the config or {more}"
        )
    import csv

    with staged_output_dir(out, force=args.force, keep=keep) as tmp:
        with (tmp / "pareto.csv").open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(
                [
                    "time_s",
                    f"energy_{problem.energy_unit}",
                    *[f"x{i}" for i in range(problem.n_var)],
                ]
            )
            for t, e, x in zip(front.time, front.energy, front.x, strict=True):
                w.writerow([repr(float(t)), repr(float(e)), *(repr(float(v)) for v in x)])
        write_json(
            tmp / "pareto.json",
            {
                "energy": front.energy,
                "energy_measure": problem.energy_measure.value,
                "energy_unit": problem.energy_unit,
                "time_s": front.time,
                "x": front.x,
                "seed": seed,
                "first_order_optimality": front.first_order_optimality,
                "settings": front.settings,
                "versions": front.versions,
            },
        )
        fig = pareto_figure(
            front.energy,
            front.time,
            energy_label=f"E, {problem.energy_measure.value} [{problem.energy_unit}]",
            guess=(problem.energy_guess, problem.time_guess),
        )
        save_figure(fig, tmp / "pareto.png")
    _console().print(
        f"{len(front.energy)} non-dominated points, T in [{front.time.min():.3f}, "
        f"{front.time.max():.3f}] s; wrote {out}/pareto.csv, pareto.json, pareto.png"
    )
    return 0


def _cmd_paper(args: argparse.Namespace) -> int:
    from ..studies.paper import pipeline
    from ..studies.paper.settings import QUICK_SETTINGS, PaperSettings

    quick: dict[str, Any] = dict(QUICK_SETTINGS) if args.quick else {}
    st = PaperSettings(seed=args.seed, method=args.method, budget=args.budget, **quick)
    con = _console()
    log = None if args.quiet else (lambda msg: con.print(msg, soft_wrap=True))
    run = pipeline.reproduce_paper(
        args.out, st, progress=_interactive(args), log=log, force=args.force
    )
    con.print(
        f"parapath paper: done in {run.wall_time:.1f} s; report: {Path(args.out) / 'report.html'}"
    )
    return 0


def _cmd_delta(args: argparse.Namespace) -> int:
    from ..studies.delta import pipeline
    from ..studies.delta.settings import QUICK_SETTINGS, DeltaStudySettings

    kw: dict[str, Any] = dict(QUICK_SETTINGS) if args.quick else {}
    if args.budget is not None:
        kw["budget"] = args.budget
    st = DeltaStudySettings(seed=args.seed, method=args.method, **kw)
    con = _console()
    log = None if args.quiet else (lambda msg: con.print(msg, soft_wrap=True))
    run = pipeline.run_delta_study(
        args.out, st, progress=_interactive(args), log=log, force=args.force
    )
    con.print(
        f"parapath delta: done in {run.wall_time:.1f} s; report: {Path(args.out) / 'report.html'}"
    )
    if not all(r["feasible"] for r in run.rows):
        bad = ", ".join(r["case"] for r in run.rows if not r["feasible"])
        raise _Infeasible(
            f"the cycle of {bad} fails the dense check (written to {args.out} for "
            "inspection): raise --budget"
        )
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ..studies.sweeps import sweep

    con = _console()
    log = None if args.quiet else (lambda msg: con.print(msg, soft_wrap=True, markup=False))
    try:
        res = sweep(
            args.sweep,
            args.out,
            scheduler=args.scheduler,
            workers=args.workers,
            force=args.force,
            progress=_interactive(args),
            log=log,
            scheduler_timeout=args.scheduler_timeout,
        )
    except KeyboardInterrupt as exc:
        name = _signal_name(exc)
        out = args.out or Path("results") / Path(args.sweep).stem
        if (Path(out) / "table" / "results.csv").is_file():
            what = (
                f"the finished runs and their table are kept in '{out}'; run the same "
                "command again to resume"
            )
        else:  # while reading the sweep or connecting: nothing was written
            what = "before any run was written: nothing was written"
        print(f"parapath: interrupted ({name}): {what}", file=sys.stderr)
        return EXIT_TERMINATED if name == "SIGTERM" else EXIT_INTERRUPTED
    for fig in res.figures:
        con.print(f"figure: {fig}", markup=False)
    n_total, n_broken = len(res.rows), res.n_failed - res.n_refused
    if res.n_refused and not args.quiet:
        con.print(
            f"{res.n_refused} run(s) refused before they started (their configs: the 'error' "
            f"column of {res.table})",
            markup=False,
        )
    if res.n_os_errors:
        print(
            f"parapath: error: operating system: {res.n_os_errors} of {n_total} runs failed "
            f"({res.os_error}); free space or lift the limit, then run the same command "
            "again: the failed runs are run again",
            file=sys.stderr,
        )
        return EXIT_OS_ERROR
    if n_broken:
        print(
            f"parapath: error: {n_broken} of {n_total} runs failed: their errors are in the "
            f"'error' column of {res.table}",
            file=sys.stderr,
        )
        return EXIT_RUNS_FAILED
    return 0
