"""Tests for parapath.core.validation and the Python API's input checks (issue 10, item 4).

Every case raises :class:`ParapathInputError` (a ValueError) with a one-line message, never
a raw ValueError/OverflowError/TypeError/ZeroDivisionError, a silent truncation or a
silently dropped option.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import parapath as pp
from parapath.config import paper_problem, problem_from_config
from parapath.core import validation as v
from parapath.core.errors import ParapathInputError


@pytest.fixture(scope="module")
def problem():
    return paper_problem()


def raises(pattern: str):
    return pytest.raises(ParapathInputError, match=pattern)


def test_input_error_is_a_value_error():
    assert issubclass(ParapathInputError, ValueError)


# ---------------------------------------------------------------------------- scalars


@pytest.mark.parametrize("value", [True, 11.5, "3", 3 + 0j, None, np.float64(3.0)])
def test_check_int_refuses_non_integers(value):
    with raises("must be an integer"):
        v.check_int("n", value, 0, 10)


def test_check_int_accepts_numpy_integers_and_names_the_range():
    assert v.check_int("n", np.int64(7), 0, 10) == 7
    assert type(v.check_int("n", np.int32(7), 0, 10)) is int
    with raises(r"n = 11 is outside the allowed range \[0, 10\] \(why\)"):
        v.check_int("n", 11, 0, 10, "why")


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, 10**400, "1", 1j, False])
def test_check_real_refuses(value):
    with raises("must be|too large"):
        v.check_real("x", value)


@pytest.mark.parametrize("budget", ["ten", math.nan, math.inf, 0, -1, 2.5, True, 10**10, 10**30])
def test_minimize_budget(problem, budget):
    # minimize(budget="ten"/nan/inf) used to raise a raw ValueError/OverflowError.
    with raises("budget"):
        pp.minimize(problem, "slsqp", budget=budget)


@pytest.mark.parametrize("seed", [-1, 2**32, 1.5, "0", True, None])
def test_minimize_and_pareto_seed(problem, seed):
    with raises("seed"):
        pp.minimize(problem, "slsqp", seed=seed, budget=10)
    with raises("seed"):
        pp.pareto(problem, seed=seed, pop_size=4, generations=1)


# ---------------------------------------------------------------------------- options


@pytest.mark.parametrize(
    ("method", "options", "pattern"),
    [
        ("gaot", {"popsize": 10}, "'popsize' is not used by method 'gaot'; it takes: "),
        ("hybrid", {"pop_size": 10}, "not used by method 'hybrid'; it takes: global_"),
        ("slsqp", {"generations": 3}, "it takes: max_iter, refine, smoothing"),
        ("gaot", {"pop_size": 0}, r"outside the allowed range \[4, 10000\]"),
        ("cmaes", {"pop_size": 1}, r"outside the allowed range \[4, 10000\]"),
        ("gaot", {"pop_size": "80"}, "must be an integer"),
        ("de", {"generations": 10**9}, r"\[1, 100000\]"),
        ("slsqp", {"max_iter": 0}, "max_iter"),
        ("slsqp", {"smoothing": []}, "non-empty"),
        ("slsqp", {"smoothing": [(0.1,)]}, "pairs"),
        ("hybrid", {"smoothing": [(math.nan, 5)]}, "finite"),
        ("hybrid", {"smoothing": "fast"}, "non-empty list"),
        ("gaot", ["pop_size"], "must be a dict"),
    ],
)
def test_minimize_options_are_checked(problem, method, options, pattern):
    # Unknown keys were dropped silently; bad values gave ZeroDivisionError/TypeError.
    with raises(pattern):
        pp.minimize(problem, method, options=options, budget=10)


def test_check_options_returns_canonical_values():
    assert v.check_options("hybrid", {"smoothing": [[0.03, 25], (0.0, np.int64(5))]}) == {
        "smoothing": ((0.03, 25), (0.0, 5))
    }
    assert v.check_options("gaot", None) == {}
    assert set(v.METHOD_OPTIONS) == set(pp.optimizers.METHODS)


# ----------------------------------------------------------------------------- pareto


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"pop_size": 2}, "pop_size"),
        ({"pop_size": 4.5}, "pop_size"),
        ({"pop_size": 10**6}, "pop_size"),
        ({"generations": 0}, "generations"),
        ({"seeds_x": np.ones((2, 3))}, r"seeds_x has shape \(2, 3\)"),
        ({"seeds_x": "x"}, "seeds_x"),
        ({"seeds_x": np.full((1, 13), np.nan)}, "non-finite"),
        ({"seeds_x": np.ones((1, 13)) * 1j}, "complex"),
    ],
)
def test_pareto_inputs(problem, kwargs, pattern):
    args = {"pop_size": 4, "generations": 1} | kwargs
    with raises(pattern):
        pp.pareto(problem, **args)


# --------------------------------------------------------------------------- evaluate


def test_evaluate_refuses_complex_input(problem):
    # The imaginary part used to be dropped silently.
    with raises("complex"):
        problem.evaluate(problem.x_guess + 1e-3j)


def test_evaluate_nonpositive_time_is_an_error(problem):
    x = problem.x_guess
    for t in (0.0, -2.0):
        x[-1] = t
        with raises("T must be > 0"):
            problem.evaluate(x)


@pytest.mark.parametrize("time_s", [0.5, 5.0])
def test_evaluate_time_outside_bounds_is_infeasible(problem, time_s):
    # T outside [1, 3] s used to be "feasible"; the violation is the distance to the
    # nearer bound in s (exact arithmetic: 0.5 and 2.0).
    x = problem.x_guess
    x[-1] = time_s
    ev = problem.evaluate(x)
    assert not ev.feasible[0]
    assert ev.violations(0)["time"] == pytest.approx(abs(time_s - np.clip(time_s, 1, 3)))
    assert problem.evaluate(problem.x_guess).violations(0)["time"] == 0.0


@pytest.mark.parametrize("n", [11.5, "101", 10, 20003, True])
def test_evaluate_n_samples(problem, n):
    with raises("n_samples"):
        problem.evaluate(problem.x_guess, n_samples=n)


def test_evaluate_in_chunks_equals_one_batch(problem, monkeypatch):
    import parapath.problem.evaluation as prob

    rng = np.random.default_rng(0)
    x = rng.uniform(problem.lower, problem.upper, (7, problem.n_var))
    whole = problem.evaluate(x, sample_constraints=True, smoothing=0.01)
    monkeypatch.setattr(prob, "_chunk_rows", lambda n: 3)  # chunks of 3, 3 and 1
    parts = problem.evaluate(x, sample_constraints=True, smoothing=0.01)
    for name in ("f", "energy", "time", "violation", "cv", "peak_torque", "g", "f_exact"):
        # The same samples, in slices: equal up to the summation order of BLAS, which
        # depends on the batch size (a few ulps: rtol 1e-13).
        np.testing.assert_allclose(
            getattr(parts, name), getattr(whole, name), rtol=1e-13, atol=1e-300, err_msg=name
        )


def test_chunk_rows_bound_the_memory():
    # About 450 B per sample and individual, 256 MiB per chunk: 5906 rows at N = 101.
    from parapath.problem.evaluation import _chunk_rows

    assert _chunk_rows(101) == 256 * 2**20 // (450 * 101)
    assert _chunk_rows(20001) >= 1


# --------------------------------------------------------------------- problem, config


@pytest.mark.parametrize(
    ("weights", "pattern"),
    [
        ((1, 2, 3), "exactly two"),
        ((1,), "exactly two"),
        ((0, 0), "both zero"),
        ((-1, 2), ">= 0"),
        ((math.nan, 1), "finite"),
        ("ab", "two numbers"),
    ],
)
def test_paper_problem_weights(weights, pattern):
    # paper_problem(weights=(1, 2, 3)) used to use the first two silently.
    with raises(pattern):
        paper_problem(weights=weights)


def test_weights_at_the_float_limit():
    # [1e308, 1e308] summed to inf and normalised to (0, 0): f = 0 for every design.
    assert v.check_weights((1e308, 1e308)) == (0.5, 0.5)
    assert v.check_weights((1e308, 1e-308)) == (1.0, 0.0)  # 1e-616 underflows to 0
    assert v.check_weights((2, 6)) == (0.25, 0.75)  # exact in binary
    p = problem_from_config({"objective": {"weights": [1e308, 1e308]}})[0]
    assert p.weights == (0.5, 0.5)
    assert p.evaluate(p.x_guess).f[0] == pytest.approx(1.0, rel=1e-12)  # f(guess) = 1


@pytest.mark.parametrize(
    ("trajectory", "pattern"),
    [
        ({"n_ctrl": 201}, r"n_ctrl = 201 is outside the allowed range \[5, 200\]"),
        ({"n_ctrl": 2**63 - 1}, "n_ctrl"),
        ({"n_samples": 20003}, r"\[11, 20001\]"),
        ({"n_samples": 11.5}, "wrong type"),
        ({"guess_shape": 3.5}, r"\[-3, 3\] \(for \|c\| <= 3 the guess"),
        ({"guess_shape": math.nan}, "finite"),
    ],
)
def test_trajectory_limits(trajectory, pattern):
    with raises(pattern):
        paper_problem(**trajectory)


def test_limits_reach_the_edges():
    # The documented limits themselves are allowed.
    p = paper_problem(n_ctrl=200, guess_shape=3.0)
    assert (p.n_ctrl, p.n_samples, p.guess_shape) == (200, 196 * 25 + 1, 3.0)
    assert paper_problem(n_samples=20001).n_samples == 20001
    assert paper_problem(n_samples=33).n_samples == 33  # 8 per span of the 4 spans
    assert v.check_travel_time(1e-3) == 1e-3 and v.check_travel_time(1e3) == 1e3


@pytest.mark.parametrize(
    ("robot", "pattern"),
    [
        ({"geometry": {"crank_mm": 0.5, "follower_mm": 0.5}}, r"crank = 0.0005 m is outside"),
        ({"geometry": {"bar_mm": 2e4}}, "bar"),
        ({"payload": {"mass_kg": 1e200}}, r"payload.mass = 1e\+200 kg"),
        ({"crank": {"mass_kg": 1001}}, "crank.mass"),
        ({"platform": {"inertia_kg_m2": [1e4, 0, 0, 0, 1e4, 0, 0, 0, 1e4]}}, "platform.inertia"),
        ({"payload": {"com_mm": [0, 0, 1e5]}}, "payload.com"),
        ({"gravity": {"vector_m_s2": [0, 0, -1e3]}}, "gravity has magnitude 1000"),
        ({"geometry": {"stroke_max_mm": 1e6}}, "stroke range"),
        ({"geometry": {"bar_mm": 10**400}}, "too large"),
    ],
)
def test_robot_physical_ranges(robot, pattern):
    with raises(pattern):
        problem_from_config({"robot": robot})


def test_design_array_shapes():
    assert v.check_design_array([1, 2, 3], 3).shape == (1, 3)
    assert v.check_design_array(np.ones((0, 3)), 3).shape == (0, 3)
    with raises("dtype"):
        v.check_design_array(np.array(["a", "b"]), 2)
