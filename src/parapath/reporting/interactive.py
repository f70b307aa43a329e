"""Interactive figures for the HTML reports (plotly): zoom, pan and hover, no network.

Each function returns an :class:`~parapath.reporting.html.InteractiveFigure`: the plotly
figure as JSON, which :func:`~parapath.reporting.html.render_report` embeds in a
``<script type="application/json">`` element, with plotly.js inlined once per report
(:func:`parapath.reporting.html.plotly_js`), so the page works offline and the figure
data can be checked without a browser (:mod:`parapath.reporting.browser_check`). Units as
in the static figures: SI converted for display only, and every axis title names its unit.

Figures: :func:`time_series_interactive` (joint curves and torques, guess vs optimum, one
panel per joint) and :func:`pareto_interactive` (the energy-time front with each point's
travel time and energy on hover, the weighted optima and the guess).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from .html import InteractiveFigure

__all__ = ["pareto_interactive", "time_series_interactive"]

_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b")


def _figure(fig: go.Figure, caption: str, height_px: int) -> InteractiveFigure:
    fig.update_layout(
        height=height_px,
        margin={"l": 60, "r": 20, "t": 50, "b": 50},
        template="plotly_white",
        hovermode="closest",
    )
    return InteractiveFigure(spec=fig.to_json(), caption=caption, height_px=height_px)


def time_series_interactive(
    curves: Sequence[tuple[str, np.ndarray, np.ndarray, bool]],
    *,
    ylabel: str,
    scale: float = 1.0,
    joint_labels: Sequence[str] = (),
    title: str = "",
    caption: str = "",
) -> InteractiveFigure:
    """Joint quantities against time, one panel per joint, one colour per curve.

    Parameters
    ----------
    curves : sequence of (label, t, y, dashed)
        ``t`` (N,) in s, ``y`` (N, n) in SI, time-first as
        :meth:`~parapath.problem.TrajectoryProblem.states` gives them; ``dashed`` for a
        guess.
    ylabel : str
        Axis title with the displayed unit, e.g. ``"crank angle [deg]"``.
    scale : float
        SI value times ``scale`` = displayed value (rad -> deg: 180 / pi).
    joint_labels : sequence of str
        Panel names, default ``joint 1``, ...
    """
    if not curves:
        raise ValueError("time_series_interactive needs at least one curve")
    n = np.asarray(curves[0][2]).shape[1]
    labels = list(joint_labels) or [f"joint {k + 1}" for k in range(n)]
    fig = make_subplots(rows=n, cols=1, shared_xaxes=True, subplot_titles=labels)
    for i, (name, t, y, dashed) in enumerate(curves):
        yy = np.asarray(y, dtype=float)
        colour = "black" if dashed else _COLOURS[i % len(_COLOURS)]
        for k in range(n):
            fig.add_trace(
                go.Scatter(
                    x=np.asarray(t, dtype=float),
                    y=yy[:, k] * scale,
                    mode="lines",
                    name=name,
                    legendgroup=name,
                    showlegend=k == 0,
                    line={"color": colour, "dash": "dash" if dashed else None, "width": 1.8},
                    hovertemplate=(
                        f"{labels[k]}<br>t = %{{x:.4f}} s<br>%{{y:.5g}}<extra>{name}</extra>"
                    ),
                ),
                row=k + 1,
                col=1,
            )
    for k in range(n):
        fig.update_yaxes(title_text=ylabel, row=k + 1, col=1, title_font={"size": 11})
    fig.update_xaxes(title_text="time [s]", row=n, col=1)
    fig.update_layout(title=title)
    return _figure(fig, caption or title, 200 * n + 140)


def pareto_interactive(
    energy: np.ndarray,
    time_s: np.ndarray,
    *,
    energy_label: str,
    weighted: Sequence[tuple[float, float, str]] = (),
    guess: tuple[float, float] | None = None,
    title: str = "Energy-time front",
    caption: str = "",
) -> InteractiveFigure:
    """The Pareto front: travel time against energy, hover shows both for every point.

    Parameters
    ----------
    energy, time_s : ndarray, shape (P,)
        Front points (energy in the problem's unit, time in s).
    energy_label : str
        Axis title with the unit, e.g. ``"E, mean absolute power [W]"``.
    weighted : sequence of (energy, time, label)
        Weighted-sum optima to mark.
    guess : (energy, time), optional
        The initial guess.
    """
    e, t = np.asarray(energy, dtype=float), np.asarray(time_s, dtype=float)
    order = np.argsort(t)
    fig = go.Figure()
    fig.add_trace(
        go.Scatter(
            x=t[order],
            y=e[order],
            mode="lines+markers",
            name=f"front ({e.size} points)",
            customdata=np.arange(e.size)[order],
            marker={"size": 7, "color": _COLOURS[0]},
            hovertemplate="point %{customdata}<br>T = %{x:.4f} s<br>E = %{y:.6g}<extra></extra>",
        )
    )
    for i, (ew, tw, label) in enumerate(weighted):
        fig.add_trace(
            go.Scatter(
                x=[tw],
                y=[ew],
                mode="markers",
                name=label,
                marker={"size": 12, "symbol": "star", "color": _COLOURS[(i + 1) % 6]},
                hovertemplate=f"{label}<br>T = %{{x:.4f}} s<br>E = %{{y:.6g}}<extra></extra>",
            )
        )
    if guess is not None:
        fig.add_trace(
            go.Scatter(
                x=[guess[1]],
                y=[guess[0]],
                mode="markers",
                name="guess",
                marker={"size": 10, "symbol": "x", "color": "black"},
                hovertemplate="guess<br>T = %{x:.4f} s<br>E = %{y:.6g}<extra></extra>",
            )
        )
    fig.update_xaxes(title_text="travel time T [s]")
    fig.update_yaxes(title_text=energy_label)
    fig.update_layout(title=title)
    return _figure(fig, caption or title, 460)
