"""CaPaMan in MuJoCo: the MJCF model compiled, parapath states mapped onto its spanning tree,
and the crank torques of a state from MuJoCo's recursive Newton-Euler algorithm.

:class:`MujocoModel` places every tree coordinate from parapath's closed-form kinematics
(:meth:`~MujocoModel.tree_state`), and resolves the tree's generalised forces onto the three
crank motors and the closure forces by least squares, ``qfrc = B^T tau + J_eq^T lambda``
(:meth:`~MujocoModel.crank_torques`). The checks that use it: :mod:`.mujoco_model`;
the model itself: :mod:`.mjcf_builder`; the method: ``docs/verification.md``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from ...core.errors import ParapathInputError
from .kinematics import check_alpha, motion_kinematics
from .mjcf_builder import build_mjcf
from .model import Robot

__all__ = ["CrankTorques", "MujocoModel", "mujoco_crank_torques"]


@dataclass(frozen=True)
class CrankTorques:
    """MuJoCo's crank torques for a batch of states, with the quality of the resolution.

    Attributes
    ----------
    tau : ndarray, shape (n, 3), N m
        Crank torques, positive about r_k (NaN where the state does not assemble).
    lsq_residual : ndarray, shape (n,)
        ``|qfrc - B^T tau - J_eq^T lambda|`` (mixed units: N m for rotational dofs, N for
        the slides). Zero to rounding whenever [B^T, J_eq^T] has full row rank.
    constraint_violation : ndarray, shape (n,), m
        Largest |efc_pos| of the equality constraints (distance of connected points).
    velocity_violation : ndarray, shape (n,), m/s
        Largest |J_eq qvel|.
    acceleration_violation : ndarray, shape (n,), m/s^2
        Largest difference of the connected points' accelerations computed by MuJoCo from
        qacc (``mj_rnePostConstraint``); zero means qacc is a motion the closures allow.
    valid : ndarray of bool, shape (n,)
        False where parapath's kinematics has no assembly (other fields NaN there).
    """

    tau: np.ndarray
    lsq_residual: np.ndarray
    constraint_violation: np.ndarray
    velocity_violation: np.ndarray
    acceleration_violation: np.ndarray
    valid: np.ndarray


def _quat_from_matrix(rot: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix, shape (4,)."""
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot, dtype=float).ravel())
    return quat


class MujocoModel:
    """A compiled MJCF model of a robot and the map from parapath states to MuJoCo's.

    Parameters
    ----------
    robot : Robot
    timestep : float, s
        Time step of the model (forward simulation only).

    Attributes
    ----------
    robot : Robot
    xml : str
        The generated MJCF (:func:`build_mjcf`).
    model : mujoco.MjModel
    data : mujoco.MjData
    crank_dofs : ndarray of int, shape (3,)
        Dof indices of the three crank hinges (the rows of the selection matrix B).
    """

    def __init__(self, robot: Robot, *, timestep: float = 1e-4) -> None:
        self.robot = robot
        self.xml = build_mjcf(robot, timestep=timestep)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        m = self.model

        def jnt(name: str) -> int:
            return int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name))

        self._hinges = {
            kind: np.array([jnt(f"{kind}{k}") for k in range(3)])
            for kind in ("crank", "coupler", "follower", "bar")
        }
        self._ball = jnt("platform")
        self.crank_dofs = m.jnt_dofadr[self._hinges["crank"]].copy()
        self._site_pairs = []
        for e in range(m.neq):
            if m.eq_type[e] != mujoco.mjtEq.mjEQ_CONNECT or m.eq_objtype[e] != (
                mujoco.mjtObj.mjOBJ_SITE
            ):
                raise RuntimeError("unexpected equality constraint in the generated model")
            self._site_pairs.append((int(m.eq_obj1id[e]), int(m.eq_obj2id[e])))

    # -- state ------------------------------------------------------------------------

    def tree_state(
        self,
        alpha: np.ndarray | Sequence[float],
        alpha_dot: np.ndarray | Sequence[float],
        alpha_ddot: np.ndarray | Sequence[float],
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Tree coordinates of one parapath state.

        Parameters
        ----------
        alpha, alpha_dot, alpha_ddot : array-like, shape (3,)
            Crank angles (rad), rates (rad/s) and accelerations (rad/s^2).

        Returns
        -------
        (qpos, qvel, qacc) : ndarrays of shape (nq,), (nv,), (nv,), or None
            None if the angles admit no assembly. Crank and follower hinges get alpha,
            couplers -alpha, slides the strokes s, the ball joint the platform rotation
            (quaternion) and its angular velocity and acceleration in the platform frame.
        """
        alpha = check_alpha(alpha)
        alpha_dot = check_alpha(alpha_dot, "alpha_dot")
        alpha_ddot = check_alpha(alpha_ddot, "alpha_ddot")
        if alpha.shape != (3,) or alpha_dot.shape != (3,) or alpha_ddot.shape != (3,):
            raise ParapathInputError(
                "tree_state takes one state: alpha, alpha_dot and alpha_ddot of shape (3,)"
            )
        kin = motion_kinematics(self.robot.geometry, alpha, alpha_dot, alpha_ddot)
        if not bool(kin.pose.valid):
            return None
        m = self.model
        qpos = np.zeros(m.nq)
        qvel = np.zeros(m.nv)
        qacc = np.zeros(m.nv)
        values = {
            "crank": (alpha, alpha_dot, alpha_ddot),
            "follower": (alpha, alpha_dot, alpha_ddot),
            "coupler": (-alpha, -alpha_dot, -alpha_ddot),
            "bar": (kin.pose.stroke, kin.stroke_dot, kin.stroke_ddot),
        }
        for kind, (q, qd, qdd) in values.items():
            ids = self._hinges[kind]
            qpos[m.jnt_qposadr[ids]] = q
            qvel[m.jnt_dofadr[ids]] = qd
            qacc[m.jnt_dofadr[ids]] = qdd
        # Ball joint: the bar does not rotate and the platform body frame equals the world
        # axes at the identity quaternion, so the quaternion is the platform rotation; the
        # ball dofs are the angular velocity in the child (platform) frame, R^T omega, and
        # their derivative R^T omega_dot (R^T omega_dot + dR^T/dt omega, the second is 0).
        rot = kin.pose.rotation
        qa = m.jnt_qposadr[self._ball]
        da = m.jnt_dofadr[self._ball]
        qpos[qa : qa + 4] = _quat_from_matrix(rot)
        qvel[da : da + 3] = rot.T @ kin.angular_velocity
        qacc[da : da + 3] = rot.T @ kin.angular_acceleration
        return qpos, qvel, qacc

    def set_state(
        self,
        alpha: np.ndarray | Sequence[float],
        alpha_dot: np.ndarray | Sequence[float],
        alpha_ddot: np.ndarray | Sequence[float] | None = None,
    ) -> np.ndarray | None:
        """Write one state into ``data`` and run ``mj_forward``.

        Parameters
        ----------
        alpha, alpha_dot : array-like, shape (3,), rad and rad/s
        alpha_ddot : array-like, shape (3,), rad/s^2, optional (default zero)

        Returns
        -------
        ndarray, shape (nv,), or None
            The tree acceleration qacc implied by parapath's kinematics (``data.qacc`` is
            overwritten by ``mj_forward``'s own solution); None if there is no assembly.
        """
        if alpha_ddot is None:
            alpha_ddot = np.zeros(3)
        state = self.tree_state(alpha, alpha_dot, alpha_ddot)
        if state is None:
            return None
        qpos, qvel, qacc = state
        d = self.data
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        d.ctrl[:] = 0.0
        mujoco.mj_forward(self.model, d)
        return qacc

    # -- constraints ------------------------------------------------------------------

    def equality_rows(self) -> np.ndarray:
        """Indices of the equality-constraint rows among ``data.efc_*``, shape (n_eq,)."""
        d = self.data
        types = d.efc_type[: d.nefc]
        return np.flatnonzero(types == mujoco.mjtConstraint.mjCNSTR_EQUALITY)

    def equality_jacobian(self) -> np.ndarray:
        """Jacobian of the closure constraints after ``mj_forward``, shape (n_eq, nv), m/rad."""
        m, d = self.model, self.data
        if mujoco.mj_isSparse(m):
            raise RuntimeError("the generated model must use a dense constraint Jacobian")
        jac = np.asarray(d.efc_J[: d.nefc * m.nv]).reshape(d.nefc, m.nv)
        return jac[self.equality_rows()]

    def constraint_violation(self) -> float:
        """Largest |efc_pos| of the closure constraints (m) after ``mj_forward``."""
        rows = self.equality_rows()
        return float(np.max(np.abs(self.data.efc_pos[rows]), initial=0.0))

    def acceleration_violation(self, qacc: np.ndarray) -> float:
        """Largest mismatch of connected points' accelerations for a given qacc (m/s^2).

        Requires ``mj_forward`` at the current qpos, qvel; ``data.qacc`` is overwritten.
        """
        m, d = self.model, self.data
        d.qacc[:] = qacc
        mujoco.mj_rnePostConstraint(m, d)
        worst = 0.0
        acc = np.empty(6)
        for s1, s2 in self._site_pairs:
            mujoco.mj_objectAcceleration(m, d, mujoco.mjtObj.mjOBJ_SITE, s1, acc, 0)
            a1 = acc[3:].copy()
            mujoco.mj_objectAcceleration(m, d, mujoco.mjtObj.mjOBJ_SITE, s2, acc, 0)
            worst = max(worst, float(np.max(np.abs(a1 - acc[3:]))))
        return worst

    # -- inverse dynamics -------------------------------------------------------------

    def crank_torques(
        self,
        alpha: np.ndarray | Sequence[float],
        alpha_dot: np.ndarray | Sequence[float],
        alpha_ddot: np.ndarray | Sequence[float],
    ) -> CrankTorques:
        """MuJoCo's crank torques of a batch of states (a Python loop over the batch).

        For each state: ``mj_forward`` at (qpos, qvel); then ``mj_rne`` with the tree
        acceleration gives qfrc = M(q) qacc + c(q, qvel) (gravity included; passive forces
        are zero in this model); ``[B^T, J_eq^T] [tau; lambda] = qfrc`` is solved by least
        squares (``numpy.linalg.lstsq``, minimum norm in lambda where J_eq has dependent
        rows).

        Parameters
        ----------
        alpha, alpha_dot, alpha_ddot : array-like, shape (n, 3) or (3,)
            Crank angles (rad), rates (rad/s) and accelerations (rad/s^2).

        Returns
        -------
        CrankTorques
            Arrays with leading shape (n,).
        """
        al = check_alpha(alpha)
        ad = check_alpha(alpha_dot, "alpha_dot")
        add = check_alpha(alpha_ddot, "alpha_ddot")
        al, ad, add = (np.atleast_2d(x) for x in np.broadcast_arrays(al, ad, add))
        if al.ndim != 2:
            raise ParapathInputError(f"states must have shape (n, 3), got {al.shape}")
        n = al.shape[0]
        m, d = self.model, self.data
        tau = np.full((n, 3), np.nan)
        res = np.full(n, np.nan)
        viol = np.full(n, np.nan)
        vviol = np.full(n, np.nan)
        aviol = np.full(n, np.nan)
        valid = np.zeros(n, dtype=bool)
        sel = np.zeros((m.nv, 3))
        sel[self.crank_dofs, np.arange(3)] = 1.0
        qfrc = np.zeros(m.nv)
        for i in range(n):
            qacc = self.set_state(al[i], ad[i], add[i])
            if qacc is None:
                continue
            jac = self.equality_jacobian()
            viol[i] = self.constraint_violation()
            vviol[i] = float(np.max(np.abs(jac @ d.qvel), initial=0.0))
            d.qacc[:] = qacc
            mujoco.mj_rne(m, d, 1, qfrc)
            mat = np.hstack([sel, jac.T])
            sol, *_ = np.linalg.lstsq(mat, qfrc, rcond=None)
            tau[i] = sol[:3]
            res[i] = float(np.linalg.norm(mat @ sol - qfrc))
            aviol[i] = self.acceleration_violation(qacc)
            valid[i] = True
        return CrankTorques(tau, res, viol, vviol, aviol, valid)


def mujoco_crank_torques(
    robot: Robot,
    alpha: np.ndarray | Sequence[float],
    alpha_dot: np.ndarray | Sequence[float],
    alpha_ddot: np.ndarray | Sequence[float],
) -> CrankTorques:
    """Crank torques of a batch of states computed by MuJoCo from an MJCF of ``robot``.

    Parameters
    ----------
    robot : Robot
    alpha, alpha_dot, alpha_ddot : array-like, shape (n, 3) or (3,)
        Crank angles (rad), rates (rad/s) and accelerations (rad/s^2).

    Returns
    -------
    CrankTorques
        ``tau`` (n, 3) in N m, with the least-squares residual and the constraint
        violations (position, velocity, acceleration) per state.
    """
    return MujocoModel(robot).crank_torques(alpha, alpha_dot, alpha_ddot)
