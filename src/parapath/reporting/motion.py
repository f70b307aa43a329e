"""The motions an animation shows: joint trajectories, their frame times, and the guess and
optimum of a finished result folder.

:class:`Motion` is one joint trajectory (times, joint-first coordinates); :func:`frame_times`
maps playback time to motion time (real time by default, or stretched to a ``duration``);
:func:`result_motions` rebuilds the robot, the guess and the optimum from ``result.json`` and
``trajectory.csv``. :mod:`.animation` draws and writes them. No plotting here.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import ParapathInputError

__all__ = ["Motion", "frame_times", "result_motions"]

_MAX_FRAMES = 5000  # about 3 min at 25 fps: beyond that a GIF is no longer useful


@dataclass(frozen=True, eq=False)
class Motion:
    """A joint trajectory to animate.

    Parameters
    ----------
    label : str
        E.g. ``"guess"`` or ``"optimum"``.
    t : ndarray, shape (N,), s
        Sample times, increasing, from 0.
    q : ndarray, shape (n, N)
        Joint coordinates (SI), joint-first.
    """

    label: str
    t: np.ndarray
    q: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        q = np.asarray(self.q, dtype=float)
        if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)):
            raise ParapathInputError(
                f"motion {self.label!r}: t must be at least 2 finite times, got shape {t.shape}"
            )
        if not np.all(np.diff(t) > 0.0):
            raise ParapathInputError(f"motion {self.label!r}: times must increase strictly")
        if q.ndim != 2 or q.shape[1] != t.size or not np.all(np.isfinite(q)):
            raise ParapathInputError(
                f"motion {self.label!r}: q has shape {q.shape}; it must be (n joints, "
                f"{t.size}) finite values"
            )
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "q", q)

    @property
    def duration(self) -> float:
        """Travel time, s."""
        return float(self.t[-1] - self.t[0])

    def at(self, times: np.ndarray) -> np.ndarray:
        """Joint coordinates (n, F) at motion times (F,), s (linear interpolation; the end
        pose is held after the end)."""
        tt = np.clip(np.asarray(times, dtype=float) + self.t[0], self.t[0], self.t[-1])
        return np.stack([np.interp(tt, self.t, row) for row in self.q])


def frame_times(
    motions: Sequence[Motion], fps: int, duration: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Playback and motion times of the frames.

    Parameters
    ----------
    motions : sequence of Motion
    fps : int
        Frames per second of the animation, 1 to 100.
    duration : float, optional
        Playback length, s; default the longest travel time (real time).

    Returns
    -------
    playback : ndarray, shape (F,), s
        0, 1/fps, ..., the playback length (the last frame at the end).
    motion : ndarray, shape (F,), s
        The motion time each frame shows.
    """
    if not motions:
        raise ParapathInputError("nothing to animate: give at least one motion")
    if isinstance(fps, bool) or not isinstance(fps, int | np.integer) or not 1 <= fps <= 100:
        raise ParapathInputError(
            f"fps = {fps!r} is not allowed: give a whole number of frames per second, 1 to 100"
        )
    span = max(m.duration for m in motions)
    play = span if duration is None else float(duration)
    if not (math.isfinite(play) and play > 0.0):
        raise ParapathInputError(
            f"duration = {duration!r} s is not allowed: give a playback length > 0 s"
        )
    n = math.ceil(round(play * fps, 9)) + 1
    if n > _MAX_FRAMES:
        raise ParapathInputError(
            f"{n} frames ({play:g} s at {fps:g} fps) is too many (at most {_MAX_FRAMES}): "
            "lower --fps or --duration"
        )
    playback = np.minimum(np.arange(n) / fps, play)
    return playback, playback * (span / play)


def _read_result(folder: Path) -> dict[str, Any]:
    if not folder.is_dir():
        raise ParapathInputError(f"result folder '{folder}' does not exist or is not a folder")
    path = folder / "result.json"
    if not path.is_file():
        raise ParapathInputError(
            f"'{folder}' holds no result.json: give a folder written by parapath optimize "
            "(or a case folder of parapath paper)"
        )
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ParapathInputError(f"'{path}' is not readable JSON ({exc})") from None
    except RecursionError:
        raise ParapathInputError(f"'{path}' nests arrays or objects too deeply") from None
    if not isinstance(data, dict) or data.get("format") != "parapath-result/1":
        raise ParapathInputError(f"'{path}' is not a parapath result (format parapath-result/1)")
    return data


def _task_vector(task: dict[str, Any], which: str) -> np.ndarray:
    """The task's SI joint vector: ``<group>_<which>_rad`` (revolute actuators), ``_m``
    (prismatic) or ``_si`` (both kinds), as reporting.outputs.problem_to_dict names it."""
    for key, value in task.items():
        if any(key.endswith(f"_{which}_{unit}") for unit in ("rad", "m", "si")):
            return np.asarray(value, dtype=float)
    raise ParapathInputError(f"result.json: the task has no '{which}' joint values")


def _guess_motion(problem: dict[str, Any], n: int = 301) -> Motion:
    """The problem's initial guess: the polynomial rest-to-rest move over T0."""
    from ..trajectory import RestToRest, SplineTrajectory, polynomial_guess

    task, spline = problem["task"], problem["spline"]
    start, end = _task_vector(task, "start"), _task_vector(task, "end")
    n_ctrl = int(spline["n_ctrl"])
    zero_acc = bool(task.get("zero_end_acceleration", False))
    cp = polynomial_guess(start, end, n_ctrl, float(spline.get("guess_shape", 0.0)))
    if zero_acc:  # the problem's projection onto p2 = p0, p_{m-3} = p_{m-1}
        rest = RestToRest(start, end, n_ctrl, True)
        full = np.array(cp)
        full[:, 2], full[:, -3] = full[:, 0], full[:, -1]
        cp = rest.control_points(rest.free_points(full))
    samples = SplineTrajectory(cp, np.asarray(float(problem["objective"]["T0_s"]))).sample(n)
    return Motion("guess", samples.t, samples.alpha.T)


def _csv_motion(path: Path, names: Sequence[str]) -> Motion:
    try:
        with path.open(encoding="utf-8") as fh:
            header = fh.readline().strip().split(",")
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ParapathInputError(f"'{path}' is not a readable trajectory table ({exc})") from None
    missing = [c for c in ("t", *names) if c not in header]
    if missing or table.shape[1] != len(header):
        raise ParapathInputError(
            f"'{path}' lacks the columns {', '.join(missing) or '(row width)'}: it must be a "
            "parapath trajectory.csv"
        )
    cols = [header.index(c) for c in names]
    return Motion("optimum", table[:, header.index("t")], table[:, cols].T)


def result_motions(result_dir: str | os.PathLike[str]) -> tuple[Any, list[Motion]]:
    """The robot, the guess and the optimum of a finished result folder.

    The robot is rebuilt from ``result.json`` (``problem.robot_kind`` and its config
    section), the optimum read from ``trajectory.csv`` (or, if that is missing, rebuilt from
    the control points in ``result.json``), the guess rebuilt from the task, the spline and
    T0 recorded there.

    Raises
    ------
    ParapathInputError
        A missing folder or file, a file that is not parapath's, a robot that no longer
        builds from its config.
    """
    from ..robots import robot_model
    from ..trajectory import SplineTrajectory

    folder = Path(result_dir)
    data = _read_result(folder)
    try:
        problem = data["problem"]
        robot = robot_model(problem["robot_kind"], problem["robot"])
        guess = _guess_motion(problem)
        names = [j.name for j in robot.actuated]
        csv_path = folder / "trajectory.csv"
        if csv_path.is_file():
            optimum = _csv_motion(csv_path, names)
        else:
            res = data["result"]
            cp = np.asarray(res["control_points_rad"], dtype=float)
            samples = SplineTrajectory(cp, np.asarray(float(res["time_s"]))).sample(301)
            optimum = Motion("optimum", samples.t, samples.alpha.T)
    except (KeyError, TypeError, ValueError) as exc:
        raise ParapathInputError(
            f"'{folder / 'result.json'}' lacks what an animation needs ({type(exc).__name__}: "
            f"{exc}); give a folder written by this parapath version"
        ) from None
    return robot, [guess, optimum]
