"""The task of a problem and the checks that refuse it before any search.

:class:`Task` is a rest-to-rest move between two configurations of the actuated joints;
:func:`as_robot_model` puts a robot behind the protocol. The ``check_*`` functions refuse,
with an error that names the value and what to do, a problem that no trajectory can solve:
endpoints outside the joint limits, unassembled, near a singularity or needing more than the
effort limits to hold (:func:`check_endpoints`), a drive model that does not fit or cannot
hold the endpoints (:func:`check_actuators`, :func:`check_holding_drives`), and endpoints
inside a keep-out box or unreachable via points (:func:`check_path`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..actuators import ActuatorSet
from ..core.errors import ParapathInputError
from ..robots.base import JointKind, RobotModel
from .energy import EnergyMeasure
from .limits import Limits, finite_vector
from .path import PathLimits

__all__ = [
    "Task",
    "as_robot_model",
    "check_actuators",
    "check_endpoints",
    "check_holding_drives",
    "check_path",
    "check_task",
    "default_robot",
    "holding_torque",
]


@dataclass(frozen=True, eq=False)
class Task:
    """A rest-to-rest move between two configurations of the actuated joints (SI).

    Attributes
    ----------
    start, end : ndarray, shape (n,)
        Joint coordinates at rest at t = 0 and t = T (rad or m per joint).
    """

    start: np.ndarray
    end: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", finite_vector(self.start, "task start"))
        object.__setattr__(self, "end", finite_vector(self.end, "task end"))
        if self.start.shape != self.end.shape:
            raise ParapathInputError(
                f"task start has {self.start.size} joints and end {self.end.size}: give "
                "both for every actuated joint"
            )

    @classmethod
    def from_degrees(cls, start_deg: ArrayLike, end_deg: ArrayLike) -> Task:
        """Task from revolute joint angles in degrees."""
        return cls(np.radians(start_deg), np.radians(end_deg))

    @classmethod
    def from_positions(
        cls,
        robot: RobotModel | Any,
        position_start: ArrayLike,
        position_end: ArrayLike,
        reference: ArrayLike | None = None,
    ) -> Task:
        """Task from platform-centre positions (m) by the robot's inverse kinematics.

        The start takes the solution nearest ``reference`` (default: the robot's choice);
        the end takes the solution nearest the start, so the move keeps the working modes.
        """
        model = as_robot_model(robot)
        ref = None if reference is None else np.asarray(reference, dtype=float)
        q0 = model.inverse_kinematics(np.asarray(position_start, dtype=float), ref)
        q1 = model.inverse_kinematics(np.asarray(position_end, dtype=float), q0)
        return cls(q0, q1)


def as_robot_model(robot: Any) -> RobotModel:
    """A robot behind the protocol: a RobotModel as is, CaPaMan's data wrapped."""
    from ..robots.capaman.model import Robot as CapamanData

    if isinstance(robot, CapamanData):
        from ..robots.capaman import CapamanModel

        return CapamanModel(robot)
    if isinstance(robot, RobotModel):
        return robot
    raise ParapathInputError(
        f"robot = {robot!r} is not a parapath robot: give a RobotModel (parapath.robots) "
        "or CaPaMan's parapath.robots.capaman.model.Robot"
    )


def check_task(robot: RobotModel, task: Task, limits: Limits, time_guess: float) -> None:
    """The guess time within the time bounds, one task value and at most one effort bound
    per actuated joint."""
    if not (limits.time_min <= time_guess <= limits.time_max):
        raise ParapathInputError(
            f"time_guess = {time_guess:g} s is outside the time bounds "
            f"[{limits.time_min:g}, {limits.time_max:g}] s"
        )
    n = len(robot.actuated)
    if task.start.size != n:
        raise ParapathInputError(
            f"the task gives {task.start.size} joint values, but {robot.name} has "
            f"{n} actuated joints ({', '.join(j.name for j in robot.actuated)})"
        )
    for name in ("torque_min", "torque_max"):
        v = getattr(limits, name)
        if v is not None and v.size not in (1, n):
            raise ParapathInputError(
                f"limits.{name} has {v.size} values; give one or one per actuated joint ({n})"
            )


def check_actuators(robot: RobotModel, act: Any, measure: EnergyMeasure) -> None:
    """The drive model fits the robot; the electrical measures have one."""
    if act is not None and not isinstance(act, ActuatorSet):
        raise ParapathInputError(
            f"actuators = {act!r} must be a parapath.actuators.ActuatorSet or None"
        )
    if act is None and measure.electrical:
        raise ParapathInputError(
            f"energy_measure = '{measure.value}' needs the drive model: give "
            "actuators (parapath.actuators.actuators_from_config; configs take the robot "
            "TOML's [actuators] section)"
        )
    n = len(robot.actuated)
    if act is not None and act.n_joints != n:
        raise ParapathInputError(
            f"actuators describe {act.n_joints} drives, but {robot.name} has {n} actuated joints"
        )


def holding_torque(robot: RobotModel, task: Task) -> np.ndarray:
    """Efforts that hold the start and end poses at rest, shape (2, n), N m (or N)."""
    ends = np.stack([task.start, task.end]).T
    zero = np.zeros_like(ends)
    return robot.motion(ends, zero, zero).tau.T.copy()


def check_holding_drives(robot: RobotModel, task: Task, act: ActuatorSet | None) -> None:
    """Refuse endpoints whose holding torque needs more than a motor's torque or current
    limit (no trajectory can start or end there)."""
    if act is None:
        return
    hold = holding_torque(robot, task).T[:, :, None]  # (n, 2, 1)
    zero = np.zeros_like(hold)
    m = act.motor_states(hold, zero, zero)
    for key, lim, unit in (
        ("motor_torque", act.torque_max, "N m"),
        ("motor_current", act.current_max, "A"),
    ):
        need = np.abs(m[key][:, :, 0])  # (n, 2)
        k, e = np.unravel_index(int(np.argmax(need - lim[:, None])), need.shape)
        if need[k, e] > lim[k]:
            raise ParapathInputError(
                f"{robot.actuated[k].label} needs a {key.replace('_', ' ')} of "
                f"{need[k, e]:.6g} {unit} to hold the pose at the {('start', 'end')[e]}, "
                f"above the drive's limit {lim[k]:.6g} {unit}: no trajectory can start or "
                "end there; choose a larger motor or gear ratio (actuators) or another task"
            )


_ENDS = ("start", "end")


def check_endpoints(robot: RobotModel, task: Task, lim: Limits) -> None:
    """Refuse tasks that no trajectory can solve, before any search (docs/problem.md)."""
    ends = np.stack([task.start, task.end])  # (2, n)
    for name, q in zip(_ENDS, ends, strict=True):
        for j, joint in enumerate(robot.actuated):
            if not (joint.lower - 1e-12 <= q[j] <= joint.upper + 1e-12):
                f = joint.kind.display_factor
                u = joint.kind.display_unit
                raise ParapathInputError(
                    f"task {name}: {joint.name} = {q[j] * f:.6g} {u} is outside its limits "
                    f"[{joint.lower * f:g}, {joint.upper * f:g}] {u}; choose another {name}"
                )
    if np.max(np.abs(task.end - task.start)) < 1e-9:
        raise ParapathInputError(
            "task start and end are the same configuration "
            f"({_display(robot, task.start)}): there is no move to plan; choose "
            "a different end"
        )
    with np.errstate(all="ignore"):
        rest = robot.motion(ends.T, np.zeros_like(ends.T), np.zeros_like(ends.T), singularity=True)
    for j, name in enumerate(_ENDS):
        _check_rest_pose(robot, lim, rest, j, name, ends[j])
        _check_holding_efforts(robot, lim, rest.tau[:, j], name)


def _check_rest_pose(
    robot: RobotModel, lim: Limits, rest: Any, j: int, name: str, q: np.ndarray
) -> None:
    """Endpoint j of the robot's ``motion`` at rest (``rest``) assembles, keeps its passive
    joints within their limits and stays away from a singular pose."""
    if not rest.ok[j]:
        raise ParapathInputError(
            f"task {name} ({_display(robot, q)}) has no assembly; choose another"
        )
    for k, joint in enumerate(robot.passive):
        v = float(rest.passive[k, j])
        if not (joint.lower - 1e-12 <= v <= joint.upper + 1e-12):
            f, u = joint.kind.display_factor, joint.kind.display_unit
            raise ParapathInputError(
                f"task {name} needs {joint.name} = {v * f:.6g} {u}, outside "
                f"[{joint.lower * f:g}, {joint.upper * f:g}] {u}; choose another {name}"
            )
    det = float(rest.singularity[j]) if rest.singularity is not None else 1.0
    if det < lim.min_singularity:
        raise ParapathInputError(
            f"task {name} is too close to a singular pose: singularity measure "
            f"{det:.4g} < min_singularity = {lim.min_singularity:g}; choose another "
            f"{name} or lower limits.min_singularity"
        )


def _check_holding_efforts(robot: RobotModel, lim: Limits, hold: np.ndarray, name: str) -> None:
    """The efforts ``hold`` (n,) that hold an endpoint at rest are within the effort
    bounds."""
    n = len(robot.actuated)
    for k, joint in enumerate(robot.actuated):
        rev = joint.kind is JointKind.REVOLUTE
        unit, effort = ("N m", "torque") if rev else ("N", "force")
        label = joint.label
        hi = None if lim.torque_max is None else float(np.resize(lim.torque_max, n)[k])
        lo = None if lim.torque_min is None else float(np.resize(lim.torque_min, n)[k])
        if hi is not None and hold[k] > hi:
            raise ParapathInputError(
                f"{label} needs {hold[k]:.6g} {unit} to hold the pose at the {name}, "
                f"above its {effort}_max = {hi:.6g} {unit}: no trajectory can start "
                f"or end there; raise the limit to at least the holding {effort}"
            )
        if lo is not None and hold[k] < lo:
            raise ParapathInputError(
                f"{label} needs {hold[k]:.6g} {unit} to hold the pose at the {name}, "
                f"below its {effort}_min = {lo:.6g} {unit}: no trajectory can start "
                f"or end there; lower the limit to at most the holding {effort}"
            )


def check_path(robot: RobotModel, task: Task, path: PathLimits | None) -> None:
    """Refuse endpoints inside a grown keep-out box and unreachable via points."""
    if path is None:
        return
    ends = np.stack([task.start, task.end])
    with np.errstate(all="ignore"):
        pos = robot.platform_pose(ends)[0]  # (2, 3)
    for name, p, dist in zip(_ENDS, pos, path.box_distances(pos).T, strict=True):
        for i, d in enumerate(dist):
            if not d >= path.margin - 1e-12:
                raise ParapathInputError(
                    f"task {name}: the platform centre {np.round(p * 1e3, 3).tolist()} mm is "
                    f"{d * 1e3:.6g} mm from keep-out box {i + 1}, less than the margin "
                    f"{path.margin * 1e3:g} mm; move the {name} or the box"
                )
    for i, v in enumerate(path.points):
        try:
            robot.inverse_kinematics(v)
        except ParapathInputError as exc:
            raise ParapathInputError(
                f"path via point {i + 1} ({np.round(v * 1e3, 3).tolist()} mm) cannot be "
                f"reached: {exc}"
            ) from None


def _display(robot: RobotModel, q: np.ndarray) -> str:
    """Joint values in display units, e.g. ``alpha1 = 60 deg, ...``."""
    return ", ".join(
        f"{j.name} = {v * j.kind.display_factor:.6g} {j.kind.display_unit}"
        for j, v in zip(robot.actuated, q, strict=True)
    )


def default_robot() -> RobotModel:
    from ..robots.capaman import default_capaman

    return default_capaman()
