"""Tests of the optimizer front (parapath.optimizers: minimize, pareto, KKT check).

Sources of the expected values:

- ``tests/reference_optima.json``: best-known optima f* of the 6 paper cases (multi-start
  hybrid, GAOT 80 x 300 + SLSQP and DE 20000 + SLSQP; command, seeds, budgets and date in
  the file).
- Table 2 of the paper (the travel-time pattern of the three weightings).
- Closed-form optima of the small quadratic problems defined below.

The expensive runs (6 hybrid optima, about 1 s each) are computed once per module.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from parapath.config import PAPER_WEIGHTS, paper_problem
from parapath.core.errors import ParapathInputError
from parapath.optimizers import Result, minimize, non_dominated, pareto
from parapath.optimizers.api import KKT_TOL
from parapath.optimizers.base import EvaluationCounter
from parapath.optimizers.gaot import GaotSettings
from parapath.optimizers.local import LocalSettings, first_order_optimality, slsqp_refine

REFERENCE = json.loads((Path(__file__).parent / "reference_optima.json").read_text())["cases"]
MEASURES = ("mean_absolute_power", "absolute")
CASES = [(m, w) for m in MEASURES for w in PAPER_WEIGHTS]
MAP = "mean_absolute_power"
#: Relative tolerance on f* (the brief's stated tolerance; hybrid seed 0 measured: at most
#: 2.1e-4 relative, on absolute/(0.2, 0.8)).
F_STAR_RTOL = 1e-3
#: Design variables of the paper example (13); SLSQP's largest batch, the central-difference
#: KKT check, has 2 n + 1 points.
N_VAR = paper_problem().n_var


def case_id(case: tuple[str, tuple[float, float]]) -> str:
    measure, w = case
    return f"{measure}/{w[0]:.1f},{w[1]:.1f}"


# --------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def problems():
    """The 6 paper problems, keyed by the reference-file key."""
    return {case_id(c): paper_problem(c[1], c[0]) for c in CASES}


@pytest.fixture(scope="module")
def hybrid(problems) -> dict[str, Result]:
    """hybrid, seed 0, default settings, on the 6 cases (about 7 s in all)."""
    return {key: minimize(p, "hybrid", seed=0) for key, p in problems.items()}


@pytest.fixture(scope="module")
def gaot_small(problems) -> Result:
    """A reduced GAOT run (5 generations), seed 0."""
    return minimize(problems["mean_absolute_power/0.8,0.2"], "gaot", options={"generations": 5})


def assert_identical(a: Result, b: Result) -> None:
    """x, f and every history array bit-identical (wall time excepted)."""
    assert a.x.tobytes() == b.x.tobytes()
    assert a.f.hex() == b.f.hex()
    assert a.n_evaluations == b.n_evaluations
    for name in ("n_evaluations", "best_f", "mean_f", "best_violation"):
        ha, hb = getattr(a.history, name), getattr(b.history, name)
        assert ha.dtype == hb.dtype and ha.shape == hb.shape, name
        assert ha.tobytes() == hb.tobytes(), name
    assert a.history.phase == b.history.phase
    assert a.message == b.message and a.settings == b.settings


# ----------------------------------------------------------------------- reproducibility


def test_hybrid_same_seed_identical(problems, hybrid):
    key = "mean_absolute_power/0.8,0.2"
    again = minimize(problems[key], "hybrid", seed=0)
    assert_identical(hybrid[key], again)


def test_gaot_same_seed_identical_and_seeds_differ(problems, gaot_small):
    p = problems["mean_absolute_power/0.8,0.2"]
    again = minimize(p, "gaot", seed=0, options={"generations": 5})
    assert_identical(gaot_small, again)
    other = minimize(p, "gaot", seed=1, options={"generations": 5})
    assert not np.array_equal(other.history.mean_f, gaot_small.history.mean_f)
    assert not np.array_equal(other.x, gaot_small.x)


@pytest.mark.parametrize(("method", "seed"), [("ga", 0), ("de", 0), ("cmaes", 1)])
def test_pymoo_same_seed_identical(problems, method, seed):
    p = problems["mean_absolute_power/0.8,0.2"]
    a = minimize(p, method, seed=seed, budget=600)
    b = minimize(p, method, seed=seed, budget=600)
    assert_identical(a, b)
    # Budget: ga/de stop at 600 exactly (pymoo's n_evals termination); CMA-ES may finish
    # its generation (population 11 for 13 variables): at most one batch over.
    assert a.n_evaluations <= 600 + 100
    assert a.feasible and a.f < 1.0  # the guess has f = 1 and is in every start
    if method == "de":
        c = minimize(p, "de", seed=1, budget=600)
        assert not np.array_equal(c.history.mean_f, a.history.mean_f)


def test_cmaes_seed_zero_reproducible(problems):
    p = problems["mean_absolute_power/0.8,0.2"]
    a = minimize(p, "cmaes", seed=0, budget=120)
    b = minimize(p, "cmaes", seed=0, budget=120)
    assert_identical(a, b)


# ------------------------------------------------------------- paper cases: quality


@pytest.mark.parametrize("case", CASES, ids=case_id)
def test_hybrid_reaches_reference_optimum(hybrid, case):
    key = case_id(case)
    r = hybrid[key]
    f_star = REFERENCE[key]["f_star"]
    # Tolerance 0.1 % relative to f* of tests/reference_optima.json (stated in the brief).
    # Two-sided on purpose: a result more than 0.1 % below f* means the reference is stale.
    assert abs(r.f - f_star) <= F_STAR_RTOL * f_star, (r.f, f_star)
    assert r.feasible and r.cv == 0.0
    # First-order optimality of the last (smoothed) stage: KKT_TOL = 1e-2 from api.py.
    # Measured for seed 0: 2.0e-3 .. 7.1e-3.
    assert r.first_order_optimality is not None
    assert r.first_order_optimality <= KKT_TOL
    assert not r.stopped_early


@pytest.mark.parametrize("case", CASES, ids=case_id)
def test_hybrid_optimum_feasible_on_10x_finer_grid(problems, hybrid, case):
    key = case_id(case)
    p, r = problems[key], hybrid[key]
    assert p.n_samples == 101
    fine = p.evaluate(r.x, n_samples=1001)
    # Exact: no violation of any group (crank angles, strokes, singularity, ...) at any of
    # the 1001 samples.
    assert fine.cv[0] == 0.0, fine.violations(0)
    assert all(v == 0.0 for v in fine.violations(0).values())


def test_table2_time_pattern(hybrid):
    t = {w: hybrid[case_id((MAP, w))].time for w in PAPER_WEIGHTS}
    f = {w: hybrid[case_id((MAP, w))].f for w in PAPER_WEIGHTS}
    # Table 2: energy-weighted -> slowest allowed move (T_max = 3 s, round-off 1e-9).
    assert t[(0.8, 0.2)] >= 3.0 - 1e-9
    # Equal weights: about the guess time, within 5 % of 2 s (measured 1.964 s).
    assert abs(t[(0.5, 0.5)] - 2.0) <= 0.05 * 2.0
    # Time-weighted: near the fastest allowed move, T_min = 1 s (measured 1.000 s).
    assert t[(0.2, 0.8)] <= 1.1
    # Every optimum beats the guess (f = 1 by normalisation).
    assert all(v < 1.0 for v in f.values()), f


@pytest.mark.parametrize(("method", "cycles"), [("gaot", 99), ("gaot_plus", 100)])
def test_gaot_paper_preset(problems, method, cycles):
    """Cost, seed 0 (measured 2026-12-16): gaot (GAOT as published) 80 + 99 cycles, 2415
    evaluations, f = 0.82585; gaot_plus 80 + 100 generations, 2102 evaluations, f = 0.82431;
    about 0.4 s each."""
    r = minimize(problems["mean_absolute_power/0.8,0.2"], method, seed=0)
    assert r.settings["pop_size"] == 80 and r.settings["generations"] == 100
    assert r.settings["reproduction_cycles"] == cycles
    assert len(r.history.best_f) == cycles
    assert r.n_evaluations <= 80 + cycles * GaotSettings().max_new_per_generation
    # Beats the guess (f = 1); measured within 0.25 % of f* = 0.82391 (10 seeds each,
    # docs/gaot.md); bound 1 %.
    assert r.feasible and r.f < 0.82391 * 1.01


# ------------------------------------------------------------------------------ pareto


@pytest.fixture(scope="module")
def front(problems, hybrid):
    seeds = np.array([hybrid[case_id((MAP, w))].x for w in PAPER_WEIGHTS])
    return pareto(problems["mean_absolute_power/0.8,0.2"], method="nsga2", seed=0,
                  pop_size=24, generations=15, seeds_x=seeds)  # fmt: skip


def test_pareto_front_non_dominated_feasible_sorted(problems, front):
    e, t = front.energy, front.time
    assert len(e) >= 3
    # Pairwise, independently of non_dominated(): no point dominates another.
    for i in range(len(e)):
        for j in range(len(e)):
            if i != j:
                assert not (e[j] <= e[i] and t[j] <= t[i] and (e[j] < e[i] or t[j] < t[i]))
    assert non_dominated(e, t).all()
    assert np.all(np.diff(t) >= 0.0)
    ev = problems["mean_absolute_power/0.8,0.2"].evaluate(front.x)
    assert np.all(ev.cv == 0.0)
    # The front's energies are dense-grid values and every member passes the dense check;
    # re-checked in another batch: equal up to round-off (measured ~2e-16 relative).
    dense = problems["mean_absolute_power/0.8,0.2"].dense_checks(front.x)
    assert all(c.passed for c in dense)
    np.testing.assert_allclose([c.energy for c in dense], e, rtol=1e-12)
    assert front.settings["continuous_time"]["checked"] >= len(e)
    np.testing.assert_array_equal(ev.time, t)
    # the three seeds sit inside the initial population: exactly 24 x 15 evaluations
    assert front.n_evaluations == 24 * 15


@pytest.mark.parametrize("w", PAPER_WEIGHTS)
def test_pareto_contains_weighted_optima(hybrid, front, w):
    r = hybrid[case_id((MAP, w))]
    # The weighted optima are evaluated first (seeds_x), so they are in the archive, and
    # feasible. A point leaves the front only if an archive point dominates it, i.e. has
    # lower f for that weighting; the hybrid optima are within 0.02 % of f*, so at worst a
    # tiny distance. Measured: 1.1e-16, 0, 0 (on the front). Asserted with a margin.
    assert front.distance(r.energy, r.time) <= 0.05


# --------------------------------------------------------------- stopping and budgets


def test_callback_true_stops_early(problems, hybrid, gaot_small):
    p = problems["mean_absolute_power/0.8,0.2"]

    def stop(info):
        return info.iteration >= 2

    r = minimize(p, "hybrid", callback=stop)
    assert r.stopped_early
    assert len(r.history.best_f) == 3 < len(hybrid["mean_absolute_power/0.8,0.2"].history.best_f)
    g = minimize(p, "gaot", callback=stop, options={"generations": 5})
    assert g.stopped_early
    assert len(g.history.best_f) == 3 < len(gaot_small.history.best_f)


def test_callback_true_stops_local_phase(problems):
    p = problems["mean_absolute_power/0.8,0.2"]
    r = minimize(p, "hybrid", callback=lambda i: i.phase == "local" and i.iteration >= 8)
    assert r.stopped_early and len(r.history.best_f) == 9
    assert r.feasible and math.isfinite(r.f)


def _interrupt_at(iteration: int, phase: str | None = None):
    def cb(info):
        if info.iteration >= iteration and (phase is None or info.phase == phase):
            raise KeyboardInterrupt

    return cb


@pytest.mark.parametrize("phase", ["global", "local"])
def test_keyboard_interrupt_hybrid(problems, phase):
    r = minimize(
        problems["mean_absolute_power/0.8,0.2"], "hybrid", callback=_interrupt_at(1, phase)
    )
    assert r.stopped_early and r.message == "interrupted"
    assert math.isfinite(r.f) and r.feasible
    assert r.history.phase[-1] == phase
    # The best point so far (exact evaluations; rel. 1e-12 for batch vs single round-off),
    # on the problem's grid; the reported f is the dense-grid cost of the same design.
    assert r.dense_check.f_grid == pytest.approx(r.history.best_f[-1], rel=1e-12)
    assert r.f == r.dense_check.f


def test_keyboard_interrupt_gaot(problems):
    r = minimize(
        problems["mean_absolute_power/0.8,0.2"],
        "gaot",
        callback=_interrupt_at(3),
        options={"generations": 10},
    )
    assert r.stopped_early
    assert math.isfinite(r.f) and r.feasible
    assert r.dense_check.f_grid == pytest.approx(r.history.best_f[-1], rel=1e-12)
    assert len(r.history.best_f) == 4


def test_keyboard_interrupt_gaot_message(problems):
    r = minimize(
        problems["mean_absolute_power/0.8,0.2"],
        "gaot",
        callback=_interrupt_at(1),
        options={"generations": 5},
    )
    assert r.message == "interrupted"


@pytest.mark.parametrize(
    ("method", "batch"),
    [("hybrid", 2 * N_VAR + 1), ("slsqp", 2 * N_VAR + 1), ("gaot", 28), ("de", 100)],
)
def test_budget_respected(problems, method, batch):
    assert GaotSettings().max_new_per_generation == 28
    r = minimize(problems["mean_absolute_power/0.8,0.2"], method, budget=150)
    # The counter refuses a batch that would exceed the budget (the budget is a maximum),
    # so the run ends within one batch below it.
    assert 150 - batch <= r.n_evaluations <= 150
    assert r.feasible and r.f < 1.0


# ---------------------------------------------------------------- first-order optimality


@dataclass(frozen=True)
class _Ev:
    f: np.ndarray
    energy: np.ndarray
    time: np.ndarray
    cv: np.ndarray
    g: np.ndarray | None


class Quadratic:
    """min |x - target|^2 s.t. a . x <= b and lower <= x <= upper (two variables)."""

    n_var = 2

    def __init__(self, target, a, b, lower, upper, guess):
        self.target = np.asarray(target, float)
        self.a = np.asarray(a, float)
        self.b = float(b)
        self.lower = np.asarray(lower, float)
        self.upper = np.asarray(upper, float)
        self.x_guess = np.asarray(guess, float)

    def grad(self, x):
        return 2.0 * (np.asarray(x, float) - self.target)

    def evaluate(self, x, *, sample_constraints=False):
        x = np.atleast_2d(x)
        f = ((x - self.target) ** 2).sum(axis=1)
        g = (x @ self.a - self.b)[:, None]
        return _Ev(
            f, f, x[:, -1], np.maximum(g, 0.0).sum(axis=1), g if sample_constraints else None
        )


# Constraint active: projection of (2, 1) on x0 + x1 = 2 is (1.5, 0.5), lambda = 1.
ON_CONSTRAINT = Quadratic((2.0, 1.0), (1.0, 1.0), 2.0, (-3.0, -3.0), (3.0, 3.0), (-1.0, 0.0))
# Bound active: (4, 1) clipped to the box [0, 3]^2 is (3, 1); the constraint is inactive.
ON_BOUND = Quadratic((4.0, 1.0), (1.0, 1.0), 10.0, (0.0, 0.0), (3.0, 3.0), (1.0, 2.0))


def test_slsqp_refine_finds_constrained_optimum():
    counter = EvaluationCounter(ON_CONSTRAINT)
    out = slsqp_refine(counter, ON_CONSTRAINT.x_guess, LocalSettings(max_iter=50))
    # Closed form x* = (1.5, 0.5); measured exactly (1.5, 0.5) to round-off.
    np.testing.assert_allclose(out.x, (1.5, 0.5), atol=1e-8)
    ev = ON_CONSTRAINT.evaluate(out.x, sample_constraints=True)
    assert ev.f[0] == pytest.approx(0.5, abs=1e-12)
    assert ev.g[0, 0] <= 1e-12  # active: satisfied up to round-off (measured +4.4e-16)
    # KKT residual ~0: central differences are exact on a quadratic (measured 4e-11).
    assert out.first_order_optimality is not None and out.first_order_optimality < 1e-6


def test_minimize_slsqp_optimum_on_bound():
    r = minimize(ON_BOUND, "slsqp")
    # Closed form x* = (3, 1), x0 on its upper bound. SLSQP's forward differences
    # (h = 1e-6) stop where 2 (x1 - 1) + h = 0, i.e. x1 = 1 - h / 2: tolerance 1e-5.
    np.testing.assert_allclose(r.x, (3.0, 1.0), atol=1e-5)
    assert r.x[0] == 3.0  # exactly on the bound
    assert r.f == pytest.approx(1.0, abs=1e-8)
    assert r.feasible and r.settings["local"]["smoothing_schedule"] == "none"
    # The bound's multiplier absorbs grad_0 = -2; what is left is the forward-difference
    # bias, (h / 2) * 2 / max|grad| = 5e-7 (measured 5.0e-7).
    assert r.first_order_optimality is not None and r.first_order_optimality < 1e-6


def test_minimize_slsqp_optimum_on_constraint():
    r = minimize(ON_CONSTRAINT, "slsqp")
    np.testing.assert_allclose(r.x, (1.5, 0.5), atol=1e-5)
    assert r.f == pytest.approx(0.5, abs=1e-8)
    assert r.cv <= 1e-12


def _kkt(problem, x):
    x = np.asarray(x, float)
    g = problem.evaluate(x, sample_constraints=True).g[0]
    jac = problem.a[None, :]
    return first_order_optimality(problem.grad(x), g, jac, x, problem.lower, problem.upper)


def test_first_order_optimality_exact_values():
    p = ON_CONSTRAINT
    assert _kkt(p, (1.5, 0.5)) == pytest.approx(0.0, abs=1e-14)
    # Interior, not optimal: nothing active, residual = grad / max|grad| = 1.
    assert _kkt(p, (0.0, 0.0)) == pytest.approx(1.0, abs=1e-14)
    # On the constraint but not optimal: grad (0, -2), lambda = 1 leaves (1, -1): 1 / 2.
    assert _kkt(p, (2.0, 0.0)) == pytest.approx(0.5, abs=1e-12)
    # Active bound handled: at (3, 1) grad = (-2, 0) is cancelled by the upper bound of x0.
    assert _kkt(ON_BOUND, (3.0, 1.0)) == pytest.approx(0.0, abs=1e-14)
    # Multipliers must be >= 0: at the lower bound x0 = 0 with descent towards +x0 the
    # bound cannot help: residual = 1.
    assert _kkt(ON_BOUND, (0.0, 1.0)) == pytest.approx(1.0, abs=1e-14)
    # Same for a constraint whose gradient points the wrong way: target (0, 0), point on
    # x0 + x1 = 2: grad (2, 2) would need lambda = -2.
    wrong = Quadratic((0.0, 0.0), (1.0, 1.0), 2.0, (-3.0, -3.0), (3.0, 3.0), (0.0, 0.0))
    assert _kkt(wrong, (1.0, 1.0)) == pytest.approx(1.0, abs=1e-14)


# ----------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("kwargs", "shown"),
    [
        ({"method": "nelder-mead"}, "'nelder-mead'"),
        ({"seed": -1}, "-1"),
        ({"seed": 1.5}, "1.5"),
        ({"budget": 0}, "budget = 0"),
        ({"budget": -5}, "-5"),
    ],
)
def test_bad_input(problems, kwargs, shown):
    with pytest.raises(ParapathInputError) as err:
        minimize(problems["mean_absolute_power/0.8,0.2"], **kwargs)
    assert shown in str(err.value)


def test_progress_display_does_not_change_result(problems, capsys):
    p = problems["mean_absolute_power/0.8,0.2"]
    a = minimize(p, "gaot", progress=True, options={"generations": 2})
    b = minimize(p, "gaot", progress=False, options={"generations": 2})
    assert_identical(a, b)
    r = minimize(p, "hybrid", progress=True, budget=80)
    assert r.feasible
    capsys.readouterr()


def test_local_settings_record_actual_fd_scheme(problems):
    r = minimize(ON_CONSTRAINT, "slsqp")
    # no exact derivatives on this problem: batched differences, forward then central
    assert r.settings["local"]["derivatives"].startswith("batched finite differences: forward")
