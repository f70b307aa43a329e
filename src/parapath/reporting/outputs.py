"""Files a controller or a notebook reads: ``trajectory.csv`` and ``result.json``.

Formats are documented in ``docs/outputs.md``. Every file is written atomically
(temporary name in the same folder, then rename).
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..optimizers.base import Result, package_versions
from ..problem import TrajectoryProblem
from ..robots.base import Joint, JointKind, RobotModel
from .files import atomic_write_text

__all__ = [
    "TRAJECTORY_COLUMNS",
    "problem_to_dict",
    "result_to_dict",
    "sample_count",
    "trajectory_columns",
    "trajectory_table",
    "trajectory_units",
    "write_json",
    "write_trajectory_csv",
]


_POSE_COLUMNS = ("x", "y", "z", "yaw", "pitch", "roll")


def _passive_names(robot: RobotModel) -> list[str]:
    """Passive-joint column names; a name that another column already has (an MJCF joint
    called ``x``, say) is prefixed with the passive group, ``<group>_<name>``."""
    taken = {"t", *_POSE_COLUMNS}
    for j in robot.actuated:
        taken |= {j.name, *(f"{j.name}_{d}" for d in ("dot", "ddot", "dddot"))}
    taken |= {f"tau{k}" for k in range(1, len(robot.actuated) + 1)}
    return [
        j.name if j.name not in taken else f"{robot.passive_group}_{j.name}" for j in robot.passive
    ]


def trajectory_columns(robot: RobotModel) -> tuple[str, ...]:
    """Columns of a robot's trajectory.csv: t, the actuated joints and their three
    derivatives, the efforts, the passive joints, the platform centre and its angles."""
    return _columns([j.name for j in robot.actuated], _passive_names(robot))


def _effort_unit(kind: JointKind) -> str:
    return "N m" if kind is JointKind.REVOLUTE else "N"


def trajectory_units(robot: RobotModel) -> dict[str, str]:
    """SI unit of every trajectory.csv column (same order as :func:`trajectory_columns`):
    rad, rad/s, ... and N m for revolute actuators, m, m/s, ... and N for prismatic ones."""
    act = robot.actuated
    units: list[tuple[str, ...]] = [("s",)]
    units.append(tuple(j.unit for j in act))
    for suffix in ("/s", "/s^2", "/s^3"):
        units.append(tuple(j.unit + suffix for j in act))
    units.append(tuple(_effort_unit(j.kind) for j in act))
    units.append(tuple(j.unit for j in robot.passive))
    units.append(("m", "m", "m", "rad", "rad", "rad"))
    flat = [u for group in units for u in group]
    return dict(zip(trajectory_columns(robot), flat, strict=True))


def _columns(names: list[str], passive: list[str]) -> tuple[str, ...]:
    return (
        "t",
        *names,
        *(f"{n}_dot" for n in names),
        *(f"{n}_ddot" for n in names),
        *(f"{n}_dddot" for n in names),
        *(f"tau{k}" for k in range(1, len(names) + 1)),
        *passive,
        "x",
        "y",
        "z",
        "yaw",
        "pitch",
        "roll",
    )


#: CaPaMan's columns of trajectory.csv (SI units: s, rad, rad/s, rad/s^2, rad/s^3, N m, m,
#: rad); other robots: :func:`trajectory_columns`.
TRAJECTORY_COLUMNS = _columns(["alpha1", "alpha2", "alpha3"], ["s1", "s2", "s3"])

#: Sample rate of trajectory.csv, Hz.
RATE_HZ = 1000.0


def sample_count(duration: float, rate_hz: float = RATE_HZ) -> int:
    """Samples from 0 to T inclusive with spacing T / (n - 1) <= 1 / rate (exact 1 ms when
    T is a whole number of milliseconds)."""
    return math.ceil(round(duration * rate_hz, 9)) + 1


def trajectory_table(
    problem: TrajectoryProblem, x: np.ndarray, rate_hz: float = RATE_HZ
) -> np.ndarray:
    """The sampled trajectory of design vector ``x``: array (n, len(trajectory_columns))."""
    x = np.asarray(x, dtype=float)
    n = sample_count(float(x[-1]), rate_hz)
    st = problem.states(x, n)
    position, angles = problem.robot.platform_pose(st["q"])
    cols = [
        st["t"][:, None],
        st["q"],
        st["q_dot"],
        st["q_ddot"],
        st["q_dddot"],
        st["tau"],
        st["passive"],
        position,
        angles,
    ]
    return np.hstack(cols)


def write_trajectory_csv(
    path: str | Path, problem: TrajectoryProblem, x: np.ndarray, rate_hz: float = RATE_HZ
) -> Path:
    """Write ``trajectory.csv`` (header row, SI units, 1 kHz) atomically."""
    table = trajectory_table(problem, x, rate_hz)
    buf = io.StringIO()
    buf.write(",".join(trajectory_columns(problem.robot)) + "\n")
    np.savetxt(buf, table, delimiter=",", fmt="%.17g")
    return atomic_write_text(path, buf.getvalue())


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating | float):
        v = float(value)
        return v if math.isfinite(v) else None  # strict JSON: no NaN/inf (docs/outputs.md)
    if isinstance(value, np.bool_):
        return bool(value)
    if value is None or isinstance(value, bool | int | str):
        return value
    return str(value)


def _task_record(problem: TrajectoryProblem, kind: JointKind | None, si: str) -> dict[str, Any]:
    """The move's end points in SI (``si``) and, for one kind of actuator, display units."""
    grp = problem.robot.joint_group
    task: dict[str, Any] = {
        f"{grp}_start_{si}": problem.task.start,
        f"{grp}_end_{si}": problem.task.end,
    }
    if kind is not None:
        f, unit = kind.display_factor, kind.display_unit
        task[f"{grp}_start_{unit}"] = problem.task.start * f
        task[f"{grp}_end_{unit}"] = problem.task.end * f
    return task


def _joint_bounds(joints: Sequence[Joint]) -> list[Any]:
    """[lower, upper] shared by every joint, else one pair per joint."""
    if len({(j.lower, j.upper) for j in joints}) > 1:
        return [[j.lower, j.upper] for j in joints]
    return [joints[0].lower, joints[0].upper]


def problem_to_dict(problem: TrajectoryProblem) -> dict[str, Any]:
    """Everything that defines the problem: task, objective, bounds, spline, robot."""
    lim = problem.limits
    robot = problem.robot
    grp = robot.joint_group
    act = robot.actuated
    kinds = {j.kind for j in act}
    # One kind of actuator: SI and display units in the key names (rad and deg, m and mm);
    # a robot with both kinds: SI per joint ("si"), units in bounds.joint_units.
    kind = next(iter(kinds)) if len(kinds) == 1 else None
    si = kind.unit if kind is not None else "si"
    task = _task_record(problem, kind, si)
    bounds: dict[str, Any] = {
        "time_s": [lim.time_min, lim.time_max],
        f"{grp}_{si}": _joint_bounds(act),
    }
    if robot.passive:
        pas = robot.passive
        bounds[f"{robot.passive_group}_{pas[0].unit}"] = _joint_bounds(pas)
    # Effort and rate keys name their units: N m and rad/s^j for revolute actuators (the
    # keys of every record so far), N and m/s^j for prismatic ones, "si" for a mix.
    effort = {
        JointKind.REVOLUTE: "torque_{}_nm",
        JointKind.PRISMATIC: "force_{}_n",
        None: "effort_{}_si",
    }[kind]
    rate = {"rad": "rad", "m": "m"}.get(si, "si")
    if kind is None:
        bounds["joint_units"] = [j.unit for j in act]
    out: dict[str, Any] = {
        "robot_kind": robot.kind,
        "task": {
            **task,
            "rest_to_rest": True,
            "zero_end_acceleration": problem.zero_acceleration,
        },
        "objective": {
            "weights": list(problem.weights),
            "energy_measure": problem.energy_measure.value,
            "energy_unit": problem.energy_unit,
            "E0": problem.energy_guess,
            "T0_s": problem.time_guess,
            "formula": "f = w1 E / E0 + w2 T / T0",
        },
        "bounds": {
            **bounds,
            effort.format("min"): lim.torque_min,
            effort.format("max"): lim.torque_max,
            f"velocity_max_{rate}_s": lim.velocity_max,
            f"acceleration_max_{rate}_s2": lim.acceleration_max,
            f"jerk_max_{rate}_s3": lim.jerk_max,
            "min_singularity": lim.min_singularity,
        },
        "spline": {
            "degree": 4,
            "n_ctrl": problem.n_ctrl,
            "knots": "clamped uniform on [0, T]",
            "n_samples": problem.n_samples,
            "samples_per_span": problem.samples_per_span,
            "constraint_points": len(problem.constraint_points),
            "quadrature": "composite Simpson on uniform samples",
            "guess_shape": problem.guess_shape,
        },
        "robot": robot.to_config(),
    }
    if problem.path is not None:  # only with path constraints: other records unchanged
        out["path"] = problem.path.to_dict()
    if problem.actuators is not None:  # only with a drive model (docs/actuators.md)
        out["actuators"] = problem.actuators.to_dict()
    return out


def result_to_dict(result: Result) -> dict[str, Any]:
    """A JSON-ready record of a result: enough to reproduce and check it."""
    problem: TrajectoryProblem = result.problem
    traj = problem.trajectory(result.x)[0]
    kinds = {j.kind for j in problem.robot.actuated}
    cp_unit = next(iter(kinds)).unit if len(kinds) == 1 else "si"
    out = {
        "format": "parapath-result/1",
        "problem": problem_to_dict(problem),
        "result": {
            "f": result.f,
            "energy": result.energy,
            "energy_unit": problem.energy_unit,
            "time_s": result.time,
            "feasible": result.feasible,
            "constraint_violation": result.cv,
            "violations": {n: result.violations.get(n, 0.0) for n in problem.constraint_names},
            "design_vector": result.x,
            f"control_points_{cp_unit}": traj.control_points,
            "knots_s": traj.knots,
            "first_order_optimality": result.first_order_optimality,
        },
        "trajectory_csv": {"units": trajectory_units(problem.robot)},
        "dense_check": None if result.dense_check is None else result.dense_check.to_dict(),
        **(
            {"energy_breakdown": _breakdown(problem, result)}
            if problem.actuators is not None
            else {}
        ),
        "run": {
            "method": result.method,
            "settings": result.settings,
            "seed": result.seed,
            "n_evaluations": result.n_evaluations,
            "wall_time_s": result.wall_time,
            "stopped_early": result.stopped_early,
            "message": result.message,
            "history": result.history.to_dict(),
        },
        "versions": result.versions or package_versions(),
    }
    return _jsonable(out)


def _breakdown(problem: TrajectoryProblem, result: Result) -> dict[str, Any]:
    """The electrical energy breakdown on the grid of the reported energy (the dense
    check's, when there is one), with that grid's size."""
    n = None if result.dense_check is None else int(result.dense_check.n_samples)
    out = problem.energy_breakdown(result.x, n_samples=n)
    out["n_samples"] = problem.n_grid if n is None else n
    out["unit"] = "J (electrical_mean_power: W)"
    return out


def write_json(path: str | Path, data: dict[str, Any]) -> Path:
    """Write a JSON file atomically (2-space indent, keys in insertion order)."""
    return atomic_write_text(path, json.dumps(_jsonable(data), indent=2) + "\n")
