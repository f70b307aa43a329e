"""The trajectory optimisation problem of the paper (Eqs. 7-14), batched.

A design vector holds the free control points of the robot's actuated-joint splines (SI;
those the rest-to-rest conditions fix are not design variables) followed by the travel time
T (s). The robot enters only through the robot protocol
(:class:`parapath.robots.base.RobotModel`): its joints, limits and batched inverse dynamics.
:meth:`TrajectoryProblem.evaluate` maps a (population, n_var) array to the cost
``f = w1 E / E0 + w2 T / T0``, the energy, the time and the constraint violations, in one
batched call through the kinematics-dynamics kernel. Formulas: ``docs/problem.md``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from functools import lru_cache
from typing import Any, Literal, cast

import numpy as np
from numpy.typing import ArrayLike

from .actuators import ActuatorSet
from .compiled import (
    KEY_ROWS,
    MAX_DRIVES,
    CompiledKernel,
    KernelChoice,
    MeasureCode,
    kernel_choice,
    pack_constraints,
    pack_drive,
)
from .continuous import (
    NEAR_ACTIVE,
    DenseCheck,
    LimitCheck,
    LimitSeries,
    dense_grid_size,
    hotspots,
    peak_windows,
    summarise_limits,
    worse,
    zoom_grid,
)
from .core.errors import ParapathInputError
from .core.validation import (
    check_design_array,
    check_guess_shape,
    check_int,
    check_n_ctrl,
    check_n_samples,
    check_travel_time,
    check_weights,
)
from .path import PATH_SCALE, PathLimits, box_signed_distance, via_distance
from .robots.base import JointKind, RobotModel
from .trajectory import (
    DEGREE,
    RestToRest,
    SplineTrajectory,
    basis_matrices,
    polynomial_guess,
    uniform_basis_matrices,
)

__all__ = [
    "CONSTRAINT_NAMES",
    "ENERGY_UNITS",
    "EnergyMeasure",
    "Evaluation",
    "Limits",
    "PathLimits",
    "Task",
    "TrajectoryProblem",
    "energy_from_power",
    "energy_unit",
    "grid_size",
    "simpson_weights",
]


class EnergyMeasure(StrEnum):
    """How the actuating energy E of Eq. (9) is measured (docs/problem.md)."""

    ABSOLUTE = "absolute"  #: integral of sum |tau alpha_dot| dt, J
    MEAN_ABSOLUTE_POWER = "mean_absolute_power"  #: the same divided by T, W (paper preset)
    POSITIVE = "positive"  #: integral of sum max(tau alpha_dot, 0) dt, J
    TORQUE_SQUARED = "torque_squared"  #: integral of sum tau^2 dt, N^2 m^2 s
    NET = "net"  #: Eq. (9) literally, integral of sum tau alpha_dot dt, J
    #: Energy the drives draw (motor, gearbox, regeneration mode: docs/actuators.md), J
    ELECTRICAL = "electrical"
    MEAN_ELECTRICAL_POWER = "mean_electrical_power"  #: the same divided by T, W

    @property
    def electrical(self) -> bool:
        """Whether the measure needs the drive model (``TrajectoryProblem.actuators``)."""
        return self in (EnergyMeasure.ELECTRICAL, EnergyMeasure.MEAN_ELECTRICAL_POWER)

    @classmethod
    def parse(cls, value: str | EnergyMeasure) -> EnergyMeasure:
        """Validate a measure name; raises ParapathInputError naming the allowed ones."""
        try:
            return cls(value)
        except ValueError:
            allowed = ", ".join(m.value for m in cls)
            raise ParapathInputError(
                f"energy_measure = {value!r} is not known; use one of: {allowed}"
            ) from None


ENERGY_UNITS = {
    EnergyMeasure.ABSOLUTE: "J",
    EnergyMeasure.MEAN_ABSOLUTE_POWER: "W",
    EnergyMeasure.POSITIVE: "J",
    EnergyMeasure.TORQUE_SQUARED: "N^2 m^2 s",
    EnergyMeasure.NET: "J",
    EnergyMeasure.ELECTRICAL: "J",
    EnergyMeasure.MEAN_ELECTRICAL_POWER: "W",
}


def energy_unit(measure: EnergyMeasure | str, robot: RobotModel | None = None) -> str:
    """Unit of an energy measure for a robot's actuators.

    Work and power measures are J or W whatever the actuators; ``torque_squared`` integrates
    the squared efforts: N^2 m^2 s for torques (revolute), N^2 s for forces (prismatic), and
    ``"SI^2 s"`` for a robot with both kinds. Without a robot: the revolute units
    (:data:`ENERGY_UNITS`).
    """
    m = EnergyMeasure.parse(measure)
    if m is not EnergyMeasure.TORQUE_SQUARED or robot is None:
        return ENERGY_UNITS[m]
    kinds = {j.kind for j in robot.actuated}
    if kinds == {JointKind.PRISMATIC}:
        return "N^2 s"
    return ENERGY_UNITS[m] if kinds == {JointKind.REVOLUTE} else "SI^2 s"


#: Samples per knot span of the default quadrature grid (101 samples at n_ctrl = 8).
DEFAULT_SAMPLES_PER_SPAN = 25
#: Fewest samples per knot span a grid may have (docs/problem.md, "Quadrature").
MIN_SAMPLES_PER_SPAN = 8
MAX_SAMPLES_PER_SPAN = 1000
#: Most extra constraint points the continuous-time refinement may add.
MAX_CONSTRAINT_POINTS = 2000
#: Path constraints in continuous time (docs/problem.md, section 9): points per window of
#: the local minimisation between samples, its zoom rounds (each (Z - 1) / 2 = 4 times
#: finer: a window is resolved to 1 / (8 * 4^3) = 1 / 512 of its width), and the bound on
#: arc length over chord length within one sample interval that decides which intervals
#: need it.
PATH_ZOOM_POINTS = 9
PATH_ZOOM_ROUNDS = 3
PATH_ARC_FACTOR = 2.0


def grid_size(n_spans: int, samples_per_span: int) -> int:
    """Uniform sample count with ``samples_per_span`` (or one more) per knot span.

    The number of intervals is a multiple of ``n_spans`` (every knot is a sample) and even
    (composite Simpson): 101 for 4 spans at 25 per span.
    """
    per = int(samples_per_span)
    if (per * int(n_spans)) % 2:
        per += 1
    return per * int(n_spans) + 1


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


def _vector(value: float | Sequence[float] | np.ndarray, name: str, n: int | None = None):
    """A finite, read-only 1-D float vector (a scalar is broadcast to n entries)."""
    arr = np.asarray(value, dtype=float)
    if n is not None:
        arr = np.broadcast_to(arr, (n,))
    arr = np.atleast_1d(arr).astype(float).copy()
    if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ParapathInputError(f"{name} = {value!r} must be a finite number or vector")
    arr.setflags(write=False)
    return arr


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
        object.__setattr__(self, "start", _vector(self.start, "task start"))
        object.__setattr__(self, "end", _vector(self.end, "task end"))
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
    from .robots.capaman.model import Robot as CapamanData

    if isinstance(robot, CapamanData):
        from .robots.capaman import CapamanModel

        return CapamanModel(robot)
    if isinstance(robot, RobotModel):
        return robot
    raise ParapathInputError(
        f"robot = {robot!r} is not a parapath robot: give a RobotModel (parapath.robots) "
        "or CaPaMan's parapath.robots.capaman.model.Robot"
    )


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
                object.__setattr__(self, name, _vector(v, name))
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


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Batched evaluation of a population.

    Attributes
    ----------
    f : ndarray (P,)
        Cost ``w1 E / E0 + w2 T / T0`` (weights normalised to sum to one).
    energy : ndarray (P,)
        E in the unit of the energy measure.
    time : ndarray (P,), s
    violation : ndarray (P, len(names))
        Amount by which each constraint group is violated (0 when satisfied), in the
        group's unit: fraction of samples for ``assembly``, joint units for the joint
        limits (CaPaMan: rad for ``alpha``, m for ``stroke``), ratio for ``singularity``,
        N m for ``torque``, SI/s^j for the rates, s for ``time``.
    cv : ndarray (P,)
        Aggregate violation: sum over groups of violation / scale (dimensionless).
    peak_torque : ndarray (P, n)
        Peak |effort| per actuated joint: N m (revolute), N (prismatic).
    g : ndarray (P, n_g) or None
        Per-sample constraints in g <= 0 form (see
        :meth:`TrajectoryProblem.sample_constraints`), when requested.
    f_exact : ndarray (P,) or None
        With ``smoothing > 0``: the exact (unsmoothed) cost from the same samples, so that a
        gradient method's bookkeeping can stay in exact terms at no extra cost.
    names : tuple of str
        The violation groups (``TrajectoryProblem.constraint_names``).
    """

    f: np.ndarray
    energy: np.ndarray
    time: np.ndarray
    violation: np.ndarray
    cv: np.ndarray
    peak_torque: np.ndarray
    g: np.ndarray | None = None
    f_exact: np.ndarray | None = None
    names: tuple[str, ...] = CONSTRAINT_NAMES

    @property
    def feasible(self) -> np.ndarray:
        """No constraint violated."""
        return self.cv <= 0.0

    def violations(self, index: int = 0) -> dict[str, float]:
        """The violation of each constraint group for one individual."""
        return {n: float(self.violation[index, i]) for i, n in enumerate(self.names)}

    @classmethod
    def concatenate(cls, parts: Sequence[Evaluation]) -> Evaluation:
        """The evaluations of consecutive chunks of a population, as one."""

        def cat(name: str) -> np.ndarray | None:
            vals = [getattr(p, name) for p in parts]
            return None if vals[0] is None else np.concatenate(vals, axis=0)

        arrays = {name: cat(name) for name in cls.__dataclass_fields__ if name != "names"}
        return cls(**arrays, names=parts[0].names)  # type: ignore[arg-type]


#: Memory budget of one evaluation chunk, bytes (about 450 B per sample and individual).
_CHUNK_BYTES = 256 * 2**20


def _chunk_rows(n_samples: int) -> int:
    """Individuals per evaluation chunk at n_samples samples (>= 1)."""
    return max(1, _CHUNK_BYTES // (450 * int(n_samples)))


@lru_cache(maxsize=32)
def simpson_weights(n_samples: int) -> np.ndarray:
    """Composite Simpson weights for n (odd) uniform samples with unit spacing, (n,).

    (1, 4, 2, 4, ..., 2, 4, 1) / 3; the same rule as ``scipy.integrate.simpson`` for odd n
    (checked in the tests), as a vector so that the quadrature is one matrix product.
    """
    if n_samples < 3 or n_samples % 2 == 0:
        raise ParapathInputError(f"n_samples = {n_samples} must be odd and >= 3 for Simpson")
    w = np.full(n_samples, 2.0)
    w[1::2] = 4.0
    w[0] = w[-1] = 1.0
    w /= 3.0
    w.setflags(write=False)
    return w


def energy_from_power(
    power: np.ndarray,
    tau: np.ndarray,
    duration: np.ndarray,
    measure: EnergyMeasure,
    smoothing: float = 0.0,
    *,
    q_dot: np.ndarray | None = None,
    q_ddot: np.ndarray | None = None,
    actuators: ActuatorSet | None = None,
) -> np.ndarray:
    """Energy of sampled trajectories by composite Simpson quadrature.

    Parameters
    ----------
    power : ndarray (P, N, n)
        tau_k q_dot_k per actuated joint at N uniform samples over [0, T], W.
    tau : ndarray (P, N, n), N m (revolute) or N (prismatic)
    duration : ndarray (P,), s
    measure : EnergyMeasure
    smoothing : float, W
        If > 0, |p| is replaced by sqrt(p^2 + eps^2) - eps and max(p, 0) by
        (p + sqrt(p^2 + eps^2) - eps) / 2 (smooth, within eps of the exact integrand);
        used by gradient methods only. Ignored by the smooth measures.
    q_dot, q_ddot : ndarray (P, N, 3), optional
        Joint speeds and accelerations (SI), for the electrical measures.
    actuators : ActuatorSet, optional
        The drives, for the electrical measures (:mod:`parapath.actuators`).
    """
    n = power.shape[-2]
    dt = duration / (n - 1)
    eps = float(smoothing)
    if measure.electrical:
        if actuators is None or q_dot is None or q_ddot is None:
            raise ParapathInputError(
                f"energy_measure = '{measure.value}' needs the drive model: give actuators "
                "(parapath.actuators) and the joint speeds and accelerations"
            )
        integrand = actuators.supply_power(
            np.moveaxis(tau, -1, 0), np.moveaxis(q_dot, -1, 0), np.moveaxis(q_ddot, -1, 0), eps
        )
    elif measure is EnergyMeasure.TORQUE_SQUARED:
        integrand = (tau * tau).sum(axis=-1)
    elif measure is EnergyMeasure.NET:
        integrand = power.sum(axis=-1)
    elif measure is EnergyMeasure.POSITIVE:
        if eps > 0.0:
            integrand = 0.5 * (power + np.sqrt(power * power + eps * eps) - eps).sum(axis=-1)
        else:
            integrand = np.maximum(power, 0.0).sum(axis=-1)
    elif eps > 0.0:
        integrand = (np.sqrt(power * power + eps * eps) - eps).sum(axis=-1)
    else:
        integrand = np.abs(power).sum(axis=-1)
    energy = (integrand @ simpson_weights(n)) * dt
    if measure in (EnergyMeasure.MEAN_ABSOLUTE_POWER, EnergyMeasure.MEAN_ELECTRICAL_POWER):
        energy = energy / duration
    return energy


@dataclass(frozen=True, eq=False)
class TrajectoryProblem:
    """The paper's problem: minimise w1 E/E0 + w2 T/T0 over splines and travel time.

    Parameters
    ----------
    robot : RobotModel
        The robot (parapath.robots; CaPaMan's ``robots.capaman.model.Robot`` data is wrapped).
    task : Task
        Start and end crank angles (rest to rest).
    weights : (float, float)
        (w1, w2); normalised to sum to one so that f(guess) = 1.
    energy_measure : EnergyMeasure or str
    limits : Limits
    time_guess : float, s
        Travel time T0 of the guess trajectory (paper: 2 s).
    n_ctrl : int
        Control points per crank, m (>= 5, or >= 7 with zero end accelerations).
    n_samples : int, optional
        Uniform time samples N for the quadrature and the constraints (odd). Default:
        ``samples_per_span`` per knot span, so that the grid follows the spline when
        ``n_ctrl`` grows (101 at the default ``n_ctrl = 8``). A value below
        ``MIN_SAMPLES_PER_SPAN`` per span is refused.
    samples_per_span : int
        Samples per knot span of the default grid (default 25).
    constraint_points : tuple of float
        Extra normalised times u in [0, 1] at which every limit is also imposed (not used by
        the quadrature): the refined constraint set of the continuous-time check
        (:meth:`dense_check`, :meth:`refined`).
    zero_acceleration : bool
        Also impose zero crank accelerations at both ends.
    guess_shape : float
        Shape parameter c of the guess polynomial 3u^2 - 2u^3 + c u^2 (1 - u)^2.
    path : PathLimits, optional
        Cartesian limits on the platform centre: keep-out boxes (group ``path``) and via
        points (group ``via``); ``docs/problem.md``, section 9. The platform positions are
        sampled only when it is given.
    kernel : {"auto", "numpy", "compiled"}, optional
        Which evaluation kernel runs :meth:`evaluate` (``docs/kernels.md``): the robot's
        compiled (numba) kernel where there is one (``"auto"``), always the numpy reference
        (``"numpy"``), or the compiled one or an error (``"compiled"``). Default: the
        environment variable ``PARAPATH_KERNEL``, else ``"auto"``. Same results to 1e-12.
    actuators : ActuatorSet, optional
        The drives (motor, gearbox, regeneration: ``docs/actuators.md``): needed by the
        electrical energy measures; their motor torque, current and speed limits become the
        constraint groups ``motor_torque``, ``motor_current``, ``motor_speed``.
    """

    robot: RobotModel = field(default_factory=lambda: _default_robot())
    task: Task = field(
        default_factory=lambda: Task.from_degrees((60.0, 50.0, 80.0), (90.0, 120.0, 100.0))
    )
    weights: tuple[float, float] = (0.8, 0.2)
    energy_measure: EnergyMeasure = EnergyMeasure.ABSOLUTE
    limits: Limits = field(default_factory=Limits)
    time_guess: float = 2.0
    n_ctrl: int = 8
    # None (the default): the grid of samples_per_span; __post_init__ stores the int.
    n_samples: int | None = None
    zero_acceleration: bool = False
    guess_shape: float = 0.0
    samples_per_span: int = DEFAULT_SAMPLES_PER_SPAN
    constraint_points: tuple[float, ...] = ()
    path: PathLimits | None = None
    kernel: KernelChoice | None = None
    actuators: ActuatorSet | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "robot", as_robot_model(self.robot))
        if self.path is not None and not isinstance(self.path, PathLimits):
            raise ParapathInputError(
                f"path = {self.path!r} must be a parapath.problem.PathLimits or None"
            )
        if self.path is not None and not self.path.active:
            object.__setattr__(self, "path", None)
        object.__setattr__(self, "energy_measure", EnergyMeasure.parse(self.energy_measure))
        # Normalised to sum to one (dividing by the larger first: no overflow at 1e308).
        object.__setattr__(self, "weights", check_weights(self.weights))
        object.__setattr__(self, "guess_shape", check_guess_shape(self.guess_shape))
        min_ctrl = 7 if self.zero_acceleration else 5
        if isinstance(self.n_ctrl, bool) or not isinstance(self.n_ctrl, int | np.integer):
            raise ParapathInputError(f"n_ctrl = {self.n_ctrl!r} must be an integer")
        if self.n_ctrl < min_ctrl:
            raise ParapathInputError(
                f"n_ctrl = {self.n_ctrl} is too small: need >= {min_ctrl} control points per "
                f"crank (with zero_acceleration={self.zero_acceleration}) so that at least "
                "one is free"
            )
        check_n_ctrl(self.n_ctrl, min_ctrl)  # the upper limit, with its reason
        object.__setattr__(self, "n_ctrl", int(self.n_ctrl))
        sps = self.samples_per_span
        if isinstance(sps, bool) or not isinstance(sps, int | np.integer):
            raise ParapathInputError(f"samples_per_span = {sps!r} must be an integer")
        if not (MIN_SAMPLES_PER_SPAN <= sps <= MAX_SAMPLES_PER_SPAN):
            raise ParapathInputError(
                f"samples_per_span = {sps} is not allowed: need an integer in "
                f"[{MIN_SAMPLES_PER_SPAN}, {MAX_SAMPLES_PER_SPAN}] (below {MIN_SAMPLES_PER_SPAN}"
                " the quadrature no longer resolves the spline; docs/problem.md)"
            )
        object.__setattr__(self, "samples_per_span", int(sps))
        n_min = grid_size(self.n_spans, MIN_SAMPLES_PER_SPAN)
        if self.n_samples is None:
            auto = grid_size(self.n_spans, int(sps))
            check_n_samples(auto, f"n_samples (samples_per_span = {sps} x {self.n_spans} spans)")
            object.__setattr__(self, "n_samples", auto)
        else:
            ns = check_n_samples(self.n_samples)
            if ns < n_min:
                raise ParapathInputError(
                    f"n_samples = {ns} is not allowed with n_ctrl = {self.n_ctrl}: need an odd "
                    f"integer >= {n_min} ({MIN_SAMPLES_PER_SPAN} per knot span of the "
                    f"{self.n_spans} spans, composite Simpson); leave it out to get "
                    f"{grid_size(self.n_spans, int(sps))}"
                )
            object.__setattr__(self, "n_samples", int(ns))
        u_extra = np.asarray(self.constraint_points, dtype=float).ravel()
        if not np.all(np.isfinite(u_extra)) or np.any((u_extra < 0.0) | (u_extra > 1.0)):
            raise ParapathInputError(
                "constraint_points must be normalised times in [0, 1]; got "
                f"{np.round(u_extra, 6).tolist()}"
            )
        object.__setattr__(self, "constraint_points", tuple(float(u) for u in u_extra))
        lim = self.limits
        if not (lim.time_min <= self.time_guess <= lim.time_max):
            raise ParapathInputError(
                f"time_guess = {self.time_guess:g} s is outside the time bounds "
                f"[{lim.time_min:g}, {lim.time_max:g}] s"
            )
        n = self.n_joints
        if self.task.start.size != n:
            raise ParapathInputError(
                f"the task gives {self.task.start.size} joint values, but {self.robot.name} has "
                f"{n} actuated joints ({', '.join(j.name for j in self.robot.actuated)})"
            )
        lim = self.limits
        for name in ("torque_min", "torque_max"):
            v = getattr(lim, name)
            if v is not None and v.size not in (1, n):
                raise ParapathInputError(
                    f"limits.{name} has {v.size} values; give one or one per actuated joint ({n})"
                )
        self._check_actuators()
        self._check_endpoints()
        self._check_holding_drives()
        self._check_path()
        rest = RestToRest(self.task.start, self.task.end, self.n_ctrl, self.zero_acceleration)
        object.__setattr__(self, "_rest", rest)
        object.__setattr__(self, "_basis_cache", {})
        object.__setattr__(self, "_constraints", _constraints(self))
        guess_cp = polynomial_guess(self.task.start, self.task.end, self.n_ctrl, self.guess_shape)
        if self.zero_acceleration:
            # The guess polynomial has nonzero end accelerations: set the two extra fixed
            # control points (p2 = p0, p_{m-3} = p_{m-1}) to the endpoints (docs/problem.md).
            guess_cp = _zero_acc_guess(rest, guess_cp)
        x0 = np.concatenate([rest.free_points(guess_cp).ravel(), [self.time_guess]])
        object.__setattr__(self, "_x_guess", x0)
        d0 = self._dynamics(x0[None, :], self.n_grid, False, False, path=False)
        power, tau, _ = self._power(d0)
        # The guess's mean absolute power per crank: the scale of `smoothing` (W).
        object.__setattr__(self, "_power_scale", float(np.abs(power).mean()))
        e0 = self._energy(power, tau, x0[None, -1], motion=(d0["q_dot"], d0["q_ddot"]))[0]
        if not (np.isfinite(e0) and e0 > 0.0):
            raise ParapathInputError(
                f"the guess trajectory has energy E0 = {e0:.6g} "
                f"{energy_unit(self.energy_measure, self.robot)} with measure "
                f"'{self.energy_measure.value}': E/E0 is undefined; choose another energy "
                "measure or task"
            )
        object.__setattr__(self, "_e0", float(e0))
        object.__setattr__(self, "_compiled", self._compiled_kernel())
        # The drive model as the compiled kernel's float vector (packed once).
        compiled_path = self._compiled is not None  # type: ignore[attr-defined]
        object.__setattr__(self, "_drive", pack_drive(self.actuators) if compiled_path else None)

    def _compiled_kernel(self) -> CompiledKernel | None:
        """The robot's compiled kernel when this problem can use it (docs/kernels.md):
        chosen (``kernel``), available (numba, ``robot.compiled_kernel()``), and every part
        of the problem has a compiled form (no Cartesian path constraints, known keys and
        energy measure, at most MAX_DRIVES drives); else None (numpy)."""
        try:
            choice = kernel_choice(self.kernel)
        except ValueError as exc:
            raise ParapathInputError(str(exc)) from None
        object.__setattr__(self, "kernel", choice)
        if choice == "numpy":
            return None
        hook = getattr(self.robot, "compiled_kernel", None)
        kernel = hook() if callable(hook) else None
        why = None
        if kernel is None:
            why = f"{self.robot.name} has no compiled kernel here (or numba is not installed)"
        elif self.path is not None:
            why = "Cartesian path constraints run on the numpy kernel"
        elif self.actuators is not None and self.actuators.n_joints > MAX_DRIVES:
            why = f"the compiled kernels take at most {MAX_DRIVES} drives"
        elif self.energy_measure.value not in MeasureCode.BY_NAME or any(
            c.key not in KEY_ROWS or c.over != "every"
            for c in self._constraints  # type: ignore[attr-defined]
        ):
            why = "a constraint or the energy measure has no compiled form"
        if why is None:
            return kernel
        if choice == "compiled":
            raise ParapathInputError(f"kernel = 'compiled' is not possible: {why}; use 'auto'")
        return None

    def _check_actuators(self) -> None:
        """The drive model fits the robot; the electrical measures have one."""
        act = self.actuators
        if act is not None and not isinstance(act, ActuatorSet):
            raise ParapathInputError(
                f"actuators = {act!r} must be a parapath.actuators.ActuatorSet or None"
            )
        if act is None and self.energy_measure.electrical:
            raise ParapathInputError(
                f"energy_measure = '{self.energy_measure.value}' needs the drive model: give "
                "actuators (parapath.actuators.actuators_from_config; configs take the robot "
                "TOML's [actuators] section)"
            )
        if act is not None and act.n_joints != self.n_joints:
            raise ParapathInputError(
                f"actuators describe {act.n_joints} drives, but {self.robot.name} has "
                f"{self.n_joints} actuated joints"
            )

    def _check_holding_drives(self) -> None:
        """Refuse endpoints whose holding torque needs more than a motor's torque or current
        limit (no trajectory can start or end there)."""
        act = self.actuators
        if act is None:
            return
        hold = self.holding_torque().T[:, :, None]  # (n, 2, 1)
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
                    f"{self.robot.actuated[k].label} needs a {key.replace('_', ' ')} of "
                    f"{need[k, e]:.6g} {unit} to hold the pose at the {('start', 'end')[e]}, "
                    f"above the drive's limit {lim[k]:.6g} {unit}: no trajectory can start or "
                    "end there; choose a larger motor or gear ratio (actuators) or another task"
                )

    def _check_endpoints(self) -> None:
        """Refuse tasks that no trajectory can solve, before any search (docs/problem.md)."""
        robot, lim = self.robot, self.limits
        names = ("start", "end")
        ends = np.stack([self.task.start, self.task.end])  # (2, n)
        for name, q in zip(names, ends, strict=True):
            for j, joint in enumerate(robot.actuated):
                if not (joint.lower - 1e-12 <= q[j] <= joint.upper + 1e-12):
                    f = joint.kind.display_factor
                    u = joint.kind.display_unit
                    raise ParapathInputError(
                        f"task {name}: {joint.name} = {q[j] * f:.6g} {u} is outside its limits "
                        f"[{joint.lower * f:g}, {joint.upper * f:g}] {u}; choose another {name}"
                    )
        if np.max(np.abs(self.task.end - self.task.start)) < 1e-9:
            raise ParapathInputError(
                "task start and end are the same configuration "
                f"({_display(robot, self.task.start)}): there is no move to plan; choose "
                "a different end"
            )
        with np.errstate(all="ignore"):
            rest = robot.motion(
                ends.T, np.zeros_like(ends.T), np.zeros_like(ends.T), singularity=True
            )
        for j, name in enumerate(names):
            if not rest.ok[j]:
                raise ParapathInputError(
                    f"task {name} ({_display(robot, ends[j])}) has no assembly; choose another"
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
            hold = rest.tau[:, j]
            for k, joint in enumerate(robot.actuated):
                rev = joint.kind is JointKind.REVOLUTE
                unit, effort = ("N m", "torque") if rev else ("N", "force")
                label = joint.label
                hi = (
                    None
                    if lim.torque_max is None
                    else float(np.resize(lim.torque_max, self.n_joints)[k])
                )
                lo = (
                    None
                    if lim.torque_min is None
                    else float(np.resize(lim.torque_min, self.n_joints)[k])
                )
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

    def _check_path(self) -> None:
        """Refuse endpoints inside a grown keep-out box and unreachable via points."""
        path = self.path
        if path is None:
            return
        ends = np.stack([self.task.start, self.task.end])
        with np.errstate(all="ignore"):
            pos = self.robot.platform_pose(ends)[0]  # (2, 3)
        for name, p, dist in zip(("start", "end"), pos, path.box_distances(pos).T, strict=True):
            for i, d in enumerate(dist):
                if not d >= path.margin - 1e-12:
                    raise ParapathInputError(
                        f"task {name}: the platform centre {np.round(p * 1e3, 3).tolist()} mm is "
                        f"{d * 1e3:.6g} mm from keep-out box {i + 1}, less than the margin "
                        f"{path.margin * 1e3:g} mm; move the {name} or the box"
                    )
        for i, v in enumerate(path.points):
            try:
                self.robot.inverse_kinematics(v)
            except ParapathInputError as exc:
                raise ParapathInputError(
                    f"path via point {i + 1} ({np.round(v * 1e3, 3).tolist()} mm) cannot be "
                    f"reached: {exc}"
                ) from None

    def holding_torque(self) -> np.ndarray:
        """Efforts that hold the start and end poses at rest, shape (2, n), N m (or N)."""
        ends = np.stack([self.task.start, self.task.end]).T
        zero = np.zeros_like(ends)
        return self.robot.motion(ends, zero, zero).tau.T.copy()

    # ------------------------------------------------------------------ design vector

    @property
    def n_grid(self) -> int:
        """N, the size of the quadrature grid (``n_samples`` as resolved)."""
        return cast(int, self.n_samples)

    @property
    def n_spans(self) -> int:
        """Knot spans of each joint spline: n_ctrl - 4."""
        return int(self.n_ctrl) - DEGREE

    @property
    def n_joints(self) -> int:
        """Actuated joints of the robot, n."""
        return len(self.robot.actuated)

    @property
    def constraint_names(self) -> tuple[str, ...]:
        """Violation groups, in the column order of :attr:`Evaluation.violation`."""
        return _group_names(self.robot, self.path, self.actuators)

    @property
    def rest_to_rest(self) -> RestToRest:
        """The rest-to-rest parametrisation of the control points."""
        return self._rest  # type: ignore[attr-defined]

    @property
    def n_free(self) -> int:
        """Free control points per joint."""
        return self.rest_to_rest.n_free

    @property
    def n_var(self) -> int:
        """Number of design variables: n_joints n_free + 1."""
        return self.n_joints * self.n_free + 1

    @property
    def lower(self) -> np.ndarray:
        """Lower bounds of the design vector (joint limits joint-major, then s)."""
        lo = np.repeat([j.lower for j in self.robot.actuated], self.n_free)
        return np.concatenate([lo, [self.limits.time_min]])

    @property
    def upper(self) -> np.ndarray:
        """Upper bounds of the design vector (joint limits joint-major, then s)."""
        hi = np.repeat([j.upper for j in self.robot.actuated], self.n_free)
        return np.concatenate([hi, [self.limits.time_max]])

    @property
    def x_guess(self) -> np.ndarray:
        """Design vector of the guess trajectory (f = 1 there)."""
        return self._x_guess.copy()  # type: ignore[attr-defined]

    @property
    def x_starts(self) -> np.ndarray:
        """Starting designs for optimizers: the guess shape at T0, T_min and T_max, (3, n_var).

        The energy hardly depends on the time scaling for a gravity-dominated robot, so the
        cheapest good starts are the guess stretched to either time bound.
        """
        xs = np.repeat(self.x_guess[None, :], 3, axis=0)
        xs[1, -1] = self.limits.time_min
        xs[2, -1] = self.limits.time_max
        return xs

    @property
    def energy_guess(self) -> float:
        """E0, the guess trajectory's energy (unit of the energy measure)."""
        return self._e0  # type: ignore[attr-defined]

    @property
    def energy_unit(self) -> str:
        """Unit of E for this problem's energy measure and robot (``torque_squared``:
        N^2 m^2 s for revolute actuators, N^2 s for prismatic ones)."""
        return energy_unit(self.energy_measure, self.robot)

    def check_x(self, x: np.ndarray) -> np.ndarray:
        """Validate a design array of shape (n_var,) or (P, n_var); returns (P, n_var).

        Real and finite, with travel time T > 0 (a T outside the time bounds is allowed:
        it gives a ``time`` violation).
        """
        return check_design_array(x, self.n_var)

    def trajectory(self, x: np.ndarray) -> SplineTrajectory:
        """The spline trajectories of design vectors (P, n_var) -> batch (P,)."""
        x = self.check_x(x)
        free = x[:, :-1].reshape(-1, self.n_joints, self.n_free)
        cp = self.rest_to_rest.control_points(free)
        return SplineTrajectory(cp, x[:, -1])

    # --------------------------------------------------------------------- evaluation

    def _basis(self, n_samples: int, extra: bool, u: np.ndarray | None = None) -> np.ndarray:
        """Basis (4, N [+ K], m) on the uniform grid, then the extra constraint points;
        or (4, len(u), m) at the normalised times ``u`` when given."""
        if u is not None:
            return basis_matrices(self.n_ctrl, u, 3)
        if not (extra and self.constraint_points):
            return uniform_basis_matrices(self.n_ctrl, n_samples, 3)
        cache: dict[int, np.ndarray] = self._basis_cache  # type: ignore[attr-defined]
        if n_samples not in cache:
            u = np.asarray(self.constraint_points)
            cache[n_samples] = np.concatenate(
                [
                    uniform_basis_matrices(self.n_ctrl, n_samples, 3),
                    basis_matrices(self.n_ctrl, u, 3),
                ],
                axis=1,
            )
        return cache[n_samples]

    def _samples(
        self, x: np.ndarray, n_samples: int, extra: bool = True, u: np.ndarray | None = None
    ):
        """Joint-first samples: q, q_dot, q_ddot, q_dddot, each (n, P, N [+ K]).

        The first N columns are the uniform grid; with ``extra`` the constraint points
        follow (K of them).
        """
        free = x[:, :-1].reshape(-1, self.n_joints, self.n_free)
        cp = self.rest_to_rest.control_points(free)  # (P, n, m)
        T = x[:, -1]
        basis = self._basis(n_samples, extra, u)  # (4, N [+ K], m)
        out = []
        for j in range(4):
            vals = np.einsum("nm,pkm->kpn", basis[j], cp, optimize=False)
            if j:
                vals = vals / (T**j)[None, :, None]
            out.append(vals)
        return out

    def _dynamics(
        self,
        x: np.ndarray,
        n_samples: int,
        singularity: bool,
        extra: bool = True,
        u: np.ndarray | None = None,
        path: bool = True,
    ):
        """Sampled states and the robot's inverse dynamics, joint-first (k, P, N [+ K]).

        Keys: ``q``, ``q_dot``, ``q_ddot``, ``q_dddot``, ``tau``, ``passive`` (n_p, P, N),
        ``ok`` (P, N), the robot's extras, and ``singularity`` (1, P, N) when asked.
        """
        q, qd, qdd, qddd = self._samples(x, n_samples, extra, u)
        n, n_pop, n_t = q.shape
        with np.errstate(all="ignore"):
            mo = self.robot.motion(
                q.reshape(n, -1), qd.reshape(n, -1), qdd.reshape(n, -1), singularity=singularity
            )
        out = {
            "q": q,
            "q_dot": qd,
            "q_ddot": qdd,
            "q_dddot": qddd,
            "tau": mo.tau.reshape(n, n_pop, n_t),
            "passive": mo.passive.reshape(-1, n_pop, n_t),
            "ok": np.asarray(mo.ok).reshape(n_pop, n_t),
        }
        out.update({k: v.reshape(-1, n_pop, n_t) for k, v in mo.extra.items()})
        if self.actuators is not None:  # motor torque, current and speed (n, P, N)
            out.update(self.actuators.motor_states(out["tau"], qd, qdd))
        if path and self.path is not None:
            if u is None:
                u = np.linspace(0.0, 1.0, n_samples)
                if extra and self.constraint_points:
                    u = np.concatenate([u, np.asarray(self.constraint_points)])
            out.update(self._path_samples(x, q, out["ok"], np.asarray(u, dtype=float)))
        if singularity:  # a robot without a singularity measure counts as far from one
            sing = np.ones(n_pop * n_t) if mo.singularity is None else mo.singularity
            out["singularity"] = np.asarray(sing).reshape(1, n_pop, n_t)
        return out

    def _path_samples(
        self, x: np.ndarray, q: np.ndarray, ok: np.ndarray, u: np.ndarray
    ) -> dict[str, np.ndarray]:
        """Platform-centre samples and the path constraints in continuous time.

        One ``platform_pose`` call on all P x L samples (q joint-first (n, P, L), at the
        normalised times u (L,), in any order), then the continuous minima between the
        samples (:meth:`_window_minima`, batched over every window of every individual).

        Keys: ``position`` (3, P, L), m (NaN where unassembled); ``keep_out<i>`` (1, P, L),
        m: at each sample, the smallest signed distance to box i over the interval to the
        next sample in time (continuous: minimised where both ends are outside the grown
        box but the middle may not be; else the sample's own distance, which is then either
        >= the margin with the whole interval, or already below it); ``via<i>`` (1, P, L), m:
        the distance to via point i, replaced at every local minimum over the samples by
        the continuous minimum around it (+inf where unassembled), and ``via<i>_u`` the
        normalised time where each value is attained.
        """
        path = cast(PathLimits, self.path)
        n_t = ok.shape[1]
        with np.errstate(all="ignore"):
            pos = self.robot.platform_pose(np.moveaxis(q, 0, -1))[0]  # (P, L, 3)
        good = ok & np.all(np.isfinite(pos), axis=-1)
        pos = np.where(good[..., None], pos, np.nan)
        out = {"position": np.moveaxis(pos, -1, 0)}
        order = np.argsort(u, kind="stable")
        nxt = np.empty(n_t, dtype=int)  # the next sample in time (the last: itself)
        nxt[order[:-1]] = order[1:]
        nxt[order[-1]] = order[-1]
        prv = np.empty(n_t, dtype=int)
        prv[order[1:]] = order[:-1]
        prv[order[0]] = order[0]
        with np.errstate(all="ignore"):
            chord = np.linalg.norm(pos[:, nxt] - pos, axis=-1)  # (P, L), m
        for i, (lo, hi) in enumerate(path.boxes):
            with np.errstate(all="ignore"):
                dist = box_signed_distance(pos, lo, hi)  # (P, L)
                # d is 1-Lipschitz in p: over the interval, d >= (d_s + d_next - arc) / 2.
                bound = 0.5 * (dist + dist[:, nxt] - PATH_ARC_FACTOR * chord)
            # Minimised: intervals whose ends are outside the grown box but whose middle may
            # not be. (An end inside already breaks the constraint: its own value stands.)
            ends_out = np.minimum(dist, dist[:, nxt]) >= path.margin
            near = (bound < path.margin) & ends_out & (u[nxt] > u)[None, :] & good & good[:, nxt]
            ps, ss = np.nonzero(near)
            if ps.size:
                vmin, _ = self._window_minima(
                    x,
                    ps,
                    u[ss],
                    u[nxt[ss]],
                    lambda P3, lo=lo, hi=hi: box_signed_distance(P3, lo, hi),
                )
                dist[ps, ss] = np.minimum(dist[ps, ss], vmin)
            out[f"keep_out{i + 1}"] = dist[None]
        for i, v in enumerate(path.points):
            with np.errstate(all="ignore"):
                dist = np.where(good, via_distance(pos, v), np.inf)  # (P, L)
            at = np.broadcast_to(u, dist.shape).copy()
            local = (dist <= dist[:, prv]) & (dist <= dist[:, nxt]) & np.isfinite(dist)
            ps, ss = np.nonzero(local)
            if ps.size:
                vmin, umin = self._window_minima(
                    x, ps, u[prv[ss]], u[nxt[ss]], lambda P3, v=v: via_distance(P3, v)
                )
                better = vmin < dist[ps, ss]
                dist[ps[better], ss[better]] = vmin[better]
                at[ps[better], ss[better]] = umin[better]
            out[f"via{i + 1}"] = dist[None]
            out[f"via{i + 1}_u"] = at[None]
        return out

    def _window_minima(self, x, rows, u0, u1, distance) -> tuple[np.ndarray, np.ndarray]:
        """Continuous minima of a distance along the path over windows [u0, u1].

        Parameters
        ----------
        x : ndarray (P, n_var)
        rows : ndarray (W,) of int
            The individual of each window.
        u0, u1 : ndarray (W,)
            Window ends (normalised times, u0 <= u1).
        distance : callable
            Positions (W, Z, 3), m -> distances (W, Z), m.

        Returns
        -------
        (minimum, u_at) : ndarrays (W,)
            The smallest distance found (a sampled value: never below the true minimum,
            above it by at most the zoom's resolution) and where.

        ``PATH_ZOOM_POINTS`` samples over each window, then ``PATH_ZOOM_ROUNDS`` rounds over
        the two steps around the best sample, each (Z - 1) / 2 times finer: one batched
        ``platform_pose`` call per round for every window of every individual.
        """
        free = x[:, :-1].reshape(-1, self.n_joints, self.n_free)
        cp = self.rest_to_rest.control_points(free)[rows]  # (W, n, m)
        z = PATH_ZOOM_POINTS
        grid = np.linspace(0.0, 1.0, z)
        uu = u0[:, None] + (u1 - u0)[:, None] * grid[None, :]  # (W, Z)
        step = (u1 - u0) / (z - 1)  # the spacing of the last round
        c = u0
        for r in range(PATH_ZOOM_ROUNDS + 1):
            if r:  # the two steps around the best sample, (Z - 1) / 2 times finer
                uu = np.clip(
                    c[:, None] + step[:, None] * (2.0 * grid - 1.0), u0[:, None], u1[:, None]
                )
                step = step * 2.0 / (z - 1)
            basis = basis_matrices(self.n_ctrl, np.clip(uu.ravel(), 0.0, 1.0), 0)[0]
            qw = np.einsum("wzm,wkm->wzk", basis.reshape(*uu.shape, -1), cp, optimize=False)
            with np.errstate(all="ignore"):
                val = distance(self.robot.platform_pose(qw)[0])  # (W, Z)
            val = np.where(np.isfinite(val), val, np.inf)
            k = np.argmin(val, axis=1)
            idx = np.arange(uu.shape[0])
            best, c = val[idx, k], uu[idx, k]
        return best, c

    @staticmethod
    def _power(d: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(power, tau, ok): joint powers and efforts (n, P, N), zero where unassembled."""
        ok = d["ok"]
        tau = np.where(ok[None], d["tau"], 0.0)
        return tau * d["q_dot"], tau, ok

    def _energy(
        self,
        power: np.ndarray,
        tau: np.ndarray,
        T: np.ndarray,
        smoothing: float = 0.0,
        motion: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray:
        """Energy (P,) from joint-first power and effort arrays (n, P, N); ``motion`` =
        (q_dot, q_ddot), the same shape, for the electrical measures."""
        eps = smoothing * self._power_scale  # type: ignore[attr-defined]
        if self.energy_measure.electrical and motion is not None:
            act = cast(ActuatorSet, self.actuators)
            integrand = act.supply_power(tau, motion[0], motion[1], eps)
            energy = (
                (integrand @ simpson_weights(integrand.shape[-1])) * T / (integrand.shape[-1] - 1)
            )
            if self.energy_measure is EnergyMeasure.MEAN_ELECTRICAL_POWER:
                energy = energy / T
            return energy
        return energy_from_power(
            np.moveaxis(power, 0, -1), np.moveaxis(tau, 0, -1), T, self.energy_measure, eps
        )

    def energy_breakdown(self, x: np.ndarray, n_samples: int | None = None) -> dict[str, Any]:
        """Where the electrical energy of one design goes (``docs/actuators.md``).

        Parameters
        ----------
        x : array-like, shape (n_var,)
        n_samples : int, optional
            Odd sample count of the quadrature (default: the problem's grid).

        Returns
        -------
        dict
            The terms of :meth:`parapath.actuators.ActuatorSet.breakdown` (J; the mean
            power in W), the peak motor torque (N m), current (A) and speed (rad/s) per
            drive, and the mechanical measures of the same samples; ``{}`` without a drive
            model.
        """
        if self.actuators is None:
            return {}
        x = self.check_x(x)[:1]
        n = self.n_grid if n_samples is None else check_n_samples(n_samples)
        d = self._dynamics(x, n, singularity=False, extra=False, path=False)
        power, tau, ok = self._power(d)
        T = x[:, -1]
        out: dict[str, Any] = {
            k: float(v[0])
            for k, v in self.actuators.breakdown(tau, d["q_dot"], d["q_ddot"], T).items()
        }
        for k, unit in (("torque", "nm"), ("current", "a"), ("speed", "rad_s")):
            v = np.where(ok[None], d[f"motor_{k}"], 0.0)
            out[f"peak_motor_{k}_{unit}"] = np.abs(v).max(axis=-1)[:, 0].tolist()
        for m in (EnergyMeasure.ABSOLUTE, EnergyMeasure.POSITIVE, EnergyMeasure.NET):
            out[f"mechanical_{m.value}"] = float(
                energy_from_power(np.moveaxis(power, 0, -1), np.moveaxis(tau, 0, -1), T, m)[0]
            )
        out["regeneration"] = self.actuators.regeneration.value
        return out

    def evaluate(
        self,
        x: np.ndarray,
        *,
        n_samples: int | None = None,
        sample_constraints: bool = False,
        smoothing: float = 0.0,
    ) -> Evaluation:
        """Evaluate a population of design vectors in one batched call.

        Parameters
        ----------
        x : array-like, shape (P, n_var) or (n_var,)
        n_samples : int, optional
            Override the sample count (odd), e.g. to check a result on a finer grid.
        sample_constraints : bool
            Also return the per-sample constraints ``g`` (same pass, no extra cost).
        smoothing : float
            Relative smoothing of the |.| in the energy (0 = exact), as a fraction of the
            guess trajectory's mean absolute crank power; for gradient methods.

        Returns
        -------
        Evaluation
            Finite f, E, T for every individual; an individual that leaves the assembly
            region gets a positive ``assembly`` violation (its unassembled samples
            contribute no energy), never NaN.
        """
        x = self.check_x(x)
        n = self.n_grid if n_samples is None else check_n_samples(n_samples)
        if self._compiled is not None:  # type: ignore[attr-defined]
            return self._evaluate_compiled(x, n, sample_constraints, smoothing)
        rows = _chunk_rows(n)
        if x.shape[0] > rows:  # bounded memory: evaluate in chunks of rows
            parts = [
                self.evaluate(
                    x[i : i + rows],
                    n_samples=n,
                    sample_constraints=sample_constraints,
                    smoothing=smoothing,
                )
                for i in range(0, x.shape[0], rows)
            ]
            return Evaluation.concatenate(parts)
        d = self._dynamics(x, n, singularity=True)
        T = x[:, -1]
        if not (math.isfinite(smoothing) and smoothing >= 0.0):
            raise ParapathInputError(f"smoothing = {smoothing!r} must be finite and >= 0")
        power, tau, ok = self._power(d)
        # The quadrature uses the uniform grid only; the limits use every sample.
        pq, tq = power[..., :n], tau[..., :n]
        mq = (d["q_dot"][..., :n], d["q_ddot"][..., :n])
        energy = self._energy(pq, tq, T, smoothing, mq)
        w1, w2 = self.weights
        f = w1 * energy / self.energy_guess + w2 * T / self.time_guess
        f_exact = None
        if smoothing > 0.0:
            exact = self._energy(pq, tq, T, motion=mq)
            f_exact = w1 * exact / self.energy_guess + w2 * T / self.time_guess
        viol, scale = self._violations(x, d, tau, ok)
        cv = (viol / scale).sum(axis=-1)
        peak = np.abs(tau).max(axis=-1).T
        g = self._sample_g(d, ok) if sample_constraints else None
        return Evaluation(
            f=f,
            energy=energy,
            time=T,
            violation=viol,
            cv=cv,
            peak_torque=peak,
            g=g,
            f_exact=f_exact,
            names=self.constraint_names,
        )

    def _evaluate_compiled(
        self, x: np.ndarray, n: int, sample_constraints: bool, smoothing: float
    ) -> Evaluation:
        """:meth:`evaluate` by the robot's compiled kernel: one fused pass, no chunks."""
        if not (math.isfinite(smoothing) and smoothing >= 0.0):
            raise ParapathInputError(f"smoothing = {smoothing!r} must be finite and >= 0")
        kernel = cast(CompiledKernel, self._compiled)  # type: ignore[attr-defined]
        free = x[:, :-1].reshape(-1, self.n_joints, self.n_free)
        cp = self.rest_to_rest.control_points(free)
        T = x[:, -1]
        basis = self._basis(n, True)
        cons = self._constraints  # type: ignore[attr-defined]
        eps = smoothing * self._power_scale  # type: ignore[attr-defined]
        r = kernel.evaluate(
            cp,
            T,
            basis,
            n,
            simpson_weights(n),
            self.energy_measure.value,
            eps,
            pack_constraints(cons, basis.shape[1]),
            sample_constraints,
            self._drive,  # type: ignore[attr-defined]
        )
        w1, w2 = self.weights
        f = w1 * r["energy"] / self.energy_guess + w2 * T / self.time_guess
        f_exact = None
        if smoothing > 0.0:
            f_exact = w1 * r["exact"] / self.energy_guess + w2 * T / self.time_guess
        names = self.constraint_names
        col = {name: i for i, name in enumerate(names)}
        lim = self.limits
        viol = np.zeros((x.shape[0], len(names)))
        scale = np.ones(len(names))
        viol[:, col["assembly"]] = 1.0 - r["n_ok"] / basis.shape[1]
        for k, c in enumerate(cons):
            i = col[c.group]
            viol[:, i] = np.maximum(viol[:, i], np.maximum(r["cmax"][:, k], 0.0))
            scale[i] = c.scale
        viol[:, col["time"]] = np.maximum(np.maximum(lim.time_min - T, T - lim.time_max), 0.0)
        scale[col["time"]] = max(lim.time_max - lim.time_min, lim.time_min)
        return Evaluation(
            f=f,
            energy=r["energy"],
            time=T,
            violation=viol,
            cv=(viol / scale).sum(axis=-1),
            peak_torque=r["peak"],
            g=r["g"],
            f_exact=f_exact,
            names=names,
        )

    def _violations(self, x, d, tau, ok):
        """Violation per group (P, n_groups) in the groups' units, and the groups' scales."""
        names = self.constraint_names
        col = {n: i for i, n in enumerate(names)}
        lim = self.limits
        viol = np.zeros((x.shape[0], len(names)))
        scale = np.ones(len(names))
        viol[:, col["assembly"]] = 1.0 - ok.mean(axis=-1)
        for c in self._constraints:
            excess = c.excess(d)
            if c.needs_assembly:
                excess = np.where(ok[None], excess, -np.inf)
            i = col[c.group]
            viol[:, i] = np.maximum(viol[:, i], np.maximum(excess.max(axis=(0, 2)), 0.0))
            scale[i] = c.scale
        T = x[:, -1]  # a travel time outside its bounds, s
        viol[:, col["time"]] = np.maximum(np.maximum(lim.time_min - T, T - lim.time_max), 0.0)
        scale[col["time"]] = max(lim.time_max - lim.time_min, lim.time_min)
        return viol, scale

    def sample_constraints(self, x: np.ndarray) -> np.ndarray:
        """Per-sample constraints in g <= 0 form, normalised, for gradient methods.

        Returns
        -------
        ndarray, shape (P, n_g)
            Passive-joint limits (both bounds, every sample and joint), the singularity
            margin, and the optional torque and rate bounds, in that order. Actuated-joint
            limits are not included: the design-vector bounds imply them (convex hull).
            Samples that do not assemble give +1.
        """
        return self.evaluate(x, sample_constraints=True).g  # type: ignore[return-value]

    def _sample_g(self, d: dict[str, np.ndarray], ok: np.ndarray) -> np.ndarray:
        parts = []
        for c in self._constraints:  # type: ignore[attr-defined]
            if not c.gradient:
                continue
            g = c.excess(d) / c.scale
            parts.append(np.where(ok[None], g, 1.0) if c.needs_assembly else g)
        # each part (k, P, N) -> (P, k * N)
        n_pop = ok.shape[0]
        return np.concatenate([np.moveaxis(p, 1, 0).reshape(n_pop, -1) for p in parts], axis=1)

    # ------------------------------------------------------------ continuous time

    def dense_samples(self, duration: float) -> int:
        """Size of the dense grid for a travel time (s): >= 1 kHz and >= 32 per span."""
        return dense_grid_size(float(duration), self.n_spans)

    def dense_check(self, x: np.ndarray) -> DenseCheck:
        """The continuous-time verdict on one design (docs/problem.md).

        Parameters
        ----------
        x : array-like, shape (n_var,)

        Returns
        -------
        DenseCheck
            Cost and energy on the dense grid, the worst value of every limit, and the
            hotspots to refine on where a limit is broken.
        """
        return self.dense_checks(np.atleast_2d(x)[:1])[0]

    def dense_checks(self, x: np.ndarray) -> list[DenseCheck]:
        """:meth:`dense_check` for a batch (P, n_var).

        Each design is checked on its own dense grid (designs with the same grid size are
        evaluated together), so a verdict never depends on the rest of the batch.
        """
        x = self.check_x(x)
        T = x[:, -1]
        if np.any(T <= 0.0):
            raise ParapathInputError(
                f"travel time T = {float(T.min())!r} s must be > 0 for a dense check"
            )
        sizes = np.array([self.dense_samples(float(t)) for t in T])
        out: list[DenseCheck | None] = [None] * x.shape[0]
        for n in np.unique(sizes):
            rows = np.flatnonzero(sizes == n)
            for i, c in zip(rows, self._dense_group(x[rows], int(n)), strict=True):
                out[i] = c
        return out  # type: ignore[return-value]

    def _dense_group(self, x: np.ndarray, n: int) -> list[DenseCheck]:
        """Dense checks of designs (P, n_var) on one grid of n samples."""
        T = x[:, -1]
        d = self._dynamics(x, n, singularity=True, extra=False)
        power, tau, ok = self._power(d)
        motion = (d["q_dot"], d["q_ddot"])
        energy = self._energy(power, tau, T, motion=motion)
        w1, w2 = self.weights
        f = w1 * energy / self.energy_guess + w2 * T / self.time_guess
        half = self._energy(
            power[..., ::2], tau[..., ::2], T, motion=(motion[0][..., ::2], motion[1][..., ::2])
        )
        f_err = np.abs(w1 * (energy - half) / self.energy_guess) / 3.0
        f_grid = self.evaluate(x).f
        series = _limit_series(self, d)
        u = np.linspace(0.0, 1.0, n)
        worst = summarise_limits(series, ok, u[None, :] * T[:, None])
        windows = peak_windows(series, ok)
        spots: list[tuple[float, ...]] = []
        for p in range(x.shape[0]):
            found: set[float] = set(u[~ok[p]][:: max(1, int((~ok[p]).sum()) // 20)].tolist())
            if windows[p].size:
                # The continuous peaks: a fine grid over each nearly active local maximum.
                uz = zoom_grid(windows[p], n)
                dz = self._dynamics(x[p : p + 1], 0, singularity=True, u=uz.ravel())
                _, _, okz = self._power(dz)
                sz = _limit_series(self, dz)
                zoomed = summarise_limits(sz, okz, uz.reshape(1, -1) * T[p])[0]
                worst[p] = {k: worse(v, zoomed[k]) for k, v in worst[p].items()}
                found.update(hotspots(sz, okz, uz))
            if self.path is not None and self.path.points.size:
                via = self._via_checks(d, p, float(T[p]))
                worst[p].update(via)
                found.update(c.time / T[p] for c in via.values() if c.ratio > 1.0 - NEAR_ACTIVE)
            spots.append(tuple(sorted(found)))
        lim = self.limits
        for p in range(x.shape[0]):
            t = float(T[p])
            for name, b, upper in (
                ("time_max", lim.time_max, True),
                ("time_min", lim.time_min, False),
            ):
                ratio = 1.0 + ((t - b) if upper else (b - t)) / b
                worst[p][name] = LimitCheck(name, "s", t, b, ratio, 0, t)
        assembled = ok.all(axis=-1)
        return [
            DenseCheck(
                n_samples=n,
                rate_hz=float((n - 1) / T[p]),
                samples_per_span=(n - 1) / self.n_spans,
                f=float(f[p]),
                energy=float(energy[p]),
                f_grid=float(f_grid[p]),
                f_error=float(f_err[p]),
                assembled=bool(np.asarray(assembled)[p]),
                limits=worst[p],
                hotspots=spots[p],
            )
            for p in range(x.shape[0])
        ]

    def _via_checks(self, d: dict[str, np.ndarray], p: int, T: float) -> dict[str, LimitCheck]:
        """The closest approach to every via point of design p on a dense evaluation
        (continuous minima already, :meth:`_path_samples`)."""
        out = {}
        tol = cast(PathLimits, self.path).via_tolerance
        for c in self._constraints:  # type: ignore[attr-defined]
            if c.over != "some":
                continue
            dist = d[c.key][0, p]
            j = int(np.argmin(dist))
            best = float(dist[j])
            ratio = best / tol
            ok = math.isfinite(ratio)
            out[c.name] = LimitCheck(
                c.name,
                "m",
                best if ok else math.nan,
                tol,
                ratio if ok else math.nan,
                0,
                float(d[f"{c.key}_u"][0, p, j]) * T,
            )
        return out

    def refined(self, points: Sequence[float]) -> TrajectoryProblem:
        """The same problem with more constraint points (normalised times in [0, 1]).

        Points closer than 1e-9 to one already present are dropped; the quadrature, E0 and
        the design vector are unchanged, so a design means the same in both problems.
        """
        have = list(self.constraint_points)
        grid = np.linspace(0.0, 1.0, self.n_grid)
        for u in sorted(float(v) for v in points):
            near_grid = np.min(np.abs(grid - u)) < 1e-9
            if not near_grid and all(abs(u - h) >= 1e-9 for h in have):
                have.append(u)
        if len(have) > MAX_CONSTRAINT_POINTS:
            raise ParapathInputError(
                f"{len(have)} constraint points exceed the maximum of "
                f"{MAX_CONSTRAINT_POINTS}; raise samples_per_span instead"
            )
        return dataclasses.replace(self, constraint_points=tuple(sorted(have)))

    def states(self, x: np.ndarray, n_samples: int) -> dict[str, np.ndarray]:
        """Sampled states of one design vector on a uniform grid of n_samples.

        Returns a dict of arrays (N, n): ``q``, ``q_dot``, ``q_ddot``, ``q_dddot``, ``tau``,
        the robot's extras (CaPaMan: ``tau_p``, ``tau_m``); ``passive`` (N, n_p); ``ok``
        and ``t`` (N,).
        """
        x = self.check_x(x)[:1]
        n_samples = check_int("n_samples", n_samples, 2)
        d = self._dynamics(x, n_samples, singularity=False, extra=False, path=False)
        out = {k: np.moveaxis(v[:, 0], 0, -1) for k, v in d.items() if v.ndim == 3}
        out["ok"] = d["ok"][0]
        out["t"] = np.linspace(0.0, float(x[0, -1]), n_samples)
        return out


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


def _group_names(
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


def _constraints(problem: TrajectoryProblem) -> tuple[Constraint, ...]:
    """Every limit of the problem as constraint objects, in the order of
    :meth:`TrajectoryProblem.sample_constraints`' blocks (joint limits first, not in g)."""
    robot, lim, n = problem.robot, problem.limits, problem.n_joints
    act = robot.actuated
    units = {JointKind.REVOLUTE: "rad", JointKind.PRISMATIC: "m"}
    q_unit = units[act[0].kind] if len({j.kind for j in act}) == 1 else "SI"
    span = float(max(j.upper - j.lower for j in act))
    grp = robot.joint_group
    joint_bounds = {
        "max": np.array([j.upper for j in act]),
        "min": np.array([j.lower for j in act]),
    }
    out = _bounds(grp, grp, "q", joint_bounds, span, q_unit, gradient=False, needs_assembly=False)
    if robot.passive:
        pas = robot.passive
        p_unit = units[pas[0].kind] if len({j.kind for j in pas}) == 1 else "SI"
        p_span = float(max(j.upper - j.lower for j in pas))
        pg = robot.passive_group
        p_bounds = {
            "min": np.array([j.lower for j in pas]),
            "max": np.array([j.upper for j in pas]),
        }
        out += _bounds(pg, pg, "passive", p_bounds, p_span, p_unit)
    out.append(
        Constraint(
            "singularity",
            "singularity",
            "singularity",
            np.array([lim.min_singularity]),
            False,
            1.0,
            "1",
        )
    )
    t_unit = "N m" if act[0].kind is JointKind.REVOLUTE else "N"
    t_bounds = {
        "max": None if lim.torque_max is None else np.resize(lim.torque_max, n),
        "min": None if lim.torque_min is None else np.resize(lim.torque_min, n),
    }
    out += _bounds("torque", "torque", "tau", t_bounds, _torque_scale(lim), t_unit)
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
    path = problem.path
    if path is not None:
        for i in range(path.boxes.shape[0]):
            out.append(
                Constraint(
                    f"keep_out{i + 1}",
                    "path",
                    f"keep_out{i + 1}",
                    np.array([path.margin]),
                    False,
                    PATH_SCALE,
                    "m",
                )
            )
        for i in range(path.points.shape[0]):
            out.append(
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
            )
    drives = problem.actuators
    if drives is not None:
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
    return tuple(out)


def _limit_series(problem: TrajectoryProblem, d: dict[str, np.ndarray]) -> list[LimitSeries]:
    """Every per-sample limit of the problem as sampled ratios (continuous.LimitSeries);
    the singularity bound only where it is active (min_singularity > 0). Via points
    (``over = "some"``) are checked by :meth:`TrajectoryProblem._via_checks`."""
    return [
        c.series(d)
        for c in problem._constraints  # type: ignore[attr-defined]
        if c.over == "every" and (c.name != "singularity" or problem.limits.min_singularity > 0.0)
    ]


def _display(robot: RobotModel, q: np.ndarray) -> str:
    """Joint values in display units, e.g. ``alpha1 = 60 deg, ...``."""
    return ", ".join(
        f"{j.name} = {v * j.kind.display_factor:.6g} {j.kind.display_unit}"
        for j, v in zip(robot.actuated, q, strict=True)
    )


def _default_robot() -> RobotModel:
    from .robots.capaman import default_capaman

    return default_capaman()


def _torque_scale(lim: Limits) -> float:
    """Normalisation of torque violations: the largest |bound| given, at least 1 mN m."""
    vals = [np.abs(b).max() for b in (lim.torque_min, lim.torque_max) if b is not None]
    return float(max([*vals, 1e-3]))


def _zero_acc_guess(rest: RestToRest, cp: np.ndarray) -> np.ndarray:
    """Project the guess control points onto the zero-end-acceleration pattern."""
    full = np.array(cp, dtype=float)
    full[:, 2] = full[:, 0]
    full[:, -3] = full[:, -1]
    return rest.control_points(rest.free_points(full))
