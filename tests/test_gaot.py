"""Tests of the GAOT float-coded genetic algorithm (parapath.optimizers.gaot).

Expected values come from the operator definitions in /work/shared/reference/gaot.md (GAOT,
Houck, Joines & Kay 1995) unless a comment says otherwise.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from parapath.optimizers.gaot import (
    GaotOutput,
    GaotSettings,
    GenerationInfo,
    arithmetic_crossover,
    boundary_mutation,
    feasibility_first_order,
    gaot_minimize,
    geometric_ranking_probabilities,
    heuristic_crossover,
    multi_nonuniform_mutation,
    nonuniform_mutation,
    nonuniform_step,
    simple_crossover,
    uniform_mutation,
)

LOWER = np.array([-1.0, 0.0, 2.0, -5.0, 10.0])
UPPER = np.array([1.0, 3.0, 4.0, 5.0, 11.0])
N_DRAWS = 200  # repetitions of each randomised operator test
SPHERE_CENTER = np.array([0.3, -1.2, 2.0, 0.7, -0.4])


def _random_point(rng: np.random.Generator) -> np.ndarray:
    return LOWER + rng.random(LOWER.size) * (UPPER - LOWER)


def _in_bounds(x: np.ndarray) -> bool:
    return bool(np.all((x >= LOWER) & (x <= UPPER)))


def sphere(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unconstrained shifted sphere; minimum 0 at SPHERE_CENTER."""
    return np.sum((x - SPHERE_CENTER) ** 2, axis=1), np.zeros(x.shape[0])


def outside_unit_circle(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimise x0 + x1 subject to x0^2 + x1^2 >= 1 (violation = 1 - |x|^2 when positive)."""
    return x[:, 0] + x[:, 1], np.maximum(0.0, 1.0 - np.sum(x**2, axis=1))


class CountingEvaluator:
    """Wraps an evaluate function and records the batches it receives."""

    def __init__(self, function, raise_on_call: int | None = None) -> None:
        self.function = function
        self.raise_on_call = raise_on_call
        self.batches: list[np.ndarray] = []
        self.outputs: list[tuple[np.ndarray, np.ndarray]] = []

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.raise_on_call is not None and len(self.batches) + 1 == self.raise_on_call:
            raise KeyboardInterrupt
        self.batches.append(x.copy())
        out = self.function(x)
        self.outputs.append(out)
        return out


# ---------------------------------------------------------------------------------------------
# Ranking and selection
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("n", "q"), [(80, 0.08), (10, 0.5), (1, 0.3), (200, 0.01)])
def test_geometric_ranking_probabilities_match_formula(n: int, q: float) -> None:
    p = geometric_ranking_probabilities(n, q)
    # Formula from gaot.md: P(rank r) = q' (1 - q)^(r - 1), q' = q / (1 - (1 - q)^n).
    q_normalised = q / (1.0 - (1.0 - q) ** n)
    expected = np.array([q_normalised * (1.0 - q) ** (r - 1) for r in range(1, n + 1)])
    assert p.shape == (n,)
    # atol 1e-15: the same closed form, evaluated by numpy instead of a Python loop.
    np.testing.assert_allclose(p, expected, rtol=0.0, atol=1e-15)
    # atol 1e-15: the normalisation makes the geometric series sum to exactly 1 (round-off).
    assert abs(p.sum() - 1.0) <= 1e-15
    assert np.all(np.diff(p) < 0.0)  # strictly decreasing with rank (1 - q < 1)


def test_geometric_ranking_rejects_bad_q() -> None:
    with pytest.raises(ValueError, match="q"):
        geometric_ranking_probabilities(10, 1.0)


def test_feasibility_first_order_follows_debs_rules() -> None:
    f = np.array([5.0, -100.0, 1.0, 3.0, 0.0, 2.0])
    violation = np.array([0.0, 2.0, 0.0, 0.5, 0.5, 0.0])
    order = feasibility_first_order(f, violation)
    # Feasible (2, 5, 0) by f; then infeasible by violation (0.5: 4 before 3 by f), then 1.
    np.testing.assert_array_equal(order, [2, 5, 0, 4, 3, 1])


# ---------------------------------------------------------------------------------------------
# Operators
# ---------------------------------------------------------------------------------------------


def test_arithmetic_crossover_is_complementary_convex_combination() -> None:
    rng = np.random.default_rng(1)
    for _ in range(N_DRAWS):
        p1, p2 = _random_point(rng), _random_point(rng)
        c1, c2 = arithmetic_crossover(p1, p2, rng=rng)
        assert _in_bounds(c1)
        assert _in_bounds(c2)
        # c1 + c2 = (a + 1 - a) p1 + (1 - a + a) p2; atol 1e-12 covers round-off of O(10).
        np.testing.assert_allclose(c1 + c2, p1 + p2, rtol=0.0, atol=1e-12)
        # c1 = a p1 + (1 - a) p2 with one a for all variables: recover a from variable 0.
        a = (c1[0] - p2[0]) / (p1[0] - p2[0])
        assert 0.0 <= a <= 1.0
        # atol 1e-9: a recovered by a division of differences, amplified round-off.
        np.testing.assert_allclose(c1, a * p1 + (1.0 - a) * p2, rtol=0.0, atol=1e-9)


def test_heuristic_crossover_extrapolates_beyond_better_parent() -> None:
    rng = np.random.default_rng(2)
    n_extrapolated = 0
    for _ in range(N_DRAWS):
        better, worse = _random_point(rng), _random_point(rng)
        c1, c2 = heuristic_crossover(better, worse, LOWER, UPPER, rng=rng, retries=3)
        np.testing.assert_array_equal(c2, better)  # c2 = b exactly
        assert _in_bounds(c1)
        if np.array_equal(c1, worse):
            continue  # all retries left the bounds
        n_extrapolated += 1
        # c1 = b + a (b - w): recover a from variable 0, check it for all variables.
        a = (c1[0] - better[0]) / (better[0] - worse[0])
        assert 0.0 <= a <= 1.0
        # atol 1e-9: a recovered by a division of differences, amplified round-off.
        np.testing.assert_allclose(c1, better + a * (better - worse), rtol=0.0, atol=1e-9)
    assert n_extrapolated > 0


def test_heuristic_crossover_falls_back_to_worse_parent() -> None:
    rng = np.random.default_rng(3)
    better = UPPER.copy()  # at the upper bound: b + a (b - w) > upper for every a > 0
    worse = 0.5 * (LOWER + UPPER)
    c1, c2 = heuristic_crossover(better, worse, LOWER, UPPER, rng=rng, retries=3)
    np.testing.assert_array_equal(c1, worse)
    np.testing.assert_array_equal(c2, better)


def test_simple_crossover_swaps_tails() -> None:
    rng = np.random.default_rng(4)
    d = LOWER.size
    cuts_seen = set()
    for _ in range(N_DRAWS):
        p1, p2 = _random_point(rng), _random_point(rng)
        c1, c2 = simple_crossover(p1, p2, rng=rng)
        from_p1 = c1 == p1
        cut = int(np.argmin(from_p1))  # first variable taken from p2
        assert 1 <= cut <= d - 1
        cuts_seen.add(cut)
        np.testing.assert_array_equal(c1, np.concatenate((p1[:cut], p2[cut:])))
        np.testing.assert_array_equal(c2, np.concatenate((p2[:cut], p1[cut:])))
    assert cuts_seen == set(range(1, d))  # every interior cut point occurs


def test_boundary_mutation_sets_one_variable_to_a_bound() -> None:
    rng = np.random.default_rng(5)
    hit_lower = hit_upper = False
    for _ in range(N_DRAWS):
        x = _random_point(rng)
        child = boundary_mutation(x, LOWER, UPPER, rng=rng)
        changed = np.flatnonzero(child != x)
        assert changed.size == 1
        i = int(changed[0])
        assert child[i] in (LOWER[i], UPPER[i])
        hit_lower |= child[i] == LOWER[i]
        hit_upper |= child[i] == UPPER[i]
    assert hit_lower
    assert hit_upper


def _check_nonuniform_move(x, child, generation, max_generations, b) -> None:
    # Step y (u (1 - r))^b with u < 1 is at most y (1 - r)^b of the distance y to the bound
    # moved toward (gaot.md); factor 1 + 1e-12 for round-off of the distance.
    ratio = min(generation / max_generations, 0.99)
    max_fraction = (1.0 - ratio) ** b * (1.0 + 1e-12)
    up = child > x
    down = child < x
    assert np.all(child[up] - x[up] <= max_fraction * (UPPER[up] - x[up]))
    assert np.all(x[down] - child[down] <= max_fraction * (x[down] - LOWER[down]))


def test_multi_nonuniform_mutation_moves_every_variable_within_bounds() -> None:
    rng = np.random.default_rng(6)
    n_moved = []
    for generation in (1, 50, 100):
        for _ in range(N_DRAWS):
            x = _random_point(rng)
            child = multi_nonuniform_mutation(
                x, LOWER, UPPER, rng=rng, generation=generation, max_generations=100, b=3.0
            )
            assert _in_bounds(child)
            _check_nonuniform_move(x, child, generation, 100, 3.0)
            n_moved.append(np.count_nonzero(child != x))
    # Every variable moves (a zero step has probability 0, up to underflow of u^3).
    assert np.mean(np.array(n_moved) == LOWER.size) > 0.95


def test_nonuniform_mutation_moves_one_variable_within_bounds() -> None:
    rng = np.random.default_rng(7)
    for generation in (1, 50, 100):
        for _ in range(N_DRAWS):
            x = _random_point(rng)
            child = nonuniform_mutation(
                x, LOWER, UPPER, rng=rng, generation=generation, max_generations=100, b=3.0
            )
            assert _in_bounds(child)
            assert np.count_nonzero(child != x) <= 1
            _check_nonuniform_move(x, child, generation, 100, 3.0)


def test_uniform_mutation_redraws_one_variable_within_bounds() -> None:
    rng = np.random.default_rng(8)
    for _ in range(N_DRAWS):
        x = _random_point(rng)
        child = uniform_mutation(x, LOWER, UPPER, rng=rng)
        assert _in_bounds(child)
        assert np.count_nonzero(child != x) == 1


def test_nonuniform_step_formula_and_shrinking() -> None:
    distance, u, b, max_generations = 2.0, 0.7, 3.0, 100
    generations = np.arange(0, 121)
    steps = np.array([nonuniform_step(distance, u, t, max_generations, b) for t in generations])
    # GAOT form y (u (1 - t/G))^b with t/G capped at 0.99 (gaot.md); atol 1e-15 round-off.
    ratio = np.minimum(generations / max_generations, 0.99)
    np.testing.assert_allclose(steps, distance * (u * (1 - ratio)) ** b, rtol=0.0, atol=1e-15)
    assert np.all(np.diff(steps[: max_generations - 1]) < 0.0)  # shrinks while t/G < 0.99
    # Cap: from t = 0.99 G on the step stays at y (0.01 u)^b > 0 (atol 1e-15 round-off).
    np.testing.assert_allclose(steps[99:], distance * (0.01 * u) ** b, rtol=0.0, atol=1e-15)
    assert steps[-1] > 0.0


# ---------------------------------------------------------------------------------------------
# The GA
# ---------------------------------------------------------------------------------------------


def _run(function=sphere, seed: int = 0, **kwargs) -> GaotOutput:
    return gaot_minimize(
        function, np.full(5, -5.0), np.full(5, 5.0), rng=np.random.default_rng(seed), **kwargs
    )


def test_same_seed_is_bit_identical_and_different_seeds_differ() -> None:
    settings = GaotSettings(generations=30)
    a = _run(seed=11, settings=settings)
    b = _run(seed=11, settings=settings)
    c = _run(seed=12, settings=settings)
    for field in dataclasses.fields(GaotOutput):
        np.testing.assert_array_equal(getattr(a, field.name), getattr(b, field.name))
    assert not np.array_equal(a.history_mean_f, c.history_mean_f)
    assert not np.array_equal(a.x, c.x)


def test_elitism_makes_best_history_non_increasing() -> None:
    out = _run(seed=3)
    assert out.history_best_f.shape == (out.n_generations + 1,)
    assert out.n_generations == GaotSettings().generations
    # Elitism keeps the previous best in the population, so the best never gets worse (exact).
    assert np.all(np.diff(out.history_best_f) <= 0.0)
    assert out.f == out.history_best_f[-1]
    assert not out.stopped_early


def test_default_settings_find_shifted_sphere_minimum() -> None:
    out = _run(seed=0)
    # Minimum at SPHERE_CENTER (by construction); tolerance 1e-2 per variable from the brief.
    np.testing.assert_allclose(out.x, SPHERE_CENTER, rtol=0.0, atol=1e-2)
    assert out.violation == 0.0


def test_constrained_problem_ends_feasible_near_optimum() -> None:
    # On [0, 2]^2, x0 + x1 >= 1 whenever x0^2 + x1^2 >= 1 (cos t + sin t >= 1 on [0, pi/2]),
    # with equality at (1, 0) and (0, 1): the known optimum is f* = 1.
    out = gaot_minimize(outside_unit_circle, [0.0, 0.0], [2.0, 2.0], rng=np.random.default_rng(5))
    assert out.violation == 0.0
    # f >= f* since feasible (exact); tolerance 1e-2 on f from the brief's "near".
    assert 1.0 <= out.f <= 1.0 + 1e-2
    assert np.all(np.diff(out.history_best_violation) <= 0.0)  # feasibility-first elitism


def test_number_of_evaluations_counts_only_changed_individuals() -> None:
    settings = GaotSettings(pop_size=30, generations=20)
    evaluator = CountingEvaluator(sphere)
    out = _run(evaluator, seed=4, settings=settings)
    sizes = [batch.shape[0] for batch in evaluator.batches]
    assert sizes[0] == settings.pop_size
    assert len(sizes) <= settings.generations + 1  # one call per generation at most
    assert max(sizes[1:]) <= settings.max_new_per_generation
    assert out.n_evaluations == settings.pop_size + sum(sizes[1:])
    # Every individual ever passed to evaluate lies in the bounds.
    all_x = np.vstack(evaluator.batches)
    assert np.all((all_x >= -5.0) & (all_x <= 5.0))


def test_unchanged_individuals_are_not_reevaluated() -> None:
    settings = GaotSettings(
        pop_size=10,
        generations=15,
        arith_xover=0,
        heuristic_xover=0,
        simple_xover=0,
        boundary_mutation=0,
        multi_nonuniform_mutation=0,
        nonuniform_mutation=0,
        uniform_mutation=1,
    )
    evaluator = CountingEvaluator(sphere)
    out = _run(evaluator, seed=2, settings=settings)
    # One uniform mutation per generation changes exactly one individual.
    assert [batch.shape[0] for batch in evaluator.batches[1:]] == [1] * settings.generations
    assert out.n_evaluations == settings.pop_size + settings.generations


def test_initial_population_rows_come_first() -> None:
    evaluator = CountingEvaluator(sphere)
    seeds = np.array([SPHERE_CENTER, np.zeros(5)])
    out = _run(evaluator, initial_population=seeds, settings=GaotSettings(generations=2))
    np.testing.assert_array_equal(evaluator.batches[0][:2], seeds)
    assert evaluator.batches[0].shape == (80, 5)
    assert out.f == 0.0  # the seeded exact minimum is kept by elitism


def test_callback_stops_early() -> None:
    infos: list[GenerationInfo] = []

    def stop_at_five(info: GenerationInfo) -> bool:
        infos.append(info)
        return info.generation == 5

    out = _run(callback=stop_at_five)
    assert out.stopped_early
    assert out.n_generations == 5
    assert out.history_best_f.shape == (6,)
    assert [info.generation for info in infos] == [1, 2, 3, 4, 5]
    assert infos[-1].best_f == out.f
    assert infos[-1].n_evaluations == out.n_evaluations


def test_keyboard_interrupt_in_evaluate_returns_best_so_far() -> None:
    evaluator = CountingEvaluator(sphere, raise_on_call=4)  # initial + 2 generations complete
    out = _run(evaluator)
    assert out.stopped_early
    assert out.n_generations == 2
    assert out.history_best_f.shape == (3,)
    assert out.n_evaluations == sum(batch.shape[0] for batch in evaluator.batches)
    best_seen = min(float(np.min(f)) for f, _ in evaluator.outputs)
    assert out.f == best_seen  # elitism keeps the best individual ever evaluated (exact)
    np.testing.assert_array_equal(sphere(out.x[None, :])[0], [out.f])


def test_keyboard_interrupt_in_callback_stops_cleanly() -> None:
    def interrupt(info: GenerationInfo) -> None:
        if info.generation == 3:
            raise KeyboardInterrupt

    out = _run(callback=interrupt)
    assert out.stopped_early
    assert out.n_generations == 3


# ---------------------------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("pop_size", 1),
        ("generations", -1),
        ("q", 0.0),
        ("q", 1.5),
        ("nonuniform_b", 0.0),
        ("heuristic_retries", 0),
        ("uniform_mutation", -2),
        ("arith_xover", 1.5),
    ],
)
def test_settings_validation_names_field_and_value(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=rf"{field}.*{value}"):
        GaotSettings(**{field: value})


@pytest.mark.parametrize(
    ("lower", "upper", "message"),
    [
        ([0.0, 1.0], [1.0, 1.0], r"lower\[1\] must be < upper\[1\]"),
        ([0.0, np.nan], [1.0, 2.0], r"lower\[1\] must be finite"),
        ([0.0, 0.0], [1.0], "shape"),
        ([], [], "non-empty"),
    ],
)
def test_bounds_validation(lower, upper, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        gaot_minimize(sphere, lower, upper, rng=np.random.default_rng(0))


def test_initial_population_validation() -> None:
    with pytest.raises(ValueError, match=r"initial_population\[0, 1\]"):
        _run(initial_population=np.array([[0.0, 6.0, 0.0, 0.0, 0.0]]))
    with pytest.raises(ValueError, match="at most pop_size"):
        _run(initial_population=np.zeros((81, 5)))


def test_evaluate_output_validation() -> None:
    def negative_violation(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros(x.shape[0]), -np.ones(x.shape[0])

    def wrong_shape(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros(x.shape[0] + 1), np.zeros(x.shape[0])

    with pytest.raises(ValueError, match="violation must be >= 0"):
        _run(negative_violation)
    with pytest.raises(ValueError, match="shape"):
        _run(wrong_shape)
