"""Figures of a sweep's results table: heat maps over two swept values, lines against one.

A sweep file declares them with ``[[figure]]`` tables (``docs/sweeps.md``):

* ``kind = "heatmap"``, ``x``, ``y``: one panel per column of ``values`` (default
  ``["energy"]``) over the grid of the x and y values. Cells of failed runs stay blank;
  cells whose optimum is infeasible are crossed. Where several runs share a cell (another
  swept axis, seeds), the panel shows their minimum.
* ``kind = "line"``, ``x``, optional ``by``: one panel per column of ``values``, a line per
  value of ``by`` (a swept column or a group's labels); infeasible optima hollow.

Built like :mod:`parapath.reporting.figures` (matplotlib's object API on an Agg canvas,
never pyplot); matplotlib is imported only when a figure is drawn.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .spec import FigureSpec, SweepSpec

__all__ = ["heatmap_figure", "line_figure", "write_figures"]


def _label(column: str, rows: Sequence[Mapping[str, Any]]) -> str:
    if column == "energy":
        units = {r.get("energy_unit") for r in rows if r.get("energy_unit")}
        return f"optimal energy [{units.pop()}]" if len(units) == 1 else "optimal energy"
    return {
        "time_s": "travel time [s]",
        "f": "cost f",
        "dense_worst_ratio": "worst limit ratio",
        "n_evaluations": "evaluations",
        "wall_time_s": "wall time [s]",
    }.get(column, column)


def _number(v: Any) -> float:
    if v is None or isinstance(v, bool) or not isinstance(v, int | float):
        return math.nan
    return float(v)


def heatmap_figure(fig_spec: FigureSpec, rows: Sequence[Mapping[str, Any]]):
    """A heat map per value over the (x, y) grid of the table; returns a matplotlib Figure."""
    from ...reporting.figures import _new_figure

    if fig_spec.y is None:
        raise ValueError("a heat map needs a y column")  # parse_sweep refuses it first
    done = [r for r in rows if r.get("status") == "done"]
    xs = np.unique([_number(r.get(fig_spec.x)) for r in rows])
    ys = np.unique([_number(r.get(fig_spec.y)) for r in rows])
    xs, ys = xs[np.isfinite(xs)], ys[np.isfinite(ys)]
    n = len(fig_spec.values)
    fig = _new_figure((4.6 * n + 0.6, 4.2))
    axes = fig.subplots(1, n, squeeze=False)[0]
    for ax, col in zip(axes, fig_spec.values, strict=True):
        grid = np.full((len(ys), len(xs)), np.nan)
        bad = np.zeros_like(grid, dtype=bool)
        for r in done:
            i = np.searchsorted(ys, _number(r.get(fig_spec.y)))
            j = np.searchsorted(xs, _number(r.get(fig_spec.x)))
            v = _number(r.get(col))
            # NaN or larger: keep the minimum
            if i < len(ys) and j < len(xs) and math.isfinite(v) and not (grid[i, j] <= v):
                grid[i, j] = v
                bad[i, j] = not r.get("feasible", True)
        mesh = ax.pcolormesh(xs, ys, np.ma.masked_invalid(grid), shading="nearest")
        fig.colorbar(mesh, ax=ax, label=_label(col, done))
        jj, ii = np.nonzero(bad.T)
        if len(ii):
            ax.plot(xs[jj], ys[ii], "x", color="k", ms=7, label="infeasible optimum")
            ax.legend(fontsize="small", loc="upper right")
        ax.set_xlabel(fig_spec.x)
        ax.set_ylabel(fig_spec.y)
        ax.set_aspect("equal" if _same_unit(fig_spec.x, fig_spec.y) else "auto")
        ax.set_title(_label(col, done))
    n_failed = len(rows) - len(done)
    title = fig_spec.title or "sweep"
    fig.suptitle(f"{title} ({len(done)} runs, {n_failed} failed: blank)")
    return fig


def _same_unit(a: str, b: str) -> bool:
    return a.rsplit("_", 1)[-1] == b.rsplit("_", 1)[-1] and "_" in a


def line_figure(fig_spec: FigureSpec, rows: Sequence[Mapping[str, Any]]):
    """Each value against x, a line per value of ``by``; returns a matplotlib Figure."""
    from ...reporting.figures import _new_figure

    done = [r for r in rows if r.get("status") == "done"]
    n = len(fig_spec.values)
    fig = _new_figure((5.2 * n, 4.0))
    axes = fig.subplots(1, n, squeeze=False)[0]
    groups: dict[Any, list[Mapping[str, Any]]] = {}
    for r in done:
        groups.setdefault(r.get(fig_spec.by) if fig_spec.by else None, []).append(r)
    for ax, col in zip(axes, fig_spec.values, strict=True):
        for k, (name, members) in enumerate(groups.items()):
            pts = sorted(
                (_number(r.get(fig_spec.x)), _number(r.get(col)), bool(r.get("feasible")))
                for r in members
            )
            x = np.array([p[0] for p in pts])
            y = np.array([p[1] for p in pts])
            ok = np.array([p[2] for p in pts], dtype=bool)
            colour = f"C{k % 10}"
            label = None if name is None else f"{fig_spec.by} = {name}"
            ax.plot(x, y, "-", color=colour, label=label)
            ax.plot(x[ok], y[ok], "o", color=colour)
            ax.plot(x[~ok], y[~ok], "o", mfc="none", color=colour)
        ax.set_xlabel(fig_spec.x)
        ax.set_ylabel(_label(col, done))
        ax.grid(True, alpha=0.3)
        if fig_spec.by:
            ax.legend(fontsize="small")
    n_failed = len(rows) - len(done)
    title = fig_spec.title or "sweep"
    fig.suptitle(f"{title} ({len(done)} runs, {n_failed} failed; hollow: infeasible)")
    return fig


def write_figures(
    spec: SweepSpec,
    rows: Sequence[Mapping[str, Any]],
    folder: str | os.PathLike[str],
    *,
    force: bool = False,
) -> list[Path]:
    """Draw the sweep's ``[[figure]]``s from its table into ``folder`` (staged, owned).

    Returns
    -------
    list of Path
        The PNG files written.
    """
    from ...reporting.figures import save_figure
    from ...reporting.folders import staged_output_dir

    if not spec.figures:
        return []
    with staged_output_dir(folder, force=force) as tmp:
        for f in spec.figures:
            fig = heatmap_figure(f, rows) if f.kind == "heatmap" else line_figure(f, rows)
            save_figure(fig, tmp / f.file)
    return [Path(folder) / f.file for f in spec.figures]
