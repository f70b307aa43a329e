"""The limits of a problem and their constraint objects.

:class:`Limits` holds the bounds a user gives (time, efforts, rates, singularity margin);
:func:`build_constraints` turns them, the robot's joint limits, the Cartesian path limits
and the drive model's motor limits into :class:`Constraint` objects (one limit on one
sampled quantity, like toppra's constraints), grouped into the violation groups of
:func:`group_names`. How far a population breaks them is :mod:`.constraints`. A new
constraint group goes here (and in :func:`group_names`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..actuators import ActuatorSet
from ..core.errors import ParapathInputError
from ..core.validation import check_travel_time
from ..robots.base import JointKind, RobotModel
from .dense import LimitSeries
from .path import PATH_SCALE, PathLimits

__all__ = [
    "CONSTRAINT_NAMES",
    "Constraint",
    "Limits",
    "build_constraints",
    "finite_vector",
    "group_names",
    "torque_scale",
]

#: CaPaMan's constraint groups, in the column order of :attr:`Evaluation.violation`
#: (other robots: ``TrajectoryProblem.constraint_names``).
CONSTRAINT_NAMES = (
    "assembly",
    "alpha",
    "stroke",
    "singularity",
    "torque",
    "velocity",
    "acceleration",
    "jerk",
    "time",
)


def finite_vector(
    value: float | Sequence[float] | np.ndarray, name: str, n: int | None = None
) -> np.ndarray:
    """A finite, read-only 1-D float vector (a scalar is broadcast to n entries)."""
    arr = np.asarray(value, dtype=float)
    if n is not None:
        arr = np.broadcast_to(arr, (n,))
    arr = np.atleast_1d(arr).astype(float).copy()
    if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ParapathInputError(f"{name} = {value!r} must be a finite number or vector")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Limits:
    """Bounds of the problem (SI). ``None`` leaves a bound out.

    Attributes
    ----------
    time_min, time_max : float, s
        Travel-time bounds (paper example: 1 and 3 s).
    torque_min, torque_max : ndarray (n,) or (1,), or None, N m (N for prismatic actuators)
        Actuator effort bounds of Eq. (9), per actuated joint (one value: every joint).
    velocity_max, acceleration_max, jerk_max : float or None
        Bounds on |q_dot|, |q_ddot|, |q_dddot| of every actuated joint (rad/s^j or m/s^j).
    min_singularity : float
        Lower bound on the Hadamard ratio of the closure Jacobian (1 = far from a forward
        singularity, 0 = singular); the prototype's workspace stays above 0.7.
    """

    time_min: float = 1.0
    time_max: float = 3.0
    torque_min: np.ndarray | None = None
    torque_max: np.ndarray | None = None
    velocity_max: float | None = None
    acceleration_max: float | None = None
    jerk_max: float | None = None
    min_singularity: float = 0.1

    def __post_init__(self) -> None:
        if not (math.isfinite(self.time_min) and math.isfinite(self.time_max)):
            raise ParapathInputError("time bounds must be finite")
        if not (0.0 < self.time_min <= self.time_max):
            raise ParapathInputError(
                f"time bounds [{self.time_min:g}, {self.time_max:g}] s are not allowed: "
                "need 0 < time_min <= time_max"
            )
        check_travel_time(self.time_min, "time_min")
        check_travel_time(self.time_max, "time_max")
        for name in ("torque_min", "torque_max"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, finite_vector(v, name))
        if (
            self.torque_min is not None
            and self.torque_max is not None
            and self.torque_min.size in (1, self.torque_max.size, max(self.torque_min.size, 1))
            and (self.torque_max.size == 1 or self.torque_min.size in (1, self.torque_max.size))
            and np.any(self.torque_min >= self.torque_max)
        ):
            raise ParapathInputError(
                f"effort bounds [{self.torque_min.tolist()}, {self.torque_max.tolist()}] (N m "
                "or N) are inverted: need torque_min < torque_max for every actuated joint"
            )
        for name in ("velocity_max", "acceleration_max", "jerk_max"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v > 0.0):
                raise ParapathInputError(f"{name} = {v!r} must be finite and > 0")
        if not (0.0 <= self.min_singularity < 1.0):
            raise ParapathInputError(
                f"min_singularity = {self.min_singularity!r} must be in [0, 1)"
            )


@dataclass(frozen=True)
class Constraint:
    """One limit of the problem, evaluated on sampled states (like toppra's constraints).

    Attributes
    ----------
    name : str
        E.g. ``"torque_max"``; the key of the dense check's record.
    group : str
        Violation group (column of :attr:`Evaluation.violation`), e.g. ``"torque"``.
    key : str
        The sampled quantity (a key of the problem's state dict: ``q``, ``q_dot``, ``tau``,
        ``passive``, ``singularity``, ...), shape (k, P, N).
    bound : ndarray, shape (k,)
    upper : bool
        ``value <= bound`` (True) or ``value >= bound`` (False).
    scale : float
        Normalisation of the per-sample constraint and of the group's violation.
    unit : str
    absolute : bool
        Constrain ``|value|`` (rates).
    gradient : bool
        Part of :meth:`TrajectoryProblem.sample_constraints` (False for the actuated-joint
        limits, which the design bounds imply).
    needs_assembly : bool
        Meaningless where the mechanism does not assemble (dynamics, passive joints).
    over : {"every", "some"}
        ``"every"``: the bound holds at every sample (the limits); ``"some"``: at one sample
        at least, which the optimiser chooses (via points): :meth:`excess` is then the
        smallest excess over the samples, shape (k, P, 1), and the continuous-time check
        minimises it between the samples (:meth:`TrajectoryProblem.dense_check`).
    """

    name: str
    group: str
    key: str
    bound: np.ndarray
    upper: bool
    scale: float
    unit: str
    absolute: bool = False
    gradient: bool = True
    needs_assembly: bool = True
    over: Literal["every", "some"] = "every"

    def values(self, d: dict[str, np.ndarray]) -> np.ndarray:
        """The constrained quantity (k, P, N)."""
        v = d[self.key]
        return np.abs(v) if self.absolute else v

    def excess(self, d: dict[str, np.ndarray]) -> np.ndarray:
        """How far each sample is beyond the bound (k, P, N), in ``unit`` (<= 0: held).

        With ``over = "some"``: the smallest excess over the samples (k, P, 1); where no
        sample is finite (nothing assembles) it is ``scale`` (normalised: +1).
        """
        v = self.values(d)
        b = self.bound[:, None, None]
        ex = v - b if self.upper else b - v
        if self.over == "some":
            ex = ex.min(axis=-1, keepdims=True)
            ex = np.where(np.isfinite(ex), ex, self.scale)
        return ex

    def series(self, d: dict[str, np.ndarray]) -> LimitSeries:
        """The sampled ratios for the continuous-time check."""
        return LimitSeries(
            self.name, self.unit, self.values(d), self.bound, self.upper, self.scale
        )


def group_names(
    robot: RobotModel, path: PathLimits | None = None, actuators: ActuatorSet | None = None
) -> tuple[str, ...]:
    """Violation groups of a robot's problem (CaPaMan: CONSTRAINT_NAMES), then ``path``
    and ``via`` when the problem has keep-out boxes or via points, then the motor limits
    that a drive model bounds (``motor_torque``, ``motor_current``, ``motor_speed``)."""
    passive = (robot.passive_group,) if robot.passive else ()
    extra: tuple[str, ...] = ()
    if path is not None:
        extra = (("path",) if path.boxes.size else ()) + (("via",) if path.points.size else ())
    if actuators is not None:
        extra = extra + tuple(
            f"motor_{name}"
            for name in ("torque", "current", "speed")
            if np.any(np.isfinite(getattr(actuators, f"{name}_max")))
        )
    return (
        "assembly",
        robot.joint_group,
        *passive,
        "singularity",
        "torque",
        "velocity",
        "acceleration",
        "jerk",
        "time",
        *extra,
    )


def _bounds(
    prefix: str,
    group: str,
    key: str,
    bounds: Mapping[str, np.ndarray | None],
    scale: float,
    unit: str,
    **kw: Any,
) -> list[Constraint]:
    """The ``{prefix}_min`` / ``{prefix}_max`` constraints of the given bounds, in order."""
    return [
        Constraint(f"{prefix}_{side}", group, key, b, side == "max", scale, unit, **kw)
        for side, b in bounds.items()
        if b is not None
    ]


def build_constraints(
    robot: RobotModel,
    lim: Limits,
    path: PathLimits | None = None,
    drives: ActuatorSet | None = None,
) -> tuple[Constraint, ...]:
    """Every limit of a problem as constraint objects, in the order of
    :meth:`TrajectoryProblem.sample_constraints`' blocks (joint limits first, not in g):
    joints, passive joints, singularity, efforts, rates, path, motors."""
    out = _joint_constraints(robot, lim)
    if path is not None:
        out += _path_constraints(path)
    if drives is not None:
        out += _motor_constraints(drives)
    return tuple(out)


def _unit(joints: Sequence[Any]) -> str:
    """The unit of joint coordinates: rad, m, or SI for a mix."""
    units = {JointKind.REVOLUTE: "rad", JointKind.PRISMATIC: "m"}
    return units[joints[0].kind] if len({j.kind for j in joints}) == 1 else "SI"


def _joint_constraints(robot: RobotModel, lim: Limits) -> list[Constraint]:
    """The joint, passive-joint, singularity, effort and rate limits."""
    act = robot.actuated
    n = len(act)
    q_unit = _unit(act)
    span = float(max(j.upper - j.lower for j in act))
    grp = robot.joint_group
    joint_bounds = {
        "max": np.array([j.upper for j in act]),
        "min": np.array([j.lower for j in act]),
    }
    out = _bounds(grp, grp, "q", joint_bounds, span, q_unit, gradient=False, needs_assembly=False)
    if robot.passive:
        pas = robot.passive
        p_span = float(max(j.upper - j.lower for j in pas))
        pg = robot.passive_group
        p_bounds = {
            "min": np.array([j.lower for j in pas]),
            "max": np.array([j.upper for j in pas]),
        }
        out += _bounds(pg, pg, "passive", p_bounds, p_span, _unit(pas))
    sing = np.array([lim.min_singularity])
    out.append(Constraint("singularity", "singularity", "singularity", sing, False, 1.0, "1"))
    t_unit = "N m" if act[0].kind is JointKind.REVOLUTE else "N"
    t_bounds = {
        "max": None if lim.torque_max is None else np.resize(lim.torque_max, n),
        "min": None if lim.torque_min is None else np.resize(lim.torque_min, n),
    }
    out += _bounds("torque", "torque", "tau", t_bounds, torque_scale(lim), t_unit)
    for name, key, j, bound in (
        ("velocity", "q_dot", 1, lim.velocity_max),
        ("acceleration", "q_ddot", 2, lim.acceleration_max),
        ("jerk", "q_dddot", 3, lim.jerk_max),
    ):
        if bound is not None:
            out.append(
                Constraint(
                    name,
                    name,
                    key,
                    np.full(n, bound),
                    True,
                    bound,
                    f"{q_unit}/s^{j}" if j > 1 else f"{q_unit}/s",
                    absolute=True,
                    needs_assembly=False,
                )
            )
    return out


def _path_constraints(path: PathLimits) -> list[Constraint]:
    """One constraint per keep-out box (group ``path``) and per via point (``via``)."""
    out = [
        Constraint(
            f"keep_out{i + 1}",
            "path",
            f"keep_out{i + 1}",
            np.array([path.margin]),
            False,
            PATH_SCALE,
            "m",
        )
        for i in range(path.boxes.shape[0])
    ]
    out += [
        Constraint(
            f"via{i + 1}",
            "via",
            f"via{i + 1}",
            np.array([path.via_tolerance]),
            True,
            PATH_SCALE,
            "m",
            needs_assembly=False,
            over="some",
        )
        for i in range(path.points.shape[0])
    ]
    return out


def _motor_constraints(drives: ActuatorSet) -> list[Constraint]:
    """The drive model's finite motor torque, current and speed limits."""
    out = []
    for name, key, unit, assembly in (
        ("torque", "motor_torque", "N m", True),
        ("current", "motor_current", "A", True),
        ("speed", "motor_speed", "rad/s", False),
    ):
        bound = getattr(drives, f"{name}_max")
        if np.any(np.isfinite(bound)):
            finite = bound[np.isfinite(bound)]
            out.append(
                Constraint(
                    f"motor_{name}_max",
                    f"motor_{name}",
                    key,
                    bound,
                    True,
                    float(finite.max()),
                    unit,
                    absolute=True,
                    needs_assembly=assembly,
                )
            )
    return out


def torque_scale(lim: Limits) -> float:
    """Normalisation of torque violations: the largest |bound| given, at least 1 mN m."""
    vals = [np.abs(b).max() for b in (lim.torque_min, lim.torque_max) if b is not None]
    return float(max([*vals, 1e-3]))
