"""Tests for parapath.problem (TrajectoryProblem, Task, Limits, energy measures).

Every numeric assertion states its tolerance and where the tolerance comes from. The
formulation under test is documented in docs/problem.md.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from parapath.config import PAPER_WEIGHTS, paper_problem
from parapath.core.errors import ParapathInputError
from parapath.problem import (
    CONSTRAINT_NAMES,
    ENERGY_UNITS,
    EnergyMeasure,
    Limits,
    Task,
    TrajectoryProblem,
)
from parapath.robots.capaman.dynamics import mechanical_energy
from parapath.robots.capaman.kinematics import forward_kinematics
from parapath.robots.capaman.model import default_robot, robot_from_config

MEASURES = tuple(EnergyMeasure)
COL = {name: i for i, name in enumerate(CONSTRAINT_NAMES)}
DEG = np.pi / 180.0

# Measures whose integrand has no kinks: Simpson converges at O(h^4) and N = 101 is enough.
# |tau alpha_dot| and max(tau alpha_dot, 0) have kinks wherever a crank's power changes sign,
# so Simpson only converges at O(h^2) for them; measured (docs/problem.md, "Quadrature"):
# max |E_N / E_(2N-1) - 1| over 200 random trajectories is 2.5e-4 (absolute) and 1.7e-4
# (positive) at N = 101, 6.1e-5 and 4.3e-5 at N = 201.
SMOOTH_MEASURES = (EnergyMeasure.TORQUE_SQUARED, EnergyMeasure.NET)
KINKED_MEASURES = (
    EnergyMeasure.ABSOLUTE,
    EnergyMeasure.MEAN_ABSOLUTE_POWER,
    EnergyMeasure.POSITIVE,
)


def problem(measure=EnergyMeasure.ABSOLUTE, weights=(0.8, 0.2), **kw) -> TrajectoryProblem:
    """The paper's Section 5 task with the given measure and weighting."""
    return paper_problem(weights, measure, **kw)


def near_guess(prob: TrajectoryProblem, n: int, seed: int, sigma: float = 0.05) -> np.ndarray:
    """Designs near the guess: free points + N(0, sigma) rad, T ~ U[1, 3] s, clipped."""
    rng = np.random.default_rng(seed)
    x = np.tile(prob.x_guess, (n, 1))
    x[:, :-1] += rng.normal(0.0, sigma, (n, prob.n_var - 1))
    x[:, -1] = rng.uniform(1.0, 3.0, n)
    return np.clip(x, prob.lower, prob.upper)


def uniform_designs(prob: TrajectoryProblem, n: int, seed: int) -> np.ndarray:
    """Designs drawn uniformly inside the design-vector bounds."""
    rng = np.random.default_rng(seed)
    return rng.uniform(prob.lower, prob.upper, (n, prob.n_var))


def set_crank(x: np.ndarray, prob: TrajectoryProblem, crank: int, value: float) -> np.ndarray:
    """Copy of x with every free control point of one crank set to value (rad)."""
    out = np.array(x, dtype=float)
    nf = prob.n_free
    out[crank * nf : (crank + 1) * nf] = value
    return out


def potential_change(prob: TrajectoryProblem) -> float:
    """V(alpha_end) - V(alpha_start) at rest, from mechanical_energy (J)."""
    ends = np.stack([prob.task.start, prob.task.end])
    en = mechanical_energy(prob.robot.data, ends, np.zeros_like(ends))
    assert np.all(en.kinetic == 0.0)  # at rest: exactly zero kinetic energy
    return float(en.potential[1] - en.potential[0])


# ------------------------------------------------------------------------------ design vector


def test_default_design_vector_layout():
    prob = problem()
    # m = 8 control points per crank, 2 fixed at each end (rest to rest): 4 free, 13 variables.
    assert prob.n_ctrl == 8
    assert prob.n_free == 4
    assert prob.n_var == 13
    np.testing.assert_array_equal(prob.rest_to_rest.fixed_mask, [1, 1, 0, 0, 0, 0, 1, 1])
    # Bounds: crank limits (Table 1, 45..135 deg) on every free point, then [1, 3] s on T.
    np.testing.assert_allclose(prob.lower[:-1], 45.0 * DEG, rtol=0, atol=1e-15)  # rounding
    np.testing.assert_allclose(prob.upper[:-1], 135.0 * DEG, rtol=0, atol=1e-15)  # rounding
    assert (prob.lower[-1], prob.upper[-1]) == (1.0, 3.0)
    assert prob.x_guess[-1] == 2.0
    za = problem(zero_acceleration=True)
    # zero_acceleration fixes 3 points per end: 2 free per crank, 7 variables.
    assert (za.n_free, za.n_var) == (2, 7)


def test_default_energy_measure_is_absolute():
    prob = TrajectoryProblem()
    assert prob.energy_measure is EnergyMeasure.ABSOLUTE
    assert prob.energy_unit == "J"
    assert ENERGY_UNITS[EnergyMeasure.MEAN_ABSOLUTE_POWER] == "W"


# ------------------------------------------------------------------------------ cost at guess


@pytest.mark.parametrize("measure", MEASURES, ids=lambda m: m.value)
@pytest.mark.parametrize("weights", [*PAPER_WEIGHTS, (2.0, 2.0)], ids=str)
def test_cost_of_guess_is_one(measure, weights):
    prob = problem(measure, weights)
    # Weights are normalised to sum to one: (2, 2) -> (0.5, 0.5).
    total = weights[0] + weights[1]
    assert prob.weights == pytest.approx(
        (weights[0] / total, weights[1] / total), rel=1e-15
    )  # rounding of one division
    ev = prob.evaluate(prob.x_guess)
    # E(guess) = E0 and T = T0 by construction: f = w1 + w2 = 1 up to rounding (1e-12).
    assert abs(ev.f[0] - 1.0) <= 1e-12
    assert ev.energy[0] == pytest.approx(prob.energy_guess, rel=1e-12)  # same computation
    assert ev.cv[0] == 0.0  # the guess is feasible: no violation at all


@pytest.mark.parametrize("measure", MEASURES, ids=lambda m: m.value)
def test_cost_of_guess_is_one_with_zero_acceleration(measure):
    prob = problem(measure, zero_acceleration=True)
    ev = prob.evaluate(prob.x_guess)
    assert abs(ev.f[0] - 1.0) <= 1e-12  # as above: E = E0 and T = T0 by construction


# ------------------------------------------------------------------------------ net energy


def test_net_energy_of_guess_is_potential_change():
    prob = problem(EnergyMeasure.NET)
    dv = potential_change(prob)
    assert dv > 0.0  # the move raises the platform
    ev = prob.evaluate(prob.x_guess, n_samples=801)
    # Work-energy theorem (docs/problem.md): E_net = Delta V for rest-to-rest; Simpson's error
    # at N = 801 is 1.2e-12 relative (measured), so 1e-6 relative is a safe bound.
    assert ev.energy[0] == pytest.approx(dv, rel=1e-6)


def test_net_energy_is_path_independent():
    prob = problem(EnergyMeasure.NET)
    dv = potential_change(prob)
    x = near_guess(prob, 16, seed=20240501)
    ev = prob.evaluate(x, n_samples=801)
    feasible = ev.feasible
    assert feasible.sum() >= 10  # at least 10 feasible random designs are checked
    assert np.unique(np.round(ev.time[feasible], 6)).size == feasible.sum()  # distinct T
    # Same value for every feasible path and T (work-energy theorem); Simpson at N = 801
    # measured <= 2.5e-11 relative for these designs, so 1e-6 relative is a safe bound.
    np.testing.assert_allclose(ev.energy[feasible], dv, rtol=1e-6, atol=0)


# ------------------------------------------------------------------------------ boundary values


@pytest.mark.parametrize("zero_acceleration", [False, True])
def test_rest_to_rest_boundary_conditions(zero_acceleration):
    prob = problem(zero_acceleration=zero_acceleration)
    x = uniform_designs(prob, 25, seed=7)
    s = prob.trajectory(x).sample(51)
    a_s, a_e = prob.task.start, prob.task.end
    # Clamped knots: alpha(0) = p_0, alpha(T) = p_{m-1} exactly; the derivatives at the ends
    # are sums of basis weights (O(100)) times equal control points, which cancel to rounding
    # (<= 1e-13 rad/s^j): 1e-12 absolute.
    np.testing.assert_allclose(s.alpha[:, 0], np.broadcast_to(a_s, (25, 3)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(s.alpha[:, -1], np.broadcast_to(a_e, (25, 3)), rtol=0, atol=1e-12)
    for k in (0, -1):
        np.testing.assert_allclose(s.alpha_dot[:, k], 0.0, rtol=0, atol=1e-12)
        if zero_acceleration:
            np.testing.assert_allclose(s.alpha_ddot[:, k], 0.0, rtol=0, atol=1e-12)
    if not zero_acceleration:
        # Without the extra condition the end accelerations are generally non-zero.
        assert np.abs(s.alpha_ddot[:, 0]).max() > 1e-3


# ------------------------------------------------------------------------------ quadrature


def _refinement_error(prob: TrajectoryProblem, x: np.ndarray, n: int) -> np.ndarray:
    e1 = prob.evaluate(x, n_samples=n).energy
    e2 = prob.evaluate(x, n_samples=2 * n - 1).energy
    return np.abs(e1 / e2 - 1.0)


@pytest.mark.parametrize("measure", SMOOTH_MEASURES, ids=lambda m: m.value)
def test_quadrature_converged_at_default_n_smooth(measure):
    prob = problem(measure)
    assert prob.n_samples == 101
    x = np.vstack([prob.x_guess, near_guess(prob, 4, seed=2024)])
    # Smooth integrand, Simpson O(h^4): measured <= 3.3e-7 relative at N = 101; spec 1e-4.
    assert _refinement_error(prob, x, 101).max() <= 1e-4


@pytest.mark.parametrize("measure", KINKED_MEASURES, ids=lambda m: m.value)
def test_quadrature_converged_kinked_measures(measure):
    prob = problem(measure)
    x = near_guess(prob, 4, seed=2024)
    # The guess is converged to 1e-4 at the default N = 101 (measured 1.4e-5).
    assert _refinement_error(prob, prob.x_guess, 101).max() <= 1e-4
    # Random trajectories are not at N = 101 (kinks: O(h^2); these four: 1.6e-4 absolute,
    # 1.1e-4 positive; see SMOOTH_MEASURES above and docs/problem.md); they pass the 1e-4
    # spec at N = 201 (these four: 3.2e-5; <= 6.1e-5 over 200 random trajectories).
    assert _refinement_error(prob, x, 201).max() <= 1e-4


def test_kinked_measures_converge_at_second_order():
    prob = problem(EnergyMeasure.ABSOLUTE)
    x = near_guess(prob, 64, seed=99)
    r101 = np.median(_refinement_error(prob, x, 101))
    r201 = np.median(_refinement_error(prob, x, 201))
    # Halving h divides an O(h^2) error by ~4 (an O(h^4) one by ~16). Per trajectory the
    # ratio is noisy (kink positions relative to the grid: measured 0.3..30), the median over
    # 64 trajectories is not (measured 3.7..4.7 for four seeds): accept 2.5..8.
    assert 2.5 < r101 / r201 < 8.0


# ------------------------------------------------------------------------------ measures


def test_mean_absolute_power_is_absolute_over_time():
    p_abs = problem(EnergyMeasure.ABSOLUTE)
    p_mean = problem(EnergyMeasure.MEAN_ABSOLUTE_POWER)
    x = np.vstack([p_abs.x_guess, near_guess(p_abs, 6, seed=3)])
    e_abs = p_abs.evaluate(x).energy
    e_mean = p_mean.evaluate(x).energy
    # Same quadrature, then one division by T: equal to rounding (1e-14 relative).
    np.testing.assert_allclose(e_mean, e_abs / x[:, -1], rtol=1e-14, atol=0)
    assert p_mean.energy_guess == pytest.approx(p_abs.energy_guess / 2.0, rel=1e-14)


def test_measures_are_ordered():
    x = np.vstack([problem().x_guess, near_guess(problem(), 6, seed=5)])
    e = {m: problem(m).evaluate(x).energy for m in MEASURES}
    # Pointwise |p| >= max(p, 0) >= p, so the integrals are ordered up to rounding (1e-12).
    tol = 1e-12
    assert np.all(e[EnergyMeasure.ABSOLUTE] >= e[EnergyMeasure.POSITIVE] - tol)
    assert np.all(e[EnergyMeasure.POSITIVE] >= e[EnergyMeasure.NET] - tol)
    # positive - negative parts: 2 * positive - absolute = net (linearity of the rule, 1e-12).
    np.testing.assert_allclose(
        2 * e[EnergyMeasure.POSITIVE] - e[EnergyMeasure.ABSOLUTE],
        e[EnergyMeasure.NET],
        rtol=0,
        atol=1e-12,
    )


# ------------------------------------------------------------------------------ batching


@pytest.mark.parametrize("measure", MEASURES, ids=lambda m: m.value)
def test_batched_equals_elementwise(measure):
    prob = problem(measure)
    # 90 designs x 101 samples > 8192: the kernel splits the batch into chunks (threads).
    x = np.vstack([prob.x_guess, near_guess(prob, 45, seed=11), uniform_designs(prob, 44, 12)])
    batch = prob.evaluate(x)
    for i, xi in enumerate(x):
        one = prob.evaluate(xi)
        # Element-wise arithmetic in both cases; only summation order may differ (1e-12).
        np.testing.assert_allclose(batch.f[i], one.f[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.energy[i], one.energy[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.violation[i], one.violation[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.cv[i], one.cv[0], rtol=0, atol=1e-12)


# ------------------------------------------------------------------------------ bad individuals


def _evaluate_strict(prob: TrajectoryProblem, x: np.ndarray):
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        ev = prob.evaluate(x)
        g = prob.sample_constraints(x)
    for arr in (ev.f, ev.energy, ev.cv, ev.violation, ev.peak_torque, g):
        assert np.all(np.isfinite(arr))
    return ev, g


def test_population_with_bad_individuals():
    prob = problem(EnergyMeasure.MEAN_ABSOLUTE_POWER)
    good = near_guess(prob, 3, seed=1, sigma=0.01)
    # (a) a control point at 20 deg, outside [45, 135] deg: the spline leaves the crank range.
    out_of_bounds = prob.x_guess.copy()
    out_of_bounds[1] = 20.0 * DEG
    # (b) crank 1 low and crank 2 high: the platform tilts and strokes exceed 50 mm.
    strokes = set_crank(set_crank(prob.x_guess, prob, 0, 45.0 * DEG), prob, 1, 135.0 * DEG)
    x = np.vstack([good[:2], out_of_bounds, good[2], strokes])
    bad = np.array([False, False, True, False, True])
    ev, _ = _evaluate_strict(prob, x)
    np.testing.assert_array_equal(ev.cv > 0.0, bad)
    assert ev.violation[2, COL["alpha"]] > 0.0
    assert ev.violation[2, COL["stroke"]] == 0.0
    assert ev.violation[4, COL["stroke"]] > 0.0
    assert ev.violation[4, COL["alpha"]] == 0.0  # within the bounds: convex hull
    np.testing.assert_array_equal(ev.violation[~bad], 0.0)
    # The alpha violation is the depth below 45 deg: min of the sampled spline (1e-12 rad).
    depth = 45.0 * DEG - prob.trajectory(out_of_bounds).sample(prob.n_samples).alpha.min()
    assert ev.violation[2, COL["alpha"]] == pytest.approx(depth, abs=1e-12)
    # Normalisation: cv = alpha violation / (alpha_max - alpha_min) (rounding, 1e-14).
    assert ev.cv[2] == pytest.approx(depth / (90.0 * DEG), rel=1e-12)
    assert ev.cv[4] == pytest.approx(ev.violation[4, COL["stroke"]] / 0.1, rel=1e-12)


def test_unassemblable_individuals():
    rob = robot_from_config(
        {
            "geometry": {
                "crank_mm": 200.0,
                "follower_mm": 200.0,
                "platform_radius_mm": 50.0,
                "base_radius_mm": 50.0,
            }
        }
    )
    task = Task.from_degrees((88.0, 90.0, 92.0), (92.0, 90.0, 88.0))
    prob = TrajectoryProblem(robot=rob, task=task)
    # With b = 200 mm and r_p = 50 mm the platform only assembles for alpha near 90 deg:
    # every free point at 45 deg leaves the assembly region for most of the motion.
    far = np.full(prob.n_var, 45.0 * DEG)
    far[-1] = 2.0
    x = np.vstack([prob.x_guess, far, prob.x_guess])
    ev, g = _evaluate_strict(prob, x)
    np.testing.assert_array_equal(ev.cv > 0.0, [False, True, False])
    assert 0.0 < ev.violation[1, COL["assembly"]] < 1.0  # a fraction of the samples
    # Unassembled samples contribute no energy, strokes 0 and a Hadamard ratio of 1: only
    # the assembly column reports them.
    assert ev.violation[1, COL["stroke"]] == 0.0
    assert ev.violation[1, COL["singularity"]] == 0.0
    # ... and sample_constraints gives +1 there.
    assert g[1].max() == 1.0
    assert g[0].max() <= 0.0


# ------------------------------------------------------------------------------ torque, rates


def test_torque_limits_tight_and_loose():
    base = problem(EnergyMeasure.ABSOLUTE)
    x = base.x_guess
    x[-1] = 1.0  # faster than the guess: the peak rises above the holding torque
    hold = float(np.abs(base.holding_torque()).max())
    peak = float(base.evaluate(x).peak_torque.max())
    assert peak > 1.05 * hold  # measured 0.2485 vs 0.2282 N m
    b = 0.5 * (hold + peak)  # above every holding torque, below the peak
    tight = Limits(torque_min=np.full(3, -b), torque_max=np.full(3, b))
    loose = Limits(torque_min=np.full(3, -10 * peak), torque_max=np.full(3, 10 * peak))
    for lim, violated in ((tight, True), (loose, False)):
        prob = TrajectoryProblem(robot=base.robot, task=base.task, limits=lim)
        ev = prob.evaluate(x)
        if violated:
            # Symmetric bound b: violation = max |tau| - b (N m), exact up to rounding.
            assert ev.violation[0, COL["torque"]] == pytest.approx(peak - b, rel=1e-12)
            assert ev.cv[0] == pytest.approx((peak - b) / b, rel=1e-12)  # normalised by b
        else:
            assert ev.violation[0, COL["torque"]] == 0.0
            assert ev.cv[0] == 0.0


@pytest.mark.parametrize("side", ["max", "min"])
def test_torque_limit_below_holding_torque_is_refused(side):
    """A limit below the torque that holds an endpoint at rest: refused before any search.

    Holding torques of the paper's move (inverse dynamics at rest): start (0.1775, 0.2282,
    0.0616) N m, end (0, -0.1775, -0.0616) N m.
    """
    base = problem()
    hold = base.holding_torque()
    if side == "max":
        lim = Limits(torque_max=np.array([1.0, 0.9 * hold[0, 1], 1.0]))
        pattern = r"crank 2 needs 0\.228173 N m to hold the pose at the start, above"
    else:
        lim = Limits(torque_min=np.array([-1.0, 0.9 * hold[1, 1], -1.0]))
        pattern = r"crank 2 needs -0\.177487 N m to hold the pose at the end, below"
    with pytest.raises(ParapathInputError, match=pattern):
        TrajectoryProblem(robot=base.robot, task=base.task, limits=lim)
    # Just above the holding torques: accepted.
    ok = Limits(torque_min=hold.min(axis=0) - 1e-9, torque_max=hold.max(axis=0) + 1e-9)
    TrajectoryProblem(robot=base.robot, task=base.task, limits=ok)


def test_start_equal_to_end_is_refused():
    task = Task.from_degrees((60.0, 50.0, 80.0), (60.0, 50.0, 80.0))
    with pytest.raises(ParapathInputError, match="same configuration"):
        TrajectoryProblem(task=task)


def test_singular_endpoint_is_refused():
    """min_singularity above the endpoints' Hadamard ratio (0.707 at the paper's start)."""
    with pytest.raises(ParapathInputError, match="too close to a singular pose"):
        TrajectoryProblem(limits=Limits(min_singularity=0.75))


@pytest.mark.parametrize(
    ("name", "attr", "column"),
    [
        ("velocity_max", "alpha_dot", "velocity"),
        ("acceleration_max", "alpha_ddot", "acceleration"),
        ("jerk_max", "alpha_dddot", "jerk"),
    ],
)
def test_rate_limits_tight_and_loose(name, attr, column):
    base = problem()
    x = np.vstack([base.x_guess, near_guess(base, 3, seed=21)])
    samples = base.trajectory(x).sample(base.n_samples)
    peak = np.abs(getattr(samples, attr)).max(axis=(1, 2))  # (P,), rad/s^j
    bound_tight = 0.5 * float(peak.min())
    for bound, violated in ((bound_tight, True), (10.0 * float(peak.max()), False)):
        prob = TrajectoryProblem(robot=base.robot, task=base.task, limits=Limits(**{name: bound}))
        ev = prob.evaluate(x)
        col = ev.violation[:, COL[column]]
        if violated:
            # violation = max |d^j alpha / dt^j| - bound on the same grid (rounding, 1e-12).
            np.testing.assert_allclose(col, peak - bound, rtol=1e-12, atol=0)
            np.testing.assert_allclose(ev.cv, (peak - bound) / bound, rtol=1e-12, atol=0)
        else:
            np.testing.assert_array_equal(col, 0.0)
            np.testing.assert_array_equal(ev.cv, 0.0)


def test_sample_constraints_consistent_with_evaluate():
    base = problem()
    # +-0.25 N m splits this population: peak |tau| ranges over 0.22..0.56 N m.
    lim = Limits(torque_min=np.full(3, -0.25), torque_max=np.full(3, 0.25))
    prob = TrajectoryProblem(robot=base.robot, task=base.task, limits=lim)
    # Strokes beyond 50 mm need one crank low and another high (see the bad-population test).
    tilted = [
        set_crank(set_crank(prob.x_guess, prob, i, 45.0 * DEG), prob, j, 135.0 * DEG)
        for i in range(3)
        for j in range(3)
        if i != j
    ]
    x = np.vstack(
        [near_guess(prob, 27, seed=31, sigma=0.1), uniform_designs(prob, 27, 32), *tilted]
    )
    ev = prob.evaluate(x)
    g = prob.sample_constraints(x)
    n = prob.n_samples
    # Layout: stroke lower and upper (3 N each), singularity (N), torque max and min (3 N each).
    assert g.shape == (60, 13 * n)
    g_stroke, g_sing, g_torque = g[:, : 6 * n], g[:, 6 * n : 7 * n], g[:, 7 * n :]
    assembled = ev.violation[:, COL["assembly"]] == 0.0
    stroke_ok = ev.violation[:, COL["stroke"]] == 0.0
    torque_ok = ev.violation[:, COL["torque"]] == 0.0
    sing_ok = ev.violation[:, COL["singularity"]] == 0.0
    # Both outcomes occur, so the comparison below is meaningful.
    assert stroke_ok.any() and not stroke_ok.all()
    assert torque_ok.any() and not torque_ok.all()
    # g <= 0 exactly where evaluate reports no violation (same samples, same comparisons).
    np.testing.assert_array_equal((g_stroke <= 0).all(axis=1), stroke_ok & assembled)
    np.testing.assert_array_equal((g_torque <= 0).all(axis=1), torque_ok)
    np.testing.assert_array_equal((g_sing <= 0).all(axis=1), sing_ok & assembled)
    np.testing.assert_array_equal((g <= 0).all(axis=1), ev.feasible)


# ------------------------------------------------------------------------------ Task


def test_task_from_positions_reproduces_positions():
    rob = default_robot()
    geo = rob.geometry
    starts = np.radians([[60.0, 50.0, 80.0], [80.0, 75.0, 70.0]])
    ends = np.radians([[90.0, 120.0, 100.0], [100.0, 95.0, 110.0]])
    for a0, a1 in zip(starts, ends, strict=True):
        p0 = forward_kinematics(geo, a0).position
        p1 = forward_kinematics(geo, a1).position
        task = Task.from_positions(rob, p0, p1)
        # Newton to 1e-12 m inside the inverse kinematics; spec 1e-9 m.
        np.testing.assert_allclose(
            forward_kinematics(geo, task.start).position, p0, rtol=0, atol=1e-9
        )
        np.testing.assert_allclose(
            forward_kinematics(geo, task.end).position, p1, rtol=0, atol=1e-9
        )
        prob = TrajectoryProblem(robot=rob, task=task)  # a valid problem
        assert prob.evaluate(prob.x_guess).f[0] == pytest.approx(1.0, abs=1e-12)


def test_task_rejects_non_finite():
    from parapath.core.errors import ParapathInputError

    with pytest.raises(ParapathInputError):
        Task(np.array([1.0, np.nan, 1.0]), np.ones(3))


# ------------------------------------------------------------------------------ known src bugs


def test_zero_torque_bound_gives_finite_cv():
    """A zero bound on one crank (allowed where the holding torque is <= 0): finite cv.

    Crank 3 holds -0.0616 N m at the end and +0.0616 at the start, so only a zero lower
    bound on crank 1 (holding 0 at the end, +0.18 at the start) fits: [0, 1] N m.
    """
    base = problem()
    lim = Limits(torque_min=np.array([0.0, -1.0, -1.0]), torque_max=np.ones(3))
    prob = TrajectoryProblem(robot=base.robot, task=base.task, limits=lim)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        ev = prob.evaluate(prob.x_guess)
        g = prob.sample_constraints(prob.x_guess)
    assert np.isfinite(ev.cv).all()
    assert np.isfinite(g).all()


def test_energy_converged_at_reference_optima():
    """At the six reference optima, N = 101 and N = 201 samples agree to 1e-4 (relative).

    Source of the optima: tests/reference_optima.json (benchmarks/reference_optima.py).
    Measured agreement is <= 1.4e-5; the tolerance 1e-4 is the issue's criterion.
    """
    import json
    from pathlib import Path

    from parapath.config import paper_problem

    ref = json.loads((Path(__file__).parent / "reference_optima.json").read_text())["cases"]
    for key, case in ref.items():
        measure, w = key.split("/")
        weights = tuple(float(v) for v in w.split(","))
        problem = paper_problem(weights, measure)
        x = np.asarray(case["x"])
        e101 = problem.evaluate(x, n_samples=101).energy[0]
        e201 = problem.evaluate(x, n_samples=201).energy[0]
        assert abs(e101 / e201 - 1.0) <= 1e-4, (key, e101, e201)
