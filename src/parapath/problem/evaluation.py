"""The batched evaluation of a population, and its numpy / compiled dispatch.

:func:`evaluate` maps design vectors (P, n_var) to an :class:`Evaluation`: the cost
``f = w1 E / E0 + w2 T / T0``, the energy, the time, the violation of every constraint
group and (on request) the per-sample constraints. It runs either the robot's compiled
kernel in one fused pass (:mod:`.compiled_eval`) or the numpy reference, in chunks of
bounded memory: sampling (:mod:`.sampling`) and dynamics (:mod:`.dynamics`), the energy
quadrature (:mod:`.energy`) and the constraints (:mod:`.constraints`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, Any

import numpy as np

from ..core.errors import ParapathInputError
from ..core.validation import check_n_samples
from ..trajectory.quadrature import drive_integral, drive_windows, kink_locator
from .compiled_eval import CompiledKernel, run_compiled
from .constraints import compiled_violations, sample_g, violations
from .dynamics import dynamics
from .energy import EnergyMeasure, drive_kinks, energy_unit, joint_power, sampled_energy
from .limits import CONSTRAINT_NAMES

if TYPE_CHECKING:
    from .trajectory_problem import TrajectoryProblem

__all__ = ["Evaluation", "energy_breakdown", "evaluate", "guess_energy"]


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Batched evaluation of a population.

    Attributes
    ----------
    f : ndarray (P,)
        Cost ``w1 E / E0 + w2 T / T0`` (weights normalised to sum to one).
    energy : ndarray (P,)
        E in the unit of the energy measure.
    time : ndarray (P,), s
    violation : ndarray (P, len(names))
        Amount by which each constraint group is violated (0 when satisfied), in the
        group's unit: fraction of samples for ``assembly``, joint units for the joint
        limits (CaPaMan: rad for ``alpha``, m for ``stroke``), ratio for ``singularity``,
        N m for ``torque``, SI/s^j for the rates, s for ``time``.
    cv : ndarray (P,)
        Aggregate violation: sum over groups of violation / scale (dimensionless).
    peak_torque : ndarray (P, n)
        Peak |effort| per actuated joint: N m (revolute), N (prismatic).
    g : ndarray (P, n_g) or None
        Per-sample constraints in g <= 0 form (see
        :meth:`TrajectoryProblem.sample_constraints`), when requested.
    f_exact : ndarray (P,) or None
        With ``smoothing > 0``: the exact (unsmoothed) cost from the same samples, so that a
        gradient method's bookkeeping can stay in exact terms at no extra cost.
    names : tuple of str
        The violation groups (``TrajectoryProblem.constraint_names``).
    """

    f: np.ndarray
    energy: np.ndarray
    time: np.ndarray
    violation: np.ndarray
    cv: np.ndarray
    peak_torque: np.ndarray
    g: np.ndarray | None = None
    f_exact: np.ndarray | None = None
    names: tuple[str, ...] = CONSTRAINT_NAMES

    @property
    def feasible(self) -> np.ndarray:
        """No constraint violated."""
        return self.cv <= 0.0

    def violations(self, index: int = 0) -> dict[str, float]:
        """The violation of each constraint group for one individual."""
        return {n: float(self.violation[index, i]) for i, n in enumerate(self.names)}

    @classmethod
    def concatenate(cls, parts: Sequence[Evaluation]) -> Evaluation:
        """The evaluations of consecutive chunks of a population, as one."""

        def cat(name: str) -> np.ndarray | None:
            vals = [getattr(p, name) for p in parts]
            return None if vals[0] is None else np.concatenate(vals, axis=0)

        arrays = {name: cat(name) for name in cls.__dataclass_fields__ if name != "names"}
        return cls(**arrays, names=parts[0].names)  # type: ignore[arg-type]


#: Memory budget of one evaluation chunk, bytes (about 450 B per sample and individual).
_CHUNK_BYTES = 256 * 2**20


def _chunk_rows(n_samples: int) -> int:
    """Individuals per evaluation chunk at n_samples samples (>= 1)."""
    return max(1, _CHUNK_BYTES // (450 * int(n_samples)))


def evaluate(
    problem: TrajectoryProblem,
    x: np.ndarray,
    n: int,
    sample_constraints: bool,
    smoothing: float,
) -> Evaluation:
    """:meth:`TrajectoryProblem.evaluate` of checked designs x (P, n_var) on a grid of n
    samples: the compiled kernel when the problem has one, else numpy in chunks."""
    if not (math.isfinite(smoothing) and smoothing >= 0.0):
        raise ParapathInputError(f"smoothing = {smoothing!r} must be finite and >= 0")
    eps = smoothing * problem.power_scale
    kernel = problem.compiled_kernel
    if kernel is not None:
        return _evaluate_compiled(problem, kernel, x, n, sample_constraints, smoothing, eps)
    rows = _chunk_rows(n)
    if x.shape[0] <= rows:
        return _evaluate_numpy(problem, x, n, sample_constraints, smoothing, eps)
    parts = [  # bounded memory: evaluate in chunks of rows
        _evaluate_numpy(problem, x[i : i + rows], n, sample_constraints, smoothing, eps)
        for i in range(0, x.shape[0], rows)
    ]
    return Evaluation.concatenate(parts)


def _evaluate_numpy(
    problem: TrajectoryProblem,
    x: np.ndarray,
    n: int,
    sample_constraints: bool,
    smoothing: float,
    eps: float,
) -> Evaluation:
    """:func:`evaluate` by the numpy reference, one chunk."""
    d = dynamics(problem, x, n, singularity=True)
    T = x[:, -1]
    power, tau, ok = joint_power(d)
    # The quadrature uses the uniform grid only; the limits use every sample.
    pq, tq = power[..., :n], tau[..., :n]
    mq = (d["q_dot"][..., :n], d["q_ddot"][..., :n])
    measure, act = problem.energy_measure, problem.actuators
    energy = sampled_energy(measure, pq, tq, T, eps, act, mq)
    f = problem.cost(energy, T)
    f_exact = None
    if smoothing > 0.0:
        f_exact = problem.cost(sampled_energy(measure, pq, tq, T, 0.0, act, mq), T)
    names, cons = problem.constraint_names, problem.constraints
    viol, scale = violations(names, cons, problem.limits, T, d, ok)
    return Evaluation(
        f=f,
        energy=energy,
        time=T,
        violation=viol,
        cv=(viol / scale).sum(axis=-1),
        peak_torque=np.abs(tau).max(axis=-1).T,
        g=sample_g(cons, d, ok) if sample_constraints else None,
        f_exact=f_exact,
        names=names,
    )


def _evaluate_compiled(
    problem: TrajectoryProblem,
    kernel: CompiledKernel,
    x: np.ndarray,
    n: int,
    sample_constraints: bool,
    smoothing: float,
    eps: float,
) -> Evaluation:
    """:func:`evaluate` by the robot's compiled kernel: one fused pass, no chunks."""
    r, n_limits = run_compiled(problem, kernel, x, n, sample_constraints, eps)
    T = x[:, -1]
    energy, exact = r["energy"], r["exact"]
    if problem.energy_measure.electrical:  # the kernel's Simpson, plus the graded windows
        states = _grid_states(problem, kernel, x, n)
        energy = energy + _zone_correction(problem, states, T, eps)
        if smoothing > 0.0:
            exact = exact + _zone_correction(problem, states, T, 0.0)
    f = problem.cost(energy, T)
    f_exact = problem.cost(exact, T) if smoothing > 0.0 else None
    names, cons = problem.constraint_names, problem.constraints
    viol, scale = compiled_violations(
        names, cons, problem.limits, T, r["n_ok"], r["cmax"], n_limits
    )
    return Evaluation(
        f=f,
        energy=energy,
        time=T,
        violation=viol,
        cv=(viol / scale).sum(axis=-1),
        peak_torque=r["peak"],
        g=r["g"],
        f_exact=f_exact,
        names=names,
    )


def _grid_states(
    problem: TrajectoryProblem, kernel: CompiledKernel, x: np.ndarray, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The joint efforts (0 where unassembled), speeds and accelerations (n_j, P, n) on the
    grid of n samples: the spline and the kernel's inverse dynamics."""
    q, q_dot, q_ddot, _ = problem.sampling.states(x, n, extra=False)
    shape = q.shape
    with np.errstate(all="ignore"):
        mo = kernel.inverse_dynamics(*(a.reshape(shape[0], -1) for a in (q, q_dot, q_ddot)))
    return np.where(mo["ok"][None], mo["tau"], 0.0).reshape(shape), q_dot, q_ddot


def _zone_correction(
    problem: TrajectoryProblem,
    states: tuple[np.ndarray, np.ndarray, np.ndarray],
    T: np.ndarray,
    eps: float,
) -> np.ndarray:
    """What the graded windows of the drive quadrature (the rest ends, the sign changes of
    the joint speeds, the drive model's kinks) add to the compiled kernel's composite Simpson
    (P,), in the unit of the measure, from the grid states (:func:`_grid_states`) and the
    durations T (P,) (:func:`parapath.trajectory.quadrature.drive_windows`)."""
    act = problem.actuators
    if act is None:
        raise ParapathInputError("the electrical energy needs the drive model (actuators)")
    kinks = drive_kinks(act, eps)
    at = kink_locator(*states, kinks)
    win = drive_windows(states[1], kinks(*states), at, act.switch_speed)
    ts, qds, qdds = (win.gather(a) for a in states)
    corr = win.correction(partial(act.supply_power, smoothing=eps), ts, qds, qdds, T)
    if problem.energy_measure is EnergyMeasure.MEAN_ELECTRICAL_POWER:
        corr = corr / T
    return corr


def guess_energy(problem: TrajectoryProblem, x0: np.ndarray) -> tuple[float, float]:
    """The guess design's (n_var,) mean absolute joint power (W: the scale of
    ``smoothing``) and energy E0 (unit of the measure); an input error unless E0 > 0."""
    d0 = dynamics(problem, x0[None, :], problem.n_grid, False, False, path=False)
    power, tau, _ = joint_power(d0)
    motion = (d0["q_dot"], d0["q_ddot"])
    measure, act = problem.energy_measure, problem.actuators
    e0 = sampled_energy(measure, power, tau, x0[None, -1], 0.0, act, motion)[0]
    if not (np.isfinite(e0) and e0 > 0.0):
        raise ParapathInputError(
            f"the guess trajectory has energy E0 = {e0:.6g} "
            f"{energy_unit(measure, problem.robot)} with measure "
            f"'{measure.value}': E/E0 is undefined; choose another energy "
            "measure or task"
        )
    return float(np.abs(power).mean()), float(e0)


def _crank_power(
    measure: EnergyMeasure, tau: np.ndarray, q_dot: np.ndarray, _q_ddot: np.ndarray
) -> np.ndarray:
    """The integrand (..., P, M) of a mechanical measure from joint-first states (n, P, M), W."""
    p = tau * q_dot
    if measure is EnergyMeasure.ABSOLUTE:
        p = np.abs(p)
    elif measure is EnergyMeasure.POSITIVE:
        p = np.maximum(p, 0.0)
    return p.sum(axis=0)


def energy_breakdown(
    problem: TrajectoryProblem, x: np.ndarray, n_samples: int | None = None
) -> dict[str, Any]:
    """:meth:`TrajectoryProblem.energy_breakdown`: where the electrical energy of one
    design goes (``docs/actuators.md``); ``{}`` without a drive model."""
    actuators = problem.actuators
    if actuators is None:
        return {}
    x = problem.check_x(x)[:1]
    n = problem.n_grid if n_samples is None else check_n_samples(n_samples)
    d = dynamics(problem, x, n, singularity=False, extra=False, path=False)
    _, tau, ok = joint_power(d)
    T = x[:, -1]
    out: dict[str, Any] = {
        k: float(v[0]) for k, v in actuators.breakdown(tau, d["q_dot"], d["q_ddot"], T).items()
    }
    for k, unit in (("torque", "nm"), ("current", "a"), ("speed", "rad_s")):
        v = np.where(ok[None], d[f"motor_{k}"], 0.0)
        out[f"peak_motor_{k}_{unit}"] = np.abs(v).max(axis=-1)[:, 0].tolist()
    # The crank work by the same rule as the drive terms (Simpson, graded windows), so that
    # the record is consistent to rounding (mechanical_net == mechanical_work).
    motion = (d["q_dot"], d["q_ddot"])
    kinks = actuators.kink_values
    for m in (EnergyMeasure.ABSOLUTE, EnergyMeasure.POSITIVE, EnergyMeasure.NET):
        crank = partial(_crank_power, m)
        integral = drive_integral(crank, tau, *motion, T, kinks, actuators.switch_speed)
        out[f"mechanical_{m.value}"] = float(integral[0])
    out["regeneration"] = actuators.regeneration.value
    return out
