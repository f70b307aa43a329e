"""Independent check of parapath's inverse dynamics with MuJoCo.

The same :class:`~.model.Robot` (geometry, mass properties, gravity) is turned into an
MJCF model: per leg a spanning tree crank -> coupler -> connecting bar plus a follower, and
the platform hung on leg 0's bar by a ball joint. The kinematic loops are closed by
``connect`` equality constraints (see ``docs/verification.md``):

* per leg, follower tip <-> coupler end (closes the articulated parallelogram);
* legs 1 and 2, top of the connecting bar <-> ball-joint centre of the platform.

For a parapath state (alpha, alpha_dot, alpha_ddot) every tree coordinate follows from
parapath's closed-form kinematics. MuJoCo's recursive Newton-Euler algorithm (``mj_rne``)
gives the generalised forces of the open tree; they are resolved onto the three crank motors
and the closure forces by least squares, ``qfrc = B^T tau + J_eq^T lambda``. The crank
torques so obtained must equal :func:`robots.capaman.dynamics.inverse_dynamics` to rounding.

Leg indices are 0, 1, 2 in code (1, 2, 3 in the paper). This module is a verification tool,
not a hot path: states are processed one at a time in Python.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from ...core.errors import ParapathInputError
from ...trajectory import polynomial_trajectory
from .dynamics import inverse_dynamics
from .kinematics import check_alpha, motion_kinematics
from .mjcf_builder import build_mjcf
from .model import PAPER_ALPHA_END, PAPER_ALPHA_START, PAPER_DURATION, Robot

__all__ = [
    "PAPER_ALPHA_END",
    "PAPER_ALPHA_START",
    "PAPER_DURATION",
    "CrankTorques",
    "MujocoModel",
    "TrackingResult",
    "VerificationReport",
    "build_mjcf",
    "mujoco_crank_torques",
    "rest_to_rest_cubic",
    "simulate_tracking",
    "verify_against_mujoco",
]

#: The paper's test move: crank angles at the start and end (rad) and its duration (s).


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


# ----------------------------------------------------------------------------- figures


def rest_to_rest_cubic(
    alpha_start: np.ndarray | Sequence[float],
    alpha_end: np.ndarray | Sequence[float],
    duration: float,
    t: np.ndarray | Sequence[float],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rest-to-rest move alpha(t) = a_s + (a_e - a_s)(3u^2 - 2u^3), u = t / T.

    Parameters
    ----------
    alpha_start, alpha_end : array-like, shape (3,), rad
    duration : float, s
    t : array-like, shape (n,), s
        Sample times, clipped to [0, T].

    Returns
    -------
    (alpha, alpha_dot, alpha_ddot) : ndarrays of shape (n, 3)
        rad, rad/s and rad/s^2.
    """
    a0 = check_alpha(alpha_start, "alpha_start")
    a1 = check_alpha(alpha_end, "alpha_end")
    if not (np.isfinite(duration) and duration > 0.0):
        raise ParapathInputError(f"duration = {duration!r} s must be finite and > 0")
    traj = polynomial_trajectory(a0, a1, float(duration))
    tt = np.clip(np.asarray(t, dtype=float), 0.0, duration)
    alpha, alpha_dot, alpha_ddot = (traj.evaluate(tt, j) for j in range(3))
    return alpha, alpha_dot, alpha_ddot


@dataclass(frozen=True)
class VerificationReport:
    """Agreement of parapath's and MuJoCo's crank torques.

    Relative errors are ``max |tau_parapath - tau_mujoco| / max |tau_parapath|`` over the
    states of each set (dimensionless).

    Attributes
    ----------
    path_error : float
        On the paper's move (``n_path`` instants).
    random_error : float
        On the assembled seeded random states.
    gravity_error : float
        On the random angles at rest (zero rates and accelerations).
    path_peak_torque : float, N m
        Peak |tau_parapath| on the paper's move.
    n_random : int
        Random states used (those that assemble).
    max_constraint_violation : float, m
        Largest closure violation (efc_pos) over all states.
    max_velocity_violation : float, m/s
    max_acceleration_violation : float, m/s^2
    max_lsq_residual : float
        Largest least-squares residual (mixed units N m, N).
    """

    path_error: float
    random_error: float
    gravity_error: float
    path_peak_torque: float
    n_random: int
    max_constraint_violation: float
    max_velocity_violation: float
    max_acceleration_violation: float
    max_lsq_residual: float


def _random_states(seed: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    alpha = np.radians(rng.uniform(55.0, 125.0, size=(n, 3)))
    alpha_dot = rng.normal(0.0, 1.0, size=(n, 3))
    alpha_ddot = rng.normal(0.0, 5.0, size=(n, 3))
    return alpha, alpha_dot, alpha_ddot


def _relative_error(ref: np.ndarray, other: np.ndarray) -> float:
    """max |ref - other| / max |ref|; the absolute error (N m) where ref is all zero (e.g.
    the static torques without gravity)."""
    scale = float(np.max(np.abs(ref)))
    err = float(np.max(np.abs(ref - other)))
    return err / scale if scale > 0.0 else err


def verify_against_mujoco(
    robot: Robot,
    *,
    mujoco_robot: Robot | None = None,
    n_path: int = 21,
    n_random: int = 24,
    seed: int = 0,
) -> VerificationReport:
    """Compare :func:`parapath.robots.capaman.dynamics.inverse_dynamics` with MuJoCo's torques.

    Parameters
    ----------
    robot : Robot
        The robot parapath computes with.
    mujoco_robot : Robot, optional
        The robot the MJCF is generated from (default: ``robot``). A different one shows
        that the comparison detects a model error.
    n_path : int
        Instants sampled uniformly on the paper's move (including both ends).
    n_random : int
        Random states drawn: alpha ~ U[55, 125] deg, alpha_dot ~ N(0, 1) rad/s,
        alpha_ddot ~ N(0, 5) rad/s^2 (``numpy.random.default_rng(seed)``); those that do not
        assemble are skipped.
    seed : int

    Returns
    -------
    VerificationReport

    Raises
    ------
    ParapathInputError
        If ``n_path < 2``, ``n_random < 1`` or no random state assembles.
    """
    if n_path < 2 or n_random < 1:
        raise ParapathInputError(
            f"n_path = {n_path} and n_random = {n_random}: need n_path >= 2, n_random >= 1"
        )
    mj = MujocoModel(robot if mujoco_robot is None else mujoco_robot)
    t = np.linspace(0.0, PAPER_DURATION, n_path)
    path = rest_to_rest_cubic(PAPER_ALPHA_START, PAPER_ALPHA_END, PAPER_DURATION, t)
    rand = _random_states(seed, n_random)
    ok = inverse_dynamics(robot, *rand).valid
    if not np.any(ok):
        raise ParapathInputError(f"no random state of seed {seed} assembles; try another seed")
    rand = tuple(x[ok] for x in rand)
    zeros = np.zeros_like(rand[0])
    sets = {"path": path, "random": rand, "gravity": (rand[0], zeros, zeros)}
    errors: dict[str, float] = {}
    results = []
    peak = float("nan")
    for name, (al, ad, add) in sets.items():
        ref = inverse_dynamics(robot, al, ad, add).tau
        got = mj.crank_torques(al, ad, add)
        results.append(got)
        errors[name] = _relative_error(ref, got.tau)
        if name == "path":
            peak = float(np.max(np.abs(ref)))

    def worst(field: str) -> float:
        return float(max(np.max(getattr(r, field)) for r in results))

    return VerificationReport(
        path_error=errors["path"],
        random_error=errors["random"],
        gravity_error=errors["gravity"],
        path_peak_torque=peak,
        n_random=int(ok.sum()),
        max_constraint_violation=worst("constraint_violation"),
        max_velocity_violation=worst("velocity_violation"),
        max_acceleration_violation=worst("acceleration_violation"),
        max_lsq_residual=worst("lsq_residual"),
    )


# -------------------------------------------------------------------- forward simulation


@dataclass(frozen=True)
class TrackingResult:
    """Forward simulation of the paper's move under feed-forward plus PD control.

    Attributes
    ----------
    max_error : float, rad
        Largest |alpha_ref - alpha| over the cranks and the simulated time.
    rms_error : float, rad
    pd_share : float
        RMS of the PD torque over RMS of parapath's feed-forward torque (dimensionless, all
        cranks and instants); the feed-forward's RMS is used even when it is switched off.
    max_constraint_violation : float, m
        Largest closure violation during the simulation (MuJoCo's soft constraints).
    feedforward : bool
    """

    max_error: float
    rms_error: float
    pd_share: float
    max_constraint_violation: float
    feedforward: bool


def simulate_tracking(
    robot: Robot,
    *,
    feedforward: bool = True,
    kp: float = 50.0,
    kd: float = 2.0,
    timestep: float = 1e-4,
    duration: float = PAPER_DURATION,
    mujoco_robot: Robot | None = None,
) -> TrackingResult:
    """Simulate the paper's move in MuJoCo with parapath's torques as feed-forward.

    The motors apply ``tau = tau_ff(t) + kp (alpha_ref - alpha) + kd (alpha_dot_ref -
    alpha_dot)`` with tau_ff from :func:`parapath.robots.capaman.dynamics.inverse_dynamics` on the
    reference (zero if ``feedforward`` is False). The simulation starts assembled at rest at
    the start pose and runs ``duration / timestep`` Euler steps (``mj_step``).

    Parameters
    ----------
    robot : Robot
        The robot the feed-forward is computed for.
    feedforward : bool
    kp : float, N m/rad
    kd : float, N m s/rad
    timestep : float, s
    duration : float, s
        Move duration T.
    mujoco_robot : Robot, optional
        The robot simulated (default: ``robot``).

    Returns
    -------
    TrackingResult
    """
    if not (np.isfinite(duration) and duration > 0.0):
        raise ParapathInputError(f"duration = {duration!r} s must be finite and > 0")
    mj = MujocoModel(robot if mujoco_robot is None else mujoco_robot, timestep=timestep)
    m, d = mj.model, mj.data
    steps = round(duration / timestep)
    t = np.arange(steps) * timestep
    ref, ref_dot, ref_ddot = rest_to_rest_cubic(PAPER_ALPHA_START, PAPER_ALPHA_END, duration, t)
    tau_ff = inverse_dynamics(robot, ref, ref_dot, ref_ddot).tau
    state = mj.tree_state(ref[0], np.zeros(3), np.zeros(3))
    if state is None:
        raise ParapathInputError("the start pose of the move does not assemble")
    mujoco.mj_resetData(m, d)
    d.qpos[:] = state[0]
    qadr = m.jnt_qposadr[mj._hinges["crank"]]
    dadr = mj.crank_dofs
    errors = np.empty((steps, 3))
    pd = np.empty((steps, 3))
    worst_violation = 0.0
    mujoco.mj_forward(m, d)
    eq_rows = mj.equality_rows()
    for i in range(steps):
        # mj_step runs mj_forward at the current state first, so efc_pos after the step
        # belongs to the state the control below was computed for.
        e = ref[i] - d.qpos[qadr]
        pd[i] = kp * e + kd * (ref_dot[i] - d.qvel[dadr])
        errors[i] = e
        d.ctrl[:] = pd[i] + (tau_ff[i] if feedforward else 0.0)
        mujoco.mj_step(m, d)
        worst_violation = max(worst_violation, float(np.max(np.abs(d.efc_pos[eq_rows]))))
    rms_ff = float(np.sqrt(np.mean(tau_ff**2)))
    return TrackingResult(
        max_error=float(np.max(np.abs(errors))),
        rms_error=float(np.sqrt(np.mean(errors**2))),
        pd_share=float(np.sqrt(np.mean(pd**2)) / rms_ff),
        max_constraint_violation=worst_violation,
        feedforward=feedforward,
    )
