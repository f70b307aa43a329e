"""Figures of the reference paper (Figs. 5-10) and of the optimisation runs.

All functions take plain numpy arrays in SI units (m, rad, rad/s, ..., N m, s) and return a
:class:`matplotlib.figure.Figure` bound to an Agg canvas. Units are converted only for display
(m -> mm, rad -> deg) and every axis label names the displayed unit, e.g. ``"crank angle [deg]"``.

This module never imports :mod:`matplotlib.pyplot`: figures are built with
:class:`matplotlib.figure.Figure` and :class:`matplotlib.backends.backend_agg.FigureCanvasAgg`,
so plotting works headless, leaves no global pyplot state behind, and the figures are simply
garbage collected.

Figures
-------
* :func:`platform_path_figure` - 3D path of the platform centre, guess vs optimum (Fig. 5).
* :func:`time_series_figure` - joint positions, velocities, accelerations, jerks or actuator
  efforts against time, guess vs optimum (Figs. 6-10), for any number and kind of joints
  (revolute in deg and N m, prismatic in mm and N).
* :func:`pareto_figure` - energy / travel-time Pareto front with weighted optima.
* :func:`convergence_figure` - best objective against number of evaluations.
* :func:`save_figure` - write a figure as PNG, atomically.
"""

from __future__ import annotations

import io
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

from parapath.reporting.files import atomic_write_bytes
from parapath.robots.base import Joint, JointKind

__all__ = [
    "QUANTITY_LABELS",
    "Quantity",
    "convergence_figure",
    "pareto_figure",
    "platform_path_figure",
    "quantity_label",
    "save_figure",
    "time_series_figure",
]

Quantity = Literal["angle", "velocity", "acceleration", "jerk", "torque"]

#: Display scale factor (SI value times factor = displayed value) and y-axis label per quantity.
QUANTITY_LABELS: dict[str, tuple[float, str]] = {
    "angle": (180.0 / np.pi, "crank angle [deg]"),
    "velocity": (180.0 / np.pi, "crank angular velocity [deg/s]"),
    "acceleration": (180.0 / np.pi, "crank angular acceleration [deg/s^2]"),
    "jerk": (180.0 / np.pi, "crank angular jerk [deg/s^3]"),
    "torque": (1.0, "actuator torque [N m]"),
}

#: The same for prismatic joints (m -> mm, N).
_PRISMATIC_LABELS: dict[str, tuple[float, str]] = {
    "angle": (1e3, "joint position [mm]"),
    "velocity": (1e3, "joint velocity [mm/s]"),
    "acceleration": (1e3, "joint acceleration [mm/s^2]"),
    "jerk": (1e3, "joint jerk [mm/s^3]"),
    "torque": (1.0, "actuator force [N]"),
}

_M_TO_MM = 1000.0
_GUESS_STYLE: dict[str, Any] = {"linestyle": "--", "linewidth": 1.3, "alpha": 0.85}
_OPT_STYLE: dict[str, Any] = {"linestyle": "-", "linewidth": 1.8}


#: Fixed margins (left, right, bottom, top) in inches of the 2-D figures of this module:
#: room for the tick labels, the axis labels and a one-line title at the default font
#: size. ``constrained_layout`` finds about the same margins but measures every text
#: twice per save, which was 40 % of the time of a figure (``parapath paper``, issue 25).
_MARGINS_IN = (0.85, 0.15, 0.55, 0.4)


def _new_figure(figsize: tuple[float, float], *, fixed: bool = False) -> Figure:
    """A fresh Figure attached to an Agg canvas (no pyplot).

    ``fixed``: the margins of :data:`_MARGINS_IN` (and 0.75 in between stacked axes)
    instead of ``constrained_layout``.
    """
    fig = Figure(figsize=figsize, layout=None if fixed else "constrained")
    if fixed:
        w, h = figsize
        left, right, bottom, top = _MARGINS_IN
        fig.subplots_adjust(
            left=left / w,
            right=1.0 - right / w,
            bottom=bottom / h,
            top=1.0 - top / h,
            hspace=0.75 / (h / 2.0),
        )
    FigureCanvasAgg(fig)
    return fig


def _vector(a: ArrayLike, name: str) -> NDArray[np.float64]:
    arr = np.asarray(a, dtype=float)
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D array, got shape {arr.shape}")
    return arr


def _matrix(a: ArrayLike, name: str, n_rows: int, n_cols: int) -> NDArray[np.float64]:
    arr = np.asarray(a, dtype=float)
    if arr.shape != (n_rows, n_cols):
        raise ValueError(f"{name} must have shape ({n_rows}, {n_cols}), got {arr.shape}")
    return arr


def _points(a: ArrayLike, name: str) -> NDArray[np.float64]:
    arr = np.asarray(a, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] == 0:
        raise ValueError(f"{name} must have shape (N, 3) with N >= 1, got {arr.shape}")
    return arr


# --------------------------------------------------------------------------------------------
# Paper figures
# --------------------------------------------------------------------------------------------


def platform_path_figure(guess_xyz: ArrayLike, optimum_xyz: ArrayLike, *, title: str) -> Figure:
    """3D path of the moving-platform centre, guess vs optimum (paper Fig. 5).

    Parameters
    ----------
    guess_xyz : array_like, shape (N, 3)
        Platform-centre positions of the guess trajectory, in m (plotted dashed).
    optimum_xyz : array_like, shape (M, 3)
        Platform-centre positions of the optimum trajectory, in m (plotted solid).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        One 3D axes with axes labelled ``x [mm]``, ``y [mm]``, ``z [mm]``; the start (circle) and
        end (square) of each path are marked.
    """
    guess = _points(guess_xyz, "guess_xyz") * _M_TO_MM
    opt = _points(optimum_xyz, "optimum_xyz") * _M_TO_MM
    fig = _new_figure((6.5, 5.5), fixed=True)
    fig.subplots_adjust(left=0.0, right=0.97, bottom=0.03, top=0.95)
    ax = fig.add_subplot(projection="3d")
    for xyz, colour, style, name in (
        (guess, "C7", _GUESS_STYLE, "guess"),
        (opt, "C3", _OPT_STYLE, "optimum"),
    ):
        ax.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], color=colour, label=name, **style)
        ax.scatter(*xyz[0], color=colour, marker="o", s=30, depthshade=False)
        ax.scatter(*xyz[-1], color=colour, marker="s", s=30, depthshade=False)
    # Legend-only proxies for the markers, in neutral black.
    ax.plot([], [], [], "o", color="k", label="start")
    ax.plot([], [], [], "s", color="k", label="end")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize="small")
    return fig


def quantity_label(quantity: Quantity, kind: JointKind | str = "revolute") -> tuple[float, str]:
    """Display factor and y label of a joint quantity for a joint kind.

    Revolute joints: :data:`QUANTITY_LABELS` (deg, deg/s^j, N m); prismatic joints: mm,
    mm/s^j and N (``"actuator force [N]"``).
    """
    if quantity not in QUANTITY_LABELS:
        raise ValueError(f"quantity must be one of {sorted(QUANTITY_LABELS)}, got {quantity!r}")
    if JointKind(kind) is JointKind.REVOLUTE:
        return QUANTITY_LABELS[quantity]
    return _PRISMATIC_LABELS[quantity]


def time_series_figure(
    t_guess: ArrayLike,
    y_guess: ArrayLike,
    t_opt: ArrayLike,
    y_opt: ArrayLike,
    *,
    quantity: Quantity,
    title: str,
    joints: Sequence[Joint] | None = None,
) -> Figure:
    """A joint quantity against time, one curve per actuated joint, guess vs optimum (paper
    Figs. 6-10 for CaPaMan's three cranks).

    Parameters
    ----------
    t_guess : array_like, shape (N,)
        Sample times of the guess trajectory, in s.
    y_guess : array_like, shape (N, n)
        Guess values per joint in SI units (rad, rad/s, ..., N m; m, m/s, ..., N).
    t_opt : array_like, shape (M,)
        Sample times of the optimum trajectory, in s.
    y_opt : array_like, shape (M, n)
        Optimum values per joint in SI units.
    quantity : {"angle", "velocity", "acceleration", "jerk", "torque"}
        Selects the display conversion and y label (:func:`quantity_label`): revolute joints
        in deg, deg/s, deg/s^2, deg/s^3 and N m; prismatic joints in mm, mm/s, mm/s^2,
        mm/s^3 and N.
    title : str
        Figure title.
    joints : sequence of Joint, optional
        The n actuated joints (labels and kinds). Default: CaPaMan's three revolute cranks,
        labelled ``crank k``. Joints of both kinds get one axes each (revolute, prismatic).

    Returns
    -------
    matplotlib.figure.Figure
        x label ``time [s]``; one colour per joint, guess dashed, optimum solid, legend
        entries ``<label> guess`` / ``<label> optimum``.
    """
    if quantity not in QUANTITY_LABELS:
        raise ValueError(f"quantity must be one of {sorted(QUANTITY_LABELS)}, got {quantity!r}")
    if joints is None:
        joints = tuple(
            Joint(f"alpha{k}", JointKind.REVOLUTE, 0.0, np.pi, f"crank {k}") for k in (1, 2, 3)
        )
    n = len(joints)
    if n == 0:
        raise ValueError("joints must name at least one joint")
    tg = _vector(t_guess, "t_guess")
    to = _vector(t_opt, "t_opt")
    yg = _matrix(y_guess, "y_guess", tg.size, n)
    yo = _matrix(y_opt, "y_opt", to.size, n)
    kinds = [k for k in JointKind if any(j.kind is k for j in joints)]
    fig = _new_figure((7.5, 4.5 if len(kinds) == 1 else 7.5), fixed=True)
    for row, kind in enumerate(kinds):
        scale, ylabel = quantity_label(quantity, kind)
        ax = fig.add_subplot(len(kinds), 1, row + 1)
        for k, joint in enumerate(joints):
            if joint.kind is not kind:
                continue
            colour = f"C{k % 10}"
            ax.plot(
                tg, yg[:, k] * scale, color=colour, label=f"{joint.label} guess", **_GUESS_STYLE
            )
            ax.plot(
                to, yo[:, k] * scale, color=colour, label=f"{joint.label} optimum", **_OPT_STYLE
            )
        if quantity != "angle":  # a zero line only where the quantity changes sign
            ax.axhline(0.0, color="0.6", linewidth=0.6, zorder=0)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(ylabel)
        if row == 0:
            ax.set_title(title)
        ax.grid(True, alpha=0.3)
        ax.legend(ncols=3 if n <= 3 else 4, fontsize="small" if n <= 3 else "x-small")
    return fig


# --------------------------------------------------------------------------------------------
# Optimisation figures
# --------------------------------------------------------------------------------------------


def pareto_figure(
    energy: ArrayLike,
    time: ArrayLike,
    *,
    energy_label: str,
    weighted: Sequence[tuple[float, float, str]] | None = None,
    guess: tuple[float, float] | None = None,
    title: str = "Pareto front",
) -> Figure:
    """Energy / travel-time Pareto front.

    Parameters
    ----------
    energy : array_like, shape (K,)
        Energy objective of each front point, in the unit named by ``energy_label``.
    time : array_like, shape (K,)
        Travel time T of each front point, in s. Points are joined in order of increasing T.
    energy_label : str
        y-axis label including its unit, e.g. ``"E, mean absolute power [W]"``.
    weighted : sequence of (energy, time, label), optional
        Weighted-sum optima to mark individually (star markers, labelled in the legend).
    guess : (energy, time), optional
        The guess trajectory, marked with a cross.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        One axes, x label ``travel time T [s]``, y label ``energy_label``.
    """
    e = _vector(energy, "energy")
    t = _vector(time, "time")
    if e.shape != t.shape:
        raise ValueError(f"energy and time must have the same shape, got {e.shape} and {t.shape}")
    order = np.argsort(t, kind="stable")
    fig = _new_figure((6.5, 4.5), fixed=True)
    ax = fig.add_subplot()
    ax.plot(
        t[order], e[order], "-o", color="C0", markersize=4, linewidth=1.2, label="Pareto front"
    )
    markers = ("*", "P", "D", "^", "v", "h")
    for i, (we, wt, label) in enumerate(weighted or ()):
        ax.plot(
            [wt],
            [we],
            markers[i % len(markers)],
            color=f"C{(i + 1) % 10}",
            markersize=11,
            markeredgecolor="k",
            label=str(label),
            linestyle="none",
        )
    if guess is not None:
        ge, gt = guess
        ax.plot([gt], [ge], "x", color="k", markersize=9, mew=2, label="guess", linestyle="none")
    ax.set_xlabel("travel time T [s]")
    ax.set_ylabel(energy_label)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    return fig


def convergence_figure(
    histories: Mapping[str, tuple[ArrayLike, ArrayLike]],
    *,
    title: str,
    log_y: bool = False,
) -> Figure:
    """Best objective value against number of function evaluations for several runs.

    Parameters
    ----------
    histories : mapping of str to (n_evaluations, best_f)
        For each run label, ``n_evaluations`` (shape (K,), cumulative evaluation counts) and
        ``best_f`` (shape (K,), best objective value found so far, in the objective's unit).
    title : str
        Figure title.
    log_y : bool, optional
        Use a logarithmic y axis (only sensible for positive objectives).

    Returns
    -------
    matplotlib.figure.Figure
        One axes, x label ``number of evaluations``, y label ``best objective f``; each run is a
        post-step line.
    """
    if not histories:
        raise ValueError("histories must contain at least one run")
    fig = _new_figure((6.5, 4.5), fixed=True)
    ax = fig.add_subplot()
    for label, (n_eval, best_f) in histories.items():
        n = _vector(n_eval, f"histories[{label!r}] n_evaluations")
        f = _vector(best_f, f"histories[{label!r}] best_f")
        if n.shape != f.shape:
            raise ValueError(
                f"histories[{label!r}]: n_evaluations and best_f shapes differ "
                f"({n.shape} vs {f.shape})"
            )
        ax.plot(n, f, drawstyle="steps-post", linewidth=1.5, label=str(label))
    if log_y:
        ax.set_yscale("log")
    ax.set_xlabel("number of evaluations")
    ax.set_ylabel("best objective f")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    return fig


# --------------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------------


def save_figure(fig: Figure, path: str | os.PathLike[str], dpi: int = 110) -> Path:
    """Render ``fig`` as PNG and write it to ``path`` atomically.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Figure to save (its canvas is not replaced).
    path : str or os.PathLike
        Destination file; parent directories are created. Conventionally ends in ``.png``.
    dpi : int, optional
        Resolution in dots per inch.

    Returns
    -------
    pathlib.Path
        The written path. On error nothing is left behind and an existing file is untouched.
    """
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return atomic_write_bytes(path, buf.getvalue())
