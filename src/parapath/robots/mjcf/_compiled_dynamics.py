"""The compiled MJCF path, velocity level and dynamics (see :mod:`._compiled`).

Bias accelerations and ``Jdot qd`` of the equality rows, recursive Newton-Euler with the
file's passive forces, the composite-rigid-body mass matrix (free internal motions), the
least-squares and KKT solves of the passive rates, the singularity measure, the efforts of
one state (:func:`state_dynamics`) and the batch driver (:func:`motion_batch`: ``prange``
over contiguous chunks, each from the home assembly, as the reference's thread chunks).
"""

from __future__ import annotations

import math

import numpy as np

from ...kernels.numba_jit import jit, prange
from ._compiled import (
    BALL,
    FREE,
    MAX_STEP,
    _normal_matrix,
    _point,
    assemble,
    chol_factor,
    chol_solve,
    passive_transpose_times,
    work,
)
from ._compiled_eig import symmetric_eigenvalues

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
def lu_solve(a, b, k):  # pragma: no cover - compiled
    """Solve a x = b[:, :k] in place (x into b), a (size, size) destroyed: Gaussian
    elimination with partial pivoting (the rows of a and b swapped), as LAPACK's ``dgesv``."""
    n = a.shape[0]
    for j in range(n):
        p = j
        big = abs(a[j, j])
        for i in range(j + 1, n):
            if abs(a[i, j]) > big:
                big = abs(a[i, j])
                p = i
        if p != j:
            for c in range(n):
                a[j, c], a[p, c] = a[p, c], a[j, c]
            for c in range(k):
                b[j, c], b[p, c] = b[p, c], b[j, c]
        inv = 1.0 / a[j, j]
        for i in range(j + 1, n):
            f = a[i, j] * inv
            for c in range(j + 1, n):
                a[i, c] -= f * a[j, c]
            for c in range(k):
                b[i, c] -= f * b[j, c]
    for i in range(n - 1, -1, -1):
        inv = 1.0 / a[i, i]
        for c in range(k):
            s = b[i, c]
            for m in range(i + 1, n):
                s -= a[i, m] * b[m, c]
            b[i, c] = s * inv


@jit()
def _kkt_solve(t, jac, mass, kkt, rhs, k):  # pragma: no cover - compiled
    """Columns 0..k-1 of rhs (n_p + rows, ...): on entry -lin (n_p rows) then c (rows),
    on return x (n_p rows) minimising x^T M_pp x / 2 + lin^T x on J_p x = c (Gauss, the
    reference's KKT system with its regularisation); kkt (n_p + rows, n_p + rows) is
    scratch."""
    pdof = t.pdof
    npd, rows = pdof.shape[0], jac.shape[0]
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
        for c in range(rows):
            kkt[npd + r, npd + c] = 0.0
        kkt[npd + r, npd + r] = -1e-16 * scale
    lu_solve(kkt, rhs, k)


@jit()
def lsq_factor(t, w):  # pragma: no cover - compiled
    """w.chol = the Cholesky factor of J_p^T J_p + reg I of the Jacobian in w (reg 1e-16
    of its mean diagonal): the least-squares solves of a model without free internal
    motions (:func:`_lsq_solve`)."""
    npd = t.pdof.shape[0]
    _normal_matrix(t, w.jac, w.chol, True)
    tr = 0.0
    for i in range(npd):
        tr += w.chol[i, i]
    reg = 1e-16 * tr / max(npd, 1) + 1e-300
    for i in range(npd):
        w.chol[i, i] += reg
    chol_factor(w.chol, 0.0)


@jit()
def _lsq_solve(t, w, k):  # pragma: no cover - compiled
    """Columns 0..k-1 of w.col: on entry c (rows), on return the least-squares passive
    solution x (n_p) of J_p x = c, by the factor w.chol of J_p^T J_p (regularised)."""
    jac, col = w.jac, w.col
    npd = t.pdof.shape[0]
    for j in range(k):
        passive_transpose_times(t, jac, col, j, w.step)
        for i in range(npd):
            col[i, j] = w.step[i]
        chol_solve(w.chol, col, j)


@jit()
def _singularity_lapack(t, jac):  # pragma: no cover - compiled
    """:func:`singularity` by LAPACK's symmetric eigenvalue solver (the fallback)."""
    pdof = t.pdof
    rows, npd = jac.shape[0], pdof.shape[0]
    jp = np.empty((rows, npd))
    for r in range(rows):
        for i in range(npd):
            jp[r, i] = jac[r, pdof[i]] * t.col_scale[pdof[i]]
    gram = jp.T @ jp if rows >= npd else jp @ jp.T
    return _ratio(t, np.linalg.eigvalsh(gram))


@jit(inline=True)
def _ratio(t, lam):  # pragma: no cover - compiled
    """sqrt(lam_r / lam_1) of the ascending eigenvalues lam, clipped to [0, 1]."""
    size = lam.shape[0]
    top = lam[size - 1]
    out = math.sqrt(max(lam[size - t.rank], 0.0) / top) if top > 0.0 else 0.0
    return min(max(out, 0.0), 1.0)


@jit()
def scaled_gram(t, jac, gram):  # pragma: no cover - compiled
    """The lower triangle of gram (k, k): the Gram matrix of the scaled passive block
    J_p diag(1/L or 1) of jac, the smaller side (J_s^T J_s or J_s J_s^T), each sum in the
    textbook order (see chol_factor)."""
    pdof, scale = t.pdof, t.col_scale
    rows, npd = jac.shape[0], pdof.shape[0]
    gram[:, :] = 0.0
    if rows >= npd:
        for r in range(rows):
            for i in range(npd):
                a = jac[r, pdof[i]] * scale[pdof[i]]
                for j in range(i + 1):
                    gram[i, j] += a * (jac[r, pdof[j]] * scale[pdof[j]])
    else:
        for c in range(npd):
            sc = scale[pdof[c]]
            for i in range(rows):
                a = jac[i, pdof[c]] * sc
                for j in range(i + 1):
                    gram[i, j] += a * (jac[j, pdof[c]] * sc)


@jit()
def singularity(t, jac, w):  # pragma: no cover - compiled
    """sigma_r / sigma_1 of the scaled passive block J_p diag(1/L or 1) (r: t.rank), from
    the eigenvalues of its smaller Gram matrix (w.gram) by :mod:`._compiled_eig` (the
    ratio s is exact to about eps / (2 s)); LAPACK if the QL iteration fails."""
    if t.rank == 0:
        return 1.0
    scaled_gram(t, jac, w.gram)
    lam = w.eig[0]
    if not symmetric_eigenvalues(w.gram, lam, w.eig[1]):  # pragma: no cover - never seen
        return _singularity_lapack(t, jac)
    return _ratio(t, lam)


@jit()
def state_dynamics(t, qpos, qd, qdd, w, tau):  # pragma: no cover - compiled
    """Velocity and acceleration closure and the actuated efforts tau (n,) at the
    assembled qpos (kinematics and Jacobian of it in w), actuated rates qd, qdd (n,):
    :func:`position_dynamics`, then :func:`rate_dynamics`."""
    position_dynamics(t, w)
    rate_dynamics(t, qpos, qd, qdd, w, tau)


@jit()
def position_dynamics(t, w):  # pragma: no cover - compiled
    """What the efforts need of the assembled state alone (kinematics and Jacobian in w):
    the body inertias, the passive rate map G_p (w.gp) and, without free internal motions,
    the factor w.chol of the least-squares solve."""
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
        _kkt_solve(t, jac, w.mass, w.kkt, col, n)
    else:
        lsq_factor(t, w)
        for a in range(n):
            for r in range(rows):
                col[r, a] = -jac[r, adof[a]]
        _lsq_solve(t, w, n)
    for i in range(npd):
        for a in range(n):
            w.gp[i, a] = col[i, a]


@jit()
def rate_dynamics(t, qpos, qd, qdd, w, tau):  # pragma: no cover - compiled
    """The efforts tau (n,) of the actuated rates qd, qdd (n,) at the assembled qpos once
    :func:`position_dynamics` has run there (the rate steps of a stencil share it)."""
    n, rows = t.adof.shape[0], t.rows
    adof, pdof, jac, col = t.adof, t.pdof, w.jac, w.col
    npd = pdof.shape[0]
    internal = t.n_internal > 0
    gp, qvel, qacc = w.gp, w.qvel, w.qacc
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
        _kkt_solve(t, jac, w.mass, w.kkt, col, 1)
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


@jit(inline=True)
def _act_distance(t, qpos, qa):  # pragma: no cover - compiled
    """Largest scaled actuated distance from qpos (nq,) to qa (n,) (as assemble's)."""
    big = 0.0
    for k in range(qa.shape[0]):
        big = max(big, abs(qa[k] - qpos[t.aqpos[k]]) * t.act_scale[k])
    return big


@jit(inline=True)
def next_state(t, qa, prev, before, anchor, flags, qpos, w):  # pragma: no cover - compiled
    """Assemble qa (n,) into qpos (nq,) as the next state of a chunk: from the last solved
    state prev (with the predictor from ``before`` when flags[0]), or from the chunk's first
    solved state ``anchor`` (flags[1]: set) when that is within one continuation step and
    prev is not (the next trajectory of a P x N batch: the trajectories' common start).
    Updates prev, before, anchor and flags; False where the closure fails."""
    start, predict = prev, flags[0]
    if (
        flags[1]
        and _act_distance(t, prev, qa) > MAX_STEP
        and _act_distance(t, anchor, qa) <= MAX_STEP
    ):
        start, predict = anchor, False
    if not assemble(t, start, before, predict, qa, qpos, w):
        flags[0] = False
        return False
    before[:] = start
    flags[0] = True
    prev[:] = qpos
    if not flags[1]:
        anchor[:] = qpos
        flags[1] = True
    return True


@jit(nogil=True)
def motion_chunk(
    t, home, qa, qd, qdd, lo, hi, want_sing, tau, ok, qpos_out, sing
):  # pragma: no cover - compiled
    """States lo..hi-1 of :func:`motion_batch`, in order from the home assembly."""
    w = work(t)
    prev = home.copy()
    before = home.copy()
    qpos = home.copy()
    anchor = home.copy()
    flags = np.zeros(2, dtype=np.bool_)
    for i in range(lo, hi):
        if next_state(t, qa[i], prev, before, anchor, flags, qpos, w):
            ok[i] = True
            qpos_out[i] = qpos
            state_dynamics(t, qpos, qd[i], qdd[i], w, tau[i])
            if want_sing:
                sing[i] = singularity(t, w.jac, w)
        else:
            ok[i] = False
            tau[i] = np.nan
            qpos_out[i] = np.nan
            sing[i] = 0.0


@jit(parallel=True, nogil=True)
def motion_batch(
    t, home, qa, qd, qdd, bounds, want_sing, tau, ok, qpos_out, sing
):  # pragma: no cover
    """Closure and efforts of states qa, qd, qdd (M, n) in chunks bounds (c + 1,), one
    thread each, each chunk in order from the home assembly (nq,) (:func:`next_state`):
    tau (M, n), ok (M,), the assembled qpos_out (M, nq) and, with want_sing, the
    singularity measure sing (M,). One chunk: call :func:`motion_chunk` directly (the
    parallel region's start-up costs 5-10 ms on a busy 2-core machine, 10x the work of
    one 101-sample trajectory)."""
    for ch in prange(bounds.shape[0] - 1):
        motion_chunk(
            t, home, qa, qd, qdd, bounds[ch], bounds[ch + 1], want_sing, tau, ok, qpos_out, sing
        )
