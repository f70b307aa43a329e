"""The commands about one robot: ``fk``, ``ik``, ``torques``, ``verify``, ``info``, ``animate``."""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path
from typing import TYPE_CHECKING

from ..core.errors import ParapathInputError
from .common import (
    EXIT_FAILED_CHECK,
    _check_angles_deg,
    _console,
    _peak_table,
    _robot,
    _table,
    _three,
)

if TYPE_CHECKING:
    import numpy as np
    from rich.console import Console

    from ..actuators import ActuatorSet
    from ..robots.base import RobotModel


def _cmd_fk(args: argparse.Namespace) -> int:
    import numpy as np

    from ..robots.capaman.kinematics import check_configuration, forward_kinematics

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

    from ..core.validation import check_real
    from ..robots.capaman.inverse_kinematics import inverse_kinematics_position
    from ..robots.capaman.kinematics import forward_kinematics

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


def _cmd_torques(args: argparse.Namespace) -> int:
    import numpy as np

    from ..problem import EnergyMeasure, Limits, Task, TrajectoryProblem
    from ..robots import load_robot_model

    robot = load_robot_model(args.robot)
    act = robot.actuated
    factors = _check_torques_move(robot, args)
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
    drives = _cli_actuators(robot, args)
    rows = _energy_rows(robot, st, args.time, drives)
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
    _print_drive_tables(con, drives, st, args.time, [j.label for j in robot.actuated])
    return 0


def _check_torques_move(robot: RobotModel, args: argparse.Namespace) -> np.ndarray:
    """Fill ``--start`` / ``--end`` with the robot's check move if not given and check them
    and ``--time``; returns the display factors of the actuated joints (n,)."""
    import numpy as np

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
    from ..core.validation import check_travel_time

    if not (args.time > 0):
        raise ParapathInputError(f"--time = {args.time:g} s must be > 0")
    check_travel_time(args.time, "--time")
    if np.allclose(args.start, args.end, rtol=0.0, atol=1e-12):
        raise ParapathInputError("--start and --end are the same configuration: no move")
    return factors


def _energy_rows(
    robot: RobotModel, st: dict[str, np.ndarray], time: float, drives: ActuatorSet | None
) -> list[tuple[str, str, str]]:
    """One (measure, value, unit) row per energy measure of the sampled move ``st``
    (the electrical ones only with drives)."""
    import numpy as np

    from ..problem import EnergyMeasure, energy_from_power, energy_unit

    power = (st["tau"] * st["q_dot"])[None]
    rows = []
    for m in EnergyMeasure:
        if m.electrical and drives is None:
            continue
        e = energy_from_power(
            power,
            st["tau"][None],
            np.array([time]),
            m,
            q_dot=st["q_dot"][None],
            q_ddot=st["q_ddot"][None],
            actuators=drives,
        )[0]
        rows.append((m.value, f"{e:.6g}", energy_unit(m, robot)))
    return rows


def _print_drive_tables(
    con: Console,
    drives: ActuatorSet,
    st: dict[str, np.ndarray],
    time: float,
    labels: list[str],
) -> None:
    """The electrical energy breakdown per regeneration mode and the motor peaks."""
    import numpy as np

    from ..actuators import BREAKDOWN_TERMS, Regeneration

    tau, q_dot, q_ddot = (st[k].T[:, None, :] for k in ("tau", "q_dot", "q_ddot"))
    modes = list(Regeneration)
    parts = [
        dataclasses.replace(drives, regeneration=mode).breakdown(
            tau, q_dot, q_ddot, np.array([time])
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
    ms = drives.motor_states(tau, q_dot, q_ddot)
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


def _cli_actuators(robot, args: argparse.Namespace):
    """The drives of ``parapath torques``: the robot's (file's) [actuators] section, with
    ``--regeneration`` if given; None for a robot without drive data (no electrical rows),
    unless ``--regeneration`` asks for them."""
    from ..actuators import robot_actuators, shipped_actuator_config
    from ..core.validation import read_toml

    section = None
    if args.robot is not None and Path(args.robot).is_file():
        raw = read_toml(args.robot, "robot file")
        section = dict(raw.get("robot", raw)).get("actuators")
    if not section and not shipped_actuator_config(robot.kind) and args.regeneration is None:
        return None
    over = {} if args.regeneration is None else {"regeneration": args.regeneration}
    return robot_actuators(robot, section, over)


def _cmd_verify(args: argparse.Namespace) -> int:
    from ..robots import load_robot_model
    from ..robots.capaman.model import Robot as CapamanData
    from ..robots.capaman.mujoco_model import simulate_tracking
    from ..verification.physics import CheckResult, run_checks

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


def _info_robot(spec: str):
    """The robot of ``parapath info``: an MJCF (.xml) or URDF (.urdf) file, a robot TOML or
    a config TOML (its [robot] section, files relative to it)."""
    from ..core.validation import read_toml
    from ..robots import _mjcf_model, load_robot_model, robot_model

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
    from ..robots.mjcf.info import info_lines

    con = _console()
    for line in info_lines(robot):
        con.print(line, soft_wrap=True, markup=False, highlight=False)
    return 0


def _cmd_animate(args: argparse.Namespace) -> int:
    from ..reporting.animation import animate_result

    path = animate_result(
        args.result_dir, args.out, fps=args.fps, duration=args.duration, layout=args.layout
    )
    _console().print(f"wrote {path}")
    return 0
