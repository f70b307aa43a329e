"""The per-state partials of the compiled MJCF path (the optimiser's linearisation).

For each sample (q, q_dot, q_ddot) of a trajectory the optimiser needs the efforts and
their central differences in every actuated q_k, q_dot_k and q_ddot_k, and those of the
passive coordinates and the singularity measure in q_k (``docs/optimizers.md``): 1 + 6 n
states per sample. :func:`stencil_batch` takes them from the structure instead of as
1 + 6 n independent states:

- the base state is assembled along the trajectory as :func:`._compiled_dynamics.motion_batch`
  assembles it (:func:`._compiled_dynamics.next_state`, one chunk per thread);
- the 2 n q_dot perturbations share the base's closure, kinematics and position
  dynamics (inertias, the passive rate map and its factor): only the velocity and
  acceleration closure and the inverse dynamics run again
  (:func:`._compiled_dynamics.rate_dynamics`); the singularity measure and the passive
  coordinates do not depend on the rates;
- the q_ddot partials need no perturbed state: the efforts are affine in q_ddot, and
  their derivative is the projected mass matrix ``G^T M G`` of the base (the central
  difference without its rounding);
- the 2 n position perturbations move the base along the closure's tangent (``G_p``)
  without closing (their difference is that of the closed states to O(h^2)); with free
  internal motions they are closed from the base (one or two Newton iterations, no
  continuation); in a second work buffer so that the base's predictor state is kept.

The results are the same central differences ``(Y(+h) - Y(-h)) / (2 h)`` as the stacked
reference (:func:`parapath.problem.linearisation._numpy_partials`), 0 where a side is not
finite (q_ddot: the exact derivative); they agree with it to the rounding of the
closure over the step (tested).
"""

from __future__ import annotations

import math

import numpy as np

from ...kernels.numba_jit import jit, prange
from ._compiled import (
    assemble,
    chol_solve,
    constraints,
    integrate_pos,
    kinematics,
    work,
)
from ._compiled_dynamics import (
    _lsq_solve,
    body_inertia,
    jdot_qd,
    lsq_factor,
    lu_solve,
    mass_matrix,
    next_state,
    propagate,
    rate_dynamics,
    rne,
    scaled_gram,
    singularity,
    state_dynamics,
)

#: Relative eigenvalue gap (to the largest) below which the singularity measure's partials
#: are taken from the eigenvalues of the steps rather than the Rayleigh quotients.
GAP = 1e-4


@jit(inline=True)
def _diff(plus, minus, h):  # pragma: no cover - compiled
    """(plus - minus) / (2 h), 0 where it is not finite."""
    v = (plus - minus) / (2.0 * h)
    return v if np.isfinite(v) else 0.0


@jit()
def _rate_partials(t, qpos, qd, qdd, steps, w, buf, dtau_i):  # pragma: no cover
    """dtau_i[1, k, :] (q_dot) at the assembled base qpos (its kinematics and position
    dynamics in w): rate_dynamics of the base rates with q_dot_k moved by +-h (the
    efforts are quadratic in q_dot: the central difference is exact up to rounding)."""
    n = qd.shape[0]
    pd = qd.copy()
    tp, tm = buf[0], buf[1]
    for k in range(n):
        h = steps[1, k]
        pd[k] = qd[k] + h
        rate_dynamics(t, qpos, pd, qdd, w, tp)
        pd[k] = qd[k] - h
        rate_dynamics(t, qpos, pd, qdd, w, tm)
        pd[k] = qd[k]
        for a in range(n):
            dtau_i[1, k, a] = _diff(tp[a], tm[a], h)


@jit()
def _accel_partials(t, w, dtau_i):  # pragma: no cover - compiled
    """dtau_i[2, k, a] = d tau_a / d q_ddot_k = (G^T M G)[a, k] at the base (its position
    dynamics in w), G = [I; G_p] the closure's rate map: the efforts are affine in q_ddot
    (qacc = G q_ddot + the bias of the closure, tree = M qacc + ...), so this is the central
    difference of :func:`rate_dynamics` in q_ddot_k without its 2 evaluations; 0 where
    not finite."""
    adof, pdof, gp, mass, mg = t.adof, t.pdof, w.gp, w.mass, w.qacc
    n, npd = adof.shape[0], pdof.shape[0]
    if t.n_internal == 0:  # position_dynamics has it with free internal motions
        mass_matrix(t, w)
    for k in range(n):
        for r in range(mass.shape[0]):  # mg = M G e_k (nv,)
            s = mass[r, adof[k]]
            for i in range(npd):
                s += mass[r, pdof[i]] * gp[i, k]
            mg[r] = s
        for a in range(n):
            s = mg[adof[a]]
            for i in range(npd):
                s += gp[i, a] * mg[pdof[i]]
            dtau_i[2, k, a] = s if np.isfinite(s) else 0.0


@jit()
def singularity_vectors(t, jac, w, gram, lu, rhs, vecs):  # pragma: no cover - compiled
    """The singularity measure of jac (as :func:`singularity`) and the eigenvectors vecs
    (2, k) of its Gram matrix for the two eigenvalues it takes (lam_r, lam_1), by two
    steps of inverse iteration shifted by 1e-12 lam_1 from each (gram, lu (k, k) and rhs
    (k, 1) scratch). Returns (measure, True), or (measure, False) where the eigenvalues are
    not known (no rank, or the LAPACK fallback) or one of the two is within GAP lam_1 of
    another."""
    value = singularity(t, jac, w)
    if t.rank == 0:
        return value, False
    k = gram.shape[0]
    lam = w.eig[0]
    scaled_gram(t, jac, gram)
    for i in range(k):
        for j in range(i):
            gram[j, i] = gram[i, j]
    if not np.all(np.isfinite(lam)) or lam[k - 1] <= 0.0:
        return value, False
    # A (nearly) repeated eigenvalue has no eigenvector of its own (symmetric legs): the
    # central difference of the sorted eigenvalues is then not a quotient's derivative.
    for i in (k - t.rank, k - 1):
        for j in (i - 1, i + 1):
            if 0 <= j < k and abs(lam[i] - lam[j]) < GAP * lam[k - 1]:
                return value, False
    for m in range(2):
        sigma = (lam[k - t.rank] if m == 0 else lam[k - 1]) + 1e-12 * lam[k - 1]
        for i in range(k):
            rhs[i, 0] = 1.0 + 1e-3 * i
        for _ in range(2):
            lu[:, :] = gram
            for i in range(k):
                lu[i, i] -= sigma
            lu_solve(lu, rhs, 1)
            norm = 0.0
            for i in range(k):
                norm += rhs[i, 0] * rhs[i, 0]
            norm = math.sqrt(norm)
            if not (norm > 0.0 and np.isfinite(norm)):
                return value, False
            for i in range(k):
                rhs[i, 0] /= norm
        for i in range(k):
            vecs[m, i] = rhs[i, 0]
    return value, True


@jit(inline=True)
def _quotient(t, jac, v):  # pragma: no cover - compiled
    """v^T G v (v (k,)) of the Gram matrix G of the scaled passive block of jac (the
    smaller side, as :func:`singularity`): |J_s v|^2 or |J_s^T v|^2."""
    pdof, scale = t.pdof, t.col_scale
    rows, npd = jac.shape[0], pdof.shape[0]
    out = 0.0
    if rows >= npd:
        for r in range(rows):
            s = 0.0
            for i in range(npd):
                s += jac[r, pdof[i]] * scale[pdof[i]] * v[i]
            out += s * s
    else:
        for c in range(npd):
            s = 0.0
            for i in range(rows):
                s += jac[i, pdof[c]] * scale[pdof[c]] * v[i]
            out += s * s
    return out


@jit()
def rayleigh_singularity(t, jac, vecs):  # pragma: no cover - compiled
    """The singularity measure of jac from the Rayleigh quotients of its Gram matrix at
    the base's eigenvectors vecs (2, k) (:func:`singularity_vectors`) instead of its
    eigenvalues: within O(d^2) of the measure for a Jacobian d away from the base's, the
    same on both sides of it, so the central difference over a step is the measure's
    (to O(h^2)) without an eigenvalue solve."""
    low, top = _quotient(t, jac, vecs[0]), _quotient(t, jac, vecs[1])
    out = math.sqrt(max(low, 0.0) / top) if top > 0.0 else 0.0
    return min(max(out, 0.0), 1.0)


@jit(inline=True)
def _actuated_rhs(t, jac, x, bias, col):  # pragma: no cover - compiled
    """col[:rows, 0] = -(J_a x + bias): the right-hand side of a passive least-squares
    solve for the actuated rates x (n,)."""
    adof = t.adof
    for r in range(jac.shape[0]):
        s = bias[r]
        for a in range(adof.shape[0]):
            s += jac[r, adof[a]] * x[a]
        col[r, 0] = -s


@jit()
def _step_efforts(t, qpos, qd, qdd, w, tau):  # pragma: no cover - compiled
    """The efforts tau (n,) of :func:`state_dynamics` at qpos (its kinematics and Jacobian
    in w) of a model without free internal motions, without forming G_p: with the factor
    of N = J_p^T J_p (regularised as :func:`position_dynamics` does), the passive rates
    and accelerations are one least-squares solve each and the projection
    ``G_p^T tree_p = -J_a^T J_p N^-1 tree_p`` a third (G_p = -N^-1 J_p^T J_a), against
    n + 1 solves with G_p."""
    n, rows = t.adof.shape[0], t.rows
    adof, pdof, jac, col = t.adof, t.pdof, w.jac, w.col
    npd = pdof.shape[0]
    qvel, qacc = w.qvel, w.qacc
    body_inertia(t, w)
    lsq_factor(t, w)
    for a in range(n):
        qvel[adof[a]] = qd[a]
        qacc[adof[a]] = qdd[a]
    w.gamma[:] = 0.0  # no bias yet (jdot_qd below sets it)
    _actuated_rhs(t, jac, qd, w.gamma, col)  # J_p qd_p = -J_a qd
    _lsq_solve(t, w, 1)
    for i in range(npd):
        qvel[pdof[i]] = col[i, 0]
    propagate(t, w, qvel, w.zero, False)
    jdot_qd(t, qpos, qvel, w)
    _actuated_rhs(t, jac, qdd, w.gamma, col)  # J_p qdd_p = -J_a qdd - Jdot qd
    _lsq_solve(t, w, 1)
    for i in range(npd):
        qacc[pdof[i]] = col[i, 0]
    rne(t, qpos, qvel, qacc, w, w.tree)
    for i in range(npd):  # y = N^-1 tree_p
        col[i, 0] = w.tree[pdof[i]]
    chol_solve(w.chol, col, 0)
    for r in range(rows):  # J_p y
        s = 0.0
        for i in range(npd):
            s += jac[r, pdof[i]] * col[i, 0]
        w.gamma[r] = s
    for a in range(n):
        s = 0.0
        for r in range(rows):
            s += jac[r, adof[a]] * w.gamma[r]
        tau[a] = w.tree[adof[a]] - s


@jit()
def _step_state(
    t, base, qa, qp, k, h, gp, qd, qdd, sing_mode, vecs, w, qpos, tau
):  # pragma: no cover
    """The efforts tau (n,) and the singularity measure (returned; sing_mode: 0 none, 1
    by the eigenvalues, 2 by the Rayleigh quotients at the base's eigenvectors vecs) of
    the state q_k + h from the base closure base (nq,), into qpos (nq,), with its
    kinematics and Jacobian in w; NaN if it does not close. qp (n,): scratch.

    Without free internal motions the state is base moved by h along the closure's
    tangent (e_k on q_k, G_p e_k = gp[:, k] on the passive dofs), not closed: it is off
    the closure by O(h^2), the same on both sides of the base, so the central difference
    is that of the closed states to O(h^2), without a Newton iteration. With free internal
    motions the closure's path among them depends on where Newton's normal matrix is
    formed (not on the tangent alone): the state is closed from the base, as the reference
    closes it."""
    if t.n_internal > 0:
        qp[:] = qa
        qp[k] = qa[k] + h
        if not assemble(t, base, base, False, qp, qpos, w):
            return np.nan
        state_dynamics(t, qpos, qd, qdd, w, tau)
    else:
        vel = w.pred  # (nv,) scratch until the kinematics
        vel[:] = 0.0
        vel[t.adof[k]] = 1.0
        for i in range(t.pdof.shape[0]):
            vel[t.pdof[i]] = gp[i, k]
        qpos[:] = base
        integrate_pos(t, qpos, vel, h, w.small)
        kinematics(t, qpos, w)
        constraints(t, qpos, w)
        _step_efforts(t, qpos, qd, qdd, w, tau)
    if sing_mode == 2:
        return rayleigh_singularity(t, w.jac, vecs)
    return singularity(t, w.jac, w) if sing_mode == 1 else 0.0


@jit()
def _position_partials(
    t, base, qa, gp, qd, qdd, steps, sing_mode, vecs, w, qpos, buf, dtau_i, dqpos_i, dsing_i
):  # pragma: no cover - compiled
    """dtau_i[0, k, :], dqpos_i[k, :] and dsing_i[k] at the base closure base (nq,) with
    passive rate map gp (n_p, n): the efforts, coordinates and singularity measure at the
    states q_k +- h of :func:`_step_state`, differenced. The caller has zeroed them: a
    step whose closure fails (either side) leaves its partials at 0."""
    n, nq = qa.shape[0], base.shape[0]
    tp, tm = buf[0], buf[1]
    pos_p = np.empty(nq)
    qp = np.empty(n)
    for k in range(n):
        h = steps[0, k]
        s_p = _step_state(t, base, qa, qp, k, h, gp, qd, qdd, sing_mode, vecs, w, qpos, tp)
        if np.isnan(s_p):
            continue
        pos_p[:] = qpos
        s_m = _step_state(t, base, qa, qp, k, -h, gp, qd, qdd, sing_mode, vecs, w, qpos, tm)
        if np.isnan(s_m):
            continue
        for a in range(n):
            dtau_i[0, k, a] = _diff(tp[a], tm[a], h)
        for j in range(nq):
            dqpos_i[k, j] = _diff(pos_p[j], qpos[j], h)
        dsing_i[k] = _diff(s_p, s_m, h) if sing_mode > 0 else 0.0


@jit(nogil=True)
def stencil_chunk(
    t, home, qa, qd, qdd, steps, lo, hi, want_sing, tau, ok, qpos_out, sing, dtau, dqpos, dsing
):  # pragma: no cover - compiled
    """Samples lo..hi-1 of :func:`stencil_batch`, in order from the home assembly."""
    n = qa.shape[1]
    w, wp = work(t), work(t)
    prev = home.copy()
    before = home.copy()
    qpos = home.copy()
    anchor = home.copy()
    qpos_p = home.copy()
    flags = np.zeros(2, dtype=np.bool_)
    buf = np.empty((2, n))
    k = w.gram.shape[0]
    gram, lu, rhs, vecs = np.empty((k, k)), np.empty((k, k)), np.empty((k, 1)), np.zeros((2, k))
    for i in range(lo, hi):
        dtau[i] = 0.0
        dqpos[i] = 0.0
        dsing[i] = 0.0
        sing[i] = 0.0
        if not next_state(t, qa[i], prev, before, anchor, flags, qpos, w):
            ok[i] = False
            tau[i] = np.nan
            qpos_out[i] = np.nan
            continue
        ok[i] = True
        qpos_out[i] = qpos
        state_dynamics(t, qpos, qd[i], qdd[i], w, tau[i])
        sing_mode = 0
        if want_sing:
            sing[i], known = singularity_vectors(t, w.jac, w, gram, lu, rhs, vecs)
            sing_mode = 2 if known else 1
        _rate_partials(t, qpos, qd[i], qdd[i], steps, w, buf, dtau[i])
        _accel_partials(t, w, dtau[i])
        _position_partials(
            t, qpos, qa[i], w.gp, qd[i], qdd[i], steps, sing_mode, vecs, wp, qpos_p, buf,
            dtau[i], dqpos[i], dsing[i],
        )  # fmt: skip


@jit(parallel=True, nogil=True)
def stencil_batch(
    t, home, qa, qd, qdd, steps, bounds, want_sing, tau, ok, qpos_out, sing, dtau, dqpos, dsing
):  # pragma: no cover - compiled
    """Efforts and central-difference partials of the states qa, qd, qdd (L, n) of one
    trajectory, in chunks bounds (c + 1,) (one thread each; one chunk: call
    :func:`stencil_chunk` directly) from the home assembly (nq,); steps (3, n): the step
    of q_k, q_dot_k, q_ddot_k. Out: tau (L, n), ok (L,), qpos_out (L, nq), sing (L,)
    (zeros unless want_sing), dtau (L, 3, n, n) [sample, order, joint moved, effort],
    dqpos (L, n, nq) and dsing (L, n): d / d q_k. Partials are 0 where the base fails."""
    for ch in prange(bounds.shape[0] - 1):
        stencil_chunk(
            t, home, qa, qd, qdd, steps, bounds[ch], bounds[ch + 1], want_sing,
            tau, ok, qpos_out, sing, dtau, dqpos, dsing,
        )  # fmt: skip
