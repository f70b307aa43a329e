"""Bring your own robot (issue 23, second part): URDF weld and revolute closures, the default
platform, animations of models far from the world origin, and the 36-joint Cassie-like
benchmark model (tests/fixtures/cassie_like/, the model of issue 26).

Tolerances: efforts of two descriptions of one mechanism agree to 1e-9 of the peak (issue
23, item 5; measured 5e-13 for the weld, 6e-12 for the gimbal, whose two 1e-12 kg elbow
links are the difference); the physics checks use their own tolerances (run_checks).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from parapath.cli import main
from parapath.core.errors import ParapathInputError
from parapath.reporting.animation import Motion, animation_figure
from parapath.robots import robot_model
from parapath.robots.mjcf import MjcfModel
from parapath.verification.physics import run_checks

ROOT = Path(__file__).resolve().parents[1]
FIX = ROOT / "tests" / "fixtures"
FIVE = ["q1", "q2"]
#: five_bar.xml's home crank angles (its URDF angles are these less the reference).
REF = np.radians([120.0, 60.0])[:, None]


def _states(count: int = 40, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = REF + rng.uniform(-0.3, 0.3, (2, count))
    return q, rng.normal(0.0, 1.0, (2, count)), rng.normal(0.0, 5.0, (2, count))


def _five_bar_efforts(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    mj = MjcfModel(ROOT / "examples" / "robots" / "five_bar.xml", FIVE, "tip")
    mo = mj.motion(q, qd, qdd)
    assert mo.ok.all()
    return mo.tau


def _urdf(name: str, frames: list[str], kind: str) -> MjcfModel:
    return robot_model(
        "urdf",
        {
            "file": str(FIX / "urdf" / f"five_bar_{name}.urdf"),
            "actuated": FIVE,
            "platform": "tip",
            "closures": [{"frames": frames, "type": kind}],
        },
    )


def _rel(ref: np.ndarray, got: np.ndarray) -> float:
    return float(np.max(np.abs(ref - got)) / np.max(np.abs(ref)))


def test_weld_closure_is_the_five_bar_with_another_tree():
    """five_bar_welded.urdf: the effector hangs on the right leg by the tip pin and a weld
    makes it part of the left distal link: five_bar.xml's efforts to 1e-9 of the peak. A
    ball there would leave the effector free to turn about the pin (one internal motion)."""
    q, qd, qdd = _states()
    ref = _five_bar_efforts(q, qd, qdd)
    weld = _urdf("welded", ["tip", "effector"], "weld")
    assert weld.n_internal == 0 and weld.audit.rank_generic == 3
    mo = weld.motion(q - REF, qd, qdd)
    assert mo.ok.all()
    assert _rel(ref, mo.tau) < 1e-9  # measured 4.5e-13
    ball = _urdf("welded", ["tip", "effector"], "ball")
    assert ball.audit.internal_joints == ("pin",)


def test_revolute_closure_stops_the_spin_of_a_gimbal_elbow():
    """five_bar_gimbal.urdf: the right elbow is a gimbal (p2, p2_tilt, p2_spin). The
    revolute closure at the tip (origins and z axes coincide) leaves 2 degrees of freedom
    and no internal motion, with five_bar.xml's efforts; a ball closure leaves p2_spin
    free (the distal capsule is axisymmetric: accepted, unloaded)."""
    q, qd, qdd = _states()
    ref = _five_bar_efforts(q, qd, qdd)
    rev = _urdf("gimbal", ["tip", "tip_r"], "revolute")
    assert rev.n_internal == 0
    assert rev.model.nv - rev.audit.rank_generic == 2
    mo = rev.motion(q - REF, qd, qdd)
    assert mo.ok.all()
    assert _rel(ref, mo.tau) < 1e-9  # measured 5.7e-12 (the 1e-12 kg elbow links)
    ball = _urdf("gimbal", ["tip", "tip_r"], "ball")
    assert ball.audit.internal_joints == ("p2_spin",)


def test_default_platform_is_the_deepest_closure_body(capsys):
    """No body named 'platform' and none given: the deepest body a closure joins, the one
    carrying the most mass (five_bar.xml: distal_l, with the effector); parapath info on
    a bare file says so and how to choose another."""
    r = MjcfModel(ROOT / "examples" / "robots" / "five_bar.xml", FIVE)
    assert r._platform == ("body", r.model.body("distal_l").id)
    assert r.platform_default is not None and "deepest" in r.platform_default
    assert "platform" not in r.to_config()
    assert main(["info", str(FIX / "audit" / "geared.xml")]) == 0
    out = capsys.readouterr().out
    assert "platform: body 'distal_l', chosen as the body deepest" in out
    assert '[robot] platform = "<site or body name>"' in out


def test_animation_axes_contain_a_model_far_from_the_origin(tmp_path):
    """The five-bar moved 1.2 m, -0.8 m, 0.3 m from the world origin (a CAD placement):
    every drawn point is inside the axes, the origin is not, and the tick labels are
    absolute millimetres (no offset text)."""
    text = (ROOT / "examples" / "robots" / "five_bar.xml").read_text()
    head, rest = text.split("<worldbody>")
    body, tail = rest.split("</worldbody>")
    path = tmp_path / "far.xml"
    path.write_text(f'{head}<worldbody><frame pos="1.2 -0.8 0.3">{body}</frame></worldbody>{tail}')
    r = MjcfModel(path, FIVE, "tip")
    t = np.linspace(0.0, 1.0, 6)
    q = REF + 0.2 * np.sin(np.pi * t)
    frames = animation_figure(r, [Motion(label="move", t=t, q=q)], fps=5)
    frames.fig.canvas.draw()
    ax = frames.fig.axes[0]
    pts = np.concatenate([np.asarray(p) for p in r.skeleton(q).points.values()]) * 1e3
    for k, axis in enumerate((ax.xaxis, ax.yaxis, ax.zaxis)):
        lo, hi = sorted(axis.get_view_interval())
        assert lo <= pts[:, k].min() and pts[:, k].max() <= hi
        assert not lo <= 0.0 <= hi  # the origin is 300 mm or more outside every range
        assert axis.get_major_formatter().get_offset() == ""
        shown = [float(x.get_text().replace("\u2212", "-")) for x in axis.get_ticklabels()]
        assert any(lo <= v <= hi for v in shown)


def test_gripper_four_bars_are_drawn_closed():
    """The Menagerie gripper closes its four-bars with body connects: both anchors are
    drawn, coincide at every state (the closure holds) and keep their link lengths."""
    r = MjcfModel(
        FIX / "robotiq_2f85" / "2f85.xml",
        lock=["right_follower_joint", "left_follower_joint"],
    )
    lo, hi = r.check_region
    sk = r.skeleton(np.linspace(lo, hi, 5).T)
    a, b = np.asarray(sk.points["closure0_a"]), np.asarray(sk.points["closure0_b"])
    np.testing.assert_allclose(a, b, atol=1e-9)  # the closure's tolerance, 1e-10 L
    for err in sk.length_errors().values():
        assert float(np.max(err)) < 1e-9


LOCK = [f"{leg}-{j}" for leg in ("fl", "fr", "rl", "rr") for j in ("shin", "heel-spring")]


def test_cassie_like_legs_load_audit_and_verify():
    """Four Cassie-like legs (tests/fixtures/cassie_like/): refused with the springs as
    joints (they load the free shin/heel motions); locked, 36 joints, 44 dofs, 20 actuators
    from the file, the four achilles-rod spins as unloaded internal motions, and the four
    physics checks pass."""
    file = FIX / "cassie_like" / "cassie_like.xml"
    with pytest.raises(ParapathInputError, match=r"springs of .*'fl-heel-spring'.* do work"):
        MjcfModel(file)
    r = MjcfModel(file, lock=LOCK, platform="fl-foot")
    assert (r.model.njnt, r.model.nv, r.n, r.n_internal) == (36, 44, 20, 4)
    assert r.audit.internal_joints == tuple(f"{k}-achilles-rod" for k in ("fl", "fr", "rl", "rr"))
    for c in run_checks(r):
        assert c.passed, (c.name, c.value)


def test_cassie_like_config_is_the_check_move_with_the_springs_locked():
    """tests/fixtures/cassie_like/cassie.toml (benchmarks/bench_mjcf_solves.py's 30+-joint
    solve) loads into a problem on the locked model, its move is the model's check move
    (to the 0.01 deg the file gives) and the guess is feasible."""
    from parapath.config import load_config

    problem, _ = load_config(FIX / "cassie_like" / "cassie.toml")
    robot = problem.robot
    assert sorted(robot.to_config()["lock"]) == sorted(LOCK)
    start, end = robot.check_move
    task = problem.task
    np.testing.assert_allclose(np.degrees(task.start), np.degrees(start), atol=0.005)
    np.testing.assert_allclose(np.degrees(task.end), np.degrees(end), atol=0.005)
    assert problem.evaluate(problem.x_guess[None]).cv[0] == 0.0


def test_cassie_like_file_is_the_generated_one():
    """The fixture cannot drift from its generator (regenerate: python
    tests/fixtures/cassie_like/make.py)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("make", FIX / "cassie_like" / "make.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert (FIX / "cassie_like" / "cassie_like.xml").read_text() == mod.model()
