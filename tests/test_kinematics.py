"""Tests for robots.capaman.kinematics (closed-form position, velocity, acceleration).

Expected values come from independent computations written out here: a generic root solve of
the closure equations, central finite differences of the position kinematics, the analytic
equal-crank-angle pose of paper-notes section 2, and hand-built limit cases.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.optimize import fsolve

from parapath.core.errors import ParapathInputError
from parapath.robots.capaman.inverse_kinematics import (
    inverse_kinematics_plane,
    inverse_kinematics_position,
)
from parapath.robots.capaman.kinematics import (
    check_alpha,
    check_configuration,
    euler_zyx_from_matrix,
    forward_kinematics,
    matrix_from_euler_zyx,
    motion_kinematics,
)
from parapath.robots.capaman.model import Geometry, default_robot

GEO = default_robot().geometry
DEG = np.pi / 180.0
EZ = np.array([0.0, 0.0, 1.0])

# Central finite-difference stencils of 8th order (Fornberg's tables), offsets -4..4.
D1 = np.array([1 / 280, -4 / 105, 1 / 5, -4 / 5, 0.0, 4 / 5, -1 / 5, 4 / 105, -1 / 280])
D2 = np.array([-1 / 560, 8 / 315, -1 / 5, 8 / 5, -205 / 72, 8 / 5, -1 / 5, 8 / 315, -1 / 560])
OFFSETS = np.arange(-4, 5)


def random_alpha(rng, n, lo=45.0, hi=135.0):
    """Seeded random crank angles in [lo, hi] deg, shape (n, 3), rad."""
    return rng.uniform(lo, hi, (n, 3)) * DEG


def joints_from_strokes(geo: Geometry, alpha: np.ndarray, stroke: np.ndarray) -> np.ndarray:
    """H_k = (r_f + s_k) r_k + b cos(a_k) t_k + (b sin(a_k) + h) z, written out (paper-notes 2)."""
    return (
        (geo.base_radius + stroke)[:, None] * geo.radial
        + (geo.crank * np.cos(alpha))[:, None] * geo.tangential
        + (geo.crank * np.sin(alpha) + geo.bar)[:, None] * EZ
    )


def closure_residual(stroke, alpha, geo=GEO):
    """|H_i - H_j|^2 - 3 r_p^2 for the pairs (0, 1), (1, 2), (2, 0)."""
    h = joints_from_strokes(geo, alpha, stroke)
    d = h[[0, 1, 2]] - h[[1, 2, 0]]
    return (d * d).sum(axis=1) - 3.0 * geo.platform_radius**2


def vee(skew: np.ndarray) -> np.ndarray:
    """Axial vector of the skew part of a 3x3 matrix (..., 3, 3) -> (..., 3)."""
    w = 0.5 * (skew - np.swapaxes(skew, -1, -2))
    return np.stack([w[..., 2, 1], w[..., 0, 2], w[..., 1, 0]], axis=-1)


# ----------------------------------------------------------------------------------------------
# Forward kinematics
# ----------------------------------------------------------------------------------------------
def test_closed_form_fk_matches_generic_root_solve():
    rng = np.random.default_rng(20240501)
    alpha = random_alpha(rng, 1000)
    pose = forward_kinematics(GEO, alpha)
    assert pose.valid.all()  # paper-notes 2: the whole [45, 135]^3 box assembles
    worst = 0.0
    for a, s_closed in zip(alpha, pose.stroke, strict=True):
        # Expected: scipy's hybrid Newton solve of the three closure equations from s = 0.
        s_root = fsolve(closure_residual, np.zeros(3), args=(a,), xtol=1e-14, full_output=True)[0]
        # fsolve may report "no further progress" once it sits at machine precision, so its
        # status flag is not used: the residual (1e-15 m^2 against 3 r_p^2 = 0.036 m^2) decides.
        assert np.abs(closure_residual(s_root, a)).max() <= 1e-15
        worst = max(worst, float(np.abs(s_root - s_closed).max()))
    assert worst <= 1e-9  # tolerance 1e-9 m (brief); observed ~1e-16 m
    # The closed form also reproduces its own joints: H_k from the strokes (1e-15 m, round-off).
    for a, s, h in zip(alpha[:50], pose.stroke[:50], pose.joints[:50], strict=True):
        np.testing.assert_allclose(joints_from_strokes(GEO, a, s), h, rtol=0, atol=1e-15)


def test_fk_pose_is_rigid_platform():
    rng = np.random.default_rng(11)
    pose = forward_kinematics(GEO, random_alpha(rng, 200))
    # Joints are R u_k + H exactly for a rigid platform (u_k = r_p r_k): 1e-14 m round-off.
    u = GEO.platform_points
    rebuilt = np.einsum("nij,kj->nki", pose.rotation, u) + pose.position[:, None, :]
    np.testing.assert_allclose(rebuilt, pose.joints, rtol=0, atol=1e-14)
    # Pairwise distances sqrt(3) r_p (the equilateral triangle of paper-notes 2), 1e-14 m.
    d = np.linalg.norm(pose.joints[:, [0, 1, 2]] - pose.joints[:, [1, 2, 0]], axis=-1)
    np.testing.assert_allclose(d, np.sqrt(3.0) * GEO.platform_radius, rtol=0, atol=1e-14)


def test_home_pose_all_cranks_at_90_deg():
    # Hand computation: a = 90 deg -> c_k = 0, z_k = b + h = 0.18 m, strokes r_p - r_f = 0.
    pose = forward_kinematics(GEO, np.full(3, 90.0 * DEG))
    np.testing.assert_allclose(pose.stroke, 0.0, atol=1e-15)
    np.testing.assert_allclose(pose.position, [0.0, 0.0, 0.18], atol=1e-15)
    np.testing.assert_allclose(pose.rotation, np.eye(3), atol=1e-15)


@pytest.mark.parametrize("a_deg", [45.0, 60.0, 77.7, 90.0, 101.0, 120.0, 135.0])
def test_equal_crank_angles_translate_vertically_and_turn_about_z(a_deg):
    a = a_deg * DEG
    pose = forward_kinematics(GEO, np.full(3, a))
    b, h, rp, rf = GEO.crank, GEO.bar, GEO.platform_radius, GEO.base_radius
    # Paper-notes 2: x = y = 0, z = b sin a + h, s_k = sqrt(r_p^2 - b^2 cos^2 a) - r_f (1e-12 m).
    np.testing.assert_allclose(pose.position[:2], 0.0, atol=1e-12)
    np.testing.assert_allclose(pose.position[2], b * np.sin(a) + h, atol=1e-12)
    expected_s = np.sqrt(rp**2 - (b * np.cos(a)) ** 2) - rf
    np.testing.assert_allclose(pose.stroke, expected_s, rtol=0, atol=1e-12)
    # Rotation about z only: third row and third column are e_z (1e-12).
    np.testing.assert_allclose(pose.rotation[2], EZ, atol=1e-12)
    np.testing.assert_allclose(pose.rotation[:, 2], EZ, atol=1e-12)
    # The yaw angle is the one that keeps joint k on its guide: tan(yaw) = c / (r_f + s).
    yaw = np.arctan2(b * np.cos(a), rf + expected_s)
    np.testing.assert_allclose(pose.euler_zyx, [yaw, 0.0, 0.0], atol=1e-12)


# ----------------------------------------------------------------------------------------------
# Inverse kinematics
# ----------------------------------------------------------------------------------------------
def regular_configurations(rng, n):
    """Seeded configurations away from singular surfaces and inside all limits.

    |alpha_k - 90 deg| > 5 deg (away from dz/dalpha = 0), strokes inside the limits, and the
    position Jacobian condition number below 100 (away from the fold where two IK solutions
    merge; there the alpha accuracy of any solver is limited by the conditioning).
    """
    alpha = random_alpha(rng, 20 * n)
    alpha = alpha[(np.abs(alpha - 90.0 * DEG) > 5.0 * DEG).all(axis=-1)]
    rep = check_configuration(GEO, alpha)
    keep = rep.ok & (rep.position_condition < 100.0)
    assert keep.sum() >= n
    return alpha[keep][:n]


def test_fk_then_ik_position_recovers_input():
    rng = np.random.default_rng(7)
    for a in regular_configurations(rng, 40):
        pose = forward_kinematics(GEO, a)
        sol = inverse_kinematics_position(GEO, pose.position)
        # The input is one of the returned solutions (1e-9 rad, brief).
        assert np.abs(sol.alpha - a).max(axis=-1).min() <= 1e-9
        # Every solution reproduces the target (1e-9 m, brief) and lies inside the limits.
        fk = forward_kinematics(GEO, sol.alpha)
        np.testing.assert_allclose(
            fk.position, np.broadcast_to(pose.position, fk.position.shape), rtol=0, atol=1e-9
        )
        assert check_configuration(GEO, sol.alpha).ok.all()
        np.testing.assert_array_less(sol.residual, 1e-9)
        # Modes are named from the angles.
        for row, modes in zip(sol.alpha, sol.modes, strict=True):
            assert modes == tuple("obtuse" if x > np.pi / 2 else "acute" for x in row)


def test_fk_then_ik_plane_recovers_input():
    rng = np.random.default_rng(8)
    alpha = regular_configurations(rng, 200)
    pose = forward_kinematics(GEO, alpha)
    euler = pose.euler_zyx
    height, pitch, roll = pose.position[:, 2], euler[:, 1], euler[:, 2]
    modes = np.where(alpha > np.pi / 2, "obtuse", "acute")
    got, reachable = inverse_kinematics_plane(GEO, height, pitch, roll, modes)
    assert reachable.all()
    np.testing.assert_allclose(got, alpha, rtol=0, atol=1e-9)  # 1e-9 rad (brief)
    # Bool modes (obtuse where True) give the same answer (exact: same arithmetic).
    got_bool, _ = inverse_kinematics_plane(GEO, height, pitch, roll, alpha > np.pi / 2)
    np.testing.assert_array_equal(got_bool, got)
    # FK of the result reproduces pitch, roll (1e-9 rad) and height (1e-9 m).
    back = forward_kinematics(GEO, got)
    np.testing.assert_allclose(back.euler_zyx[:, 1:], euler[:, 1:], rtol=0, atol=1e-9)
    np.testing.assert_allclose(back.position[:, 2], height, rtol=0, atol=1e-9)


def test_ik_plane_unreachable_height_is_nan_and_flagged():
    # z = h + b + 1 cm needs sin(alpha) > 1 for every leg (hand computation).
    alpha, ok = inverse_kinematics_plane(GEO, GEO.bar + GEO.crank + 0.01, 0.0, 0.0)
    assert not ok
    assert np.isnan(alpha).all()
    with pytest.raises(ParapathInputError, match=r"leg mode .*sideways.* is not allowed"):
        inverse_kinematics_plane(GEO, 0.17, 0.0, 0.0, "sideways")


def test_ik_position_above_maximum_height():
    zmax = GEO.bar + GEO.crank
    with pytest.raises(ParapathInputError, match="out of reach") as info:
        inverse_kinematics_position(GEO, [0.0, 0.0, zmax + 0.01])
    assert "190.000 mm" in str(info.value)  # the offending height, in mm


def test_ik_position_at_maximum_height_is_singular():
    zmax = GEO.bar + GEO.crank  # all cranks at 90 deg: dz/dalpha = 0
    with pytest.raises(ParapathInputError, match=r"maximum height.*singular"):
        inverse_kinematics_position(GEO, [0.0, 0.0, zmax])


def test_ik_position_far_outside_laterally():
    with pytest.raises(ParapathInputError, match="has no assembly") as info:
        inverse_kinematics_position(GEO, [0.5, 0.0, 0.17])
    assert "500.000" in str(info.value)


def test_ik_position_outside_limits_says_which():
    # 40 mm off axis at z = 170 mm assembles only with a crank beyond [45, 135] deg.
    with pytest.raises(ParapathInputError, match="crank-angle limits"):
        inverse_kinematics_position(GEO, [0.04, 0.0, 0.17])


def test_ik_position_bad_target_shape():
    with pytest.raises(ParapathInputError, match="target"):
        inverse_kinematics_position(GEO, [0.0, 0.17])
    with pytest.raises(ParapathInputError, match="target"):
        inverse_kinematics_position(GEO, [0.0, np.nan, 0.17])


def test_ik_solutions_sorted_by_nearness_to_reference():
    target = np.array([0.005, 0.003, 0.165])
    default = inverse_kinematics_position(GEO, target)
    assert len(default.alpha) >= 2  # an acute and an obtuse assembly (checked by hand run)
    for ref in [*default.alpha, np.full(3, 50.0 * DEG), np.full(3, 130.0 * DEG)]:
        sol = inverse_kinematics_position(GEO, target, reference=ref)
        dist = np.linalg.norm(sol.alpha - ref, axis=-1)
        assert np.all(np.diff(dist) >= 0.0)
        # The same set of solutions whatever the reference (1e-12 rad: same Newton runs).
        key = np.lexsort(sol.alpha.T)
        np.testing.assert_allclose(
            sol.alpha[key], default.alpha[np.lexsort(default.alpha.T)], atol=1e-12
        )
    # Default reference: the middle of the crank range.
    mid = np.full(3, 0.5 * (GEO.alpha_min + GEO.alpha_max))
    dist = np.linalg.norm(default.alpha - mid, axis=-1)
    assert np.all(np.diff(dist) >= 0.0)


# ----------------------------------------------------------------------------------------------
# Velocities, accelerations and Jacobians against finite differences
# ----------------------------------------------------------------------------------------------
def smooth_path(rng):
    """alpha(t) = a0 + A sin(w t + phi) per crank, with exact first and second derivatives."""
    a0 = rng.uniform(60.0, 120.0, 3) * DEG
    amp = rng.uniform(5.0, 12.0, 3) * DEG
    w = rng.uniform(0.5, 3.0, 3)
    phi = rng.uniform(0.0, 2.0 * np.pi, 3)

    def path(t):
        t = np.asarray(t, dtype=float)[..., None]
        arg = w * t + phi
        return (
            a0 + amp * np.sin(arg),
            amp * w * np.cos(arg),
            -amp * w * w * np.sin(arg),
        )

    return path


def fk_fields(alpha):
    pose = forward_kinematics(GEO, alpha)
    return {
        "stroke": pose.stroke,
        "joints": pose.joints,
        "position": pose.position,
        "rotation": pose.rotation,
    }


def fd_along_path(path, t0, h):
    """First and second time derivatives of the FK fields along the path (8th-order stencils)."""
    alpha = path(t0 + h * OFFSETS)[0]  # (9, 3)
    f = fk_fields(alpha)
    first = {k: np.tensordot(D1, v, axes=(0, 0)) / h for k, v in f.items()}
    second = {k: np.tensordot(D2, v, axes=(0, 0)) / h**2 for k, v in f.items()}
    return f, first, second


def assert_rel(actual, expected, rel, what):
    """|actual - expected| <= rel * max|expected| (relative to the quantity's scale)."""
    scale = float(np.abs(expected).max())
    err = float(np.abs(np.asarray(actual) - np.asarray(expected)).max())
    assert err <= rel * scale, f"{what}: error {err:.3e} > {rel:g} * {scale:.3e}"


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
def test_velocities_and_accelerations_match_finite_differences(seed):
    rng = np.random.default_rng(seed)
    path = smooth_path(rng)
    t0 = rng.uniform(0.0, 5.0)
    a, ad, add = path(t0)
    ms = motion_kinematics(GEO, a, ad, add)
    assert ms.pose.valid
    # h = 1e-2 s with 8th-order stencils: truncation ~h^8, round-off ~1e-13 (first) and
    # ~1e-12 (second derivative) relative, far below the 1e-6 relative tolerance of the brief.
    f, d1, d2 = fd_along_path(path, t0, 1e-2)
    assert_rel(ms.stroke_dot, d1["stroke"], 1e-6, "stroke_dot")
    assert_rel(ms.stroke_ddot, d2["stroke"], 1e-6, "stroke_ddot")
    assert_rel(ms.joint_velocity, d1["joints"], 1e-6, "joint_velocity")
    assert_rel(ms.joint_acceleration, d2["joints"], 1e-6, "joint_acceleration")
    assert_rel(ms.velocity, d1["position"], 1e-6, "velocity")
    assert_rel(ms.acceleration, d2["position"], 1e-6, "acceleration")
    rot = f["rotation"][4]
    rdot, rddot = d1["rotation"], d2["rotation"]
    # [omega] = dR/dt R^T;  [omega_dot] = d2R/dt2 R^T - (dR/dt R^T)^2.
    w_skew = rdot @ rot.T
    omega_fd = vee(w_skew)
    omega_dot_fd = vee(rddot @ rot.T - w_skew @ w_skew)
    assert_rel(ms.angular_velocity, omega_fd, 1e-6, "angular_velocity")
    assert_rel(ms.angular_acceleration, omega_dot_fd, 1e-6, "angular_acceleration")
    # Pose fields agree with forward_kinematics (exact arithmetic path, 1e-15).
    np.testing.assert_allclose(ms.pose.stroke, f["stroke"][4], atol=1e-15)
    np.testing.assert_allclose(ms.pose.rotation, rot, atol=1e-15)


@pytest.mark.parametrize("seed", [10, 11, 12, 13])
def test_jacobians_match_finite_differences(seed):
    rng = np.random.default_rng(seed)
    a = rng.uniform(55.0, 125.0, 3) * DEG
    ms = motion_kinematics(GEO, a, np.zeros(3))
    h = 1e-3  # rad; 8th-order stencil: truncation ~1e-24, round-off ~1e-13 relative
    js = np.zeros((3, 3))
    jh = np.zeros((3, 3))
    jw = np.zeros((3, 3))
    rot0 = forward_kinematics(GEO, a).rotation
    for j in range(3):
        da = np.zeros((9, 3))
        da[:, j] = h * OFFSETS
        f = fk_fields(a + da)
        js[:, j] = np.tensordot(D1, f["stroke"], axes=(0, 0)) / h
        jh[:, j] = np.tensordot(D1, f["position"], axes=(0, 0)) / h
        jw[:, j] = vee(np.tensordot(D1, f["rotation"], axes=(0, 0)) / h @ rot0.T)
    assert_rel(ms.stroke_jacobian, js, 1e-6, "stroke_jacobian")
    assert_rel(ms.position_jacobian, jh, 1e-6, "position_jacobian")
    assert_rel(ms.angular_jacobian, jw, 1e-6, "angular_jacobian")
    # Consistency with the rates (1e-12 relative: linear in alpha_dot, same arithmetic).
    ad = rng.normal(size=3)
    mv = motion_kinematics(GEO, a, ad)
    assert_rel(mv.stroke_dot, ms.stroke_jacobian @ ad, 1e-12, "J_s alpha_dot")
    assert_rel(mv.velocity, ms.position_jacobian @ ad, 1e-12, "J_H alpha_dot")
    assert_rel(mv.angular_velocity, ms.angular_jacobian @ ad, 1e-12, "J_w alpha_dot")


def test_default_acceleration_is_zero():
    a = np.array([70.0, 95.0, 110.0]) * DEG
    ad = np.array([0.3, -0.2, 0.5])
    m0 = motion_kinematics(GEO, a, ad)
    m1 = motion_kinematics(GEO, a, ad, np.zeros(3))
    np.testing.assert_array_equal(m0.angular_acceleration, m1.angular_acceleration)
    np.testing.assert_array_equal(m0.alpha_ddot, np.zeros(3))


# ----------------------------------------------------------------------------------------------
# Batching, rotations
# ----------------------------------------------------------------------------------------------
MS_FIELDS = (
    "alpha_dot",
    "alpha_ddot",
    "stroke_dot",
    "stroke_ddot",
    "joint_velocity",
    "joint_acceleration",
    "velocity",
    "acceleration",
    "angular_velocity",
    "angular_acceleration",
    "stroke_jacobian",
    "position_jacobian",
    "angular_jacobian",
)
POSE_FIELDS = ("alpha", "stroke", "joints", "position", "rotation", "valid")


@pytest.mark.parametrize("batch", [(), (5,), (2, 4)])
def test_batched_equals_elementwise(batch):
    rng = np.random.default_rng(31)
    a = rng.uniform(50.0, 130.0, (*batch, 3)) * DEG
    ad = rng.normal(size=(*batch, 3))
    add = rng.normal(size=(*batch, 3))
    pose = forward_kinematics(GEO, a)
    ms = motion_kinematics(GEO, a, ad, add)
    assert pose.position.shape == (*batch, 3)
    assert pose.rotation.shape == (*batch, 3, 3)
    assert pose.joints.shape == (*batch, 3, 3)
    assert pose.valid.shape == batch
    assert ms.angular_jacobian.shape == (*batch, 3, 3)
    for idx in np.ndindex(*batch):
        one = forward_kinematics(GEO, a[idx])
        one_ms = motion_kinematics(GEO, a[idx], ad[idx], add[idx])
        # Same formulas on fewer elements: equal to round-off (1e-15 absolute).
        for name in POSE_FIELDS:
            np.testing.assert_allclose(getattr(pose, name)[idx], getattr(one, name), atol=1e-15)
            np.testing.assert_allclose(
                getattr(ms.pose, name)[idx], getattr(one_ms.pose, name), atol=1e-15
            )
        for name in MS_FIELDS:
            np.testing.assert_allclose(
                getattr(ms, name)[idx], getattr(one_ms, name), rtol=1e-13, atol=1e-15
            )


def test_rates_broadcast_against_configurations():
    a = np.array([[60.0, 70.0, 80.0], [100.0, 110.0, 120.0]]) * DEG
    ad = np.array([0.1, -0.2, 0.3])
    ms = motion_kinematics(GEO, a, ad)
    assert ms.velocity.shape == (2, 3)
    np.testing.assert_allclose(
        ms.velocity[1], motion_kinematics(GEO, a[1], ad).velocity, atol=1e-15
    )


def test_rotations_are_proper_orthonormal():
    rng = np.random.default_rng(41)
    rot = forward_kinematics(GEO, random_alpha(rng, 500)).rotation
    eye = np.broadcast_to(np.eye(3), rot.shape)
    np.testing.assert_allclose(rot @ np.swapaxes(rot, -1, -2), eye, atol=1e-12)  # 1e-12 brief
    np.testing.assert_allclose(np.linalg.det(rot), 1.0, atol=1e-12)


def test_euler_matrix_round_trip():
    rng = np.random.default_rng(42)
    n = 1000
    ang = np.stack(
        [
            rng.uniform(-np.pi, np.pi, n),
            rng.uniform(-0.49 * np.pi, 0.49 * np.pi, n),
            rng.uniform(-np.pi, np.pi, n),
        ],
        axis=-1,
    )
    rot = matrix_from_euler_zyx(ang)
    # R = Rz(yaw) Ry(pitch) Rx(roll) built from elementary rotations (definition).
    for k in range(5):
        y, p, r = ang[k]
        rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
        ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
        rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
        np.testing.assert_allclose(rot[k], rz @ ry @ rx, atol=1e-15)
    # Angles -> matrix -> angles (1e-9 rad: asin loses digits only near +-90 deg pitch).
    np.testing.assert_allclose(euler_zyx_from_matrix(rot), ang, atol=1e-9)
    # Matrix -> angles -> matrix (1e-12).
    fk_rot = forward_kinematics(GEO, random_alpha(rng, 200)).rotation
    np.testing.assert_allclose(
        matrix_from_euler_zyx(euler_zyx_from_matrix(fk_rot)), fk_rot, atol=1e-12
    )


# ----------------------------------------------------------------------------------------------
# Invalid configurations and input checks
# ----------------------------------------------------------------------------------------------
# Long crank (b = 0.3 m) and small platform (r_p = 0.05 m): with cranks at (90, 45, 90) deg the
# joint heights differ by b (1 - sin 45 deg) = 87.9 mm > sqrt(3) r_p = 86.6 mm, so no assembly;
# near (90, 90, 90) deg the tangential offsets are small and it assembles.
BAD_GEO = dataclasses.replace(GEO, crank=0.3, follower=0.3, platform_radius=0.05)
BAD_ALPHA = np.array([90.0, 45.0, 90.0]) * DEG
GOOD_ALPHA = np.array([88.0, 90.0, 92.0]) * DEG


def test_invalid_configuration_gives_nan_and_valid_false():
    pose = forward_kinematics(BAD_GEO, np.stack([BAD_ALPHA, GOOD_ALPHA]))
    np.testing.assert_array_equal(pose.valid, [False, True])
    for name in ("stroke", "joints", "position", "rotation"):
        arr = getattr(pose, name)
        assert np.isnan(arr[0]).all(), name
        assert np.isfinite(arr[1]).all(), name
    rep = check_configuration(BAD_GEO, np.stack([BAD_ALPHA, GOOD_ALPHA]))
    np.testing.assert_array_equal(rep.assembled, [False, True])
    np.testing.assert_array_equal(rep.ok[0], False)
    assert rep.stroke_margin[0] == -np.inf
    assert rep.constraint_condition[0] == np.inf
    assert rep.position_condition[0] == np.inf


def test_invalid_configuration_motion_strokes_and_rotation_are_nan():
    ms = motion_kinematics(BAD_GEO, BAD_ALPHA, np.ones(3), np.ones(3))
    assert not ms.pose.valid
    for name in (
        "stroke_dot",
        "stroke_ddot",
        "angular_velocity",
        "angular_acceleration",
        "stroke_jacobian",
        "position_jacobian",
        "angular_jacobian",
    ):
        assert np.isnan(getattr(ms, name)).all(), name


def test_invalid_configuration_motion_has_no_silent_numbers():
    ms = motion_kinematics(BAD_GEO, BAD_ALPHA, np.ones(3), np.ones(3))
    for name in ("joint_velocity", "joint_acceleration", "velocity", "acceleration"):
        assert np.isnan(getattr(ms, name)).all(), name


@pytest.mark.parametrize(
    "bad",
    [
        [1.0, 2.0],
        1.0,
        np.ones((3, 2)),
        [1.0, np.nan, 1.0],
        [1.0, np.inf, 1.0],
        np.full((4, 3), np.nan),
    ],
)
def test_check_alpha_rejects_bad_input(bad):
    with pytest.raises(ParapathInputError, match="alpha"):
        check_alpha(bad)
    with pytest.raises(ParapathInputError, match="alpha"):
        forward_kinematics(GEO, bad)


def test_check_alpha_names_the_argument():
    with pytest.raises(ParapathInputError, match=r"alpha_dot has shape \(2,\)"):
        motion_kinematics(GEO, np.full(3, 1.0), [0.0, 0.0])
    out = check_alpha([[1, 2, 3]])
    assert out.dtype == float and out.shape == (1, 3)


# ----------------------------------------------------------------------------------------------
# check_configuration
# ----------------------------------------------------------------------------------------------
def equal_angle_stroke(a):
    """s for equal crank angles a (paper-notes 2)."""
    return np.sqrt(GEO.platform_radius**2 - (GEO.crank * np.cos(a)) ** 2) - GEO.base_radius


def test_check_configuration_margins_hand_built():
    a = (
        np.array(
            [
                [90.0, 90.0, 90.0],  # strokes 0: margins 45 deg and 50 mm
                [45.0, 45.0, 45.0],  # on the lower crank limit: margin 0, still ok
                [60.0, 100.0, 120.0],  # margin min(60-45, 135-120) = 15 deg
                [44.0, 90.0, 90.0],  # 1 deg below the limit
                [90.0, 136.0, 90.0],  # 1 deg above the limit
            ]
        )
        * DEG
    )
    rep = check_configuration(GEO, a)
    np.testing.assert_array_equal(rep.assembled, True)
    np.testing.assert_array_equal(rep.alpha_ok, [True, True, True, False, False])
    # Hand values in rad (1e-15 rad round-off of the degree conversion).
    np.testing.assert_allclose(rep.alpha_margin, np.array([45, 0, 15, -1, -1]) * DEG, atol=1e-15)
    # Stroke margins: min over legs of (s - s_min, s_max - s) from the FK strokes (1e-15 m).
    s = forward_kinematics(GEO, a).stroke
    expected = np.minimum(s + 0.05, 0.05 - s).min(axis=-1)
    np.testing.assert_allclose(rep.stroke_margin, expected, atol=1e-15)
    # Equal angles 45 deg: s = sqrt(r_p^2 - b^2/2) - r_f = -15.744 mm -> margin 34.256 mm.
    np.testing.assert_allclose(
        rep.stroke_margin[1], equal_angle_stroke(45 * DEG) + 0.05, atol=1e-15
    )
    np.testing.assert_allclose(rep.stroke_margin[0], 0.05, atol=1e-15)
    np.testing.assert_array_equal(rep.stroke_ok, True)
    np.testing.assert_array_equal(rep.ok, [True, True, True, False, False])


def test_check_configuration_stroke_violation():
    # Narrow the stroke range to +-10 mm: equal angles at 45 deg need s = -15.744 mm.
    geo = dataclasses.replace(GEO, stroke_min=-0.010, stroke_max=0.010)
    rep = check_configuration(geo, np.full(3, 45.0 * DEG))
    assert rep.alpha_ok and not rep.stroke_ok and not rep.ok
    np.testing.assert_allclose(rep.stroke_margin, equal_angle_stroke(45 * DEG) + 0.010, atol=1e-15)
    assert rep.stroke_margin < 0.0


def test_condition_numbers_finite_in_interior_and_large_at_singularity():
    rng = np.random.default_rng(51)
    a = random_alpha(rng, 500, 50.0, 130.0)
    a = a[(np.abs(a - 90.0 * DEG) > 5.0 * DEG).all(axis=-1)]
    rep = check_configuration(GEO, a)
    assert np.isfinite(rep.constraint_condition).all()
    assert np.isfinite(rep.position_condition).all()
    assert (rep.constraint_condition >= 1.0).all() and (rep.position_condition >= 1.0).all()
    # All cranks at 90 deg: dz/dalpha = b cos(90 deg) = 0, the z row of dH/dalpha vanishes.
    top = check_configuration(GEO, np.full(3, 90.0 * DEG))
    assert top.position_condition > 1e12
    assert np.isfinite(top.constraint_condition)  # no forward singularity there
