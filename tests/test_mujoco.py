"""Cross-check of parapath's inverse dynamics against MuJoCo (robots.capaman.mujoco_model).

Figures measured with MuJoCo 4.0.1 on the default robot are quoted beside each tolerance.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from parapath.core.errors import ParapathInputError
from parapath.robots.capaman.dynamics import inverse_dynamics
from parapath.robots.capaman.kinematics import motion_kinematics
from parapath.robots.capaman.model import Geometry, MassModel, RigidBody, Robot, default_robot
from parapath.robots.capaman.mujoco_model import (
    PAPER_ALPHA_END,
    PAPER_ALPHA_START,
    PAPER_DURATION,
    MujocoModel,
    build_mjcf,
    mujoco_crank_torques,
    rest_to_rest_cubic,
    simulate_tracking,
    verify_against_mujoco,
)

# Agreement tolerance, relative to the peak |tau| (task specification); measured ~1.4e-14.
TORQUE_TOL = 1e-6
# Closure violation at states built from parapath's kinematics (task specification);
# measured ~2e-16 m (position), ~2e-16 m/s (velocity), ~4e-15 m/s^2 (acceleration).
CLOSURE_TOL = 1e-9


@pytest.fixture(scope="module")
def robot():
    return default_robot()


@pytest.fixture(scope="module")
def mj(robot):
    return MujocoModel(robot)


@pytest.fixture(scope="module")
def report(robot):
    return verify_against_mujoco(robot, n_path=21, n_random=24, seed=0)


@pytest.fixture(scope="module")
def path_states():
    t = np.linspace(0.0, PAPER_DURATION, 21)
    return rest_to_rest_cubic(PAPER_ALPHA_START, PAPER_ALPHA_END, PAPER_DURATION, t)


def heavier_platform(robot, factor=1.2):
    p = robot.masses.platform
    return robot.with_masses(
        dataclasses.replace(robot.masses, platform=dataclasses.replace(p, mass=factor * p.mass))
    )


# ------------------------------------------------------------------------------ model


def test_mjcf_loads_with_the_robots_properties(robot, mj):
    m = mj.model
    # 4 tree dofs per leg (crank, coupler, slide, follower) + 3 for the ball joint.
    assert (m.nq, m.nv, m.nu, m.neq) == (16, 15, 3, 5)
    ms = robot.masses
    total = ms.moving_platform.mass + 3 * (
        ms.crank.mass + ms.follower.mass + ms.coupler.mass + ms.bar.mass
    )
    # Exact up to summation rounding.
    assert m.body_mass.sum() == pytest.approx(total, rel=1e-14)
    np.testing.assert_array_equal(m.opt.gravity, robot.gravity)
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert not m.jnt_limited.any()
    assert not m.dof_damping.any() and not m.dof_armature.any()
    assert not m.jnt_stiffness.any()
    # The string itself loads too (what build_mjcf promises).
    assert mujoco.MjModel.from_xml_string(build_mjcf(robot)).nv == 15


def test_build_mjcf_rejects_bad_timestep(robot):
    with pytest.raises(ParapathInputError, match="timestep"):
        build_mjcf(robot, timestep=-1.0)


def test_state_mapping_reproduces_parapath_kinematics(robot, mj):
    """MuJoCo's own forward kinematics of the mapped tree state: ball centres, platform pose
    and twist equal parapath's (rounding level; 1e-12 tolerance, measured ~1e-16)."""
    rng = np.random.default_rng(3)
    m, d = mj.model, mj.data
    for _ in range(5):
        alpha = np.radians(rng.uniform(55.0, 125.0, 3))
        alpha_dot = rng.normal(0.0, 1.0, 3)
        mj.set_state(alpha, alpha_dot)
        kin = motion_kinematics(robot.geometry, alpha, alpha_dot)
        for k in range(3):
            top = d.site(f"bar{k}_top").xpos
            np.testing.assert_allclose(top, kin.pose.joints[k], atol=1e-12)
        body = d.body("platform")
        np.testing.assert_allclose(body.xpos, kin.pose.position, atol=1e-12)
        np.testing.assert_allclose(body.xmat.reshape(3, 3), kin.pose.rotation, atol=1e-12)
        vel = np.empty(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, body.id, vel, 0)
        np.testing.assert_allclose(vel[:3], kin.angular_velocity, atol=1e-12)
        np.testing.assert_allclose(vel[3:], kin.velocity, atol=1e-12)


def test_equality_jacobian_matches_site_jacobians(mj):
    """efc_J rows (dense layout) equal jac(site1) - jac(site2) of each connect."""
    m, d = mj.model, mj.data
    mj.set_state(np.radians([70.0, 100.0, 85.0]), np.array([0.3, -0.5, 0.2]))
    jac = mj.equality_jacobian()
    assert jac.shape == (15, m.nv)
    rows = []
    for e in range(m.neq):
        j1, j2 = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, j1, None, int(m.eq_obj1id[e]))
        mujoco.mj_jacSite(m, d, j2, None, int(m.eq_obj2id[e]))
        rows.append(j1 - j2)
    np.testing.assert_allclose(jac, np.vstack(rows), atol=1e-14)


def test_closures_satisfied_at_parapath_states(robot, path_states, report):
    ct = mujoco_crank_torques(robot, *path_states)
    assert ct.valid.all()
    assert ct.constraint_violation.max() < CLOSURE_TOL
    assert ct.velocity_violation.max() < CLOSURE_TOL
    assert ct.acceleration_violation.max() < CLOSURE_TOL
    # Same on the random and gravity-only sets (all states of verify_against_mujoco).
    assert report.max_constraint_violation < CLOSURE_TOL
    assert report.max_velocity_violation < CLOSURE_TOL
    assert report.max_acceleration_violation < CLOSURE_TOL
    # [B^T, J_eq^T] spans R^15, so the fit is exact to rounding (measured ~1e-14).
    assert report.max_lsq_residual < 1e-10


def test_acceleration_check_detects_an_impossible_qacc(mj):
    """The acceleration check is not vacuous: 1 m/s^2 on a free slide breaks a closure."""
    qacc = mj.set_state(np.radians([70.0, 100.0, 85.0]), np.ones(3), np.ones(3))
    assert mj.acceleration_violation(qacc) < CLOSURE_TOL
    bad = qacc.copy()
    bad[mj.model.joint("bar1").dofadr[0]] += 1.0
    assert mj.acceleration_violation(bad) > 0.5


# --------------------------------------------------------------------------- torques


def test_torques_agree_on_the_paper_move(robot, path_states, report):
    assert report.path_error < TORQUE_TOL
    ct = mujoco_crank_torques(robot, *path_states)
    ref = inverse_dynamics(robot, *path_states).tau
    assert ct.tau.shape == (21, 3)
    peak = np.abs(ref).max()
    assert peak == pytest.approx(report.path_peak_torque)
    assert np.abs(ct.tau - ref).max() < TORQUE_TOL * peak


def test_torques_agree_on_random_states(report):
    assert report.n_random >= 20
    assert report.random_error < TORQUE_TOL


def test_gravity_only_torques_agree(robot, report):
    assert report.gravity_error < TORQUE_TOL
    alpha = np.radians([[60.0, 50.0, 80.0], [90.0, 90.0, 90.0], [120.0, 70.0, 100.0]])
    zero = np.zeros_like(alpha)
    ref = inverse_dynamics(robot, alpha, zero, zero).tau
    got = mujoco_crank_torques(robot, alpha, zero, zero).tau
    assert np.abs(got - ref).max() < TORQUE_TOL * np.abs(ref).max()


def test_torques_agree_for_general_mass_properties():
    """Offset centres of mass, products of inertia, a payload, tilted gravity, r_f != r_p and
    an azimuth offset: every term of both models is exercised (measured ~2e-14)."""
    inertia = np.array([[2.0, 0.3, -0.2], [0.3, 3.0, 0.1], [-0.2, 0.1, 4.0]]) * 1e-4

    def body(mass, com, name):
        return RigidBody(mass, np.array(com), inertia * mass / 0.1, name=name)

    masses = MassModel(
        platform=body(0.5, [0.004, -0.003, 0.01], "platform"),
        crank=body(0.05, [0.035, 0.006, -0.004], "crank"),
        follower=body(0.04, [0.03, -0.005, 0.003], "follower"),
        coupler=body(0.2, [0.01, 0.02, -0.005], "coupler"),
        bar=body(0.1, [0.003, -0.002, 0.03], "bar"),
        payload=body(0.3, [0.01, -0.02, 0.03], "payload"),
    )
    geometry = Geometry(azimuth_offset=0.3, base_radius=0.12, platform_radius=0.1)
    robot = Robot(geometry, masses, np.array([0.5, -1.0, -9.0]))
    rep = verify_against_mujoco(robot, n_random=20, seed=5)
    assert rep.n_random >= 20
    assert max(rep.path_error, rep.random_error, rep.gravity_error) < TORQUE_TOL
    assert rep.max_constraint_violation < CLOSURE_TOL


def test_massless_and_point_mass_bodies_are_accepted(robot):
    """MuJoCo rejects zero mass / singular inertia; build_mjcf floors them (1e-9 kg,
    1e-12 kg m^2), far below the tolerance (measured agreement ~6e-11 relative)."""
    zero = RigidBody(0.0, np.zeros(3), np.zeros((3, 3)), name="follower")
    point = RigidBody(0.1, np.array([0.0, 0.0, 0.03]), np.zeros((3, 3)), name="bar")
    light = robot.with_masses(dataclasses.replace(robot.masses, follower=zero, bar=point))
    rep = verify_against_mujoco(light, n_path=5, n_random=20)
    assert max(rep.path_error, rep.random_error, rep.gravity_error) < TORQUE_TOL


def test_the_check_can_fail(robot):
    """MuJoCo given a 20 % heavier platform: disagreement > 100x the tolerance (measured
    ~6.1e-2 relative on all three sets)."""
    bad = verify_against_mujoco(robot, mujoco_robot=heavier_platform(robot), n_random=20)
    assert bad.path_error > 100 * TORQUE_TOL
    assert bad.random_error > 100 * TORQUE_TOL
    assert bad.gravity_error > 100 * TORQUE_TOL


def test_unassembled_state_gives_nan():
    """A tiny platform (r_p = 20 mm) cannot span ball centres 40 mm apart in height."""
    robot = default_robot()
    small = dataclasses.replace(robot, geometry=Geometry(platform_radius=0.02))
    ct = mujoco_crank_torques(small, np.radians([30.0, 90.0, 150.0]), np.zeros(3), np.zeros(3))
    assert not ct.valid[0]
    assert np.isnan(ct.tau).all()


def test_verify_rejects_bad_counts(robot):
    with pytest.raises(ParapathInputError, match="n_path"):
        verify_against_mujoco(robot, n_path=1)


# ------------------------------------------------------------------ forward simulation


@pytest.fixture(scope="module")
def tracking(robot):
    return (
        simulate_tracking(robot, feedforward=True, kp=50.0, kd=2.0, timestep=1e-4),
        simulate_tracking(robot, feedforward=False, kp=50.0, kd=2.0, timestep=1e-4),
    )


def test_feedforward_tracking_needs_little_pd(tracking):
    with_ff, without_ff = tracking
    # Measured: PD share 1.4e-5 (bound 1e-3, margin ~70x); max error 3.5e-6 rad (bound 1e-4).
    assert with_ff.pd_share < 1e-3
    assert with_ff.max_error < 1e-4
    # Closures stay closed in the soft-constraint simulation (measured 1.6e-8 m).
    assert with_ff.max_constraint_violation < 1e-6
    # PD alone: measured max error 4.5e-3 rad (~1300x larger), PD share ~1.0.
    assert without_ff.max_error > 1e-3
    assert without_ff.max_error > 100 * with_ff.max_error
    assert without_ff.pd_share > 0.5


def test_open_loop_is_an_inverted_pendulum(robot):
    """Why open-loop simulation is no test: linearised about the start pose at rest, all
    three modes are unstable with time constants of 0.08-0.12 s (measured 0.087, 0.110 and
    0.113 s), so rounding errors grow by e^(2 s / 0.087 s) ~ 1e10 over the move."""
    a0 = PAPER_ALPHA_START
    z = np.zeros(3)
    eye = np.eye(3)
    g0 = inverse_dynamics(robot, a0, z, z).tau
    mass = np.stack([inverse_dynamics(robot, a0, z, eye[j]).tau - g0 for j in range(3)], -1)
    eps = 1e-6
    stiff = np.stack(
        [
            (
                inverse_dynamics(robot, a0 + eps * eye[j], z, z).tau
                - inverse_dynamics(robot, a0 - eps * eye[j], z, z).tau
            )
            / (2 * eps)
            for j in range(3)
        ],
        -1,
    )
    lam2 = np.linalg.eigvals(-np.linalg.solve(mass, stiff))  # lambda^2 of M x'' + G x = 0
    assert np.all(np.abs(lam2.imag) < 1e-9 * np.abs(lam2.real))
    time_constants = 1.0 / np.sqrt(lam2.real)
    assert np.all((time_constants > 0.05) & (time_constants < 0.2))
