"""Figures 5-10, the Pareto and convergence plots, and report.html of ``parapath paper``."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ...optimizers import ParetoResult, Result
from ...problem import EnergyMeasure, TrajectoryProblem
from ...reporting.animation import Motion, write_animation
from ...reporting.figures import (
    QUANTITY_LABELS,
    Quantity,
    convergence_figure,
    pareto_figure,
    platform_path_figure,
    save_figure,
    time_series_figure,
)
from ...reporting.files import atomic_write_text
from ...reporting.html import (
    FigureRef,
    InteractiveFigure,
    ReportSection,
    Table,
    render_report,
)
from ...reporting.interactive import pareto_interactive, time_series_interactive
from ...reporting.view3d import skeleton_view
from ...verification.physics import CheckResult
from ..common import front_name, reproduce_section
from .pipeline import MAIN_CASE, motion_states
from .published import PAPER_E0, PAPER_T0, PAPER_TABLE2
from .settings import settings_command

__all__ = [
    "ANIMATION_FILE",
    "FIGURE_FILES",
    "FrontFigures",
    "MotionFigures",
    "front_figures",
    "front_name",
    "motion_figures",
    "write_figures_and_report",
]

#: The animation of the main case, (w1, w2) = (0.8, 0.2), guess beside optimum.
ANIMATION_FILE = "animation.gif"
#: Its frame rate (1/s) and size (px): small and fast (``make demo`` stays under 15 s).
ANIMATION_FPS, ANIMATION_SIZE_PX = 8, (560, 300)

#: Figure files written by :func:`write_figures_and_report`.
FIGURE_FILES = (
    "fig5_platform_path.png",
    "fig6_angles.png",
    "fig7_velocities.png",
    "fig8_accelerations.png",
    "fig9_jerks.png",
    "fig10_torques.png",
    "pareto.png",
    "convergence.png",
)

_SERIES: tuple[tuple[str, str, Quantity, str], ...] = (
    ("fig6_angles.png", "q", "angle", "Fig. 6: crank angles"),
    ("fig7_velocities.png", "q_dot", "velocity", "Fig. 7: crank velocities"),
    ("fig8_accelerations.png", "q_ddot", "acceleration", "Fig. 8: crank accelerations"),
    ("fig9_jerks.png", "q_dddot", "jerk", "Fig. 9: crank jerks"),
    ("fig10_torques.png", "tau", "torque", "Fig. 10: actuator torques"),
)


#: The main case's label in titles.
_TAG = "(w1, w2) = (0.8, 0.2), mean_absolute_power"


@dataclass(frozen=True)
class MotionFigures:
    """Figs. 5-10, the animation and the interactive Figs. 6 and 10 of the main case."""

    figures: tuple[Path, ...]
    animation: Path
    explore: tuple[InteractiveFigure, ...]
    view: InteractiveFigure | None = None  # the 3D view of the animation's motions


@dataclass(frozen=True)
class FrontFigures:
    """pareto.png, convergence.png and the interactive front."""

    pareto: Path
    convergence: Path
    explore: InteractiveFigure


def motion_figures(
    out: Path,
    robot: Any,
    guess: dict[str, np.ndarray],
    opt: dict[str, np.ndarray],
) -> MotionFigures:
    """Write Figs. 5-10 and the animation of the main case into ``out``.

    ``guess`` and ``opt`` are :func:`motion_states` of the guess and the optimum; ``robot``
    the main problem's robot. Needs nothing else, so it can run in the worker process while
    the optimisations go on (:mod:`parapath.reporting.worker`).
    """
    paths: list[Path] = []
    fig = platform_path_figure(
        guess["xyz"], opt["xyz"], title=f"Fig. 5: platform centre path, {_TAG}"
    )
    paths.append(save_figure(fig, out / FIGURE_FILES[0]))
    for name, key_s, quantity, title in _SERIES:
        fig = time_series_figure(
            guess["t"],
            guess[key_s],
            opt["t"],
            opt[key_s],
            quantity=quantity,
            title=f"{title}, {_TAG}",
        )
        paths.append(save_figure(fig, out / name))
    anim = write_animation(
        out / ANIMATION_FILE,
        robot,
        [Motion("guess", guess["t"], guess["q"].T), Motion("optimum", opt["t"], opt["q"].T)],
        title=f"CaPaMan, {_TAG}",
        fps=ANIMATION_FPS,
        width_px=ANIMATION_SIZE_PX[0],
        height_px=ANIMATION_SIZE_PX[1],
        record=False,  # the staged folder's manifest lists it
    )
    labels = [j.label for j in robot.actuated]
    explore = tuple(
        time_series_interactive(
            [("guess", guess["t"], guess[key_s], True), ("optimum", opt["t"], opt[key_s], False)],
            ylabel=QUANTITY_LABELS[quantity][1],
            scale=QUANTITY_LABELS[quantity][0],
            joint_labels=labels,
            title=f"{title}, {_TAG}",
        )
        for _, key_s, quantity, title in _SERIES
        if quantity in ("angle", "torque")
    )
    view = skeleton_view(
        robot,
        [Motion("guess", guess["t"], guess["q"].T), Motion("optimum", opt["t"], opt["q"].T)],
        title="CaPaMan, (w1, w2) = (0.8, 0.2): guess (grey) and optimum",
    )
    return MotionFigures(figures=tuple(paths), animation=anim, explore=explore, view=view)


def front_figures(
    out: Path,
    energy: np.ndarray,
    time_s: np.ndarray,
    *,
    weighted: list[tuple[float, float, str]],
    guess: tuple[float, float],
    histories: dict[str, tuple[np.ndarray, np.ndarray]],
    unit: str,
    method: str = "NSGA-II",
) -> FrontFigures:
    """Write pareto.png and convergence.png into ``out``; the interactive front.

    ``energy``, ``time_s`` (K,): the front (unit, s); ``weighted``: (E, T, label) of the
    weighted optima; ``guess``: (E, T) of the guess; ``histories``: label -> (evaluations,
    best f) of the runs in the convergence plot; ``method``: how the front was found
    (``ParetoResult.settings["method"]``), in the interactive front's title.
    """
    fig = pareto_figure(
        energy,
        time_s,
        energy_label="E, mean absolute power [W]",
        weighted=weighted,
        guess=guess,
    )
    pareto_png = save_figure(fig, out / "pareto.png")
    fig = convergence_figure(histories, title="Convergence, mean_absolute_power")
    convergence_png = save_figure(fig, out / "convergence.png")
    explore = pareto_interactive(
        energy,
        time_s,
        energy_label=f"E, mean absolute power [{unit}]",
        weighted=list(weighted),
        guess=guess,
        title=f"Energy-time front ({method}), mean_absolute_power",
    )
    return FrontFigures(pareto=pareto_png, convergence=convergence_png, explore=explore)


def _front_inputs(
    results: dict[tuple[str, tuple[float, float]], Result],
    pareto: ParetoResult,
    gaot: Result,
    settings: Any,
) -> dict[str, Any]:
    """The arguments of :func:`front_figures` (after ``out``) from the run's results."""
    problem: TrajectoryProblem = results[MAIN_CASE].problem
    mean = EnergyMeasure.MEAN_ABSOLUTE_POWER.value
    hist = {
        f"{settings.method}, w = ({w[0]}, {w[1]})": (
            res.history.n_evaluations,
            res.history.best_f,
        )
        for (m, w), res in results.items()
        if m == mean
    }
    hist["gaot (the paper's GA), w = (0.8, 0.2)"] = (
        gaot.history.n_evaluations,
        gaot.history.best_f,
    )
    return {
        "energy": pareto.energy,
        "time_s": pareto.time,
        "weighted": _weighted(results),
        "guess": (problem.energy_guess, problem.time_guess),
        "histories": hist,
        "unit": problem.energy_unit,
        "method": str(pareto.settings.get("method", "")),
    }


def _weighted(
    results: dict[tuple[str, tuple[float, float]], Result],
) -> list[tuple[float, float, str]]:
    return [
        (res.energy, res.time, f"w = ({w[0]}, {w[1]})")
        for (m, w), res in results.items()
        if m == EnergyMeasure.MEAN_ABSOLUTE_POWER.value
    ]


def write_figures_and_report(
    out: Path,
    *,
    results: dict[tuple[str, tuple[float, float]], Result],
    rows: list[dict[str, Any]],
    pareto: ParetoResult,
    gaot: Result,
    checks: list,
    settings: Any,
    wall_time: float,
    table2_md: str,
    motion: MotionFigures | None = None,
) -> list[Path]:
    """Write the eight figures and report.html into ``out``; returns the figure paths.

    ``motion``: Figs. 5-10 and the animation already drawn (:func:`motion_figures`, by the
    worker process while the optimisations went on); None: drawn here.
    """
    main = results[MAIN_CASE]
    problem: TrajectoryProblem = main.problem
    if motion is None:
        motion = motion_figures(
            out,
            problem.robot,
            motion_states(problem, problem.x_guess),
            motion_states(problem, main.x),
        )
    front = front_figures(out, **_front_inputs(results, pareto, gaot, settings))
    paths = [*motion.figures, front.pareto, front.convergence]
    sections = [
        _table2_section(rows, table2_md),
        _motion_section(motion),
        ReportSection(
            heading="Explore: joint curves, torques and the front",
            paragraphs=(
                "Interactive versions of Figs. 6 and 10 and of the front: drag to zoom, hover "
                "for the values (each front point's travel time and energy); the static "
                "figures above and below are the same data.",
            ),
            interactive=(*motion.explore, front.explore),
        ),
        ReportSection(
            heading="Figures 5-10 (w1 = 0.8, w2 = 0.2, paper preset)",
            paragraphs=("Guess dashed, optimum solid.",),
            figures=tuple(FigureRef(path=p, caption=p.name, alt=p.stem) for p in paths[:6]),
        ),
        _front_section(results, pareto, gaot, settings, front),
        ReportSection(
            heading="Verification of the model",
            tables=(Table(columns=CheckResult.COLUMNS, rows=tuple(c.row() for c in checks)),),
        ),
        ReportSection(
            heading="Model parameters",
            paragraphs=(
                "Geometry from Table 1; masses are documented estimates "
                "(parapath/robots/capaman/data/capaman.toml).",
            ),
            code=(json.dumps(problem.robot.to_config(), indent=2),),
        ),
        reproduce_section(settings_command(settings), wall_time),
    ]
    html = render_report(
        title="parapath: reproduction of CaPaMan trajectory optimisation (Table 2, Figs. 5-10)",
        intro_markdownish=(
            "Oliveira, Saramago, Carvalho and Ceccarelli plan a rest-to-rest motion of CaPaMan "
            "with degree-4 B-splines, minimising f = w1 E/E0 + w2 T/T0 with a genetic "
            "algorithm. This page compares their Table 2 and Figures 5-10 with parapath's "
            "verified model, and adds the energy-time front."
        ),
        sections=sections,
    )
    atomic_write_text(out / "report.html", html)
    return paths


def _table2_section(rows: list[dict[str, Any]], table2_md: str) -> ReportSection:
    """Table 2: parapath's rows and the paper's, with what can be compared."""
    ours = Table(
        columns=(
            "measure",
            "w1",
            "w2",
            "f",
            "E",
            "unit",
            "E/E0",
            "T [s]",
            "f index %",
            "E index %",
            "T index %",
        ),
        rows=tuple(
            (
                r["energy_measure"],
                f"{r['w1']:.2f}",
                f"{r['w2']:.2f}",
                f"{r['f_optimum']:.4f}",
                f"{r['energy_optimum']:.5g}",
                r["energy_unit"],
                f"{r['energy_optimum'] / r['energy_initial']:.3f}",
                f"{r['time_optimum_s']:.4f}",
                f"{r['f_index_pct']:.1f}",
                f"{r['energy_index_pct']:.1f}",
                f"{r['time_index_pct']:.1f}",
            )
            for r in rows
        ),
        caption="parapath, seed and settings in run.json",
    )
    theirs = Table(
        columns=("w1", "w2", "f", 'E ["Nm/s^2"]', "E/E0", "T [s]"),
        rows=tuple(
            (f"{w[0]}", f"{w[1]}", f"{f:.2f}", f"{e:.2f}", f"{e / PAPER_E0:.3f}", f"{t:.1f}")
            for w, (f, e, t) in PAPER_TABLE2.items()
        ),
        caption=f"The paper's printed Table 2 (E0 = {PAPER_E0:.2f}, T0 = {PAPER_T0:.1f} s)",
    )
    return ReportSection(
        heading="Table 2: the paper's values beside parapath's",
        paragraphs=tuple(p for p in table2_md.split("\n\n")[1:2]),
        tables=(ours, theirs),
        notes=(
            "**What can and cannot be compared**\n\n"
            + table2_md.split("## What can and cannot be compared")[-1].strip(),
        ),
    )


def _motion_section(motion: MotionFigures) -> ReportSection:
    """The animation of the main case and its 3D view."""
    return ReportSection(
        heading="The motion (w1 = 0.8, w2 = 0.2, paper preset)",
        paragraphs=(
            "The whole mechanism in real time, guess (T0 = 2 s) beside the optimum: base "
            "and frame links, cranks, followers, couplers, prismatic strokes, connecting "
            "bars, the platform and the trace of its centre. parapath animate "
            "RESULT_DIR makes the same animation of any result folder. Below it the same "
            "motion in 3D: turn it, zoom, scrub the time or play it.",
        ),
        figures=(FigureRef(path=motion.animation, caption=ANIMATION_FILE, alt="animation"),),
        interactive=() if motion.view is None else (motion.view,),
    )


def _front_section(
    results: dict[tuple[str, tuple[float, float]], Result],
    pareto: ParetoResult,
    gaot: Result,
    settings: Any,
    front: FrontFigures,
) -> ReportSection:
    """The energy-time front, the weighted optima's distance to it and the convergence."""
    main = results[MAIN_CASE]
    distances = [(label, pareto.distance(e, t)) for e, t, label in _weighted(results)]
    return ReportSection(
        heading="Beyond the paper: the energy-time front and convergence",
        paragraphs=(
            f"{front_name(pareto.settings)} found {len(pareto.energy)} "
            "non-dominated feasible points. Normalised distance of each weighted optimum "
            "to the front (0 = on it): " + "; ".join(f"{lbl}: {d:.3g}" for lbl, d in distances),
            "The paper's GA as published (method gaot: GAOT's float GA, own "
            f"implementation, population {gaot.settings.get('pop_size')}, generation "
            f"limit {gaot.settings.get('generations')}): f = {gaot.f:.4f} after "
            f"{gaot.n_evaluations} evaluations, against the {settings.method}'s "
            f"f = {main.f:.4f} after {main.n_evaluations}.",
        ),
        figures=(
            FigureRef(path=front.pareto, caption="pareto.png", alt="Pareto front"),
            FigureRef(path=front.convergence, caption="convergence.png", alt="convergence"),
        ),
    )
