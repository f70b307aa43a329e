"""Command-line interface: ``parapath fk | ik | torques | verify | optimize | pareto | paper |
delta | animate | sweep``.

Angles and lengths are in degrees and millimetres here; bad input gives a one-line error
(exit code 2) naming the value and the allowed range, never a traceback. Exit codes
(README, "Command line"): 0 success, 1 a verification check failed, 2 bad input, 3 the
result is infeasible, 4 an operating-system error (reading or writing files, memory), 5 a
sweep finished but some of its runs failed, 70 an internal error, 130 interrupted
(SIGINT, Ctrl-C), 143 terminated (SIGTERM).

Only the standard library is imported at start-up, so that Ctrl-C while numpy loads is
one line too.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from .core.errors import ParapathInputError

__all__ = [
    "EXIT_FAILED_CHECK",
    "EXIT_INFEASIBLE",
    "EXIT_INPUT",
    "EXIT_INTERNAL",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_OS_ERROR",
    "EXIT_RUNS_FAILED",
    "EXIT_TERMINATED",
    "main",
]

EXIT_OK = 0
EXIT_FAILED_CHECK = 1
EXIT_INPUT = 2
EXIT_INFEASIBLE = 3
EXIT_OS_ERROR = 4
EXIT_RUNS_FAILED = 5
EXIT_INTERNAL = 70
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143


class _Infeasible(Exception):
    """The run finished, but its best design violates the constraints (exit 3)."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text} must be >= 0")
    return value


def _three(values: Sequence[float], what: str) -> list[float]:
    if len(values) != 3:
        got = " ".join(f"{v:g}" for v in values)
        raise ParapathInputError(f"expected 3 {what}, got {len(values)}: {got}")
    return list(values)


def _interactive(args: argparse.Namespace) -> bool:
    """Progress bars only for a terminal and without --quiet."""
    return not args.quiet and sys.stderr.isatty()


def _console():
    from rich.console import Console

    return Console(highlight=False, width=max(100, Console().width))


def _table(title: str, columns: Sequence[str], rows: Sequence[Sequence[str]]):
    from rich.table import Table

    t = Table(title=title)
    for c in columns:
        t.add_column(c, justify="right" if c != columns[0] else "left")
    for r in rows:
        t.add_row(*r)
    return t


def _robot(path: str | None):
    """CaPaMan's data for the CaPaMan-only commands (fk, ik)."""
    from .robots import ROBOT_KINDS
    from .robots.capaman.model import load_robot

    if path in ROBOT_KINDS and path != "capaman":
        raise ParapathInputError(
            f"--robot {path}: fk and ik are CaPaMan's commands for now; for the {path} use "
            "'parapath torques --robot', 'parapath verify --robot' or a config with "
            f'[robot] kind = "{path}"'
        )
    return load_robot(None if path == "capaman" else path)


def _check_angles_deg(robot, alpha_deg: Sequence[float], name: str):
    import numpy as np

    geo = robot.geometry
    lo, hi = math.degrees(geo.alpha_min), math.degrees(geo.alpha_max)
    for k, a in enumerate(alpha_deg, start=1):
        if not (lo <= a <= hi):
            raise ParapathInputError(
                f"{name} alpha{k} = {a:g} deg is outside the crank range [{lo:g}, {hi:g}] deg"
            )
    return np.radians(alpha_deg)


# ---------------------------------------------------------------------------- commands


def _cmd_fk(args: argparse.Namespace) -> int:
    import numpy as np

    from .robots.capaman.kinematics import check_configuration, forward_kinematics

    robot = _robot(args.robot)
    args.alpha_deg = _three(args.alpha_deg, "crank angles in degrees (ALPHA1 ALPHA2 ALPHA3)")
    alpha = _check_angles_deg(robot, args.alpha_deg, "crank angle")
    pose = forward_kinematics(robot.geometry, alpha)
    if not pose.valid:
        raise ParapathInputError(
            f"crank angles {args.alpha_deg} deg admit no assembly of the platform"
        )
    rep = check_configuration(robot.geometry, alpha)
    yaw, pitch, roll = np.degrees(pose.euler_zyx)
    rows = [(f"s{k + 1}", f"{pose.stroke[k] * 1e3:.4f} mm") for k in range(3)]
    rows += [(c, f"{v * 1e3:.4f} mm") for c, v in zip("xyz", pose.position, strict=True)]
    rows += [("yaw", f"{yaw:.4f} deg"), ("pitch", f"{pitch:.4f} deg"), ("roll", f"{roll:.4f} deg")]
    lo, hi = robot.geometry.stroke_limits
    rows.append(
        ("strokes in limits", "yes" if rep.stroke_ok else f"NO ([{lo * 1e3:g}, {hi * 1e3:g}] mm)")
    )
    rows.append(("closure condition number", f"{rep.constraint_condition:.3f}"))
    title = f"forward kinematics, alpha = ({', '.join(f'{a:g}' for a in args.alpha_deg)}) deg"
    _console().print(_table(title, ("quantity", "value"), rows))
    return 0


def _cmd_ik(args: argparse.Namespace) -> int:
    import numpy as np

    from .core.validation import check_real
    from .robots.capaman.inverse_kinematics import inverse_kinematics_position
    from .robots.capaman.kinematics import forward_kinematics

    robot = _robot(args.robot)
    args.position_mm = _three(args.position_mm, "coordinates in millimetres (X Y Z)")
    for k, v in enumerate(args.position_mm, start=1):
        check_real(f"coordinate {k}", v, -1e4, 1e4, unit="mm", reason="10 m from the base")
    target = np.asarray(args.position_mm) * 1e-3
    if args.near is not None:
        for k, v in enumerate(args.near, start=1):
            check_real(f"--near angle {k}", v, -360.0, 360.0, unit="deg", reason="one turn")
    ref = None if args.near is None else np.radians(args.near)
    sols = inverse_kinematics_position(robot.geometry, target, reference=ref)
    rows = []
    for i, (a, res, modes) in enumerate(zip(sols.alpha, sols.residual, sols.modes, strict=True)):
        s = forward_kinematics(robot.geometry, a).stroke
        rows.append(
            (
                str(i + 1),
                *(f"{v:.6f}" for v in np.degrees(a)),
                *(f"{v * 1e3:.3f}" for v in s),
                "/".join(m[0] for m in modes),
                f"{res:.1e}",
            )
        )
    title = f"inverse kinematics, H = ({', '.join(f'{v:g}' for v in args.position_mm)}) mm"
    cols = (
        "#",
        "alpha1 [deg]",
        "alpha2 [deg]",
        "alpha3 [deg]",
        "s1 [mm]",
        "s2 [mm]",
        "s3 [mm]",
        "modes",
        "residual [m]",
    )
    _console().print(_table(title, cols, rows))
    return 0


def _effort_unit(joint: Any) -> str:
    """N m for a revolute actuator, N for a prismatic one."""
    return "N m" if joint.kind.value == "revolute" else "N"


def _peak_table(act: Sequence[Any], peak: Any) -> tuple[tuple[str, ...], list[tuple[str, ...]]]:
    """Columns and rows of peak efforts: the unit in the header (``peak |tau| [N m]``,
    ``peak |force| [N]``) for one kind of actuator, in a column for a mix."""
    units = [_effort_unit(j) for j in act]
    if len(set(units)) == 1:
        head = "peak |tau| [N m]" if units[0] == "N m" else "peak |force| [N]"
        return ("actuator", head), [(j.label, f"{p:.5f}") for j, p in zip(act, peak, strict=True)]
    rows: list[tuple[str, ...]] = [
        (j.label, f"{p:.5f}", u) for j, p, u in zip(act, peak, units, strict=True)
    ]
    return ("actuator", "peak |effort|", "unit"), rows


def _cmd_torques(args: argparse.Namespace) -> int:
    import numpy as np

    from .actuators import BREAKDOWN_TERMS, Regeneration
    from .problem import (
        EnergyMeasure,
        Limits,
        Task,
        TrajectoryProblem,
        energy_from_power,
        energy_unit,
    )
    from .robots import load_robot_model

    robot = load_robot_model(args.robot)
    act = robot.actuated
    factors = np.array([j.kind.display_factor for j in act])
    move = [q * factors for q in robot.check_move]
    args.start = move[0].tolist() if args.start is None else args.start
    args.end = move[1].tolist() if args.end is None else args.end
    for name, values in (("start", args.start), ("end", args.end)):
        if len(values) != len(act):
            raise ParapathInputError(
                f"--{name} takes {len(act)} values for {robot.name} "
                f"({', '.join(f'{j.name} [{j.kind.display_unit}]' for j in act)}), got "
                f"{len(values)}"
            )
        for joint, v in zip(act, values, strict=True):
            f, unit = joint.kind.display_factor, joint.kind.display_unit
            lo, hi = joint.lower * f, joint.upper * f
            if not (lo <= v <= hi):
                raise ParapathInputError(
                    f"{name} {joint.name} = {v:g} {unit} is outside its range [{lo:g}, {hi:g}] "
                    f"{unit}"
                )
    from .core.validation import check_travel_time

    if not (args.time > 0):
        raise ParapathInputError(f"--time = {args.time:g} s must be > 0")
    check_travel_time(args.time, "--time")
    if np.allclose(args.start, args.end, rtol=0.0, atol=1e-12):
        raise ParapathInputError("--start and --end are the same configuration: no move")
    # One problem (absolute energy, defined for every real move) for the samples and the
    # constraint check; every measure is then integrated from the same samples.
    p = TrajectoryProblem(
        robot=robot,
        task=Task(np.asarray(args.start) / factors, np.asarray(args.end) / factors),
        energy_measure=EnergyMeasure.ABSOLUTE,
        limits=Limits(
            time_min=args.time, time_max=args.time, min_singularity=args.min_singularity
        ),
        time_guess=args.time,
        n_samples=1001,
    )
    ev = p.evaluate(p.x_guess)
    if ev.cv[0] > 0:
        bad = {k: f"{v:.3g}" for k, v in ev.violations(0).items() if v > 0}
        raise ParapathInputError(f"the move violates constraints: {bad}")
    st = p.states(p.x_guess, p.n_grid)
    power = (st["tau"] * st["q_dot"])[None]
    labels = [j.label for j in robot.actuated]
    drives = _cli_actuators(robot, args)
    rows = []
    for m in EnergyMeasure:
        if m.electrical and drives is None:
            continue
        e = energy_from_power(
            power,
            st["tau"][None],
            np.array([args.time]),
            m,
            q_dot=st["q_dot"][None],
            q_ddot=st["q_ddot"][None],
            actuators=drives,
        )[0]
        rows.append((m.value, f"{e:.6g}", energy_unit(m, robot)))
    peak = ev.peak_torque[0]
    con = _console()
    con.print(
        _table(
            f"rest-to-rest move in {args.time:g} s (guess polynomial 3u^2 - 2u^3)",
            *_peak_table(act, peak),
        )
    )
    con.print(_table("energies", ("measure", "value", "unit"), rows))
    if drives is None:
        con.print(
            f"{robot.name} has no drive data ([actuators], docs/actuators.md): no electrical "
            "energies",
            markup=False,
        )
        return 0
    joint_first = [st[k].T[:, None, :] for k in ("tau", "q_dot", "q_ddot")]
    modes = list(Regeneration)
    parts = [
        dataclasses.replace(drives, regeneration=mode).breakdown(
            *joint_first, np.array([args.time])
        )
        for mode in modes
    ]
    terms = (*BREAKDOWN_TERMS, "electrical", "regenerated", "recovered")
    con.print(
        _table(
            f"electrical energy breakdown [J] ({drives.description.get('motor', 'drives')}, "
            f"regeneration = {drives.regeneration.value} in the energies above)",
            ("term", *(f"regeneration = {m.value}" for m in modes)),
            [
                (
                    t if t != "electrical" else "total (electrical)",
                    *(f"{b[t][0]:.6g}" for b in parts),
                )
                for t in terms
            ],
        )
    )
    ms = drives.motor_states(*joint_first)
    con.print(
        _table(
            "motor peaks",
            ("actuator", "|torque| [N m]", "|current| [A]", "|speed| (rpm)"),
            [
                (
                    labels[k],
                    f"{np.abs(ms['motor_torque'][k]).max():.5g}",
                    f"{np.abs(ms['motor_current'][k]).max():.5g}",
                    f"{np.abs(ms['motor_speed'][k]).max() * 60 / (2 * np.pi):.5g}",
                )
                for k in range(len(labels))
            ],
        )
    )
    return 0


def _cli_actuators(robot, args: argparse.Namespace):
    """The drives of ``parapath torques``: the robot's (file's) [actuators] section, with
    ``--regeneration`` if given; None for a robot without drive data (no electrical rows),
    unless ``--regeneration`` asks for them."""
    from .actuators import robot_actuators, shipped_actuator_config
    from .core.validation import read_toml

    section = None
    if args.robot is not None and Path(args.robot).is_file():
        raw = read_toml(args.robot, "robot file")
        section = dict(raw.get("robot", raw)).get("actuators")
    if not section and not shipped_actuator_config(robot.kind) and args.regeneration is None:
        return None
    over = {} if args.regeneration is None else {"regeneration": args.regeneration}
    return robot_actuators(robot, section, over)


def _cmd_verify(args: argparse.Namespace) -> int:
    from .robots import load_robot_model
    from .robots.capaman.model import Robot as CapamanData
    from .robots.capaman.mujoco_model import simulate_tracking
    from .verification.physics import CheckResult, run_checks

    model = load_robot_model(args.robot)
    data = getattr(model, "data", None)
    masses = getattr(data, "masses", None)
    if masses is not None:
        total = sum(float(b.mass) for b in vars(masses).values() if hasattr(b, "mass"))
        if total <= 0.0:
            raise ParapathInputError(
                "every body of the robot has zero mass: the checks compare torques and the "
                "simulation needs inertia; give the bodies their masses"
            )
    checks = run_checks(model, seed=args.seed, mujoco=True)
    rows = [c.row() for c in checks]
    con = _console()
    con.print(_table(f"model verification: {model.name}", CheckResult.COLUMNS, rows))
    robot = data
    if not args.no_simulation and isinstance(robot, CapamanData):
        ff = simulate_tracking(robot, feedforward=True)
        pd = simulate_tracking(robot, feedforward=False)
        con.print(
            _table(
                "MuJoCo forward simulation of the paper move (feed-forward + PD demo)",
                ("controller", "max error [deg]", "PD share of torque (RMS)"),
                [
                    (
                        "parapath feed-forward + PD",
                        f"{math.degrees(ff.max_error):.2e}",
                        f"{ff.pd_share:.2e}",
                    ),
                    ("PD only", f"{math.degrees(pd.max_error):.2e}", f"{pd.pd_share:.2e}"),
                ],
            )
        )
    return 0 if all(c.passed for c in checks) else EXIT_FAILED_CHECK


def _optimizer_budget(args, cfg):
    return args.budget if args.budget is not None else cfg.budget


_OPTIMIZE_FILES = ("trajectory.csv", "result.json")
_PARETO_FILES = ("pareto.csv", "pareto.json", "pareto.png")


def _one_blas_thread(command):
    """The command with one BLAS thread (:func:`parapath.optimizers.api.one_blas_thread`):
    the bits of a sweep's run of the same config."""

    def run(args: argparse.Namespace) -> int:
        from .optimizers.api import one_blas_thread

        with one_blas_thread():
            return int(command(args))

    return run


@_one_blas_thread
def _cmd_optimize(args: argparse.Namespace) -> int:
    from .config import load_config
    from .core.validation import METHOD_OPTIONS, check_options
    from .optimizers import METHODS, minimize
    from .reporting.folders import check_not_interrupted, check_output_dir, staged_output_dir
    from .reporting.outputs import result_to_dict, write_json, write_trajectory_csv

    problem, cfg = load_config(args.config)
    dest = args.out or Path("results") / Path(args.config).stem
    keep = (args.config,)
    writes: tuple[str, ...] = _OPTIMIZE_FILES
    if args.report:
        from .reporting.result_report import REPORT_FILES

        writes = (*writes, *REPORT_FILES)
    out = check_output_dir(dest, force=args.force, keep=keep, writes=writes)
    method = args.method or cfg.method
    if method not in METHODS:
        raise ParapathInputError(
            f"--method {method!r} is not known; use one of: {', '.join(METHODS)}"
        )
    seed = cfg.seed if args.seed is None else args.seed
    options = cfg.options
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
            from .reporting.result_report import write_result_report

            write_result_report(tmp, problem, res, title=f"{method} on {args.config}")
    con = _console()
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


@_one_blas_thread
def _cmd_pareto(args: argparse.Namespace) -> int:
    from .config import load_config
    from .optimizers import pareto
    from .reporting.figures import pareto_figure, save_figure
    from .reporting.folders import check_not_interrupted, check_output_dir, staged_output_dir
    from .reporting.outputs import write_json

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
    from .studies.paper import pipeline
    from .studies.paper.settings import QUICK_SETTINGS, PaperSettings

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
    from .studies.delta import pipeline
    from .studies.delta.settings import QUICK_SETTINGS, DeltaStudySettings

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


def _info_robot(spec: str):
    """The robot of ``parapath info``: an MJCF (.xml) or URDF (.urdf) file, a robot TOML or
    a config TOML (its [robot] section, files relative to it)."""
    from .core.validation import read_toml
    from .robots import _mjcf_model, load_robot_model, robot_model

    path = Path(spec)
    if not path.is_file():
        raise ParapathInputError(
            f"parapath info: {spec!r} is not a file (a config, robot TOML, MJCF or URDF file)"
        )
    suffix = path.suffix.lower()
    if suffix in (".xml", ".urdf"):
        return _mjcf_model({"file": str(path)}, None, "urdf" if suffix == ".urdf" else "mjcf")
    raw = read_toml(path, "config")
    rob = raw.get("robot") if "robot" in raw and isinstance(raw.get("robot"), dict) else None
    if rob is None:
        return load_robot_model(path)
    rob = {k: v for k, v in rob.items() if k not in ("actuators", "payload")}
    kind = rob.pop("kind", "capaman")
    if kind in ("mjcf", "urdf"):
        return _mjcf_model(rob, path.parent, kind)
    return robot_model(kind, rob)


def _cmd_info(args: argparse.Namespace) -> int:
    robot = _info_robot(args.robot)
    if not hasattr(robot, "audit"):
        raise ParapathInputError(
            f"parapath info audits robots from MJCF and URDF files; {robot.name} is a shipped "
            "closed-form robot (docs/robots.md describes it)"
        )
    from .robots.mjcf.info import info_lines

    con = _console()
    for line in info_lines(robot):
        con.print(line, soft_wrap=True, markup=False, highlight=False)
    return 0


def _cmd_animate(args: argparse.Namespace) -> int:
    from .reporting.animation import animate_result

    path = animate_result(
        args.result_dir, args.out, fps=args.fps, duration=args.duration, layout=args.layout
    )
    _console().print(f"wrote {path}")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .studies.sweeps import sweep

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


# ------------------------------------------------------------------------------ parser


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests)."""
    from . import __version__

    p = _Parser(
        prog="parapath",
        description="Energy- and time-optimal trajectories for parallel robots (CaPaMan, Delta).",
    )
    p.add_argument("--version", action="version", version=f"parapath {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def robot_opt(sp):
        sp.add_argument("--robot", metavar="FILE", help="robot TOML overriding the prototype")

    def force_opt(sp):
        sp.add_argument(
            "--force",
            action="store_true",
            help="write into a folder holding files parapath did not write: they are kept, "
            "only parapath's own files are replaced",
        )

    sp = sub.add_parser("fk", help="forward kinematics of crank angles (deg)")
    sp.add_argument("alpha_deg", nargs="+", type=_number, metavar="ALPHA_DEG")
    robot_opt(sp)
    sp.set_defaults(func=_cmd_fk)

    sp = sub.add_parser("ik", help="every crank-angle solution for a platform centre (mm)")
    sp.add_argument("position_mm", nargs="+", type=_number, metavar="MM", help="X Y Z in mm")
    sp.add_argument("--near", nargs=3, type=_number, metavar="DEG", help="order by nearness")
    robot_opt(sp)
    sp.set_defaults(func=_cmd_ik)

    sp = sub.add_parser("torques", help="peak torques and energies of a rest-to-rest move")
    sp.add_argument(
        "--start",
        nargs="+",
        type=_number,
        metavar="Q",
        help="one value per actuated joint, deg (revolute) or mm (prismatic); default: the "
        "robot's test move",
    )
    sp.add_argument("--end", nargs="+", type=_number, metavar="Q")
    sp.add_argument("--time", type=_number, default=2.0, metavar="S", help="travel time, s")
    sp.add_argument(
        "--min-singularity",
        type=_number,
        default=0.1,
        metavar="R",
        help="smallest singularity measure allowed along the move, in [0, 1) (default 0.1; "
        "an MJCF robot's measure is scaled differently: 0 turns the check off)",
    )
    sp.add_argument(
        "--robot", metavar="KIND|FILE", help="capaman (default), delta, or a robot TOML"
    )
    sp.add_argument(
        "--regeneration",
        choices=("none", "bus", "full"),
        help="regeneration mode of the drives (default: the robot TOML's [actuators])",
    )
    sp.set_defaults(func=_cmd_torques)

    sp = sub.add_parser(
        "info", help="audit of an MJCF/URDF robot: mobility, internal motions, task keys"
    )
    sp.add_argument("robot", metavar="CONFIG|ROBOTFILE")
    sp.set_defaults(func=_cmd_info)

    sp = sub.add_parser("verify", help="physics checks and MuJoCo agreement (PASS/FAIL)")
    sp.add_argument("--seed", type=_count, default=0)
    sp.add_argument("--no-simulation", action="store_true", help="skip the tracking demo")
    sp.add_argument(
        "--robot",
        metavar="KIND|FILE",
        help="capaman (default), delta, or a robot TOML (top-level kind = ..., overrides)",
    )
    sp.set_defaults(func=_cmd_verify)

    # Method names are checked by minimize()/PaperSettings (one-line errors), so that
    # building the parser does not import the optimizers (pymoo, scipy.optimize).
    methods = "hybrid, gaot, gaot_plus, ga, de, cmaes or slsqp"

    sp = sub.add_parser("optimize", help="optimise a task given by a TOML config")
    sp.add_argument("config", metavar="CONFIG.toml")
    sp.add_argument(
        "--report",
        action="store_true",
        help="also write report.html with joint and effort figures (deg/mm, N m/N)",
    )
    sp.add_argument("--out", metavar="DIR")
    sp.add_argument("--method", metavar="METHOD", help=methods)
    sp.add_argument("--seed", type=_count)
    sp.add_argument("--budget", type=_count, metavar="N", help="evaluation budget")
    sp.add_argument("--quiet", action="store_true")
    force_opt(sp)
    sp.set_defaults(func=_cmd_optimize)

    sp = sub.add_parser("pareto", help="energy-time front of a TOML config")
    sp.add_argument("config", metavar="CONFIG.toml")
    sp.add_argument("--out", metavar="DIR")
    sp.add_argument("--seed", type=_count)
    sp.add_argument(
        "--method",
        choices=("continuation", "nsga2"),
        default="continuation",
        help="epsilon-constraint continuation in T (default) or NSGA-II",
    )
    sp.add_argument("--points", type=_count, default=12, help="travel times (continuation)")
    sp.add_argument("--pop", type=_count, default=60)
    sp.add_argument("--generations", type=_count, default=80)
    sp.add_argument("--quiet", action="store_true")
    force_opt(sp)
    sp.set_defaults(func=_cmd_pareto)

    sp = sub.add_parser("paper", help="reproduce Table 2 and Figures 5-10 of the paper")
    sp.add_argument("--out", default="results/paper", metavar="DIR")
    sp.add_argument("--seed", type=_count, default=0)
    sp.add_argument("--method", default="hybrid", metavar="METHOD", help=methods)
    sp.add_argument("--budget", type=_count, metavar="N", help="evaluation budget per case")
    sp.add_argument("--quick", action="store_true", help="small Pareto/GAOT budgets, no MuJoCo")
    sp.add_argument("--quiet", action="store_true")
    force_opt(sp)
    sp.set_defaults(func=_cmd_paper)

    sp = sub.add_parser(
        "delta", help="the Delta pick-and-place cycle for a range of weightings, with the front"
    )
    sp.add_argument("--out", default="results/delta", metavar="DIR")
    sp.add_argument("--seed", type=_count, default=0)
    sp.add_argument("--method", default="hybrid", metavar="METHOD", help=methods)
    sp.add_argument(
        "--budget", type=_count, metavar="N", help="evaluation budget per move (default 2000)"
    )
    sp.add_argument("--quick", action="store_true", help="budget 300 per move, front 16 x 6")
    sp.add_argument("--quiet", action="store_true")
    force_opt(sp)
    sp.set_defaults(func=_cmd_delta)

    sp = sub.add_parser(
        "animate", help="3D animation (GIF, or MP4 with ffmpeg) of a result folder's motion"
    )
    sp.add_argument("result_dir", metavar="RESULT_DIR", help="a folder holding result.json")
    sp.add_argument(
        "--out", metavar="FILE", help="a .gif or .mp4 (default RESULT_DIR/animation.gif)"
    )
    sp.add_argument("--fps", type=_count, default=20, metavar="N", help="frames per second")
    sp.add_argument(
        "--duration", type=_number, metavar="S", help="playback length, s (default: real time)"
    )
    sp.add_argument(
        "--layout",
        choices=("side", "overlay"),
        default="side",
        help="guess and optimum side by side (default) or overlaid",
    )
    sp.set_defaults(func=_cmd_animate)

    sp = sub.add_parser(
        "sweep", help="many optimisations over axes of config values, on Dask (resumable)"
    )
    sp.add_argument("sweep", metavar="SWEEP.toml")
    sp.add_argument("--out", metavar="DIR", help="default: results/<SWEEP stem>")
    sp.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="a Dask scheduler (tcp://HOST:PORT), or 'sequential' (in this process); "
        "default: a local cluster",
    )
    sp.add_argument(
        "--scheduler-timeout",
        type=_number,
        metavar="S",
        help="longest wait for the --scheduler to answer (connection and handshake), s "
        "(default $PARAPATH_SCHEDULER_TIMEOUT, else 20)",
    )
    sp.add_argument(
        "--workers", type=_count, metavar="N", help="local cluster size (default: one per core)"
    )
    sp.add_argument("--quiet", action="store_true")
    force_opt(sp)
    sp.set_defaults(func=_cmd_sweep)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``parapath`` console script; returns the exit code."""
    try:
        from .reporting.folders import handle_signals

        with handle_signals():
            return _main(argv)
    except KeyboardInterrupt as exc:  # during start-up, before the handlers are in place
        print(f"parapath: interrupted ({_signal_name(exc)}) during start-up", file=sys.stderr)
        return EXIT_TERMINATED if _signal_name(exc) == "SIGTERM" else EXIT_INTERRUPTED


def _signal_name(exc: BaseException) -> str:
    import signal

    return signal.Signals(getattr(exc, "signum", signal.SIGINT)).name


def _main(argv: Sequence[str] | None) -> int:
    from .reporting.folders import interrupt_report

    try:
        with warnings.catch_warnings():
            # numpy's floating-point RuntimeWarnings on absurd input never reach the user:
            # every input is range-checked and every result checked for finiteness.
            warnings.simplefilter("ignore", RuntimeWarning)
            parser = build_parser()
            args = parser.parse_args(argv)
            return int(args.func(args))
    except ParapathInputError as exc:
        print(f"parapath: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except _Infeasible as exc:
        print(f"parapath: infeasible: {exc}", file=sys.stderr)
        return EXIT_INFEASIBLE
    except KeyboardInterrupt as exc:
        print(f"parapath: {interrupt_report(getattr(exc, 'signum', None))}", file=sys.stderr)
        return EXIT_TERMINATED if _signal_name(exc) == "SIGTERM" else EXIT_INTERRUPTED
    except OSError as exc:  # e.g. an unwritable output folder or a full disk
        what = f"{exc.strerror}: '{exc.filename}'" if exc.filename else str(exc)
        print(f"parapath: error: operating system: {what}", file=sys.stderr)
        return EXIT_OS_ERROR
    except MemoryError:
        print("parapath: error: out of memory", file=sys.stderr)
        return EXIT_OS_ERROR
    except Exception as exc:
        if os.environ.get("PARAPATH_TRACEBACK"):
            raise
        msg = " ".join(str(exc).split())[:300]
        print(
            f"parapath: internal error: {type(exc).__name__}: {msg} (please report it; "
            "PARAPATH_TRACEBACK=1 shows the traceback)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
