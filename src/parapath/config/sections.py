"""The task, path and limits sections of a config, in display units, turned into SI objects."""

from __future__ import annotations

import inspect
import math
import re
from collections.abc import Mapping
from typing import Any, cast

import numpy as np

from ..core.errors import ParapathInputError
from ..core.validation import (
    LIMITS,
    check_path_length,
    check_real,
)
from ..problem import Limits, PathLimits, Task
from ..robots import JointKind, RobotModel

#: Joint-coordinate task keys of any robot: ``<joint_group>_(start|end)_(deg|mm)``.
_JOINT_KEY = re.compile(r"[a-z][a-z0-9]*_(start|end)_(deg|mm)")


_ORIENTATION_KEYS = ("orientation_start_deg", "orientation_end_deg")


#: Limit keys per actuator kind: (effort max, effort min, velocity, acceleration, jerk) and
#: their SI factor (deg -> rad, mm -> m).
_LIMIT_KEYS = {
    JointKind.REVOLUTE: (
        ("torque_max_nm", "torque_min_nm"),
        ("velocity_max_deg_s", "acceleration_max_deg_s2", "jerk_max_deg_s3"),
        math.pi / 180.0,
    ),
    JointKind.PRISMATIC: (
        ("force_max_n", "force_min_n"),
        ("velocity_max_mm_s", "acceleration_max_mm_s2", "jerk_max_mm_s3"),
        1e-3,
    ),
}


def _numbers(where: str, value: Any, n: int | None = 3, per: int = 3) -> np.ndarray:
    """Finite numbers: exactly ``n``, or (``n = None``) one or ``per`` (one per joint)."""
    vals = value if isinstance(value, list) else [value]
    if n is None and len(vals) not in (1, per):
        raise ParapathInputError(
            f"config '{where}' = {value!r} must be one number or a list of {per} (one per "
            "actuated joint)"
        )
    if (n is not None and len(vals) != n) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in vals
    ):
        what = f"{n} numbers" if n else f"one number or a list of {per} numbers"
        raise ParapathInputError(f"config '{where}' = {value!r} must be {what}")
    try:
        arr = np.array([float(v) for v in vals])
    except OverflowError:
        raise ParapathInputError(f"config '{where}' = {value!r} is too large") from None
    if not np.all(np.isfinite(arr)):
        raise ParapathInputError(f"config '{where}' = {value!r} must be finite")
    return arr


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _point_list(where: str, value: Any, *, boxes: bool) -> np.ndarray:
    """mm points from a config list: via points [[x, y, z], ...] (or one [x, y, z]); boxes
    [[x0, y0, z0], [x1, y1, z1]] or a list of such pairs. Returns m, (k, 3) or (k, 2, 3)."""
    what = (
        "a box [[x0, y0, z0], [x1, y1, z1]] or a list of boxes (mm)"
        if boxes
        else "a list of points [[x, y, z], ...] (mm)"
    )

    def triple(v: Any) -> bool:
        return isinstance(v, list) and len(v) == 3 and all(_is_number(c) for c in v)

    if not isinstance(value, list) or not value:
        raise ParapathInputError(f"config '{where}' = {value!r} must be {what}")
    if boxes:
        if len(value) == 2 and all(triple(c) for c in value):
            items = [value]
        elif all(isinstance(b, list) and len(b) == 2 and all(triple(c) for c in b) for b in value):
            items = value
        else:
            raise ParapathInputError(f"config '{where}' = {value!r} must be {what}")
    elif triple(value):
        items = [value]
    elif all(triple(v) for v in value):
        items = value
    else:
        raise ParapathInputError(f"config '{where}' = {value!r} must be {what}")
    _, most, why = LIMITS["path_items"]
    if len(items) > most:
        raise ParapathInputError(
            f"config '{where}' has {len(items)} entries, over the {int(most)} allowed ({why})"
        )
    try:
        arr = np.array(items, dtype=float)
    except OverflowError:
        raise ParapathInputError(f"config '{where}' = {value!r} is too large") from None
    lo, hi, why = LIMITS["position_m"]
    bad = ~np.isfinite(arr) | (np.abs(arr) > hi * 1e3)
    if bad.any():
        v = arr[bad][0]
        raise ParapathInputError(
            f"config '{where}' has a coordinate {float(v):g} mm outside the allowed "
            f"[{lo * 1e3:g}, {hi * 1e3:g}] mm ({why})"
        )
    return arr * 1e-3


def _path_from_config(section: Mapping[str, Any]) -> PathLimits | None:
    """The ``[path]`` section as PathLimits (None without boxes and via points)."""
    if not section:
        return None
    boxes = (
        _point_list("path.keep_out_mm", section["keep_out_mm"], boxes=True)
        if "keep_out_mm" in section
        else np.zeros((0, 2, 3))
    )
    via = (
        _point_list("path.via_mm", section["via_mm"], boxes=False)
        if "via_mm" in section
        else np.zeros((0, 3))
    )
    margin = check_path_length(
        "config 'path.keep_out_margin_mm'",
        section.get("keep_out_margin_mm", 0.0),
        "path_margin_m",
        "mm",
    )
    tol = check_path_length(
        "config 'path.via_tolerance_mm'",
        section.get("via_tolerance_mm", 1.0),
        "via_tolerance_m",
        "mm",
    )
    for i, (lo, hi) in enumerate(boxes):
        if not np.all(lo < hi):
            raise ParapathInputError(
                f"config 'path.keep_out_mm' box {i + 1} = {(boxes[i] * 1e3).tolist()} mm: the "
                "first corner must be below the second on every axis (x0 < x1, y0 < y1, z0 < z1)"
            )
    try:
        path = PathLimits(boxes, margin * 1e-3, via, tol * 1e-3)
    except ParapathInputError as exc:
        raise ParapathInputError(f"config 'path': {exc}") from None
    return path if path.active else None


def _joint_kind(robot: RobotModel, what: str) -> JointKind:
    """The one kind of the robot's actuated joints (configs give one unit per key)."""
    kinds = {j.kind for j in robot.actuated}
    if len(kinds) != 1:
        raise ParapathInputError(
            f"{robot.name} has revolute and prismatic actuated joints: {what} in a config "
            "needs one kind; give the task by positions and the limits in Python (SI)"
        )
    return next(iter(kinds))


def _task_from_config(
    robot: RobotModel, task_in: Mapping[str, Any], user_task: Mapping[str, Any]
) -> Task:
    """The ``[task]`` section: joint coordinates (deg or mm) or platform poses (mm, deg)."""
    grp = robot.joint_group
    given = set(user_task)
    joint_like = {k for k in given if _JOINT_KEY.fullmatch(k) or k.endswith(("_deg", "_mm"))}
    joint_like -= {"position_start_mm", "position_end_mm", *_ORIENTATION_KEYS}
    if joint_like:
        first = next(k for k in user_task if k in joint_like)
        unit = _joint_kind(robot, f"task.{first}").display_unit
    else:
        kinds = {j.kind for j in robot.actuated}
        unit = next(iter(kinds)).display_unit if len(kinds) == 1 else "deg"
    joint_keys = (f"{grp}_start_{unit}", f"{grp}_end_{unit}")
    others = [k for k in user_task if k in joint_like and k not in joint_keys]
    if others:
        raise ParapathInputError(
            f"config 'task.{others[0]}' does not fit the {robot.name} robot: its joints are "
            f"given as {joint_keys[0]} and {joint_keys[1]}"
        )
    if given & {"position_start_mm", "position_end_mm"} and given & set(joint_keys):
        raise ParapathInputError(
            f"config 'task' gives both joint coordinates ({grp}_*_{unit}) and positions "
            "(position_*_mm): give one of the two"
        )
    orient = given & set(_ORIENTATION_KEYS)
    if orient and len(orient) != 2:
        raise ParapathInputError(
            "config 'task' needs both orientation_start_deg and orientation_end_deg, or neither"
        )
    use_positions = "position_start_mm" in user_task or (
        not given & set(joint_keys) and "position_start_mm" in task_in
    )
    if orient and not use_positions:
        raise ParapathInputError(
            "config 'task.orientation_*_deg' needs the positions too (position_start_mm and "
            "position_end_mm): an orientation alone is not a pose"
        )
    if use_positions:
        p_start = _numbers("task.position_start_mm", task_in["position_start_mm"]) * 1e-3
        p_end = _numbers("task.position_end_mm", task_in["position_end_mm"]) * 1e-3
        o_start = o_end = None
        if orient:
            _check_takes_orientation(robot)
            o_start, o_end = (
                np.radians(_numbers(f"task.{k}", task_in[k])) for k in _ORIENTATION_KEYS
            )
        q0 = _ik(robot, p_start, None, o_start, "start")
        q1 = _ik(robot, p_end, q0, o_end, "end")
        return Task(q0, q1)
    missing = [k for k in joint_keys if k not in task_in]
    if missing:
        raise ParapathInputError(
            f"config 'task' needs {joint_keys[0]} and {joint_keys[1]} (or "
            "position_start_mm and position_end_mm)"
        )
    n = len(robot.actuated)
    factor = 1e-3 if unit == "mm" else math.pi / 180.0
    return Task(
        _numbers(f"task.{joint_keys[0]}", task_in[joint_keys[0]], n) * factor,
        _numbers(f"task.{joint_keys[1]}", task_in[joint_keys[1]], n) * factor,
    )


def _check_takes_orientation(robot: RobotModel) -> None:
    """A robot whose inverse kinematics has no ``orientation`` keyword positions only."""
    try:
        params = inspect.signature(robot.inverse_kinematics).parameters
    except (TypeError, ValueError):  # a builtin without a signature: let the call decide
        return
    if "orientation" not in params:
        raise ParapathInputError(
            f"config 'task.orientation_start_deg': the {robot.name} robot cannot take an "
            "orientation (its inverse kinematics places the platform centre only); remove "
            "task.orientation_start_deg and task.orientation_end_deg"
        )


def _ik(
    robot: RobotModel,
    position: np.ndarray,
    reference: np.ndarray | None,
    orientation: np.ndarray | None,
    end: str,
) -> np.ndarray:
    where = f"task.position_{end}_mm" + (
        f" / task.orientation_{end}_deg" if orientation is not None else ""
    )
    try:
        if orientation is None:
            return robot.inverse_kinematics(position, reference)
        # The orientation keyword is optional in the protocol (6-DOF platforms take it).
        ik = cast(Any, robot).inverse_kinematics
        return ik(position, reference, orientation=orientation)
    except ParapathInputError as exc:
        raise ParapathInputError(f"config '{where}': {exc}") from None


def _limits_from_config(
    robot: RobotModel, lim_in: Mapping[str, Any], t_min: float, t_max: float
) -> Limits:
    """The ``[limits]`` section in SI: torques (N m) and deg-based rates for revolute
    actuators, forces (N) and mm-based rates for prismatic ones."""
    given = [k for k in lim_in if k != "min_singularity"]
    kind = _joint_kind(robot, f"limits.{given[0]}") if given else JointKind.REVOLUTE
    for other, (efforts, rates, _) in _LIMIT_KEYS.items():
        if other is kind:
            continue
        wrong = [k for k in given if k in (*efforts, *rates)]
        if wrong:
            right_e, right_r, _ = _LIMIT_KEYS[kind]
            k = wrong[0]
            right = dict(zip((*efforts, *rates), (*right_e, *right_r), strict=True))[k]
            raise ParapathInputError(
                f"config 'limits.{k}' is for {other.value} actuators, but the actuated joints "
                f"of {robot.name} are {kind.value}: use limits.{right}"
            )
    (e_max, e_min), rate_keys, factor = _LIMIT_KEYS[kind]
    for key in rate_keys:
        if key in lim_in:
            check_real(f"config 'limits.{key}'", lim_in[key])
        if key in lim_in and not (math.isfinite(lim_in[key]) and lim_in[key] > 0):
            raise ParapathInputError(
                f"config 'limits.{key}' = {lim_in[key]!r} must be finite and > 0"
            )
    n = len(robot.actuated)

    def effort(key: str) -> np.ndarray | None:
        if key not in lim_in:
            return None
        return np.broadcast_to(_numbers(f"limits.{key}", lim_in[key], None, n), n)

    def rate(key: str) -> float | None:
        return None if key not in lim_in else float(lim_in[key]) * factor

    # The robot file's effort limits (MJCF actuator forcerange, URDF effort), unless the
    # config gives its own.
    from_file = getattr(robot, "effort_limits", None)
    t_lo, t_hi = effort(e_min), effort(e_max)
    if from_file is not None and t_lo is None and t_hi is None:
        t_lo, t_hi = (np.asarray(v, dtype=float) for v in from_file)
    return Limits(
        time_min=t_min,
        time_max=t_max,
        torque_min=t_lo,
        torque_max=t_hi,
        velocity_max=rate(rate_keys[0]),
        acceleration_max=rate(rate_keys[1]),
        jerk_max=rate(rate_keys[2]),
        min_singularity=check_real(
            "config 'limits.min_singularity'", lim_in.get("min_singularity", 0.1)
        ),
    )
