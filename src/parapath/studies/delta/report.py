"""Figures and report.html of ``parapath delta`` (matplotlib Figure + Agg, never pyplot)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import FancyBboxPatch, Rectangle

from ...optimizers import ParetoResult
from ...problem import TrajectoryProblem, return_problem
from ...reporting.animation import Motion, write_animation
from ...reporting.figures import _new_figure, save_figure
from ...reporting.files import atomic_write_text
from ...reporting.html import FigureRef, ReportSection, Table, render_report
from ...reporting.interactive import pareto_interactive, time_series_interactive
from ...reporting.view3d import skeleton_view
from ..common import front_name, reproduce_section
from .settings import DeltaStudySettings, settings_command, study_problem

if TYPE_CHECKING:
    from .cases import DeltaCase

__all__ = [
    "ANIMATION_FILE",
    "FIGURE_FILES",
    "angles_figure",
    "cycle_pareto_figure",
    "path_xz_figure",
    "torques_figure",
    "write_figures_and_report",
]

#: Figure files written by :func:`write_figures_and_report`.
FIGURE_FILES = ("angles.png", "torques.png", "path_xz.png", "pareto.png")
#: The animation of the first weighting's cycle beside the guess's.
ANIMATION_FILE = "animation.gif"

_M_TO_MM = 1000.0
_RAD_TO_DEG = 180.0 / np.pi
_N_PLOT = 301  # samples per move in the figures


def _per_minute(x: Any) -> Any:
    """60 / x: cycle time (s) <-> cycles per minute (its own inverse)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return 60.0 / np.asarray(x, dtype=float)


def _move_states(problem: TrajectoryProblem, x: np.ndarray) -> dict[str, np.ndarray]:
    st = problem.states(x, _N_PLOT)
    st["xyz"] = problem.robot.platform_pose(st["q"])[0]
    return st


def _cycle_states(
    moves: list[tuple[TrajectoryProblem, np.ndarray]],
) -> dict[str, np.ndarray]:
    """Out and back joined in time: t (N,), q (N, n), tau (N, n), xyz (N, 3)."""
    parts, offset = [], 0.0
    for problem, x in moves:
        st = _move_states(problem, x)
        parts.append({**st, "t": st["t"] + offset})
        offset += float(x[-1])
    return {k: np.concatenate([p[k] for p in parts]) for k in ("t", "q", "tau", "xyz")}


def _motion(label: str, states: dict[str, np.ndarray]) -> Motion:
    """A cycle's joint motion for the animation (the shared instant of out and back once)."""
    t = states["t"]
    keep = np.concatenate([[True], np.diff(t) > 0.0])
    return Motion(label, t[keep], states["q"][keep].T)


def _series_figure(
    curves: list[tuple[str, dict[str, np.ndarray], dict[str, Any]]],
    key: str,
    scale: float,
    ylabel: str,
    title: str,
) -> Figure:
    n = curves[0][1][key].shape[1]
    fig = _new_figure((7.5, 2.2 * n + 0.8))
    axes = list(fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0])
    for k, ax in enumerate(axes):
        for label, st, style in curves:
            ax.plot(st["t"], st[key][:, k] * scale, label=label, **style)
        ax.set_ylabel(f"{ylabel} {k + 1}")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time in the cycle [s] (out, then back)")
    axes[0].set_title(title)
    axes[0].legend(fontsize="x-small", ncols=2)
    return fig


def angles_figure(curves: list[tuple[str, dict[str, np.ndarray], dict[str, Any]]]) -> Figure:
    """Actuated joint angles over the cycle, one panel per arm.

    Parameters
    ----------
    curves : list of (label, states, line style)
        ``states["t"]`` (N,) in s and ``states["q"]`` (N, 3) in rad (shown in deg).
    """
    return _series_figure(curves, "q", _RAD_TO_DEG, "theta [deg], arm", "Joint angles")


def torques_figure(curves: list[tuple[str, dict[str, np.ndarray], dict[str, Any]]]) -> Figure:
    """Actuator torques over the cycle (``states["tau"]`` (N, 3), N m), one panel per arm."""
    return _series_figure(curves, "tau", 1.0, "tau [N m], arm", "Actuator torques")


def path_xz_figure(
    curves: list[tuple[str, dict[str, np.ndarray], dict[str, Any]]],
    boxes: np.ndarray,
    margin: float,
) -> Figure:
    """The platform centre's path in the x-z plane with the keep-out boxes.

    Parameters
    ----------
    curves : list of (label, states, line style)
        ``states["xyz"]`` (N, 3), m (shown in mm).
    boxes : ndarray, shape (k, 2, 3), m
        Keep-out boxes (lower, upper corner); drawn filled, with the box grown by the
        margin (faces moved out, corners rounded with radius ``margin``) dashed.
    margin : float, m
    """
    fig = _new_figure((7.5, 4.5))
    ax = fig.add_subplot()
    for lo, hi in boxes * _M_TO_MM:
        w, h = hi[0] - lo[0], hi[2] - lo[2]
        ax.add_patch(Rectangle((lo[0], lo[2]), w, h, color="0.8", zorder=0, label="keep-out box"))
        if margin > 0:
            m = margin * _M_TO_MM
            ax.add_patch(
                FancyBboxPatch(
                    (lo[0], lo[2]),
                    w,
                    h,
                    boxstyle=f"round,pad={m},rounding_size={m}",
                    fill=False,
                    linestyle="--",
                    edgecolor="0.4",
                    label=f"box grown by the {m:g} mm margin",
                )
            )
    zs = [st["xyz"][:, 2] * _M_TO_MM for _, st, _ in curves]
    xs = [st["xyz"][:, 0] * _M_TO_MM for _, st, _ in curves]
    for (label, _, style), x, z in zip(curves, xs, zs, strict=True):
        ax.plot(x, z, label=label, **style)
    z_lo, z_hi = min(z.min() for z in zs), max(z.max() for z in zs)
    pad = 0.15 * (z_hi - z_lo) + 2.0
    ax.set_ylim(z_lo - pad, z_hi + pad)
    x_lo, x_hi = min(x.min() for x in xs), max(x.max() for x in xs)
    ax.set_xlim(x_lo - 15.0, x_hi + 15.0)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z [mm] (scale exaggerated)")
    ax.set_title("Platform centre in the x-z plane (the way back retraces it)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="x-small", loc="lower center", ncols=2)
    return fig


def cycle_pareto_figure(
    cycle_time: np.ndarray,
    cycle_energy: np.ndarray,
    weighted: list[tuple[float, float, str]],
) -> Figure:
    """Energy per cycle against cycle time, with cycles per minute on a second x axis.

    Parameters
    ----------
    cycle_time, cycle_energy : ndarray, shape (K,)
        The front, s and J (joined by increasing time; log energy axis).
    weighted : list of (cycle time s, cycle energy J, label)
        The study's weighted optima, marked individually.
    """
    t = np.asarray(cycle_time, dtype=float)
    e = np.asarray(cycle_energy, dtype=float)
    order = np.argsort(t, kind="stable")
    fig = _new_figure((7.0, 4.8))
    ax = fig.add_subplot()
    ax.plot(t[order], e[order], "-o", color="C0", markersize=3, linewidth=1.2, label="front")
    markers = ("*", "P", "D", "^", "v", "h")
    for i, (wt, we, label) in enumerate(weighted):
        ax.plot(
            [wt],
            [we],
            markers[i % len(markers)],
            color=f"C{(i + 1) % 10}",
            markersize=10,
            markeredgecolor="k",
            linestyle="none",
            label=label,
        )
    ax.set_yscale("log")
    ax.set_xlabel("cycle time [s] (out and back)")
    ax.set_ylabel("actuator work per cycle [J]")
    top = ax.secondary_xaxis("top", functions=(_per_minute, _per_minute))
    top.set_xlabel("cycles per minute")
    ax.set_title("Energy-time front of the cycle (NSGA-II on the outbound move, doubled)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    return fig


_STYLES = [
    {"color": f"C{i}", "linestyle": "-", "linewidth": 1.5} for i in range(10)
]  # one per case
_GUESS = {"color": "k", "linestyle": "--", "linewidth": 1.1, "alpha": 0.7}


def write_figures_and_report(
    out: Path,
    *,
    cases: list[DeltaCase],
    rows: list[dict[str, Any]],
    front: ParetoResult,
    settings: DeltaStudySettings,
    wall_time: float,
) -> list[Path]:
    """Write the four figures and report.html into ``out``; returns the figure paths."""
    from .cases import case_label

    guess_out = study_problem()
    guess_back = return_problem(guess_out)
    guess_ok = guess_out.dense_check(guess_out.x_guess).passed
    guess_label = "guess" + ("" if guess_ok else " (through the box: infeasible)")
    curves: list[tuple[str, dict[str, np.ndarray], dict[str, Any]]] = [
        (
            guess_label,
            _cycle_states([(guess_out, guess_out.x_guess), (guess_back, guess_back.x_guess)]),
            _GUESS,
        )
    ]
    for i, c in enumerate(cases):
        states = _cycle_states([(c.out.problem, c.out.x), (c.back.problem, c.back.x)])
        curves.append((case_label(c.weights), states, _STYLES[i % len(_STYLES)]))
    paths = _figures(out, curves, front, cases, guess_out)
    main_label = curves[1][0]
    anim, view, explore = _media(out, curves, front, cases, guess_out)
    table, runs = _tables(rows, cases)
    sections = [
        ReportSection(
            heading="Cycles",
            paragraphs=(
                "Out (pick to place) and back over the keep-out box, rest to rest, no dwell. "
                "Energy: actuator work, the integral of sum |tau q_dot| dt (J); peaks: "
                "largest |tau| of each arm over the cycle; clearance: closest approach of "
                "the platform centre to the box (margin 5 mm); feasible: every limit held "
                "on the dense grid (>= 1 kHz).",
                "The time-optimal end (w = (0, 1)) is not a case: without torque limits it "
                "puts T at its 0.1 s lower bound with any shape, so its energy is "
                "undetermined; the front below shows that end.",
            ),
            tables=(table, runs),
        ),
        ReportSection(
            heading="The motion",
            paragraphs=(
                f"The whole robot over the cycle in real time, the guess beside {main_label}: "
                "base, upper arms, both rods of each forearm parallelogram, the platform and "
                "the trace of its centre. Below it the same cycle in 3D: turn it, zoom, scrub "
                "the time or play it.",
            ),
            figures=(FigureRef(path=anim, caption=ANIMATION_FILE, alt="animation"),),
            interactive=(view,),
        ),
        ReportSection(
            heading="Explore: joint curves, torques and the front",
            paragraphs=(
                "Interactive: drag to zoom, hover for the values (each front point's cycle "
                "time and work).",
            ),
            interactive=tuple(explore),
        ),
        ReportSection(
            heading="Joint angles, torques and the path",
            paragraphs=(
                "Every case over its cycle (out, then back) beside the guess (0.5 s per "
                "move, dashed).",
            ),
            figures=tuple(FigureRef(path=p, caption=p.name, alt=p.stem) for p in paths[:3]),
        ),
        *_front_and_model(front, paths[3], guess_out),
        reproduce_section(settings_command(settings), wall_time),
    ]
    html = render_report(
        title="parapath: the Delta pick-and-place cycle",
        intro_markdownish=(
            "The Adept cycle (25 mm up, 305 mm across, 25 mm down, and back) on a Delta "
            "robot, planned for energy and cycle time: f = w1 E/E0 + w2 T/T0 per move, for "
            "a range of weightings, and the energy-time front with cycles per minute."
        ),
        sections=sections,
    )
    atomic_write_text(out / "report.html", html)
    return paths


def _figures(
    out: Path,
    curves: list[tuple[str, dict[str, np.ndarray], dict[str, Any]]],
    front: ParetoResult,
    cases: list[DeltaCase],
    guess_out: TrajectoryProblem,
) -> list[Path]:
    """The four PNGs: angles, torques, the path in x-z and the cycle's front."""
    from .cases import case_label

    path = guess_out.path
    if path is None:  # the study's problem always has its keep-out box
        raise RuntimeError("the Delta cycle problem has no path constraints")
    paths = [
        save_figure(angles_figure(curves), out / FIGURE_FILES[0]),
        save_figure(torques_figure(curves), out / FIGURE_FILES[1]),
        save_figure(
            path_xz_figure(curves, np.asarray(path.keep_out), float(path.margin)),
            out / FIGURE_FILES[2],
        ),
    ]
    weighted = [(c.summary.time_s, c.summary.energy_j, case_label(c.weights)) for c in cases]
    paths.append(
        save_figure(
            cycle_pareto_figure(2.0 * front.time, 2.0 * front.energy, weighted),
            out / FIGURE_FILES[3],
        )
    )

    return paths


def _media(
    out: Path,
    curves: list[tuple[str, dict[str, np.ndarray], dict[str, Any]]],
    front: ParetoResult,
    cases: list[DeltaCase],
    guess_out: TrajectoryProblem,
) -> tuple[Path, Any, list[Any]]:
    """The animation, the 3D view and the interactive figures of the report."""
    from .cases import case_label

    weighted = [(c.summary.time_s, c.summary.energy_j, case_label(c.weights)) for c in cases]
    main_label, main_states, _ = curves[1]
    anim = write_animation(
        out / ANIMATION_FILE,
        guess_out.robot,
        [_motion("guess", curves[0][1]), _motion(main_label, main_states)],
        fps=10,
        width_px=560,
        height_px=320,
        title="Delta: the cycle, out and back",
        record=False,  # the staged folder's manifest lists it
    )
    view = skeleton_view(
        guess_out.robot,
        [_motion("guess", curves[0][1]), _motion(main_label, main_states)],
        title=f"Delta cycle: guess (grey) and {main_label}",
    )
    series = [(label, st["t"], st, style is _GUESS) for label, st, style in curves]
    explore = [
        time_series_interactive(
            [(label, t, st[key], dashed) for label, t, st, dashed in series],
            ylabel=ylabel,
            scale=scale,
            joint_labels=[j.label for j in guess_out.robot.actuated],
            title=title,
        )
        for key, scale, ylabel, title in (
            ("q", _RAD_TO_DEG, "theta [deg]", "Joint angles over the cycle"),
            ("tau", 1.0, "tau [N m]", "Actuator torques over the cycle"),
        )
    ]
    explore.append(
        pareto_interactive(
            2.0 * front.energy,
            2.0 * front.time,
            energy_label="actuator work per cycle [J]",
            weighted=[(e, t, lbl) for t, e, lbl in weighted],
            title="Energy-time front of the cycle",
        )
    )

    return anim, view, explore


def _tables(rows: list[dict[str, Any]], cases: list[DeltaCase]) -> tuple[Table, Table]:
    """The cycles table (cycles.csv) and the two runs of each weighting."""
    from .cases import CYCLE_COLUMNS, case_folder, case_label

    show = [c for c in CYCLE_COLUMNS if c not in ("w1", "w2", "kept")]
    table = Table(
        columns=tuple(show),
        rows=tuple(
            tuple(f"{r[c]:.5g}" if isinstance(r[c], float) else str(r[c]) for c in show)
            for r in rows
        ),
        caption="cycles.csv (dense-grid values; seed and settings in run.json)",
    )
    runs = Table(
        columns=("case", "folder", "f of the out run", "f of the back run", "kept"),
        rows=tuple(
            (
                case_label(c.weights),
                case_folder(c.weights),
                f"{c.own_f['out']:.5f}",
                f"{c.own_f['back']:.5f}",
                c.kept,
            )
            for c in cases
        ),
        caption="The two runs of each weighting; the other move is the kept run reversed",
    )
    return table, runs


def _front_and_model(
    front: ParetoResult, figure: Path, guess_out: TrajectoryProblem
) -> list[ReportSection]:
    """The report's front section and its task-and-model section."""
    fastest = 2.0 * float(front.time.min()) if len(front.time) else float("nan")
    return [
        ReportSection(
            heading="The energy-time front",
            paragraphs=(
                f"{front_name(front.settings)} on the outbound move found "
                f"{len(front.energy)} non-dominated feasible points; "
                "each is doubled for the cycle (the way back is its time reversal, with the "
                "same work). Front energies are on the optimiser's quadrature grid, the "
                f"marked optima on the dense grid. Fastest cycle on the front: {fastest:.3g} s "
                f"({60.0 / fastest:.4g} cycles/min).",
            ),
            figures=(FigureRef(path=figure, caption="pareto.png", alt="Pareto front"),),
        ),
        ReportSection(
            heading="Task and model",
            paragraphs=(
                "examples/delta_pick_place.toml: the Adept cycle on the ABB IRB 360 geometry "
                "(masses are documented estimates, parapath/robots/delta/data/delta.toml).",
            ),
            code=(
                json.dumps(guess_out.path.to_dict() if guess_out.path else None, indent=2),
                json.dumps(guess_out.robot.to_config(), indent=2),
            ),
        ),
    ]
