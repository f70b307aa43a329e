"""Tests of the animations, the drawn mechanism, the reports' media and the browser check.

Sources of the numbers: the modelled link lengths are the robots' data (Table 1 of the paper
for CaPaMan, ``robots/delta/data/delta.toml``); a drawn link must have its modelled length to
1e-9 m (issue 16), far above the ~1e-16 m of rounding in the forward kinematics and far
below any visible error (a pixel of the animations is about 1 mm).
"""

from __future__ import annotations

import base64
import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageChops

from parapath.cli import main
from parapath.config import paper_problem
from parapath.core.errors import ParapathInputError
from parapath.reporting import animation as anim_mod
from parapath.reporting.animation import (
    ANIMATION_NAME,
    Motion,
    animate_result,
    frame_times,
    mp4_available,
    result_motions,
    write_animation,
)
from parapath.reporting.browser_check import check_in_browser, check_media, find_chromium
from parapath.reporting.folders import MANIFEST_NAME, scan_output_dir
from parapath.reporting.html import FigureRef, ReportSection, render_report
from parapath.reporting.interactive import pareto_interactive, time_series_interactive
from parapath.reporting.outputs import problem_to_dict
from parapath.robots import ROBOT_KINDS, robot_model
from parapath.robots.delta.mujoco_model import cycle_states

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
LENGTH_TOL_M = 1e-9  # issue 16: every drawn link has its modelled length to 1e-9 m


@pytest.fixture(scope="module")
def capaman():
    return robot_model("capaman")


@pytest.fixture(scope="module")
def delta():
    return robot_model("delta")


@pytest.fixture(scope="module")
def paper_move():
    """The paper's example move (guess, T0 = 2 s), 101 states (n, M)."""
    problem = paper_problem((0.8, 0.2))
    st = problem.states(problem.x_guess, 101)
    return st["t"], st["q"].T


# ------------------------------------------------------------------- the drawn mechanism


def _assert_assembled(sk, expected_links: int) -> None:
    assert len(sk.links) == expected_links
    errors = sk.length_errors()
    assert set(errors) == {k.name for k in sk.links}
    for name, err in errors.items():
        assert err.shape == (sk.n_states,)
        assert np.all(np.isfinite(err)), name
        assert err.max() < LENGTH_TOL_M, (name, err.max())


def test_capaman_skeleton_is_assembled_on_the_papers_move(capaman, paper_move):
    _, q = paper_move
    sk = capaman.skeleton(q)
    # Per leg: frame link, crank, follower, coupler, stroke, bar; plus 3 platform sides.
    _assert_assembled(sk, 3 * 6 + 3)
    assert {k.group for k in sk.links} == {
        "frame",
        "crank",
        "follower",
        "coupler",
        "stroke",
        "bar",
        "platform",
    }
    g = capaman.geometry
    lengths = {k.name: k.length for k in sk.links}
    assert lengths["crank1"] == g.crank and lengths["bar2"] == g.bar  # Table 1 data
    assert lengths["stroke3"] is None  # prismatic: its length is the stroke
    # The strokes move on this move (a test of the variable lengths that can fail).
    assert np.ptp(sk.variable_lengths["stroke1"]) > 1e-4


def test_capaman_skeleton_is_the_forward_kinematics(capaman, paper_move):
    from parapath.robots.capaman.kinematics import forward_kinematics

    _, q = paper_move
    sk = capaman.skeleton(q)
    pose = forward_kinematics(capaman.geometry, q.T)
    for k in range(3):
        np.testing.assert_allclose(sk.points[f"H{k + 1}"], pose.joints[:, k], atol=1e-15)
    np.testing.assert_allclose(sk.points["H"], capaman.platform_pose(q.T)[0], atol=1e-15)
    # The base does not move; the cranks start at the crank pivots on the base plane.
    np.testing.assert_allclose(np.ptp(sk.points["A1"], axis=0), 0.0, atol=0.0)
    assert np.all(sk.points["A2"][:, 2] == 0.0)


def test_delta_skeleton_is_assembled_on_the_cycle(delta):
    q = cycle_states(delta.data, 41)[0].T  # (3, 41), the Adept cycle
    sk = delta.skeleton(q)
    # Per leg: upper arm, elbow bar, two rods, wrist bar.
    _assert_assembled(sk, 3 * 5)
    np.testing.assert_allclose(sk.points["P"], delta.platform_pose(q.T)[0], atol=1e-15)
    g = delta.data.geometry
    assert {k.length for k in sk.links if k.group == "forearm"} == {g.forearm}


@pytest.mark.parametrize("kind", ROBOT_KINDS)
def test_every_robot_draws_an_assembled_skeleton(kind):
    # Every robot behind the protocol: its reference move, straight in joint space.
    robot = robot_model(kind)
    start, end = robot.check_move
    q = start[:, None] + (end - start)[:, None] * np.linspace(0.0, 1.0, 21)
    sk = robot.skeleton(q)
    assert sk.n_states == 21 and sk.links and sk.platform
    for name, err in sk.length_errors().items():
        assert np.all(err < LENGTH_TOL_M), (name, err.max())
    np.testing.assert_allclose(sk.points[sk.centre], robot.platform_pose(q.T)[0], atol=1e-12)


def test_skeleton_rejects_bad_shapes(capaman, delta):
    for robot in (capaman, delta):
        with pytest.raises(ParapathInputError, match=r"\(3, M\)"):
            robot.skeleton(np.zeros((4, 2)))


# ------------------------------------------------------------------------ frame times


def test_frame_times_real_time_by_default(paper_move):
    t, q = paper_move  # T = 2 s
    play, motion = frame_times([Motion("a", t, q)], fps=10)
    assert play.size == 21  # 0, 0.1, ..., 2.0 s
    np.testing.assert_allclose(play, motion, atol=0.0)  # real time
    assert play[-1] == 2.0
    play, motion = frame_times([Motion("a", t, q)], fps=10, duration=1.0)
    assert play.size == 11
    np.testing.assert_allclose(motion, 2.0 * play, atol=1e-15)  # twice as fast
    short = Motion("b", t[:51], q[:, :51])  # 1 s: holds its end pose
    np.testing.assert_allclose(short.at(np.array([1.5]))[:, 0], q[:, 50], atol=0.0)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"fps": 0}, "fps = 0"),
        ({"fps": 2.5}, "whole number"),
        ({"fps": 10, "duration": -1.0}, "duration = -1.0"),
        ({"fps": 100, "duration": 1e4}, "too many"),
    ],
)
def test_frame_times_bad_input(paper_move, kw, match):
    t, q = paper_move
    with pytest.raises(ParapathInputError, match=match):
        frame_times([Motion("a", t, q)], **kw)


def test_motion_bad_input():
    with pytest.raises(ParapathInputError, match="increase"):
        Motion("m", np.array([0.0, 0.0]), np.zeros((3, 2)))
    with pytest.raises(ParapathInputError, match=r"\(n joints, 2\)"):
        Motion("m", np.array([0.0, 1.0]), np.zeros((3, 3)))


# ---------------------------------------------------------------------------- writing


def _frames(path: Path) -> list[Image.Image]:
    with Image.open(path) as im:
        out = []
        for k in range(im.n_frames):
            im.seek(k)
            out.append(im.convert("RGB"))
        return out


def test_gif_frames_count_size_and_differ(tmp_path, capaman, paper_move):
    t, q = paper_move
    guess = Motion("guess", t, q)
    slow = Motion("slower", 1.5 * t, q)  # 3 s
    path = write_animation(
        tmp_path / "a.gif", capaman, [guess, slow], fps=4, width_px=320, height_px=200
    )
    frames = _frames(path)
    assert len(frames) == 13  # real time: 3 s at 4 fps, both ends
    assert {f.size for f in frames} == {(320, 200)}
    with Image.open(path) as im:
        assert im.info["duration"] == 250  # ms per frame at 4 fps
    diff = ImageChops.difference(frames[0], frames[6]).getbbox()
    assert diff is not None  # the mechanism moved
    # No temporary file is left beside it.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif"]


def test_overlay_layout_and_delta(tmp_path, delta):
    q = cycle_states(delta.data, 21)[0].T
    t = np.linspace(0.0, 2.0, 21)
    path = write_animation(
        tmp_path / "d.gif",
        delta,
        [Motion("guess", t, q), Motion("optimum", t, q[:, ::-1].copy())],
        fps=2,
        layout="overlay",
        width_px=240,
        height_px=240,
    )
    frames = _frames(path)
    assert len(frames) == 5 and frames[0].size == (240, 240)
    assert ImageChops.difference(frames[0], frames[2]).getbbox() is not None
    with pytest.raises(ParapathInputError, match="layout"):
        write_animation(tmp_path / "e.gif", delta, [Motion("g", t, q)], layout="grid")  # type: ignore[arg-type]


def test_blitted_frames_are_full_redraws(capaman, paper_move):
    # The GIF's frames are blitted (static part drawn once); they must equal full redraws.
    t, q = paper_move
    frames = anim_mod.animation_figure(
        capaman,
        [Motion("g", t, q), Motion("o", t, q[:, ::-1].copy())],
        fps=2,
        width_px=240,
        height_px=160,
    )
    blitted = list(frames.rgba_frames())
    assert len(blitted) == frames.n_frames == 5
    for k in (0, 3):
        frames.update(k)
        frames.fig.canvas.draw()
        full = np.asarray(frames.fig.canvas.buffer_rgba())
        assert np.array_equal(blitted[k], full)  # bit for bit


def test_mp4_needs_ffmpeg(tmp_path, capaman, paper_move):
    t, q = paper_move
    if mp4_available():
        path = write_animation(tmp_path / "a.mp4", capaman, [Motion("g", t, q)], fps=2)
        assert path.stat().st_size > 1000
    else:
        with pytest.raises(ParapathInputError, match="apt-get install ffmpeg"):
            write_animation(tmp_path / "a.mp4", capaman, [Motion("g", t, q)], fps=2)
        assert list(tmp_path.iterdir()) == []


def test_failed_write_leaves_nothing(tmp_path, capaman, paper_move, monkeypatch):
    t, q = paper_move

    calls: list[int] = []
    original = anim_mod._palette

    def broken(rgba, palette):
        calls.append(1)
        if len(calls) == 3:  # in the middle of the frames
            raise OSError("disk full")
        return original(rgba, palette)

    monkeypatch.setattr(anim_mod, "_palette", broken)
    with pytest.raises(OSError, match="disk full"):
        write_animation(tmp_path / "a.gif", capaman, [Motion("g", t, q)], fps=2)
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------- result folders


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A finished ``parapath optimize`` folder (paper example, small budget)."""
    out = tmp_path_factory.mktemp("run") / "paper"
    cfg = str(EXAMPLES / "paper.toml")
    code = main(["optimize", cfg, "--budget", "60", "--method", "slsqp", "--out", str(out)])
    assert code in (0, 3)  # 3: infeasible but written for inspection
    return out


@pytest.mark.parametrize("zero_acc", [False, True])
def test_guess_is_rebuilt_from_result_json(zero_acc):
    problem = dataclasses.replace(paper_problem((0.8, 0.2)), zero_acceleration=zero_acc)
    record = json.loads(json.dumps(problem_to_dict(problem), default=lambda a: a.tolist()))
    guess = anim_mod._guess_motion(record, n=201)
    st = problem.states(problem.x_guess, 201)
    np.testing.assert_allclose(guess.t, st["t"], atol=1e-12)  # s
    np.testing.assert_allclose(guess.q, st["q"].T, atol=1e-12)  # rad: the same spline


def test_guess_of_a_prismatic_robot_is_rebuilt_from_result_json():
    # result.json names a prismatic robot's SI task keys "_m" (reporting.outputs); the
    # animation rebuilds its guess from them as from CaPaMan's "_rad" keys.
    from _fake_robots import SixSliders
    from parapath.problem import Task, TrajectoryProblem

    problem = TrajectoryProblem(
        robot=SixSliders(), task=Task(np.full(6, 0.42), np.linspace(0.40, 0.50, 6))
    )
    record = json.loads(json.dumps(problem_to_dict(problem), default=lambda a: a.tolist()))
    assert "s_start_m" in record["task"]
    guess = anim_mod._guess_motion(record, n=51)
    st = problem.states(problem.x_guess, 51)
    np.testing.assert_allclose(guess.q, st["q"].T, atol=1e-12)  # m: the same spline


def test_result_motions(run_dir):
    robot, (guess, optimum) = result_motions(run_dir)
    assert robot.kind == "capaman"
    data = json.loads((run_dir / "result.json").read_text())
    assert optimum.duration == pytest.approx(data["result"]["time_s"], abs=1e-12)
    assert guess.duration == pytest.approx(2.0, abs=0.0)  # T0 of the paper's guess
    np.testing.assert_allclose(guess.q[:, 0], optimum.q[:, 0], atol=1e-12)  # same start


def test_cli_animate_a_run_folder(run_dir, capsys):
    args = ["animate", str(run_dir), "--fps", "2", "--duration", "1"]
    assert main(args) == 0
    path = run_dir / ANIMATION_NAME
    assert len(_frames(path)) == 3  # 1 s at 2 fps
    # Listed in the folder's manifest: the folder stays parapath's, and a rerun replaces it.
    assert ANIMATION_NAME in json.loads((run_dir / MANIFEST_NAME).read_text())["files"]
    assert scan_output_dir(run_dir).foreign == []
    assert main([*args, "--layout", "overlay"]) == 0
    assert "wrote" in capsys.readouterr().out


def test_cli_animate_refuses_a_foreign_file(run_dir, tmp_path, capsys):
    foreign = tmp_path / "mine.gif"
    foreign.write_bytes(b"not parapath's")
    assert main(["animate", str(run_dir), "--out", str(foreign), "--fps", "1"]) == 2
    err = capsys.readouterr().err
    assert "parapath did not write it" in err and err.count("\n") == 1
    assert foreign.read_bytes() == b"not parapath's"


@pytest.mark.parametrize(
    ("setup", "match"),
    [
        ("missing", "does not exist"),
        ("empty", "holds no result.json"),
        ("garbage", "not readable JSON"),
        ("other", "not a parapath result"),
        ("suffix", "must end in .gif"),
        ("fps", "fps = 0"),
    ],
)
def test_cli_animate_bad_input_is_one_line(tmp_path, run_dir, capsys, setup, match):
    folder = tmp_path / "r"
    extra: list[str] = []
    if setup != "missing":
        folder.mkdir()
    if setup == "garbage":
        (folder / "result.json").write_text("{not json")
    elif setup == "other":
        (folder / "result.json").write_text('{"format": "something/1"}')
    elif setup in ("suffix", "fps"):
        folder = run_dir
        extra = ["--out", str(tmp_path / "a.png")] if setup == "suffix" else ["--fps", "0"]
    assert main(["animate", str(folder), *extra]) == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "a.png").exists()


def test_animate_result_without_trajectory_csv(run_dir, tmp_path):
    # The optimum rebuilt from result.json's control points equals trajectory.csv's.
    copy = tmp_path / "run"
    copy.mkdir()
    (copy / "result.json").write_bytes((run_dir / "result.json").read_bytes())
    _, (_, from_json) = result_motions(copy)
    _, (_, from_csv) = result_motions(run_dir)
    table = np.loadtxt(run_dir / "trajectory.csv", delimiter=",", skiprows=1)
    header = (run_dir / "trajectory.csv").read_text().split("\n", 1)[0].split(",")
    qdd = table[:, [header.index(f"alpha{k}_ddot") for k in (1, 2, 3)]]
    h = float(np.diff(from_csv.t).max())
    # Linear interpolation of the 1 kHz table errs by at most h^2 / 8 max|q''|.
    tol = h * h / 8.0 * float(np.abs(qdd).max()) + 1e-12
    np.testing.assert_allclose(from_csv.at(from_json.t), from_json.q, rtol=0.0, atol=tol)
    path = animate_result(copy, fps=1, width_px=160, height_px=120)
    assert path == copy / ANIMATION_NAME and len(_frames(path)) >= 2


# -------------------------------------------------------------- the reports' media


@pytest.fixture(scope="module")
def small_report(tmp_path_factory, capaman, paper_move) -> Path:
    """A report with a GIF, a PNG and two interactive figures."""
    folder = tmp_path_factory.mktemp("report")
    t, q = paper_move
    gif = write_animation(
        folder / "a.gif", capaman, [Motion("g", t, q)], fps=2, width_px=200, height_px=150
    )
    png = folder / "b.png"
    Image.new("RGB", (40, 30), "white").save(png)
    curves = [("guess", t, q.T, True), ("optimum", t, 1.01 * q.T, False)]
    section = ReportSection(
        heading="Media",
        paragraphs=("A paragraph long enough that the page is not blank. " * 8,),
        figures=(FigureRef(gif, "animation"), FigureRef(png, "png")),
        interactive=(
            time_series_interactive(curves, ylabel="crank angle [deg]", scale=180 / np.pi),
            pareto_interactive(
                np.array([1.0, 2.0]), np.array([2.0, 1.0]), energy_label="E [J]", guess=(3, 2)
            ),
        ),
    )
    html = render_report(title="test", intro_markdownish="intro", sections=[section])
    path = folder / "report.html"
    path.write_text(html, encoding="utf-8")
    return path


def test_report_media_decode(small_report):
    page = small_report.read_text(encoding="utf-8")
    rep = check_media(page)
    assert rep.ok, rep.problems
    assert rep.images == 2 and rep.gif_frames == [5]  # 2 s at 2 fps, both ends
    assert rep.image_sizes == [(200, 150), (40, 30)]
    assert rep.plots == 2
    assert page.count("Plotly.newPlot") == 1  # the loader once; plotly.js inlined once
    # Each front point's time and energy are in its hover data.
    spec = json.loads(re.findall(r'data-target="[^"]+">(.*?)</script>', page)[1])
    assert "T = %{x:.4f} s" in spec["data"][0]["hovertemplate"]


def test_report_media_problems_are_found(small_report):
    page = small_report.read_text(encoding="utf-8")
    uri = re.search(r"data:image/gif;base64,([A-Za-z0-9+/=]+)", page)
    assert uri is not None
    truncated = base64.b64encode(base64.b64decode(uri.group(1))[:200]).decode()
    bad = page.replace(uri.group(1), truncated)
    bad = bad.replace('"data":[', '"data":[[', 1)  # the first figure's JSON breaks
    rep = check_media(bad + '<img src="missing.png">')
    assert len(rep.problems) == 3, rep.problems
    assert any("does not decode" in p for p in rep.problems)
    assert any("JSON does not parse" in p for p in rep.problems)
    assert any("missing.png" in p for p in rep.problems)


@pytest.mark.skipif(find_chromium() is None, reason="Chromium is not installed (make test in CI)")
def test_browser_check(small_report, tmp_path):
    good = check_in_browser(small_report)
    assert good.ok and not good.warnings, good.summary()
    assert good.result["plots_drawn"] == 2 and len(good.result["images"]) == 2
    section = ReportSection(heading="Broken", paragraphs=("x",))
    bad_page = render_report(title="bad", intro_markdownish="", sections=[section]).replace(
        "</body>", '<img src="gone.png"><script>console.error("boom")</script></body>'
    )
    (tmp_path / "report.html").write_text(bad_page, encoding="utf-8")
    rep = check_in_browser(tmp_path)  # a folder: its report.html
    assert not rep.ok
    assert any("console.error: boom" in p for p in rep.problems)
    assert any("image 1 did not load" in p for p in rep.problems)
    assert any("blank page" in p for p in rep.problems)
