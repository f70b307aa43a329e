"""Energy measures and their quadrature (Eq. 9; docs/problem.md, "Energy measures").

:class:`EnergyMeasure` names how the actuating energy E is measured, :func:`energy_unit`
gives its unit, :func:`simpson_weights` the composite Simpson rule on the uniform grid, and
:func:`energy_from_power` / :func:`sampled_energy` integrate sampled joint powers and
efforts (time-last and joint-first arrays). A new energy measure goes here (and, for the
compiled kernel, in ``compiled.MeasureCode``).
"""

from __future__ import annotations

from enum import StrEnum
from functools import partial

import numpy as np

from ..actuators import ActuatorSet
from ..core.errors import ParapathInputError
from ..robots.base import JointKind, RobotModel
from ..trajectory.quadrature import KinkValues, drive_integral, simpson_weights

__all__ = [
    "ENERGY_UNITS",
    "EnergyMeasure",
    "drive_kinks",
    "energy_from_power",
    "energy_unit",
    "joint_power",
    "sampled_energy",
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
    """Energy of sampled trajectories by composite Simpson quadrature (the electrical
    measures: :func:`parapath.trajectory.quadrature.drive_integral`, graded at the rest ends).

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
        act = actuators
        t, qd, qdd = (np.moveaxis(a, -1, 0) for a in (tau, q_dot, q_ddot))
        drawn = partial(act.supply_power, smoothing=eps)
        kinks = drive_kinks(act, eps)
        energy = drive_integral(drawn, t, qd, qdd, duration, kinks, act.switch_speed)
        if measure is EnergyMeasure.MEAN_ELECTRICAL_POWER:
            energy = energy / duration
        return energy
    if measure is EnergyMeasure.TORQUE_SQUARED:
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


def drive_kinks(act: ActuatorSet, smoothing: float) -> KinkValues:
    """The kinks of the drawn power with smoothing (W) for the drive quadrature: all of
    :meth:`ActuatorSet.kink_values` when exact; with smoothing > 0 max(p, 0) is smooth and
    only the efforts' sign changes (the gear factor) remain, so that the rule's edges do not
    follow a smoothed corner (whose derivative the exact gradients leave out)."""
    if smoothing > 0.0:
        return lambda tau, q_dot, q_ddot: (tau,)
    return act.kink_values


def joint_power(d: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(power, tau, ok) of sampled states: joint powers and efforts (n, P, N), zero where
    unassembled (W and N m or N), and the assembled samples (P, N)."""
    ok = d["ok"]
    tau = np.where(ok[None], d["tau"], 0.0)
    return tau * d["q_dot"], tau, ok


def sampled_energy(
    measure: EnergyMeasure,
    power: np.ndarray,
    tau: np.ndarray,
    T: np.ndarray,
    eps: float = 0.0,
    actuators: ActuatorSet | None = None,
    motion: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Energy (P,) from joint-first power and effort arrays (n, P, N) on a uniform grid.

    ``eps`` is the absolute smoothing (W; :func:`energy_from_power`); ``motion`` =
    (q_dot, q_ddot), the same shape, and ``actuators`` are used by the electrical measures.
    """
    if measure.electrical and motion is not None:
        act = actuators
        if act is None:
            raise ParapathInputError(f"energy_measure = '{measure.value}' needs actuators")
        qd, qdd = motion
        drawn = partial(act.supply_power, smoothing=eps)
        kinks = drive_kinks(act, eps)
        energy = drive_integral(drawn, tau, qd, qdd, T, kinks, act.switch_speed)
        if measure is EnergyMeasure.MEAN_ELECTRICAL_POWER:
            energy = energy / T
        return energy
    return energy_from_power(np.moveaxis(power, 0, -1), np.moveaxis(tau, 0, -1), T, measure, eps)
