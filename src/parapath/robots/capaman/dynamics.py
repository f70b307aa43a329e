"""Inverse dynamics of CaPaMan by virtual power, and the mechanism's energies.

The crank torques split as in the paper's Eq. (6), ``tau = tau_p + tau_M``:

* ``tau_p``, the platform's share: the torque that the ball-joint force F_k puts on crank k,
  ``tau_pk = F_k . v_k`` with v_k = b (-sin(alpha_k) t_k + cos(alpha_k) z). Summed by
  virtual power it is ``J_H^T W_f + J_w^T W_m - J_s^T f_r`` (docs/dynamics.md), where
  (W_f, W_m) is the platform's Newton-Euler wrench about H and f_r the radial components
  of the ball-joint forces, which accelerate the connecting bars along their guides;
* ``tau_M``, the legs' share: inertia and gravity of crank, follower, coupler and bar.

Energies (:func:`mechanical_energy`) are computed from the body velocities and heights
directly, independently of the torque code, so that power balance is a real check.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...core import chunks as _chunks
from ..bodies import BodyStates, Energies, energies_from_states
from . import _kernel
from .kinematics import _motion_core, check_alpha
from .model import Robot

__all__ = [
    "BodyStates",
    "Energies",
    "InverseDynamics",
    "ball_joint_forces",
    "body_states",
    "inverse_dynamics",
    "mechanical_energy",
]


@dataclass(frozen=True)
class InverseDynamics:
    """Crank torques of a batch of states.

    Attributes
    ----------
    tau : ndarray, shape (..., 3), N m
        Total actuator torque on each crank shaft, positive about r_k (raising the crank
        from t_k towards z).
    tau_platform : ndarray, shape (..., 3), N m
        The platform's share tau_p (Eq. 6), through the ball-joint forces.
    tau_legs : ndarray, shape (..., 3), N m
        The legs' share tau_M (Eq. 6).
    stroke : ndarray, shape (..., 3), m
        Passive strokes (from the kinematics, for constraint checks).
    valid : ndarray of bool, shape (...)
        False where the configuration does not assemble (torques NaN there).
    """

    tau: np.ndarray
    tau_platform: np.ndarray
    tau_legs: np.ndarray
    stroke: np.ndarray
    valid: np.ndarray


def _rotate_inertia(rot: np.ndarray, inertia: np.ndarray) -> np.ndarray:
    """R I R^T for batched R (..., 3, 3)."""
    return rot @ inertia @ np.swapaxes(rot, -1, -2)


def _dynamics_core(
    robot: Robot, alpha: np.ndarray, alpha_dot: np.ndarray, alpha_ddot: np.ndarray
) -> dict[str, np.ndarray]:
    """Hot path: torques and strokes of (..., 3) states through the kernel."""
    batch = alpha.shape[:-1]
    c = _kernel.geometry_constants(robot.geometry)
    mc = _kernel.mass_constants(robot)
    raw = _chunks.run_chunked(
        lambda a, ad, add: _kernel.motion_chunk(c, a, ad, add, mass=mc),
        *(_chunks.to_leg_first(x) for x in (alpha, alpha_dot, alpha_ddot)),
    )
    out = {k: _chunks.from_leg_first(raw[k], batch) for k in ("tau", "tau_p", "tau_m", "stroke")}
    valid = np.isfinite(out["stroke"]).all(axis=-1) & np.isfinite(out["tau"]).all(-1)
    for key in ("tau", "tau_p", "tau_m", "stroke"):
        out[key] = np.where(valid[..., None], out[key], np.nan)
    out["valid"] = valid
    return out


def _prepare(alpha, alpha_dot, alpha_ddot):
    alpha = check_alpha(alpha)
    alpha_dot = check_alpha(alpha_dot, "alpha_dot")
    alpha_ddot = check_alpha(alpha_ddot, "alpha_ddot")
    return np.broadcast_arrays(alpha, alpha_dot, alpha_ddot)


def inverse_dynamics(
    robot: Robot,
    alpha: np.ndarray | Sequence[float],
    alpha_dot: np.ndarray | Sequence[float],
    alpha_ddot: np.ndarray | Sequence[float],
) -> InverseDynamics:
    """Crank torques that produce a given motion (rigid, frictionless closed chain).

    Parameters
    ----------
    robot : Robot
    alpha : array-like, shape (..., 3), rad
    alpha_dot : array-like, shape (..., 3), rad/s
    alpha_ddot : array-like, shape (..., 3), rad/s^2

    Returns
    -------
    InverseDynamics
        ``tau = tau_platform + tau_legs`` (Eq. 6), N m; NaN where there is no assembly.
    """
    a, ad, add = _prepare(alpha, alpha_dot, alpha_ddot)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = _dynamics_core(robot, a, ad, add)
    return InverseDynamics(
        tau=out["tau"],
        tau_platform=out["tau_p"],
        tau_legs=out["tau_m"],
        stroke=out["stroke"],
        valid=out["valid"],
    )


def ball_joint_forces(
    robot: Robot,
    alpha: np.ndarray | Sequence[float],
    alpha_dot: np.ndarray | Sequence[float],
    alpha_ddot: np.ndarray | Sequence[float],
) -> np.ndarray:
    """Forces F_k that the legs exert on the platform at the ball joints.

    The radial components follow from each bar's motion along its guide; the six in-plane
    components (F_k . t_k, F_k . z) from the platform's six Newton-Euler equations
    (a batched 6x6 solve).

    Returns
    -------
    ndarray, shape (..., 3, 3), N
        [leg, xyz] in world axes.
    """
    a, ad, add = _prepare(alpha, alpha_dot, alpha_ddot)
    with np.errstate(invalid="ignore", divide="ignore"):
        return _ball_joint_forces(robot, a, ad, add)


def _ball_joint_forces(robot: Robot, a: np.ndarray, ad: np.ndarray, add: np.ndarray):
    geo = robot.geometry
    k = _motion_core(geo, a, ad, add, jacobians=False)
    # Platform Newton-Euler wrench about H, from the kinematics (not from the kernel).
    mp = robot.masses.moving_platform
    rot = k["rotation"]
    omega, omega_dot = k["angular_velocity"], k["angular_acceleration"]
    rho_c = (rot @ mp.com[:, None])[..., 0]
    acc_g = (
        k["acceleration"] + np.cross(omega_dot, rho_c) + np.cross(omega, np.cross(omega, rho_c))
    )
    w_f = mp.mass * (acc_g - robot.gravity)
    i_w = _rotate_inertia(rot, mp.inertia)
    w_m = (i_w @ omega_dot[..., None])[..., 0] + np.cross(omega, (i_w @ omega[..., None])[..., 0])
    w_m = w_m + np.cross(rho_c, w_f)
    f_r = robot.masses.bar.mass * (geo.radial @ robot.gravity - k["stroke_ddot"])
    rad, tan = geo.radial, geo.tangential
    ez = np.array([0.0, 0.0, 1.0])
    rho = k["joints"] - k["centre"][..., None, :]
    f0 = f_r[..., :, None] * rad  # (..., leg, xyz)
    rhs_f = w_f - f0.sum(axis=-2)
    rhs_m = w_m - np.cross(rho, f0).sum(axis=-2)
    mat = np.zeros((*a.shape[:-1], 6, 6))
    for leg in range(3):
        mat[..., 0:3, leg] = tan[leg]
        mat[..., 3:6, leg] = np.cross(
            rho[..., leg, :], np.broadcast_to(tan[leg], (*rho.shape[:-2], 3))
        )
        mat[..., 0:3, 3 + leg] = ez
        mat[..., 3:6, 3 + leg] = np.cross(
            rho[..., leg, :], np.broadcast_to(ez, (*rho.shape[:-2], 3))
        )
    rhs = np.concatenate([rhs_f, rhs_m], axis=-1)
    valid = k["valid"]
    sol = np.full(rhs.shape, np.nan)
    if np.any(valid):
        sol[valid] = np.linalg.solve(mat[valid], rhs[valid][..., None])[..., 0]
    return f0 + sol[..., :3, None] * tan + sol[..., 3:, None] * ez


# ------------------------------------------------------------------------------ energy


def body_states(
    robot: Robot,
    alpha: np.ndarray | Sequence[float],
    alpha_dot: np.ndarray | Sequence[float],
) -> BodyStates:
    """World-frame state of every rigid body, from the kinematics alone.

    Parameters
    ----------
    robot : Robot
    alpha : array-like, shape (..., 3), rad
    alpha_dot : array-like, shape (..., 3), rad/s
    """
    alpha = check_alpha(alpha)
    alpha_dot = check_alpha(alpha_dot, "alpha_dot")
    alpha, alpha_dot = np.broadcast_arrays(alpha, alpha_dot)
    geo = robot.geometry
    ms = robot.masses
    with np.errstate(invalid="ignore", divide="ignore"):
        k = _motion_core(geo, alpha, alpha_dot, np.zeros_like(alpha), jacobians=False)
    rad, tan = geo.radial, geo.tangential
    ez = np.array([0.0, 0.0, 1.0])
    ca, sa = k["ca"][..., None], k["sa"][..., None]
    u = ca * tan + sa * ez  # crank direction, (..., leg, xyz)
    w = -sa * tan + ca * ez
    r = np.broadcast_to(rad, u.shape)
    base = geo.base_radius * rad  # O_k
    ad = alpha_dot[..., None]
    omega_link = ad * rad  # crank and follower angular velocity alpha_dot r_k
    rot_link = np.stack([u, w, r], axis=-1)  # columns (u, w, r)

    pos, vel, angv, inert, mass = {}, {}, {}, {}, {}
    for name, pivot in (
        ("crank", base - 0.5 * geo.frame_link * tan),
        ("follower", base + 0.5 * geo.frame_link * tan),
    ):
        link = getattr(ms, name)
        arm = (rot_link @ link.com[:, None])[..., 0]
        pos[name] = pivot + arm
        vel[name] = np.cross(omega_link, arm)
        angv[name] = omega_link
        inert[name] = _rotate_inertia(rot_link, link.inertia)
        mass[name] = link.mass
    leg_frame = np.stack([r, np.broadcast_to(tan, u.shape), np.broadcast_to(ez, u.shape)], -1)
    mid = base + geo.crank * u
    mid_vel = geo.crank * ad * w
    stroke = k["stroke"][..., None]
    stroke_dot = k["stroke_dot"][..., None]
    for name, origin, v in (
        ("coupler", mid, mid_vel),
        ("bar", mid + stroke * rad, mid_vel + stroke_dot * rad),
    ):
        body = getattr(ms, name)
        pos[name] = origin + leg_frame @ body.com
        vel[name] = v
        angv[name] = np.zeros_like(v)
        inert[name] = np.broadcast_to(_rotate_inertia(leg_frame, body.inertia), (*v.shape, 3))
        mass[name] = body.mass
    mp = ms.moving_platform
    rot = k["rotation"]
    rho_c = (rot @ mp.com[:, None])[..., 0]
    pos["platform"] = k["centre"] + rho_c
    vel["platform"] = k["velocity"] + np.cross(k["angular_velocity"], rho_c)
    angv["platform"] = k["angular_velocity"]
    inert["platform"] = _rotate_inertia(rot, mp.inertia)
    mass["platform"] = mp.mass
    return BodyStates(mass, pos, vel, angv, inert)


def mechanical_energy(
    robot: Robot,
    alpha: np.ndarray | Sequence[float],
    alpha_dot: np.ndarray | Sequence[float],
) -> Energies:
    """Kinetic and potential energy from the body states (independent of the torques).

    ``K = sum_i (m_i |v_i|^2 + omega_i . I_i omega_i) / 2`` and
    ``V = -sum_i m_i g . x_i`` over the platform (with payload) and, per leg, crank,
    follower, coupler and bar.
    """
    return energies_from_states(body_states(robot, alpha, alpha_dot), robot.gravity)
