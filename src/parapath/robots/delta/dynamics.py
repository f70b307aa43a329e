"""Inverse dynamics of the Delta robot by virtual power, and its mechanical energy.

Bodies (``docs/delta.md``, sections 1, 4 and 5): per leg an upper arm rotating about its
shoulder axis t_k and a forearm rod pair; the platform (with payload) translating. The
crank torques are ``tau = sum_bodies J_v^T m (a - g) + J_w^T (I w_dot + w x I w)`` with each
body's velocity Jacobians with respect to theta_dot; written out, for crank j:

``tau_j = I_A theta_ddot_j - m_A g . dx_A/dtheta_j + E'_j . Psi_j + J_j . (F_P + sum_k Phi_k)``

where ``J_j`` is column j of the forward Jacobian, ``F_P = m_P (p_ddot - g)`` and
(Phi_k, Psi_k) are the shares of forearm k's inertia and weight carried by the platform
and the elbow:

* ``forearm_model = "rigid"``: the rod pair is a rigid axisymmetric rod of mass m_f, centre
  of mass at ``E_k + lambda s_k`` (lambda = com_from_elbow / l) and transverse inertia I_f;
  with ``F_k = m_f ((1 - lambda) E_ddot_k + lambda p_ddot - g)`` and the normal part of the
  forearm acceleration ``s_ddot_perp = s_ddot - s (s . s_ddot) / l^2``:
  ``Phi_k = lambda F_k + (I_f / l^2) s_ddot_perp``,
  ``Psi_k = (1 - lambda) F_k - (I_f / l^2) s_ddot_perp``;
* ``forearm_model = "lumped"``: point masses phi m_f at the elbow and (1 - phi) m_f on the
  platform (phi = ``lumped_elbow_fraction``): ``Psi_k = phi m_f (E_ddot_k - g)``,
  ``Phi_k = (1 - phi) m_f (p_ddot - g)``.

:func:`mechanical_energy` works from the body states (:func:`body_states`) with the full
world inertia tensors, independently of the torque formula, so that the power balance
``tau . theta_dot = dE/dt`` is a real check of it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from parapath.core.chunks import from_leg_first, run_chunked, to_leg_first
from parapath.core.errors import ParapathInputError
from parapath.robots.bodies import BodyStates, Energies, energies_from_states

from . import _kernel
from .kinematics import PlatformBranch, _check_branch, _dot, _motion_core, _prepare
from .model import DeltaRobot

__all__ = [
    "DeltaBodyStates",
    "DeltaInverseDynamics",
    "ForearmModel",
    "body_states",
    "inverse_dynamics",
    "mechanical_energy",
]

#: How the forearm rod pairs enter the dynamics: as rigid rods (exact) or as the common
#: two-point-mass simplification.
ForearmModel = Literal["rigid", "lumped"]


def _check_model(forearm_model: str) -> None:
    if forearm_model not in ("rigid", "lumped"):
        raise ParapathInputError(
            f"forearm_model = {forearm_model!r} is not allowed; use 'rigid' or 'lumped'"
        )


@dataclass(frozen=True)
class DeltaInverseDynamics:
    """Crank torques of a batch of states.

    Attributes
    ----------
    tau : ndarray, shape (..., 3), N m
        Actuator torque on each upper arm, positive about t_k (driving the arm down).
    tau_arms : ndarray, shape (..., 3), N m
        The upper arms' own inertia and weight.
    tau_forearms : ndarray, shape (..., 3), N m
        The forearm rod pairs' share.
    tau_platform : ndarray, shape (..., 3), N m
        The platform's (and payload's) share, J^T m_P (p_ddot - g).
    position : ndarray, shape (..., 3), m
        Platform centre (forward kinematics).
    valid : ndarray of bool, shape (...)
        False where the angles do not assemble (torques NaN there).
    """

    tau: np.ndarray
    tau_arms: np.ndarray
    tau_forearms: np.ndarray
    tau_platform: np.ndarray
    position: np.ndarray
    valid: np.ndarray


def _reference_core(robot: DeltaRobot, th, thd, thdd, forearm_model: str, branch: str):
    """The torques in vector form, (..., 3, 3) arrays: the readable reference of the kernel."""
    geo, ms, grav = robot.geometry, robot.masses, robot.gravity
    k = _motion_core(geo, th, thd, thdd, branch)
    valid = k["valid"]
    arm = ms.upper_arm
    fa = ms.forearm
    m_p = ms.platform.mass + ms.payload.mass
    # Upper arms: I_A theta_ddot - m_A g . dx_A/dtheta, dx_A/dtheta = -c_x w + c_z u.
    cx, cz = float(arm.com[0]), float(arm.com[2])
    i_axis = float(arm.inertia[1, 1]) + arm.mass * (cx * cx + cz * cz)
    dxa = -cx * k["w"] + cz * k["u"]
    tau_arm = i_axis * thdd - arm.mass * (dxa @ grav)
    # Forearm shares carried by the platform (phi) and by the elbow (psi), (..., 3, 3).
    p_dd = k["p_ddot"][..., None, :]
    if forearm_model == "rigid":
        ell = geo.forearm
        lam = fa.com_from_elbow / ell
        force = fa.mass * ((1.0 - lam) * k["e_ddot"] + lam * p_dd - grav)
        s, s_dd = k["s"], k["s_ddot"]
        perp = s_dd - s * (_dot(s, s_dd) / (ell * ell))[..., None]
        rot = (fa.inertia_transverse / (ell * ell)) * perp
        phi = lam * force + rot
        psi = (1.0 - lam) * force - rot
    else:
        f = fa.lumped_elbow_fraction
        psi = f * fa.mass * (k["e_ddot"] - grav)
        phi = np.broadcast_to((1.0 - f) * fa.mass * (p_dd - grav), psi.shape)
    jac = k["jac"]  # (..., xyz, leg)
    f_p = m_p * (k["p_ddot"] - grav)
    tau_plat = (f_p[..., None, :] @ jac)[..., 0, :]
    tau_fore = _dot(k["e1"], psi) + (phi.sum(axis=-2)[..., None, :] @ jac)[..., 0, :]
    tau = tau_arm + tau_fore + tau_plat
    valid = valid & np.isfinite(tau).all(axis=-1)
    nan = ~valid[..., None]
    return {
        "tau": np.where(nan, np.nan, tau),
        "tau_arm": np.where(nan, np.nan, tau_arm),
        "tau_fore": np.where(nan, np.nan, tau_fore),
        "tau_plat": np.where(nan, np.nan, tau_plat),
        "p": k["p"],
        "valid": valid,
    }


def inverse_dynamics(
    robot: DeltaRobot,
    theta: np.ndarray | Sequence[float],
    theta_dot: np.ndarray | Sequence[float],
    theta_ddot: np.ndarray | Sequence[float],
    *,
    forearm_model: ForearmModel = "rigid",
    branch: PlatformBranch = "below",
) -> DeltaInverseDynamics:
    """Crank torques that produce a given motion (rigid, frictionless closed chain).

    Parameters
    ----------
    robot : DeltaRobot
    theta : array-like, shape (..., 3), rad
    theta_dot : array-like, shape (..., 3), rad/s
    theta_ddot : array-like, shape (..., 3), rad/s^2
    forearm_model : {"rigid", "lumped"}
        The rod pairs as rigid rods (exact) or as point masses at the elbow and on the
        platform (module docstring).
    branch : {"below", "above"}
        Forward-kinematics branch.

    Returns
    -------
    DeltaInverseDynamics
        ``tau = tau_arms + tau_forearms + tau_platform``, N m; NaN where there is no
        assembly.
    """
    th, thd, thdd = _prepare(theta, theta_dot, theta_ddot)
    _check_model(forearm_model)
    _check_branch(branch, ("below", "above"), "branch")
    batch = th.shape[:-1]
    c = _kernel.constants(robot)
    rigid, below = forearm_model == "rigid", branch == "below"
    raw = run_chunked(
        lambda a, ad, add: _kernel.dynamics_chunk(c, a, ad, add, rigid, below),
        *(to_leg_first(x) for x in (th, thd, thdd)),
    )
    out = {k: from_leg_first(raw[k], batch) for k in ("tau", "tau_arm", "tau_fore", "tau_plat")}
    out["p"] = from_leg_first(raw["p"], batch)
    valid = np.isfinite(out["tau"]).all(axis=-1) & np.isfinite(out["p"]).all(axis=-1)
    for key in ("tau", "tau_arm", "tau_fore", "tau_plat", "p"):
        out[key] = np.where(valid[..., None], out[key], np.nan)
    return DeltaInverseDynamics(
        tau=out["tau"],
        tau_arms=out["tau_arm"],
        tau_forearms=out["tau_fore"],
        tau_platform=out["tau_plat"],
        position=out["p"],
        valid=valid,
    )


# ------------------------------------------------------------------------------ energy


@dataclass(frozen=True)
class DeltaBodyStates(BodyStates):
    """World-frame state of every rigid body (or point mass) of the model.

    The fields of :class:`~parapath.robots.bodies.BodyStates`, with the bodies
    ``platform`` (leading shape (...)) and, one per leg (..., 3), ``upper_arm``,
    ``forearm`` (rigid model) or ``elbow_mass`` and ``wrist_mass`` (lumped model).
    """


def body_states(
    robot: DeltaRobot,
    theta: np.ndarray | Sequence[float],
    theta_dot: np.ndarray | Sequence[float],
    *,
    forearm_model: ForearmModel = "rigid",
    branch: PlatformBranch = "below",
) -> DeltaBodyStates:
    """Positions, velocities and world inertias of the bodies, from the kinematics alone.

    Upper arm k: rotation ``theta_dot_k t_k`` about the shoulder, frame (u_k, t_k, w_k).
    Rigid forearm k: centre of mass ``E_k + lambda s_k``, angular velocity
    ``s_k x s_dot_k / l^2`` (the rods do not spin about their axes), inertia
    ``I_f (1 - d d^T) + I_a d d^T``, d = s_k / l. Platform: translation, velocity p_dot.

    Parameters
    ----------
    robot : DeltaRobot
    theta : array-like, shape (..., 3), rad
    theta_dot : array-like, shape (..., 3), rad/s
    forearm_model : {"rigid", "lumped"}
    branch : {"below", "above"}
    """
    th, thd, _ = _prepare(theta, theta_dot, None)
    _check_model(forearm_model)
    _check_branch(branch, ("below", "above"), "branch")
    geo, ms = robot.geometry, robot.masses
    with np.errstate(invalid="ignore", divide="ignore"):
        k = _motion_core(geo, th, thd, np.zeros_like(th), branch)
    tan = np.broadcast_to(geo.tangential, k["u"].shape)
    rot_arm = np.stack([k["u"], tan, k["w"]], axis=-1)  # columns: body axes in world
    arm = ms.upper_arm
    arm_c = (rot_arm @ arm.com)[..., :]
    omega_arm = thd[..., None] * tan
    mass = {"upper_arm": arm.mass}
    pos = {"upper_arm": geo.shoulders + arm_c}
    vel = {"upper_arm": np.cross(omega_arm, arm_c)}
    angv = {"upper_arm": omega_arm}
    inert = {"upper_arm": rot_arm @ arm.inertia @ np.swapaxes(rot_arm, -1, -2)}
    fa = ms.forearm
    ell = geo.forearm
    s, s_dot = k["s"], k["s_dot"]
    zero3 = np.zeros((*th.shape, 3))
    if forearm_model == "rigid":
        lam = fa.com_from_elbow / ell
        d = s / ell
        dd = d[..., :, None] * d[..., None, :]
        mass["forearm"] = fa.mass
        pos["forearm"] = k["E"] + lam * s
        vel["forearm"] = k["e_dot"] + lam * s_dot
        angv["forearm"] = np.cross(s, s_dot) / (ell * ell)
        inert["forearm"] = fa.inertia_transverse * (np.eye(3) - dd) + fa.inertia_axial * dd
    else:
        f = fa.lumped_elbow_fraction
        zero33 = np.zeros((*th.shape, 3, 3))
        mass["elbow_mass"] = f * fa.mass
        pos["elbow_mass"] = k["E"]
        vel["elbow_mass"] = k["e_dot"]
        angv["elbow_mass"] = zero3
        inert["elbow_mass"] = zero33
        mass["wrist_mass"] = (1.0 - f) * fa.mass
        pos["wrist_mass"] = k["E"] + s
        vel["wrist_mass"] = np.broadcast_to(k["p_dot"][..., None, :], zero3.shape)
        angv["wrist_mass"] = zero3
        inert["wrist_mass"] = zero33
    mp = ms.moving_platform
    mass["platform"] = mp.mass
    pos["platform"] = k["p"] + mp.com
    vel["platform"] = k["p_dot"]
    angv["platform"] = np.zeros_like(k["p"])
    inert["platform"] = np.broadcast_to(mp.inertia, (*k["p"].shape, 3))
    return DeltaBodyStates(mass, pos, vel, angv, inert)


def mechanical_energy(
    robot: DeltaRobot,
    theta: np.ndarray | Sequence[float],
    theta_dot: np.ndarray | Sequence[float],
    *,
    forearm_model: ForearmModel = "rigid",
    branch: PlatformBranch = "below",
) -> Energies:
    """Kinetic and potential energy from the body states (independent of the torques).

    ``K = sum_i (m_i |v_i|^2 + omega_i . I_i omega_i) / 2`` and ``V = -sum_i m_i g . x_i``
    over the platform (with payload) and, per leg, the upper arm and the forearm (rigid
    rod, or its two point masses).

    Returns
    -------
    Energies
        ``kinetic``, ``potential``, ``total``, shape (...), J.
    """
    st = body_states(robot, theta, theta_dot, forearm_model=forearm_model, branch=branch)
    return energies_from_states(st, robot.gravity)
