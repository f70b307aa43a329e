"""The compiled path of MJCF/URDF robots (issue 26) against the MuJoCo reference.

``MjcfModel.motion`` runs the numba kernels of ``robots/mjcf/_compiled*.py`` (no MuJoCo call
per state); ``MjcfModel.reference_motion`` is the MuJoCo path (``mj_fwdPosition``,
``mj_jacDot``, ``mj_rne`` per state). On every shipped, example and test model that loads,
the two agree to 1e-9 of the peak effort (the issue's tolerance; measured 1e-14 and below),
on a trajectory (warm start, secant predictor), on random states (continuation between
them) and at rest; the physics checks pass on both paths; a model the compiled path
cannot take, or a run without numba, gets the reference and says so once.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import mujoco
import numpy as np
import pytest

from parapath.robots import robot_model
from parapath.robots.mjcf import CAPAMAN_ACTUATED, DELTA_ACTUATED, MjcfModel, shipped_file
from parapath.robots.mjcf import tree as tree_mod
from parapath.robots.mjcf.agreement import check_states
from parapath.robots.mjcf.tree import unsupported
from parapath.verification.physics import run_checks

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = ROOT / "examples" / "robots"
AUDIT = ROOT / "tests" / "fixtures" / "audit"
FIVE = ["q1", "q2"]
LEGS = [f"leg{i}" for i in range(1, 7)]
GRIPPER = ROOT / "tests" / "fixtures" / "robotiq_2f85" / "2f85.xml"


def _models():
    """(id, constructor) of every shipped, example and test model that loads."""
    yield "capaman.xml", lambda: MjcfModel(shipped_file("capaman.xml"), CAPAMAN_ACTUATED)
    yield "delta.xml", lambda: MjcfModel(shipped_file("delta.xml"), DELTA_ACTUATED)
    yield "five_bar.xml", lambda: MjcfModel(ROBOTS / "five_bar.xml", FIVE, "tip")
    yield "stewart.xml", lambda: MjcfModel(ROBOTS / "stewart.xml", LEGS, "platform")
    yield (
        "five_bar.urdf",
        lambda: robot_model(
            "urdf",
            {
                "file": str(ROBOTS / "five_bar.urdf"),
                "actuated": FIVE,
                "platform": "tip",
                "closures": [{"frames": ["tip", "tip_r"], "type": "revolute"}],
            },
        ),
    )
    yield "spinning_rod.xml", lambda: MjcfModel(AUDIT / "spinning_rod.xml", FIVE, "tip")
    yield (
        "geared.xml",
        lambda: robot_model("mjcf", {"file": str(AUDIT / "geared.xml"), "platform": "tip"}),
    )
    yield (
        "cassie_like.xml",
        lambda: MjcfModel(
            ROOT / "tests" / "fixtures" / "cassie_like" / "cassie_like.xml",
            lock=[
                f"{leg}-{j}" for leg in ("fl", "fr", "rl", "rr") for j in ("shin", "heel-spring")
            ],
            platform="fl-foot",
        ),
    )
    yield (
        "2f85.xml",
        lambda: MjcfModel(
            GRIPPER, None, "right_pad", lock=["right_follower_joint", "left_follower_joint"]
        ),
    )


MODELS = dict(_models())


def _states(robot, seed=0):
    """Joint-first (n, M) states of the MuJoCo agreement check (``agreement.check_states``):
    the check move as a cubic in 1 s (21 samples, in order), 12 random states of the check
    region (rates N(0, 1), accelerations N(0, 5) per SI unit) and the same poses at rest."""
    return [a.T.copy() for a in check_states(robot, seed)]


@pytest.fixture(scope="module", params=sorted(MODELS))
def robot(request):
    return MODELS[request.param]()


def test_compiled_agrees_with_the_reference(robot):
    """Efforts to 1e-9 of the peak, passive coordinates to 1e-9 of the length scale, the
    singularity measure to 1e-9, the same assembled states."""
    assert robot.tree_path.active, robot.tree_path.reason
    q, qd, qdd = _states(robot)
    fast = robot.motion(q, qd, qdd, singularity=True)
    ref = robot.reference_motion(q, qd, qdd, singularity=True)
    assert ref.ok.all()
    np.testing.assert_array_equal(fast.ok, ref.ok)
    peak = float(np.max(np.abs(ref.tau)))
    assert float(np.max(np.abs(fast.tau - ref.tau))) <= 1e-9 * peak
    np.testing.assert_allclose(fast.passive, ref.passive, rtol=0, atol=1e-9 * robot.length_scale)
    np.testing.assert_allclose(fast.singularity, ref.singularity, rtol=0, atol=1e-9)


def test_unassembled_states_are_flagged_as_in_the_reference(robot):
    """A state far outside the actuated ranges (and a NaN one) fails on both paths: NaN
    efforts, ok False; the states after it assemble again."""
    q, qd, qdd = (a[:, :12].copy() for a in _states(robot))
    q[:, 4] = np.nan
    q[:, 7] = q[:, 7] + 50.0
    fast = robot.motion(q, qd, qdd)
    ref = robot.reference_motion(q, qd, qdd)
    np.testing.assert_array_equal(fast.ok, ref.ok)
    assert not fast.ok[4] and np.isnan(fast.tau[:, 4]).all()
    good = ref.ok
    peak = float(np.max(np.abs(ref.tau[:, good])))
    assert float(np.max(np.abs(fast.tau[:, good] - ref.tau[:, good]))) <= 1e-9 * peak


@pytest.mark.parametrize("name", ["five_bar.xml", "capaman.xml"])
def test_physics_checks_pass_on_both_paths(name, monkeypatch):
    """Power balance, path independence, statics and MuJoCo's forward dynamics, on the
    compiled path and (PARAPATH_KERNEL=numpy) on the reference path."""
    robot = MODELS[name]()
    for kernel in ("auto", "numpy"):
        monkeypatch.setenv("PARAPATH_KERNEL", kernel)
        assert robot.tree_path.active is (kernel == "auto")
        results = run_checks(robot)
        assert all(r.passed for r in results), [r.row() for r in results]


def test_a_model_feature_outside_the_compiled_path_is_named():
    """A weld equality: unsupported names it (the reference path takes it)."""
    xml = """<mujoco><worldbody>
      <body name="a"><joint name="j" type="hinge"/><geom size="0.1" mass="1"/></body>
      <body name="b"><joint name="k" type="hinge"/><geom size="0.1" mass="1"/></body>
    </worldbody><equality><weld body1="a" body2="b"/></equality></mujoco>"""
    assert unsupported(mujoco.MjModel.from_xml_string(xml)) == "weld equalities"
    tendon = xml.replace('<equality><weld body1="a" body2="b"/></equality>', "")
    assert unsupported(mujoco.MjModel.from_xml_string(tendon)) is None


def test_without_numba_the_reference_runs_and_says_so_once(monkeypatch):
    monkeypatch.setattr(tree_mod, "numba_available", lambda: False)
    robot = MODELS["five_bar.xml"]()
    assert not robot.tree_path.active
    assert "numba is not installed" in robot.tree_path.reason
    q, qd, qdd = (a[:, :10] for a in _states(robot))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        first = robot.motion(q, qd, qdd)
        robot.motion(q, qd, qdd)
    said = [w for w in caught if "reference path runs" in str(w.message)]
    assert len(said) == 1 and "numba is not installed" in str(said[0].message)
    ref = robot.reference_motion(q, qd, qdd)
    np.testing.assert_array_equal(first.tau, ref.tau)


def test_stencil_partials_agree_with_the_stacked_differences(robot):
    """The compiled stencil (``MjcfModel.motion_partials``: the rate steps share the base
    closure, the position steps follow its tangent (closed from it with free internal
    motions), q_ddot from the projected mass matrix) against the reference layout of
    the optimiser's linearisation, ``linearisation._numpy_partials`` (1 + 6 n independent
    states per sample through ``motion``), on the check move (21 samples in order): the
    same efforts, and partials to 1e-7 of each one's peak. Both are the same central
    differences of closures converged to TOL; they differ by the rounding of the closure
    over the step (about 1e-16 x the Jacobian's condition / STEP_Q; measured <= 2.4e-8
    on stewart.xml at a perturbed guess, <= 2e-9 on the others)."""
    from types import SimpleNamespace

    from parapath.problem.linearisation import STEP_Q, STEP_RATES, _numpy_partials

    q, qd, qdd = (a[:, :21].copy() for a in _states(robot))
    span = np.array([j.upper - j.lower for j in robot.actuated])
    steps = np.stack([STEP_Q * span, STEP_RATES * span, STEP_RATES * span])
    fast = robot.motion_partials(q, qd, qdd, steps)
    assert fast is not None
    z = np.stack([q, qd, qdd])
    ref = _numpy_partials(SimpleNamespace(robot=robot, compiled_kernel=None), z, steps)
    np.testing.assert_array_equal(fast["ok"], ref["ok"])
    assert ref["ok"].all()
    np.testing.assert_array_equal(fast["tau"], ref["tau"])
    # The singularity measure is exact to about eps / (2 s) (_compiled_eig), so its
    # differences carry an absolute ~1e-16 / STEP_Q on top (measured 3.3e-9 on 2f85.xml).
    floor = {"dtau": 0.0, "dpassive": 0.0, "dsing": 1e-8}
    for key in ("dtau", "dpassive", "dsing"):
        assert fast[key].shape == ref[key].shape, key
        peak = float(np.max(np.abs(ref[key]), initial=0.0))  # dpassive: none on some
        err = float(np.max(np.abs(fast[key] - ref[key]), initial=0.0))
        assert err <= 1e-7 * peak + floor[key], key


def test_stencil_falls_back_to_the_stacked_differences(monkeypatch):
    """With ``PARAPATH_KERNEL=numpy`` (the MuJoCo reference path) the robot has no
    compiled stencil: ``motion_partials`` gives None and the linearisation differences
    ``motion`` (the stacked reference)."""
    robot = MODELS["five_bar.xml"]()
    monkeypatch.setenv("PARAPATH_KERNEL", "numpy")
    q, qd, qdd = (a[:, :5].copy() for a in _states(robot))
    assert robot.motion_partials(q, qd, qdd, np.full((3, 2), 1e-6)) is None
