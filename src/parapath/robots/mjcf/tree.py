"""The compiled path of an MJCF/URDF robot: the model's arrays, what it covers, the batch.

:func:`compiled_tree` reads from a :class:`.model.MjcfModel`'s MjModel the arrays that the
numba kernels of :mod:`._compiled` need (the body tree, joint types, axes and anchors, body
inertias, the ``connect`` and ``joint`` equalities, springs, dampers, armature, gravity), or
says which model feature they do not take (:func:`unsupported`); :class:`CompiledTree`
runs a batch of states through them on numba's threads. The reference stays
``MjcfModel``'s MuJoCo path: ``motion`` takes the compiled path when it exists
(``docs/mjcf.md``, "Compiled path").
"""

from __future__ import annotations

import os
import warnings
from typing import TYPE_CHECKING, Any, NamedTuple

import mujoco
import numpy as np

from ...kernels.numba_jit import numba_available
from ..base import RobotMotion

if TYPE_CHECKING:
    from .model import MjcfModel

__all__ = ["CompiledTree", "TreeArrays", "TreePath", "compiled_tree", "unsupported"]

_CONNECT = int(mujoco.mjtEq.mjEQ_CONNECT)
_JOINT_EQ = int(mujoco.mjtEq.mjEQ_JOINT)
_SITE = int(mujoco.mjtObj.mjOBJ_SITE)
_FREE = int(mujoco.mjtJoint.mjJNT_FREE)
_BALL = int(mujoco.mjtJoint.mjJNT_BALL)
_EQ_NAMES = {int(v): k.removeprefix("mjEQ_").lower() for k, v in mujoco.mjtEq.__members__.items()}
#: States per numba thread below which a batch is one chunk.
_MIN_CHUNK = 64


class TreeArrays(NamedTuple):
    """The model's arrays as the kernels read them (numba takes the named tuple)."""

    nbody: int
    nv: int
    rows: int
    body_parent: np.ndarray
    body_pos: np.ndarray
    body_quat: np.ndarray
    body_ipos: np.ndarray
    body_imat: np.ndarray  # (nb, 3, 3) principal axes of inertia in the body frames
    body_mass: np.ndarray
    body_inertia: np.ndarray
    body_jntadr: np.ndarray
    body_jntnum: np.ndarray
    body_dofadr: np.ndarray
    body_dofnum: np.ndarray
    jnt_type: np.ndarray
    jnt_qposadr: np.ndarray
    jnt_dofadr: np.ndarray
    jnt_pos: np.ndarray
    jnt_axis: np.ndarray
    jnt_stiffness: np.ndarray
    qpos0: np.ndarray
    qpos_spring: np.ndarray
    dof_armature: np.ndarray
    dof_damping: np.ndarray
    gravity: np.ndarray
    conn_body: np.ndarray  # (nc, 2) bodies of the connect anchors
    conn_anchor: np.ndarray  # (nc, 6) the anchors in the bodies' frames
    jeq_adr: np.ndarray  # (nj, 4) qpos and dof address of joint 1, of joint 2 (-1: none)
    jeq_coef: np.ndarray  # (nj, 5) polynomial coefficients
    aqpos: np.ndarray
    adof: np.ndarray
    pdof: np.ndarray
    act_scale: np.ndarray
    col_scale: np.ndarray
    length_scale: float
    chol_floor: float
    n_internal: int
    rank: int


def unsupported(m: Any) -> str | None:
    """The first model feature of MjModel m that the compiled path does not take, as a
    phrase, or None: equalities other than connect and joint (weld, tendon, distance,
    flex), tendon springs or dampers, fluid forces, gravity compensation, mocap bodies,
    flexes, springs on ball or free joints, a ball joint followed by another joint in its
    body, polynomial or yielding springs and dampers, actuator damping."""
    active = [e for e in range(m.neq) if m.eq_active0[e]]
    for e in active:
        kind = int(m.eq_type[e])
        if kind not in (_CONNECT, _JOINT_EQ):
            return f"{_EQ_NAMES.get(kind, str(kind))} equalities"
    checks = [
        (
            m.ntendon and (np.any(m.tendon_stiffness) or np.any(m.tendon_damping)),
            "tendon springs or dampers",
        ),
        (m.opt.density > 0 or m.opt.viscosity > 0, "fluid forces (density or viscosity)"),
        (np.any(m.body_gravcomp) or np.any(m.jnt_actgravcomp), "gravity compensation"),
        (m.nmocap > 0, "mocap bodies"),
        (m.nflex > 0, "flexes"),
        (
            np.any(m.jnt_stiffnesspoly) or np.any(m.dof_dampingpoly),
            "polynomial springs or dampers",
        ),
        (np.any(np.isfinite(m.jnt_springyield) & (m.jnt_springyield > 0)), "yielding springs"),
        (m.nu and np.any(m.actuator_damping), "actuator damping"),
    ]
    for bad, what in checks:
        if bad:
            return what
    for j in range(m.njnt):
        t = int(m.jnt_type[j])
        if t in (_FREE, _BALL) and m.jnt_stiffness[j] != 0:
            return "springs on ball or free joints"
        b = int(m.jnt_bodyid[j])
        if t == _BALL and j != m.body_jntadr[b] + m.body_jntnum[b] - 1:
            return "a ball joint followed by another joint in its body"
    return None


def _quat_mats(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices (k, 3, 3) of unit quaternions (k, 4) (w, x, y, z)."""
    out = np.empty((quat.shape[0], 9))
    for i, q in enumerate(quat):
        mujoco.mju_quat2Mat(out[i], q)
    return out.reshape(-1, 3, 3)


def _arrays(robot: MjcfModel) -> TreeArrays:
    m, lay = robot.model, robot._layout
    f = np.ascontiguousarray
    conn, anchors, jeqs, coefs = [], [], [], []
    for e in range(m.neq):
        if not m.eq_active0[e]:
            continue
        o1, o2 = int(m.eq_obj1id[e]), int(m.eq_obj2id[e])
        if int(m.eq_type[e]) == _CONNECT:
            if int(m.eq_objtype[e]) == _SITE:
                conn.append((m.site_bodyid[o1], m.site_bodyid[o2]))
                anchors.append(np.r_[m.site_pos[o1], m.site_pos[o2]])
            else:
                conn.append((o1, o2))
                anchors.append(np.array(m.eq_data[e, :6]))
        else:
            a2 = (int(m.jnt_qposadr[o2]), int(m.jnt_dofadr[o2])) if o2 >= 0 else (-1, -1)
            jeqs.append((int(m.jnt_qposadr[o1]), int(m.jnt_dofadr[o1]), *a2))
            coefs.append(np.array(m.eq_data[e, :5]))
    flags = int(m.opt.disableflags)
    gravity = np.zeros(3) if flags & mujoco.mjtDisableBit.mjDSBL_GRAVITY else m.opt.gravity
    spring = 0.0 if flags & mujoco.mjtDisableBit.mjDSBL_SPRING else 1.0
    damper = 0.0 if flags & mujoco.mjtDisableBit.mjDSBL_DAMPER else 1.0
    i64 = np.int64
    return TreeArrays(
        nbody=int(m.nbody),
        nv=int(m.nv),
        rows=3 * len(conn) + len(jeqs),
        body_parent=f(m.body_parentid, dtype=i64),
        body_pos=f(m.body_pos, dtype=float),
        body_quat=f(m.body_quat, dtype=float),
        body_ipos=f(m.body_ipos, dtype=float),
        body_imat=f(_quat_mats(m.body_iquat)),
        body_mass=f(m.body_mass, dtype=float),
        body_inertia=f(m.body_inertia, dtype=float),
        body_jntadr=f(m.body_jntadr, dtype=i64),
        body_jntnum=f(m.body_jntnum, dtype=i64),
        body_dofadr=f(m.body_dofadr, dtype=i64),
        body_dofnum=f(m.body_dofnum, dtype=i64),
        jnt_type=f(m.jnt_type, dtype=i64),
        jnt_qposadr=f(m.jnt_qposadr, dtype=i64),
        jnt_dofadr=f(m.jnt_dofadr, dtype=i64),
        jnt_pos=f(m.jnt_pos, dtype=float),
        jnt_axis=f(m.jnt_axis, dtype=float),
        jnt_stiffness=f(spring * m.jnt_stiffness, dtype=float),
        qpos0=f(m.qpos0, dtype=float),
        qpos_spring=f(m.qpos_spring, dtype=float),
        dof_armature=f(m.dof_armature, dtype=float),
        dof_damping=f(damper * m.dof_damping, dtype=float),
        gravity=f(gravity, dtype=float),
        conn_body=np.array(conn, dtype=i64).reshape(-1, 2),
        conn_anchor=np.array(anchors, dtype=float).reshape(-1, 6),
        jeq_adr=np.array(jeqs, dtype=i64).reshape(-1, 4),
        jeq_coef=np.array(coefs, dtype=float).reshape(-1, 5),
        aqpos=f(lay.aqpos, dtype=i64),
        adof=f(lay.adof, dtype=i64),
        pdof=f(lay.pdof, dtype=i64),
        act_scale=f(lay.act_scale, dtype=float),
        col_scale=f(lay.col_scale, dtype=float),
        length_scale=float(lay.length_scale),
        chol_floor=float(lay.chol_floor),
        n_internal=int(robot.n_internal),
        rank=int(robot._rank),
    )


def _bounds(count: int) -> np.ndarray:
    """Chunk bounds (c + 1,) of count states: one chunk per numba thread, at least
    _MIN_CHUNK states each (one chunk runs without the parallel region)."""
    import numba

    chunks = max(1, min(numba.get_num_threads(), count // _MIN_CHUNK))
    return np.linspace(0, count, chunks + 1).astype(np.int64)


class CompiledTree:
    """The compiled closure and inverse dynamics of one MJCF robot (see the module)."""

    def __init__(self, robot: MjcfModel) -> None:
        self.arrays = _arrays(robot)
        self.home = np.ascontiguousarray(robot._home, dtype=float)
        self.nq = int(robot.model.nq)

    def motion(
        self, qa: np.ndarray, qd: np.ndarray, qdd: np.ndarray, singularity: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Efforts tau (M, n), assembled flags ok (M,), qpos (M, nq) and the singularity
        measure (M,) (zeros unless asked) of the states qa, qd, qdd (M, n)."""
        from ._compiled_dynamics import motion_batch, motion_chunk

        count, n = qa.shape
        bounds = _bounds(count)
        tau = np.empty((count, n))
        ok = np.zeros(count, dtype=bool)
        qpos = np.empty((count, self.nq))
        sing = np.zeros(count)
        c = np.ascontiguousarray
        args = (self.arrays, self.home, c(qa), c(qd), c(qdd))
        if bounds.size > 2:
            motion_batch(*args, bounds, singularity, tau, ok, qpos, sing)
        else:
            motion_chunk(*args, 0, count, singularity, tau, ok, qpos, sing)
        return tau, ok, qpos, sing

    def partials(
        self, qa: np.ndarray, qd: np.ndarray, qdd: np.ndarray, steps: np.ndarray, singularity: bool
    ) -> tuple[np.ndarray, ...]:
        """Efforts and their central-difference partials of the states qa, qd, qdd (L, n)
        of one trajectory with steps (3, n) (:func:`._compiled_stencil.stencil_batch`):
        tau (L, n), ok (L,), qpos (L, nq), sing (L,), dtau (L, 3, n, n), dqpos (L, n, nq)
        and dsing (L, n)."""
        from ._compiled_stencil import stencil_batch, stencil_chunk

        count, n = qa.shape
        bounds = _bounds(count)
        out = (
            np.empty((count, n)),
            np.zeros(count, dtype=bool),
            np.empty((count, self.nq)),
            np.zeros(count),
            np.empty((count, 3, n, n)),
            np.empty((count, n, self.nq)),
            np.empty((count, n)),
        )
        c = np.ascontiguousarray
        args = (self.arrays, self.home, c(qa), c(qd), c(qdd), c(steps, dtype=float))
        if bounds.size > 2:
            stencil_batch(*args, bounds, singularity, *out)
        else:
            stencil_chunk(*args, 0, count, singularity, *out)
        return out


def compiled_tree(robot: MjcfModel) -> tuple[CompiledTree | None, str]:
    """The compiled path of the robot, or None and why not (numba missing, a model
    feature of :func:`unsupported`, or a row count that differs from MuJoCo's)."""
    if not numba_available():
        return None, "numba is not installed"
    why = unsupported(robot.model)
    if why is not None:
        return None, f"the compiled path does not take {why}"
    tree = CompiledTree(robot)
    if tree.arrays.rows != robot._nrows:  # pragma: no cover - a MuJoCo row we do not know
        return None, f"{tree.arrays.rows} equality rows against MuJoCo's {robot._nrows}"
    return tree, ""


def warn_fallback(robot: MjcfModel, why: str) -> None:
    """Say once per robot that the MuJoCo reference path runs, and why."""
    warnings.warn(
        f"{robot.kind.upper()} robot {robot.name}: {why}; the MuJoCo reference path runs "
        "(slower, same results)",
        stacklevel=3,
    )


class TreePath:
    """Which path :meth:`.model.MjcfModel.motion` takes, and the compiled one.

    Compiled unless numba is missing, the model has a feature :func:`unsupported` names,
    ``PARAPATH_KERNEL=numpy`` is set, or the kernels fail to compile; then the MuJoCo
    reference runs, and (except for ``PARAPATH_KERNEL=numpy``) the first call warns once
    with the reason (:attr:`reason`).
    """

    def __init__(self, robot: MjcfModel) -> None:
        self._robot = robot
        self.tree, self.reason = compiled_tree(robot)
        self._warned = False
        self._pqpos = np.asarray(robot._pqpos, dtype=int)

    @property
    def active(self) -> bool:
        """The compiled path runs (numba, a covered model, not ``PARAPATH_KERNEL=numpy``)."""
        return self.tree is not None and os.environ.get("PARAPATH_KERNEL") != "numpy"

    def _fallback(self, why: str) -> None:
        if not self._warned:
            self._warned = True
            warn_fallback(self._robot, why)

    def _run(self, name: str, *args: Any) -> tuple[np.ndarray, ...] | None:
        """``self.tree.<name>(*args)``, or None where the reference must run (no compiled
        path, ``PARAPATH_KERNEL=numpy``, or a compiled call that failed: then the
        reference runs from here on, said once)."""
        if self.tree is None:
            self._fallback(self.reason)
            return None
        if not self.active:
            return None
        try:
            return getattr(self.tree, name)(*args)
        except Exception as exc:
            self.tree, self.reason = (
                None,
                f"the compiled path failed ({type(exc).__name__}: {exc})",
            )
            self._fallback(self.reason)
            return None

    def motion(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, singularity: bool
    ) -> RobotMotion | None:
        """The compiled :class:`RobotMotion` of joint-first states (n, M), or None (the
        reference must run)."""
        r = self._run("motion", q.T, qd.T, qdd.T, singularity)
        if r is None:
            return None
        tau, ok, qpos, sing = r
        ok &= np.isfinite(tau).all(axis=1)
        return RobotMotion(
            tau=np.where(ok[:, None], tau, np.nan).T.copy(),
            ok=ok,
            passive=np.where(ok[:, None], qpos[:, self._pqpos], np.nan).T.copy(),
            singularity=np.where(ok, sing, 0.0) if singularity else None,
        )

    def partials(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, steps: np.ndarray
    ) -> dict[str, np.ndarray] | None:
        """The per-state partials of joint-first states (n, L) with steps (3, n) by the
        compiled stencil, in the layout of :func:`parapath.problem.linearisation.linearise`
        (tau, ok, dtau (n, 3, n, L), dpassive (n_p, n, L), dsing (1, n, L)), or None where
        the reference must run (then the caller differences :meth:`motion`)."""
        r = self._run("partials", q.T, qd.T, qdd.T, steps, True)
        if r is None:
            return None
        tau, ok, _, _, dtau, dqpos, dsing = r
        ok &= np.isfinite(tau).all(axis=1)
        return {
            "tau": np.where(ok[:, None], tau, np.nan).T.copy(),
            "ok": ok,
            "dtau": np.ascontiguousarray(np.transpose(dtau, (3, 1, 2, 0))),
            "dpassive": np.ascontiguousarray(np.transpose(dqpos[:, :, self._pqpos], (2, 1, 0))),
            "dsing": np.ascontiguousarray(dsing.T[None]),
        }
