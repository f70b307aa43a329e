"""Converged optima of the default method at a finer resolution (issue 24, item 3).

A budget keeps a regression from running away; no timing assertions.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import parapath as pp
from parapath.config import problem_from_config
from parapath.optimizers.api import KKT_TOL
from parapath.optimizers.base import EvaluationCounter
from parapath.optimizers.local import LocalSettings, slsqp_refine

#: Measured 1,066 evaluations for the n_ctrl 16 solve (2026-12-21); 3x headroom.
BUDGET_16 = 3500


def _optimality_in(message: str) -> float:
    found = re.search(r"first-order optimality ([0-9.eE+-]+)", message)
    assert found is not None, message
    return float(found.group(1))


@pytest.fixture(scope="module")
def solved_16():
    problem = problem_from_config({"trajectory": {"n_ctrl": 16}})[0]
    return pp.minimize(problem, "hybrid", seed=0, budget=BUDGET_16)


def test_paper_n_ctrl_16_converges(solved_16):
    r = solved_16
    # Was "not converged: first-order optimality 3.4e-01" at f = 0.819143: the stall rule
    # read SLSQP's line-search trials. Measured now: 6.6e-8 and f = 0.8185033.
    assert r.message.startswith("converged"), r.message
    assert r.first_order_optimality is not None and r.first_order_optimality <= KKT_TOL
    assert r.feasible
    # The spline space of n_ctrl 8 (0.8239349, Table 2) is not nested in that of 16, but
    # 16 control points must do better than 8; 0.8185033 measured, 1e-5 for the grid.
    assert r.f < 0.8239349
    assert r.f == pytest.approx(0.8185033, rel=1e-5)


def test_message_states_the_results_optimality(solved_16):
    r = solved_16
    stated = _optimality_in(r.message)
    # The message prints the figure to 2 significant digits ("6.6e-08").
    assert stated == pytest.approx(r.first_order_optimality, rel=0.05)


def test_message_optimality_agrees_when_not_converged():
    # Too small a budget to converge (measured: 2.4e-3, "evaluation budget exhausted"):
    # the message names the returned point's figure.
    problem = problem_from_config({})[0]
    r = pp.minimize(problem, "slsqp", options={"max_iter": 2}, budget=60)
    assert r.message.startswith("not converged"), r.message
    assert r.first_order_optimality is not None and r.first_order_optimality > KKT_TOL
    assert _optimality_in(r.message) == pytest.approx(r.first_order_optimality, rel=0.05)


def test_stall_returns_an_accepted_iterate():
    # A stall window of 1 stops at once; the point returned is an iterate SLSQP accepted
    # (no worse than the start in its own cost), never a rejected line-search trial.
    problem = problem_from_config({})[0]
    counter = EvaluationCounter(problem)
    x0 = problem.x_guess
    out = slsqp_refine(counter, x0, LocalSettings(max_iter=40, stall_window=1, stall_rtol=1e-2))
    f = problem.evaluate(np.vstack([x0, out.x])).f
    assert out.message.startswith("stalled")
    assert f[1] <= f[0] * (1 + 1e-12)


def test_working_set_matches_every_row():
    # The working set changes the QP, not the optimum: every-row and screened runs of the
    # torque-limited example end at the same point (two torque rows active there).
    problem = pp.load_config("examples/torque_limits.toml")[0]
    outs = []
    for margin in (None, 0.1):
        counter = EvaluationCounter(problem)
        st = LocalSettings(max_iter=400, ftol=1e-14, screen_margin=margin)
        outs.append(slsqp_refine(counter, problem.x_guess, st))
    f = problem.evaluate(np.vstack([o.x for o in outs])).f
    # Measured 2.6e-7 apart (the exact, unsmoothed measure: SLSQP ends at KKT 3e-3 and
    # 8e-3, its restarts take other paths); 1e-6.
    assert f[1] == pytest.approx(f[0], rel=1e-6)
    assert all(o.first_order_optimality is not None for o in outs)


def test_coarse_start_levels_and_monotone_f(solved_16):
    # n_ctrl 16 (12 spans) is solved at 10 (6 spans, nested) first; the finer optimum
    # cannot be worse than the coarse one carried over exactly, up to the finer problem's
    # quadrature grid (~1e-5 relative, docs/optimizers.md 2.1).
    levels = solved_16.settings["coarse_start"]["levels"]
    assert [lv["n_ctrl"] for lv in levels] == [10]
    assert levels[0]["first_order_optimality"] <= KKT_TOL
    assert solved_16.f <= levels[0]["f"] * (1 + 1e-5)
    assert solved_16.x.size == solved_16.problem.n_var == 37


def test_refine_off_solves_only_the_given_n_ctrl():
    problem = problem_from_config({"trajectory": {"n_ctrl": 12}})[0]
    r = pp.minimize(problem, "slsqp", options={"refine": "off", "max_iter": 3}, budget=80)
    assert "coarse_start" not in r.settings
    assert r.x.size == problem.n_var
