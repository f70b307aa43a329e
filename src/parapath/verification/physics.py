"""Physics self-checks of any robot behind the protocol, as run by ``parapath verify``.

Each check computes one figure and compares it with a stated tolerance:

* power balance: sum_k tau_k q_dot_k = d/dt (K + V) at every sample of seeded smooth
  motions (energy derivative by an 8th-order central difference);
* path independence: the net work of rest-to-rest motions with different shapes and
  durations equals the potential-energy change (Gauss-Legendre quadrature);
* statics: at rest, tau = dV/dq (central differences);
* MuJoCo: an independent multibody model gives the same actuator efforts.

The robot supplies its inverse dynamics and mechanical energy (independent of each other),
a reference move and a region of assembled states (``check_move``, ``check_region``), and
its MuJoCo comparison (``mujoco_agreement``): see ``docs/robots.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..problem import as_robot_model
from ..robots.base import RobotModel
from ..trajectory import polynomial_trajectory

__all__ = [
    "CheckResult",
    "mujoco_check",
    "path_independence_check",
    "power_balance_check",
    "run_checks",
    "statics_check",
]


def _tau(robot: RobotModel, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """Efforts (..., n) of states (..., n) through the protocol's joint-first motion()."""
    shape = q.shape
    n = shape[-1]
    mo = robot.motion(
        q.reshape(-1, n).T, qd.reshape(-1, n).T, qdd.reshape(-1, n).T, singularity=False
    )
    return mo.tau.T.reshape(shape)


def _dissipated(robot: RobotModel, q: np.ndarray, qd: np.ndarray) -> np.ndarray | None:
    """Power (...,), W, that the robot's dampers dissipate, or None (no dampers): robots
    from a file with joint damping (``MjcfModel.dissipated_power``)."""
    if not getattr(robot, "has_damping", False):
        return None
    return np.asarray(robot.dissipated_power(q, qd), dtype=float)  # type: ignore[attr-defined]


def _potential(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    return robot.mechanical_energy(q, np.zeros_like(q))


@dataclass(frozen=True)
class CheckResult:
    """One verification figure against its tolerance."""

    name: str
    value: float
    tolerance: float
    description: str

    @property
    def passed(self) -> bool:
        """The figure is finite and within the tolerance."""
        return bool(np.isfinite(self.value) and self.value <= self.tolerance)

    #: Column names of :meth:`row`.
    COLUMNS = ("check", "figure", "tolerance", "result", "what")

    def row(self) -> tuple[str, str, str, str, str]:
        """The check as table cells: name, figure, tolerance, PASS/FAIL, description."""
        verdict = "PASS" if self.passed else "FAIL"
        return (self.name, f"{self.value:.2e}", f"{self.tolerance:.0e}", verdict, self.description)


def _sinusoids(robot: RobotModel, seed: int):
    """A seeded smooth motion inside the robot's check region (amplitude 10-30 % of it)."""
    lo, hi = (np.asarray(v, dtype=float) for v in robot.check_region)
    n = lo.size
    rng = np.random.default_rng(seed)
    span = hi - lo
    amp = rng.uniform(0.1, 0.3, n) * 0.5 * span
    a0 = rng.uniform(lo + amp, hi - amp)
    w = rng.uniform(2.0, 6.0, n)
    ph = rng.uniform(0.0, 2.0 * np.pi, n)

    def motion(t: np.ndarray):
        arg = w * np.asarray(t)[..., None] + ph
        return a0 + amp * np.sin(arg), amp * w * np.cos(arg), -amp * w * w * np.sin(arg)

    return motion


def power_balance_check(robot: Any, *, seed: int = 0, n_motions: int = 3) -> CheckResult:
    """Max over samples of |sum tau q_dot - d(K+V)/dt| / max |power| (tolerance 1e-6)."""
    robot = as_robot_model(robot)
    coef = (1 / 280, -4 / 105, 1 / 5, -4 / 5, 0.0, 4 / 5, -1 / 5, 4 / 105, -1 / 280)
    h = 1e-3
    worst = 0.0
    t = np.linspace(0.0, 1.0, 201)
    for i in range(n_motions):
        motion = _sinusoids(robot, seed + i)
        a, ad, add = motion(t)
        power = (_tau(robot, a, ad, add) * ad).sum(axis=-1)
        lost = _dissipated(robot, a, ad)
        if lost is not None:  # the dampers take this much of the actuators' power
            power = power - lost
        de = np.zeros_like(t)
        for j, cj in zip(range(-4, 5), coef, strict=True):
            if cj:
                aa, aad, _ = motion(t + j * h)
                de += cj * robot.mechanical_energy(aa, aad)
        de /= h
        worst = max(worst, float(np.max(np.abs(power - de)) / np.max(np.abs(power))))
    damped = getattr(robot, "has_damping", False)
    return CheckResult(
        "power balance",
        worst,
        1e-6,
        "max |sum tau q_dot - d(K+V)/dt| / max |power| on seeded smooth motions"
        + (" (minus the dampers' power v^T D v; V includes the springs)" if damped else ""),
    )


def path_independence_check(robot: Any) -> CheckResult:
    """Net work of rest-to-rest moves vs the potential-energy change (tolerance 1e-6).

    Relative to |Delta V|, or to the move's absolute work when Delta V vanishes (zero
    gravity)."""
    robot = as_robot_model(robot)
    start, end = (np.asarray(v, dtype=float) for v in robot.check_move)
    x, wts = np.polynomial.legendre.leggauss(64)
    u = 0.5 * (x + 1.0)
    dv = _potential(robot, end) - _potential(robot, start)
    worst = 0.0
    for c in (-1.0, 0.0, 1.5):
        for duration in (1.0, 2.0, 3.0):
            traj = polynomial_trajectory(start, end, duration, shape_c=c)
            a, ad, add = (traj.evaluate(u * duration, j) for j in range(3))
            power = (_tau(robot, a, ad, add) * ad).sum(axis=-1)
            lost = _dissipated(robot, a, ad)
            if lost is not None:  # work the dampers took: not stored in V
                power = power - lost
            work = 0.5 * duration * float(np.dot(wts, power))
            # Relative to |Delta V|; without gravity Delta V = 0, so relative to the
            # absolute work of the move instead.
            abs_work = 0.5 * duration * float(np.dot(wts, np.abs(power)))
            scale = abs(float(dv)) if abs(float(dv)) > 1e-9 * abs_work else abs_work
            worst = max(worst, abs(work - float(dv)) / scale if scale > 0.0 else 0.0)
    return CheckResult(
        "path independence",
        worst,
        1e-6,
        "max |net work - Delta V| / |Delta V| (or / absolute work if Delta V = 0) over 3 "
        "shapes x 3 durations, the robot's reference move"
        + (" (less the dampers' work)" if getattr(robot, "has_damping", False) else ""),
    )


def statics_check(robot: Any, *, seed: int = 0, n_states: int = 20) -> CheckResult:
    """At rest, tau equals the gradient of V (central differences; tolerance 1e-7)."""
    robot = as_robot_model(robot)
    lo, hi = (np.asarray(v, dtype=float) for v in robot.check_region)
    rng = np.random.default_rng(seed)
    a = rng.uniform(lo, hi, (n_states, lo.size))
    z = np.zeros_like(a)
    tau = _tau(robot, a, z, z)
    h = 1e-6
    grad = np.stack(
        [
            (_potential(robot, a + h * e) - _potential(robot, a - h * e)) / (2 * h)
            for e in np.eye(lo.size)
        ],
        axis=-1,
    )
    ok = np.isfinite(tau).all(axis=-1)
    # Relative to the largest torque; absolute (N m) when every torque is zero (no gravity).
    scale = float(np.max(np.abs(tau[ok]), initial=0.0))
    err = float(np.max(np.abs(tau[ok] - grad[ok]), initial=0.0))
    err = err / scale if scale > 0.0 else err
    return CheckResult("statics", err, 1e-7, "max |tau - dV/dq| / max |tau| at rest")


def mujoco_check(robot: Any, *, seed: int = 0) -> CheckResult:
    """The robot's efforts against MuJoCo's (tolerance 1e-6 of the peak effort)."""
    robot = as_robot_model(robot)
    value = float(robot.mujoco_agreement(seed=seed))
    return CheckResult(
        "MuJoCo agreement",
        value,
        1e-6,
        "max |tau - tau_MuJoCo| / peak |tau| on the reference move, random and static states",
    )


def run_checks(robot: Any, *, seed: int = 0, mujoco: bool = True) -> list[CheckResult]:
    """All checks, in a fixed order."""
    out = [power_balance_check(robot, seed=seed), path_independence_check(robot)]
    out.append(statics_check(robot, seed=seed))
    if mujoco:
        out.append(mujoco_check(robot, seed=seed))
    return out
