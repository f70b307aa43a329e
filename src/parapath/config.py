"""Problem configuration files and named presets.

A config is a TOML file (or a mapping of the same layout) with the sections below; every
key is optional and defaults to the paper's numerical example (Section 5). Units are in
the key names (deg, mm, s, N m) and converted to SI here::

    preset = "paper"                  # start from a named preset (default "paper")

    [task]                            # either crank angles ...
    alpha_start_deg = [60, 50, 80]    # (<group>_start_deg for revolute, _mm for prismatic
    alpha_end_deg = [90, 120, 100]    #  actuators: the robot's joint_group, e.g. theta)
    # position_start_mm = [x, y, z]   # ... or platform-centre positions (inverse kinematics)
    # position_end_mm = [x, y, z]
    # orientation_start_deg = [yaw, pitch, roll]   # with positions, for a 6-DOF platform:
    # orientation_end_deg = [yaw, pitch, roll]     # Z-Y-X angles of the platform

    [objective]
    weights = [0.8, 0.2]              # (w1, w2), normalised to sum to one
    energy_measure = "mean_absolute_power"   # or "electrical", "mean_electrical_power"
    # actuators = true                # the drive model and motor limits (docs/actuators.md);
                                      # default: on with the electrical measures

    [time]
    guess_s = 2.0                     # T0 of the guess trajectory
    min_s = 1.0
    max_s = 3.0

    [trajectory]
    n_ctrl = 8                        # control points per crank
    samples_per_span = 25             # quadrature grid: samples per knot span (>= 8)
    # n_samples = 101                 # or an explicit odd sample count (>= 8 per span)
    zero_acceleration = false
    guess_shape = 0.0

    [limits]                          # all optional
    torque_max_nm = 1.0               # scalar or one per actuated joint (revolute)
    torque_min_nm = -1.0
    velocity_max_deg_s = 200
    acceleration_max_deg_s2 = 2000
    jerk_max_deg_s3 = 50000
    # force_max_n = 800               # prismatic actuators instead: forces in N and rates
    # force_min_n = -800              # in mm/s^j (velocity_max_mm_s,
    # velocity_max_mm_s = 300         # acceleration_max_mm_s2, jerk_max_mm_s3)
    min_singularity = 0.1

    [path]                            # optional Cartesian limits on the platform centre
    keep_out_mm = [[-127.5, -200, -1300], [127.5, 200, -1080]]   # a box (or a list of boxes)
    keep_out_margin_mm = 5            # clearance from the box (default 0)
    via_mm = [[-152.5, 0, -1075]]     # via points, passed within the tolerance
    via_tolerance_mm = 2              # (default 1)

    [robot]                           # overrides of parapath/robots/capaman/data/capaman.toml, or
    # file = "my_robot.toml"          # a robot file (relative to this config), or
    # kind = "mjcf"                   # a robot from an MJCF file (docs/mjcf.md):
    # file = "five_bar.xml"           #   the MJCF file (relative to this config),
    # actuated = ["j1", "j2"]         #   the actuated joints, platform = "<site/body>"
    [robot.actuators]                 # overrides of the robot's drives (docs/actuators.md)
    # regeneration = "bus"

    [optimizer]
    method = "hybrid"
    seed = 0
"""

from __future__ import annotations

import copy
import inspect
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np

from .actuators import robot_actuators
from .core.errors import ParapathInputError
from .core.validation import (
    LIMITS,
    check_budget,
    check_int,
    check_path_length,
    check_real,
    check_seed,
    check_weights,
    read_toml,
)
from .problem import EnergyMeasure, Limits, PathLimits, Task, TrajectoryProblem
from .robots import JointKind, RobotModel, _mjcf_model, load_robot_model, robot_model
from .robots.capaman.model import (
    PAPER_ALPHA_END,
    PAPER_ALPHA_START,
    PAPER_DURATION,
    PAPER_END_DEG,
    PAPER_START_DEG,
)

__all__ = [
    "PAPER_ALPHA_END",
    "PAPER_ALPHA_START",
    "PAPER_WEIGHTS",
    "PRESETS",
    "OptimizerConfig",
    "load_config",
    "paper_problem",
    "problem_from_config",
]

#: The three weightings (w1, w2) of the paper's Table 2.
PAPER_WEIGHTS = ((0.8, 0.2), (0.5, 0.5), (0.2, 0.8))

#: The paper's example move (Section 5): crank angles at the start and end, rad.

#: Named presets. ``paper``: Section 5 with the energy measure that reproduces Table 2.
PRESETS: dict[str, dict[str, Any]] = {
    "paper": {
        "task": {
            "alpha_start_deg": list(PAPER_START_DEG),
            "alpha_end_deg": list(PAPER_END_DEG),
        },
        "objective": {"weights": [0.8, 0.2], "energy_measure": "mean_absolute_power"},
        "time": {"guess_s": PAPER_DURATION, "min_s": 1.0, "max_s": 3.0},
        "trajectory": {
            "n_ctrl": 8,
            "samples_per_span": 25,
            "zero_acceleration": False,
            "guess_shape": 0.0,
        },
        "limits": {"min_singularity": 0.1},
        "robot": {},
        "optimizer": {"method": "hybrid", "seed": 0},
    },
    # A Delta pick-to-place move: the outbound ground segment of the Adept cycle (305 mm
    # across at 1.1 m below the base), rest to rest.
    "delta": {
        "task": {
            "position_start_mm": [-152.5, 0.0, -1100.0],
            "position_end_mm": [152.5, 0.0, -1100.0],
        },
        "objective": {"weights": [0.5, 0.5], "energy_measure": "absolute"},
        "time": {"guess_s": 0.5, "min_s": 0.1, "max_s": 1.0},
        "trajectory": {
            "n_ctrl": 8,
            "samples_per_span": 25,
            "zero_acceleration": False,
            "guess_shape": 0.0,
        },
        "limits": {"min_singularity": 0.05},
        "robot": {"kind": "delta"},
        "optimizer": {"method": "hybrid", "seed": 0},
    },
    # A robot from an MJCF file (docs/mjcf.md): no task of its own (the config gives it);
    # the singularity bound is off, as the MJCF measure is scaled differently from the
    # closed forms' (give limits.min_singularity for the file's mechanism).
    "mjcf": {
        "task": {},
        "objective": {"weights": [0.5, 0.5], "energy_measure": "absolute"},
        "time": {"guess_s": 1.0, "min_s": 0.2, "max_s": 5.0},
        "trajectory": {
            "n_ctrl": 8,
            "samples_per_span": 25,
            "zero_acceleration": False,
            "guess_shape": 0.0,
        },
        "limits": {"min_singularity": 0.0},
        "robot": {"kind": "mjcf"},
        "optimizer": {"method": "hybrid", "seed": 0},
    },
}

#: The preset a config starts from when it names none: by its robot kind.
_DEFAULT_PRESET = {"capaman": "paper", "delta": "delta", "mjcf": "mjcf", "urdf": "mjcf"}

_SCHEMA: dict[str, dict[str, tuple[type, ...]]] = {
    "task": {
        "alpha_start_deg": (list,),
        "alpha_end_deg": (list,),
        "theta_start_deg": (list,),
        "theta_end_deg": (list,),
        "position_start_mm": (list,),
        "position_end_mm": (list,),
        "orientation_start_deg": (list,),
        "orientation_end_deg": (list,),
    },
    "objective": {"weights": (list,), "energy_measure": (str,), "actuators": (bool,)},
    "time": {"guess_s": (int, float), "min_s": (int, float), "max_s": (int, float)},
    "trajectory": {
        "n_ctrl": (int,),
        "n_samples": (int,),
        "samples_per_span": (int,),
        "zero_acceleration": (bool,),
        "guess_shape": (int, float),
    },
    "limits": {
        "torque_max_nm": (int, float, list),
        "torque_min_nm": (int, float, list),
        "velocity_max_deg_s": (int, float),
        "acceleration_max_deg_s2": (int, float),
        "jerk_max_deg_s3": (int, float),
        "force_max_n": (int, float, list),
        "force_min_n": (int, float, list),
        "velocity_max_mm_s": (int, float),
        "acceleration_max_mm_s2": (int, float),
        "jerk_max_mm_s3": (int, float),
        "min_singularity": (int, float),
    },
    "path": {
        "keep_out_mm": (list,),
        "keep_out_margin_mm": (int, float),
        "via_mm": (list,),
        "via_tolerance_mm": (int, float),
    },
    "optimizer": {
        "method": (str,),
        "seed": (int,),
        "budget": (int,),
        "pop_size": (int,),
        "generations": (int,),
    },
}


@dataclass(frozen=True)
class OptimizerConfig:
    """The ``[optimizer]`` section: method name, seed and optional budget settings."""

    method: str = "hybrid"
    seed: int = 0
    budget: int | None = None
    pop_size: int | None = None
    generations: int | None = None

    @property
    def options(self) -> dict[str, int]:
        """The method options the config sets (``pop_size``, ``generations``)."""
        given = (("pop_size", self.pop_size), ("generations", self.generations))
        return {k: v for k, v in given if v is not None}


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


def _type_name(types: tuple[type, ...]) -> str:
    names = {int: "integer", float: "number", list: "list", str: "string", bool: "true/false"}
    return " or ".join(dict.fromkeys(names[t] for t in types))


def _check_types(data: Mapping[str, Any]) -> None:
    allowed_top = {"preset", "robot", *_SCHEMA}
    for key in data:
        if key not in allowed_top:
            raise ParapathInputError(
                f"unknown config key '{key}'; allowed sections: {', '.join(sorted(allowed_top))}"
            )
    for section, keys in _SCHEMA.items():
        sec = data.get(section, {})
        if not isinstance(sec, Mapping):
            raise ParapathInputError(f"config '{section}' must be a table, got {sec!r}")
        for key, value in sec.items():
            if section == "task" and _JOINT_KEY.fullmatch(key):
                keys = {**keys, key: (list,)}  # <group>_start_deg etc.: checked with the robot
            if key not in keys:
                raise ParapathInputError(
                    f"unknown config key '{section}.{key}'; allowed: {', '.join(sorted(keys))}"
                )
            types = keys[key]
            ok = isinstance(value, types) and not (isinstance(value, bool) and bool not in types)
            if not ok:
                raise ParapathInputError(
                    f"config '{section}.{key}' = {value!r} has the wrong type: expected "
                    f"{_type_name(types)}"
                )


def _merge(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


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


def problem_from_config(
    config: Mapping[str, Any] | None = None, base_dir: Path | None = None
) -> tuple[TrajectoryProblem, OptimizerConfig]:
    """Build the problem and optimizer settings from a config mapping.

    Raises
    ------
    ParapathInputError
        Unknown keys, wrong types, inverted bounds, bad weights, too few control points,
        endpoints outside the limits: a one-line message naming key, value and range.
    """
    from .core.validation import check_nesting

    check_nesting(config, "config")
    config = dict(config or {})
    rob_in = config.get("robot", {})
    kind = rob_in.get("kind", "capaman") if isinstance(rob_in, Mapping) else "capaman"
    preset = config.pop("preset", _DEFAULT_PRESET.get(kind, "paper"))
    if not isinstance(preset, str) or preset not in PRESETS:
        raise ParapathInputError(
            f"preset = {preset!r} is not known; available: {', '.join(sorted(PRESETS))}"
        )
    _check_types(config)
    data = _merge(PRESETS[preset], config)
    task_in = data["task"]
    user_task = config.get("task", {})
    if ("position_start_mm" in user_task) != ("position_end_mm" in user_task):
        raise ParapathInputError(
            "config 'task' needs both position_start_mm and position_end_mm, or neither"
        )

    if not isinstance(data.get("robot", {}), Mapping):
        raise ParapathInputError(
            f"config 'robot' must be a table of robot overrides, got {data['robot']!r}"
        )
    rob = dict(data.get("robot", {}))
    act_over = rob.pop("actuators", None)
    if act_over is not None and not isinstance(act_over, Mapping):
        raise ParapathInputError(
            f"config 'robot.actuators' must be a table of drive settings, got {act_over!r}"
        )
    act_file: Mapping[str, Any] = {}
    if rob.get("kind") in ("mjcf", "urdf"):  # robot.file: the file, relative to the config
        robot = _mjcf_model(rob, base_dir, rob.pop("kind"))
    elif "file" in rob:
        if not isinstance(rob["file"], str):
            raise ParapathInputError(
                f"config 'robot.file' = {rob['file']!r} must be a path (a string)"
            )
        path = Path(rob.pop("file"))
        if base_dir is not None and not path.is_absolute():
            path = base_dir / path
        if set(rob) - {"kind"}:
            raise ParapathInputError("config 'robot' takes either 'file' or overrides, not both")
        robot = load_robot_model(path)
        raw = read_toml(path, "robot file")
        act_file = dict(raw.get("robot", raw)).get("actuators", {}) or {}
        if not isinstance(act_file, Mapping):
            raise ParapathInputError(f"robot file {path}: 'actuators' must be a table")
        if "kind" in rob and rob["kind"] != robot.kind:
            raise ParapathInputError(
                f"config 'robot.kind' = {rob['kind']!r} but the robot file is a {robot.kind!r}"
            )
    else:
        robot = robot_model(rob.pop("kind", "capaman"), rob)

    task = _task_from_config(robot, task_in, user_task)

    obj = data["objective"]
    weights = _numbers("objective.weights", obj["weights"], n=2)
    measure = EnergyMeasure.parse(obj["energy_measure"])
    actuators = None
    if obj.get("actuators", measure.electrical):
        try:
            actuators = robot_actuators(robot, act_file, act_over)
        except ParapathInputError as exc:
            raise ParapathInputError(f"config 'robot.actuators': {exc}") from None
    elif act_over:
        raise ParapathInputError(
            "config 'robot.actuators' is given but the drive model is off: set "
            "objective.actuators = true or use an electrical energy measure"
        )

    tm = data["time"]
    t_min, t_max, t_guess = (
        check_real(f"config 'time.{k}'", tm[k]) for k in ("min_s", "max_s", "guess_s")
    )
    if not (math.isfinite(t_min) and math.isfinite(t_max)) or not (0.0 < t_min <= t_max):
        raise ParapathInputError(
            f"config time bounds min_s = {t_min:g}, max_s = {t_max:g} are not allowed: need "
            "0 < min_s <= max_s"
        )
    limits = _limits_from_config(robot, data["limits"], t_min, t_max)
    tr = data["trajectory"]
    # Not given in the config: TrajectoryProblem's default (DEFAULT_N_CTRL, and with a
    # time-dominant weighting the optimiser refines it: docs/optimizers.md).
    n_ctrl_given: dict[str, Any] = (
        {"n_ctrl": int(tr["n_ctrl"])} if "n_ctrl" in dict(config.get("trajectory", {})) else {}
    )
    path_limits = _path_from_config(data.get("path", {}))
    problem = TrajectoryProblem(
        robot=robot,
        task=task,
        weights=(float(weights[0]), float(weights[1])),
        energy_measure=measure,
        limits=limits,
        time_guess=t_guess,
        **n_ctrl_given,
        n_samples=None if tr.get("n_samples") is None else int(tr["n_samples"]),
        samples_per_span=int(tr["samples_per_span"]),
        zero_acceleration=bool(tr["zero_acceleration"]),
        guess_shape=check_real("config 'trajectory.guess_shape'", tr["guess_shape"]),
        path=path_limits,
        actuators=actuators,
    )
    o = data["optimizer"]
    from .optimizers.api import METHODS

    if o.get("method", "hybrid") not in METHODS:
        raise ParapathInputError(
            f"config 'optimizer.method' = {o['method']!r} is not known; use one of: "
            f"{', '.join(METHODS)}"
        )
    from .core.validation import LIMITS

    check_budget(o.get("budget"), "config 'optimizer.budget'")
    for key in ("pop_size", "generations"):
        if key in o:
            lo, hi, why = LIMITS[key]
            check_int(f"config 'optimizer.{key}'", o[key], int(lo), int(hi), why)
    check_seed(o.get("seed", 0), "config 'optimizer.seed'")
    opt_cfg = OptimizerConfig(
        method=str(o.get("method", "hybrid")),
        seed=int(o.get("seed", 0)),
        budget=o.get("budget"),
        pop_size=o.get("pop_size"),
        generations=o.get("generations"),
    )
    return problem, opt_cfg


def load_config(path: str | Path) -> tuple[TrajectoryProblem, OptimizerConfig]:
    """Load a problem config file (TOML); see the module docstring for the layout."""
    data = read_toml(path, "config file")
    return problem_from_config(data, base_dir=Path(path).parent)


def paper_problem(
    weights: tuple[float, float] = (0.8, 0.2),
    energy_measure: str | EnergyMeasure = EnergyMeasure.MEAN_ABSOLUTE_POWER,
    **trajectory: Any,
) -> TrajectoryProblem:
    """The paper's Section 5 example with the given weighting and energy measure.

    Extra keyword arguments override ``[trajectory]`` settings (``n_ctrl``, ``n_samples``,
    ``samples_per_span``, ``zero_acceleration``, ``guess_shape``).
    """
    w = check_weights(weights)  # exactly two, finite, >= 0
    cfg: dict[str, Any] = {
        "objective": {
            "weights": [w[0], w[1]],
            "energy_measure": EnergyMeasure.parse(energy_measure).value,
        }
    }
    if trajectory:
        cfg["trajectory"] = dict(trajectory)
    return problem_from_config(cfg)[0]
