"""The continuation front's fixed-T problems on the Delta pick-and-place (issue 24, item 6).

The fixed-T wrapper hands the problem's exact derivatives to SLSQP, and the keep-out's
continuous minima between samples have derivatives that agree with central differences of
the whole evaluation, so the local polish of a front point converges (first-order
optimality <= 1e-6) instead of stalling at ~5e-4.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from parapath.config import load_config
from parapath.optimizers.api import KKT_TOL, POLISH_ITER, SMOOTHING_SCHEDULE, STALL_WINDOW
from parapath.optimizers.base import EvaluationCounter, has_exact_derivatives
from parapath.optimizers.front import FixedTime
from parapath.optimizers.local import LocalSettings, slsqp_refine
from parapath.problem.derivatives import whole_differences
from parapath.problem.dynamics import dynamics

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

#: A fixed-T (0.4 s) energy optimum of examples/delta_pick_place.toml (weights (1, 0)):
#: ``parapath.pareto(problem, seed=0, n_points=4)`` on main at 8a8da51, its second point
#: (ended at first-order optimality 6.5e-4). The path runs along the keep-out box grown by
#: the margin: several keep-out rows are active, their values continuous minima between
#: samples.
X_T04 = np.array(
    [
        0.16245391489740943,
        0.10166290590110462,
        -0.06763258979860282,
        -0.16006580350776975,
        -0.07530760479950845,
        -0.0122348766175664,
        0.06447489975448492,
        0.042995884781680926,
        -0.07530763114057493,
        -0.012234943012766208,
        0.06447503435888939,
        0.04299589988829414,
        0.4,
    ]
)


def energy_problem():
    problem, _ = load_config(EXAMPLES / "delta_pick_place.toml")
    return problem.with_weights((1.0, 0.0))


def keep_out_rows(p) -> slice:
    start = 0
    n = p.n_grid + len(p.constraint_points)
    for c in p.constraints:
        if not c.gradient:
            continue
        rows = c.bound.size * (n if c.over == "every" else 1)
        if c.key == "keep_out1":
            return slice(start, start + rows)
        start += rows
    raise AssertionError("no keep_out1 rows")


def test_keep_out_minima_derivatives_match_whole_differences():
    # Before the parabola's vertex (path._vertex_step) the active rows were off by
    # 1.5e-3 relative: the zoom's best sample jumps as the design moves. Tolerance 1e-6
    # relative to the block's largest entry, as tests/test_derivatives.py.
    p = energy_problem()
    rows = keep_out_rows(p)
    g, jac = p.constraint_jacobian(X_T04)
    _, _, g0, jac0 = whole_differences(p, X_T04)
    np.testing.assert_array_equal(g, g0)
    d = dynamics(p, X_T04[None], p.n_grid, singularity=False)
    grid = np.linspace(0.0, 1.0, p.n_grid)
    u_at = d["keep_out1_u"][0, 0]
    between = np.abs(u_at - grid) > 1e-12  # the value is a continuous minimum
    active = g[rows] > -1e-6
    assert (active & between).sum() >= 2  # the case this test is about is present
    block, block0 = jac.toarray()[rows], jac0[rows]
    err = np.abs(block - block0).max() / np.abs(block0).max()
    assert err <= 1e-6, f"keep-out rows: relative error {err:.3g}"


def test_fixed_time_problem_has_the_exact_derivatives():
    p = energy_problem()
    fixed = FixedTime(p, 0.4)
    assert has_exact_derivatives(fixed)
    counter = EvaluationCounter(fixed)
    counter.smoothing = SMOOTHING_SCHEDULE[-1][0]
    assert counter.exact_derivatives()
    assert fixed.lower[-1] == fixed.upper[-1] == 0.4


def test_fixed_time_polish_converges_on_the_keep_out():
    # One SLSQP polish run of the front's local phase (exact derivatives, the final
    # smoothing, api's polish settings) from the point main at 8a8da51 stalled at (6.5e-4):
    # it ends at first-order optimality <= KKT_TOL, on the limits to SLSQP's accuracy
    # (aggregate violation <= 1e-8 normalised, 1e-9 m on the keep-out), its exact energy
    # that of the start to 1e-6 relative (it minimises the smoothed energy: the smoothing's
    # bias, ~1e-5 at most, api.END_MARGIN; measured 6e-8 here).
    p = energy_problem()
    fixed = FixedTime(p, 0.4)
    counter = EvaluationCounter(fixed)
    counter.smoothing = SMOOTHING_SCHEDULE[-1][0]
    polish = LocalSettings(
        max_iter=POLISH_ITER, fd_scheme="central", ftol=1e-14, stall_window=STALL_WINDOW
    )
    out = slsqp_refine(counter, X_T04.copy(), polish)
    assert out.first_order_optimality is not None
    assert out.first_order_optimality <= KKT_TOL, out.message
    assert out.x[-1] == 0.4
    ev = fixed.evaluate(np.vstack([out.x, X_T04]))
    assert ev.cv[0] <= 1e-8
    assert ev.energy[0] <= ev.energy[1] * (1.0 + 1e-6)
