"""The linearisation of one design for the exact derivatives (:mod:`.derivatives`).

:func:`linearised`: the samples of a design (banded basis, control points, states z_0..z_3)
and the robot's per-state partials there (efforts, passive coordinates, singularity
measure against q, q_dot, q_ddot, by differences per state, central in q and q_dot,
forward in q_ddot (the efforts are affine in it): 1 + 5 n states per sample), once per
design and problem, kept for the gradient and the Jacobian at the same
x; :func:`evaluated` the evaluation of the design, likewise. Where the problem has a
compiled kernel the stencil runs on the robot's state loop
(:func:`parapath.kernels.derivatives.stencil_partials`), else in one batched numpy call.

:func:`band_sum` and :func:`band_csr` are the chain through the banded basis and T:
compiled (:mod:`parapath.kernels.derivatives`) where numba is there, else by
:func:`chain` (numpy, the reference; ``compiled=False``).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..kernels import numba_available
from ..kernels.derivatives import band_gradient, band_rows, stencil_partials
from ..trajectory import BandedBasis
from .sampling import states_of

if TYPE_CHECKING:
    from .trajectory_problem import TrajectoryProblem

__all__ = [
    "STEP_Q",
    "STEP_RATES",
    "Linearised",
    "band_csr",
    "band_sum",
    "chain",
    "evaluated",
    "linearise",
    "linearised",
    "remember",
    "sample_rows",
    "variable_index",
]

#: Per-state difference steps (central in q, q_dot; forward in q_ddot), relative to each
#: actuated joint's range (and that range over T, T^2 for the speeds and accelerations):
#: q to O(h^2) ~ 1e-12, rounding ~ 1e-16 / 1e-6 relative; q_dot, q_ddot exact (quadratic,
#: affine) up to rounding.
STEP_Q = 1e-6
STEP_RATES = 1e-4


@dataclass(frozen=True, eq=False)
class Linearised:
    """One design's samples and the per-state partials of the robot's quantities.

    ``z`` (4, n, L): q .. q_dddot; ``dtau`` (n, 3, n, L): d tau_j / d z_{d,k} for d = 0..2;
    ``dpassive`` (n_p, n, L) and ``dsing`` (1, n, L): d / d q_k; ``tau``, ``passive``,
    ``sing`` the values, ``ok`` (L,).
    """

    basis: BandedBasis
    cp: np.ndarray
    T: float
    z: np.ndarray
    tau: np.ndarray
    ok: np.ndarray
    dtau: np.ndarray
    dpassive: np.ndarray
    dsing: np.ndarray


def _per_state(
    problem: TrajectoryProblem, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(tau (n, M), passive (n_p, M), singularity (M,), ok (M,)) of joint-first states:
    the compiled kernel's batched inverse dynamics when the problem has one, else the
    robot's numpy ``motion``."""
    kernel = problem.compiled_kernel
    if kernel is not None:
        r = kernel.inverse_dynamics(q, qd, qdd)
        return r["tau"], r["passive"], r["singularity"], r["ok"]
    with np.errstate(all="ignore"):
        mo = problem.robot.motion(q, qd, qdd, singularity=True)
    m = q.shape[1]
    sing = np.ones(m) if mo.singularity is None else np.asarray(mo.singularity)
    return mo.tau, mo.passive.reshape(-1, m), sing, np.asarray(mo.ok)


def _differences(values: np.ndarray, n_states: int, steps: np.ndarray) -> np.ndarray:
    """Differences (rows, 3, n, L) from stacked values (rows, L * (1 + 5 n)): column block
    0 is the base, 1 + 2 (d n + k) is +h_{d,k} and the next -h_{d,k} for d = 0, 1 (central),
    1 + 4 n + k is +h_{2,k} (forward: the efforts are affine in q_ddot); 0 where not
    finite."""
    rows, n = values.shape[0], steps.shape[1]
    v = values.reshape(rows, 1 + 5 * n, n_states)
    plus, minus = v[:, 1 : 1 + 4 * n : 2], v[:, 2 : 1 + 4 * n : 2]
    d = np.empty((rows, 3 * n, n_states))
    d[:, : 2 * n] = (plus - minus) / (2.0 * steps[:2].ravel()[None, :, None])
    d[:, 2 * n :] = (v[:, 1 + 4 * n :] - v[:, :1]) / steps[2][None, :, None]
    d = np.where(np.isfinite(d), d, 0.0)
    return d.reshape(rows, 3, n, n_states)


def _steps(problem: TrajectoryProblem, T: float) -> np.ndarray:
    """Per-state central-difference steps (3, n): q, q_dot, q_ddot of each joint."""
    span = np.array([j.upper - j.lower for j in problem.robot.actuated])
    return np.stack([STEP_Q * span, STEP_RATES * span / T, STEP_RATES * span / T**2])


def _numpy_partials(problem: TrajectoryProblem, z: np.ndarray, steps: np.ndarray) -> dict:
    """The per-state partials of :func:`parapath.kernels.derivatives.stencil_partials`,
    by one batched call of :func:`_per_state` on the stacked stencil (1 + 5 n states per
    sample): the reference, and the path of robots without a compiled kernel."""
    n, L = z.shape[1], z.shape[2]
    # States: the base, then +h and -h for each (derivative order d = q, q_dot; joint k),
    # then +h for each joint's q_ddot (the efforts are affine in it).
    stack = np.repeat(z[:3, :, None, :], 1 + 5 * n, axis=2)  # (3, n, 1 + 5n, L)
    for k in range(n):
        for d in range(2):
            c = 1 + 2 * (d * n + k)
            stack[d, k, c] += steps[d, k]
            stack[d, k, c + 1] -= steps[d, k]
        stack[2, k, 1 + 4 * n + k] += steps[2, k]
    flat = stack.reshape(3, n, -1)
    tau, passive, sing, ok = _per_state(problem, flat[0], flat[1], flat[2])
    return {
        "tau": tau[:, :L],
        "ok": np.asarray(ok[:L], dtype=bool),
        "dtau": _differences(tau, L, steps),  # (n, 3, n, L)
        "dpassive": _differences(passive, L, steps)[:, 0],  # (n_p, n, L)
        "dsing": _differences(np.asarray(sing, float)[None], L, steps)[:, 0],  # (1, n, L)
    }


def linearise(problem: TrajectoryProblem, x: np.ndarray, compiled: bool = True) -> Linearised:
    """The samples of one checked design (1, n_var) on the grid and the constraint points,
    and the robot's per-state partials there: by the compiled stencil of the robot's state
    loop where the problem has a compiled kernel (and ``compiled``), else by the robot's
    own ``motion_partials`` where it has one (MJCF robots on their compiled path), else by
    one batched numpy call of 1 + 5 n states each (also with ``compiled=False``)."""
    sampling = problem.sampling
    basis = sampling.basis(problem.n_grid, True)
    cp = sampling.control_points(x)
    T = float(x[0, -1])
    z = np.stack(states_of(basis, cp, x[:, -1]))[:, :, 0, :]  # (4, n, L)
    steps = _steps(problem, T)
    kernel = problem.compiled_kernel
    robot_partials = getattr(problem.robot, "motion_partials", None)
    r = None
    if compiled and kernel is not None and numba_available():
        r = stencil_partials(kernel.drivers, kernel.consts, z, steps)
    elif compiled and robot_partials is not None:
        r = robot_partials(z[0], z[1], z[2], steps)
    if r is None:
        r = _numpy_partials(problem, z, steps)
    return Linearised(basis, cp, T, z, r["tau"], r["ok"], r["dtau"], r["dpassive"], r["dsing"])


#: The last design's linearisation and evaluations, per problem: SLSQP asks for the
#: gradient and the Jacobian at the same x, one after the other (one linearisation and one
#: evaluation serve both).
_CACHE: weakref.WeakKeyDictionary[Any, dict[str, Any]] = weakref.WeakKeyDictionary()


def _cached(problem: TrajectoryProblem, x: np.ndarray) -> dict[str, Any]:
    """The cache entry of the checked design x (1, n_var), a fresh one if x is new."""
    key = x.tobytes()
    entry = _CACHE.get(problem)
    if entry is None or entry["key"] != key:
        entry = {"key": key, "ev": {}}
        _CACHE[problem] = entry
    return entry


def linearised(problem: TrajectoryProblem, x: np.ndarray) -> Linearised:
    """:func:`linearise` of the checked design x (1, n_var), once per design."""
    entry = _cached(problem, x)
    if "lin" not in entry:
        entry["lin"] = linearise(problem, x)
    return entry["lin"]


def remember(problem: TrajectoryProblem, x: np.ndarray, smoothing: float, ev: Any) -> None:
    """Keep ``problem.evaluate(x, sample_constraints=True, smoothing=smoothing)`` = ``ev``
    of the checked design x (1, n_var) for :func:`evaluated` (x becomes the cached design)."""
    _cached(problem, x)["ev"].setdefault(smoothing, ev)


def evaluated(problem: TrajectoryProblem, x: np.ndarray, smoothing: float | None) -> Any:
    """``problem.evaluate(x, sample_constraints=True, smoothing=...)`` of the checked design
    x (1, n_var), once per design and smoothing; ``smoothing=None``: any smoothing already
    evaluated (for g, which does not depend on it), else the exact one."""
    evs = _cached(problem, x)["ev"]
    if smoothing is None:
        if evs:
            return next(iter(evs.values()))
        smoothing = 0.0
    if smoothing not in evs:
        evs[smoothing] = problem.evaluate(x, sample_constraints=True, smoothing=smoothing)
    return evs[smoothing]


# ------------------------------------------------------------------ the chain to x


def variable_index(problem: TrajectoryProblem) -> np.ndarray:
    """Design-vector index of every control point (n, m), -1 where it is fixed."""
    rest = problem.rest_to_rest
    idx = np.full((rest.n_joints, rest.n_ctrl), -1, dtype=np.intp)
    free = np.arange(rest.n_joints * rest.n_free).reshape(rest.n_joints, rest.n_free)
    idx[:, rest.free_slice] = free
    return idx


def chain(
    partials: np.ndarray,
    values: np.ndarray,
    start: np.ndarray,
    z: np.ndarray | None,
    T: float,
    var: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows' derivatives with respect to the design vector.

    Parameters
    ----------
    partials : ndarray (R, 4, n)
        dY_R / dz_{d,k} of each row R (d = q .. q_dddot).
    values, start : ndarray (R, 4, W), (R,)
        The banded basis at each row's sample.
    z : ndarray (R, 4, n) or None
        The states at each row's sample (for d/dT; None: Y does not depend on T).

    Returns
    -------
    (cols (R, n, W), vals (R, n, W), dT (R,)): the free control points' columns (-1:
    fixed) and the derivatives, and the derivative with respect to T.
    """
    scale = T ** -np.arange(4.0)
    vals = np.einsum("rdk,rdw,d->rkw", partials, values, scale, optimize=False)
    idx = start[:, None] + np.arange(values.shape[-1])  # (R, W)
    cols = var[:, idx].transpose(1, 0, 2)  # (R, n, W)
    if z is None:
        dT = np.zeros(partials.shape[0])
    else:
        dT = -np.einsum("rdk,rdk,d->r", partials, z, np.arange(4.0), optimize=False) / T
    return cols, vals, dT


def band_sum(
    partials: np.ndarray,
    values: np.ndarray,
    start: np.ndarray,
    z: np.ndarray,
    T: float,
    var: np.ndarray,
    weights: np.ndarray,
    compiled: bool = True,
) -> tuple[np.ndarray, float]:
    """(sum_r weights_r dY_r/dx (n_var,) with 0 at T, sum_r weights_r dY_r/dT) of rows
    with partials (R, 4, n) at samples of basis values (4, R, W), starts (R,) and states
    z (4, n, R): compiled (:func:`parapath.kernels.derivatives.band_gradient`) when numba
    is there and ``compiled``, else by :func:`chain` (the reference)."""
    grad = np.zeros(int(var.max()) + 2)
    if compiled and numba_available():
        return grad, band_gradient(partials, values, start, z, T, var, weights, grad)
    cols, vals, dT = chain(
        partials, np.moveaxis(values, 0, 1), start, np.moveaxis(z, -1, 0), T, var
    )
    keep = cols >= 0
    np.add.at(grad, cols[keep], (vals * weights[:, None, None])[keep])
    return grad, float(weights @ dT)


def band_csr(
    partials: np.ndarray,
    values: np.ndarray,
    start: np.ndarray,
    z: np.ndarray | None,
    T: float,
    var: np.ndarray,
    factor: np.ndarray,
    sample: np.ndarray,
    compiled: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows with partials (R, 4, n), each times ``factor`` (R,) (0: an empty row), at the
    samples ``sample`` (R,) of basis values (4, S, W), starts (S,) and states z (4, n, S)
    (None: no T column), as a CSR block (indptr (R + 1,), indices, data), exact zeros
    left out: compiled (:func:`parapath.kernels.derivatives.band_rows`) when numba is
    there and ``compiled``, else from :func:`chain` (the reference)."""
    t_col = int(var.max()) + 1
    if compiled and numba_available():
        return band_rows(partials, values, start, z, T, var, t_col, factor, sample)
    part = np.where((factor != 0.0)[:, None, None], partials * factor[:, None, None], 0.0)
    z_rows = None if z is None else np.moveaxis(z[:, :, sample], -1, 0)
    cols, vals, dT = chain(
        part, np.moveaxis(values[:, sample], 0, 1), start[sample], z_rows, T, var
    )
    R = partials.shape[0]
    cols = np.concatenate([cols.reshape(R, -1), np.full((R, 1), t_col)], axis=1)
    vals = np.concatenate([vals.reshape(R, -1), dT[:, None]], axis=1)
    keep = (cols >= 0) & (vals != 0.0)
    indptr = np.concatenate([[0], np.cumsum(keep.sum(axis=1))]).astype(np.int64)
    return indptr, cols[keep].astype(np.int64), vals[keep]


def sample_rows(lin: Linearised, samples: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """The banded basis values (4, R, W) and start (R,) at the given sample indices
    (None: every sample)."""
    if samples is None:
        return lin.basis.values, lin.basis.start
    return lin.basis.values[:, samples], lin.basis.start[samples]
