"""Pick-and-place cycles: the way back, and the figures per cycle.

A pick-and-place cycle is a move from the pick to the place point and the move back
(``examples/delta_pick_place.toml``: the Adept cycle of the Delta robot, 25 mm up, 305 mm
across, 25 mm down and back, with a keep-out box that forces the lift). Each move is a
rest-to-rest :class:`~parapath.problem.TrajectoryProblem`; :func:`return_problem` gives the
way back (the same limits and path constraints, start and end swapped) and
:func:`cycle_summary` the time, energy, peak efforts and cycles per minute of the solved
moves. No dwell at the pick and place points is counted.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.errors import ParapathInputError
from .energy import EnergyMeasure, energy_from_power
from .task import Task
from .trajectory_problem import TrajectoryProblem

__all__ = ["CycleSummary", "cycle_summary", "return_problem"]


def return_problem(problem: TrajectoryProblem) -> TrajectoryProblem:
    """The way back of a move: start and end swapped, everything else the same.

    Refined constraint points (``constraint_points``) are dropped: they belong to the
    outbound solution.
    """
    if not isinstance(problem, TrajectoryProblem):
        raise ParapathInputError(f"problem = {problem!r} must be a TrajectoryProblem")
    task = Task(problem.task.end.copy(), problem.task.start.copy())
    return dataclasses.replace(problem, task=task, constraint_points=())


@dataclass(frozen=True)
class CycleSummary:
    """Per-cycle figures of a sequence of solved moves (dense-grid values).

    Attributes
    ----------
    time_s : float
        Cycle time, the sum of the travel times, s.
    energy_j : float
        Actuator work per cycle, the integral of sum_k |tau_k q_dot_k| dt over every move, J
        (whatever energy measure the moves were optimised for).
    peak_torque : ndarray, shape (n,)
        Largest |tau_k| of each actuator over the cycle, N m (N for prismatic actuators).
    cycles_per_minute : float
        60 / time_s.
    move_times_s, move_energies_j : tuple of float
        Per move, in order.
    feasible : bool
        Every move passed its continuous-time check.
    """

    time_s: float
    energy_j: float
    peak_torque: np.ndarray
    cycles_per_minute: float
    move_times_s: tuple[float, ...]
    move_energies_j: tuple[float, ...]
    feasible: bool

    def line(self) -> str:
        """One line for a terminal, e.g. ``cycle 0.586 s (0.293 + 0.293 s), ...``."""
        parts = " + ".join(f"{t:.4g}" for t in self.move_times_s)
        peaks = ", ".join(f"{v:.4g}" for v in self.peak_torque)
        return (
            f"cycle {self.time_s:.4g} s ({parts} s), energy {self.energy_j:.4g} J, "
            f"peak |tau| ({peaks}) N m, {self.cycles_per_minute:.4g} cycles/min, "
            f"feasible {self.feasible}"
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record."""
        return {
            "time_s": self.time_s,
            "energy_j": self.energy_j,
            "peak_torque": self.peak_torque.tolist(),
            "cycles_per_minute": self.cycles_per_minute,
            "move_times_s": list(self.move_times_s),
            "move_energies_j": list(self.move_energies_j),
            "feasible": self.feasible,
            "energy_rule": "integral of sum |tau q_dot| dt on each move's dense grid (J)",
        }


def cycle_summary(results: Sequence[Any]) -> CycleSummary:
    """Time, energy, peak efforts and cycles per minute of a cycle of solved moves.

    Parameters
    ----------
    results : sequence of Result
        The moves of one cycle in order (e.g. out and back), each from
        :func:`parapath.minimize` on a :class:`TrajectoryProblem` of the same robot.

    Returns
    -------
    CycleSummary
        Every figure on each move's dense grid (``TrajectoryProblem.dense_samples``:
        >= 1 kHz), so the peaks between the quadrature samples count.
    """
    results = list(results)
    if not results:
        raise ParapathInputError("cycle_summary needs at least one solved move")
    problems: list[TrajectoryProblem] = []
    for r in results:
        p = getattr(r, "problem", None)
        if not isinstance(p, TrajectoryProblem):
            raise ParapathInputError("cycle_summary takes results of TrajectoryProblem moves")
        problems.append(p)
    n = {p.n_joints for p in problems}
    if len(n) != 1:
        raise ParapathInputError(f"the moves have different joint counts {sorted(n)}")
    times, energies, peaks = [], [], []
    for r, p in zip(results, problems, strict=True):
        st = p.states(r.x, p.dense_samples(r.time))
        tau = np.where(st["ok"][:, None], st["tau"], 0.0)  # (N, n)
        power = tau * st["q_dot"]
        e = energy_from_power(power[None], tau[None], np.array([r.time]), EnergyMeasure.ABSOLUTE)
        times.append(float(r.time))
        energies.append(float(e[0]))
        peaks.append(np.abs(tau).max(axis=0))
    total = float(sum(times))
    return CycleSummary(
        time_s=total,
        energy_j=float(sum(energies)),
        peak_torque=np.max(peaks, axis=0),
        cycles_per_minute=60.0 / total,
        move_times_s=tuple(times),
        move_energies_j=tuple(energies),
        feasible=all(bool(r.feasible) for r in results),
    )
