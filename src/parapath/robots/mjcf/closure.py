"""The closure of one state of an MJCF robot: position (Gauss-Newton), continuation, Jdot qd.

Per-state functions on MuJoCo's equality rows, written with their inputs explicit (a
:class:`Layout` of index arrays and scales, one ``MjData``) so that the path can be compiled
later (issue 26):

* :func:`newton`: the passive coordinates that make every equality residual zero at given
  actuated coordinates, Gauss-Newton on ``efc_pos`` and ``efc_J`` with minimum-norm steps
  (normal equations, Cholesky with a pivot floor: redundant rows are harmless);
* :func:`assemble`: continuation from a warm start (sub-steps of at most ``_MAX_STEP``)
  with a secant predictor along a trajectory;
* :func:`jdot_qd` and :func:`velocity_terms`: ``Jdot qd`` of the equality rows (exact by
  ``mj_jacDot`` for ``connect`` rows, central differences of ``J`` along ``qd`` for any
  other equality) and the tree bias less the passive forces, at one closed state.

The equations are in ``docs/mjcf.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

__all__ = [
    "EqualityRows",
    "Layout",
    "Work",
    "assemble",
    "equality_rows",
    "jacobian",
    "jdot_qd",
    "new_work",
    "newton",
    "residual",
    "velocity_terms",
]

_EQ = int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)
_CONNECT = int(mujoco.mjtEq.mjEQ_CONNECT)
_OBJ_SITE = int(mujoco.mjtObj.mjOBJ_SITE)

#: Gauss-Newton of the position closure: iterations, and the residual (times the length
#: scale) below which one more step is taken and the state is accepted.
_MAX_ITER = 40
_TOL = 1e-10
#: Largest change of an actuated coordinate per continuation step: rad, and times the
#: length scale for slides.
_MAX_STEP = 0.1
#: Step of the central differences of J along qd (non-connect equalities), in units of
#: the largest |qd| (rad or length scales).
_FD_STEP = 1e-5


@dataclass
class EqualityRows:
    """Which equality rows are ``connect`` rows (exact ``Jdot qd``) and their anchors.

    ``site_ids`` (k, 2) are the two sites of each site ``connect``, ``site_rows`` their 3k
    rows and ``site_bodies`` the 2k bodies of the sites in order; ``body_conn`` lists the
    body ``connect`` equalities as (rows, objtype, body 1, body 2, equality id); ``fd_rows``
    are the rows of every other equality (central differences). ``connect`` lists every
    connect equality as ``body_conn`` does (the drawing reads its sites).
    """

    connect: list[tuple[np.ndarray, int, int, int, int]]
    site_ids: np.ndarray
    site_rows: np.ndarray
    site_bodies: list[int]
    body_conn: list[tuple[np.ndarray, int, int, int, int]]
    fd_rows: np.ndarray


def _no_rows() -> EqualityRows:
    empty = np.zeros(0, dtype=int)
    return EqualityRows([], np.zeros((0, 2), dtype=int), empty, [], [], empty)


@dataclass
class Layout:
    """What the per-state functions need of a robot: the model and its index arrays.

    Attributes
    ----------
    model : mujoco.MjModel
        The compiled model (dense Jacobian; contacts, limits and friction loss disabled:
        every constraint row is an equality row).
    nrows : int
        Equality rows at a position pass.
    adof, aqpos, pdof : ndarray of int
        Velocity and position addresses of the actuated joints (n,), and the passive
        velocity coordinates (n_p,).
    length_scale : float
        m; makes revolute coordinates commensurate with slides.
    col_scale : ndarray
        (nv,) 1 / length_scale for rotational, 1 for translational velocity coordinates
        (scales Jacobian columns to one unit: ranks, singularity measure).
    act_scale : ndarray
        (n,) 1 for revolute, 1 / length_scale for prismatic actuated joints.
    chol_floor : float
        Pivot floor of the Newton steps' Cholesky factorisation.
    rows : EqualityRows
        The connect rows and their anchors (from the home pose).
    jdot_exact : bool
        ``mj_jacDot`` for connect rows (True) or central differences for every row.
    """

    model: Any
    nrows: int
    adof: np.ndarray
    aqpos: np.ndarray
    pdof: np.ndarray
    length_scale: float
    col_scale: np.ndarray
    act_scale: np.ndarray
    chol_floor: float
    rows: EqualityRows = field(default_factory=_no_rows)
    jdot_exact: bool = True


@dataclass
class Work:
    """One thread's MuJoCo data and warm start."""

    data: Any
    qpos: np.ndarray  # last assembled qpos (warm start)
    before: np.ndarray | None = None  # the assembled qpos before it (for the predictor)


def new_work(model: Any, qpos: np.ndarray) -> Work:
    """A fresh ``MjData`` at ``qpos`` (nq,) with that warm start."""
    d = mujoco.MjData(model)
    d.qpos[:] = qpos
    return Work(d, qpos.copy())


def jacobian(lay: Layout, d: Any) -> np.ndarray:
    """Equality rows (nrows, nv) of the dense constraint Jacobian after a position pass (a
    view into ``d``)."""
    nv = lay.model.nv
    return d.efc_J[: lay.nrows * nv].reshape(lay.nrows, nv)


def residual(lay: Layout, d: Any) -> np.ndarray:
    """Equality residuals (nrows,) after a position pass, m (or rad for angular rows)."""
    return d.efc_pos[: lay.nrows]


def equality_rows(lay: Layout, d: Any) -> EqualityRows:
    """The connect rows and anchors of the equality rows at the position pass in ``d``."""
    m = lay.model
    rows = np.flatnonzero(d.efc_type[: d.nefc] == _EQ)
    if rows.size != d.nefc or rows.size != lay.nrows:  # pragma: no cover
        raise RuntimeError("constraint rows other than equality rows")
    ids = d.efc_id[rows]
    connect: list[tuple[np.ndarray, int, int, int, int]] = []
    fd = np.ones(rows.size, dtype=bool)
    for e in np.unique(ids):
        r = np.flatnonzero(ids == e)
        if int(m.eq_type[e]) == _CONNECT:
            connect.append(
                (r, int(m.eq_objtype[e]), int(m.eq_obj1id[e]), int(m.eq_obj2id[e]), int(e))
            )
            fd[r] = False
    cs = [c for c in connect if c[1] == _OBJ_SITE]
    site_ids = np.array([[c[2], c[3]] for c in cs], dtype=int).reshape(-1, 2)
    return EqualityRows(
        connect=connect,
        site_ids=site_ids,
        site_rows=np.concatenate([c[0] for c in cs]) if cs else np.zeros(0, int),
        site_bodies=[int(m.site_bodyid[s]) for s in site_ids.ravel()],
        body_conn=[c for c in connect if c[1] != _OBJ_SITE],
        fd_rows=np.flatnonzero(fd),
    )


def _step(lay: Layout, jp: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Minimum-norm Gauss-Newton step (n_p,) of J_p step = -r by the normal equations,
    Cholesky with a floor on the pivots (redundant rows or free internal motions make
    them singular); damped to at most 0.5 (far from the solution)."""
    if lay.nrows >= lay.pdof.size:
        a = jp.T @ jp
        mujoco.mju_cholFactor(a, lay.chol_floor)
        x = np.zeros(lay.pdof.size)
        mujoco.mju_cholSolve(x, a, jp.T @ r)
        step = -x
    else:
        a = jp @ jp.T
        mujoco.mju_cholFactor(a, lay.chol_floor)
        y = np.zeros(lay.nrows)
        mujoco.mju_cholSolve(y, a, np.ascontiguousarray(r))
        step = -(jp.T @ y)
    big = float(np.abs(step).max(initial=0.0))
    if big > 0.5:
        step *= 0.5 / big
    return step


def newton(lay: Layout, d: Any, qa: np.ndarray) -> bool:
    """Position closure at actuated coordinates qa (n,) from the passive coordinates in
    ``d.qpos``; True if it converged (``d`` then holds the assembled position pass)."""
    m = lay.model
    d.qpos[lay.aqpos] = qa
    tol = _TOL * lay.length_scale
    v = np.zeros(m.nv)
    extra = False
    for _ in range(_MAX_ITER):
        mujoco.mj_fwdPosition(m, d)
        if lay.nrows == 0:
            return True
        r = residual(lay, d)
        err = float(np.abs(r).max())
        if not err < 1e3 * lay.length_scale:  # NaN or diverged
            return False
        if extra or err < 1e-4 * tol:  # one step after tol, or at rounding level
            return err < tol
        if err < tol:
            extra = True
        v[lay.pdof] = _step(lay, jacobian(lay, d)[:, lay.pdof], r)
        mujoco.mj_integratePos(m, d.qpos, v, 1.0)
    return False


def assemble(lay: Layout, work: Work, qa: np.ndarray) -> bool:
    """Newton by continuation from the warm start to ``qa`` (n,); updates the warm start
    (True) or restores it (False: the closure failed)."""
    d = work.data
    prev = work.qpos
    qa_prev = prev[lay.aqpos]
    if not np.all(np.isfinite(qa)):
        return False
    delta = qa - qa_prev
    n_sub = max(1, int(np.ceil(np.max(np.abs(delta) * lay.act_scale) / _MAX_STEP)))
    d.qpos[:] = prev
    if n_sub == 1 and work.before is not None:
        # Secant predictor along a trajectory: the passive coordinates move on as they
        # did from the state before (saves about one Newton iteration per state).
        last = qa_prev - work.before[lay.aqpos]
        norm = float(last @ last)
        if norm > 0.0:
            ratio = float(delta @ last) / norm
            if 0.0 < ratio < 2.0:
                vel = np.zeros(lay.model.nv)
                mujoco.mj_differentiatePos(lay.model, vel, 1.0, work.before, prev)
                mujoco.mj_integratePos(lay.model, d.qpos, vel, ratio)
    for k in range(1, n_sub + 1):
        if not newton(lay, d, qa_prev + (k / n_sub) * delta):
            d.qpos[:] = prev
            work.before = None
            return False
    work.before = prev
    work.qpos = d.qpos.copy()
    return True


def _jdot_connect(lay: Layout, d: Any, qvel: np.ndarray, out: np.ndarray) -> None:
    """Exact Jdot qd of the connect rows into ``out``: each is jac(p1, b1) - jac(p2, b2)
    of the two anchor points."""
    m, rows = lay.model, lay.rows
    if rows.site_rows.size:
        pts = d.site_xpos[rows.site_ids.ravel()]
        buf = np.empty((pts.shape[0], 3, m.nv))
        for i, b in enumerate(rows.site_bodies):
            mujoco.mj_jacDot(m, d, buf[i], None, pts[i], b)
        out[rows.site_rows] = ((buf[0::2] - buf[1::2]) @ qvel).ravel()
    jp1 = np.zeros((3, m.nv))
    jp2 = np.zeros((3, m.nv))
    for r, _, b1, b2, e in rows.body_conn:
        p1 = d.xpos[b1] + d.xmat[b1].reshape(3, 3) @ m.eq_data[e, 0:3]
        p2 = d.xpos[b2] + d.xmat[b2].reshape(3, 3) @ m.eq_data[e, 3:6]
        mujoco.mj_jacDot(m, d, jp1, None, p1, b1)
        mujoco.mj_jacDot(m, d, jp2, None, p2, b2)
        out[r] = (jp1 - jp2) @ qvel


def jdot_qd(lay: Layout, d: Any, exact: bool | None = None) -> np.ndarray:
    """Jdot qd (nrows,) of the equality rows at the state in ``d`` (kinematics, com and
    ``mj_comVel`` done): ``mj_jacDot`` for connect rows, central differences of J along
    qd for the others (or for all, ``exact=False``; default ``lay.jdot_exact``)."""
    m = lay.model
    out = np.zeros(lay.nrows)
    qvel = np.array(d.qvel)
    if lay.jdot_exact if exact is None else exact:
        _jdot_connect(lay, d, qvel, out)
        fd_rows = lay.rows.fd_rows
    else:
        fd_rows = np.arange(lay.nrows)
    vmax = float(np.max(np.abs(qvel), initial=0.0))
    if fd_rows.size and vmax > 0.0:
        qpos = np.array(d.qpos)
        h = _FD_STEP / vmax
        jacs = []
        for sign in (1.0, -1.0):
            d.qpos[:] = qpos
            mujoco.mj_integratePos(m, d.qpos, qvel, sign * h)
            mujoco.mj_fwdPosition(m, d)
            jacs.append(jacobian(lay, d).copy())
        out[fd_rows] = ((jacs[0] - jacs[1]) @ qvel / (2.0 * h))[fd_rows]
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
    return out


def velocity_terms(
    lay: Layout, d: Any, qpos: np.ndarray, qvel: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Jdot qd (nrows,) of the equality rows and the tree bias c(q, qd) less the passive
    forces (nv,), N m or N, at one closed state (qpos (nq,), qvel (nv,))."""
    m = lay.model
    d.qpos[:] = qpos
    d.qvel[:] = qvel
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_comVel(m, d)
    gamma = jdot_qd(lay, d)
    bias = np.zeros(m.nv)
    mujoco.mj_rne(m, d, 0, bias)
    mujoco.mj_passive(m, d)
    return gamma, bias - d.qfrc_passive
