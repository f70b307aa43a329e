"""The per-state partials of the compiled MJCF path (the optimiser's linearisation).

For each sample (q, q_dot, q_ddot) of a trajectory the optimiser needs the efforts and
their central differences in every actuated q_k, q_dot_k and q_ddot_k, and those of the
passive coordinates and the singularity measure in q_k (``docs/optimizers.md``): 1 + 6 n
states per sample. :func:`stencil_batch` takes them from the structure instead of as
1 + 6 n independent states:

- the base state is assembled along the trajectory as :func:`._compiled_dynamics.motion_batch`
  assembles it (:func:`._compiled_dynamics.next_state`, one chunk per thread);
- the 4 n rate perturbations share the base's closure, kinematics and position dynamics
  (inertias, the passive rate map and its factor): only the velocity and acceleration
  closure and the inverse dynamics run again (:func:`._compiled_dynamics.rate_dynamics`);
  the singularity measure and the passive coordinates do not depend on the rates;
- the 2 n position perturbations are assembled from the base closure, a step of about
  1e-6 of the joint range away (one or two Newton iterations, no continuation), in a
  second work buffer so that the base's predictor state is kept.

The results are the same central differences ``(Y(+h) - Y(-h)) / (2 h)`` as the stacked
reference (:func:`parapath.problem.linearisation._numpy_partials`), 0 where a side is not
finite; they agree with it to the closure's tolerance over the step (tested).
"""

from __future__ import annotations

import numpy as np

from ...kernels.numba_jit import jit, prange
from ._compiled import assemble, work
from ._compiled_dynamics import next_state, rate_dynamics, singularity, state_dynamics


@jit(inline=True)
def _diff(plus, minus, h):  # pragma: no cover - compiled
    """(plus - minus) / (2 h), 0 where it is not finite."""
    v = (plus - minus) / (2.0 * h)
    return v if np.isfinite(v) else 0.0


@jit()
def _rate_partials(t, qpos, qd, qdd, steps, w, buf, dtau_i):  # pragma: no cover
    """dtau_i[d, k, :] for d = 1 (q_dot) and 2 (q_ddot) at the assembled base qpos (its
    kinematics and position dynamics in w): rate_dynamics of the base rates with one of
    them moved by +-h."""
    n = qd.shape[0]
    pd, pdd = qd.copy(), qdd.copy()
    tp, tm = buf[0], buf[1]
    for d in range(1, 3):
        for k in range(n):
            h = steps[d, k]
            src = qd if d == 1 else qdd
            dst = pd if d == 1 else pdd
            dst[k] = src[k] + h
            rate_dynamics(t, qpos, pd, pdd, w, tp)
            dst[k] = src[k] - h
            rate_dynamics(t, qpos, pd, pdd, w, tm)
            dst[k] = src[k]
            for a in range(n):
                dtau_i[d, k, a] = _diff(tp[a], tm[a], h)


@jit()
def _position_partials(
    t, base, qa, qd, qdd, steps, want_sing, w, qpos, buf, dtau_i, dqpos_i, dsing_i
):  # pragma: no cover - compiled
    """dtau_i[0, k, :], dqpos_i[k, :] and dsing_i[k] at the base closure base (nq,):
    each actuated coordinate moved by +-h and assembled from the base. The caller has
    zeroed them: a step whose closure fails (either side) leaves its partials at 0."""
    n, nq = qa.shape[0], base.shape[0]
    qp = qa.copy()
    tp, tm = buf[0], buf[1]
    pos_p = np.empty(nq)
    for k in range(n):
        h = steps[0, k]
        qp[k] = qa[k] + h
        if not assemble(t, base, base, False, qp, qpos, w):
            qp[k] = qa[k]
            continue
        pos_p[:] = qpos
        state_dynamics(t, qpos, qd, qdd, w, tp)
        s_p = singularity(t, w.jac, w) if want_sing else 0.0
        qp[k] = qa[k] - h
        good_m = assemble(t, base, base, False, qp, qpos, w)
        qp[k] = qa[k]
        if not good_m:
            continue
        state_dynamics(t, qpos, qd, qdd, w, tm)
        for a in range(n):
            dtau_i[0, k, a] = _diff(tp[a], tm[a], h)
        for j in range(nq):
            dqpos_i[k, j] = _diff(pos_p[j], qpos[j], h)
        dsing_i[k] = _diff(s_p, singularity(t, w.jac, w), h) if want_sing else 0.0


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
        if want_sing:
            sing[i] = singularity(t, w.jac, w)
        _rate_partials(t, qpos, qd[i], qdd[i], steps, w, buf, dtau[i])
        _position_partials(
            t, qpos, qa[i], qd[i], qdd[i], steps, want_sing, wp, qpos_p, buf,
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
