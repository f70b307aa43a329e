"""The Delta robot (parapath.robots.delta): data, kinematics, dynamics, MuJoCo, checks.

Figures measured on the shipped robot (IRB 360-1/1600 geometry, estimated masses) with
MuJoCo 3.x/4.x and numpy 2 are quoted beside each tolerance.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from parapath.core.errors import ParapathInputError
from parapath.robots.delta.dynamics import body_states, inverse_dynamics, mechanical_energy
from parapath.robots.delta.kinematics import (
    elbow_points,
    forward_kinematics,
    inverse_kinematics,
    jacobians,
    joint_motion,
    motion_kinematics,
    singularity_measure,
)
from parapath.robots.delta.model import (
    DeltaGeometry,
    default_delta,
    delta_from_config,
    delta_to_config,
    load_delta,
)
from parapath.robots.delta.mujoco_model import (
    DeltaMujocoModel,
    build_delta_mjcf,
    cycle_states,
    random_states,
    verify_delta_against_mujoco,
)
from parapath.robots.delta.paths import (
    ADEPT_ACROSS,
    ADEPT_HEIGHT,
    adept_cycle,
    segment_durations,
    via_point_motion,
)
from parapath.robots.delta.robot import DeltaModel
from parapath.verification import physics as checks

ROBOT = default_delta()
GEO = ROBOT.geometry
# 8th-order central first-derivative stencil (Fornberg), offsets -4..4.
D1 = np.array([1 / 280, -4 / 105, 1 / 5, -4 / 5, 0.0, 4 / 5, -1 / 5, 4 / 105, -1 / 280])


def workspace_points(seed: int, n: int) -> np.ndarray:
    """Random platform positions in a box of the workspace (all reachable, checked)."""
    rng = np.random.default_rng(seed)
    p = np.column_stack(
        [rng.uniform(-0.4, 0.4, n), rng.uniform(-0.4, 0.4, n), rng.uniform(-1.3, -0.9, n)]
    )
    assert inverse_kinematics(GEO, p).valid.all()
    return p


def scaled_body(robot, name, factor):
    ms = robot.masses
    body = getattr(ms, name)
    new = (
        body.scaled(factor)
        if name == "forearm"
        else dataclasses.replace(body, mass=factor * body.mass)
    )
    return robot.with_masses(dataclasses.replace(ms, **{name: new}))


# ------------------------------------------------------------------------------- data


def test_shipped_data_is_the_cited_geometry_in_si():
    # Williams' IRB 360-1/1600 figures: s_B = 567, s_P = 76, L = 524, l = 1244 mm.
    assert GEO.base_radius == pytest.approx(0.567 / (2 * np.sqrt(3)), rel=1e-6)
    assert GEO.platform_radius == pytest.approx(0.076 / np.sqrt(3), rel=1e-5)
    assert (GEO.upper_arm, GEO.forearm) == (0.524, 1.244)
    np.testing.assert_allclose(np.linalg.norm(GEO.radial, axis=1), 1.0, rtol=1e-15)
    np.testing.assert_allclose((GEO.radial * GEO.tangential).sum(axis=1), 0.0, atol=1e-16)
    assert ROBOT.masses.forearm.mass == 0.352
    assert ROBOT.gravity[2] == -9.80665


def test_overrides_and_round_trip(tmp_path):
    rb = delta_from_config({"geometry": {"forearm_mm": 1100.0}, "payload": {"mass_kg": 1.0}})
    assert rb.geometry.forearm == pytest.approx(1.1, rel=1e-15)
    assert rb.masses.moving_platform.mass == pytest.approx(ROBOT.masses.platform.mass + 1.0)
    assert rb.geometry.upper_arm == GEO.upper_arm  # untouched keys keep the shipped value
    again = delta_from_config(delta_to_config(rb))
    assert again.geometry.forearm == pytest.approx(rb.geometry.forearm, rel=1e-15)
    assert again.masses.forearm == rb.masses.forearm
    f = tmp_path / "my_delta.toml"
    f.write_text('[robot]\nkind = "delta"\n[robot.upper_arm]\nmass_kg = 2.0\n')
    assert load_delta(f).masses.upper_arm.mass == 2.0
    assert load_delta(None) == ROBOT


@pytest.mark.parametrize(
    ("config", "match"),
    [
        ({"geometry": {"forearm_mm": -1.0}}, "forearm"),
        ({"geometry": {"theta_min_deg": 50.0, "theta_max_deg": 10.0}}, "crank-angle range"),
        ({"geometry": {"colour": 1}}, "unknown Delta robot config key 'geometry.colour'"),
        ({"forearm": {"lumped_elbow_fraction": 1.5}}, r"in \[0, 1\]"),
        ({"forearm": {"com_from_elbow_mm": 2000.0}}, "must lie on the rods"),
        ({"forearm": {"inertia_axial_kg_m2": 1.0}}, "no rigid"),
        ({"upper_arm": {"mass_kg": "heavy"}}, "must be a number"),
        ({"platform": {"com_mm": [0, 0]}}, "3 numbers"),
    ],
)
def test_bad_config_values_are_named(config, match):
    with pytest.raises(ParapathInputError, match=match):
        delta_from_config(config)


def test_missing_robot_file():
    with pytest.raises(ParapathInputError, match="does not exist"):
        load_delta("/nonexistent/delta.toml")


# ------------------------------------------------------------------------ kinematics


@pytest.mark.parametrize("branch", ["elbow_out", "elbow_in"])
def test_ik_fk_round_trip(branch):
    """IK then FK returns the point (tolerance 1e-9 m, task spec; measured ~1e-15 m)."""
    p = workspace_points(1, 200)
    ik = inverse_kinematics(GEO, p, branch)
    assert ik.valid.all()
    fk = forward_kinematics(GEO, ik.theta)
    np.testing.assert_allclose(fk.position, p, atol=1e-9)
    # The closures hold exactly: |W_k - E_k| = l (1e-12 m, rounding).
    np.testing.assert_allclose(np.linalg.norm(fk.forearms, axis=-1), GEO.forearm, atol=1e-12)
    np.testing.assert_allclose(
        fk.wrists - p[:, None, :],
        np.broadcast_to(GEO.platform_radius * GEO.radial, fk.wrists.shape),
        atol=1e-12,
    )


def test_fk_ik_round_trip_from_angles():
    """FK then IK (elbow out) returns the angles (1e-9 rad; measured ~1e-15)."""
    rng = np.random.default_rng(2)
    th = np.radians(rng.uniform(-30.0, 60.0, (200, 3)))
    fk = forward_kinematics(GEO, th)
    assert fk.valid.all()
    np.testing.assert_allclose(inverse_kinematics(GEO, fk.position).theta, th, atol=1e-9)


def test_elbow_out_is_the_working_mode():
    """At the cycle centre the elbows stick out (radius > R) and the arm is near horizontal."""
    ik = inverse_kinematics(GEO, [0.0, 0.0, -1.0])
    radius = np.linalg.norm(elbow_points(GEO, ik.theta)[..., :2], axis=-1)
    assert np.all(radius > GEO.base_radius + 0.5 * GEO.upper_arm)
    # Symmetric pose: equal angles (1e-12 rad), measured -7.351 deg.
    np.testing.assert_allclose(ik.theta, ik.theta[0], atol=1e-12)
    assert np.degrees(ik.theta[0]) == pytest.approx(-7.351, abs=1e-3)


def test_unreachable_points_are_masked():
    p = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -0.5], [0.0, 0.0, -3.0], [2.0, 0.0, -1.0]])
    ik = inverse_kinematics(GEO, p)
    np.testing.assert_array_equal(ik.valid, [True, False, False, False])
    assert np.isnan(ik.theta[1:]).all() and np.isfinite(ik.theta[0]).all()
    # Reachable but outside the joint limits (theta_max = 80 deg): deep down the workspace.
    deep = inverse_kinematics(GEO, [0.0, 0.0, -1.76])
    assert deep.valid and not deep.within_limits
    jm = joint_motion(GEO, p, np.zeros_like(p))
    np.testing.assert_array_equal(jm.valid, ik.valid)


def test_fk_mask_where_the_spheres_do_not_meet():
    # A short forearm (0.3 m) cannot span far-apart elbows: no assembly, NaN outputs.
    geo = DeltaGeometry(forearm=0.3)
    fk = forward_kinematics(geo, np.radians([[-60.0, 60.0, 60.0], [100.0, 100.0, 100.0]]))
    np.testing.assert_array_equal(fk.valid, [False, True])
    assert np.isnan(fk.position[0]).all() and np.isfinite(fk.position[1]).all()
    tau = inverse_dynamics(ROBOT.__class__(geo, ROBOT.masses), fk.theta, np.zeros(3), np.zeros(3))
    assert np.isnan(tau.tau[0]).all() and not tau.valid[0]


def smooth_joint_motion(seed):
    rng = np.random.default_rng(seed)
    a0 = inverse_kinematics(GEO, workspace_points(seed, 1)[0]).theta
    amp = rng.uniform(0.05, 0.2, 3)
    w = rng.uniform(1.0, 6.0, 3)
    ph = rng.uniform(0.0, 2 * np.pi, 3)

    def motion(t):
        arg = w * np.asarray(t)[..., None] + ph
        return a0 + amp * np.sin(arg), amp * w * np.cos(arg), -amp * w * w * np.sin(arg)

    return motion


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_velocity_and_acceleration_against_finite_differences(seed):
    """p_dot and p_ddot against 8th-order central differences of FK and of p_dot along a
    smooth motion (h = 1e-3 s; relative tolerance 1e-8, measured ~1e-12)."""
    motion = smooth_joint_motion(seed)
    t = np.linspace(0.0, 1.0, 21)
    h = 1e-3
    mk = motion_kinematics(GEO, *motion(t))
    fd_v = sum(c * forward_kinematics(GEO, motion(t + j * h)[0]).position for j, c in
               zip(range(-4, 5), D1, strict=True)) / h  # fmt: skip
    fd_a = sum(c * motion_kinematics(GEO, *motion(t + j * h)).velocity for j, c in
               zip(range(-4, 5), D1, strict=True)) / h  # fmt: skip
    np.testing.assert_allclose(mk.velocity, fd_v, atol=1e-8 * np.abs(mk.velocity).max())
    np.testing.assert_allclose(mk.acceleration, fd_a, atol=1e-8 * np.abs(mk.acceleration).max())
    # Elbow and forearm rates are the derivatives of E_k and s_k (same stencil).
    fd_s = sum(c * forward_kinematics(GEO, motion(t + j * h)[0]).forearms for j, c in
               zip(range(-4, 5), D1, strict=True)) / h  # fmt: skip
    np.testing.assert_allclose(mk.forearm_rate, fd_s, atol=1e-8 * np.abs(fd_s).max())


def test_jacobians_against_finite_differences():
    """J = J_x^-1 J_theta equals dp/dtheta by central differences (h = 1e-6 rad, 1e-7 rel.;
    measured ~1e-10); J_x p_dot = J_theta theta_dot holds to rounding."""
    th = inverse_kinematics(GEO, workspace_points(4, 10)).theta
    jx, jt, jac = jacobians(GEO, th)
    h = 1e-6
    fd = np.stack(
        [
            (
                forward_kinematics(GEO, th + h * e).position
                - forward_kinematics(GEO, th - h * e).position
            )
            / (2 * h)
            for e in np.eye(3)
        ],
        axis=-1,
    )
    np.testing.assert_allclose(jac, fd, atol=1e-7 * np.abs(jac).max())
    np.testing.assert_allclose(jx @ jac, jt, atol=1e-12)
    assert np.all(jt[..., [0, 0, 1, 1, 2, 2], [1, 2, 0, 2, 0, 1]] == 0.0)  # diagonal


def test_joint_motion_inverts_motion_kinematics():
    """Cartesian -> joint velocities/accelerations reproduce the joint motion (1e-9 rel.;
    measured ~1e-14)."""
    motion = smooth_joint_motion(5)
    th, thd, thdd = motion(np.linspace(0.0, 1.0, 31))
    mk = motion_kinematics(GEO, th, thd, thdd)
    jm = joint_motion(GEO, mk.pose.position, mk.velocity, mk.acceleration)
    assert jm.valid.all()
    np.testing.assert_allclose(jm.theta, th, atol=1e-9)
    np.testing.assert_allclose(jm.theta_dot, thd, atol=1e-9 * np.abs(thd).max())
    np.testing.assert_allclose(jm.theta_ddot, thdd, atol=1e-9 * np.abs(thdd).max())


def test_singularity_measure_falls_to_zero_at_both_kinds_of_singularity():
    """mu = |det D| min_k |g_k| / (L l): 0.462 at z = -1.0 m and 0.549 at -1.2 m on the axis
    (measured); -> 0 towards the lowest reachable point, where all three arms align with
    their forearms (g_k -> 0; a uniform rank loss that an inverse condition number would not
    see), and -> 0 as the forearms become coplanar (platform raised towards the base)."""
    on_axis = np.array([[0.0, 0.0, z] for z in (-1.0, -1.2)])
    np.testing.assert_allclose(
        singularity_measure(GEO, inverse_kinematics(GEO, on_axis).theta), [0.4622, 0.5488],
        atol=1e-4,
    )  # fmt: skip
    lo, hi = -1.0, -3.0  # reachable, unreachable: bisect the boundary
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if inverse_kinematics(GEO, [0.0, 0.0, mid]).valid:
            lo = mid
        else:
            hi = mid
    zs = lo + np.array([0.1, 1e-2, 1e-4, 1e-6])
    meas = singularity_measure(GEO, inverse_kinematics(GEO, np.c_[0 * zs, 0 * zs, zs]).theta)
    assert np.all(np.diff(meas) < 0.0) and meas[-1] < 1e-3  # measured 2.8e-5 at 1 um
    # Type 2: the shallowest reachable point on the axis has (nearly) coplanar forearms.
    lo, hi = -1.0, 0.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if inverse_kinematics(GEO, [0.0, 0.0, mid]).valid:
            lo = mid
        else:
            hi = mid
    top = singularity_measure(GEO, inverse_kinematics(GEO, [0.0, 0.0, lo - 1e-3]).theta)
    assert top < 0.01  # measured 0.0047 at 1 mm below the top (z = -0.710 m)
    rng = np.random.default_rng(0)
    m = singularity_measure(GEO, np.radians(rng.uniform(-30.0, 60.0, (50, 3))))
    assert np.all((m > 0.0) & (m <= 1.0))


def test_batched_shapes_and_broadcasting():
    p = workspace_points(6, 24).reshape(2, 4, 3, 3)
    ik = inverse_kinematics(GEO, p)
    assert ik.theta.shape == (2, 4, 3, 3) and ik.valid.shape == (2, 4, 3)
    fk = forward_kinematics(GEO, ik.theta)
    assert fk.position.shape == (2, 4, 3, 3) and fk.elbows.shape == (2, 4, 3, 3, 3)
    jx, jt, jac = jacobians(GEO, ik.theta)
    assert jx.shape == jt.shape == jac.shape == (2, 4, 3, 3, 3)
    assert singularity_measure(GEO, ik.theta).shape == (2, 4, 3)
    # One rate vector broadcast against a batch of angles.
    tau = inverse_dynamics(ROBOT, ik.theta, [0.1, -0.2, 0.3], np.zeros(3))
    assert tau.tau.shape == (2, 4, 3, 3) and tau.valid.all()
    flat = inverse_dynamics(ROBOT, ik.theta.reshape(-1, 3), [0.1, -0.2, 0.3], np.zeros(3))
    np.testing.assert_array_equal(flat.tau, tau.tau.reshape(-1, 3))
    assert mechanical_energy(ROBOT, ik.theta, np.zeros(3)).total.shape == (2, 4, 3)
    with pytest.raises(ParapathInputError, match=r"\(\.\.\., 3\)"):
        inverse_kinematics(GEO, [0.0, 1.0])
    with pytest.raises(ParapathInputError, match="elbow_out"):
        inverse_kinematics(GEO, [0.0, 0.0, -1.0], "up")


# -------------------------------------------------------------------------- dynamics


@pytest.mark.parametrize("model", ["rigid", "lumped"])
def test_physics_checks_pass(model):
    """Power balance (1e-6 of the peak power; measured ~4e-12), net work = Delta V (1e-6;
    measured ~3e-15) and statics = grad V (1e-7; measured ~4e-10), for both forearm models."""
    for res in checks.run_checks(DeltaModel(ROBOT, forearm_model=model), mujoco=False):
        assert res.passed, res.row()
        assert res.value < 1e-2 * res.tolerance


def test_power_balance_fails_when_the_energy_disagrees():
    """The check can fail: torques of a robot with heavier forearms against its own energy
    pass, but the power of the lumped model against the rigid energy does not."""
    heavy = scaled_body(ROBOT, "forearm", 2.0)
    assert checks.power_balance_check(DeltaModel(heavy)).passed
    motion = smooth_joint_motion(0)
    t = np.linspace(0.0, 1.0, 101)
    th, thd, thdd = motion(t)
    p_lumped = (inverse_dynamics(ROBOT, th, thd, thdd, forearm_model="lumped").tau * thd).sum(-1)
    h = 1e-3
    de = sum(c * mechanical_energy(ROBOT, *motion(t + j * h)[:2]).total for j, c in
             zip(range(-4, 5), D1, strict=True)) / h  # fmt: skip
    # measured 9.8e-3 on this slow motion, 1e4 times the check's tolerance
    assert np.max(np.abs(p_lumped - de)) / np.max(np.abs(p_lumped)) > 1e-3


@pytest.mark.parametrize("model", ["rigid", "lumped"])
@pytest.mark.parametrize("branch", ["below", "above"])
def test_kernel_equals_the_vector_form_reference(model, branch):
    """The component-wise hot path equals the readable (..., 3, 3) formulation (1e-12 of
    the peak; measured ~1e-14), across chunk boundaries (20000 states > one 8192 chunk)."""
    from parapath.robots.delta.dynamics import _reference_core

    rng = np.random.default_rng(8)
    th = inverse_kinematics(GEO, workspace_points(8, 20_000)).theta
    thd, thdd = rng.normal(0.0, 2.0, th.shape), rng.normal(0.0, 40.0, th.shape)
    got = inverse_dynamics(ROBOT, th, thd, thdd, forearm_model=model, branch=branch)
    ref = _reference_core(ROBOT, th, thd, thdd, model, branch)
    peak = np.abs(ref["tau"]).max()
    np.testing.assert_array_equal(got.valid, ref["valid"])
    for a, b in (("tau", "tau"), ("tau_arms", "tau_arm"), ("tau_forearms", "tau_fore")):
        np.testing.assert_allclose(getattr(got, a), ref[b], atol=1e-12 * peak)
    np.testing.assert_allclose(got.position, ref["p"], atol=1e-12)


def test_gravity_is_configurable():
    th = inverse_kinematics(GEO, workspace_points(7, 5)).theta
    z = np.zeros_like(th)
    no_g = dataclasses.replace(ROBOT, gravity=np.zeros(3))
    np.testing.assert_array_equal(inverse_dynamics(no_g, th, z, z).tau, 0.0)
    double = dataclasses.replace(ROBOT, gravity=2.0 * ROBOT.gravity)
    np.testing.assert_allclose(
        inverse_dynamics(double, th, z, z).tau, 2.0 * inverse_dynamics(ROBOT, th, z, z).tau
    )


def test_torque_split_and_invalid_model():
    th, thd, thdd = cycle_states(ROBOT, 11)
    r = inverse_dynamics(ROBOT, th, thd, thdd)
    np.testing.assert_allclose(r.tau, r.tau_arms + r.tau_forearms + r.tau_platform, atol=1e-12)
    with pytest.raises(ParapathInputError, match="forearm_model"):
        inverse_dynamics(ROBOT, th, thd, thdd, forearm_model="soft")


def test_rod_bodies_move_with_the_closed_form_kinematics():
    st = body_states(ROBOT, *cycle_states(ROBOT, 5)[:2])
    fa = ROBOT.masses.forearm
    kin = motion_kinematics(GEO, *cycle_states(ROBOT, 5)[:2])
    lam = fa.com_from_elbow / GEO.forearm
    np.testing.assert_allclose(st.position["forearm"], kin.pose.elbows + lam * kin.pose.forearms)
    # The rods' angular velocity is normal to the rods (no spin about their axes).
    dots = (st.angular_velocity["forearm"] * kin.pose.forearms).sum(-1)
    np.testing.assert_allclose(dots, 0.0, atol=1e-12)


def test_lumped_versus_rigid_forearms():
    """The two models differ on the 0.5 s Adept cycle: the lumped one puts the rod's mass at
    its ends, i.e. a moment of inertia m lambda (1 - lambda) l^2 = 0.136 kg m^2 about the
    rod's centre instead of the estimated 0.066. Measured: peak |tau| 71.2 vs 64.8 N m,
    max |difference| 10.0 % of the rigid peak, RMS difference 9.6 % of the RMS torque.
    With the default split the gravity torques are identical (1e-12), and with a dumbbell
    rod (I = m lambda (1 - lambda) l^2) the two models agree at every state (1e-12 rel.)."""
    th, thd, thdd = cycle_states(ROBOT, 201)
    rigid = inverse_dynamics(ROBOT, th, thd, thdd).tau
    lumped = inverse_dynamics(ROBOT, th, thd, thdd, forearm_model="lumped").tau
    peak = np.abs(rigid).max()
    diff = np.abs(lumped - rigid).max() / peak
    assert 0.08 < diff < 0.12  # measured 0.100
    z = np.zeros_like(th)
    np.testing.assert_allclose(
        inverse_dynamics(ROBOT, th, z, z, forearm_model="lumped").tau,
        inverse_dynamics(ROBOT, th, z, z).tau,
        atol=1e-12 * peak,
    )
    fa = ROBOT.masses.forearm
    lam = fa.com_from_elbow / GEO.forearm
    dumbbell = dataclasses.replace(fa, inertia_transverse=fa.mass * lam * (1 - lam) * 1.244**2)
    rb = ROBOT.with_masses(dataclasses.replace(ROBOT.masses, forearm=dumbbell))
    np.testing.assert_allclose(
        inverse_dynamics(rb, th, thd, thdd, forearm_model="lumped").tau,
        inverse_dynamics(rb, th, thd, thdd).tau,
        atol=1e-12 * peak,
    )


# ---------------------------------------------------------------------------- MuJoCo


@pytest.fixture(scope="module")
def report():
    return verify_delta_against_mujoco(ROBOT, n_cycle=41, n_random=24, seed=0)


def test_mjcf_model_structure():
    mj = DeltaMujocoModel(ROBOT)
    m = mj.model
    # 3 hinges + 6 ball joints (3 dofs) + free platform (6 dofs); 6 connect closures.
    assert (m.nq, m.nv, m.nu, m.neq) == (34, 27, 3, 6)
    ms = ROBOT.masses
    total = ms.moving_platform.mass + 3 * (ms.upper_arm.mass + ms.forearm.mass)
    assert m.body_mass.sum() == pytest.approx(total, rel=1e-14)
    assert not m.jnt_limited.any() and not m.dof_damping.any()
    assert "<connect" in build_delta_mjcf(ROBOT)


def test_state_mapping_reproduces_the_kinematics():
    """MuJoCo's forward kinematics of the mapped state: rod tips on the wrist sites and the
    platform at p (1e-12 m; measured ~1e-16)."""
    mj = DeltaMujocoModel(ROBOT)
    th, thd, _ = random_states(ROBOT, 3, 5)
    for i in range(th.shape[0]):
        mj.set_state(th[i], thd[i])
        kin = motion_kinematics(GEO, th[i], thd[i])
        np.testing.assert_allclose(mj.data.body("platform").xpos, kin.pose.position, atol=1e-12)
        for k in range(3):
            for side in "ab":
                np.testing.assert_allclose(
                    mj.data.site(f"rod{k}{side}_tip").xpos,
                    mj.data.site(f"wrist{k}{side}").xpos,
                    atol=1e-12,
                )


def test_mujoco_agrees_with_the_closed_form(report):
    """Rigid-forearm torques equal MuJoCo's to 1e-6 of the peak (task spec; measured ~3e-15)
    on the Adept cycle (peak 64.3 N m at 41 samples), random states and static states; the
    mapped states satisfy MuJoCo's closures (1e-9 m, m/s, m/s^2; measured <1e-13)."""
    for err in (report.cycle_error, report.random_error, report.static_error):
        assert err < 1e-6
    assert report.cycle_peak_torque == pytest.approx(64.34, abs=0.05)  # 41 samples
    assert report.n_random == 24
    assert report.max_constraint_violation < 1e-9
    assert report.max_velocity_violation < 1e-9
    assert report.max_acceleration_violation < 1e-9
    assert report.max_lsq_residual < 1e-9
    res = checks.mujoco_check(DeltaModel(ROBOT))
    assert res.passed and res.value == pytest.approx(report.worst_error)


@pytest.mark.parametrize(
    ("name", "factor"), [("platform", 1.2), ("forearm", 1.1), ("upper_arm", 1.1)]
)
def test_mujoco_check_fails_on_a_changed_mass(name, factor):
    """A 10-20 % mass change in the MuJoCo model only is a large disagreement (> 1e-3 of
    the peak; measured 0.11 for the platform, 0.04 for the forearms, 0.02 for the arms)."""
    other = scaled_body(ROBOT, name, factor)
    rep = verify_delta_against_mujoco(ROBOT, mujoco_robot=other, n_cycle=11, n_random=6)
    assert rep.worst_error > 1e-3


def test_rod_spacing_does_not_enter_the_closed_forms():
    """The MuJoCo model places the two rods of a pair 131 mm apart; at 60 mm the torques
    still agree (1e-6): the pair acts as one equivalent rod, as the closed forms assume."""
    rb = dataclasses.replace(ROBOT, geometry=dataclasses.replace(GEO, rod_spacing=0.06))
    assert verify_delta_against_mujoco(rb, n_cycle=11, n_random=6).worst_error < 1e-6


# ----------------------------------------------------------------------------- paths


def test_adept_cycle_is_reachable_within_the_limits():
    via = adept_cycle()
    assert via.shape == (7, 3)
    np.testing.assert_allclose(via[3] - via[0], [ADEPT_ACROSS, 0.0, 0.0])
    np.testing.assert_allclose(via[1] - via[0], [0.0, 0.0, ADEPT_HEIGHT])
    np.testing.assert_array_equal(via[-1], via[0])
    ik = inverse_kinematics(GEO, via)
    assert ik.within_limits.all()
    # Crank angles at pick (first) and place (fourth point), deg (measured).
    np.testing.assert_allclose(np.degrees(ik.theta[0]), [14.44, 0.10, 0.10], atol=0.01)
    np.testing.assert_allclose(np.degrees(ik.theta[3]), [-4.78, 9.76, 9.76], atol=0.01)
    assert adept_cycle(closed=False).shape == (4, 3)
    with pytest.raises(ParapathInputError, match="across"):
        adept_cycle(across=0.0)


def test_via_point_motion_rests_at_the_via_points():
    via = adept_cycle()
    dur = segment_durations(via, 0.5)
    assert dur.sum() == pytest.approx(0.5)
    edges = np.concatenate([[0.0], np.cumsum(dur)])
    p, v, a = via_point_motion(via, dur, edges)
    np.testing.assert_allclose(p, via, atol=1e-15)
    np.testing.assert_allclose(v, 0.0, atol=1e-15)
    np.testing.assert_allclose(a, 0.0, atol=1e-12)
    t = np.linspace(0.0, 0.5, 2001)
    p, v, _ = via_point_motion(via, dur, t)
    np.testing.assert_allclose(np.gradient(p, t, axis=0)[1:-1], v[1:-1], atol=2e-3)
