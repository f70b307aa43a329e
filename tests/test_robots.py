"""The robot protocol, tested with the same functions on every robot (issues 11, 14).

Robots: the shipped kinds and the generic MJCF robot built from the shipped CaPaMan and
Delta files (``mjcf-capaman``, ``mjcf-delta``; issue 14). Tolerances: round trips 1e-9
(closed forms, round-off; the MJCF robots' Newton closures converge to 1e-10 of the length
scale and take one more step); the physics checks use their own stated tolerances
(parapath.verification.physics: power balance 1e-6, net work 1e-6, statics 1e-7, MuJoCo 1e-6 of
the peak effort).
"""

from __future__ import annotations

import numpy as np
import pytest

import parapath as pp
from parapath.config import problem_from_config
from parapath.core.errors import ParapathInputError
from parapath.problem import TrajectoryProblem
from parapath.reporting.outputs import trajectory_columns, trajectory_table
from parapath.robots import MODEL_KINDS, ROBOT_KINDS, RobotModel, load_robot_model, robot_model
from parapath.robots.mjcf import mjcf_capaman, mjcf_delta
from parapath.verification.physics import run_checks

ROBOTS: dict[str, RobotModel] = {kind: robot_model(kind) for kind in ROBOT_KINDS}
ROBOTS["mjcf-capaman"] = mjcf_capaman()
ROBOTS["mjcf-delta"] = mjcf_delta()


@pytest.fixture(params=list(ROBOTS))
def robot(request) -> RobotModel:
    return ROBOTS[request.param]


@pytest.fixture(params=ROBOT_KINDS)
def shipped_robot(request) -> RobotModel:
    """The robots with a hand-written model (the full optimisation test runs on these)."""
    return ROBOTS[request.param]


def region_states(robot: RobotModel, n: int, seed: int) -> np.ndarray:
    lo, hi = robot.check_region
    return np.random.default_rng(seed).uniform(lo, hi, (n, lo.size))


def test_protocol_members(robot):
    assert isinstance(robot, RobotModel)
    assert robot.kind in MODEL_KINDS and robot.name
    n = len(robot.actuated)
    assert n == 3
    for j in (*robot.actuated, *robot.passive):
        assert np.isfinite(j.lower) and np.isfinite(j.upper) and j.lower < j.upper
        assert j.unit in ("rad", "m")
    names = [j.name for j in (*robot.actuated, *robot.passive)]
    assert len(set(names)) == len(names)
    lo, hi = robot.check_region
    assert lo.shape == hi.shape == (n,) and np.all(lo < hi)


def test_motion_shapes_and_mask(robot):
    q = region_states(robot, 50, 1).T  # (3, M)
    rng = np.random.default_rng(2)
    qd, qdd = rng.normal(0, 1, q.shape), rng.normal(0, 10, q.shape)
    mo = robot.motion(q, qd, qdd, singularity=True)
    assert mo.tau.shape == q.shape and mo.ok.shape == (50,)
    assert mo.passive.shape == (len(robot.passive), 50)
    assert mo.ok.all() and np.isfinite(mo.tau).all()
    assert mo.singularity is not None and np.all((mo.singularity > 0) & (mo.singularity <= 1))
    # States without a solution (here NaN input) are reported by the mask, not raised.
    bad = np.full((3, 2), np.nan)
    with np.errstate(all="ignore"):
        mb = robot.motion(bad, 0 * bad, 0 * bad)
    assert not mb.ok.any()


def test_no_assembly_is_masked():
    """Known unassembled states (robot-specific: CaPaMan assembles almost anywhere): the
    Delta with one arm turned 180 deg (no three-sphere intersection, measured), and CaPaMan
    with a 20 mm platform, whose ball joints cannot reach the radial guides."""
    delta = ROBOTS["delta"]
    q = np.array([[0.0], [0.0], [3.14]])
    assert not delta.motion(q, 0 * q, 0 * q).ok.any()
    small = robot_model("capaman", {"geometry": {"platform_radius_mm": 20.0}})
    q = np.radians([[60.0], [50.0], [80.0]])
    with np.errstate(all="ignore"):
        assert not small.motion(q, 0 * q, 0 * q).ok.any()


def test_motion_is_batched_consistently(robot):
    """One call on M states equals M calls on one state (exact: element-wise kernels)."""
    q = region_states(robot, 7, 3).T
    qd = np.random.default_rng(4).normal(0, 1, q.shape)
    batch = robot.motion(q, qd, 0 * q).tau
    single = np.column_stack(
        [robot.motion(q[:, i : i + 1], qd[:, i : i + 1], 0 * q[:, :1]).tau for i in range(7)]
    )
    # Closed forms: element-wise, exact to 1e-14. MJCF: each call's Newton closures start
    # from other warm starts and stop at other rounding-level points (1e-12, measured 1e-14).
    tol = 1e-12 if robot.kind == "mjcf" else 1e-14
    np.testing.assert_allclose(batch, single, rtol=0, atol=tol * np.abs(batch).max())


def test_pose_and_inverse_kinematics_round_trip(robot):
    for q0 in region_states(robot, 10, 5):
        position, angles = robot.platform_pose(q0)
        assert position.shape == angles.shape == (3,)
        q1 = robot.inverse_kinematics(position, q0)
        np.testing.assert_allclose(q1, q0, rtol=0, atol=1e-9)


def test_unreachable_position_is_a_clear_error(robot):
    with pytest.raises(ParapathInputError, match=r"mm|reach|position"):
        robot.inverse_kinematics(np.array([5.0, 5.0, 5.0]))


def test_physics_checks_pass(robot):
    """Power balance, net work = potential change, statics and MuJoCo, by the protocol."""
    results = run_checks(robot, seed=0, mujoco=True)
    assert [c.name for c in results] == [
        "power balance",
        "path independence",
        "statics",
        "MuJoCo agreement",
    ]
    for c in results:
        assert c.passed, (robot.kind, c.row())


def test_config_round_trip(robot):
    back = robot_model(robot.kind, robot.to_config())
    assert back == robot


def test_trajectory_problem_on_every_robot(shipped_robot):
    """The same problem layer: guess f = 1, an optimum that passes the dense check (the
    MJCF robots' smaller version is in tests/test_mjcf.py: their closures are slower)."""
    robot = shipped_robot
    cfg = {"robot": {"kind": robot.kind}}
    problem = problem_from_config(cfg)[0]
    assert problem.robot == robot
    assert problem.evaluate(problem.x_guess).f[0] == pytest.approx(1.0, abs=1e-12)
    r = pp.minimize(problem, "slsqp", seed=0, budget=1500)
    assert r.feasible and r.dense_check.passed
    assert r.f < 1.0
    table = trajectory_table(problem, r.x)
    cols = trajectory_columns(robot)
    assert table.shape[1] == len(cols) and np.isfinite(table).all()
    assert cols[1:4] == tuple(j.name for j in robot.actuated)


def test_holding_torque_is_the_static_effort(robot):
    start, end = robot.check_move
    problem = TrajectoryProblem(
        robot=robot,
        task=pp.Task(start, end),
        time_guess=1.0,
        limits=pp.Limits(time_min=0.5, time_max=2.0, min_singularity=0.01),
    )
    hold = problem.holding_torque()
    zero = np.zeros((3, 1))
    # MJCF: the closure's rounding (a zero torque comes out as 3e-14 N m): 1e-12 of the peak.
    atol = 1e-12 * np.abs(hold).max() if robot.kind == "mjcf" else 0.0
    for q, h in zip((start, end), hold, strict=True):
        tau = robot.motion(q[:, None], zero, zero).tau[:, 0]
        np.testing.assert_allclose(tau, h, rtol=1e-14, atol=atol)


def test_registry_errors():
    with pytest.raises(ParapathInputError, match=r"kind = 'scara' is not known; use one of"):
        robot_model("scara")
    with pytest.raises(ParapathInputError, match="neither a known kind"):
        load_robot_model("no-such-robot")
    assert load_robot_model("delta").kind == "delta"
    assert load_robot_model(None).kind == "capaman"


def test_task_keys_must_fit_the_robot():
    with pytest.raises(ParapathInputError, match=r"does not fit the Delta robot.*theta_start_deg"):
        problem_from_config(
            {
                "robot": {"kind": "delta"},
                "task": {"alpha_start_deg": [1, 2, 3], "alpha_end_deg": [4, 5, 6]},
            }
        )


@pytest.mark.parametrize("kind", ROBOT_KINDS)
def test_three_dof_robots_refuse_an_orientation(kind):
    # CaPaMan's and the Delta's platform orientation follows from its position: a task that
    # names one is refused with the value, not silently ignored (robots.base).
    robot = ROBOTS[kind]
    start = robot.check_move[0]
    position = robot.platform_pose(start)[0]
    np.testing.assert_allclose(robot.inverse_kinematics(position, start), start, atol=1e-9)
    refused = r"follows from its position.*\[0\.1, 0\.0, 0\.0\]"
    with pytest.raises(ParapathInputError, match=refused):
        robot.inverse_kinematics(position, start, orientation=np.array([0.1, 0.0, 0.0]))
