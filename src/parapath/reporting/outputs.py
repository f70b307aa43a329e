"""Files a controller or a notebook reads: ``trajectory.csv`` and ``result.json``.

Formats are documented in ``docs/outputs.md``. Every file is written atomically
(temporary name in the same folder, then rename).
"""

from __future__ import annotations

import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..optimizers.base import Result, package_versions
from ..problem import TrajectoryProblem
from ..robots.base import JointKind, RobotModel
from .html import atomic_write_text

__all__ = [
    "TRAJECTORY_COLUMNS",
    "problem_to_dict",
    "result_to_dict",
    "sample_count",
    "trajectory_columns",
    "trajectory_table",
    "write_json",
    "write_trajectory_csv",
]


def trajectory_columns(robot: RobotModel) -> tuple[str, ...]:
    """Columns of a robot's trajectory.csv: t, the actuated joints and their three
    derivatives, the efforts, the passive joints, the platform centre and its angles."""
    return _columns([j.name for j in robot.actuated], [j.name for j in robot.passive])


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


def problem_to_dict(problem: TrajectoryProblem) -> dict[str, Any]:
    """Everything that defines the problem: task, objective, bounds, spline, robot."""
    lim = problem.limits
    robot = problem.robot
    grp = robot.joint_group
    act = robot.actuated
    revolute = all(j.kind is JointKind.REVOLUTE for j in act)
    si = "rad" if revolute else "si"
    task: dict[str, Any] = {
        f"{grp}_start_{si}": problem.task.start,
        f"{grp}_end_{si}": problem.task.end,
    }
    if revolute:
        task[f"{grp}_start_deg"] = np.degrees(problem.task.start)
        task[f"{grp}_end_deg"] = np.degrees(problem.task.end)
    bounds: dict[str, Any] = {
        "time_s": [lim.time_min, lim.time_max],
        f"{grp}_{si}": [[j.lower, j.upper] for j in act]
        if len({(j.lower, j.upper) for j in act}) > 1
        else [act[0].lower, act[0].upper],
    }
    if robot.passive:
        pas = robot.passive
        bounds[f"{robot.passive_group}_{pas[0].unit}"] = (
            [[j.lower, j.upper] for j in pas]
            if len({(j.lower, j.upper) for j in pas}) > 1
            else [pas[0].lower, pas[0].upper]
        )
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
            "torque_min_nm": lim.torque_min,
            "torque_max_nm": lim.torque_max,
            "velocity_max_rad_s": lim.velocity_max,
            "acceleration_max_rad_s2": lim.acceleration_max,
            "jerk_max_rad_s3": lim.jerk_max,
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
            "control_points_rad": traj.control_points,
            "knots_s": traj.knots,
            "first_order_optimality": result.first_order_optimality,
        },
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
