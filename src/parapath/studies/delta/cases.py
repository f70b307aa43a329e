"""The Delta cycle study's records: one weighting's case, the run, the tables.

:class:`DeltaCase` holds the out and back results of one weighting; :func:`reversed_result`
turns the optimum of one move into the other by time reversal (``docs/robots.md``,
section 5); :func:`cycles_csv`, :func:`pareto_rows` and :func:`cycles_markdown` lay out the
tables that :mod:`.pipeline` writes and :mod:`.report` shows.
"""

from __future__ import annotations

import csv
import dataclasses
import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ...core.errors import ParapathInputError
from ...optimizers import ParetoResult, Result
from ...problem import CycleSummary, TrajectoryProblem
from .settings import DeltaStudySettings, settings_command

__all__ = [
    "CYCLE_COLUMNS",
    "PARETO_COLUMNS",
    "DeltaCase",
    "DeltaStudyRun",
    "Move",
    "case_folder",
    "case_label",
    "case_row",
    "cycles_csv",
    "cycles_markdown",
    "pareto_rows",
    "reverse_design",
    "reversed_result",
    "table_csv",
]

Move = Literal["out", "back"]

#: Columns of cycles.csv (one row per weighting; SI units, energies in J, times in s).
CYCLE_COLUMNS = (
    "case",
    "w1",
    "w2",
    "time_out_s",
    "time_back_s",
    "cycle_time_s",
    "energy_out_j",
    "energy_back_j",
    "cycle_energy_j",
    "peak_tau1_nm",
    "peak_tau2_nm",
    "peak_tau3_nm",
    "cycles_per_minute",
    "f",
    "kept",
    "clearance_mm",
    "feasible",
)

#: Columns of pareto.csv: the outbound front and the cycle it gives (twice the move).
PARETO_COLUMNS = (
    "time_out_s",
    "energy_out_j",
    "cycle_time_s",
    "cycle_energy_j",
    "cycles_per_minute",
)


def case_folder(weights: tuple[float, float]) -> str:
    """Folder name of one weighting, e.g. ``w1_0.80_w2_0.20``."""
    return f"w1_{weights[0]:.2f}_w2_{weights[1]:.2f}"


def case_label(weights: tuple[float, float]) -> str:
    """Display name of one weighting: ``energy-optimal`` for (1, 0), else ``w = (w1, w2)``."""
    if weights[1] == 0.0:
        return "energy-optimal"
    return f"w = ({weights[0]:g}, {weights[1]:g})"


@dataclass(frozen=True, eq=False)
class DeltaCase:
    """One weighting of the study.

    Attributes
    ----------
    weights : (float, float)
    out, back : Result
        The two moves of the cycle; one of them is an optimiser run (``kept``), the other
        its time reversal.
    kept : {"out", "back"}
        The move whose own run was better (feasibility first, then f).
    own_f : dict of str to float
        The f of each move's own optimiser run (dense grid), before the better was kept.
    summary : CycleSummary
        Cycle time, energy, peaks and cycles per minute (:func:`parapath.cycle_summary`).
    """

    weights: tuple[float, float]
    out: Result
    back: Result
    kept: Move
    own_f: dict[str, float]
    summary: CycleSummary

    @property
    def moves(self) -> dict[str, Result]:
        """``{"out": ..., "back": ...}``."""
        return {"out": self.out, "back": self.back}

    @property
    def clearance(self) -> float:
        """Smallest distance of the platform centre to a keep-out box over the cycle, m."""
        return min(
            min(c.worst for n, c in r.dense_check.limits.items() if n.startswith("keep_out"))
            for r in (self.out, self.back)
        )


@dataclass(frozen=True, eq=False)
class DeltaStudyRun:
    """What :func:`run_delta_study` computed and where it wrote it."""

    out_dir: Path
    settings: DeltaStudySettings
    cases: list[DeltaCase]
    pareto: ParetoResult
    rows: list[dict[str, Any]]
    wall_time: float
    files: list[Path] = field(default_factory=list)


# ------------------------------------------------------------------------ time reversal


def reverse_design(problem: TrajectoryProblem, x: np.ndarray) -> np.ndarray:
    """The design of the time-reversed motion q(T - t).

    Parameters
    ----------
    problem : TrajectoryProblem
        Gives the layout (free control points joint-major, then T; ``docs/problem.md``,
        section 2).
    x : ndarray, shape (n_var,)

    Returns
    -------
    ndarray, shape (n_var,)
        Free control points in reverse order per joint, T unchanged (the clamped uniform
        knots are symmetric, so the reversed control polygon is the reversed curve).
    """
    x = np.asarray(x, dtype=float)
    if x.shape != (problem.n_var,):
        raise ParapathInputError(f"design of shape {x.shape}; the problem has {problem.n_var}")
    free = x[:-1].reshape(problem.n_joints, problem.n_free)[:, ::-1]
    return np.concatenate([free.ravel(), x[-1:]])


def reversed_result(result: Result, problem: TrajectoryProblem, *, source: Move) -> Result:
    """The time reversal of a solved move as a result of the opposite move ``problem``.

    Cost, energy, violations and the dense check are evaluated on ``problem``; the run
    record (method, settings, evaluations, history) stays that of the run that found the
    design, and ``message`` says so.
    """
    x = reverse_design(problem, result.x)
    ev = problem.evaluate(x[None])
    dense = problem.dense_check(x)
    return dataclasses.replace(
        result,
        x=x,
        f=dense.f,
        energy=dense.energy,
        time=float(ev.time[0]),
        cv=float(ev.cv[0]),
        violations=ev.violations(0),
        first_order_optimality=None,
        message=(
            f"time reversal of the {source} move's optimum (not optimised on this move; "
            f"evaluations and history are those of the {source} run: {result.message})"
        ),
        problem=problem,
        dense_check=dense,
    )


# -------------------------------------------------------------------------------- table


def case_row(case: DeltaCase) -> dict[str, Any]:
    s = case.summary
    row: dict[str, Any] = {
        "case": case_label(case.weights),
        "w1": case.weights[0],
        "w2": case.weights[1],
        "time_out_s": s.move_times_s[0],
        "time_back_s": s.move_times_s[1],
        "cycle_time_s": s.time_s,
        "energy_out_j": s.move_energies_j[0],
        "energy_back_j": s.move_energies_j[1],
        "cycle_energy_j": s.energy_j,
    }
    for k, peak in enumerate(s.peak_torque, start=1):
        row[f"peak_tau{k}_nm"] = float(peak)
    row |= {
        "cycles_per_minute": s.cycles_per_minute,
        "f": case.moves[case.kept].f,
        "kept": case.kept,
        "clearance_mm": 1e3 * case.clearance,
        "feasible": s.feasible,
    }
    return row


def table_csv(columns: tuple[str, ...], rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (repr(float(v)) if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def cycles_csv(rows: list[dict[str, Any]]) -> str:
    """cycles.csv text: :data:`CYCLE_COLUMNS`, values as ``repr`` (exact)."""
    return table_csv(CYCLE_COLUMNS, rows)


def pareto_rows(front: ParetoResult) -> list[dict[str, Any]]:
    """The outbound front and the symmetric cycle of each point, by increasing time."""
    return [
        {
            "time_out_s": float(t),
            "energy_out_j": float(e),
            "cycle_time_s": 2.0 * float(t),
            "cycle_energy_j": 2.0 * float(e),
            "cycles_per_minute": 60.0 / (2.0 * float(t)),
        }
        for t, e in zip(front.time, front.energy, strict=True)
    ]


def cycles_markdown(rows: list[dict[str, Any]], st: DeltaStudySettings) -> str:
    """cycles.md: the table for a reader, with how the figures were obtained."""
    lines = [
        "# The Delta pick-and-place cycle (Adept cycle over a keep-out box)",
        "",
        "Out (pick to place) and back, rest to rest, no dwell; actuator work",
        "integral of sum |tau q_dot| dt on each move's dense grid (J); peak |tau| over the",
        "cycle (N m); clearance: the closest approach of the platform centre to the box",
        "(the margin is 5 mm).",
        "",
        "| case | T out [s] | T back [s] | cycle [s] | cycles/min | E cycle [J] "
        "| peak tau [N m] | f | kept | clearance [mm] | feasible |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        peaks = ", ".join(f"{r[f'peak_tau{k}_nm']:.1f}" for k in (1, 2, 3))
        lines.append(
            f"| {r['case']} | {r['time_out_s']:.4f} | {r['time_back_s']:.4f} | "
            f"{r['cycle_time_s']:.4f} | {r['cycles_per_minute']:.1f} | "
            f"{r['cycle_energy_j']:.3f} | {peaks} | {r['f']:.4f} | {r['kept']} | "
            f"{r['clearance_mm']:.3f} | {r['feasible']} |"
        )
    lines += [
        "",
        "Each move is solved by its own run; the better run (f, feasibility first) is kept",
        "for both moves, the other move being its time reversal (same work and peaks: the",
        "efforts are invariant under time reversal without friction). `kept` names the run.",
        "",
        f"Reproduce: `{settings_command(st)}`",
        "",
    ]
    return "\n".join(lines)


# ------------------------------------------------------------------------------ the run
