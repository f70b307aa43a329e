"""An independent check of an MJCF robot's efforts: MuJoCo's constrained forward dynamics."""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from .closure import jacobian, jdot_qd
from .dynamics import closure

if TYPE_CHECKING:
    from .model import MjcfModel

__all__ = ["check_states", "mujoco_agreement"]


def check_states(robot: MjcfModel, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """States (M, n) q, qd, qdd of :func:`mujoco_agreement`: the rest-to-rest cubic of
    ``robot.check_move`` in 1 s (21 instants), 12 seeded random states in
    ``robot.check_region`` (rates N(0, 1), accelerations N(0, 5) per SI unit) and the same
    poses at rest."""
    from ...trajectory import polynomial_trajectory

    lo, hi = robot.check_region
    start, end = robot.check_move
    traj = polynomial_trajectory(start, end, 1.0)
    t = np.linspace(0.0, 1.0, 21)
    path = [traj.evaluate(t, k) for k in range(3)]
    rng = np.random.default_rng(seed)
    qr = rng.uniform(lo, hi, (12, robot.n))
    rand = [qr, rng.normal(0.0, 1.0, qr.shape), rng.normal(0.0, 5.0, qr.shape)]
    q = np.concatenate([path[0], rand[0], qr])
    qd = np.concatenate([path[1], rand[1], 0 * qr])
    qdd = np.concatenate([path[2], rand[2], 0 * qr])
    return q, qd, qdd


def mujoco_agreement(robot: MjcfModel, seed: int = 0) -> float:
    """Max |tau - tau_fwd| / peak |tau|: the efforts of ``robot.motion`` against MuJoCo's
    constrained forward dynamics with hard closures, over :func:`check_states`.

    At each state the efforts are applied to the tree and MuJoCo's mass matrix
    (``mj_fullM``), bias and passive forces (``mj_fwdVelocity``), the equality Jacobian and
    Jdot qd by central differences of J give the accelerations,
    ``[M, -J^T; J, 0] [qacc; lambda] = [S tau - c; -Jdot qd]`` (least squares). The error
    is the reduced mass matrix ``G^T M G`` times the difference of the actuated
    accelerations from the commanded ones, N m (N).
    """
    q, qd, qdd = check_states(robot, seed)
    mo = robot.motion(q.T, qd.T, qdd.T)
    if not mo.ok.all():
        return float("inf")
    lay = robot._layout
    b, qvel = closure(lay, robot._pool, robot._home_state, q, qd, None)
    assert b.gp is not None  # closure sets it
    m = lay.model
    d = mujoco.MjData(m)
    g = np.zeros((q.shape[0], m.nv, robot.n))
    g[:, lay.adof] = np.eye(robot.n)
    g[:, lay.pdof] = b.gp
    worst = 0.0
    for i in range(q.shape[0]):
        d.qpos[:] = b.qpos[i]
        d.qvel[:] = qvel[i]
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_fwdVelocity(m, d)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        jac = jacobian(lay, d).copy()
        gamma = jdot_qd(lay, d, exact=False)
        force = d.qfrc_passive - d.qfrc_bias
        force[lay.adof] += mo.tau[:, i]
        kkt = np.block([[full, -jac.T], [jac, np.zeros((lay.nrows, lay.nrows))]])
        sol = np.linalg.lstsq(kkt, np.r_[force, -gamma], rcond=None)[0]
        err = sol[lay.adof] - qdd[i]
        worst = max(worst, float(np.max(np.abs(g[i].T @ full @ g[i] @ err))))
    peak = float(np.max(np.abs(mo.tau)))
    return worst / peak if peak > 0 else worst
