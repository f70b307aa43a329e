"""Batches of states of an MJCF robot: closure, velocity maps and the inverse dynamics projection.

A batch of M actuated states is closed state by state (:func:`.closure.assemble`, in order,
warm-started; a :class:`WorkPool` splits it in contiguous chunks, one ``MjData`` each), then
the velocity and acceleration closure and the projection are batched in numpy:

* ``G_p = dqd_p / dqd_a`` from ``J_p G_p = -J_a`` (least squares; with free internal
  motions, the kinetic-energy-minimal solution, Gauss's principle);
* ``J_p qdd_p = -J_a qdd_a - Jdot qd``;
* MuJoCo's Newton-Euler on the tree less the passive forces, ``tau_tree = M qacc + c -
  f_passive``, projected by virtual power, ``tau_a = tau_tree,a + G_p^T tau_tree,p`` (the
  constraint forces do no work on closure-consistent velocities).

The equations are in ``docs/mjcf.md``.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import mujoco
import numpy as np

from .closure import Layout, Work, assemble, jacobian, new_work, velocity_terms

__all__ = ["Batch", "Home", "WorkPool", "closure", "passive_solve", "positions", "singularity"]

#: States per thread below which a batch is solved on the calling thread.
_MIN_CHUNK = 64


@dataclass(frozen=True)
class Home:
    """The assembled home pose: qpos (nq,), equality Jacobian (nrows, nv), mass matrix
    (nv, nv), structural rank of the scaled passive block and the free internal motions
    (passive coordinates less that rank)."""

    qpos: np.ndarray
    jac: np.ndarray
    mass: np.ndarray
    rank: int
    n_internal: int


@dataclass
class Batch:
    """Closure of M states: assembled mask (M,), qpos (M, nq), equality Jacobian (M, rows,
    nv), mass matrix (M, nv, nv), potential energy (M,), J, velocity map G_p (M, n_p, n) and
    efforts at the actuated coordinates (M, n), N m or N."""

    ok: np.ndarray
    qpos: np.ndarray
    jac: np.ndarray
    mass: np.ndarray
    epot: np.ndarray
    gp: np.ndarray | None = None
    tau: np.ndarray | None = None


class WorkPool:
    """``MjData`` per thread, reused across batches; :meth:`map` runs a batch in chunks."""

    def __init__(self, model: object, home: np.ndarray, threads: int) -> None:
        self._model = model
        self._home = home
        self._threads = threads
        self._lock = threading.Lock()
        self._pool: list[Work] = []

    def _acquire(self) -> Work:
        with self._lock:
            if self._pool:
                return self._pool.pop()
        return new_work(self._model, self._home)

    def _release(self, work: Work) -> None:
        with self._lock:
            self._pool.append(work)

    def map(self, fn: Callable[[Work, int], None], count: int) -> None:
        """Run ``fn(work, i)`` for i in order in contiguous chunks, one MjData per chunk;
        every chunk starts from the home assembly (the same branch whatever the chunking)."""
        n_chunks = max(1, min(self._threads, count // _MIN_CHUNK))
        bounds = np.linspace(0, count, n_chunks + 1).astype(int)

        def run(c: int) -> None:
            work = self._acquire()
            work.qpos = self._home.copy()
            work.before = None
            try:
                for i in range(bounds[c], bounds[c + 1]):
                    fn(work, i)
            finally:
                self._release(work)

        if n_chunks == 1:
            run(0)
        else:
            with ThreadPoolExecutor(n_chunks) as ex:
                list(ex.map(run, range(n_chunks)))


def positions(lay: Layout, pool: WorkPool, qa: np.ndarray, energy: bool = False) -> Batch:
    """Position closure of states qa (M, n), in order: qpos, J, M, ok (and with ``energy``
    the potential energy of gravity and springs, J, by ``mj_energyPos``)."""
    m = lay.model
    count = qa.shape[0]
    b = Batch(
        ok=np.zeros(count, dtype=bool),
        qpos=np.full((count, m.nq), np.nan),
        jac=np.zeros((count, lay.nrows, m.nv)),
        mass=np.zeros((count, m.nv, m.nv)),
        epot=np.full(count, np.nan),
    )

    def one(work: Work, i: int) -> None:
        if assemble(lay, work, qa[i]):
            d = work.data
            b.ok[i] = True
            b.qpos[i] = d.qpos
            b.jac[i] = jacobian(lay, d)
            mujoco.mj_fullM(m, d, b.mass[i])
            if energy:
                mujoco.mj_energyPos(m, d)
                b.epot[i] = d.energy[0]

    pool.map(one, count)
    return b


def passive_solve(
    lay: Layout, b: Batch, c: np.ndarray, lin: np.ndarray | None, n_internal: int
) -> np.ndarray:
    """Passive solution x (M, n_p, k) of J_p x = c (M, rows, k) (least squares, minimum
    norm over redundant rows); with internal motions (``n_internal`` > 0), the x that
    minimises x^T M_pp x / 2 + lin^T x (lin (M, n_p, k), default 0) on J_p x = c (Gauss's
    principle, by the KKT system)."""
    pdof = lay.pdof
    jp = b.jac[:, :, pdof]
    npd = pdof.size
    if n_internal == 0:
        jt = np.swapaxes(jp, 1, 2)
        a = jt @ jp
        tr = np.trace(a, axis1=1, axis2=2)[:, None, None] / max(npd, 1)
        a = a + (1e-16 * tr + 1e-300) * np.eye(npd)
        return np.linalg.solve(a, jt @ c)
    mpp = b.mass[:, pdof][:, :, pdof]
    rows = lay.nrows
    kkt = np.zeros((jp.shape[0], npd + rows, npd + rows))
    kkt[:, :npd, :npd] = mpp
    kkt[:, :npd, npd:] = np.swapaxes(jp, 1, 2)
    kkt[:, npd:, :npd] = jp
    scale = np.einsum("mij,mij->m", jp, jp) / np.maximum(np.trace(mpp, axis1=1, axis2=2), 1e-300)
    kkt[:, npd:, npd:] = -1e-16 * scale[:, None, None] * np.eye(rows)
    rhs = np.concatenate([np.zeros((c.shape[0], npd, c.shape[2])) if lin is None else -lin, c], 1)
    return np.linalg.solve(kkt, rhs)[:, :npd]


def _accelerations(
    lay: Layout,
    pool: WorkPool,
    home: Home,
    b: Batch,
    gp: np.ndarray,
    qvel: np.ndarray,
    qdd: np.ndarray,
) -> None:
    """Acceleration closure and the projected efforts ``b.tau`` (M, n) of the closed
    states in ``b`` with velocity map gp (M, n_p, n), velocities qvel (M, nv) and actuated
    accelerations qdd (M, n)."""
    m = lay.model
    count = qdd.shape[0]
    okq = b.ok
    gamma = np.zeros((count, lay.nrows))
    bias = np.zeros((count, m.nv))

    def one(work: Work, i: int) -> None:
        if okq[i]:
            gamma[i], bias[i] = velocity_terms(lay, work.data, b.qpos[i], qvel[i])

    pool.map(one, count)
    ja = b.jac[:, :, lay.adof]
    m_pa = b.mass[:, lay.pdof][:, :, lay.adof]
    # J_p qdd_p = -J_a qdd_a - Jdot qd (internal motions: Gauss's least constraint)
    c = -(np.einsum("mra,ma->mr", ja, qdd) + gamma)[:, :, None]
    lin = None
    if home.n_internal:
        lin = (np.einsum("mpa,ma->mp", m_pa, qdd) + bias[:, lay.pdof])[:, :, None]
    qacc = np.zeros((count, m.nv))
    qacc[:, lay.adof] = qdd
    qacc[:, lay.pdof] = passive_solve(lay, b, c, lin, home.n_internal)[:, :, 0]
    tree = np.einsum("mij,mj->mi", b.mass, qacc) + bias
    b.tau = tree[:, lay.adof] + np.einsum("mpa,mp->ma", gp, tree[:, lay.pdof])


def closure(
    lay: Layout,
    pool: WorkPool,
    home: Home,
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray | None,
    energy: bool = False,
) -> tuple[Batch, np.ndarray]:
    """Closure of states (M, n): position, velocity (batched) and, with qdd, acceleration
    and efforts; returns the batch (unassembled states hold the home pose, masked by
    ``ok``) and qvel (M, nv)."""
    m = lay.model
    b = positions(lay, pool, q, energy)
    count = q.shape[0]
    okq = b.ok
    b.qpos[~okq] = home.qpos
    b.jac[~okq] = home.jac
    b.mass[~okq] = home.mass
    qd = np.where(okq[:, None], qd, 0.0)
    ja = b.jac[:, :, lay.adof]
    m_pa = b.mass[:, lay.pdof][:, :, lay.adof]
    # G_p = dqd_p/dqd_a: J_p G_p = -J_a (kinetic-energy minimal along internal motions)
    gp = passive_solve(lay, b, -ja, m_pa, home.n_internal)
    b.gp = gp
    qvel = np.zeros((count, m.nv))
    qvel[:, lay.adof] = qd
    qvel[:, lay.pdof] = np.einsum("mpa,ma->mp", gp, qd)
    if qdd is not None:
        _accelerations(lay, pool, home, b, gp, qvel, np.where(okq[:, None], qdd, 0.0))
    return b, qvel


def singularity(lay: Layout, rank: int, b: Batch) -> np.ndarray:
    """Inverse condition number sigma_r / sigma_1 (M,) of the scaled passive block
    J_p diag(1/L or 1), r its structural rank (home pose); 0 where unassembled."""
    if rank == 0:
        return np.where(b.ok, 1.0, 0.0)
    jp = b.jac[:, :, lay.pdof] * lay.col_scale[lay.pdof]
    s = np.linalg.svd(jp, compute_uv=False)
    out = s[:, rank - 1] / np.maximum(s[:, 0], 1e-300)
    return np.where(b.ok, np.clip(out, 0.0, 1.0), 0.0)
