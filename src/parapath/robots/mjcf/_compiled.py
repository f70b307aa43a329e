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
assembly, as the reference's thread chunks do. The equations are those of
``docs/mjcf.md``; the reference is :meth:`.model.MjcfModel.motion` (MuJoCo per state).
"""

from __future__ import annotations

import math

import numpy as np

from ...kernels.numba_jit import jit, prange

# Joint types (mujoco.mjtJoint) and equality kinds of the compiled rows.
FREE, BALL, SLIDE, HINGE = 0, 1, 2, 3
#: Gauss-Newton: iterations, residual tolerance (times the length scale), largest
#: continuation step of an actuated coordinate (rad, or times the length scale): the
#: reference's values (model.py).
MAX_ITER = 40
TOL = 1e-10
MAX_STEP = 0.1


@jit()
def _quat_mul(a, b, out):  # pragma: no cover - compiled
    w = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3]
    x = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2]
    y = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1]
    z = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]
    out[0], out[1], out[2], out[3] = w, x, y, z


@jit()
def _normalize4(q):  # pragma: no cover - compiled
    s = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if s < 1e-15:
        q[0], q[1], q[2], q[3] = 1.0, 0.0, 0.0, 0.0
    else:
        for k in range(4):
            q[k] /= s


@jit()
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


@jit()
def _axis_angle(axis, angle, out):  # pragma: no cover - compiled
    s = math.sin(0.5 * angle)
    out[0] = math.cos(0.5 * angle)
    out[1], out[2], out[3] = axis[0] * s, axis[1] * s, axis[2] * s


@jit()
def _set_motion(cdof, d, w, p):  # pragma: no cover - compiled
    """cdof[d] = [w; p x w]: a rotation about the axis w through the point p."""
    cdof[d, 0], cdof[d, 1], cdof[d, 2] = w[0], w[1], w[2]
    cdof[d, 3] = p[1] * w[2] - p[2] * w[1]
    cdof[d, 4] = p[2] * w[0] - p[0] * w[2]
    cdof[d, 5] = p[0] * w[1] - p[1] * w[0]


@jit()
def kinematics(t, qpos, xpos, xmat, cdof):  # pragma: no cover - compiled
    """Body frames xpos (nb, 3), xmat (nb, 3, 3) and the world-origin motion subspaces
    cdof (nv, 6) = [angular; linear at the origin] of qpos (nq,), as ``mj_kinematics``."""
    xq = np.empty((t.nbody, 4))
    xq[0, 0], xq[0, 1], xq[0, 2], xq[0, 3] = 1.0, 0.0, 0.0, 0.0
    xpos[0] = 0.0
    xmat[0] = np.eye(3)
    q = np.empty(4)
    qloc = np.empty(4)
    r = np.empty((3, 3))
    p = np.empty(3)
    anchor = np.empty(3)
    axis = np.empty(3)
    w = np.empty(3)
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
                for i in range(3):
                    w[i] = xmat[b, i, k]
                _set_motion(cdof, d + 3 + k, w, xpos[b])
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
            jp, ja = t.jnt_pos[j], t.jnt_axis[j]
            for k in range(3):
                anchor[k] = p[k] + r[k, 0] * jp[0] + r[k, 1] * jp[1] + r[k, 2] * jp[2]
                axis[k] = r[k, 0] * ja[0] + r[k, 1] * ja[1] + r[k, 2] * ja[2]
            a, d, typ = t.jnt_qposadr[j], t.jnt_dofadr[j], t.jnt_type[j]
            if typ == SLIDE:
                dq = qpos[a] - t.qpos0[a]
                for k in range(3):
                    p[k] += axis[k] * dq
                cdof[d, :3] = 0.0
                cdof[d, 3:] = axis
                continue
            if typ == HINGE:
                _axis_angle(ja, qpos[a] - t.qpos0[a], qloc)
                _set_motion(cdof, d, axis, anchor)
            else:  # BALL (the last joint of its body, tree.py)
                for k in range(4):
                    qloc[k] = qpos[a + k]
                _normalize4(qloc)
            _quat_mul(q, qloc, xq[b])
            _normalize4(xq[b])
            q[:] = xq[b]
            _quat2mat(q, r)
            for k in range(3):
                p[k] = anchor[k] - (r[k, 0] * jp[0] + r[k, 1] * jp[1] + r[k, 2] * jp[2])
            if typ == BALL:
                for k in range(3):
                    for i in range(3):
                        w[i] = r[i, k]
                    _set_motion(cdof, d + k, w, anchor)
        xq[b] = q
        _normalize4(xq[b])
        _quat2mat(xq[b], xmat[b])
        xpos[b] = p


@jit()
def _point(xpos, xmat, b, local, out):  # pragma: no cover - compiled
    for k in range(3):
        out[k] = xpos[b, k] + (
            xmat[b, k, 0] * local[0] + xmat[b, k, 1] * local[1] + xmat[b, k, 2] * local[2]
        )


@jit()
def _add_point_jac(t, cdof, b, p, sign, jac, row):  # pragma: no cover - compiled
    """jac[row:row+3] += sign * translational Jacobian of the point p fixed on body b."""
    while b > 0:
        d0 = t.body_dofadr[b]
        for d in range(d0, d0 + t.body_dofnum[b]):
            c = cdof[d]
            jac[row, d] += sign * (c[3] + c[1] * p[2] - c[2] * p[1])
            jac[row + 1, d] += sign * (c[4] + c[2] * p[0] - c[0] * p[2])
            jac[row + 2, d] += sign * (c[5] + c[0] * p[1] - c[1] * p[0])
        b = t.body_parent[b]


@jit()
def constraints(t, qpos, xpos, xmat, cdof, res, jac):  # pragma: no cover - compiled
    """Equality residuals res (rows,) and Jacobian jac (rows, nv) at the kinematics of
    qpos: connect rows p1 - p2 (MuJoCo's efc_pos, efc_J), then joint rows."""
    jac[:, :] = 0.0
    p1 = np.empty(3)
    p2 = np.empty(3)
    for e in range(t.conn_body.shape[0]):
        b1, b2 = t.conn_body[e, 0], t.conn_body[e, 1]
        _point(xpos, xmat, b1, t.conn_anchor[e, :3], p1)
        _point(xpos, xmat, b2, t.conn_anchor[e, 3:], p2)
        row = 3 * e
        for k in range(3):
            res[row + k] = p1[k] - p2[k]
        _add_point_jac(t, cdof, b1, p1, 1.0, jac, row)
        _add_point_jac(t, cdof, b2, p2, -1.0, jac, row)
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


@jit()
def _quat_integrate(qpos, a, v0, v1, v2, scale):  # pragma: no cover - compiled
    """qpos[a:a+4] = normalise(q) * exp(scale * v / 2) (``mju_quatIntegrate``)."""
    norm = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    q = np.empty(4)
    for k in range(4):
        q[k] = qpos[a + k]
    _normalize4(q)
    rot = np.empty(4)
    if norm < 1e-15:
        rot[0], rot[1], rot[2], rot[3] = 1.0, 0.0, 0.0, 0.0
    else:
        ang = scale * norm
        s = math.sin(0.5 * ang) / norm
        rot[0], rot[1], rot[2], rot[3] = math.cos(0.5 * ang), v0 * s, v1 * s, v2 * s
    out = np.empty(4)
    _quat_mul(q, rot, out)
    for k in range(4):
        qpos[a + k] = out[k]


@jit()
def integrate_pos(t, qpos, vel, scale):  # pragma: no cover - compiled
    """qpos += vel * scale on the joints' manifolds (``mj_integratePos``)."""
    for j in range(t.jnt_type.shape[0]):
        a, d, typ = t.jnt_qposadr[j], t.jnt_dofadr[j], t.jnt_type[j]
        if typ == FREE:
            for k in range(3):
                qpos[a + k] += scale * vel[d + k]
            _quat_integrate(qpos, a + 3, vel[d + 3], vel[d + 4], vel[d + 5], scale)
        elif typ == BALL:
            _quat_integrate(qpos, a, vel[d], vel[d + 1], vel[d + 2], scale)
        else:
            qpos[a] += scale * vel[d]


@jit()
def _quat_diff(q1, q2, out, d):  # pragma: no cover - compiled
    """out[d:d+3] = the rotation vector of conj(q1) * q2 (``mju_subQuat(q2, q1)``)."""
    neg = np.empty(4)
    neg[0], neg[1], neg[2], neg[3] = q1[0], -q1[1], -q1[2], -q1[3]
    dif = np.empty(4)
    _quat_mul(neg, q2, dif)
    s = math.sqrt(dif[1] * dif[1] + dif[2] * dif[2] + dif[3] * dif[3])
    if s < 1e-15:
        out[d], out[d + 1], out[d + 2] = 0.0, 0.0, 0.0
        return
    speed = 2.0 * math.atan2(s, dif[0])
    if speed > math.pi:
        speed -= 2.0 * math.pi
    for k in range(3):
        out[d + k] = dif[1 + k] / s * speed


@jit()
def differentiate_pos(t, q1, q2, vel):  # pragma: no cover - compiled
    """vel = q2 - q1 on the joints' manifolds (``mj_differentiatePos``, dt = 1)."""
    for j in range(t.jnt_type.shape[0]):
        a, d, typ = t.jnt_qposadr[j], t.jnt_dofadr[j], t.jnt_type[j]
        if typ == FREE:
            for k in range(3):
                vel[d + k] = q2[a + k] - q1[a + k]
            _quat_diff(q1[a + 3 : a + 7], q2[a + 3 : a + 7], vel, d + 3)
        elif typ == BALL:
            _quat_diff(q1[a : a + 4], q2[a : a + 4], vel, d)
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
def chol_solve(a, b):  # pragma: no cover - compiled
    """Solve L L^T x = b in place (b (k,)), L from :func:`chol_factor`."""
    n = a.shape[0]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= a[i, k] * b[k]
        b[i] = s / a[i, i]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s -= a[k, i] * b[k]
        b[i] = s / a[i, i]


@jit()
def newton(t, qpos, qa, xpos, xmat, cdof, res, jac):  # pragma: no cover - compiled
    """Position closure at actuated coordinates qa (n,) from the passive coordinates in
    qpos, in place; True if converged (the kinematics and jac are then of the result)."""
    for k in range(t.aqpos.shape[0]):
        qpos[t.aqpos[k]] = qa[k]
    tol = TOL * t.length_scale
    pdof = t.pdof
    npd, rows = pdof.shape[0], res.shape[0]
    tall = rows >= npd
    size = npd if tall else rows
    a = np.empty((size, size))
    rhs = np.empty(size)
    v = np.zeros(t.nv)
    extra = False
    for _ in range(MAX_ITER):
        kinematics(t, qpos, xpos, xmat, cdof)
        constraints(t, qpos, xpos, xmat, cdof, res, jac)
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
        if tall:
            for i in range(npd):
                for j in range(i + 1):
                    s = 0.0
                    for r in range(rows):
                        s += jac[r, pdof[i]] * jac[r, pdof[j]]
                    a[i, j] = s
                    a[j, i] = s
                s = 0.0
                for r in range(rows):
                    s += jac[r, pdof[i]] * res[r]
                rhs[i] = s
            chol_factor(a, t.chol_floor)
            chol_solve(a, rhs)
            for i in range(npd):
                v[pdof[i]] = -rhs[i]
        else:
            for i in range(rows):
                for j in range(i + 1):
                    s = 0.0
                    for c in range(npd):
                        s += jac[i, pdof[c]] * jac[j, pdof[c]]
                    a[i, j] = s
                    a[j, i] = s
                rhs[i] = res[i]
            chol_factor(a, t.chol_floor)
            chol_solve(a, rhs)
            for c in range(npd):
                s = 0.0
                for r in range(rows):
                    s += jac[r, pdof[c]] * rhs[r]
                v[pdof[c]] = -s
        big = 0.0
        for c in range(npd):
            big = max(big, abs(v[pdof[c]]))
        if big > 0.5:  # damp large steps (far from the solution)
            for c in range(npd):
                v[pdof[c]] *= 0.5 / big
        integrate_pos(t, qpos, v, 1.0)
    return False


@jit()
def assemble(t, prev, before, has_before, qa, qpos, xpos, xmat, cdof, res, jac):  # pragma: no cover
    """Newton by continuation from the warm start prev (nq,) to qa (n,), with the secant
    predictor from ``before`` along a trajectory; qpos (nq,) gets the result."""
    n = qa.shape[0]
    for k in range(n):
        if not np.isfinite(qa[k]):
            return False
    big = 0.0
    for k in range(n):
        big = max(big, abs(qa[k] - prev[t.aqpos[k]]) * t.act_scale[k])
    n_sub = max(1, int(math.ceil(big / MAX_STEP)))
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
                vel = np.empty(t.nv)
                differentiate_pos(t, before, prev, vel)
                integrate_pos(t, qpos, vel, ratio)
    target = np.empty(n)
    for s in range(1, n_sub + 1):
        for k in range(n):
            q0 = prev[t.aqpos[k]]
            target[k] = q0 + (s / n_sub) * (qa[k] - q0)
        if not newton(t, qpos, target, xpos, xmat, cdof, res, jac):
            return False
    return True


@jit()
def _cross_motion(v, s, out, scale):  # pragma: no cover - compiled
    """out += scale * (v x s) of motion vectors [angular; linear]."""
    out[0] += scale * (v[1] * s[2] - v[2] * s[1])
    out[1] += scale * (v[2] * s[0] - v[0] * s[2])
    out[2] += scale * (v[0] * s[1] - v[1] * s[0])
    out[3] += scale * (v[1] * s[5] - v[2] * s[4] + v[4] * s[2] - v[5] * s[1])
    out[4] += scale * (v[2] * s[3] - v[0] * s[5] + v[5] * s[0] - v[3] * s[2])
    out[5] += scale * (v[0] * s[4] - v[1] * s[3] + v[3] * s[1] - v[4] * s[0])


@jit()
def propagate(t, cdof, qvel, qacc, base, cvel, cacc):  # pragma: no cover - compiled
    """Body velocities cvel (nb, 6) and accelerations cacc (nb, 6) (world-origin spatial
    vectors) of qvel, qacc (nv,), the world accelerating at ``base`` (6,). The axes of a
    ball joint (and a free joint's rotation) are fixed in the child: their velocity
    product uses the body's velocity before the joint (``mj_comVel``)."""
    cvel[0] = 0.0
    cacc[0] = base
    v0 = np.empty(6)
    for b in range(1, t.nbody):
        par = t.body_parent[b]
        cvel[b] = cvel[par]
        cacc[b] = cacc[par]
        for j in range(t.body_jntadr[b], t.body_jntadr[b] + t.body_jntnum[b]):
            d, typ = t.jnt_dofadr[j], t.jnt_type[j]
            if typ == FREE:
                for k in range(3):
                    cvel[b, 3 + k] += qvel[d + k]
                    cacc[b, 3 + k] += qacc[d + k]
                d += 3
            width = 3 if typ == FREE or typ == BALL else 1
            v0[:] = cvel[b]
            for k in range(d, d + width):
                _cross_motion(v0, cdof[k], cacc[b], qvel[k])
                for i in range(6):
                    cacc[b, i] += cdof[k, i] * qacc[k]
            for k in range(d, d + width):
                for i in range(6):
                    cvel[b, i] += cdof[k, i] * qvel[k]


@jit()
def _point_acc(cvel, cacc, b, p, out, sign):  # pragma: no cover - compiled
    """out += sign * the acceleration (3,) of the point p fixed on body b."""
    w, v, al, a = cvel[b, :3], cvel[b, 3:], cacc[b, :3], cacc[b, 3:]
    vp = np.empty(3)
    vp[0] = v[0] + w[1] * p[2] - w[2] * p[1]
    vp[1] = v[1] + w[2] * p[0] - w[0] * p[2]
    vp[2] = v[2] + w[0] * p[1] - w[1] * p[0]
    out[0] += sign * (a[0] + al[1] * p[2] - al[2] * p[1] + w[1] * vp[2] - w[2] * vp[1])
    out[1] += sign * (a[1] + al[2] * p[0] - al[0] * p[2] + w[2] * vp[0] - w[0] * vp[2])
    out[2] += sign * (a[2] + al[0] * p[1] - al[1] * p[0] + w[0] * vp[1] - w[1] * vp[0])


@jit()
def jdot_qd(t, qpos, qvel, xpos, xmat, cvel, cacc, gamma):  # pragma: no cover - compiled
    """Jdot qd (rows,) of the equality rows: the anchors' relative acceleration at zero
    qacc (cacc from :func:`propagate` with qacc = 0, base = 0) and the joint polynomials'
    second derivative."""
    p = np.empty(3)
    for e in range(t.conn_body.shape[0]):
        g = gamma[3 * e : 3 * e + 3]
        g[:] = 0.0
        b1, b2 = t.conn_body[e, 0], t.conn_body[e, 1]
        _point(xpos, xmat, b1, t.conn_anchor[e, :3], p)
        _point_acc(cvel, cacc, b1, p, g, 1.0)
        _point(xpos, xmat, b2, t.conn_anchor[e, 3:], p)
        _point_acc(cvel, cacc, b2, p, g, -1.0)
    row = 3 * t.conn_body.shape[0]
    for e in range(t.jeq_adr.shape[0]):
        a2, d2 = t.jeq_adr[e, 2], t.jeq_adr[e, 3]
        gamma[row + e] = 0.0
        if a2 >= 0:
            c = t.jeq_coef[e]
            x = qpos[a2] - t.qpos0[a2]
            curv = 2.0 * c[2] + x * (6.0 * c[3] + x * 12.0 * c[4])
            gamma[row + e] = -curv * qvel[d2] * qvel[d2]


@jit()
def body_inertia(t, xpos, xmat, com, inertia):  # pragma: no cover - compiled
    """Centres of mass com (nb, 3) and rotational inertias about them inertia (nb, 3, 3),
    world frame."""
    r = np.empty((3, 3))
    ri = np.empty((3, 3))
    for b in range(1, t.nbody):
        _point(xpos, xmat, b, t.body_ipos[b], com[b])
        _quat2mat(t.body_iquat[b], ri)
        for i in range(3):
            for j in range(3):
                r[i, j] = xmat[b, i, 0] * ri[0, j] + xmat[b, i, 1] * ri[1, j] + xmat[b, i, 2] * ri[2, j]
        for i in range(3):
            for j in range(3):
                s = 0.0
                for k in range(3):
                    s += r[i, k] * t.body_inertia[b, k] * r[j, k]
                inertia[b, i, j] = s


@jit()
def _momentum(m, c, ic, x, out):  # pragma: no cover - compiled
    """out = I x: the spatial momentum [angular about the origin; linear] (6,) of a rigid
    body (mass m, centre c, inertia ic about c) moving with x = [w; v at origin]."""
    w = x[:3]
    vc0 = x[3] + w[1] * c[2] - w[2] * c[1]
    vc1 = x[4] + w[2] * c[0] - w[0] * c[2]
    vc2 = x[5] + w[0] * c[1] - w[1] * c[0]
    h0, h1, h2 = m * vc0, m * vc1, m * vc2
    for i in range(3):
        out[i] = ic[i, 0] * w[0] + ic[i, 1] * w[1] + ic[i, 2] * w[2]
    out[0] += c[1] * h2 - c[2] * h1
    out[1] += c[2] * h0 - c[0] * h2
    out[2] += c[0] * h1 - c[1] * h0
    out[3], out[4], out[5] = h0, h1, h2


@jit()
def rne(t, qpos, qvel, qacc, cdof, com, inertia, cvel, cacc, frc, tree):  # pragma: no cover
    """Joint forces tree (nv,) = M(q) qacc + c(q, qvel) + g(q) - passive forces of the file
    (springs, dampers; armature in M): recursive Newton-Euler, world-origin coordinates."""
    base = np.zeros(6)
    for k in range(3):
        base[3 + k] = -t.gravity[k]
    propagate(t, cdof, qvel, qacc, base, cvel, cacc)
    hv = np.empty(6)
    for b in range(1, t.nbody):
        _momentum(t.body_mass[b], com[b], inertia[b], cacc[b], frc[b])
        _momentum(t.body_mass[b], com[b], inertia[b], cvel[b], hv)
        w, v = cvel[b, :3], cvel[b, 3:]
        n, f = hv[:3], hv[3:]
        frc[b, 0] += w[1] * n[2] - w[2] * n[1] + v[1] * f[2] - v[2] * f[1]
        frc[b, 1] += w[2] * n[0] - w[0] * n[2] + v[2] * f[0] - v[0] * f[2]
        frc[b, 2] += w[0] * n[1] - w[1] * n[0] + v[0] * f[1] - v[1] * f[0]
        frc[b, 3] += w[1] * f[2] - w[2] * f[1]
        frc[b, 4] += w[2] * f[0] - w[0] * f[2]
        frc[b, 5] += w[0] * f[1] - w[1] * f[0]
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
def mass_matrix(t, cdof, com, inertia, mass):  # pragma: no cover - compiled
    """Joint-space mass matrix (nv, nv) with armature: composite rigid bodies."""
    comp = np.zeros((t.nbody, 6, 6))
    for b in range(1, t.nbody):
        m, c, ic = t.body_mass[b], com[b], inertia[b]
        cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2]
        for i in range(3):
            for j in range(3):
                comp[b, i, j] = ic[i, j] - m * c[i] * c[j]
            comp[b, i, i] += m * cc
            comp[b, 3 + i, 3 + i] = m
        # m [c]x in the upper right, -m [c]x in the lower left
        comp[b, 0, 4], comp[b, 0, 5] = -m * c[2], m * c[1]
        comp[b, 1, 3], comp[b, 1, 5] = m * c[2], -m * c[0]
        comp[b, 2, 3], comp[b, 2, 4] = -m * c[1], m * c[0]
        for i in range(3):
            for j in range(3):
                comp[b, 3 + i, j] = -comp[b, i, 3 + j]
    for b in range(t.nbody - 1, 0, -1):
        par = t.body_parent[b]
        if par > 0:
            comp[par] += comp[b]
    f = np.empty(6)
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
def passive_solve(t, jac, c, mass, lin):  # pragma: no cover - compiled
    """Passive solution x (n_p, k) of J_p x = c (rows, k), least squares (minimum norm over
    redundant rows); with internal motions (``t.n_internal``) the x minimising
    x^T M_pp x / 2 + lin^T x on J_p x = c (the reference's ``_passive_solve``)."""
    pdof = t.pdof
    npd, rows, k = pdof.shape[0], jac.shape[0], c.shape[1]
    jp = np.empty((rows, npd))
    for r in range(rows):
        for i in range(npd):
            jp[r, i] = jac[r, pdof[i]]
    if t.n_internal == 0:
        a = jp.T @ jp
        tr = 0.0
        for i in range(npd):
            tr += a[i, i]
        reg = 1e-16 * tr / max(npd, 1) + 1e-300
        for i in range(npd):
            a[i, i] += reg
        chol_factor(a, 0.0)
        x = jp.T @ c
        for col in range(k):
            chol_solve(a, x[:, col])
        return x
    size = npd + rows
    kkt = np.zeros((size, size))
    trm = 0.0
    for i in range(npd):
        trm += mass[pdof[i], pdof[i]]
        for j in range(npd):
            kkt[i, j] = mass[pdof[i], pdof[j]]
    scale = 0.0
    for r in range(rows):
        for i in range(npd):
            kkt[i, npd + r] = jp[r, i]
            kkt[npd + r, i] = jp[r, i]
            scale += jp[r, i] * jp[r, i]
    scale /= max(trm, 1e-300)
    for r in range(rows):
        kkt[npd + r, npd + r] = -1e-16 * scale
    rhs = np.empty((size, k))
    rhs[:npd] = -lin
    rhs[npd:] = c
    return np.linalg.solve(kkt, rhs)[:npd]


@jit()
def singularity(t, jac):  # pragma: no cover - compiled
    """sigma_r / sigma_1 of the scaled passive block J_p diag(1/L or 1) (r: t.rank)."""
    if t.rank == 0:
        return 1.0
    pdof = t.pdof
    jp = np.empty((jac.shape[0], pdof.shape[0]))
    for r in range(jac.shape[0]):
        for i in range(pdof.shape[0]):
            jp[r, i] = jac[r, pdof[i]] * t.col_scale[pdof[i]]
    s = np.linalg.svd(jp)[1]
    out = s[t.rank - 1] / max(s[0], 1e-300)
    return min(max(out, 0.0), 1.0)


@jit()
def state_dynamics(t, qpos, qd, qdd, xpos, xmat, cdof, jac, tau):  # pragma: no cover
    """Velocity and acceleration closure and the actuated efforts tau (n,) at the
    assembled qpos (kinematics and jac of it) with actuated rates qd, qdd (n,)."""
    nv, n, rows = t.nv, t.adof.shape[0], jac.shape[0]
    adof, pdof = t.adof, t.pdof
    npd = pdof.shape[0]
    com = np.empty((t.nbody, 3))
    inertia = np.empty((t.nbody, 3, 3))
    body_inertia(t, xpos, xmat, com, inertia)
    ja = np.empty((rows, n))
    for r in range(rows):
        for a in range(n):
            ja[r, a] = -jac[r, adof[a]]
    mass = np.empty((nv, nv))
    cvel = np.empty((t.nbody, 6))
    cacc = np.empty((t.nbody, 6))
    frc = np.empty((t.nbody, 6))
    if t.n_internal:
        mass_matrix(t, cdof, com, inertia, mass)
    lin = np.empty((npd, n))
    for i in range(npd):
        for a in range(n):
            lin[i, a] = mass[pdof[i], adof[a]] if t.n_internal else 0.0
    gp = passive_solve(t, jac, ja, mass, lin)  # (n_p, n): J_p G_p = -J_a
    qvel = np.zeros(nv)
    for a in range(n):
        qvel[adof[a]] = qd[a]
    for i in range(npd):
        s = 0.0
        for a in range(n):
            s += gp[i, a] * qd[a]
        qvel[pdof[i]] = s
    zero = np.zeros(nv)
    propagate(t, cdof, qvel, zero, np.zeros(6), cvel, cacc)
    gamma = np.empty(rows)
    jdot_qd(t, qpos, qvel, xpos, xmat, cvel, cacc, gamma)
    c = np.empty((rows, 1))
    for r in range(rows):
        s = gamma[r]
        for a in range(n):
            s -= ja[r, a] * qdd[a]  # ja holds -J_a
        c[r, 0] = -s
    lin1 = np.zeros((npd, 1))
    if t.n_internal:
        bias = np.empty(nv)
        rne(t, qpos, qvel, zero, cdof, com, inertia, cvel, cacc, frc, bias)
        for i in range(npd):
            s = bias[pdof[i]]
            for a in range(n):
                s += mass[pdof[i], adof[a]] * qdd[a]
            lin1[i, 0] = s
    qacc = np.zeros(nv)
    for a in range(n):
        qacc[adof[a]] = qdd[a]
    xp = passive_solve(t, jac, c, mass, lin1)
    for i in range(npd):
        qacc[pdof[i]] = xp[i, 0]
    tree = np.empty(nv)
    rne(t, qpos, qvel, qacc, cdof, com, inertia, cvel, cacc, frc, tree)
    for a in range(n):
        s = tree[adof[a]]
        for i in range(npd):
            s += gp[i, a] * tree[pdof[i]]
        tau[a] = s


@jit(parallel=True, nogil=True)
def motion_batch(t, home, qa, qd, qdd, bounds, want_sing, tau, ok, qpos_out, sing):  # pragma: no cover
    """Closure and efforts of states qa, qd, qdd (M, n) in chunks bounds (c + 1,), each
    chunk in order from the home assembly (nq,): tau (M, n), ok (M,), the assembled
    qpos_out (M, nq) and, with want_sing, the singularity measure sing (M,)."""
    rows = t.rows
    for ch in prange(bounds.shape[0] - 1):
        prev = home.copy()
        before = home.copy()
        has_before = False
        qpos = home.copy()
        xpos = np.empty((t.nbody, 3))
        xmat = np.empty((t.nbody, 3, 3))
        cdof = np.zeros((t.nv, 6))
        res = np.empty(rows)
        jac = np.empty((rows, t.nv))
        for i in range(bounds[ch], bounds[ch + 1]):
            if assemble(t, prev, before, has_before, qa[i], qpos, xpos, xmat, cdof, res, jac):
                before[:] = prev
                has_before = True
                prev[:] = qpos
                ok[i] = True
                qpos_out[i] = qpos
                state_dynamics(t, qpos, qd[i], qdd[i], xpos, xmat, cdof, jac, tau[i])
                if want_sing:
                    sing[i] = singularity(t, jac)
            else:
                has_before = False
                ok[i] = False
                tau[i] = np.nan
                qpos_out[i] = np.nan
                sing[i] = 0.0
