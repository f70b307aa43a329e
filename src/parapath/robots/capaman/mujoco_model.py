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
from .kinematics import check_alpha
from .mjcf_builder import build_mjcf
from .model import PAPER_ALPHA_END, PAPER_ALPHA_START, PAPER_DURATION, Robot
from .mujoco_tree import CrankTorques, MujocoModel, mujoco_crank_torques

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
