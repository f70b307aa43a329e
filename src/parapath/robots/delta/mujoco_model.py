"""Independent check of the Delta robot's inverse dynamics with MuJoCo.

The same :class:`~parapath.robots.delta.model.DeltaRobot` is written as an MJCF model whose
bodies are the physical ones (``docs/delta.md``, section 6):

* per leg an upper arm ``arm{k}`` on a hinge about t_k (the actuated joint);
* per leg TWO rods ``rod{k}a``, ``rod{k}b``, each hung from the arm's elbow cross-bar by a
  ball joint at ``E_k -+ (h/2) t_k`` and carrying half of the rod pair's mass and inertia;
* the platform on a free joint, with six wrist sites ``W_k -+ (h/2) t_k``;
* six ``connect`` equality constraints, rod tip <-> wrist site, closing the loops.

So the MuJoCo model knows nothing of the closed forms' equivalent rod, of the lumped model
or of the virtual-power formula. For a state (theta, theta_dot, theta_ddot) the tree
coordinates come from the closed-form kinematics; MuJoCo's recursive Newton-Euler
(``mj_rne``) gives the generalised forces of the open tree, which are resolved onto the
three motors and the closure forces by least squares, ``qfrc = B^T tau + J_eq^T lambda``
(the approach of :mod:`robots.capaman.mujoco_model` for CaPaMan). MuJoCo's own forward kinematics
and ``efc_pos``/``J_eq qvel``/constraint accelerations check the state mapping.

This is a verification tool, not a hot path: states are processed one at a time.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from parapath.core.errors import ParapathInputError
from parapath.robots._mjcf import inertial, num, vec

from .dynamics import inverse_dynamics
from .kinematics import check_theta, inverse_kinematics, joint_motion, motion_kinematics
from .model import DeltaRobot
from .paths import adept_cycle, segment_durations, via_point_motion

__all__ = [
    "CYCLE_TIME",
    "DeltaCrankTorques",
    "DeltaMujocoModel",
    "DeltaVerificationReport",
    "build_delta_mjcf",
    "cycle_states",
    "mujoco_crank_torques",
    "random_states",
    "verify_delta_against_mujoco",
]

#: Duration of the Adept cycle (there and back) used by the checks, s: 0.5 s is 120 cycles
#: per minute, a typical industrial rate for a 1 kg payload.
CYCLE_TIME = 0.5
_ROD_SIDES = (("a", -1.0), ("b", 1.0))


def build_delta_mjcf(robot: DeltaRobot) -> str:
    """MJCF model of the Delta robot's closed chain generated from the robot data.

    Returns
    -------
    str
        MJCF XML. Bodies (k = 0, 1, 2): ``arm{k}`` (hinge ``arm{k}`` about t_k through
        A_k, frame (r_k, t_k, z) at theta = 0; its angle is theta_k), its children
        ``rod{k}a`` and ``rod{k}b`` (ball joints at the elbow cross-bar ends, rod along the
        body z axis, tip site at z = l), and ``platform`` (free joint, world axes, sites
        ``wrist{k}a``, ``wrist{k}b``). Equality constraints ``rod{k}a``/``rod{k}b``
        (``connect``, rod tip <-> wrist site). Motors ``motor{k}`` (gear 1, N m) on the arm
        hinges. No contacts, damping, armature, springs or joint limits. Zero masses and
        singular inertias are floored at 1e-9 kg and 1e-12 kg m^2.
    """
    geo, ms = robot.geometry, robot.masses
    rad, tan = geo.radial, geo.tangential
    big_l, ell, half = geo.upper_arm, geo.forearm, 0.5 * geo.rod_spacing
    arm = ms.upper_arm
    fa = ms.forearm
    rod_inertia = 0.5 * np.diag([fa.inertia_transverse, fa.inertia_transverse, fa.inertia_axial])
    plat = ms.moving_platform
    lines = [
        '<mujoco model="delta">',
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        f'  <option gravity="{vec(robot.gravity)}" jacobian="dense" integrator="Euler">',
        '    <flag contact="disable"/>',
        "  </option>",
        "  <default>",
        '    <geom contype="0" conaffinity="0" group="1"/>',
        "  </default>",
        "  <worldbody>",
    ]
    for k in range(3):
        lines += [
            f'    <body name="arm{k}" pos="{vec(geo.shoulders[k])}" '
            f'xyaxes="{vec(rad[k])} {vec(tan[k])}">',
            f'      <joint name="arm{k}" type="hinge" axis="0 1 0"/>',
            f"      {inertial(arm.com, arm.mass, arm.inertia)}",
            f'      <geom type="capsule" size="0.02" fromto="0 0 0 {num(big_l)} 0 0"/>',
        ]
        for side, sign in _ROD_SIDES:
            lines += [
                f'      <body name="rod{k}{side}" pos="{num(big_l)} {num(sign * half)} 0">',
                f'        <joint name="rod{k}{side}" type="ball"/>',
                f"        {inertial([0.0, 0.0, fa.com_from_elbow], 0.5 * fa.mass, rod_inertia)}",
                f'        <geom type="capsule" size="0.008" fromto="0 0 0 0 0 {num(ell)}"/>',
                f'        <site name="rod{k}{side}_tip" pos="0 0 {num(ell)}"/>',
                "      </body>",
            ]
        lines.append("    </body>")
    lines += [
        '    <body name="platform">',
        '      <freejoint name="platform"/>',
        f"      {inertial(plat.com, plat.mass, plat.inertia)}",
        '      <geom type="cylinder" size="0.09 0.004"/>',
    ]
    for k in range(3):
        for side, sign in _ROD_SIDES:
            pos = geo.platform_radius * rad[k] + sign * half * tan[k]
            lines.append(f'      <site name="wrist{k}{side}" pos="{vec(pos)}"/>')
    lines += ["    </body>", "  </worldbody>", "  <equality>"]
    for k in range(3):
        for side, _ in _ROD_SIDES:
            lines.append(
                f'    <connect name="rod{k}{side}" site1="rod{k}{side}_tip" '
                f'site2="wrist{k}{side}"/>'
            )
    lines += ["  </equality>", "  <actuator>"]
    lines += [f'    <motor name="motor{k}" joint="arm{k}" gear="1"/>' for k in range(3)]
    lines += ["  </actuator>", "</mujoco>", ""]
    return "\n".join(lines)


def _rod_frame(d: np.ndarray, t: np.ndarray) -> np.ndarray:
    """A rotation (columns x, y, z) with z = d and x in the plane of d and t."""
    x = t - np.dot(t, d) * d
    x = x / np.linalg.norm(x)
    return np.stack([x, np.cross(d, x), d], axis=-1)


@dataclass(frozen=True)
class DeltaCrankTorques:
    """MuJoCo's crank torques for a batch of states, with the quality of the resolution.

    Attributes
    ----------
    tau : ndarray, shape (n, 3), N m
        NaN where the state does not assemble.
    lsq_residual : ndarray, shape (n,)
        ``|qfrc - B^T tau - J_eq^T lambda|`` (mixed units N m, N).
    constraint_violation : ndarray, shape (n,), m
        Largest |efc_pos| of the closures.
    velocity_violation : ndarray, shape (n,), m/s
        Largest |J_eq qvel|.
    acceleration_violation : ndarray, shape (n,), m/s^2
        Largest mismatch of the connected points' accelerations from qacc.
    valid : ndarray of bool, shape (n,)
    """

    tau: np.ndarray
    lsq_residual: np.ndarray
    constraint_violation: np.ndarray
    velocity_violation: np.ndarray
    acceleration_violation: np.ndarray
    valid: np.ndarray


class DeltaMujocoModel:
    """A compiled MJCF model of a Delta robot and the map from joint states to MuJoCo's.

    Attributes
    ----------
    robot : DeltaRobot
    xml : str
    model : mujoco.MjModel
    data : mujoco.MjData
    arm_dofs : ndarray of int, shape (3,)
        Dof indices of the three arm hinges (the rows of the selection matrix B).
    """

    def __init__(self, robot: DeltaRobot) -> None:
        self.robot = robot
        self.xml = build_delta_mjcf(robot)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        m = self.model

        def jnt(name: str) -> int:
            return int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name))

        self._arms = np.array([jnt(f"arm{k}") for k in range(3)])
        self._rods = {(k, side): jnt(f"rod{k}{side}") for k in range(3) for side, _ in _ROD_SIDES}
        self._free = jnt("platform")
        self.arm_dofs = m.jnt_dofadr[self._arms].copy()
        self._site_pairs = [(int(m.eq_obj1id[e]), int(m.eq_obj2id[e])) for e in range(m.neq)]

    def tree_state(
        self,
        theta: np.ndarray | Sequence[float],
        theta_dot: np.ndarray | Sequence[float],
        theta_ddot: np.ndarray | Sequence[float],
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Tree coordinates (qpos, qvel, qacc) of one joint state, or None if no assembly.

        Arm hinges get theta; each rod's ball joint the rotation R_arm^T R_rod (rod z axis
        along s_k / l), its velocity ``R_rod^T (omega_rod - omega_arm)`` and acceleration
        ``R_rod^T (omega_dot_rod - omega_dot_arm + omega_rod x omega_arm)`` with
        ``omega_rod = s x s_dot / l^2``; the free joint (p, identity), (p_dot, 0), (p_ddot, 0).
        """
        th = check_theta(theta)
        thd = check_theta(theta_dot, "theta_dot")
        thdd = check_theta(theta_ddot, "theta_ddot")
        if th.shape != (3,) or thd.shape != (3,) or thdd.shape != (3,):
            raise ParapathInputError("tree_state takes one state: three arrays of shape (3,)")
        geo = self.robot.geometry
        kin = motion_kinematics(geo, th, thd, thdd)
        if not bool(kin.pose.valid):
            return None
        m = self.model
        qpos, qvel, qacc = np.zeros(m.nq), np.zeros(m.nv), np.zeros(m.nv)
        qpos[m.jnt_qposadr[self._arms]] = th
        qvel[m.jnt_dofadr[self._arms]] = thd
        qacc[m.jnt_dofadr[self._arms]] = thdd
        ell = geo.forearm
        tan, rad = geo.tangential, geo.radial
        ez = np.array([0.0, 0.0, 1.0])
        for k in range(3):
            c, s = np.cos(th[k]), np.sin(th[k])
            u = c * rad[k] - s * ez
            w = s * rad[k] + c * ez
            r_arm = np.stack([u, tan[k], w], axis=-1)
            sk = kin.pose.forearms[k]
            sd = kin.forearm_rate[k]
            sdd = kin.forearm_acceleration[k]
            r_rod = _rod_frame(sk / ell, tan[k])
            om_rod = np.cross(sk, sd) / ell**2
            omd_rod = np.cross(sk, sdd) / ell**2
            om_arm, omd_arm = thd[k] * tan[k], thdd[k] * tan[k]
            quat = np.empty(4)
            mujoco.mju_mat2Quat(quat, np.ascontiguousarray(r_arm.T @ r_rod).ravel())
            for side, _ in _ROD_SIDES:
                j = self._rods[(k, side)]
                qa, da = m.jnt_qposadr[j], m.jnt_dofadr[j]
                qpos[qa : qa + 4] = quat
                qvel[da : da + 3] = r_rod.T @ (om_rod - om_arm)
                qacc[da : da + 3] = r_rod.T @ (omd_rod - omd_arm + np.cross(om_rod, om_arm))
        qa, da = m.jnt_qposadr[self._free], m.jnt_dofadr[self._free]
        qpos[qa : qa + 3] = kin.pose.position
        qpos[qa + 3 : qa + 7] = (1.0, 0.0, 0.0, 0.0)
        qvel[da : da + 3] = kin.velocity
        qacc[da : da + 3] = kin.acceleration
        return qpos, qvel, qacc

    def set_state(self, theta, theta_dot, theta_ddot=None) -> np.ndarray | None:
        """Write one state into ``data``, run ``mj_forward``; return qacc (None: no assembly)."""
        if theta_ddot is None:
            theta_ddot = np.zeros(3)
        state = self.tree_state(theta, theta_dot, theta_ddot)
        if state is None:
            return None
        d = self.data
        d.qpos[:], d.qvel[:] = state[0], state[1]
        d.ctrl[:] = 0.0
        mujoco.mj_forward(self.model, d)
        return state[2]

    def equality_jacobian(self) -> np.ndarray:
        """Closure-constraint Jacobian after ``mj_forward``, shape (18, nv)."""
        m, d = self.model, self.data
        jac = np.asarray(d.efc_J[: d.nefc * m.nv]).reshape(d.nefc, m.nv)
        rows = np.flatnonzero(d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
        return jac[rows]

    def _violations(self, qacc: np.ndarray) -> tuple[float, float, float]:
        m, d = self.model, self.data
        rows = np.flatnonzero(d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
        pos = float(np.max(np.abs(d.efc_pos[rows]), initial=0.0))
        vel = float(np.max(np.abs(self.equality_jacobian() @ d.qvel), initial=0.0))
        d.qacc[:] = qacc
        mujoco.mj_rnePostConstraint(m, d)
        acc = np.empty(6)
        worst = 0.0
        for s1, s2 in self._site_pairs:
            mujoco.mj_objectAcceleration(m, d, mujoco.mjtObj.mjOBJ_SITE, s1, acc, 0)
            a1 = acc[3:].copy()
            mujoco.mj_objectAcceleration(m, d, mujoco.mjtObj.mjOBJ_SITE, s2, acc, 0)
            worst = max(worst, float(np.max(np.abs(a1 - acc[3:]))))
        return pos, vel, worst

    def crank_torques(self, theta, theta_dot, theta_ddot) -> DeltaCrankTorques:
        """MuJoCo's crank torques of a batch of states, shape (n, 3) or (3,) each.

        Per state: ``mj_forward`` at (qpos, qvel); ``mj_rne`` with the tree acceleration
        gives ``qfrc = M qacc + c`` (gravity included); ``[B^T, J_eq^T] [tau; lambda] =
        qfrc`` is solved by least squares (minimum norm in lambda).
        """
        th, thd, thdd = (
            np.atleast_2d(x)
            for x in np.broadcast_arrays(
                check_theta(theta),
                check_theta(theta_dot, "theta_dot"),
                check_theta(theta_ddot, "theta_ddot"),
            )
        )
        if th.ndim != 2:
            raise ParapathInputError(f"states must have shape (n, 3), got {th.shape}")
        n = th.shape[0]
        m, d = self.model, self.data
        tau = np.full((n, 3), np.nan)
        res, pv, vv, av = (np.full(n, np.nan) for _ in range(4))
        valid = np.zeros(n, dtype=bool)
        sel = np.zeros((m.nv, 3))
        sel[self.arm_dofs, np.arange(3)] = 1.0
        qfrc = np.zeros(m.nv)
        for i in range(n):
            qacc = self.set_state(th[i], thd[i], thdd[i])
            if qacc is None:
                continue
            jac = self.equality_jacobian()
            d.qacc[:] = qacc
            mujoco.mj_rne(m, d, 1, qfrc)
            mat = np.hstack([sel, jac.T])
            sol, *_ = np.linalg.lstsq(mat, qfrc, rcond=None)
            tau[i] = sol[:3]
            res[i] = float(np.linalg.norm(mat @ sol - qfrc))
            pv[i], vv[i], av[i] = self._violations(qacc)
            valid[i] = True
        return DeltaCrankTorques(tau, res, pv, vv, av, valid)


def mujoco_crank_torques(robot: DeltaRobot, theta, theta_dot, theta_ddot) -> DeltaCrankTorques:
    """Crank torques of a batch of states computed by MuJoCo from an MJCF of ``robot``."""
    return DeltaMujocoModel(robot).crank_torques(theta, theta_dot, theta_ddot)


def cycle_states(
    robot: DeltaRobot, n: int = 41, cycle_time: float = CYCLE_TIME
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint states of the Adept cycle (there and back) at ``n`` instants.

    The cycle of :func:`~parapath.robots.delta.paths.adept_cycle` about its default centre,
    segment times in proportion to sqrt(length) (:func:`segment_durations`), quintic time
    law per segment, mapped to the joints by :func:`joint_motion`.

    Raises
    ------
    ParapathInputError
        If the cycle is not reachable within the joint limits of ``robot``.
    """
    via = adept_cycle()
    dur = segment_durations(via, cycle_time)
    t = np.linspace(0.0, cycle_time, n)
    jm = joint_motion(robot.geometry, *via_point_motion(via, dur, t))
    if not np.all(jm.within_limits):
        ik = inverse_kinematics(robot.geometry, via)
        raise ParapathInputError(
            "the Adept cycle about its default centre is not reachable within the joint "
            f"limits of this robot (via-point angles {np.degrees(ik.theta).round(1).tolist()} "
            "deg); change the geometry or the limits"
        )
    return jm.theta, jm.theta_dot, jm.theta_ddot


@dataclass(frozen=True)
class DeltaVerificationReport:
    """Agreement of the closed-form (rigid-forearm) and MuJoCo crank torques.

    Relative errors are ``max |tau - tau_mujoco| / max |tau|`` over each set of states.

    Attributes
    ----------
    cycle_error, random_error, static_error : float
        On the Adept cycle, on seeded random states and on the random angles at rest.
    cycle_peak_torque : float, N m
    n_random : int
    max_constraint_violation : float, m
    max_velocity_violation : float, m/s
    max_acceleration_violation : float, m/s^2
    max_lsq_residual : float
    """

    cycle_error: float
    random_error: float
    static_error: float
    cycle_peak_torque: float
    n_random: int
    max_constraint_violation: float
    max_velocity_violation: float
    max_acceleration_violation: float
    max_lsq_residual: float

    @property
    def worst_error(self) -> float:
        """Largest of the three relative errors."""
        return max(self.cycle_error, self.random_error, self.static_error)


def random_states(
    robot: DeltaRobot, seed: int, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Seeded random joint states inside the workspace.

    Platform positions uniform in a box about the cycle centre (x, y in +-0.4 m,
    z in [-1.3, -0.9] m) mapped by inverse kinematics; rates N(0, 2) rad/s, accelerations
    N(0, 40) rad/s^2 (``numpy.random.default_rng(seed)``). Only reachable points are kept.
    """
    rng = np.random.default_rng(seed)
    p = np.column_stack(
        [rng.uniform(-0.4, 0.4, n), rng.uniform(-0.4, 0.4, n), rng.uniform(-1.3, -0.9, n)]
    )
    th = inverse_kinematics(robot.geometry, p).theta
    thd = rng.normal(0.0, 2.0, (n, 3))
    thdd = rng.normal(0.0, 40.0, (n, 3))
    ok = np.isfinite(th).all(axis=-1)
    return th[ok], thd[ok], thdd[ok]


def verify_delta_against_mujoco(
    robot: DeltaRobot,
    *,
    mujoco_robot: DeltaRobot | None = None,
    n_cycle: int = 41,
    n_random: int = 24,
    seed: int = 0,
) -> DeltaVerificationReport:
    """Compare :func:`~parapath.robots.delta.dynamics.inverse_dynamics` (rigid) with MuJoCo.

    Parameters
    ----------
    robot : DeltaRobot
        The robot the closed forms compute with.
    mujoco_robot : DeltaRobot, optional
        The robot the MJCF is generated from (default ``robot``); a different one shows
        that the comparison detects a model error.
    n_cycle : int
        Instants on the Adept cycle (:func:`cycle_states`).
    n_random : int
        Random states drawn (:func:`random_states`).
    seed : int
    """
    if n_cycle < 2 or n_random < 1:
        raise ParapathInputError(
            f"n_cycle = {n_cycle} and n_random = {n_random}: need n_cycle >= 2, n_random >= 1"
        )
    mj = DeltaMujocoModel(robot if mujoco_robot is None else mujoco_robot)
    cyc = cycle_states(robot, n_cycle)
    rand = random_states(robot, seed, n_random)
    if rand[0].shape[0] == 0:
        raise ParapathInputError(f"no random state of seed {seed} is reachable; try another")
    zeros = np.zeros_like(rand[0])
    sets = {"cycle": cyc, "random": rand, "static": (rand[0], zeros, zeros)}
    errors: dict[str, float] = {}
    results = []
    peak = float("nan")
    for name, (th, thd, thdd) in sets.items():
        ref = inverse_dynamics(robot, th, thd, thdd).tau
        got = mj.crank_torques(th, thd, thdd)
        results.append(got)
        errors[name] = float(np.max(np.abs(ref - got.tau)) / np.max(np.abs(ref)))
        if name == "cycle":
            peak = float(np.max(np.abs(ref)))

    def worst(field: str) -> float:
        return float(max(np.max(getattr(r, field)) for r in results))

    return DeltaVerificationReport(
        cycle_error=errors["cycle"],
        random_error=errors["random"],
        static_error=errors["static"],
        cycle_peak_torque=peak,
        n_random=int(rand[0].shape[0]),
        max_constraint_violation=worst("constraint_violation"),
        max_velocity_violation=worst("velocity_violation"),
        max_acceleration_violation=worst("acceleration_violation"),
        max_lsq_residual=worst("lsq_residual"),
    )
