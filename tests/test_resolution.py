"""Converged optima, spline refinement and the continuation front (issue 24, items 3, 5, 6).

Tolerances: KKT_TOL (1e-6) is the local phase's stopping rule (docs/optimizers.md); knot
insertion is exact, so the refined spline equals the coarse one to rounding (1e-12 relative,
measured <= 3e-13 for the third derivative at 8 -> 36 control points).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

import parapath as pp
from parapath.config import load_config, paper_problem
from parapath.optimizers.api import KKT_TOL, REFINE_RTOL
from parapath.trajectory import basis_matrices, is_nested, refine_control_points
from parapath.trajectory.refine import insert_knot

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

U = np.linspace(0.0, 1.0, 1001)


def _values(ctrl: np.ndarray, u: np.ndarray = U) -> np.ndarray:
    """Position, velocity, acceleration and jerk (4, ..., U) of a spline on [0, 1]."""
    b = basis_matrices(ctrl.shape[-1], u, 3)  # (4, U, m)
    return np.einsum("dum,...m->d...u", b, ctrl)


@pytest.mark.parametrize(("m", "m_fine"), [(8, 12), (8, 16), (8, 36), (12, 20), (9, 14)])
def test_knot_insertion_is_exact(m, m_fine):
    rng = np.random.default_rng(m * 100 + m_fine)
    ctrl = rng.uniform(-1.0, 1.0, size=(3, m))
    assert is_nested(m, m_fine)
    fine = refine_control_points(ctrl, m_fine)
    assert fine.shape == (3, m_fine)
    coarse_v, fine_v = _values(ctrl), _values(fine)
    for d in range(4):
        scale = np.abs(coarse_v[d]).max()
        np.testing.assert_allclose(fine_v[d], coarse_v[d], rtol=0, atol=1e-12 * scale)


def test_insert_knot_keeps_the_curve_and_counts():
    rng = np.random.default_rng(1)
    ctrl = rng.normal(size=(2, 7))
    knots = np.concatenate([np.zeros(4), np.linspace(0, 1, 4), np.ones(4)])
    k2, c2 = insert_knot(knots, ctrl, 0.4)
    assert k2.size == knots.size + 1 and c2.shape == (2, 8)
    from scipy.interpolate import BSpline

    a = BSpline(knots, ctrl.T, 4)(U)
    b = BSpline(k2, c2.T, 4)(U)
    np.testing.assert_allclose(b, a, atol=1e-13)


def test_projection_when_not_nested_keeps_ends_and_is_close():
    # 16 -> 32 control points: 12 and 28 spans, not nested; a smooth spline (the guess
    # polynomial, exact at any n_ctrl) is reproduced by the projection to 1e-12.
    p16 = paper_problem(n_ctrl=16)
    cp = p16.sampling.control_points(p16.x_guess[None])[0]
    assert not is_nested(16, 32)
    fine = refine_control_points(cp, 32, 2)
    np.testing.assert_array_equal(fine[:, :2], cp[:, :1].repeat(2, axis=1))
    np.testing.assert_allclose(_values(fine)[0], _values(cp)[0], atol=1e-12)


def test_refine_design_nested_is_the_same_trajectory():
    p = paper_problem(n_ctrl=8)
    x = p.x_guess.copy()
    x[:-1] += 0.05 * np.sin(np.arange(x.size - 1))
    fine, xf = p.refine_design(x, 16)
    assert fine.n_ctrl == 16 and xf.size == fine.n_var
    s_c = p.trajectory(x)[0].sample(401)
    s_f = fine.trajectory(xf)[0].sample(401)
    np.testing.assert_allclose(s_f.alpha, s_c.alpha, atol=1e-13)
    np.testing.assert_allclose(s_f.alpha_ddot, s_c.alpha_ddot, rtol=1e-11, atol=1e-11)
    with pytest.raises(pp.ParapathInputError, match="only adds"):
        p.refine_design(x, 6)


@pytest.fixture(scope="module")
def ladder():
    """hybrid at n_ctrl 8 refined to 12 (nested: spans 4, 8)."""
    return pp.minimize(paper_problem(n_ctrl=8), "hybrid", seed=0, options={"refine": [12]})


def test_refinement_never_makes_f_worse(ladder):
    levels = ladder.settings["refinement"]["levels"]
    assert [lv["n_ctrl"] for lv in levels] == [8, 12]
    f = [lv["f"] for lv in levels]
    # Nested spaces: the coarse optimum is a feasible start of the finer solve, and the local
    # phase returns its start unless it found better: f can only go down (exact comparison).
    assert f[1] <= f[0]
    assert ladder.problem.n_ctrl == 12 and ladder.x.size == ladder.problem.n_var
    assert "refined to n_ctrl = 12" in ladder.message


def test_converged_means_kkt_below_tolerance(ladder):
    for lv in ladder.settings["refinement"]["levels"]:
        assert lv["first_order_optimality"] is not None
    if ladder.message.startswith("converged"):
        assert ladder.first_order_optimality <= KKT_TOL
    else:
        assert "not converged" in ladder.message and "first-order optimality" in ladder.message


@pytest.mark.parametrize("config", ["paper.toml", "torque_limits.toml"])
def test_default_method_reports_kkt_and_its_stop(config):
    problem, _ = load_config(EXAMPLES / config)
    r = pp.minimize(problem, "hybrid", seed=0)
    assert r.first_order_optimality is not None
    if r.message.startswith("converged"):
        assert r.first_order_optimality <= KKT_TOL
    else:  # says why it stopped
        assert "not converged" in r.message
    # measured at n_ctrl 8 (2026-12-21): both converge, KKT 1.6e-8 and 9.4e-8
    assert r.first_order_optimality <= KKT_TOL


def test_auto_refine_only_without_n_ctrl_and_time_dominant():
    assert paper_problem((0.0, 1.0)).auto_refine
    assert not paper_problem((0.0, 1.0), n_ctrl=8).auto_refine
    assert not paper_problem((0.5, 0.5)).auto_refine
    # a copy with other constraint points or weights keeps its n_ctrl as given
    assert not paper_problem((0.0, 1.0)).refined([0.5]).auto_refine


def test_auto_refinement_of_minimum_time_under_torque_limits():
    problem, _ = load_config(EXAMPLES / "torque_limits.toml")
    problem = problem.with_weights((0.0, 1.0))  # n_ctrl is then "given" (8)
    base = pp.minimize(problem, "hybrid", seed=0)
    auto = pp.minimize(problem, "hybrid", seed=0, options={"refine": [12]})  # auto's first step
    levels = auto.settings["refinement"]["levels"]
    assert auto.time <= base.time * (1.0 + 1e-9)
    assert all(b["f"] <= a["f"] for a, b in itertools.pairwise(levels))
    assert auto.feasible


def test_auto_ladder_stops_when_flat():
    # minimum time without torque limits: T sits on its lower bound at n_ctrl 8, so the
    # first refinement does not improve by REFINE_RTOL and the ladder stops there.
    r = pp.minimize(paper_problem((0.0, 1.0)), "hybrid", seed=0)
    levels = r.settings["refinement"]["levels"]
    assert [lv["n_ctrl"] for lv in levels] == [8, 12]
    assert levels[1]["f"] > levels[0]["f"] * (1.0 - REFINE_RTOL)
    assert r.problem.n_ctrl == 12


def test_same_seed_same_result():
    p = paper_problem(n_ctrl=8)
    a = pp.minimize(p, "hybrid", seed=3)
    b = pp.minimize(p, "hybrid", seed=3)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.first_order_optimality == b.first_order_optimality


# ------------------------------------------------------------------- the front


@pytest.fixture(scope="module")
def front():
    return pp.pareto(paper_problem(), seed=0, n_points=4)


def test_front_points_are_fixed_time_kkt_points(front):
    assert front.settings["method"] == "epsilon-constraint continuation in T"
    assert len(front.energy) >= 3
    assert front.first_order_optimality is not None
    assert np.all(front.first_order_optimality <= KKT_TOL)
    assert np.all(np.diff(front.time) > 0.0) and np.all(np.diff(front.energy) < 0.0)


def test_front_point_not_beaten_by_a_fixed_time_solve(front):
    # An independent check of one interior point: hybrid (DE + SLSQP) at that fixed T from
    # the guess reaches no lower energy than 0.05 % below the front's (issue 24, item 6).
    from parapath.optimizers.front import FixedTime

    i = len(front.time) // 2
    e_problem = paper_problem((1.0, 0.0))
    r = pp.minimize(FixedTime(e_problem, front.time[i]), "hybrid", seed=1)
    assert r.energy >= front.energy[i] * (1.0 - 5e-4)


def test_front_is_deterministic(front):
    again = pp.pareto(paper_problem(), seed=0, n_points=4)
    np.testing.assert_array_equal(again.x, front.x)
