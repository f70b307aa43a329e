"""3D animations of a robot's motion: the whole mechanism, guess and optimum, GIF or MP4.

:func:`animation_figure` draws every link of a robot's :meth:`skeleton
<parapath.robots.base.RobotModel.skeleton>` (base polygon, links by group, platform polygon
and the platform-centre trace) for one or more :class:`Motion` side by side or overlaid,
with a time readout, on an Agg figure (matplotlib's object API, never pyplot), frame by
frame (:class:`AnimationFrames`, or a :class:`~matplotlib.animation.FuncAnimation` from it).
:func:`write_animation` saves it atomically as GIF (Pillow, the frames drawn by blitting)
or MP4 (matplotlib's FFMpegWriter, when ffmpeg is installed). :func:`result_motions` and
:func:`animate_result` rebuild the robot, the guess and the optimum from a finished result
folder (``result.json``, ``trajectory.csv``) for ``parapath animate``. Formats and options:
``docs/outputs.md``, "Animations". The motions, their frame times and the reading of a
result folder live in :mod:`.motion` (re-exported here).

Time: by default the animation plays in real time (``duration=None``: its length is the
longest motion's travel time); ``duration`` stretches or squeezes it to that many seconds.
A motion that has ended holds its final pose until the longest one ends.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from matplotlib.animation import FFMpegWriter, FuncAnimation, writers
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import ScalarFormatter

from ..core.errors import ParapathInputError
from ..robots.skeleton import Skeleton
from .motion import Motion, frame_times, result_motions
from .motion import _guess_motion as _guess_motion  # the tests rebuild the guess through it

__all__ = [
    "ANIMATION_NAME",
    "AnimationFrames",
    "Layout",
    "Motion",
    "animate_result",
    "animation_figure",
    "check_animation_path",
    "frame_times",
    "mp4_available",
    "result_motions",
    "write_animation",
]

Layout = Literal["side", "overlay"]

#: Default file name of ``parapath animate`` inside the result folder.
ANIMATION_NAME = "animation.gif"

_M_TO_MM = 1e3
_MAX_PIXELS = 1.5e9  # the GIF's frames are held in memory at 1 byte per pixel
_GROUP_COLOURS = ("C0", "C1", "C2", "C4", "C5", "C6", "C8", "C9")


def mp4_available() -> bool:
    """True if matplotlib finds ffmpeg, the MP4 encoder."""
    return bool(writers.is_available("ffmpeg"))


# ------------------------------------------------------------------------------ drawing


def _segments(sk: Skeleton, names: Sequence[tuple[str, str]]) -> np.ndarray:
    """Polyline (F, 3 L, 3), mm, of L segments separated by NaN rows."""
    pts = {k: np.asarray(v, dtype=float) for k, v in sk.points.items()}
    f = sk.n_states
    gap = np.full((f, 3), np.nan)
    rows = [x for a, b in names for x in (pts[a], pts[b], gap)]
    return np.stack(rows, axis=1) * _M_TO_MM


def _polygon(sk: Skeleton, names: Sequence[str]) -> np.ndarray:
    """Closed polygon (F, len + 1, 3), mm."""
    closed = (*names, names[0])
    return np.stack([np.asarray(sk.points[k], dtype=float) for k in closed], axis=1) * _M_TO_MM


@dataclass(frozen=True, eq=False)
class _Drawn:
    """Everything drawn of one motion, per frame (mm)."""

    label: str
    groups: dict[str, np.ndarray]  # group -> (F, 3 L, 3)
    base: np.ndarray | None  # (F, nb + 1, 3)
    platform: np.ndarray | None  # (F, np + 1, 3)
    centre: np.ndarray  # (F, 3)
    path: np.ndarray  # (N, 3), dense platform-centre path
    path_t: np.ndarray  # (N,), s
    duration: float


def _drawn(robot: Any, motion: Motion, times: np.ndarray) -> _Drawn:
    sk: Skeleton = robot.skeleton(motion.at(times))
    groups: dict[str, list[tuple[str, str]]] = {}
    for link in sk.links:
        if link.group != "platform":  # the platform polygon draws its edges
            groups.setdefault(link.group, []).append((link.a, link.b))
    dense = robot.platform_pose(motion.q.T)[0] * _M_TO_MM
    return _Drawn(
        label=motion.label,
        groups={g: _segments(sk, v) for g, v in groups.items()},
        base=_polygon(sk, sk.base) if sk.base else None,
        platform=_polygon(sk, sk.platform) if sk.platform else None,
        centre=np.asarray(sk.points[sk.centre], dtype=float) * _M_TO_MM,
        path=dense,
        path_t=motion.t - motion.t[0],
        duration=motion.duration,
    )


def _limits(drawn: Sequence[_Drawn]) -> np.ndarray:
    """Cube (3, 2) of equal side around every drawn point, mm."""
    chunks = [d.path for d in drawn]
    for d in drawn:
        chunks += [g.reshape(-1, 3) for g in d.groups.values()]
        chunks += [p.reshape(-1, 3) for p in (d.base, d.platform) if p is not None]
    allp = np.concatenate(chunks)
    lo, hi = np.nanmin(allp, axis=0), np.nanmax(allp, axis=0)
    mid, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) * 1.05 + 1e-9
    return np.stack([mid - half, mid + half], axis=1)


def _axes(fig: Figure, n_panels: int, i: int, lim: np.ndarray) -> Any:
    """Panel i of n_panels: 3D axes with the cube ``lim`` (3, 2), mm, equal aspect, and
    tick labels in absolute millimetres (no offset: a CAD model far from the world origin
    would otherwise be labelled relative to an offset printed apart from the ticks)."""
    ax = fig.add_subplot(1, n_panels, i + 1, projection="3d")
    ax.set_xlim(*lim[0])
    ax.set_ylim(*lim[1])
    ax.set_zlim(*lim[2])
    ax.set_box_aspect((1.0, 1.0, 1.0))
    for axis, name in ((ax.xaxis, "x"), (ax.yaxis, "y"), (ax.zaxis, "z")):
        axis.set_major_formatter(ScalarFormatter(useOffset=False))
        axis.set_label_text(f"{name} [mm]", fontsize=7)
        axis.labelpad = -8
    ax.tick_params(labelsize=6, pad=-3)
    ax.locator_params(nbins=3)  # fewer tick labels: a third less drawing per frame
    ax.view_init(elev=22.0, azim=-60.0)
    return ax


@dataclass(frozen=True, eq=False)
class AnimationFrames:
    """An animation ready to be drawn frame by frame.

    Attributes
    ----------
    fig : matplotlib.figure.Figure
        On an Agg canvas.
    update : callable
        ``update(k)`` sets the artists to frame k (0 <= k < n_frames).
    playback : ndarray, shape (F,), s
        Playback time of each frame.
    times : ndarray, shape (F,), s
        Motion time each frame shows.
    fps : int
    dynamic : tuple of matplotlib artists
        The artists ``update`` changes; everything else is the same in every frame.
    """

    fig: Figure
    update: Callable[[int], list[Any]]
    playback: np.ndarray
    times: np.ndarray
    fps: int
    dynamic: tuple[Any, ...] = ()

    @property
    def n_frames(self) -> int:
        """F, the number of frames."""
        return int(self.playback.size)

    def rgba_frames(self, indices: Sequence[int] | None = None) -> Iterator[np.ndarray]:
        """The frames (all, or those at ``indices``) as RGBA arrays (height, width, 4),
        uint8, by blitting.

        The static part (axes, panes, ticks, titles, the dotted full paths) is drawn once;
        each frame restores it and draws only :attr:`dynamic` on top: about a sixth of the
        time of a full redraw, and the same pixels for the side-by-side layout (in the
        overlay the later motions' dotted paths sit under the earlier motions' links).
        """
        canvas = self.fig.canvas
        for a in self.dynamic:
            a.set_visible(False)
        canvas.draw()
        background = canvas.copy_from_bbox(self.fig.bbox)  # type: ignore[attr-defined]
        for a in self.dynamic:
            a.set_visible(True)
        for k in range(self.n_frames) if indices is None else indices:
            self.update(k)
            canvas.restore_region(background)  # type: ignore[attr-defined]
            for a in self.dynamic:
                (a.axes if a.axes is not None else self.fig).draw_artist(a)
            yield np.asarray(canvas.buffer_rgba()).copy()  # type: ignore[attr-defined]

    def func_animation(self) -> FuncAnimation:
        """A :class:`matplotlib.animation.FuncAnimation` of the frames (for notebooks)."""
        return FuncAnimation(
            self.fig, self.update, frames=self.n_frames, interval=1000.0 / self.fps
        )


def animation_figure(
    robot: Any,
    motions: Sequence[Motion],
    *,
    fps: int = 20,
    duration: float | None = None,
    layout: Layout = "side",
    width_px: int = 800,
    height_px: int = 420,
    dpi: int = 80,
    title: str = "",
) -> AnimationFrames:
    """The 3D animation of ``robot`` moving along ``motions``.

    Parameters
    ----------
    robot : RobotModel
        Any robot with ``skeleton(q)`` and ``platform_pose(q)``.
    motions : sequence of Motion
        Drawn side by side (``layout="side"``, one panel each, same axes limits) or in one
        panel (``"overlay"``: the first ones faint, the last one in colour).
    fps : int
        Frames per second, 1 to 100.
    duration : float, optional
        Playback length, s; default real time (the longest travel time).
    layout : {"side", "overlay"}
    width_px, height_px, dpi : int
        Frame size in pixels and the resolution used to draw it.
    title : str
        Figure title (the robot's name by default).

    Returns
    -------
    AnimationFrames
        The figure (Agg canvas) showing frame 0 and ``update(k)`` that draws frame k;
        ``.func_animation()`` for a :class:`~matplotlib.animation.FuncAnimation`.
    """
    if layout not in ("side", "overlay"):
        raise ParapathInputError(f"layout = {layout!r} is not known; use 'side' or 'overlay'")
    for name, v in (("width_px", width_px), ("height_px", height_px)):
        if not (isinstance(v, int) and 64 <= v <= 4096):
            raise ParapathInputError(f"{name} = {v!r} is not allowed: give 64 to 4096 pixels")
    playback, mtimes = frame_times(motions, fps, duration)
    if playback.size * width_px * height_px > _MAX_PIXELS:
        raise ParapathInputError(
            f"{playback.size} frames of {width_px} x {height_px} px are too many pixels (at "
            f"most {_MAX_PIXELS:.0e}): lower --fps, --duration or the size"
        )
    drawn = [_drawn(robot, m, mtimes) for m in motions]
    lim = _limits(drawn)
    group_names = sorted({g for d in drawn for g in d.groups})
    colour = {g: _GROUP_COLOURS[i % len(_GROUP_COLOURS)] for i, g in enumerate(group_names)}

    fig = Figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    n_panels = len(drawn) if layout == "side" else 1
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.07, top=0.9, wspace=0.0)
    axes = [_axes(fig, n_panels, i, lim) for i in range(n_panels)]
    fig.suptitle(title or f"{getattr(robot, 'name', 'robot')}", fontsize=10, y=0.985)

    artists: list[tuple[_Drawn, dict[str, Any]]] = []
    for i, d in enumerate(drawn):
        ax = axes[i] if layout == "side" else axes[0]
        faint = layout == "overlay" and i < len(drawn) - 1
        alpha = 0.35 if faint else 1.0
        arts: dict[str, Any] = {}
        ax.plot(*d.path.T, color="0.6", lw=0.8, ls=":", alpha=alpha)
        if d.base is not None:
            (arts["base"],) = ax.plot([], [], [], color="0.3", lw=1.2, alpha=alpha)
        for g in d.groups:
            c = "0.45" if faint else colour[g]
            (arts[g],) = ax.plot([], [], [], color=c, lw=1.8, alpha=alpha, label=None)
        if d.platform is not None:
            (arts["platform"],) = ax.plot([], [], [], color="C3", lw=2.0, alpha=alpha)
        (arts["trace"],) = ax.plot([], [], [], color="C3", lw=1.2, alpha=alpha)
        (arts["centre"],) = ax.plot([], [], [], "o", color="C3", ms=3, alpha=alpha)
        if layout == "side":
            ax.set_title(f"{d.label}, T = {d.duration:.3f} s", fontsize=9, pad=0)
        artists.append((d, arts))
    if layout == "overlay":
        names = " / ".join(f"{d.label} (T = {d.duration:.3f} s)" for d in drawn)
        axes[0].set_title(f"{names}; faint: {drawn[0].label}", fontsize=8, pad=0)
    keys = [("base", "0.3"), *((g, colour[g]) for g in group_names), ("platform", "C3")]
    handles = [Line2D([], [], color=c, lw=1.8, label=g) for g, c in keys]
    fig.legend(handles=handles, loc="lower center", fontsize=6, ncols=len(handles), frameon=False)
    readout = fig.text(0.01, 0.955, "", fontsize=9, family="monospace")

    def update(k: int) -> list[Any]:
        out: list[Any] = [readout]
        tk = float(mtimes[k])
        for d, arts in artists:
            for g, seg in d.groups.items():
                arts[g].set_data_3d(*seg[k].T)
            for key in ("base", "platform"):
                poly = getattr(d, key)
                if poly is not None:
                    arts[key].set_data_3d(*poly[k].T)
            upto = d.path[: int(np.searchsorted(d.path_t, tk, side="right"))]
            arts["trace"].set_data_3d(*upto.T)
            arts["centre"].set_data_3d(*d.centre[k : k + 1].T)
            out += list(arts.values())
        readout.set_text(f"t = {tk:6.3f} s")
        return out

    dynamic = tuple(update(0))
    return AnimationFrames(
        fig=fig, update=update, playback=playback, times=mtimes, fps=fps, dynamic=dynamic
    )


# ------------------------------------------------------------------------------ writing


def _owned(path: Path) -> bool:
    """``path`` is listed, unchanged, in the manifest of its folder or of a parent folder."""
    from .folders import nearest_manifest_folder, scan_output_dir

    folder = nearest_manifest_folder(path)
    if folder is None:
        return False
    return path.relative_to(folder).as_posix() in scan_output_dir(folder).ours


def _record(path: Path) -> None:
    """Add ``path`` to the nearest manifest above it, if any (``docs/outputs.md``)."""
    from .folders import add_to_manifest, nearest_manifest_folder

    folder = nearest_manifest_folder(path)
    if folder is not None:
        add_to_manifest(folder, [path])


def check_animation_path(out: str | os.PathLike[str]) -> Path:
    """Validate the destination of an animation; returns it.

    Raises
    ------
    ParapathInputError
        An unknown suffix (use ``.gif`` or ``.mp4``), MP4 without ffmpeg, a folder in the way,
        or an existing file that parapath did not write (no manifest lists it unchanged).
    """
    path = Path(out)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ParapathInputError(
            f"animation file '{out}' must end in .gif (Pillow) or .mp4 (ffmpeg)"
        )
    if suffix == ".mp4" and not mp4_available():
        raise ParapathInputError(
            f"'{out}': MP4 needs ffmpeg, which is not installed (Debian: apt-get install "
            "ffmpeg); write a .gif instead"
        )
    if path.is_dir():
        raise ParapathInputError(f"animation file '{out}' is a folder: give a file name")
    if path.exists() and not _owned(path.resolve()):
        raise ParapathInputError(
            f"'{out}' exists and parapath did not write it (or it changed since): give "
            "another --out, or move the file away"
        )
    for parent in path.resolve().parents:
        if parent.exists():
            if not parent.is_dir():
                raise ParapathInputError(f"animation file '{out}': '{parent}' is not a folder")
            break
    return path


def _palette(rgba: np.ndarray, palette: Any) -> Any:
    """One GIF frame: the RGB of ``rgba`` mapped to the animation's palette, no dithering
    (1 byte per pixel held in memory)."""
    from PIL import Image

    return Image.fromarray(rgba[..., :3]).quantize(palette=palette, dither=Image.Dither.NONE)


def _save_gif(frames: AnimationFrames, tmp: str) -> None:
    """The blitted frames as an endless GIF, 1000 / fps ms per frame (as PillowWriter
    writes it, which redraws every frame in full and quantises each one alone).

    One 256-colour palette (median cut of the first, middle and last frames) for every
    frame: no colour flicker, and 30 times faster than an adaptive palette per frame.
    """
    from PIL import Image

    n = frames.n_frames
    samples = np.concatenate(list(frames.rgba_frames([0, n // 2, n - 1])), axis=0)
    palette = Image.fromarray(samples[..., :3]).quantize(256, method=Image.Quantize.MEDIANCUT)
    images = [_palette(rgba, palette) for rgba in frames.rgba_frames()]
    images[0].save(
        tmp,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=int(1000 / frames.fps),
        loop=0,
    )


def _save_frames(frames: AnimationFrames, writer: Any, tmp: str, dpi: int) -> None:
    """Draw each frame once (``FuncAnimation.save`` draws it twice) into the writer.

    An error while drawing is raised as itself, not as the writer's complaint on closing a
    file with no frames.
    """
    failed: list[BaseException] = []
    try:
        with writer.saving(frames.fig, tmp, dpi):
            try:
                for k in range(frames.n_frames):
                    frames.update(k)
                    writer.grab_frame()
            except BaseException as exc:
                failed.append(exc)
                raise
    except BaseException:
        if failed:
            raise failed[0] from None
        raise


def write_animation(
    out: str | os.PathLike[str],
    robot: Any,
    motions: Sequence[Motion],
    *,
    fps: int = 20,
    duration: float | None = None,
    layout: Layout = "side",
    width_px: int = 800,
    height_px: int = 420,
    dpi: int = 80,
    title: str = "",
    record: bool = True,
) -> Path:
    """Write the animation of :func:`animation_figure` to ``out`` (``.gif`` or ``.mp4``).

    The file is written under a temporary name in the same folder and renamed into place,
    so a failed or interrupted run leaves no partial file; an existing file is replaced only
    if parapath wrote it (a manifest lists it, unchanged). With ``record`` the new file is
    added to the nearest manifest above it, so a later run may replace it.

    Returns
    -------
    pathlib.Path
        ``out``.
    """
    path = check_animation_path(out)
    frames = animation_figure(
        robot,
        motions,
        fps=fps,
        duration=duration,
        layout=layout,
        width_px=width_px,
        height_px=height_px,
        dpi=dpi,
        title=title,
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = path.suffix.lower()
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    try:
        if suffix == ".gif":
            _save_gif(frames, tmp)
        else:
            _save_frames(frames, FFMpegWriter(fps=fps), tmp, dpi)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    if record:
        _record(path.resolve())
    return path


def animate_result(
    result_dir: str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    *,
    fps: int = 20,
    duration: float | None = None,
    layout: Layout = "side",
    width_px: int = 800,
    height_px: int = 420,
) -> Path:
    """Animate the guess and the optimum of a result folder; returns the file written.

    ``out`` defaults to ``RESULT_DIR/animation.gif`` (added to the folder's manifest).
    """
    folder = Path(result_dir)
    dest = check_animation_path(folder / ANIMATION_NAME if out is None else out)
    robot, motions = result_motions(folder)
    return write_animation(
        dest,
        robot,
        motions,
        fps=fps,
        duration=duration,
        layout=layout,
        width_px=width_px,
        height_px=height_px,
        title=f"{robot.name}: {'/'.join(folder.resolve().parts[-2:])}",
    )
