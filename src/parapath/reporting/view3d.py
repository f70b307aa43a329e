"""A 3D view of the mechanism the reader can turn: plotly, a time slider and a play button.

:func:`skeleton_view` draws a robot's :meth:`skeleton <parapath.robots.base.RobotModel.skeleton>`
(the same points, links and polygons as the GIF of :mod:`parapath.reporting.animation`)
for one or more :class:`~parapath.reporting.animation.Motion` in one 3D scene: drag to turn
it, scroll to zoom, the slider picks a time, "play" runs the motion, a click on a legend
entry hides that part. The motions are overlaid in one scene (the earlier ones faint), so
turning the view turns all of them. It returns an
:class:`~parapath.reporting.html.InteractiveFigure` whose JSON holds plotly ``frames``; the
report draws it with the plotly.js it inlines once per page, no network (``docs/reports.md``).

Size: coordinates are written in mm rounded to :data:`DECIMALS_MM` decimals, parts that do
not move (the base, the dotted centre path) once, the moving ones once per frame.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..core.errors import ParapathInputError
from ..robots.skeleton import Skeleton
from .animation import Motion
from .html import InteractiveFigure

__all__ = ["DECIMALS_MM", "skeleton_view"]

#: Decimals of the coordinates written (mm): 0.01 mm, far below a pixel.
DECIMALS_MM = 2
_M_TO_MM = 1e3
_MAX_FRAMES = 400
_MIN_FRAME_MS = 40  # plotly redraws a 3D scene in about 10-30 ms; faster is not smoother
_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#17becf", "#bcbd22")
_PLATFORM = "#d62728"
_EYE = {"x": 1.0, "y": -1.75, "z": 0.8}  # the GIF's view: elevation 22 deg, azimuth -60 deg


def _xyz(a: np.ndarray) -> dict[str, list[Any]]:
    """Polyline (F, P, 3) or (P, 3), mm -> plotly x, y, z lists (NaN -> null)."""
    r = np.round(np.asarray(a, dtype=float), DECIMALS_MM)
    cols = r.astype(object)
    cols[np.isnan(r)] = None
    return {"x": cols[..., 0].tolist(), "y": cols[..., 1].tolist(), "z": cols[..., 2].tolist()}


def _parts(sk: Skeleton) -> dict[str, np.ndarray]:
    """Every drawn part of the skeleton, (M, P, 3) mm: link groups (segments separated by
    NaN), ``"base"`` and ``"platform"`` (closed polygons), ``"centre"`` (one point)."""
    pts = {k: np.asarray(v, dtype=float) * _M_TO_MM for k, v in sk.points.items()}
    gap = np.full_like(pts[sk.centre], np.nan)
    groups: dict[str, list[np.ndarray]] = {}
    for link in sk.links:
        if link.group != "platform":  # the platform polygon draws its edges
            groups.setdefault(link.group, []).extend((pts[link.a], pts[link.b], gap))
    out = {g: np.stack(rows[:-1], axis=1) for g, rows in groups.items()}
    for key, names in (("base", sk.base), ("platform", sk.platform)):
        if names:
            out[key] = np.stack([pts[k] for k in (*names, names[0])], axis=1)
    out["centre"] = pts[sk.centre][:, None, :]
    return out


def _style(part: str, colour: dict[str, str], faint: bool) -> dict[str, Any]:
    if part == "centre":
        return {"mode": "markers", "marker": {"size": 4, "color": _PLATFORM}}
    c = {"base": "#444444", "platform": _PLATFORM}.get(part) or colour[part]
    width = 6 if part == "platform" else 5
    return {"mode": "lines", "line": {"color": "#999999" if faint else c, "width": width}}


def _traces(
    motions: Sequence[Motion], drawn: list[dict[str, np.ndarray]], paths: list[np.ndarray]
) -> tuple[list[dict[str, Any]], list[tuple[int, np.ndarray]]]:
    """Every trace at frame 0, and the moving ones: (trace index, (F, P, 3) mm)."""
    groups = sorted({g for d in drawn for g in d} - {"base", "platform", "centre"})
    colour = {g: _COLOURS[i % len(_COLOURS)] for i, g in enumerate(groups)}
    traces: list[dict[str, Any]] = []
    moving: list[tuple[int, np.ndarray]] = []
    for i, (m, parts, path) in enumerate(zip(motions, drawn, paths, strict=True)):
        faint = i < len(motions) - 1
        # A faint motion is one legend entry (its centre path's); the last one, one per part.
        group = {"opacity": 0.55 if faint else 1.0, "hoverinfo": "skip"}
        if faint:
            group["legendgroup"] = m.label
        traces.append(
            {
                "type": "scatter3d",
                "name": f"{m.label} (T = {m.duration:.3f} s)"
                + (", grey" if faint else ": centre path"),
                "mode": "lines",
                "line": {"color": "#aaaaaa", "width": 2, "dash": "dot"},
                **group,
                **_xyz(path),
            }
        )
        for part in ("base", *groups, "platform", "centre"):
            if part not in parts:
                continue
            arr = parts[part]
            traces.append(
                {
                    "type": "scatter3d",
                    "name": f"{m.label}: {part}",
                    "showlegend": not faint and part != "centre",
                    **group,
                    **_style(part, colour, faint),
                    **_xyz(arr[0]),
                }
            )
            if not np.allclose(arr, arr[:1], atol=1e-9, equal_nan=True):
                moving.append((len(traces) - 1, arr))
    return traces, moving


def _scene(points: list[np.ndarray]) -> dict[str, Any]:
    """A cube of equal axes around every point (each (..., 3) mm), the GIF's camera."""
    allp = np.concatenate([p.reshape(-1, 3) for p in points])
    lo, hi = np.nanmin(allp, axis=0), np.nanmax(allp, axis=0)
    mid, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) * 1.05 + 1e-9
    axes = {
        f"{a}axis": {"range": [mid[k] - half, mid[k] + half], "title": {"text": f"{a} [mm]"}}
        for k, a in enumerate("xyz")
    }
    return {**axes, "aspectmode": "cube", "camera": {"eye": _EYE}}


def _controls(names: list[str], step_ms: int) -> dict[str, Any]:
    """The play and pause buttons and the time slider (one step per frame name)."""
    play = {"frame": {"duration": step_ms, "redraw": True}, "transition": {"duration": 0}}
    still = {**play, "mode": "immediate"}
    buttons = [
        {"label": "play", "method": "animate", "args": [None, {**play, "fromcurrent": True}]},
        {"label": "pause", "method": "animate", "args": [[None], still]},
    ]
    return {
        "updatemenus": [
            {
                "type": "buttons",
                "direction": "left",
                "x": 0.0,
                "y": 0.0,
                "xanchor": "left",
                "yanchor": "top",
                "pad": {"t": 10},
                "buttons": buttons,
            }
        ],
        "sliders": [
            {
                "x": 0.15,
                "len": 0.85,
                "y": 0.0,
                "yanchor": "top",
                "pad": {"t": 0},
                # the time is shown above the slider; one tick label per frame would overlap
                "font": {"color": "rgba(0,0,0,0)"},
                "currentvalue": {
                    "prefix": "t = ",
                    "suffix": " s",
                    "xanchor": "right",
                    "font": {"color": "#222222"},
                },
                "steps": [{"label": n, "method": "animate", "args": [[n], still]} for n in names],
            }
        ],
    }


def skeleton_view(
    robot: Any,
    motions: Sequence[Motion],
    *,
    n_frames: int = 41,
    title: str = "",
    caption: str = "",
    height_px: int = 560,
) -> InteractiveFigure:
    """The mechanism moving along ``motions`` in a 3D scene with a time slider and play.

    Parameters
    ----------
    robot : RobotModel
        Any robot with ``skeleton(q)`` and ``platform_pose(q)``
        (:mod:`parapath.robots.skeleton`).
    motions : sequence of Motion
        Overlaid in one scene; all but the last drawn faint (grey links). A motion that has
        ended holds its final pose.
    n_frames : int
        Slider positions, evenly spaced over the longest travel time, 2 to 400. Play runs
        in real time, or at 25 frames/s at most (slower for a short motion).
    title, caption : str
        Figure title (default the robot's name) and report caption.
    height_px : int
        Height of the figure, pixels.

    Returns
    -------
    InteractiveFigure
        The plotly figure with ``frames``; the report's loader draws it.

    Raises
    ------
    ParapathInputError
        If ``motions`` is empty or ``n_frames`` is outside 2 to 400.
    """
    if not motions:
        raise ParapathInputError("nothing to draw: give at least one motion")
    if isinstance(n_frames, bool) or not isinstance(n_frames, int) or not 2 <= n_frames <= 400:
        raise ParapathInputError(
            f"n_frames = {n_frames!r} is not allowed: give a whole number, 2 to {_MAX_FRAMES}"
        )
    span = max(m.duration for m in motions)
    times = np.linspace(0.0, span, n_frames)
    drawn = [_parts(robot.skeleton(m.at(times))) for m in motions]
    paths = [robot.platform_pose(m.q.T)[0] * _M_TO_MM for m in motions]
    traces, moving = _traces(motions, drawn, paths)
    names = [f"{t:.3f}" for t in times]
    index = [k for k, _ in moving]
    frames = [
        {"name": names[f], "traces": index, "data": [_xyz(arr[f]) for _, arr in moving]}
        for f in range(n_frames)
    ]
    heading = title or str(getattr(robot, "name", "robot"))
    layout = {
        "title": {"text": heading},
        "height": height_px,
        "margin": {"l": 0, "r": 0, "t": 50, "b": 70},
        "uirevision": "keep",  # the camera stays where the reader turned it
        "scene": _scene([*paths, *(a for d in drawn for a in d.values())]),
        "legend": {"font": {"size": 11}},
        **_controls(names, max(_MIN_FRAME_MS, round(1e3 * span / (n_frames - 1)))),
    }
    spec = json.dumps({"data": traces, "layout": layout, "frames": frames}, separators=(",", ":"))
    return InteractiveFigure(
        spec=spec,
        caption=caption or f"{heading} in 3D",
        height_px=height_px,
        hint="drag to turn, scroll to zoom, the slider or play for the motion; a click on a "
        "legend entry hides or shows that part",
    )
