"""The model audit of MJCF/URDF robots (issue 23): refusals, file actuators, locks, URDF.

Each fixture in tests/fixtures/audit/ is a small model of one refusal class (its comment
says why); the expected messages are the one-line errors of the CLI (exit 2).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from parapath.core.errors import ParapathInputError
from parapath.robots import robot_model
from parapath.robots.mjcf import MjcfModel
from parapath.verification.physics import run_checks

ROOT = Path(__file__).resolve().parents[1]
FIX = ROOT / "tests" / "fixtures"
AUDIT = FIX / "audit"
FIVE = ["q1", "q2"]


@pytest.mark.parametrize(
    ("name", "actuated", "platform", "message"),
    [
        ("floating_base", FIVE, "tip", r"free joint 'frame' between the world and the mech"),
        ("pendulum_tip", FIVE, "tip", r"gravity does work on the free internal motion.*'swing'"),
        ("spring_tip", FIVE, "tip", r"springs of 'wheel' do work on the free internal motion"),
        ("singular_home", FIVE, "tip", r"the home pose is singular \(the closure's passive"),
        (
            "flat_parallelogram",
            ["qa", "qb"],
            "c_end",
            r"the 2 actuated joints \['qa', 'qb'\] are not independent at assembled poses near "
            r"home: the mechanism has 1 degree",
        ),
        ("coupled_tendon", None, "tip", r"actuator 'right_motor' \(tendon 'belt'\) moves the co"),
    ],
)
def test_refusals_name_the_cause(name, actuated, platform, message):
    with pytest.raises(ParapathInputError, match=message):
        MjcfModel(AUDIT / f"{name}.xml", actuated, platform)


def test_an_internal_motion_without_load_is_accepted_and_explained():
    """A rod spinning about its own axis: gravity, springs, damping do no work on it."""
    r = MjcfModel(AUDIT / "spinning_rod.xml", FIVE, "tip")
    assert r.audit.internal_joints == ("spin",)
    assert not r.audit.loaded
    assert r.n_internal == 1


def test_file_actuators_joint_and_tendon_with_gears():
    """geared.xml: a 10:1 motor on q1, a 2:1 motor on a fixed tendon over q2 (coef 1):
    coordinate efforts = ratio x actuator efforts, limits = ratio x forcerange; the joint
    efforts equal those of the same file with the joints named (same mechanism)."""
    r = robot_model("mjcf", {"file": str(AUDIT / "geared.xml"), "platform": "tip"})
    assert [j.name for j in r.actuated] == FIVE
    np.testing.assert_array_equal(r.transmission_ratios, [10.0, 2.0])
    lo, hi = r.effort_limits
    np.testing.assert_array_equal(lo, [-5.0, -3.0])
    np.testing.assert_array_equal(hi, [5.0, 3.0])
    named = MjcfModel(AUDIT / "geared.xml", FIVE, "tip")
    assert named.effort_limits is None  # named joints: no forcerange applies
    q = np.radians([[130.0, 125.0], [60.0, 70.0]])
    qd = np.array([[0.3, -0.2], [0.1, 0.4]])
    tau = r.motion(q, qd, 2 * qd).tau
    np.testing.assert_array_equal(tau, named.motion(q, qd, 2 * qd).tau)
    np.testing.assert_allclose(r.actuator_efforts(tau), tau / [[10.0], [2.0]], rtol=1e-15)
    assert r.to_config()["actuated"] == "from-file"


def _gripper(**kw):
    return MjcfModel(FIX / "robotiq_2f85" / "2f85.xml", None, "right_pad", **kw)


def test_menagerie_gripper_is_refused_as_published_and_solved_locked():
    """Robotiq 2F-85 (MuJoCo Menagerie): each finger is a 2-DOF linkage with one actuator
    for both, so springs and gravity load two free internal motions; the audit names the
    joints to lock. Locked, its tendon actuator (coef 0.5 on both drivers, joint equality
    right = left) has ratio 1 and forcerange +-5 N m; the physics checks pass with the
    springs in V and the dampers' power in the balance."""
    with pytest.raises(
        ParapathInputError,
        match=r'lock = \["right_follower_joint", "left_follower_joint"\]',
    ):
        _gripper()
    r = _gripper(lock=["right_follower_joint", "left_follower_joint"])
    assert [j.name for j in r.actuated] == ["right_driver_joint"]
    np.testing.assert_allclose(r.transmission_ratios, [1.0], rtol=1e-12)
    assert r.effort_limits == (pytest.approx([-5.0]), pytest.approx([5.0]))
    assert r.has_damping
    checks = {c.name: c for c in run_checks(r)}
    for c in checks.values():
        assert c.passed, (c.name, c.value)
    cfg = r.to_config()
    assert cfg["lock"] == ["right_follower_joint", "left_follower_joint"]
    again = robot_model("mjcf", dict(cfg))
    assert again == r


def test_urdf_with_closures_matches_the_mjcf_five_bar():
    """examples/robots/five_bar.urdf + the tip closure against five_bar.xml: the same
    mechanism (URDF angles = MJCF angles - ref), efforts within 1e-9 of the peak."""
    mj = MjcfModel(ROOT / "examples" / "robots" / "five_bar.xml", FIVE, "tip")
    ur = robot_model(
        "urdf",
        {
            "file": str(ROOT / "examples" / "robots" / "five_bar.urdf"),
            "actuated": FIVE,
            "platform": "tip",
            "closures": [{"frames": ["tip", "tip_r"], "type": "revolute"}],
        },
    )
    ref = np.radians([120.0, 60.0])[:, None]
    rng = np.random.default_rng(0)
    q = ref + rng.uniform(-0.3, 0.3, (2, 40))
    qd = rng.normal(0.0, 1.0, (2, 40))
    qdd = rng.normal(0.0, 5.0, (2, 40))
    a = mj.motion(q, qd, qdd)
    b = ur.motion(q - ref, qd, qdd)
    assert a.ok.all() and b.ok.all()
    err = float(np.max(np.abs(a.tau - b.tau)) / np.max(np.abs(a.tau)))
    assert err < 1e-9, err  # measured 5.0e-16 (MuJoCo 4.2.0)
    pa, _ = mj.platform_pose(q.T)
    pb, _ = ur.platform_pose((q - ref).T)
    np.testing.assert_allclose(pa, pb, atol=1e-12)
    assert ur.kind == "urdf"
    assert robot_model("urdf", ur.to_config()) == ur


def test_a_bad_closure_or_lock_names_the_choices():
    urdf = str(ROOT / "examples" / "robots" / "five_bar.urdf")
    with pytest.raises(ParapathInputError, match=r"closure frame 'tipx' is not a link"):
        robot_model(
            "urdf",
            {"file": urdf, "actuated": FIVE, "closures": [{"frames": ["tipx", "tip_r"]}]},
        )
    with pytest.raises(ParapathInputError, match=r"type = 'hinge' is not one of: ball"):
        robot_model(
            "urdf",
            {
                "file": urdf,
                "actuated": FIVE,
                "closures": [{"frames": ["tip", "tip_r"], "type": "hinge"}],
            },
        )
    with pytest.raises(ParapathInputError, match=r"lock names 'nope', which is not a joint"):
        _gripper(lock=["nope"])


def test_skeleton_of_a_cad_model_has_no_ground_links():
    """The gripper's mount and base are welded to the world and its silicone pads are
    massless frames: none is drawn as a link; every drawn link keeps its length."""
    r = _gripper(lock=["right_follower_joint", "left_follower_joint"])
    lo, hi = r.check_region
    sk = r.skeleton(np.linspace(lo, hi, 5).T)
    names = {p for k in sk.links for p in (k.a, k.b)}
    assert not names & {"base_mount", "base", "right_silicone_pad", "left_silicone_pad"}
    for err in sk.length_errors().values():
        assert float(np.max(err)) < 1e-9
    assert {"right_driver", "left_driver"} <= set(sk.base) | names
