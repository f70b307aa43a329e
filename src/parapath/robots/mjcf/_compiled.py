"""The compiled MJCF path: spatial algebra of the model's spanning tree in numba.

Every state of a batch is solved without a MuJoCo call and without the GIL, from the
MjModel's arrays (:class:`.tree.TreeArrays`): forward kinematics of the tree (MuJoCo's
``mj_kinematics`` rules for hinge, slide, ball and free joints), the equality residuals and
Jacobian (``connect`` on bodies or sites, ``joint`` polynomials), the position closure by
Gauss-Newton warm-started along the batch with the reference's continuation and secant
predictor, the velocity and acceleration closure (``Jdot qd`` exact from the bias
accelerations of the anchors), recursive Newton-Euler in world-origin Plücker coordinates,
the passive forces of the file (joint springs, dampers, armature) and the projection on the
actuated joints, ``tau_a = tree_a + G_p^T tree_p``. With free internal motions the passive
accelerations and ``G_p`` minimise the kinetic energy (Gauss), from the composite-rigid-body
mass matrix. This module: the buffers and the position level; the velocity level, the
dynamics and the batch driver are in :mod:`._compiled_dynamics`. Every buffer of a chunk
is allocated once (:class:`Work`). The equations are those of ``docs/mjcf.md``; the
reference is :meth:`.model.MjcfModel.reference_motion` (MuJoCo per state).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ...kernels.numba_jit import jit

# Joint types (mujoco.mjtJoint).
FREE, BALL, SLIDE, HINGE = 0, 1, 2, 3
#: Gauss-Newton: iterations, residual tolerance (times the length scale), largest
#: continuation step of an actuated coordinate (rad, or times the length scale): the
#: reference's values (model.py).
MAX_ITER = 40
TOL = 1e-10
MAX_STEP = 0.1


class Work(NamedTuple):
    """The buffers of one chunk of states (:func:`work`)."""

    xpos: np.ndarray  # (nb, 3) body frames
    xmat: np.ndarray  # (nb, 3, 3)
    xq: np.ndarray  # (nb, 4) body quaternions
    cdof: np.ndarray  # (nv, 6) motion subspaces [angular; linear at the origin]
    res: np.ndarray  # (rows,) equality residuals
    jac: np.ndarray  # (rows, nv) equality Jacobian
    normal: np.ndarray  # (k, k) Newton's normal matrix (k = n_p or rows)
    rhs: np.ndarray  # (k,)
    step: np.ndarray  # (nv,) Newton step, predictor velocity
    target: np.ndarray  # (n,) continuation target
    small: np.ndarray  # (8, 4) quaternions and 3-vectors of the kinematics
    rot: np.ndarray  # (2, 3, 3)
    com: np.ndarray  # (nb, 3) centres of mass
    inertia: np.ndarray  # (nb, 3, 3) inertias about them, world frame
    cvel: np.ndarray  # (nb, 6) spatial velocities
    cacc: np.ndarray  # (nb, 6) spatial accelerations
    frc: np.ndarray  # (nb, 6) spatial forces
    comp: np.ndarray  # (nb, 6, 6) composite inertias
    mass: np.ndarray  # (nv, nv) joint-space mass matrix (internal motions)
    chol: np.ndarray  # (n_p, n_p) factor of J_p^T J_p
    gp: np.ndarray  # (n_p, n) velocity map
    qvel: np.ndarray  # (nv,)
    qacc: np.ndarray  # (nv,)
    zero: np.ndarray  # (nv,) zeros
    tree: np.ndarray  # (nv,) joint forces
    gamma: np.ndarray  # (rows,) Jdot qd
    col: np.ndarray  # (n_p + rows, n + 1) right-hand sides
    v6: np.ndarray  # (3, 6)
    pred: np.ndarray  # (nv,) predictor step
    gram: np.ndarray  # (k, k) Gram matrix of the singularity measure
    eig: np.ndarray  # (2, k) its eigenvalues and the tridiagonal's off-diagonal
    kkt: np.ndarray  # (n_p + rows, n_p + rows) KKT matrix (free internal motions)


@jit()
def work(t):  # pragma: no cover - compiled
    """The buffers of one chunk (see :class:`Work`)."""
    nb, nv, rows, n, npd = t.nbody, t.nv, t.rows, t.adof.shape[0], t.pdof.shape[0]
    k = npd if rows >= npd else rows
    return Work(
        np.zeros((nb, 3)),
        np.zeros((nb, 3, 3)),
        np.zeros((nb, 4)),
        np.zeros((nv, 6)),
        np.zeros(rows),
        np.zeros((rows, nv)),
        np.zeros((k, k)),
        np.zeros(k),
        np.zeros(nv),
        np.zeros(n),
        np.zeros((8, 4)),
        np.zeros((2, 3, 3)),
        np.zeros((nb, 3)),
        np.zeros((nb, 3, 3)),
        np.zeros((nb, 6)),
        np.zeros((nb, 6)),
        np.zeros((nb, 6)),
        np.zeros((nb, 6, 6)),
        np.zeros((nv, nv)),
        np.zeros((npd, npd)),
        np.zeros((npd, n)),
        np.zeros(nv),
        np.zeros(nv),
        np.zeros(nv),
        np.zeros(nv),
        np.zeros(rows),
        np.zeros((npd + rows, n + 1)),
        np.zeros((3, 6)),
        np.zeros(nv),
        np.zeros((k, k)),
        np.zeros((2, k)),
        np.zeros((npd + rows, npd + rows)),
    )


# ------------------------------------------------------------------ small algebra


@jit(inline=True)
def _quat_mul(a, b, out):  # pragma: no cover - compiled
    w = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3]
    x = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2]
    y = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1]
    z = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]
    out[0], out[1], out[2], out[3] = w, x, y, z


@jit(inline=True)
def _normalize4(q):  # pragma: no cover - compiled
    s = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if s < 1e-15:
        q[0], q[1], q[2], q[3] = 1.0, 0.0, 0.0, 0.0
    elif abs(s - 1.0) > 1e-15:  # mju_normalize4: unit quaternions are left as they are
        inv = 1.0 / s
        for k in range(4):
            q[k] *= inv


@jit(inline=True)
def _quat2mat(q, r):  # pragma: no cover - compiled
    w, x, y, z = q[0], q[1], q[2], q[3]
    r[0, 0] = w * w + x * x - y * y - z * z
    r[1, 1] = w * w - x * x + y * y - z * z
    r[2, 2] = w * w - x * x - y * y + z * z
    r[0, 1] = 2.0 * (x * y - w * z)
    r[0, 2] = 2.0 * (x * z + w * y)
    r[1, 0] = 2.0 * (x * y + w * z)
    r[1, 2] = 2.0 * (y * z - w * x)
    r[2, 0] = 2.0 * (x * z - w * y)
    r[2, 1] = 2.0 * (y * z + w * x)


@jit(inline=True)
def _set_motion(cdof, d, r, k, p):  # pragma: no cover - compiled
    """cdof[d] = [w; p x w], w = r[:, k]: a rotation about the axis w through p."""
    w0, w1, w2 = r[0, k], r[1, k], r[2, k]
    cdof[d, 0], cdof[d, 1], cdof[d, 2] = w0, w1, w2
    cdof[d, 3] = p[1] * w2 - p[2] * w1
    cdof[d, 4] = p[2] * w0 - p[0] * w2
    cdof[d, 5] = p[0] * w1 - p[1] * w0


@jit(inline=True)
def _point(xpos, xmat, b, local, out):  # pragma: no cover - compiled
    """out = the world position of the point local (3,) of body b."""
    for k in range(3):
        out[k] = xpos[b, k] + (
            xmat[b, k, 0] * local[0] + xmat[b, k, 1] * local[1] + xmat[b, k, 2] * local[2]
        )


# ------------------------------------------------------------------ position level


@jit()
def kinematics(t, qpos, w):  # pragma: no cover - compiled
    """Body frames w.xpos, w.xmat and motion subspaces w.cdof of qpos (nq,), by
    ``mj_kinematics``'s rules (hinge about its anchor, slide, ball, free)."""
    xpos, xmat, xq, cdof = w.xpos, w.xmat, w.xq, w.cdof
    q, qloc, p, anchor = w.small[0], w.small[1], w.small[2], w.small[3]
    r, axis = w.rot[0], w.rot[1]
    xq[0, 0], xq[0, 1], xq[0, 2], xq[0, 3] = 1.0, 0.0, 0.0, 0.0
    xpos[0] = 0.0
    xmat[0] = 0.0
    for k in range(3):
        xmat[0, k, k] = 1.0
    for b in range(1, t.nbody):
        par = t.body_parent[b]
        j0, nj = t.body_jntadr[b], t.body_jntnum[b]
        if nj > 0 and t.jnt_type[j0] == FREE:
            a, d = t.jnt_qposadr[j0], t.jnt_dofadr[j0]
            for k in range(3):
                xpos[b, k] = qpos[a + k]
            for k in range(4):
                xq[b, k] = qpos[a + 3 + k]
            _normalize4(xq[b])
            _quat2mat(xq[b], xmat[b])
            for k in range(3):
                cdof[d + k] = 0.0
                cdof[d + k, 3 + k] = 1.0
                _set_motion(cdof, d + 3 + k, xmat[b], k, xpos[b])
            continue
        for k in range(3):
            p[k] = xpos[par, k] + (
                xmat[par, k, 0] * t.body_pos[b, 0]
                + xmat[par, k, 1] * t.body_pos[b, 1]
                + xmat[par, k, 2] * t.body_pos[b, 2]
            )
        _quat_mul(xq[par], t.body_quat[b], q)
        for j in range(j0, j0 + nj):
            _quat2mat(q, r)
            jp0, jp1, jp2 = t.jnt_pos[j, 0], t.jnt_pos[j, 1], t.jnt_pos[j, 2]
            ja0, ja1, ja2 = t.jnt_axis[j, 0], t.jnt_axis[j, 1], t.jnt_axis[j, 2]
            for k in range(3):
                anchor[k] = p[k] + r[k, 0] * jp0 + r[k, 1] * jp1 + r[k, 2] * jp2
                axis[k, 0] = r[k, 0] * ja0 + r[k, 1] * ja1 + r[k, 2] * ja2
            a, d, typ = t.jnt_qposadr[j], t.jnt_dofadr[j], t.jnt_type[j]
            if typ == SLIDE:
                dq = qpos[a] - t.qpos0[a]
                for k in range(3):
                    p[k] += axis[k, 0] * dq
                    cdof[d, k] = 0.0
                    cdof[d, 3 + k] = axis[k, 0]
                continue
            if typ == HINGE:
                half = 0.5 * (qpos[a] - t.qpos0[a])
                s = math.sin(half)
                qloc[0], qloc[1], qloc[2], qloc[3] = math.cos(half), ja0 * s, ja1 * s, ja2 * s
                _set_motion(cdof, d, axis, 0, anchor)
            else:  # BALL (the last joint of its body, tree.py)
                for k in range(4):
                    qloc[k] = qpos[a + k]
                _normalize4(qloc)
            _quat_mul(q, qloc, xq[b])
            _normalize4(xq[b])
            q[:] = xq[b]
            _quat2mat(q, r)
            for k in range(3):
                p[k] = anchor[k] - (r[k, 0] * jp0 + r[k, 1] * jp1 + r[k, 2] * jp2)
            if typ == BALL:
                for k in range(3):
                    _set_motion(cdof, d + k, r, k, anchor)
        xq[b] = q
        _normalize4(xq[b])
        _quat2mat(xq[b], xmat[b])
        for k in range(3):
            xpos[b, k] = p[k]


@jit(inline=True)
def _add_point_jac(t, cdof, b, p, sign, jac, row):  # pragma: no cover - compiled
    """jac[row:row+3] += sign * translational Jacobian of the point p fixed on body b."""
    while b > 0:
        d0 = t.body_dofadr[b]
        for d in range(d0, d0 + t.body_dofnum[b]):
            jac[row, d] += sign * (cdof[d, 3] + cdof[d, 1] * p[2] - cdof[d, 2] * p[1])
            jac[row + 1, d] += sign * (cdof[d, 4] + cdof[d, 2] * p[0] - cdof[d, 0] * p[2])
            jac[row + 2, d] += sign * (cdof[d, 5] + cdof[d, 0] * p[1] - cdof[d, 1] * p[0])
        b = t.body_parent[b]


@jit()
def constraints(t, qpos, w):  # pragma: no cover - compiled
    """Equality residuals w.res (rows,) and Jacobian w.jac (rows, nv) at the kinematics
    in w: connect rows p1 - p2 (MuJoCo's efc_pos, efc_J), then joint rows."""
    res, jac = w.res, w.jac
    p1, p2 = w.small[4], w.small[5]
    jac[:, :] = 0.0
    for e in range(t.conn_body.shape[0]):
        b1, b2 = t.conn_body[e, 0], t.conn_body[e, 1]
        _point(w.xpos, w.xmat, b1, t.conn_anchor[e, :3], p1)
        _point(w.xpos, w.xmat, b2, t.conn_anchor[e, 3:], p2)
        row = 3 * e
        for k in range(3):
            res[row + k] = p1[k] - p2[k]
        _add_point_jac(t, w.cdof, b1, p1, 1.0, jac, row)
        _add_point_jac(t, w.cdof, b2, p2, -1.0, jac, row)
    row = 3 * t.conn_body.shape[0]
    for e in range(t.jeq_adr.shape[0]):
        a1, d1 = t.jeq_adr[e, 0], t.jeq_adr[e, 1]
        a2, d2 = t.jeq_adr[e, 2], t.jeq_adr[e, 3]
        c = t.jeq_coef[e]
        jac[row + e, d1] = 1.0
        if a2 >= 0:
            x = qpos[a2] - t.qpos0[a2]
            deriv = c[1] + x * (2.0 * c[2] + x * (3.0 * c[3] + x * 4.0 * c[4]))
            value = c[0] + x * (c[1] + x * (c[2] + x * (c[3] + x * c[4])))
            res[row + e] = qpos[a1] - t.qpos0[a1] - value
            jac[row + e, d2] -= deriv
        else:
            res[row + e] = qpos[a1] - t.qpos0[a1] - c[0]


@jit(inline=True)
def _quat_integrate(qpos, a, vel, d, scale, tmp):  # pragma: no cover - compiled
    """qpos[a:a+4] = normalise(q) * exp(scale * vel[d:d+3] / 2) (``mju_quatIntegrate``)."""
    v0, v1, v2 = vel[d], vel[d + 1], vel[d + 2]
    norm = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    q, rot = tmp[6], tmp[7]
    for k in range(4):
        q[k] = qpos[a + k]
    _normalize4(q)
    if norm < 1e-15:
        rot[0], rot[1], rot[2], rot[3] = 1.0, 0.0, 0.0, 0.0
    else:
        ang = scale * norm
        s = math.sin(0.5 * ang) / norm
        rot[0], rot[1], rot[2], rot[3] = math.cos(0.5 * ang), v0 * s, v1 * s, v2 * s
    _quat_mul(q, rot, qpos[a : a + 4])


@jit()
def integrate_pos(t, qpos, vel, scale, tmp):  # pragma: no cover - compiled
    """qpos += vel * scale on the joints' manifolds (``mj_integratePos``)."""
    for j in range(t.jnt_type.shape[0]):
        a, d, typ = t.jnt_qposadr[j], t.jnt_dofadr[j], t.jnt_type[j]
        if typ == FREE:
            for k in range(3):
                qpos[a + k] += scale * vel[d + k]
            _quat_integrate(qpos, a + 3, vel, d + 3, scale, tmp)
        elif typ == BALL:
            _quat_integrate(qpos, a, vel, d, scale, tmp)
        else:
            qpos[a] += scale * vel[d]


@jit(inline=True)
def _quat_diff(q1, a, q2, vel, d, tmp):  # pragma: no cover - compiled
    """vel[d:d+3] = the rotation vector of conj(q1) q2 (``mju_subQuat``), q at a."""
    neg, dif = tmp[6], tmp[7]
    neg[0] = q1[a]
    for k in range(1, 4):
        neg[k] = -q1[a + k]
    _quat_mul(neg, q2[a : a + 4], dif)
    s = math.sqrt(dif[1] * dif[1] + dif[2] * dif[2] + dif[3] * dif[3])
    if s < 1e-15:
        vel[d], vel[d + 1], vel[d + 2] = 0.0, 0.0, 0.0
        return
    speed = 2.0 * math.atan2(s, dif[0])
    if speed > math.pi:
        speed -= 2.0 * math.pi
    for k in range(3):
        vel[d + k] = dif[1 + k] / s * speed


@jit()
def differentiate_pos(t, q1, q2, vel, tmp):  # pragma: no cover - compiled
    """vel = q2 - q1 on the joints' manifolds (``mj_differentiatePos``, dt = 1)."""
    for j in range(t.jnt_type.shape[0]):
        a, d, typ = t.jnt_qposadr[j], t.jnt_dofadr[j], t.jnt_type[j]
        if typ == FREE:
            for k in range(3):
                vel[d + k] = q2[a + k] - q1[a + k]
            _quat_diff(q1, a + 3, q2, vel, d + 3, tmp)
        elif typ == BALL:
            _quat_diff(q1, a, q2, vel, d, tmp)
        else:
            vel[d] = q2[a] - q1[a]


# The loops below keep every sum in the order of the textbook loops (so the results are
# the same to the last bit, fastmath off) but run the innermost loop over independent
# outputs: the additions of different entries overlap instead of waiting on one chain.


@jit()
def chol_factor(a, floor):  # pragma: no cover - compiled
    """In-place lower Cholesky factor of a (k, k), pivots below floor set to it
    (``mju_cholFactor``)."""
    n = a.shape[0]
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= a[j, k] * a[j, k]
        if s < floor:
            s = floor
        a[j, j] = math.sqrt(s)
        inv = 1.0 / a[j, j]
        for k in range(j):
            ajk = a[j, k]
            for i in range(j + 1, n):
                a[i, j] -= a[i, k] * ajk
        for i in range(j + 1, n):
            a[i, j] *= inv


@jit()
def chol_solve(a, b, col):  # pragma: no cover - compiled
    """Solve L L^T x = b[:, col] in place, L (k, k) from :func:`chol_factor`."""
    n = a.shape[0]
    for k in range(n):  # L y = b, by columns of L
        b[k, col] /= a[k, k]
        x = b[k, col]
        for i in range(k + 1, n):
            b[i, col] -= a[i, k] * x
    for k in range(n - 1, -1, -1):  # L^T x = y, by rows of L
        b[k, col] /= a[k, k]
        x = b[k, col]
        for i in range(k):
            b[i, col] -= a[k, i] * x


@jit()
def _normal_matrix(t, jac, out, tall):  # pragma: no cover - compiled
    """out = J_p^T J_p (tall) or J_p J_p^T, of the passive columns of jac."""
    pdof = t.pdof
    rows, npd = jac.shape[0], pdof.shape[0]
    out[:, :] = 0.0
    if tall:
        for r in range(rows):
            for i in range(npd):
                a = jac[r, pdof[i]]
                for j in range(i + 1):
                    out[i, j] += a * jac[r, pdof[j]]
        size = npd
    else:
        for c in range(npd):
            for i in range(rows):
                a = jac[i, pdof[c]]
                for j in range(i + 1):
                    out[i, j] += a * jac[j, pdof[c]]
        size = rows
    for i in range(size):
        for j in range(i):
            out[j, i] = out[i, j]


@jit()
def passive_transpose_times(t, jac, src, k, dst):  # pragma: no cover - compiled
    """dst[:n_p] = J_p^T src[:rows, k]: the passive columns of jac (rows, nv) times a
    column of src."""
    pdof = t.pdof
    npd = pdof.shape[0]
    for i in range(npd):
        dst[i] = 0.0
    for r in range(jac.shape[0]):
        x = src[r, k]
        for i in range(npd):
            dst[i] += jac[r, pdof[i]] * x


@jit()
def newton(t, qpos, qa, w):  # pragma: no cover - compiled
    """Position closure at actuated coordinates qa (n,) from the passive coordinates in
    qpos, in place; True if converged (w then holds the kinematics and Jacobian of it)."""
    for k in range(t.aqpos.shape[0]):
        qpos[t.aqpos[k]] = qa[k]
    tol = TOL * t.length_scale
    pdof, res, jac, v, rhs = t.pdof, w.res, w.jac, w.step, w.col
    npd, rows = pdof.shape[0], res.shape[0]
    tall = rows >= npd
    v[:] = 0.0
    extra = False
    for _ in range(MAX_ITER):
        kinematics(t, qpos, w)
        constraints(t, qpos, w)
        if rows == 0:
            return True
        err = 0.0
        for r in range(rows):
            err = max(err, abs(res[r]))
        if not err < 1e3 * t.length_scale:  # NaN or diverged
            return False
        if extra or err < 1e-4 * tol:
            return err < tol
        if err < tol:
            extra = True
        # Minimum-norm Gauss-Newton step by the normal equations, Cholesky with a floor
        # on the pivots (redundant rows, free internal motions), as the reference.
        _normal_matrix(t, jac, w.normal, tall)
        chol_factor(w.normal, t.chol_floor)
        if tall:
            for r in range(rows):
                rhs[r, 1] = res[r]
            passive_transpose_times(t, jac, rhs, 1, w.pred)
            for i in range(npd):
                rhs[i, 0] = w.pred[i]
            chol_solve(w.normal, rhs, 0)
            for i in range(npd):
                v[pdof[i]] = -rhs[i, 0]
        else:
            for r in range(rows):
                rhs[r, 0] = res[r]
            chol_solve(w.normal, rhs, 0)
            passive_transpose_times(t, jac, rhs, 0, w.pred)
            for c in range(npd):
                v[pdof[c]] = -w.pred[c]
        big = 0.0
        for c in range(npd):
            big = max(big, abs(v[pdof[c]]))
        if big > 0.5:  # damp large steps (far from the solution)
            for c in range(npd):
                v[pdof[c]] *= 0.5 / big
        integrate_pos(t, qpos, v, 1.0, w.small)
    return False


@jit()
def _second_order_predictor(t, prev, before, qa, ratio, w):  # pragma: no cover - compiled
    """w.pred (nv,) = the passive step from prev to the actuated qa (n,) to second order:
    the tangent G_p dqa (w.gp: G_p of prev) and the curvature term seen from the state
    before, ``ratio^2 (before - prev + G_p (prev_a - before_a))`` (ratio: dqa over the last
    actuated step). Its error is third order in the step where the secant's is second: the
    first residual drops from ~3e-5 to ~1e-7 of the length scale on CaPaMan's trajectories."""
    pdof, aqpos, gp, n = t.pdof, t.aqpos, w.gp, qa.shape[0]
    w.pred[:] = 0.0
    r2 = ratio * ratio
    for i in range(pdof.shape[0]):
        curv = -w.step[pdof[i]]
        tangent = 0.0
        for a in range(n):
            curv += gp[i, a] * (prev[aqpos[a]] - before[aqpos[a]])
            tangent += gp[i, a] * (qa[a] - prev[aqpos[a]])
        w.pred[pdof[i]] = tangent + r2 * curv


@jit()
def assemble(t, prev, before, has_before, qa, qpos, w):  # pragma: no cover - compiled
    """Newton by continuation from the warm start prev (nq,) to qa (n,), with a predictor
    from ``before`` along a trajectory (has_before: before and prev are consecutive solved
    states and w.gp holds G_p of prev, as :func:`._compiled_dynamics.motion_batch` leaves
    them); qpos (nq,) gets the result."""
    n = qa.shape[0]
    for k in range(n):
        if not np.isfinite(qa[k]):
            return False
    big = 0.0
    for k in range(n):
        big = max(big, abs(qa[k] - prev[t.aqpos[k]]) * t.act_scale[k])
    n_sub = max(1, math.ceil(big / MAX_STEP))
    qpos[:] = prev
    if n_sub == 1 and has_before:
        norm = 0.0
        dot = 0.0
        for k in range(n):
            last = prev[t.aqpos[k]] - before[t.aqpos[k]]
            norm += last * last
            dot += (qa[k] - prev[t.aqpos[k]]) * last
        if norm > 0.0:
            ratio = dot / norm
            if 0.0 < ratio < 2.0:
                differentiate_pos(t, before, prev, w.step, w.small)
                if t.n_internal > 0:
                    # Secant predictor: the passive coordinates move on as from the state
                    # before (free internal motions: the reference's path among the
                    # solutions).
                    integrate_pos(t, qpos, w.step, ratio, w.small)
                else:
                    _second_order_predictor(t, prev, before, qa, ratio, w)
                    integrate_pos(t, qpos, w.pred, 1.0, w.small)
    for s in range(1, n_sub + 1):
        for k in range(n):
            q0 = prev[t.aqpos[k]]
            w.target[k] = q0 + (s / n_sub) * (qa[k] - q0)
        if not newton(t, qpos, w.target, w):
            return False
    return True
