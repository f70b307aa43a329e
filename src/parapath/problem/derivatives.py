"""Exact derivatives of the cost and of the per-sample constraints (docs/optimizers.md).

The sampled states are linear and local in the control points (the banded basis: a sample
depends on the 5 control points of its span) and T enters by scaling (z_d = B_d p / T^d for
z_0..z_3 = q, q_dot, q_ddot, q_dddot, sample times u T, quadrature step T / (N - 1)). So
every derivative is the chain

    d Y_s / d p[k, start_s + r] = sum_d dY_s/dz_{d,k} B_d[s, r] / T^d,
    d Y_s / d T                 = -sum_{d, k} dY_s/dz_{d,k} d z_{d,k,s} / T,

and only the per-state partials dY/dz of the robot's quantities (efforts, passive
coordinates, singularity measure, platform position) come from the robot: by
differences per state, batched over every sample in one ``motion`` call (the compiled
kernel's batched inverse dynamics where the problem has one). The efforts are affine in
q_ddot and quadratic in q_dot, so a forward difference in q_ddot and central ones in
q_dot are exact for any step (1 + 5 n states per sample); the central ones in q are
accurate to O(h^2). The drive model's partials are analytic
(:meth:`parapath.actuators.ActuatorSet.motor_partials`). The exact |x| and max(x, 0) of the
energy measures get their derivative almost everywhere (sign(x), x > 0); the electrical
measures add the graded windows of the drive quadrature
(:meth:`parapath.trajectory.quadrature.DriveWindows.correction_partials`).

Cost (docs/optimizers.md, section 2.2): one linearisation and one evaluation per design,
kept for the gradient and the Jacobian at the same x (:func:`linearised`); where the
problem has a compiled kernel the stencil runs on the robot's state loop, and the chain
is summed in numba (:mod:`parapath.kernels.derivatives`); the numpy forms here
(``compiled=False``) are the reference.

:func:`whole_differences` (central differences of the whole evaluation, 2 n_var + 1
trajectories) is the reference the tests hold these to.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from ..trajectory import banded_basis
from ..trajectory.quadrature import drive_windows, kink_locator
from .energy import EnergyMeasure, drive_kinks, simpson_weights
from .limits import Constraint
from .linearisation import (
    STEP_Q,
    Linearised,
    band_csr,
    band_sum,
    evaluated,
    linearised,
    sample_rows,
    variable_index,
)
from .path import path_samples
from .sampling import states_of

if TYPE_CHECKING:
    from .trajectory_problem import TrajectoryProblem

__all__ = [
    "REFERENCE_STEP",
    "constraint_jacobian",
    "objective_gradient",
    "whole_differences",
]

#: Step of the reference differences of the whole evaluation, in design units (rad, m, s):
#: truncation ~1e-14, rounding ~1e-16 / 1e-7 relative; small, so that a kink of an exact
#: measure (|x|, max(x, 0)) or of a min (the Delta's singularity measure) rarely falls
#: within a step.
REFERENCE_STEP = 1e-7
# ------------------------------------------------------------------ energy and cost


def _energy_partials(problem: TrajectoryProblem, lin: Linearised, eps: float) -> np.ndarray:
    """d(integrand_s)/dz_{d,k} (N, 4, n) on the quadrature grid (the first N samples)."""
    N = problem.n_grid
    n = lin.z.shape[1]
    ok = lin.ok[:N]
    tau, dtau = lin.tau[:, :N], lin.dtau[..., :N]  # (n, N), (n, 3, n, N)
    if not ok.all():  # the energy's masked efforts
        tau = np.where(ok[None], tau, 0.0)
        dtau = np.where(ok[None, None, None], dtau, 0.0)
    qd, qdd = lin.z[1, :, :N], lin.z[2, :, :N]
    measure = problem.energy_measure
    if measure.electrical:
        phi = _electrical_partials(problem, eps)(tau[:, None], qd[:, None], qdd[:, None])
        phi_tau, phi_qd, phi_qdd = phi[:, :, 0]
    else:
        power = tau * qd
        if measure is EnergyMeasure.TORQUE_SQUARED:
            phi_tau, phi_qd = 2.0 * tau, np.zeros_like(tau)
        else:
            if measure is EnergyMeasure.NET:
                a = np.ones_like(power)
            elif measure is EnergyMeasure.POSITIVE:
                a = (
                    0.5 * (1.0 + power / np.sqrt(power * power + eps * eps))
                    if eps > 0.0
                    else (power > 0.0).astype(float)
                )
            else:  # absolute, mean_absolute_power
                a = power / np.sqrt(power * power + eps * eps) if eps > 0.0 else np.sign(power)
            phi_tau, phi_qd = a * qd, a * tau
        phi_qdd = np.zeros_like(tau)
    if measure.electrical:  # the graded windows of the drive quadrature, per sample
        act = problem.actuators
        if act is None:  # the problem refuses this at construction
            raise ValueError(f"energy measure {measure.value!r} needs actuators")
        grid = (tau[:, None], qd[:, None], qdd[:, None])  # (n, 1, N)
        kinks = drive_kinks(act, eps)
        at = kink_locator(*grid, kinks)
        win = drive_windows(grid[1], kinks(*grid), at, act.switch_speed)
        ts, qds, qdds = (win.gather(a) for a in grid)
        zone = win.correction_partials(_electrical_partials(problem, eps), ts, qds, qdds)
        extra = np.zeros((N, 3, n))  # samples first: a sample in two windows adds up
        np.add.at(extra, win.sample, np.moveaxis(zone, -1, 0))
        extra = np.moveaxis(extra, 0, -1)
        # The caller weights sample s by simpson_s c; the zone term is c * extra.
        extra /= simpson_weights(N)
        phi_tau, phi_qd, phi_qdd = phi_tau + extra[0], phi_qd + extra[1], phi_qdd + extra[2]
    out = np.zeros((N, 4, n))
    out[:, :3] = np.einsum("jn,jdkn->ndk", phi_tau, dtau, optimize=False)
    out[:, 1] += phi_qd.T
    out[:, 2] += phi_qdd.T
    return out


def _electrical_partials(problem: TrajectoryProblem, eps: float):
    """The partials (3, n, P, M) of the drawn power (W) with respect to each joint's tau,
    q_dot and q_ddot, as a function of joint-first states (n, P, M)."""
    act = problem.actuators
    if act is None:  # the problem refuses this at construction
        raise ValueError(f"energy measure {problem.energy_measure.value!r} needs actuators")

    def partials(tau: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        part = act.motor_partials(tau, qd, qdd)
        slope = act.drawn_partials(part["p_e"], eps)
        return np.stack([slope * part["dp_dtau"], slope * part["dp_dqd"], slope * part["dp_dqdd"]])

    return partials


def objective_gradient(
    problem: TrajectoryProblem, x: np.ndarray, smoothing: float = 0.0, compiled: bool = True
) -> tuple[float, np.ndarray]:
    """The cost f and its gradient (n_var,) at one design (n_var,), from the structure.

    f = w1 E / E0 + w2 T / T0 with E = c(T) sum_s w_s phi_s (composite Simpson, c = T /
    (N - 1), or 1 / (N - 1) for the mean-power measures; the electrical measures add the
    graded end zones of the drive quadrature). ``compiled``: the chain summed by numba
    where it is there (False: the numpy reference, for the tests).
    """
    x = problem.check_x(x)[:1]
    ev = evaluated(problem, x, float(smoothing))
    eps = smoothing * problem.power_scale
    lin = linearised(problem, x)
    N = problem.n_grid
    values, start = lin.basis.values[:, :N], lin.basis.start[:N]
    mean = problem.energy_measure in (
        EnergyMeasure.MEAN_ABSOLUTE_POWER,
        EnergyMeasure.MEAN_ELECTRICAL_POWER,
    )
    c = (1.0 if mean else lin.T) / (N - 1)
    wq = simpson_weights(N) * c
    var = variable_index(problem)
    partials = _energy_partials(problem, lin, eps)
    grad_e, dT = band_sum(partials, values, start, lin.z[:, :, :N], lin.T, var, wq, compiled)
    energy = float(ev.energy[0])
    grad_e[-1] = dT + (0.0 if mean else energy / lin.T)
    w1, w2 = problem.weights
    grad = w1 * grad_e / problem.energy_guess
    grad[-1] += w2 / problem.time_guess
    return float(ev.f[0]), grad


# ------------------------------------------------------------------ constraints


def _state_partials(problem: TrajectoryProblem, lin: Linearised, c: Constraint) -> np.ndarray:
    """d value / d z_{d,k} of a per-state constraint's quantity, (comp, L, 4, n)."""
    n, L = lin.z.shape[1], lin.z.shape[2]
    rows = c.bound.size
    out = np.zeros((rows, L, 4, n))
    d_of = {"q": 0, "q_dot": 1, "q_ddot": 2, "q_dddot": 3}
    if c.key in d_of:
        for r in range(rows):
            out[r, :, d_of[c.key], r] = 1.0
    elif c.key == "tau":
        out[:, :, :3] = np.moveaxis(lin.dtau, -1, 1)
    elif c.key == "passive":
        out[:, :, 0] = np.moveaxis(lin.dpassive, -1, 1)
    elif c.key == "singularity":
        out[:, :, 0] = np.moveaxis(lin.dsing, -1, 1)
    elif c.key.startswith("motor_"):
        act = problem.actuators
        if act is None:  # the problem builds motor constraints only with a drive model
            raise ValueError(f"constraint {c.name} needs actuators")
        qd, qdd = lin.z[1][:, None], lin.z[2][:, None]
        part = act.motor_partials(lin.tau[:, None], qd, qdd)
        if c.key == "motor_speed":
            out[np.arange(n), :, 1, np.arange(n)] = act.ratio[:, None]
        else:
            f = 1.0 if c.key == "motor_torque" else 1.0 / act.torque_constant
            f = np.broadcast_to(f, (n,))[:, None]
            # tau_m of drive j: through tau_j (which depends on every state) and directly
            # through q_dot_j, q_ddot_j.
            out[:, :, :3] = np.moveaxis(
                lin.dtau * (f * part["dtau_m_dtau"][:, 0])[:, None, None], -1, 1
            )
            out[np.arange(n), :, 1, np.arange(n)] += f * part["dtau_m_dqd"][:, 0]
            out[np.arange(n), :, 2, np.arange(n)] += f * part["dtau_m_dqdd"][:, 0]
    else:
        raise ValueError(f"constraint {c.name} (key {c.key!r}) has no derivative")
    return out


def _path_partials(
    problem: TrajectoryProblem, lin: Linearised, distance, u: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """d distance(platform(q(u))) / d q_k at normalised times u (R,) by central
    differences in q (2 n platform poses per point): (partials (R, 4, n), basis values
    (4, R, W), start (R,)). The path quantities do not depend on T (q(u) does not)."""
    basis = banded_basis(problem.n_ctrl, np.clip(u, 0.0, 1.0), 3)
    q = states_of(basis, lin.cp, np.array([lin.T]))[0][:, 0, :]  # (n, R)
    n, R = q.shape
    span = np.array([j.upper - j.lower for j in problem.robot.actuated])
    h = STEP_Q * span
    stack = np.repeat(q[:, None, :], 2 * n, axis=1)  # (n, 2n, R)
    for k in range(n):
        stack[k, 2 * k] += h[k]
        stack[k, 2 * k + 1] -= h[k]
    with np.errstate(all="ignore"):
        pos = problem.robot.platform_pose(np.moveaxis(stack, 0, -1))[0]  # (2n, R, 3)
        dist = distance(pos)  # (2n, R)
    grad = (dist[0::2] - dist[1::2]) / (2.0 * h[:, None])  # (n, R)
    out = np.zeros((R, 4, n))
    out[:, 0] = np.where(np.isfinite(grad), grad, 0.0).T
    return out, basis.values, basis.start


def _path_rows(
    problem: TrajectoryProblem, lin: Linearised, c: Constraint, d: dict[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(samples (R,), partials (R, 4, n), values (R, 4, W), start (R,)) of a keep-out or
    via constraint: the derivative where each value is attained (the sample, or the
    continuous minimum between samples: an envelope, so the time of the minimum is held)."""
    path = problem.path
    assert path is not None  # only called for path constraints
    i = int(c.key.removeprefix("keep_out").removeprefix("via")) - 1
    u_at = d[f"{c.key}_u"][0, 0]  # (L,)
    if c.key.startswith("keep_out"):

        def distance(p: np.ndarray) -> np.ndarray:
            return path.box_distances(p)[i]

        samples = np.arange(u_at.size)
    else:

        def distance(p: np.ndarray) -> np.ndarray:
            return path.via_distances(p)[i]

        samples = np.array([int(np.argmin(d[c.key][0, 0]))])
    partials, values, start = _path_partials(problem, lin, distance, u_at[samples])
    return samples, partials, values, start


def constraint_jacobian(
    problem: TrajectoryProblem,
    x: np.ndarray,
    smoothing: float = 0.0,
    compiled: bool = True,
    rows: np.ndarray | None = None,
) -> tuple[np.ndarray, sp.csr_matrix]:
    """The per-sample constraints g (n_g,) of one design (n_var,) and their Jacobian
    (n_g, n_var) as a CSR matrix: a row of sample s has the 5 control points of its span
    per joint (those that are free) and T. ``rows``: the indices of the rows to fill (the
    others are left empty: a local solver's working set); None: every row. ``compiled``:
    assembled by numba where it is there (False: the numpy reference, for the tests)."""
    del smoothing  # g does not depend on the energy's smoothing
    x = problem.check_x(x)[:1]
    g = np.asarray(evaluated(problem, x, None).g)[0]
    want = np.ones(g.size, bool) if rows is None else np.zeros(g.size, bool)
    if rows is not None:
        want[np.asarray(rows, dtype=np.intp)] = True
        if not want.any():  # no row asked for (an empty working set)
            return g, _place([], g.size, problem.n_var)
    lin = linearised(problem, x)
    var = variable_index(problem)
    L = lin.z.shape[2]
    path_d: dict[str, np.ndarray] | None = None
    # The per-state rows of every constraint in one block (one call of the chain), the
    # path constraints' rows (their own basis) one block each; then placed by row.
    state: dict[str, list[np.ndarray]] = {"rows": [], "part": [], "factor": [], "sample": []}
    blocks = []
    offset = 0
    for c in problem.constraints:
        if not c.gradient:
            continue
        n_rows = c.bound.size * (L if c.over == "every" else 1)
        at, offset = offset, offset + n_rows
        if not want[at : at + n_rows].any():
            continue
        sign = 1.0 if c.upper else -1.0
        if c.key.startswith(("keep_out", "via")):
            if path_d is None:
                path_d = _path_values(problem, lin, x)
            samples, partials, values, start = _path_rows(problem, lin, c, path_d)
            block_rows = at + (np.arange(samples.size) if c.over == "every" else np.zeros(1, int))
            ok = lin.ok[samples] if c.needs_assembly else np.ones(samples.size, bool)
            ok = ok & np.isfinite(path_d[c.key][0, 0, samples])
            factor = np.where(ok & want[block_rows], sign / c.scale, 0.0)
            block = band_csr(
                partials,
                values,
                start,
                None,
                lin.T,
                var,
                factor,
                np.arange(block_rows.size),
                compiled,
            )
            blocks.append((block_rows, block))
            continue
        partials = _state_partials(problem, lin, c)  # (comp, L, 4, n)
        ok = lin.ok if c.needs_assembly else np.ones(L, bool)
        for r in range(partials.shape[0]):
            sel = np.flatnonzero(want[at + r * L : at + (r + 1) * L])
            if sel.size == 0:
                continue
            factor = np.where(ok[sel], sign / c.scale, 0.0)
            if c.absolute:  # d|v| = sign(v) dv (almost everywhere)
                factor = factor * np.sign(_raw_values(problem, lin, c, r)[sel])
            state["rows"].append(at + r * L + sel)
            state["factor"].append(factor)
            state["sample"].append(sel)
            state["part"].append(partials[r, sel])
    if state["rows"]:
        block = band_csr(
            np.concatenate(state["part"]),
            *sample_rows(lin, None),
            lin.z,
            lin.T,
            var,
            np.concatenate(state["factor"]),
            np.concatenate(state["sample"]),
            compiled,
        )
        blocks.append((np.concatenate(state["rows"]), block))
    return g, _place(blocks, g.size, problem.n_var)


def _path_values(problem: TrajectoryProblem, lin: Linearised, x: np.ndarray) -> dict:
    """The path quantities of one checked design x (1, n_var) (:func:`.path.path_samples`:
    the keep-out and via distances and the times of their minima) from the linearisation's
    states and assembly flags: the robot's dynamics are not evaluated again."""
    path = problem.path
    assert path is not None  # only called for path constraints
    u = np.asarray(problem.sampling.normalised_times(problem.n_grid, True), dtype=float)
    q, ok = lin.z[0][:, None, :], lin.ok[None, :]
    return path_samples(problem.robot, problem.sampling, path, x, q, ok, u)


def _place(
    blocks: list[tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray]]],
    n_rows: int,
    n_cols: int,
) -> sp.csr_matrix:
    """One CSR matrix (n_rows, n_cols) from CSR blocks of given (ascending) rows."""
    if not blocks:  # every row empty
        empty = (np.zeros(0), np.zeros(0, np.int64), np.zeros(n_rows + 1, np.int64))
        return sp.csr_matrix(empty, shape=(n_rows, n_cols))
    if len(blocks) == 1 and blocks[0][0].size == n_rows:  # every row, in order
        indptr, indices, data = blocks[0][1]
        return sp.csr_matrix((data, indices, indptr), shape=(n_rows, n_cols))
    counts = np.zeros(n_rows, dtype=np.int64)
    for rows, (indptr, _, _) in blocks:
        counts[rows] = np.diff(indptr)
    indptr = np.concatenate([[0], np.cumsum(counts)])
    indices = np.empty(indptr[-1], dtype=np.int64)
    data = np.empty(indptr[-1])
    for rows, (bptr, bind, bdat) in blocks:
        # entry j of the block's row i goes to indptr[rows[i]] + j - bptr[i]
        at = np.repeat(indptr[rows] - bptr[:-1], np.diff(bptr)) + np.arange(bptr[-1])
        indices[at] = bind
        data[at] = bdat
    return sp.csr_matrix((data, indices, indptr), shape=(n_rows, n_cols))


def _raw_values(problem: TrajectoryProblem, lin: Linearised, c: Constraint, r: int) -> np.ndarray:
    """Component r of an absolute constraint's signed quantity (L,) (rates, motor)."""
    d_of = {"q_dot": 1, "q_ddot": 2, "q_dddot": 3}
    if c.key in d_of:
        return lin.z[d_of[c.key], r]
    act = problem.actuators
    if act is None or not c.key.startswith("motor_"):
        raise ValueError(f"constraint {c.name} (key {c.key!r}) has no derivative")
    states = act.motor_states(lin.tau[:, None], lin.z[1][:, None], lin.z[2][:, None])
    return states[c.key][r, 0]


# ------------------------------------------------------------------ the reference


def whole_differences(
    problem: TrajectoryProblem, x: np.ndarray, smoothing: float = 0.0, h: float = REFERENCE_STEP
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """(f, grad f (n_var,), g (n_g,), dg/dx (n_g, n_var)) of one design by central
    differences of the whole evaluation (2 n_var + 1 trajectories): the reference."""
    x = problem.check_x(x)[0]
    n = x.size
    steps = h * np.eye(n)
    ev = problem.evaluate(
        np.vstack([x[None], x + steps, x - steps]), sample_constraints=True, smoothing=smoothing
    )
    f, g = np.asarray(ev.f), np.asarray(ev.g)
    grad = (f[1 : n + 1] - f[n + 1 :]) / (2.0 * h)
    jac = ((g[1 : n + 1] - g[n + 1 :]) / (2.0 * h)).T
    return float(f[0]), grad, g[0], jac
