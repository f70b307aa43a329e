"""``report.html`` of one optimisation run, for any robot: ``parapath optimize --report``.

Tables and figures in display units per joint kind: revolute joints in deg, deg/s, ... and
torques in N m; prismatic joints in mm, mm/s, ... and forces in N; the energy in the unit of
the problem's measure (:meth:`parapath.problem.TrajectoryProblem.energy_unit`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..optimizers.base import Result
from ..problem import TrajectoryProblem
from ..robots.base import JointKind, RobotModel
from .animation import Motion
from .figures import Quantity, save_figure, time_series_figure
from .files import atomic_write_text
from .html import FigureRef, ReportSection, Table, render_report
from .view3d import skeleton_view

__all__ = ["REPORT_FILES", "write_result_report"]

_SERIES: tuple[tuple[str, str, Quantity, str], ...] = (
    ("joints.png", "q", "angle", "joint positions"),
    ("velocities.png", "q_dot", "velocity", "joint velocities"),
    ("efforts.png", "tau", "torque", "actuator efforts"),
)
#: Files written by :func:`write_result_report`.
REPORT_FILES = ("report.html", *(s[0] for s in _SERIES))


def _effort_unit(kind: JointKind) -> str:
    return "N m" if kind is JointKind.REVOLUTE else "N"


def _motion_section(
    robot: RobotModel, guess: dict[str, np.ndarray], opt: dict[str, np.ndarray]
) -> ReportSection:
    """The 3D view of the guess and the optimum (``problem.states`` of each)."""
    motions = [Motion("guess", guess["t"], guess["q"].T), Motion("optimum", opt["t"], opt["q"].T)]
    return ReportSection(
        heading="The motion in 3D",
        paragraphs=(
            "The mechanism along the guess (grey) and the optimum: turn it, zoom, scrub the "
            "time or play it. `parapath animate` makes a GIF of it.",
        ),
        interactive=(
            skeleton_view(robot, motions, title=f"{robot.name}: guess (grey) and optimum"),
        ),
    )


def write_result_report(
    folder: str | Path, problem: TrajectoryProblem, result: Result, *, title: str = ""
) -> list[Path]:
    """Write ``report.html`` and its three figures (guess vs optimum) into ``folder``.

    Parameters
    ----------
    folder : path
        An existing folder (the run's staged output folder).
    problem : TrajectoryProblem
    result : Result
        The run's result (``result.x`` is plotted against the guess).
    title : str, optional
        Report title (default: robot name and method).

    Returns
    -------
    list of Path
        The written files, :data:`REPORT_FILES` in order.
    """
    out = Path(folder)
    robot = problem.robot
    joints = robot.actuated
    n = 401
    guess = problem.states(problem.x_guess, n)
    opt = problem.states(result.x, n)
    paths: list[Path] = []
    figures = []
    for name, key, quantity, what in _SERIES:
        fig = time_series_figure(
            guess["t"],
            guess[key],
            opt["t"],
            opt[key],
            quantity=quantity,
            title=f"{robot.name}: {what}",
            joints=joints,
        )
        paths.append(save_figure(fig, out / name))
        figures.append(FigureRef(out / name, f"{what}, guess (dashed) and optimum (solid)"))
    unit = problem.energy_unit
    summary = Table(
        columns=("quantity", "value"),
        rows=(
            ("f", f"{result.f:.6f}"),
            ("E", f"{result.energy:.6g} {unit} (E0 = {problem.energy_guess:.6g} {unit})"),
            ("T", f"{result.time:.4f} s (T0 = {problem.time_guess:g} s)"),
            ("feasible", str(result.feasible)),
            ("method", result.method),
            ("evaluations", str(result.n_evaluations)),
        ),
    )
    peak_v = np.abs(opt["q_dot"]).max(axis=0)
    peak_tau = np.abs(opt["tau"]).max(axis=0)
    rows = []
    for k, j in enumerate(joints):
        f, u = j.kind.display_factor, j.kind.display_unit
        rows.append(
            (
                j.label,
                j.kind.value,
                f"{problem.task.start[k] * f:.4g} {u}",
                f"{problem.task.end[k] * f:.4g} {u}",
                f"{peak_v[k] * f:.4g} {u}/s",
                f"{peak_tau[k]:.4g} {_effort_unit(j.kind)}",
            )
        )
    per_joint = Table(
        columns=("actuator", "kind", "start", "end", "peak |velocity|", "peak |effort|"),
        rows=tuple(rows),
        caption="Actuated joints of the optimum, efforts in "
        + " and ".join(dict.fromkeys(_effort_unit(j.kind) for j in joints)),
    )
    html = render_report(
        title=title or f"parapath: {robot.name}, {result.method}",
        intro_markdownish=(
            f"Rest-to-rest move of the {robot.name} ({len(joints)} actuated joints), energy "
            f"measure {problem.energy_measure.value} in {unit}."
        ),
        sections=[
            ReportSection(heading="Result", tables=(summary, per_joint)),
            ReportSection(heading="Trajectories", figures=tuple(figures)),
            _motion_section(robot, guess, opt),
        ],
    )
    paths.insert(0, atomic_write_text(out / "report.html", html))
    return paths
