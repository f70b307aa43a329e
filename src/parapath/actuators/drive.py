"""Drive model: motor, gearbox and drive electronics of every actuated joint (SI, batched).

The energy a plant pays for is the electrical energy its drives draw, not the mechanical work
at the joints. This module maps joint-first arrays of effort ``tau``, speed ``q_dot`` and
acceleration ``q_ddot`` (shape (n, P, N), as :mod:`parapath.problem` samples them) to the
motor's torque, current and speed and to the electrical power, with pure elementwise numpy
(no loop over samples or individuals). Formulas and their choices: ``docs/actuators.md``.

Per joint k (index dropped), with gear ratio r (motor rad per joint rad, or per joint metre
for a ball screw of lead l: r = 2 pi / l), gearbox efficiency eta, rotor inertia J_m (motor
plus gearbox input, motor side), torque constant k_t, resistance R, viscous b and Coulomb
tau_c friction on the motor side::

    omega   = r q_dot                                  motor speed, rad/s
    tau_g   = tau / (r eta)   if tau q_dot > 0         the gearbox, by power-flow direction
            = tau eta / r     if tau q_dot < 0         (driving / back-driven)
    tau_m   = tau_g + J_m r q_ddot + b omega + tau_c sign(omega)
    i       = tau_m / k_t
    p_e     = tau_m omega + R i^2                      electrical power of the drive, W

so the rotor inertia reflected to the joint is r^2 J_m. Both switches, sign(omega) and the
power-flow direction sign(tau) sign(omega), are regularised over a motor speed omega_s
(``coulomb_speed``, default 1 rpm): sign(omega) ~ omega / sqrt(omega^2 + omega_s^2), so that
the motor torque is continuous in the design (a jump would stall gradient methods on the
motor-torque constraints) and at standstill the gearbox sits half-way between 1/eta and eta.
omega_s = 0 gives the exact switches. The power drawn from the supply
follows the regeneration mode: ``none`` sum_k max(p_e,k, 0); ``bus`` (the drives share a DC
bus) max(sum_k p_e,k^+ + eta_r p_e,k^-, 0); ``full`` sum_k (p_e,k^+ + eta_r p_e,k^-), with
p^+ = max(p, 0), p^- = min(p, 0) and eta_r the regeneration efficiency.

This numpy code is the reference of the compiled kernels' drive model
(:func:`parapath.kernels.fused.drive_block` and the electrical branch of
:func:`parapath.kernels.fused.reduce_block` transcribe :meth:`ActuatorSet._motor`,
:meth:`ActuatorSet.electrical_power` and :meth:`ActuatorSet.drawn_power` line by line): a
change of the formulas goes into both (``tests/test_compiled.py`` fails until they agree).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from ..core.errors import ParapathInputError
from ..trajectory.quadrature import drive_integral

__all__ = ["BREAKDOWN_TERMS", "RPM", "ActuatorSet", "Regeneration"]

RPM = 2.0 * math.pi / 60.0

#: The terms of :meth:`ActuatorSet.breakdown` that sum to the total (J).
BREAKDOWN_TERMS = (
    "mechanical_work",
    "gearbox_loss",
    "friction",
    "copper_loss",
    "rotor_kinetic",
    "braking_loss",
)


class Regeneration(StrEnum):
    """What happens to the power a braking drive returns (docs/actuators.md)."""

    NONE = "none"  #: lost in each drive's brake resistor
    BUS = "bus"  #: the drives share a DC bus: the net power counts, a negative total is lost
    FULL = "full"  #: all returned to the supply (times the regeneration efficiency)

    @classmethod
    def parse(cls, value: Any) -> Regeneration:
        """Validate a mode name; raises ParapathInputError naming the allowed ones."""
        try:
            return cls(value)
        except ValueError:
            allowed = ", ".join(m.value for m in cls)
            raise ParapathInputError(
                f"actuators.regeneration = {value!r} is not known; use one of: {allowed}"
            ) from None


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class ActuatorSet:
    """The drives of a robot's n actuated joints (SI, one entry per joint).

    Attributes
    ----------
    ratio : ndarray (n,)
        Motor rad per joint rad (revolute) or per joint metre (ball screw: 2 pi / lead).
    efficiency : ndarray (n,)
        Gearbox efficiency in (0, 1], applied by power-flow direction.
    rotor_inertia : ndarray (n,), kg m^2
        Motor rotor plus gearbox input, about the motor axis (motor side).
    torque_constant : ndarray (n,), N m/A
    resistance : ndarray (n,), ohm
        Such that the copper loss is R i^2 at the current i = tau_m / k_t (a three-phase
        winding with sine currents: 1.5 times the phase-to-phase value, k_t per A rms).
    viscous : ndarray (n,), N m s/rad
    coulomb : ndarray (n,), N m
        Friction on the motor side.
    torque_max : ndarray (n,), N m
        Peak motor torque (motor side), ``inf`` for none.
    current_max : ndarray (n,), A
    speed_max : ndarray (n,), rad/s
    regeneration : Regeneration
    regeneration_efficiency : float
        Fraction of the braking power fed back (``bus`` and ``full``), in [0, 1].
    coulomb_speed : float, rad/s
        Regularisation speed omega_s of sign(omega) (motor side), >= 0; 0: exact switches.
    description : dict of str
        Provenance (motor, gearbox, source), for outputs.
    """

    ratio: np.ndarray
    efficiency: np.ndarray
    rotor_inertia: np.ndarray
    torque_constant: np.ndarray
    resistance: np.ndarray
    viscous: np.ndarray
    coulomb: np.ndarray
    torque_max: np.ndarray
    current_max: np.ndarray
    speed_max: np.ndarray
    regeneration: Regeneration = Regeneration.NONE
    regeneration_efficiency: float = 1.0
    coulomb_speed: float = RPM
    description: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        names = (
            "ratio",
            "efficiency",
            "rotor_inertia",
            "torque_constant",
            "resistance",
            "viscous",
            "coulomb",
            "torque_max",
            "current_max",
            "speed_max",
        )
        arrays = [np.atleast_1d(np.asarray(getattr(self, k), dtype=float)) for k in names]
        n = max(a.size for a in arrays)
        for name, a in zip(names, arrays, strict=True):
            if a.ndim != 1 or a.size not in (1, n):
                raise ParapathInputError(
                    f"actuators.{name} has {a.size} values; give one or one per joint ({n})"
                )
            a = np.broadcast_to(a, (n,))
            if np.any(np.isnan(a)) or np.any(a == -np.inf):
                raise ParapathInputError(f"actuators.{name} = {a.tolist()} must be numbers")
            object.__setattr__(self, name, _frozen(a))
        for name in ("ratio", "torque_constant", "torque_max", "current_max", "speed_max"):
            v = getattr(self, name)
            if np.any(v <= 0.0):
                raise ParapathInputError(
                    f"actuators.{name} = {v.tolist()} must be > 0 for every joint"
                )
        for name in ("ratio", "torque_constant", "rotor_inertia", "resistance"):
            v = getattr(self, name)
            if not np.all(np.isfinite(v)):
                raise ParapathInputError(f"actuators.{name} = {v.tolist()} must be finite")
        for name in ("rotor_inertia", "resistance", "viscous", "coulomb"):
            v = getattr(self, name)
            if np.any(v < 0.0) or not np.all(np.isfinite(v)):
                raise ParapathInputError(
                    f"actuators.{name} = {v.tolist()} must be finite and >= 0 for every joint"
                )
        if np.any(self.efficiency <= 0.0) or np.any(self.efficiency > 1.0):
            raise ParapathInputError(
                f"actuators.gear_efficiency = {self.efficiency.tolist()} must be in (0, 1]"
            )
        object.__setattr__(self, "regeneration", Regeneration.parse(self.regeneration))
        eta_r = self.regeneration_efficiency
        if isinstance(eta_r, bool) or not isinstance(eta_r, int | float) or not 0 <= eta_r <= 1:
            raise ParapathInputError(
                f"actuators.regeneration_efficiency = {eta_r!r} must be a number in [0, 1]"
            )
        object.__setattr__(self, "regeneration_efficiency", float(eta_r))
        ws = self.coulomb_speed
        if isinstance(ws, bool) or not isinstance(ws, int | float) or not 0 <= ws < math.inf:
            raise ParapathInputError(
                f"actuators.coulomb_speed = {ws!r} rad/s must be a finite number >= 0"
            )
        object.__setattr__(self, "coulomb_speed", float(ws))
        object.__setattr__(self, "description", dict(self.description))

    @property
    def n_joints(self) -> int:
        """Number of drives n."""
        return int(self.ratio.size)

    def _col(self, name: str) -> np.ndarray:
        """A per-joint parameter as (n, 1, 1), to broadcast over (n, P, N)."""
        return getattr(self, name)[:, None, None]

    # ------------------------------------------------------------------ motor side

    def motor_states(
        self, tau: np.ndarray, q_dot: np.ndarray, q_ddot: np.ndarray
    ) -> dict[str, np.ndarray]:
        """Motor torque (N m), current (A) and speed (rad/s), each (n, P, N).

        Parameters
        ----------
        tau, q_dot, q_ddot : ndarray (n, P, N)
            Joint effort (N m or N), speed and acceleration (SI), joint-first.

        Returns
        -------
        dict with ``motor_torque``, ``motor_current``, ``motor_speed``.
        """
        tau_m, omega, _, _ = self._motor(tau, q_dot, q_ddot)
        return {
            "motor_torque": tau_m,
            "motor_current": tau_m / self._col("torque_constant"),
            "motor_speed": omega,
        }

    def _motor(self, tau: np.ndarray, q_dot: np.ndarray, q_ddot: np.ndarray):
        """(tau_m, omega, regularised sign(omega), tau_g), each (n, P, N)."""
        r, eta = self._col("ratio"), self._col("efficiency")
        omega = r * q_dot
        ws = self.coulomb_speed
        sign = omega / np.sqrt(omega * omega + ws * ws) if ws > 0.0 else np.sign(omega)
        # Power flows to the load (driving: 1) or back (back-driven: 0).
        driving = 0.5 * (1.0 + np.sign(tau) * sign)
        # tau / (r eta) when driving the load, tau eta / r when back-driven.
        tau_g = tau / r * (eta + (1.0 / eta - eta) * driving)
        tau_m = tau_g + self._col("rotor_inertia") * r * q_ddot + self._col("viscous") * omega
        tau_m = tau_m + self._col("coulomb") * sign
        return tau_m, omega, sign, tau_g

    def motor_partials(
        self, tau: np.ndarray, q_dot: np.ndarray, q_ddot: np.ndarray
    ) -> dict[str, np.ndarray]:
        """Partial derivatives of the motor torque and of the electrical power of every
        drive with respect to the joint effort, speed and acceleration, each (n, P, N).

        The derivatives of :meth:`_motor` and :meth:`electrical_power` (exact; the switch
        sign(tau) and, with ``coulomb_speed = 0``, sign(omega) almost everywhere): keys
        ``tau_m`` (the motor torque itself), ``dtau_m_dtau``, ``dtau_m_dqd``,
        ``dtau_m_dqdd``, ``p_e``, ``dp_dtau``, ``dp_dqd``, ``dp_dqdd``. The current is
        ``tau_m / torque_constant`` and the motor speed ``ratio * q_dot``.
        """
        r, eta = self._col("ratio"), self._col("efficiency")
        tau_m, omega, sign, _ = self._motor(tau, q_dot, q_ddot)
        ws = self.coulomb_speed
        dsign = ws * ws / (omega * omega + ws * ws) ** 1.5 if ws > 0.0 else np.zeros_like(omega)
        driving = 0.5 * (1.0 + np.sign(tau) * sign)
        c = 1.0 / eta - eta
        dtg_dtau = (eta + c * driving) / r
        dtg_domega = tau / r * c * 0.5 * np.sign(tau) * dsign
        dtm_dtau = dtg_dtau
        dtm_dqd = r * (dtg_domega + self._col("viscous") + self._col("coulomb") * dsign)
        dtm_dqdd = np.broadcast_to(self._col("rotor_inertia") * r, np.shape(tau_m))
        kt = self._col("torque_constant")
        dp_dtm = omega + 2.0 * self._col("resistance") * tau_m / (kt * kt)
        return {
            "tau_m": tau_m,
            "dtau_m_dtau": dtm_dtau,
            "dtau_m_dqd": dtm_dqd,
            "dtau_m_dqdd": dtm_dqdd,
            "p_e": tau_m * omega + self._col("resistance") * (tau_m / kt) ** 2,
            "dp_dtau": dp_dtm * dtm_dtau,
            "dp_dqd": dp_dtm * dtm_dqd + tau_m * r,
            "dp_dqdd": dp_dtm * dtm_dqdd,
        }

    def drawn_partials(self, p_e: np.ndarray, smoothing: float = 0.0) -> np.ndarray:
        """Derivative of :meth:`drawn_power` with respect to each drive's power p_e,
        (n, P, N) (exact; max(., 0) almost everywhere when ``smoothing`` is 0)."""
        eta_r = self.regeneration_efficiency
        dpos = _positive_slope(p_e, smoothing)
        if self.regeneration is Regeneration.NONE:
            return dpos
        dnet = dpos + eta_r * (1.0 - dpos)
        if self.regeneration is Regeneration.FULL:
            return dnet
        net = (_positive(p_e, smoothing) * (1.0 - eta_r) + eta_r * p_e).sum(axis=0)
        return dnet * _positive_slope(net, smoothing)[None]

    def electrical_power(
        self,
        tau: np.ndarray,
        q_dot: np.ndarray,
        q_ddot: np.ndarray,
        smoothing: float = 0.0,
    ) -> np.ndarray:
        """Electrical power of every drive p_e = tau_m omega + R i^2, (n, P, N), W.

        ``smoothing`` is accepted for symmetry with :meth:`drawn_power` (the motor states
        are continuous already: ``coulomb_speed``)."""
        tau_m, omega, _, _ = self._motor(tau, q_dot, q_ddot)
        i = tau_m / self._col("torque_constant")
        return tau_m * omega + self._col("resistance") * i * i

    def drawn_power(self, p_e: np.ndarray, smoothing: float = 0.0) -> np.ndarray:
        """Power drawn from the supply (P, N), W, from the drives' powers p_e (n, P, N).

        ``smoothing`` (W) > 0 replaces max(p, 0) by (p + sqrt(p^2 + eps^2) - eps) / 2.
        """
        if self.regeneration is Regeneration.NONE:
            return _positive(p_e, smoothing).sum(axis=0)
        net = self._net_power(p_e, smoothing)
        if self.regeneration is Regeneration.FULL:
            return net
        return _positive(net, smoothing)

    def _net_power(self, p_e: np.ndarray, smoothing: float) -> np.ndarray:
        """sum_k p_e,k^+ + eta_r p_e,k^- (P, N), W: the bus power (``bus``, ``full``)."""
        pos = _positive(p_e, smoothing)
        return (pos + self.regeneration_efficiency * (p_e - pos)).sum(axis=0)

    @property
    def switch_speed(self) -> np.ndarray:
        """The joint speed over which each drive's regularised switch crosses over,
        ``coulomb_speed / ratio`` (n,), rad/s or m/s: the drive quadrature grades its
        sub-grid down to a fraction of the switch time (0: the exact sign, graded fully)."""
        return self.coulomb_speed / self.ratio

    def kink_values(
        self, tau: np.ndarray, q_dot: np.ndarray, q_ddot: np.ndarray
    ) -> tuple[np.ndarray, ...]:
        """Values whose sign changes are the kinks of the drawn power and of the breakdown's
        terms (a jump of their slope), for the quadrature
        (:func:`parapath.trajectory.quadrature.drive_integral`): the efforts (the gearbox
        factor by power-flow direction), the drives' powers p_e (max(p_e, 0), regeneration)
        and, with ``bus``, the bus power; (n, P, N), (n, P, N) [, (1, P, N)]."""
        p_e = self.electrical_power(tau, q_dot, q_ddot)
        if self.regeneration is Regeneration.BUS:
            return tau, p_e, self._net_power(p_e, 0.0)[None]
        return tau, p_e

    def supply_power(
        self,
        tau: np.ndarray,
        q_dot: np.ndarray,
        q_ddot: np.ndarray,
        smoothing: float = 0.0,
    ) -> np.ndarray:
        """:meth:`drawn_power` of the joint states (n, P, N): (P, N), W."""
        return self.drawn_power(self.electrical_power(tau, q_dot, q_ddot, smoothing), smoothing)

    def breakdown(
        self, tau: np.ndarray, q_dot: np.ndarray, q_ddot: np.ndarray, duration: np.ndarray
    ) -> dict[str, np.ndarray]:
        """Where the electrical energy of sampled moves goes, each (P,), J.

        Parameters
        ----------
        tau, q_dot, q_ddot : ndarray (n, P, N)
            Joint-first samples on a uniform grid over [0, T] (N odd; integrated by
            :func:`parapath.trajectory.quadrature.drive_integral`).
        duration : ndarray (P,), s

        Returns
        -------
        dict
            The terms of :data:`BREAKDOWN_TERMS`, which sum to ``electrical``:
            ``mechanical_work`` (net joint work, integral of sum tau q_dot), ``gearbox_loss``,
            ``friction`` (viscous and Coulomb), ``copper_loss`` (R i^2), ``rotor_kinetic``
            (integral of J_m omega omega_dot: the change of the rotors' kinetic energy, 0
            rest to rest) and ``braking_loss`` (braking power the supply does not get back);
            and besides: ``electrical`` (the energy drawn, J), ``regenerated`` (the braking
            energy at the drives' terminals, integral of sum max(-p_e, 0)), ``recovered``
            (``regenerated - braking_loss``: what the bus or supply reused) and
            ``electrical_mean_power`` (W).
        """
        names = (*BREAKDOWN_TERMS, "electrical", "regenerated")
        terms = self._breakdown_terms
        stacked = drive_integral(
            terms, tau, q_dot, q_ddot, duration, self.kink_values, self.switch_speed
        )
        out = dict(zip(names, stacked, strict=True))
        out["recovered"] = out["regenerated"] - out["braking_loss"]
        out["electrical_mean_power"] = out["electrical"] / duration
        return out

    def _breakdown_terms(
        self, tau: np.ndarray, q_dot: np.ndarray, q_ddot: np.ndarray
    ) -> np.ndarray:
        """The integrands of :meth:`breakdown` (8, P, N), W, in its order."""
        r = self._col("ratio")
        tau_m, omega, sign, tau_g = self._motor(tau, q_dot, q_ddot)
        i = tau_m / self._col("torque_constant")
        power = tau * q_dot
        p_e = tau_m * omega + self._col("resistance") * i * i
        drawn = self.drawn_power(p_e)
        return np.stack(
            [
                power.sum(axis=0),
                (tau_g * omega - power).sum(axis=0),
                (self._col("viscous") * omega * omega + self._col("coulomb") * sign * omega).sum(
                    axis=0
                ),
                (self._col("resistance") * i * i).sum(axis=0),
                (self._col("rotor_inertia") * r * q_ddot * omega).sum(axis=0),
                drawn - p_e.sum(axis=0),
                drawn,
                np.maximum(-p_e, 0.0).sum(axis=0),
            ]
        )

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready record (SI; speeds also in rpm)."""
        return {
            **self.description,
            "ratio": self.ratio.tolist(),
            "gear_efficiency": self.efficiency.tolist(),
            "rotor_inertia_kg_m2": self.rotor_inertia.tolist(),
            "reflected_inertia_kg_m2": (self.rotor_inertia * self.ratio**2).tolist(),
            "torque_constant_nm_a": self.torque_constant.tolist(),
            "resistance_ohm": self.resistance.tolist(),
            "viscous_nm_s_rad": self.viscous.tolist(),
            "coulomb_nm": self.coulomb.tolist(),
            "torque_max_nm": self.torque_max.tolist(),
            "current_max_a": self.current_max.tolist(),
            "speed_max_rad_s": self.speed_max.tolist(),
            "speed_max_rpm": (self.speed_max / RPM).tolist(),
            "regeneration": self.regeneration.value,
            "regeneration_efficiency": self.regeneration_efficiency,
            "coulomb_speed_rpm": self.coulomb_speed / RPM,
        }

    @classmethod
    def ideal(cls, n: int, regeneration: Regeneration | str = Regeneration.NONE) -> ActuatorSet:
        """Lossless direct drives (ratio 1, efficiency 1, no R, friction or inertia, no
        limits): the electrical energy is then the positive (``none``) or net (``full``)
        mechanical work."""
        one, zero, inf = np.ones(n), np.zeros(n), np.full(n, np.inf)
        mode = Regeneration.parse(regeneration)
        return cls(one, one, zero, one, zero, zero, zero, inf, inf, inf, mode, 1.0, 0.0)


def _positive_slope(x: np.ndarray, eps: float) -> np.ndarray:
    """d/dx of :func:`_positive` (the exact max(x, 0): 1 for x > 0, else 0)."""
    if eps > 0.0:
        return 0.5 * (1.0 + x / np.sqrt(x * x + eps * eps))
    return (x > 0.0).astype(float)


def _positive(x: np.ndarray, eps: float) -> np.ndarray:
    """max(x, 0); smoothed to (x + sqrt(x^2 + eps^2) - eps) / 2 (within eps / 2) when eps > 0."""
    if eps > 0.0:
        return 0.5 * (x + np.sqrt(x * x + eps * eps) - eps)
    return np.maximum(x, 0.0)
