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
mass matrix. Chunks of a batch run on numba's threads (``prange``), each from the home
assembly, as the reference's thread chunks do; every buffer of a chunk is allocated once
(:class:`Work`). The equations are those of ``docs/mjcf.md``; the reference is
:meth:`.model.MjcfModel.motion` (MuJoCo per state).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ...kernels.numba_jit import jit, prange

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
    else:
        for k in range(4):
            q[k] /= s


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
        for i in range(j + 1, n):
            s = a[i, j]
            for k in range(j):
                s -= a[i, k] * a[j, k]
            a[i, j] = s * inv


@jit()
def chol_solve(a, b, col):  # pragma: no cover - compiled
    """Solve L L^T x = b[:, col] in place, L (k, k) from :func:`chol_factor`."""
    n = a.shape[0]
    for i in range(n):
        s = b[i, col]
        for k in range(i):
            s -= a[i, k] * b[k, col]
        b[i, col] = s / a[i, i]
    for i in range(n - 1, -1, -1):
        s = b[i, col]
        for k in range(i + 1, n):
            s -= a[k, i] * b[k, col]
        b[i, col] = s / a[i, i]


@jit()
def _normal_matrix(t, jac, out, tall):  # pragma: no cover - compiled
    """out = J_p^T J_p (tall) or J_p J_p^T, of the passive columns of jac."""
    pdof = t.pdof
    rows, npd = jac.shape[0], pdof.shape[0]
    if tall:
        for i in range(npd):
            for j in range(i + 1):
                s = 0.0
                for r in range(rows):
                    s += jac[r, pdof[i]] * jac[r, pdof[j]]
                out[i, j] = s
                out[j, i] = s
    else:
        for i in range(rows):
            for j in range(i + 1):
                s = 0.0
                for c in range(npd):
                    s += jac[i, pdof[c]] * jac[j, pdof[c]]
                out[i, j] = s
                out[j, i] = s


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
            for i in range(npd):
                s = 0.0
                for r in range(rows):
                    s += jac[r, pdof[i]] * res[r]
                rhs[i, 0] = s
            chol_solve(w.normal, rhs, 0)
            for i in range(npd):
                v[pdof[i]] = -rhs[i, 0]
        else:
            for r in range(rows):
                rhs[r, 0] = res[r]
            chol_solve(w.normal, rhs, 0)
            for c in range(npd):
                s = 0.0
                for r in range(rows):
                    s += jac[r, pdof[c]] * rhs[r, 0]
                v[pdof[c]] = -s
        big = 0.0
        for c in range(npd):
            big = max(big, abs(v[pdof[c]]))
        if big > 0.5:  # damp large steps (far from the solution)
            for c in range(npd):
                v[pdof[c]] *= 0.5 / big
        integrate_pos(t, qpos, v, 1.0, w.small)
    return False


@jit()
def assemble(t, prev, before, has_before, qa, qpos, w):  # pragma: no cover - compiled
    """Newton by continuation from the warm start prev (nq,) to qa (n,), with the secant
    predictor from ``before`` along a trajectory; qpos (nq,) gets the result."""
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
        # Secant predictor: the passive coordinates move on as from the state before.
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
                integrate_pos(t, qpos, w.step, ratio, w.small)
    for s in range(1, n_sub + 1):
        for k in range(n):
            q0 = prev[t.aqpos[k]]
            w.target[k] = q0 + (s / n_sub) * (qa[k] - q0)
        if not newton(t, qpos, w.target, w):
            return False
    return True


# ------------------------------------------------------------------ velocity level


@jit(inline=True)
def _cross_motion(v, s, d, out, scale):  # pragma: no cover - compiled
    """out += scale * (v x s[d]) of motion vectors [angular; linear]."""
    out[0] += scale * (v[1] * s[d, 2] - v[2] * s[d, 1])
    out[1] += scale * (v[2] * s[d, 0] - v[0] * s[d, 2])
    out[2] += scale * (v[0] * s[d, 1] - v[1] * s[d, 0])
    out[3] += scale * (v[1] * s[d, 5] - v[2] * s[d, 4] + v[4] * s[d, 2] - v[5] * s[d, 1])
    out[4] += scale * (v[2] * s[d, 3] - v[0] * s[d, 5] + v[5] * s[d, 0] - v[3] * s[d, 2])
    out[5] += scale * (v[0] * s[d, 4] - v[1] * s[d, 3] + v[3] * s[d, 1] - v[4] * s[d, 0])


@jit()
def propagate(t, w, qvel, qacc, gravity):  # pragma: no cover - compiled
    """Body velocities w.cvel and accelerations w.cacc (nb, 6) (world-origin spatial
    vectors) of qvel, qacc (nv,), the world accelerating at -gravity when asked. The axes
    of a ball joint (and of a free joint's rotation) are fixed in the child: their velocity
    product uses the body's velocity before the joint (``mj_comVel``)."""
    cdof, cvel, cacc, v0 = w.cdof, w.cvel, w.cacc, w.v6[0]
    cvel[0] = 0.0
    cacc[0] = 0.0
    if gravity:
        for k in range(3):
            cacc[0, 3 + k] = -t.gravity[k]
    for b in range(1, t.nbody):
        par = t.body_parent[b]
        for i in range(6):
            cvel[b, i] = cvel[par, i]
            cacc[b, i] = cacc[par, i]
        for j in range(t.body_jntadr[b], t.body_jntadr[b] + t.body_jntnum[b]):
            d, typ = t.jnt_dofadr[j], t.jnt_type[j]
            if typ == FREE:
                for k in range(3):
                    cvel[b, 3 + k] += qvel[d + k]
                    cacc[b, 3 + k] += qacc[d + k]
                d += 3
            width = 3 if typ in (FREE, BALL) else 1
            for i in range(6):
                v0[i] = cvel[b, i]
            for k in range(d, d + width):
                _cross_motion(v0, cdof, k, cacc[b], qvel[k])
                for i in range(6):
                    cacc[b, i] += cdof[k, i] * qacc[k]
            for k in range(d, d + width):
                for i in range(6):
                    cvel[b, i] += cdof[k, i] * qvel[k]


@jit(inline=True)
def _point_acc(cvel, cacc, b, p, out, sign):  # pragma: no cover - compiled
    """out += sign * the acceleration (3,) of the point p fixed on body b."""
    w0, w1, w2 = cvel[b, 0], cvel[b, 1], cvel[b, 2]
    vp0 = cvel[b, 3] + w1 * p[2] - w2 * p[1]
    vp1 = cvel[b, 4] + w2 * p[0] - w0 * p[2]
    vp2 = cvel[b, 5] + w0 * p[1] - w1 * p[0]
    al0, al1, al2 = cacc[b, 0], cacc[b, 1], cacc[b, 2]
    out[0] += sign * (cacc[b, 3] + al1 * p[2] - al2 * p[1] + w1 * vp2 - w2 * vp1)
    out[1] += sign * (cacc[b, 4] + al2 * p[0] - al0 * p[2] + w2 * vp0 - w0 * vp2)
    out[2] += sign * (cacc[b, 5] + al0 * p[1] - al1 * p[0] + w0 * vp1 - w1 * vp0)


@jit()
def jdot_qd(t, qpos, qvel, w):  # pragma: no cover - compiled
    """Jdot qd w.gamma (rows,) of the equality rows: the anchors' relative acceleration
    at zero qacc (w.cacc of :func:`propagate` without gravity) and the joint polynomials'
    second derivative."""
    p, gamma = w.small[4], w.gamma
    for e in range(t.conn_body.shape[0]):
        g = gamma[3 * e : 3 * e + 3]
        g[:] = 0.0
        b1, b2 = t.conn_body[e, 0], t.conn_body[e, 1]
        _point(w.xpos, w.xmat, b1, t.conn_anchor[e, :3], p)
        _point_acc(w.cvel, w.cacc, b1, p, g, 1.0)
        _point(w.xpos, w.xmat, b2, t.conn_anchor[e, 3:], p)
        _point_acc(w.cvel, w.cacc, b2, p, g, -1.0)
    row = 3 * t.conn_body.shape[0]
    for e in range(t.jeq_adr.shape[0]):
        a2, d2 = t.jeq_adr[e, 2], t.jeq_adr[e, 3]
        gamma[row + e] = 0.0
        if a2 >= 0:
            c = t.jeq_coef[e]
            x = qpos[a2] - t.qpos0[a2]
            curv = 2.0 * c[2] + x * (6.0 * c[3] + x * 12.0 * c[4])
            gamma[row + e] = -curv * qvel[d2] * qvel[d2]


# ------------------------------------------------------------------ dynamics


@jit()
def body_inertia(t, w):  # pragma: no cover - compiled
    """Centres of mass w.com (nb, 3) and inertias about them w.inertia (nb, 3, 3), world."""
    xmat, r = w.xmat, w.rot[0]
    for b in range(1, t.nbody):
        _point(w.xpos, xmat, b, t.body_ipos[b], w.com[b])
        ri = t.body_imat[b]
        for i in range(3):
            for j in range(3):
                r[i, j] = (
                    xmat[b, i, 0] * ri[0, j] + xmat[b, i, 1] * ri[1, j] + xmat[b, i, 2] * ri[2, j]
                )
        for i in range(3):
            for j in range(i + 1):
                s = 0.0
                for k in range(3):
                    s += r[i, k] * t.body_inertia[b, k] * r[j, k]
                w.inertia[b, i, j] = s
                w.inertia[b, j, i] = s


@jit(inline=True)
def _momentum(m, c, ic, x, out):  # pragma: no cover - compiled
    """out = I x: the spatial momentum [angular about the origin; linear] (6,) of a rigid
    body (mass m, centre c, inertia ic about c) moving with x = [w; v at origin]."""
    w0, w1, w2 = x[0], x[1], x[2]
    h0 = m * (x[3] + w1 * c[2] - w2 * c[1])
    h1 = m * (x[4] + w2 * c[0] - w0 * c[2])
    h2 = m * (x[5] + w0 * c[1] - w1 * c[0])
    for i in range(3):
        out[i] = ic[i, 0] * w0 + ic[i, 1] * w1 + ic[i, 2] * w2
    out[0] += c[1] * h2 - c[2] * h1
    out[1] += c[2] * h0 - c[0] * h2
    out[2] += c[0] * h1 - c[1] * h0
    out[3], out[4], out[5] = h0, h1, h2


@jit()
def rne(t, qpos, qvel, qacc, w, tree):  # pragma: no cover - compiled
    """Joint forces tree (nv,) = M(q) qacc + c(q, qvel) + g(q) - passive forces of the file
    (springs, dampers; armature in M): recursive Newton-Euler, world-origin coordinates,
    at the kinematics and w.com, w.inertia in w."""
    propagate(t, w, qvel, qacc, True)
    cvel, cacc, frc, hv, cdof = w.cvel, w.cacc, w.frc, w.v6[1], w.cdof
    for b in range(1, t.nbody):
        _momentum(t.body_mass[b], w.com[b], w.inertia[b], cacc[b], frc[b])
        _momentum(t.body_mass[b], w.com[b], w.inertia[b], cvel[b], hv)
        w0, w1, w2, v0, v1, v2 = (
            cvel[b, 0],
            cvel[b, 1],
            cvel[b, 2],
            cvel[b, 3],
            cvel[b, 4],
            cvel[b, 5],
        )
        frc[b, 0] += w1 * hv[2] - w2 * hv[1] + v1 * hv[5] - v2 * hv[4]
        frc[b, 1] += w2 * hv[0] - w0 * hv[2] + v2 * hv[3] - v0 * hv[5]
        frc[b, 2] += w0 * hv[1] - w1 * hv[0] + v0 * hv[4] - v1 * hv[3]
        frc[b, 3] += w1 * hv[5] - w2 * hv[4]
        frc[b, 4] += w2 * hv[3] - w0 * hv[5]
        frc[b, 5] += w0 * hv[4] - w1 * hv[3]
    for b in range(t.nbody - 1, 0, -1):
        par = t.body_parent[b]
        if par > 0:
            for i in range(6):
                frc[par, i] += frc[b, i]
        for d in range(t.body_dofadr[b], t.body_dofadr[b] + t.body_dofnum[b]):
            s = 0.0
            for i in range(6):
                s += cdof[d, i] * frc[b, i]
            tree[d] = s + t.dof_armature[d] * qacc[d] + t.dof_damping[d] * qvel[d]
    for j in range(t.jnt_type.shape[0]):
        k = t.jnt_stiffness[j]
        if k != 0.0:  # hinge and slide only (tree.py)
            a = t.jnt_qposadr[j]
            tree[t.jnt_dofadr[j]] += k * (qpos[a] - t.qpos_spring[a])


@jit()
def mass_matrix(t, w):  # pragma: no cover - compiled
    """Joint-space mass matrix w.mass (nv, nv) with armature: composite rigid bodies."""
    comp, cdof, mass, f = w.comp, w.cdof, w.mass, w.v6[2]
    for b in range(1, t.nbody):
        m, c, ic = t.body_mass[b], w.com[b], w.inertia[b]
        cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2]
        comp[b] = 0.0
        for i in range(3):
            for j in range(3):
                comp[b, i, j] = ic[i, j] - m * c[i] * c[j]
            comp[b, i, i] += m * cc
            comp[b, 3 + i, 3 + i] = m
        # m [c]x in the upper right block, its transpose in the lower left
        comp[b, 0, 4], comp[b, 0, 5] = -m * c[2], m * c[1]
        comp[b, 1, 3], comp[b, 1, 5] = m * c[2], -m * c[0]
        comp[b, 2, 3], comp[b, 2, 4] = -m * c[1], m * c[0]
        for i in range(3):
            for j in range(3):
                comp[b, 3 + i, j] = comp[b, j, 3 + i]
    for b in range(t.nbody - 1, 0, -1):
        par = t.body_parent[b]
        if par > 0:
            comp[par] += comp[b]
    mass[:, :] = 0.0
    for b in range(1, t.nbody):
        d0 = t.body_dofadr[b]
        for i in range(d0, d0 + t.body_dofnum[b]):
            for r in range(6):
                s = 0.0
                for k in range(6):
                    s += comp[b, r, k] * cdof[i, k]
                f[r] = s
            bb = b
            while bb > 0:
                e0 = t.body_dofadr[bb]
                for j in range(e0, e0 + t.body_dofnum[bb]):
                    if bb == b and j > i:
                        continue
                    s = 0.0
                    for k in range(6):
                        s += cdof[j, k] * f[k]
                    mass[i, j] = s
                    mass[j, i] = s
                bb = t.body_parent[bb]
        for i in range(d0, d0 + t.body_dofnum[b]):
            mass[i, i] += t.dof_armature[i]


@jit()
def _kkt_solve(t, jac, mass, rhs, k):  # pragma: no cover - compiled
    """Columns 0..k-1 of rhs (n_p + ..., ...): on entry -lin (n_p rows) then c (rows),
    on return x (n_p rows) minimising x^T M_pp x / 2 + lin^T x on J_p x = c (Gauss, the
    reference's KKT system with its regularisation)."""
    pdof = t.pdof
    npd, rows = pdof.shape[0], jac.shape[0]
    size = npd + rows
    kkt = np.zeros((size, size))
    trm = 0.0
    scale = 0.0
    for i in range(npd):
        trm += mass[pdof[i], pdof[i]]
        for j in range(npd):
            kkt[i, j] = mass[pdof[i], pdof[j]]
        for r in range(rows):
            kkt[i, npd + r] = jac[r, pdof[i]]
            kkt[npd + r, i] = jac[r, pdof[i]]
            scale += jac[r, pdof[i]] * jac[r, pdof[i]]
    scale /= max(trm, 1e-300)
    for r in range(rows):
        kkt[npd + r, npd + r] = -1e-16 * scale
    sol = np.linalg.solve(kkt, np.ascontiguousarray(rhs[:size, :k]))
    rhs[:npd, :k] = sol[:npd]


@jit()
def _lsq_solve(t, w, k):  # pragma: no cover - compiled
    """Columns 0..k-1 of w.col: on entry c (rows), on return the least-squares passive
    solution x (n_p) of J_p x = c, by the factor w.chol of J_p^T J_p (regularised)."""
    pdof, jac, col = t.pdof, w.jac, w.col
    npd, rows = pdof.shape[0], jac.shape[0]
    for j in range(k):
        for i in range(npd):
            s = 0.0
            for r in range(rows):
                s += jac[r, pdof[i]] * col[r, j]
            w.step[i] = s
        for i in range(npd):
            col[i, j] = w.step[i]
        chol_solve(w.chol, col, j)


@jit()
def singularity(t, jac):  # pragma: no cover - compiled
    """sigma_r / sigma_1 of the scaled passive block J_p diag(1/L or 1) (r: t.rank), from
    the eigenvalues of its smaller Gram matrix (LAPACK's symmetric solver is four times
    faster than its SVD here; the ratio s is then exact to about eps / (2 s))."""
    if t.rank == 0:
        return 1.0
    pdof = t.pdof
    rows, npd = jac.shape[0], pdof.shape[0]
    jp = np.empty((rows, npd))
    for r in range(rows):
        for i in range(npd):
            jp[r, i] = jac[r, pdof[i]] * t.col_scale[pdof[i]]
    gram = jp.T @ jp if rows >= npd else jp @ jp.T
    lam = np.linalg.eigvalsh(gram)
    size = lam.shape[0]
    top = lam[size - 1]
    out = math.sqrt(max(lam[size - t.rank], 0.0) / top) if top > 0.0 else 0.0
    return min(max(out, 0.0), 1.0)


@jit()
def state_dynamics(t, qpos, qd, qdd, w, tau):  # pragma: no cover - compiled
    """Velocity and acceleration closure and the actuated efforts tau (n,) at the
    assembled qpos (kinematics and Jacobian of it in w), actuated rates qd, qdd (n,)."""
    n, rows = t.adof.shape[0], t.rows
    adof, pdof, jac, col = t.adof, t.pdof, w.jac, w.col
    npd = pdof.shape[0]
    internal = t.n_internal > 0
    body_inertia(t, w)
    # G_p = dqd_p/dqd_a: J_p G_p = -J_a (kinetic energy minimal along internal motions)
    if internal:
        mass_matrix(t, w)
        for a in range(n):
            for i in range(npd):
                col[i, a] = -w.mass[pdof[i], adof[a]]
            for r in range(rows):
                col[npd + r, a] = -jac[r, adof[a]]
        _kkt_solve(t, jac, w.mass, col, n)
    else:
        _normal_matrix(t, jac, w.chol, True)
        tr = 0.0
        for i in range(npd):
            tr += w.chol[i, i]
        reg = 1e-16 * tr / max(npd, 1) + 1e-300
        for i in range(npd):
            w.chol[i, i] += reg
        chol_factor(w.chol, 0.0)
        for a in range(n):
            for r in range(rows):
                col[r, a] = -jac[r, adof[a]]
        _lsq_solve(t, w, n)
    gp, qvel, qacc = w.gp, w.qvel, w.qacc
    for i in range(npd):
        for a in range(n):
            gp[i, a] = col[i, a]
    for a in range(n):
        qvel[adof[a]] = qd[a]
        qacc[adof[a]] = qdd[a]
    for i in range(npd):
        s = 0.0
        for a in range(n):
            s += gp[i, a] * qd[a]
        qvel[pdof[i]] = s
    # J_p qdd_p = -J_a qdd_a - Jdot qd (internal motions: Gauss's least constraint)
    propagate(t, w, qvel, w.zero, False)
    jdot_qd(t, qpos, qvel, w)
    if internal:
        rne(t, qpos, qvel, w.zero, w, w.tree)  # the bias c + g - passive
        for i in range(npd):
            s = w.tree[pdof[i]]
            for a in range(n):
                s += w.mass[pdof[i], adof[a]] * qdd[a]
            col[i, 0] = -s
    for r in range(rows):
        s = w.gamma[r]
        for a in range(n):
            s += jac[r, adof[a]] * qdd[a]
        col[(npd if internal else 0) + r, 0] = -s
    if internal:
        _kkt_solve(t, jac, w.mass, col, 1)
    else:
        _lsq_solve(t, w, 1)
    for i in range(npd):
        qacc[pdof[i]] = col[i, 0]
    rne(t, qpos, qvel, qacc, w, w.tree)
    for a in range(n):
        s = w.tree[adof[a]]
        for i in range(npd):
            s += gp[i, a] * w.tree[pdof[i]]
        tau[a] = s


@jit(parallel=True, nogil=True)
def motion_batch(
    t, home, qa, qd, qdd, bounds, want_sing, tau, ok, qpos_out, sing
):  # pragma: no cover
    """Closure and efforts of states qa, qd, qdd (M, n) in chunks bounds (c + 1,), each
    chunk in order from the home assembly (nq,): tau (M, n), ok (M,), the assembled
    qpos_out (M, nq) and, with want_sing, the singularity measure sing (M,)."""
    for ch in prange(bounds.shape[0] - 1):
        w = work(t)
        prev = home.copy()
        before = home.copy()
        qpos = home.copy()
        has_before = False
        for i in range(bounds[ch], bounds[ch + 1]):
            if assemble(t, prev, before, has_before, qa[i], qpos, w):
                before[:] = prev
                has_before = True
                prev[:] = qpos
                ok[i] = True
                qpos_out[i] = qpos
                state_dynamics(t, qpos, qd[i], qdd[i], w, tau[i])
                if want_sing:
                    sing[i] = singularity(t, w.jac)
            else:
                has_before = False
                ok[i] = False
                tau[i] = np.nan
                qpos_out[i] = np.nan
                sing[i] = 0.0
