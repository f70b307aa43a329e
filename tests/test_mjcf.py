"""The generic MJCF robot (issue 14) against the closed forms of CaPaMan and the Delta.

The shipped files ``robots/mjcf/data/capaman.xml`` and ``delta.xml`` are the robots' own
MuJoCo cross-check models (with ranges, a home keyframe and check data). Tolerances: the
issue's 1e-6 of the peak torque for the agreement with the closed forms (measured
1e-13..1e-12, MuJoCo 4.1.0); 1e-9 for poses, strokes and energies (measured ~1e-15).
The protocol tests and the physics checks (power balance, net work, statics, MuJoCo) run
on both MJCF robots in tests/test_robots.py.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import parapath as pp
from _xml_compare import xml_differences
from parapath.config import problem_from_config
from parapath.core.errors import ParapathInputError
from parapath.problem import TrajectoryProblem
from parapath.robots import load_robot_model, robot_model
from parapath.robots.capaman.model import PAPER_ALPHA_END, PAPER_ALPHA_START, PAPER_DURATION
from parapath.robots.delta.mujoco_model import cycle_states, random_states
from parapath.robots.mjcf import MjcfModel, mjcf_capaman, mjcf_delta, shipped_file
from parapath.robots.mjcf.shipped import CAPAMAN_ACTUATED, capaman_xml, delta_xml
from parapath.trajectory import polynomial_trajectory

TORQUE_TOL = 1e-6  # of the peak |tau| (issue 14)
TIGHT = 1e-9


@pytest.fixture(scope="module")
def capaman():
    return robot_model("capaman"), mjcf_capaman()


@pytest.fixture(scope="module")
def delta():
    return robot_model("delta"), mjcf_delta()


def paper_move(n: int = 41):
    traj = polynomial_trajectory(PAPER_ALPHA_START, PAPER_ALPHA_END, PAPER_DURATION)
    t = np.linspace(0.0, PAPER_DURATION, n)
    return tuple(traj.evaluate(t, k).T for k in range(3))  # joint-first (3, n)


def capaman_random(n: int, seed: int):
    """The distribution of robots.capaman.mujoco_model.verify_against_mujoco."""
    rng = np.random.default_rng(seed)
    q = np.radians(rng.uniform(55.0, 125.0, (3, n)))
    return q, rng.normal(0.0, 1.0, (3, n)), rng.normal(0.0, 5.0, (3, n))


def rel_error(ref: np.ndarray, got: np.ndarray) -> float:
    return float(np.max(np.abs(ref - got)) / np.max(np.abs(ref)))


def test_shipped_files_are_the_generated_ones():
    """The data files cannot drift from the generators (regenerate: python -m
    parapath.robots.mjcf.shipped). Parsed numbers within tests/_xml_compare's stated
    tolerance, not the text: the last digits of generated floats depend on the CPU."""
    assert xml_differences(capaman_xml(), shipped_file("capaman.xml").read_text()) == []
    assert xml_differences(delta_xml(), shipped_file("delta.xml").read_text()) == []


def test_capaman_agrees_with_the_closed_form(capaman):
    closed, generic = capaman
    sets = {"paper move": paper_move(), "random": capaman_random(24, 0)}
    q = sets["random"][0]
    sets["static"] = (q, 0 * q, 0 * q)
    for name, (q, qd, qdd) in sets.items():
        a, b = closed.motion(q, qd, qdd), generic.motion(q, qd, qdd)
        assert a.ok.all() and b.ok.all(), name
        assert rel_error(a.tau, b.tau) < TORQUE_TOL, name
        # The passive slides of the file are CaPaMan's strokes s1..3 (m).
        np.testing.assert_allclose(b.passive, a.passive, rtol=0, atol=TIGHT)
    pa, aa = closed.platform_pose(q.T)
    pb, ab = generic.platform_pose(q.T)
    np.testing.assert_allclose(pb, pa, rtol=0, atol=TIGHT)
    np.testing.assert_allclose(ab, aa, rtol=0, atol=TIGHT)
    qd = sets["random"][1]
    ea, eb = closed.mechanical_energy(q.T, qd.T), generic.mechanical_energy(q.T, qd.T)
    np.testing.assert_allclose(eb, ea, rtol=TIGHT, atol=TIGHT)


def test_delta_agrees_with_the_closed_form_on_the_cycle(delta):
    """Rigid forearms; the rods' spin about their axes is an internal motion of the MJCF
    chain (ball joints at both ends), moved with minimum kinetic energy as the closed form
    assumes (no spin)."""
    closed, generic = delta
    assert generic.n_internal == 6
    cyc = tuple(x.T for x in cycle_states(closed.data, 41))
    rand = tuple(x.T for x in random_states(closed.data, 0, 24))
    for name, (q, qd, qdd) in {"cycle": cyc, "random": rand}.items():
        a, b = closed.motion(q, qd, qdd), generic.motion(q, qd, qdd)
        assert a.ok.all() and b.ok.all(), name
        assert rel_error(a.tau, b.tau) < TORQUE_TOL, name
    q, qd = rand[0], rand[1]
    np.testing.assert_allclose(
        generic.mechanical_energy(q.T, qd.T), closed.mechanical_energy(q.T, qd.T), rtol=TIGHT
    )


def test_another_spanning_tree_gives_the_same_torques(capaman, tmp_path):
    """CaPaMan with the platform hung on leg 2's bar instead of leg 1's (other tree
    coordinates, other closure constraints): same actuator torques (1e-9 of the peak,
    measured ~1e-13) -- the projection is tree-independent."""
    _, generic = capaman
    path = tmp_path / "capaman_tree1.xml"
    path.write_text(capaman_xml(tree_leg=1))
    other = MjcfModel.from_file(path, CAPAMAN_ACTUATED)
    assert path.read_text() != shipped_file("capaman.xml").read_text()
    q, qd, qdd = paper_move(21)
    assert rel_error(generic.motion(q, qd, qdd).tau, other.motion(q, qd, qdd).tau) < TIGHT


def test_jdot_by_differences_matches_mj_jacdot(tmp_path):
    """The finite-difference Jdot qd (used for non-connect equalities) against the exact
    mj_jacDot one: central differences with a 1e-5 step, error O(h^2) (measured 1e-10 of
    the peak torque; tolerance 1e-7)."""
    exact = mjcf_capaman()
    fd = mjcf_capaman()
    fd._layout.jdot_exact = False
    q, qd, qdd = capaman_random(12, 3)
    assert rel_error(exact.motion(q, qd, qdd).tau, fd.motion(q, qd, qdd).tau) < 1e-7


def test_failed_closure_is_masked_and_the_batch_goes_on(delta):
    """The Delta with one arm turned 180 deg does not assemble (tests/test_robots.py); the
    states after it are solved from the last assembled one."""
    closed, generic = delta
    q, qd, qdd = (x.T for x in cycle_states(closed.data, 5))
    q = np.insert(q, 2, [0.0, 0.0, 3.14], axis=1)
    qd, qdd = np.insert(qd, 2, 0.0, axis=1), np.insert(qdd, 2, 0.0, axis=1)
    mo = generic.motion(q, qd, qdd)
    assert mo.ok.tolist() == [True, True, False, True, True, True]
    assert np.isnan(mo.tau[:, 2]).all()
    good = mo.ok
    ref = closed.motion(q[:, good], qd[:, good], qdd[:, good]).tau
    assert rel_error(ref, mo.tau[:, good]) < TORQUE_TOL


def test_threads_give_the_same_efforts():
    """Chunks on two threads (one MjData each, every chunk from the home pose) and one
    thread agree to 1e-12 of the peak."""
    one = MjcfModel(shipped_file("capaman.xml"), CAPAMAN_ACTUATED, threads=1)
    two = MjcfModel(shipped_file("capaman.xml"), CAPAMAN_ACTUATED, threads=2)
    q, qd, qdd = paper_move(160)
    assert rel_error(one.motion(q, qd, qdd).tau, two.motion(q, qd, qdd).tau) < 1e-12


def test_inverse_kinematics_with_orientation(capaman):
    closed, generic = capaman
    q0 = np.radians([70.0, 95.0, 110.0])
    p, ang = closed.platform_pose(q0)
    np.testing.assert_allclose(generic.inverse_kinematics(p, None, ang), q0, atol=TIGHT)
    # CaPaMan's orientation follows from its position: another one is unreachable.
    with pytest.raises(ParapathInputError, match=r"platform position .* mm, angles .* deg"):
        generic.inverse_kinematics(p, None, ang + 0.2)
    with pytest.raises(ParapathInputError, match="orientation follows from its position"):
        closed.inverse_kinematics(p, None, ang)


def test_skeleton_is_assembled(capaman):
    _, generic = capaman
    q = paper_move(9)[0]
    sk = generic.skeleton(q)
    assert sk.n_states == 9
    assert any(k.length is None for k in sk.links)  # the three slides
    assert sk.variable_lengths
    for name, err in sk.length_errors().items():
        assert np.all(err < TIGHT), name
    # the platform polygon: the ball joint of the tree and the two closing ones
    assert sk.platform == ("platform", "platform_ball1", "platform_ball2")
    # connect sites coincide pairwise (the closed loops are drawn closed)
    np.testing.assert_allclose(sk.points["follower0_tip"], sk.points["coupler0_end"], atol=TIGHT)
    np.testing.assert_allclose(
        sk.points[sk.centre], generic.platform_pose(q.T)[0], rtol=0, atol=TIGHT
    )


def test_problem_evaluation_matches_the_closed_form(capaman):
    """The paper problem on the generic robot: the guess's cost, energy and time equal the
    closed form's to 1e-9 (the singularity bound is off: the measures differ)."""
    closed, generic = capaman
    lim = pp.Limits(time_min=1.0, time_max=3.0, min_singularity=0.0)
    probs = [
        TrajectoryProblem(
            robot=r,
            task=pp.Task(PAPER_ALPHA_START, PAPER_ALPHA_END),
            time_guess=PAPER_DURATION,
            limits=lim,
        )
        for r in (closed, generic)
    ]
    ea, eb = (p.evaluate(p.x_guess[None, :]) for p in probs)
    np.testing.assert_allclose(eb.energy, ea.energy, rtol=TIGHT)
    np.testing.assert_allclose(eb.f, ea.f, rtol=TIGHT)
    np.testing.assert_allclose(eb.violation, ea.violation, atol=TIGHT)


def test_config_and_robot_file(tmp_path: Path):
    """[robot] kind = "mjcf", file relative to the config (and to a robot TOML file)."""
    xml = tmp_path / "my.xml"
    xml.write_text(shipped_file("capaman.xml").read_text())
    generic = mjcf_capaman()
    p0 = generic.platform_pose(PAPER_ALPHA_START)[0] * 1e3
    p1 = generic.platform_pose(PAPER_ALPHA_END)[0] * 1e3
    cfg = {
        "robot": {"kind": "mjcf", "file": "my.xml", "actuated": list(CAPAMAN_ACTUATED)},
        "task": {"position_start_mm": p0.tolist(), "position_end_mm": p1.tolist()},
    }
    problem, _ = problem_from_config(cfg, base_dir=tmp_path)
    assert problem.robot.kind == "mjcf" and problem.robot.file == xml.resolve()
    # The same solutions as the closed form's inverse kinematics (the end has two within
    # the limits: both pick the one nearest the start).
    closed = robot_model("capaman")
    q0 = closed.inverse_kinematics(p0 * 1e-3)
    np.testing.assert_allclose(problem.task.start, q0, atol=TIGHT)
    np.testing.assert_allclose(
        problem.task.end, closed.inverse_kinematics(p1 * 1e-3, q0), atol=TIGHT
    )
    toml = tmp_path / "robot.toml"
    toml.write_text('kind = "mjcf"\nfile = "my.xml"\nactuated = ["crank0", "crank1", "crank2"]\n')
    assert load_robot_model(toml).file == xml.resolve()
    assert robot_model("mjcf", generic.to_config()) == generic


def _edit(tmp_path: Path, old: str, new: str) -> Path:
    text = shipped_file("capaman.xml").read_text()
    assert old in text
    path = tmp_path / "edited.xml"
    path.write_text(text.replace(old, new, 1))
    return path


def test_clear_errors(tmp_path: Path):
    act = list(CAPAMAN_ACTUATED)
    no_range = _edit(
        tmp_path,
        'name="crank0" type="hinge" axis="0 0 1" range="0.7853981633974483 2.356194490192345"',
        'name="crank0" type="hinge" axis="0 0 1"',
    )
    with pytest.raises(ParapathInputError, match=r"'crank0' has no range; add range="):
        MjcfModel.from_file(no_range, act)
    ok = shipped_file("capaman.xml")
    with pytest.raises(ParapathInputError, match=r"'platform' is not a hinge or slide.*crank0"):
        MjcfModel.from_file(ok, ["crank0", "crank1", "platform"])
    with pytest.raises(ParapathInputError, match=r"'nope' is not a hinge or slide"):
        MjcfModel.from_file(ok, ["crank0", "crank1", "nope"])
    with pytest.raises(ParapathInputError, match="names a joint twice"):
        MjcfModel.from_file(ok, ["crank0", "crank0", "crank1"])
    with pytest.raises(ParapathInputError, match="neither a site nor a body"):
        MjcfModel.from_file(ok, act, platform="lid")
    with pytest.raises(ParapathInputError, match="does not exist"):
        MjcfModel.from_file(tmp_path / "missing.xml", act)
    with pytest.raises(ParapathInputError, match="is not valid XML"):  # parapath's check
        MjcfModel.from_file(_edit(tmp_path, "</mujoco>", ""), act)
    with pytest.raises(ParapathInputError, match="MuJoCo cannot load it"):  # valid XML
        MjcfModel.from_file(_edit(tmp_path, "</mujoco>", "<no_such_element/></mujoco>"), act)
    # No 'actuated': the file's <actuator> elements (motors on the cranks, gear 1).
    from_file = robot_model("mjcf", {"file": str(ok)})
    assert [j.name for j in from_file.actuated] == act
    assert from_file.to_config()["actuated"] == "from-file"
    with pytest.raises(ParapathInputError, match=r"unknown mjcf robot config key 'mass'"):
        robot_model("mjcf", {"file": str(ok), "actuated": act, "mass": 1})
    # Four actuated joints on a 3-DOF mechanism: the closure constrains them.
    with pytest.raises(ParapathInputError, match="are not independent"):
        MjcfModel.from_file(ok, [*act, "bar0"])


def test_singularity_measure_vanishes_where_a_parallelogram_flattens(capaman):
    """Crank 1 turned to alpha -> 0 (outside its range, but assembled): its parallelogram
    flattens, the coupler and follower hinges align and the passive block loses rank. The
    measure falls like alpha (measured 0.116 at 1.5 rad, 0.0098 at 0.1 rad, 0.0029 at
    0.03 rad): required below 5 % of the value at 1.5 rad and decreasing."""
    _, generic = capaman
    alpha = np.array([1.5, 0.5, 0.1, 0.03])
    q = np.vstack([alpha, np.full(4, 1.5), np.full(4, 1.5)])
    mo = generic.motion(q, 0 * q, 0 * q, singularity=True)
    assert mo.ok.all() and mo.singularity is not None
    assert np.all(np.diff(mo.singularity) < 0)
    assert mo.singularity[-1] < 0.05 * mo.singularity[0]
