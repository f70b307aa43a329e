"""Continuous-time guarantee (issue 9): dense checks, refinement, grids that follow the spline.

Sources of the numbers: the regression cases are the ones measured in issue 9 before the fix
(f = 0.665 reported against 0.9996 true at n_ctrl = 50; torque 1.0007x its limit at the
defaults in the minimum-time case); tolerances are the issue's (1e-6 of each limit, 1e-6
relative on the cost) unless a comment says otherwise.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import parapath as pp
from parapath.config import problem_from_config
from parapath.core.errors import ParapathInputError
from parapath.problem import (
    DENSE_RTOL,
    Limits,
    LimitSeries,
    TrajectoryProblem,
    dense_grid_size,
    hotspots,
    peak_windows,
    summarise_limits,
    zoom_grid,
)
from parapath.reporting.outputs import result_to_dict

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

#: The minimum-time case of the time-optimal study (shared/reference/time-optimal-study.md).
L_STUDY = np.array([0.23, 0.30, 0.08])


def min_time_config(n_ctrl: int = 8) -> dict:
    return {
        "objective": {"weights": [0, 1]},
        "time": {"min_s": 0.1, "max_s": 3.0},
        "limits": {"torque_max_nm": L_STUDY.tolist(), "torque_min_nm": (-L_STUDY).tolist()},
        "trajectory": {"n_ctrl": n_ctrl},
    }


def torque_ratio_at(result, rate_hz: float) -> np.ndarray:
    """max |tau_k| / L_k on a uniform grid of the given rate (independent of the check)."""
    problem = result.problem
    n = math.ceil(rate_hz * result.time) + 1
    n += n % 2 == 0
    tau = problem.states(result.x, n)["tau"]
    return np.abs(tau).max(axis=0) / L_STUDY


# ----------------------------------------------------------------------------- grids


@pytest.mark.parametrize("duration", [0.1, 0.3459, 1.0, 2.5, 3.0])
@pytest.mark.parametrize("n_spans", [1, 4, 12, 46])
def test_dense_grid_size_rules(duration, n_spans):
    n = dense_grid_size(duration, n_spans)
    intervals = n - 1
    assert intervals % n_spans == 0  # every knot is a sample
    assert intervals % 4 == 0  # Simpson on the grid and on every other sample
    assert intervals / duration >= 1000.0 - 1e-9
    assert intervals / n_spans >= 32
    # the smallest such grid: one step of lcm(n_spans, 4) less breaks a rule
    step = math.lcm(n_spans, 4)
    smaller = intervals - step
    assert smaller < 1000.0 * duration - 1e-9 or smaller < 32 * n_spans


def test_quadrature_grid_follows_n_ctrl():
    """25 samples per knot span by default: 101 at n_ctrl = 8 (the paper preset)."""
    sizes = {m: problem_from_config({"trajectory": {"n_ctrl": m}})[0].n_samples for m in (8, 9)}
    assert sizes == {8: 101, 9: 131}  # 4 x 25 + 1; 5 spans x 26 (even intervals) + 1
    assert TrajectoryProblem(n_ctrl=50).n_samples == 46 * 25 + 1
    assert TrajectoryProblem(n_ctrl=100).n_samples == 96 * 25 + 1


def test_too_few_samples_for_the_spline_is_refused():
    with pytest.raises(ParapathInputError, match=r"n_samples = 101 .* odd integer >= 369"):
        problem_from_config({"trajectory": {"n_ctrl": 50, "n_samples": 101}})
    with pytest.raises(ParapathInputError, match=r"samples_per_span = 4 .*\[8, 1000\]"):
        TrajectoryProblem(samples_per_span=4)


# ------------------------------------------------------------------ the check itself


def test_zoom_finds_the_peak_between_samples():
    """A parabola peaking between two grid samples: the zoom finds it to (h / 16)^2."""
    n = 101
    u = np.linspace(0.0, 1.0, n)
    u0 = 0.4137  # between samples 41 and 42
    curv = 50.0

    def series(uu):
        v = 1.0 + 1e-4 - curv * (uu - u0) ** 2  # continuous peak 1 + 1e-4 at u0
        return [LimitSeries("x", "1", v[None, None, :], np.array([1.0]), True, 1.0)]

    ok = np.ones((1, n), bool)
    grid = summarise_limits(series(u), ok, u[None])[0]["x"]
    assert grid.ratio < 1.0 + 1e-4 - 1e-5  # the samples miss the top (measured 1.0000608)
    (win,) = peak_windows(series(u), ok)
    uz = zoom_grid(win, n)
    okz = np.ones((1, uz.size), bool)
    zoomed = summarise_limits(series(uz.ravel()), okz, uz.reshape(1, -1))[0]["x"]
    h = 1.0 / (n - 1)
    assert zoomed.ratio == pytest.approx(1.0 + 1e-4, abs=curv * (h / 32) ** 2)
    spots = hotspots(series(uz.ravel()), okz, uz)
    assert len(spots) == 1 and abs(spots[0] - u0) <= h / 32


def test_dense_check_catches_a_peak_between_samples():
    """A velocity limit equal to the sampled maximum: feasible on the samples, not between.

    The design is a seeded perturbation of the guess (its velocity peaks off the grid).
    """
    base = TrajectoryProblem()
    rng = np.random.default_rng(3)
    x = base.x_guess
    x[:-1] += rng.normal(0.0, 0.05, x.size - 1)
    x[-1] = 1.3
    x = np.clip(x, base.lower, base.upper)
    peak_on_grid = float(np.abs(base.trajectory(x).sample(base.n_samples).alpha_dot).max())
    prob = TrajectoryProblem(limits=Limits(velocity_max=peak_on_grid))
    assert prob.evaluate(x).cv[0] == 0.0
    check = prob.dense_check(x)
    assert not check.passed
    vel = check.limits["velocity"]
    # The continuous peak, from the spline itself (scipy BSpline, 200001 samples).
    t = np.linspace(0.0, x[-1], 200001)
    true_peak = float(np.abs(prob.trajectory(x)[0].evaluate(t, derivative=1)).max())
    assert true_peak > peak_on_grid * (1.0 + 10 * DENSE_RTOL)
    assert vel.worst == pytest.approx(true_peak, rel=1e-8)  # zoom: 16x the dense rate
    # The refined problem imposes the limit where the check found the peak.
    refined = prob.refined(check.hotspots)
    assert len(refined.constraint_points) >= 1
    assert refined.evaluate(x).cv[0] > 0.0
    # Same design meaning: the quadrature (f, E0) is unchanged by constraint points.
    assert refined.energy_guess == prob.energy_guess
    assert refined.evaluate(x).f[0] == prob.evaluate(x).f[0]


def test_dense_cost_is_the_true_cost_at_an_optimum():
    """f on the dense grid against 8x finer: within 1e-6 (measured <= 1e-7 at the optima)."""
    prob = pp.paper_problem((0.5, 0.5))
    r = pp.minimize(prob, "hybrid", seed=0)
    n = r.dense_check.n_samples
    fine = prob.evaluate(r.x, n_samples=8 * (n - 1) + 1).f[0]
    assert r.f == r.dense_check.f
    assert abs(fine - r.f) <= 1e-6 * r.f
    assert r.dense_check.f_error <= 1e-6 * r.f
    # The optimiser's own grid is within 1e-4 of it (measured 3.6e-6).
    assert r.dense_check.f_relative_difference <= 1e-4


# ------------------------------------------------------------------ regression cases


def test_many_control_points_report_the_true_cost():
    """Issue 9: n_ctrl = 50 with the default grid reported f = 0.665, true 0.9996.

    Now the grid has 1151 samples; a budget-limited SLSQP run reports its dense cost, which
    a 4x finer grid confirms (measured 6.6e-7 relative; tolerance 1e-5).
    """
    prob = problem_from_config({"trajectory": {"n_ctrl": 50}})[0]
    r = pp.minimize(prob, "slsqp", seed=0, budget=1500)
    n = r.dense_check.n_samples
    fine = prob.evaluate(r.x, n_samples=4 * (n - 1) + 1).f[0]
    assert abs(fine - r.f) <= 1e-5 * r.f
    assert r.dense_check.f_relative_difference <= 1e-3  # measured 1.4e-6
    # Better than the guess (1.0) and far from the aliased 0.665: with the exact derivatives
    # the budget reaches f ~ 0.82 (measured 0.8207; the converged n_ctrl 50 optimum is about
    # 0.806, docs/optimizers.md section 2.1).
    assert 0.8 < r.f < 1.0


def test_min_time_under_torque_limits_holds_between_samples():
    """Issue 9: the torque peak sat between samples, 1.0007x the limit at the defaults.

    The refinement needs several rounds here (measured 5), and the result holds on a
    20 kHz grid to the issue's 1e-6.
    """
    prob = problem_from_config(min_time_config(8))[0]
    r = pp.minimize(prob, "hybrid", seed=0)
    ct = r.settings["continuous_time"]
    assert ct["worst_ratio"][0] > 1.0 + 1e-4  # what the optimiser alone returns
    assert ct["rounds"] >= 1 and ct["passed"]
    assert r.feasible and r.dense_check.passed
    assert np.all(torque_ratio_at(r, 20000.0) <= 1.0 + DENSE_RTOL)
    # T above TOPP-RA's time-optimal retiming of the straight-line guess path (0.3466 s,
    # shared/reference/time-optimal-study.md): n_ctrl = 8 cannot beat it.
    assert r.time > 0.3466


def test_torque_limits_example_holds_jerk_at_1khz():
    """Issue 9: examples/torque_limits.toml at n_ctrl = 20 broke the jerk limit by 2.6 %
    in the 1 kHz file while reported feasible."""
    cfg = tomllib.loads((EXAMPLES / "torque_limits.toml").read_text())
    cfg["trajectory"] = {"n_ctrl": 20}
    prob = problem_from_config(cfg)[0]
    # Unbudgeted, this solve is feasible after 2632 evaluations (exact derivatives, measured
    # 2026-12-21); 2000 ended 2.5e-6 outside the torque limit.
    r = pp.minimize(prob, "slsqp", seed=0, budget=4000)
    assert r.feasible
    s = r.trajectory.sample(int(1000 * r.time) + 1)
    jerk_max = prob.limits.jerk_max
    assert float(np.abs(s.alpha_dddot).max()) <= jerk_max * (1.0 + DENSE_RTOL)
    assert float(np.abs(s.alpha_dot).max()) <= prob.limits.velocity_max * (1.0 + DENSE_RTOL)


@pytest.mark.parametrize(
    ("method", "options"),
    [
        ("hybrid", None),
        ("slsqp", None),
        ("gaot", {"pop_size": 30, "generations": 15}),
        ("ga", {"pop_size": 30, "generations": 15}),
        ("de", {"pop_size": 30, "generations": 15}),
        ("cmaes", {"generations": 30}),
    ],
)
def test_every_method_is_dense_checked(method, options):
    prob = problem_from_config(min_time_config(8))[0]
    r = pp.minimize(prob, method, seed=0, options=options)
    assert r.dense_check is not None
    assert r.feasible == r.dense_check.passed
    assert r.feasible, r.message
    assert np.all(torque_ratio_at(r, 20000.0) <= 1.0 + DENSE_RTOL)
    assert r.f == r.dense_check.f


def test_budget_too_small_for_the_refinement_is_reported():
    prob = problem_from_config(min_time_config(8))[0]
    # The run alone needs 152 evaluations with the exact derivatives (~850 before them).
    r = pp.minimize(prob, "hybrid", seed=0, budget=100)
    assert not r.dense_check.passed
    assert not r.feasible
    assert "dense check failed: torque" in r.message


def test_result_json_records_the_dense_check():
    prob = problem_from_config(min_time_config(8))[0]
    r = pp.minimize(prob, "hybrid", seed=0)
    rec = result_to_dict(r)
    dense = rec["dense_check"]
    assert rec["result"]["feasible"] is True and dense["passed"] is True
    assert dense["grid"]["n_samples"] == prob.dense_samples(r.time)
    assert dense["grid"]["rate_hz"] >= 1000.0
    assert set(dense["limits"]) >= {"torque_max", "torque_min", "stroke_max", "singularity"}
    assert max(v["ratio"] for v in dense["limits"].values()) <= 1.0 + DENSE_RTOL
    assert dense["f"] == rec["result"]["f"]
    assert rec["run"]["settings"]["continuous_time"]["rounds"] >= 1
