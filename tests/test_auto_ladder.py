"""The automatic refinement ladder of minimum time at default settings (issue 24, item 5).

One solve of benchmarks/bench_time_optimal.py's case 2/1.2x (from the home pose, torque
limits 1.2x the peak of the T = 1 s guess): no n_ctrl given, weights (0, 1), so
``minimize`` refines 8 -> 12 -> 28 control points (4, 8, 24 spans: nested) on a grid of
``AUTO_SAMPLES_PER_SPAN`` samples per span, with the continuous-time check at the last
level. The T targets against TOPP-RA are checked by the benchmark (toppra is not a test
dependency); here the structure of the ladder and the guarantees that do not need it.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import parapath as pp
from parapath.optimizers.api import AUTO_SAMPLES_PER_SPAN, REFINE_RTOL
from parapath.problem.dense import DENSE_RTOL

MOVE_DEG = ((90.0, 90.0, 90.0), (60.0, 110.0, 75.0))  # bench_time_optimal.py, move 2
LEVEL = 1.2  # limit = LEVEL x peak |tau| of the T = 1 s guess
ROBOT = pp.default_robot()  # shipped CaPaMan masses, as in the benchmark


def _problem(limit: np.ndarray | None) -> pp.TrajectoryProblem:
    lim = pp.Limits(
        time_min=0.1,
        time_max=3.0,
        torque_min=None if limit is None else -limit,
        torque_max=limit,
    )
    task = pp.Task.from_degrees(*MOVE_DEG)
    return pp.TrajectoryProblem(
        robot=ROBOT, task=task, weights=(0.0, 1.0), limits=lim, time_guess=1.0
    )


@pytest.fixture(scope="module")
def solved():
    guess = _problem(None)
    s = guess.trajectory(guess.x_guess[None])[0].sample(20_001)  # the straight line, T = 1 s
    tau = pp.inverse_dynamics(ROBOT, s.alpha, s.alpha_dot, s.alpha_ddot).tau
    limit = LEVEL * np.abs(tau).max(axis=0)
    problem = _problem(limit)
    assert problem.auto_refine
    return problem, limit, pp.minimize(problem, "hybrid", seed=0)


def test_ladder_is_nested_and_never_worse(solved):
    _, _, r = solved
    levels = r.settings["refinement"]["levels"]
    counts = [lv["n_ctrl"] for lv in levels]
    assert counts[0] == 8 and counts == sorted(counts) and counts[-1] <= 28
    assert all((b - 4) % (a - 4) == 0 for a, b in itertools.pairwise(counts))  # nested
    # each level starts from the coarser optimum carried over exactly: f cannot rise by
    # more than the quadrature difference of the finer grid (T is the cost: none)
    assert all(b["f"] <= a["f"] * (1.0 + 1e-12) for a, b in itertools.pairwise(levels))
    # the ladder went on only while T improved by more than REFINE_RTOL
    for a, b in itertools.pairwise(levels[:-1]):
        assert b["f"] < a["f"] * (1.0 - REFINE_RTOL)
    assert r.problem.n_ctrl == counts[-1]


def test_finer_levels_use_the_coarse_grid(solved):
    problem, _, r = solved
    assert problem.samples_per_span > AUTO_SAMPLES_PER_SPAN  # the default grid (25)
    assert r.problem.samples_per_span == AUTO_SAMPLES_PER_SPAN
    assert r.problem.n_samples == AUTO_SAMPLES_PER_SPAN * r.problem.n_spans + 1


def test_limits_hold_in_continuous_time(solved):
    _, limit, r = solved
    assert r.feasible and r.dense_check.passed
    assert r.settings["continuous_time"]["passed"]
    # an independent check on a 20 kHz grid, as the benchmark does
    s = r.trajectory.sample(int(np.ceil(r.time * 20_000.0)) + 1)
    tau = pp.inverse_dynamics(ROBOT, s.alpha, s.alpha_dot, s.alpha_ddot).tau
    # the target, 1 + 1e-6 of the limit (= DENSE_RTOL, what the dense check
    # admits on its own grid); measured 1.0000006 here (2026-12-21)
    assert np.all(np.abs(tau).max(axis=0) <= limit * (1.0 + DENSE_RTOL))


def test_shorter_than_at_the_fixed_default(solved):
    problem, _, r = solved
    fixed = pp.minimize(problem.at_n_ctrl(8), "hybrid", seed=0)  # n_ctrl given: no ladder
    assert "refinement" not in fixed.settings
    # measured T 0.302504 s at 28 against 0.314281 s at 8 (2026-12-21): 3.7 % shorter
    assert r.time < fixed.time * (1.0 - 0.01)
