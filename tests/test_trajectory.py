"""Tests for parapath.trajectory (clamped uniform quartic B-spline trajectories)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import polynomial as npoly
from scipy.interpolate import make_interp_spline

from parapath.trajectory import (
    RestToRest,
    SplineTrajectory,
    basis_matrices,
    control_point_bounds_hold,
    knot_vector,
    polynomial_guess,
    uniform_basis_matrices,
    uniform_grid,
    uniform_segment_basis,
    uniform_segment_coefficients,
)

# Eq. 14 of the paper, rows B0..B4, coefficients of u^4, u^3, u^2, u^1, u^0 (as printed), / 24.
EQ14_DESCENDING = (
    np.array(
        [
            [1, -4, 6, -4, 1],
            [-4, 12, -6, -12, 11],
            [6, -12, -6, 12, 11],
            [-4, 4, 6, 4, 1],
            [1, 0, 0, 0, 0],
        ],
        dtype=float,
    )
    / 24.0
)
EQ14 = EQ14_DESCENDING[:, ::-1]  # ascending powers, as returned by uniform_segment_coefficients


def eq14_basis(u: np.ndarray) -> np.ndarray:
    """Eq. 14 evaluated from the typed-in coefficients, shape u.shape + (5,)."""
    return np.stack([npoly.polyval(u, c) for c in EQ14], axis=-1)


def random_trajectory(rng, batch=(), n_joints=3, n_ctrl=10, t_range=(0.5, 3.0)):
    cp = rng.uniform(-1.0, 1.0, (*batch, n_joints, n_ctrl))
    dur = rng.uniform(*t_range, batch)
    return SplineTrajectory(cp, dur)


# ----------------------------------------------------------------------------------------------
# Knots and basis
# ----------------------------------------------------------------------------------------------
def test_knot_vector_clamped_uniform():
    m = 9
    knots = knot_vector(m)
    # Expected layout from the definition: 5 zeros, m - 5 = 4 interior knots at i/(m-4), 5 ones.
    expected = np.r_[np.zeros(5), np.arange(1, m - 4) / (m - 4), np.ones(5)]
    assert knots.shape == (m + 5,)
    np.testing.assert_array_equal(knots, expected)  # exact: both are i/5 in float
    traj = SplineTrajectory(np.zeros((3, m)), 2.5)
    # Real-time knots are T * u-knots (exact scaling by the definition).
    np.testing.assert_array_equal(traj.knots, 2.5 * expected)


def test_uniform_segment_coefficients_match_eq14():
    # Expected: the 25 coefficients printed in Eq. 14; atol 1e-14 (rounding of the recovery).
    np.testing.assert_allclose(uniform_segment_coefficients(), EQ14, rtol=0, atol=1e-14)


def test_uniform_segment_basis_values_match_eq14():
    u = np.linspace(0.0, 1.0, 201)
    # Expected: Eq. 14 polynomials evaluated directly; atol 1e-14 (double rounding only).
    np.testing.assert_allclose(uniform_segment_basis(u), eq14_basis(u), rtol=0, atol=1e-14)
    assert uniform_segment_basis(np.zeros((2, 3))).shape == (2, 3, 5)


@pytest.mark.parametrize("n_ctrl", [5, 6, 12, 20])
def test_clamped_basis_partition_of_unity(n_ctrl):
    u = np.linspace(0.0, 1.0, 2001)
    B = basis_matrices(n_ctrl, u, max_derivative=3)
    # Partition of unity: sum_i N_i(u) = 1 (B-spline theory); atol 1e-14.
    np.testing.assert_allclose(B[0].sum(axis=1), 1.0, rtol=0, atol=1e-14)
    # Hence the derivatives of the sum vanish; scale ~ (m-4)^j, atol 1e-9.
    for j in (1, 2, 3):
        np.testing.assert_allclose(B[j].sum(axis=1), 0.0, rtol=0, atol=1e-9)
    assert np.all(B[0] >= 0.0)  # non-negativity (exact)


def test_uniform_segment_partition_of_unity():
    u = np.linspace(0.0, 1.0, 2001)
    # Partition of unity of the uniform basis (B-spline theory); atol 1e-14.
    np.testing.assert_allclose(uniform_segment_basis(u).sum(axis=-1), 1.0, rtol=0, atol=1e-14)


def test_clamped_middle_spans_equal_eq14():
    # m = 12 -> 8 spans of width h = 1/8.  Span j (0-based) only depends on knots t_{j+1..j+8},
    # which are all simple and equally spaced for 3 <= j <= m - 8 = 4: the two middle spans.
    m = 12
    h = 1.0 / (m - 4)
    u_local = np.linspace(0.0, 1.0, 101)
    for span in (3, 4):
        B = basis_matrices(m, (span + u_local) * h, max_derivative=0)[0]
        # Expected: Eq. 14 on the re-parametrised span, for N_span..N_span+4; atol 1e-12.
        np.testing.assert_allclose(B[:, span : span + 5], eq14_basis(u_local), rtol=0, atol=1e-12)
        # All other basis functions vanish on the span (local support); atol 1e-12.
        others = np.delete(B, np.s_[span : span + 5], axis=1)
        np.testing.assert_allclose(others, 0.0, rtol=0, atol=1e-12)


def test_basis_matrices_cached_and_readonly():
    B1 = uniform_basis_matrices(10, 50)
    B2 = uniform_basis_matrices(10, 50)
    assert B1 is B2
    assert not B1.flags.writeable
    assert not basis_matrices(10, uniform_grid(50)).flags.writeable
    # Same values as the uncached routine (same computation, exact).
    np.testing.assert_array_equal(B1, basis_matrices(10, uniform_grid(50)))
    assert B1.shape == (4, 50, 10)


# ----------------------------------------------------------------------------------------------
# Smoothness and derivatives
# ----------------------------------------------------------------------------------------------
def test_piecewise_polynomial_and_c3_continuity():
    rng = np.random.default_rng(1)
    m, T = 11, 1.7
    traj = random_trajectory(rng, n_ctrl=m)
    traj = SplineTrajectory(traj.control_points, T)
    h = T / (m - 4)
    interior_knots = traj.knots[5:-5]

    # Inside every span: acceleration quadratic -> 3rd differences vanish; jerk linear -> 2nd
    # (and therefore 4th) differences vanish; alpha quartic -> 5th differences vanish.
    for a, b in zip(traj.knots[4:-5], traj.knots[5:-4], strict=True):
        t = np.linspace(a + 0.05 * h, b - 0.05 * h, 9)
        acc = traj.evaluate(t, 2)
        jerk = traj.evaluate(t, 3)
        alpha = traj.evaluate(t, 0)
        # Relative to the max-norm of the differenced quantity, tolerance 1e-9 (rounding).
        assert np.abs(np.diff(acc, 3, axis=0)).max() <= 1e-9 * np.abs(acc).max()
        assert np.abs(np.diff(jerk, 2, axis=0)).max() <= 1e-9 * np.abs(jerk).max()
        assert np.abs(np.diff(jerk, 4, axis=0)).max() <= 1e-9 * np.abs(jerk).max()
        assert np.abs(np.diff(alpha, 5, axis=0)).max() <= 1e-9 * np.abs(alpha).max()

    # C^3 at interior knots: the right value is the span to the right (BSpline convention); the
    # left limit of the (linear) jerk is extrapolated exactly from two points of the left span.
    d = 0.25 * h
    jerk_scale = np.abs(traj.sample(501).alpha_dddot).max()
    jumps_snap = []
    for kn in interior_knots:
        right = traj.evaluate([kn], 3)[0]
        left = 2.0 * traj.evaluate([kn - d], 3)[0] - traj.evaluate([kn - 2 * d], 3)[0]
        # Jerk continuity, relative tolerance 1e-9 w.r.t. the jerk max-norm.
        assert np.abs(right - left).max() <= 1e-9 * jerk_scale
        snap_right = traj.evaluate([kn], 4)[0]
        snap_left = traj.evaluate([kn - d], 4)[0]
        jumps_snap.append(np.abs(snap_right - snap_left).max())
    # Sanity: the 4th derivative does jump (the spline is C^3, not C^4) for random points.
    assert max(jumps_snap) > 1e-3 * np.abs(traj.evaluate(interior_knots, 4)).max()


def test_derivatives_match_central_differences():
    rng = np.random.default_rng(2)
    m, T = 10, 2.3
    traj = SplineTrajectory(rng.uniform(-1, 1, (3, m)), T)
    h_span = T / (m - 4)
    # Points well inside spans, so the step never crosses a knot (the 4th derivative jumps).
    t = (np.arange(m - 4)[:, None] + np.array([0.2, 0.5, 0.8])).ravel() * h_span
    step = 1e-5 * T
    for j in range(1, 5):
        fd = (traj.evaluate(t + step, j - 1) - traj.evaluate(t - step, j - 1)) / (2 * step)
        exact = traj.evaluate(t, j)
        # Central difference: truncation O(step^2), rounding O(eps/step); relative 1e-6 of the
        # derivative's max-norm.
        assert np.abs(fd - exact).max() <= 1e-6 * np.abs(exact).max()


# ----------------------------------------------------------------------------------------------
# Rest-to-rest parametrisation
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("zero_acc", [False, True])
@pytest.mark.parametrize("n_ctrl", [7, 8, 13])
def test_rest_to_rest_boundary_conditions(zero_acc, n_ctrl):
    rng = np.random.default_rng(3)
    a_s = np.array([0.1, -0.4, 0.7])
    a_e = np.array([0.9, 0.3, -0.2])
    r2r = RestToRest(a_s, a_e, n_ctrl, zero_acceleration=zero_acc)
    assert r2r.n_free == n_ctrl - (6 if zero_acc else 4)
    free = rng.uniform(-2, 2, (6, 3, r2r.n_free))
    T = rng.uniform(0.5, 3.0, 6)
    traj = r2r.trajectory(free, T)
    ends = np.stack([np.zeros(6), T], axis=-1)  # (6, 2) per-individual end times
    pos = traj.evaluate(ends, 0)
    vel = traj.evaluate(ends, 1)
    acc = traj.evaluate(ends, 2)
    # Exact by construction (clamped knots); tolerance 1e-12.
    np.testing.assert_allclose(pos[:, 0], np.broadcast_to(a_s, (6, 3)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(pos[:, 1], np.broadcast_to(a_e, (6, 3)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(vel, 0.0, rtol=0, atol=1e-12)
    if zero_acc:
        np.testing.assert_allclose(acc, 0.0, rtol=0, atol=1e-12)
    else:
        # Not imposed: for random free points the end accelerations are generically non-zero.
        assert np.abs(acc).min() > 1e-6
    # Round trip free -> full -> free (pure slicing, exact).
    np.testing.assert_array_equal(r2r.free_points(r2r.control_points(free)), free)
    mask = r2r.fixed_mask
    k = 3 if zero_acc else 2
    assert mask.shape == (n_ctrl,)
    assert mask[:k].all() and mask[-k:].all() and not mask[k:-k].any()


def test_rest_to_rest_minimum_n_ctrl():
    RestToRest([0, 0, 0], [1, 1, 1], 5)  # n_free = 1: allowed
    RestToRest([0, 0, 0], [1, 1, 1], 7, zero_acceleration=True)
    with pytest.raises(ValueError, match=r"n_ctrl >= 5.*got n_ctrl=4"):
        RestToRest([0, 0, 0], [1, 1, 1], 4)
    with pytest.raises(ValueError, match=r"n_ctrl >= 7.*got n_ctrl=6"):
        RestToRest([0, 0, 0], [1, 1, 1], 6, zero_acceleration=True)
    with pytest.raises(ValueError, match=r"same shape"):
        RestToRest([0, 0, 0], [1, 1], 8)
    r2r = RestToRest([0, 0, 0], [1, 1, 1], 8)
    with pytest.raises(ValueError, match=r"\(6, 3, 5\)"):
        r2r.control_points(np.zeros((6, 3, 5)))


# ----------------------------------------------------------------------------------------------
# Polynomial initial guess
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("c", [-3.0, -1.0, 0.0, 1.5, 3.0])
@pytest.mark.parametrize("n_ctrl", [5, 8, 13])
def test_polynomial_guess_reproduces_polynomial(c, n_ctrl):
    a_s = np.array([0.2, -1.0, 0.5])
    a_e = np.array([1.1, 0.4, 0.5])
    T = 1.8
    cp = polynomial_guess(a_s, a_e, n_ctrl, shape_c=c)
    assert cp.shape == (3, n_ctrl)
    samples = SplineTrajectory(cp, T).sample(1000)
    u = samples.t / T
    d = a_e - a_s
    # P(u) = 3u^2 - 2u^3 + c u^2 (1-u)^2 and its u-derivatives, by hand.
    P = [
        3 * u**2 - 2 * u**3 + c * u**2 * (1 - u) ** 2,
        6 * u - 6 * u**2 + c * (2 * u - 6 * u**2 + 4 * u**3),
        6 - 12 * u + c * (2 - 12 * u + 12 * u**2),
        -12 + c * (-12 + 24 * u),
    ]
    got = [samples.alpha, samples.alpha_dot, samples.alpha_ddot, samples.alpha_dddot]
    # Value: exact space membership, atol 1e-12 rad (rounding only).
    np.testing.assert_allclose(got[0], a_s + np.outer(P[0], d), rtol=0, atol=1e-12)
    # Derivatives d^j/dt^j = d * P^(j)(u) / T^j; atol 1e-12 * (m-4)^j / T^j (rounding grows
    # with the basis derivative scale (m-4)^j).
    for j in (1, 2, 3):
        atol = 1e-12 * max(n_ctrl - 4, 1) ** j / T**j
        np.testing.assert_allclose(got[j], np.outer(P[j], d) / T**j, rtol=0, atol=atol)


@pytest.mark.parametrize("c", [-2.0, 0.0, 2.5])
def test_polynomial_guess_fixed_pattern_and_interpolation_cross_check(c):
    m = 11
    a_s = np.array([0.0, 1.0, -0.5])
    a_e = np.array([1.0, -1.0, 0.5])
    cp = polynomial_guess(a_s, a_e, m, shape_c=c)
    # Fixed rest-to-rest pattern holds automatically (blossom of a polynomial with P(0)=P'(0)=0);
    # atol 1e-14.
    np.testing.assert_allclose(cp[:, 0], a_s, rtol=0, atol=1e-14)
    np.testing.assert_allclose(cp[:, 1], a_s, rtol=0, atol=1e-14)
    np.testing.assert_allclose(cp[:, -1], a_e, rtol=0, atol=1e-14)
    np.testing.assert_allclose(cp[:, -2], a_e, rtol=0, atol=1e-14)
    r2r = RestToRest(a_s, a_e, m)
    # The guess is representable exactly by the parametrisation (atol 1e-14).
    np.testing.assert_allclose(r2r.control_points(r2r.free_points(cp)), cp, rtol=0, atol=1e-14)
    # Independent cross-check: scipy interpolation at the Greville abscissae on the same knots
    # gives the same (unique) control points; atol 1e-12 (conditioning of the collocation).
    knots = knot_vector(m)
    greville = np.array([knots[i + 1 : i + 5].mean() for i in range(m)])
    P = 3 * greville**2 - 2 * greville**3 + c * greville**2 * (1 - greville) ** 2
    y = a_s + np.outer(P, a_e - a_s)
    spl = make_interp_spline(greville, y, k=4, t=knots)
    np.testing.assert_allclose(spl.c.T, cp, rtol=0, atol=1e-12)


# ----------------------------------------------------------------------------------------------
# Batching and scipy interop
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("batch", [(), (4,), (2, 3), (2, 1, 3)])
def test_batched_sample_equals_loop(batch):
    rng = np.random.default_rng(4)
    traj = random_trajectory(rng, batch=batch, n_ctrl=9)
    s = traj.sample(57)
    assert s.t.shape == (*batch, 57)
    assert s.alpha.shape == (*batch, 57, 3)
    for idx in np.ndindex(*batch):
        single = traj[idx] if batch else traj
        ref = single.sample(57)
        for name in ("t", "alpha", "alpha_dot", "alpha_ddot", "alpha_dddot"):
            # Same arithmetic per individual; atol 1e-14 relative to the quantity's scale.
            got, exp = getattr(s, name)[idx], getattr(ref, name)
            np.testing.assert_allclose(got, exp, rtol=0, atol=1e-14 * max(1, np.abs(exp).max()))


def test_duration_broadcasts_and_evaluate_batched():
    rng = np.random.default_rng(5)
    cp = rng.uniform(-1, 1, (4, 3, 8))
    traj = SplineTrajectory(cp, 2.0)  # scalar duration broadcast over the batch
    assert traj.duration.shape == (4,)
    traj2 = SplineTrajectory(cp[None], np.array([[1.0], [2.0]]))  # (1,4) x (2,1) -> (2,4)
    assert traj2.batch_shape == (2, 4)
    u = np.linspace(0, 1, 13)
    by_u = traj2.evaluate_normalized(u, 2)
    by_t = traj2.evaluate(u * traj2.duration[..., None], 2)
    # Same normalised times (t/T recovers u up to rounding); rtol 1e-12.
    np.testing.assert_allclose(by_t, by_u, rtol=1e-12, atol=1e-12)
    assert by_u.shape == (2, 4, 13, 3)
    assert traj2[1, 2].batch_shape == ()
    assert traj2[:, 1].batch_shape == (2,)


def test_to_bspline_agrees_with_sample():
    rng = np.random.default_rng(6)
    traj = random_trajectory(rng, n_ctrl=10)
    splines = traj.to_bspline()
    assert len(splines) == 3
    s = traj.sample(301)
    derivs = [s.alpha, s.alpha_dot, s.alpha_ddot, s.alpha_dddot]
    for k, spl in enumerate(splines):
        np.testing.assert_array_equal(spl.t, traj.knots)
        for j, ref in enumerate(derivs):
            # Real-time scipy spline vs normalised basis + chain rule: rounding only, relative
            # 1e-12 of the max-norm.
            got = spl(s.t, nu=j)
            assert np.abs(got - ref[:, k]).max() <= 1e-12 * np.abs(ref[:, k]).max()


def test_control_point_bounds_imply_sample_bounds():
    rng = np.random.default_rng(7)
    lower = np.array([-1.0, -0.5, 0.0])
    upper = np.array([1.0, 0.5, 2.0])
    cp = rng.uniform(lower[:, None], upper[:, None], (20, 3, 9))
    ok = control_point_bounds_hold(cp, lower, upper)
    assert ok.shape == (20,) and ok.all()
    alpha = SplineTrajectory(cp, 1.0).sample(400).alpha
    # Convex-hull property: exact up to rounding (1e-14).
    assert np.all(alpha >= lower - 1e-14) and np.all(alpha <= upper + 1e-14)
    cp_bad = cp.copy()
    cp_bad[3, 1, 4] = 0.6
    assert not control_point_bounds_hold(cp_bad, lower, upper)[3]
    assert bool(control_point_bounds_hold(cp[0], lower, upper))


# ----------------------------------------------------------------------------------------------
# Input validation
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("cp_shape", "duration", "pattern"),
    [
        ((3, 4), 1.0, r"m=4"),
        ((3,), 1.0, r"shape \(3,\)"),
        ((3, 8), 0.0, r"duration.*0\."),
        ((3, 8), -2.0, r"duration.*-2\."),
        ((3, 8), np.nan, r"duration.*nan"),
        ((3, 8), np.inf, r"duration.*inf"),
        ((5, 3, 8), np.ones(4), r"\(4,\).*\(5,\)"),
    ],
)
def test_spline_trajectory_rejects_bad_input(cp_shape, duration, pattern):
    with pytest.raises(ValueError, match=pattern):
        SplineTrajectory(np.zeros(cp_shape), duration)


def test_bad_arguments_raise_value_error():
    traj = SplineTrajectory(np.zeros((3, 8)), 2.0)
    batched = SplineTrajectory(np.zeros((2, 3, 8)), 2.0)
    with pytest.raises(ValueError, match=r"2\.5"):
        traj.evaluate([0.0, 2.5])
    with pytest.raises(ValueError, match=r"-0\.1"):
        traj.evaluate([-0.1])
    with pytest.raises(ValueError, match=r"derivative.*got 5"):
        traj.evaluate([0.0], 5)
    with pytest.raises(ValueError, match=r"n_samples = 1 is outside the allowed range \[2, "):
        traj.sample(1)
    with pytest.raises(ValueError, match=r"n_ctrl must be >= 5, got 3"):
        knot_vector(3)
    with pytest.raises(ValueError, match=r"1\.5"):
        basis_matrices(8, [0.0, 1.5])
    with pytest.raises(ValueError, match=r"1\.2"):
        uniform_segment_basis([1.2])
    with pytest.raises(ValueError, match=r"batch shape \(2,\)"):
        batched.to_bspline()
    with pytest.raises(ValueError, match=r"batch shape \(2,\)"):
        _ = batched.knots
    with pytest.raises(ValueError, match=r"nan"):
        polynomial_guess([0, 0, 0], [1, 1, 1], 8, shape_c=np.nan)
    with pytest.raises(ValueError, match=r"lower must be <= upper"):
        control_point_bounds_hold(np.zeros((3, 8)), 1.0, -1.0)
    with pytest.raises(IndexError):
        traj[0]
    with pytest.raises(TypeError, match=r"n_ctrl must be an integer, got 8\.0"):
        knot_vector(8.0)


def test_value_objects_are_immutable():
    traj = SplineTrajectory(np.zeros((3, 8)), 2.0)
    with pytest.raises(AttributeError):
        traj.duration = 3.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        traj.control_points[0, 0] = 1.0
