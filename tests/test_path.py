"""Cartesian path constraints: keep-out boxes and via points (issue 11, item 3).

Independent references: the distance to a box by hand (the nearest box point is the
clipped point; inside, the nearest face), and the closest approach of the continuous path
by scipy's ``minimize_scalar`` on the spline itself (``SplineTrajectory.evaluate`` and the
robot's ``platform_pose``), never through the problem's own sampling. Tolerances: 1e-12 m
for closed forms (round-off on metre-sized coordinates); 1e-9 m for continuous minima (the
problem resolves each window to 1/512 of a sample interval, an error of d'' (h/512)^2 / 8,
below 1e-12 m here; minimize_scalar's xatol is 1e-12 s); the continuous-time tolerance of
issue 9 (1e-6 of the limit) on 20 kHz checks.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

import parapath as pp
from parapath.config import load_config, problem_from_config
from parapath.core.errors import ParapathInputError
from parapath.problem import (
    CONSTRAINT_NAMES,
    DENSE_RTOL,
    PATH_SCALE,
    PATH_ZOOM_ROUNDS,
    PathLimits,
    TrajectoryProblem,
    box_signed_distance,
    cycle_summary,
    return_problem,
)
from parapath.problem.dynamics import dynamics
from parapath.reporting.outputs import problem_to_dict
from parapath.robots import ROBOT_KINDS

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
PICK_PLACE = tomllib.loads((EXAMPLES / "delta_pick_place.toml").read_text())
MM = 1e-3


def hand_sdf(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Signed distance to a box by hand: |p - clip(p)| outside, -(nearest face) inside."""
    p = np.atleast_2d(p)
    out = np.linalg.norm(p - np.clip(p, lo, hi), axis=-1)
    inside = np.all((p > lo) & (p < hi), axis=-1)
    depth = np.minimum(p - lo, hi - p).min(axis=-1)
    return np.where(inside, -depth, out)


def path_of(problem: TrajectoryProblem, x: np.ndarray):
    """p(t), m, of a design from the spline and the robot's platform_pose (independent of
    the problem's sampling)."""
    traj = problem.trajectory(x)[0]

    def p(t):
        q = np.atleast_2d(traj.evaluate(np.atleast_1d(t), derivative=0))
        return problem.robot.platform_pose(q)[0]

    return p


def continuous_min(fun, T: float, n: int = 4001) -> tuple[float, float]:
    """min over t in [0, T] of fun(t) (vectorised), by a grid and a bounded Brent step."""
    t = np.linspace(0.0, T, n)
    v = fun(t)
    k = int(np.argmin(v))
    lo, hi = t[max(k - 1, 0)], t[min(k + 1, n - 1)]
    res = minimize_scalar(
        lambda s: float(fun(np.array([s]))[0]),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-12},
    )
    return (float(res.fun), float(res.x)) if res.fun < v[k] else (float(v[k]), float(t[k]))


def base_problem(kind: str, path: PathLimits | None = None, **kw) -> TrajectoryProblem:
    p = problem_from_config({"robot": {"kind": kind}})[0]
    return dataclasses.replace(p, path=path, **kw)


def mid_geometry(kind: str):
    """The guess path's mid-time position and the side on which the path bulges."""
    p = base_problem(kind)
    pos = path_of(p, p.x_guess)(np.linspace(0.0, p.x_guess[-1], 3))
    side = np.sign(pos[1, 2] - pos[0, 2])  # Delta: the guess dips; CaPaMan: it rises
    return p, pos[1], np.array([0.0, 0.0, side])


# ------------------------------------------------------------------------------ geometry


def test_box_signed_distance_by_hand():
    rng = np.random.default_rng(0)
    lo, hi = np.array([-0.1, -0.2, -1.3]), np.array([0.1, 0.2, -1.08])
    p = rng.uniform([-0.3, -0.4, -1.5], [0.3, 0.4, -0.9], (20000, 3))
    np.testing.assert_allclose(box_signed_distance(p, lo, hi), hand_sdf(p, lo, hi), atol=1e-12)
    assert np.any(hand_sdf(p, lo, hi) < 0) and np.any(hand_sdf(p, lo, hi) > 0)
    # On a face, an edge and a corner: zero; a point 3 mm beside a corner: 3 mm.
    on = np.array([[0.1, 0.0, -1.2], [0.1, 0.2, -1.2], [0.1, 0.2, -1.08]])
    np.testing.assert_allclose(box_signed_distance(on, lo, hi), 0.0, atol=1e-15)
    corner = hi + np.array([3.0, 0.0, 4.0]) * MM
    assert box_signed_distance(corner, lo, hi) == pytest.approx(5.0 * MM, abs=1e-12)


@pytest.mark.parametrize("kind", ROBOT_KINDS)
def test_keep_out_and_via_against_scipy(kind):
    """A box 1 mm beside the guess path and a via point 3 mm on the other side: the
    closest approaches that the problem and its dense check report equal the continuous
    ones found by scipy on the spline itself."""
    _, mid, n = mid_geometry(kind)
    half = np.array([4.0, 4.0, 2.0]) * MM
    centre = mid + n * (1.0 * MM + half[2])
    lo, hi = centre - half, centre + half
    via = mid - n * 3.0 * MM
    prob0 = base_problem(kind)
    x = prob0.x_guess
    T = float(x[-1])
    p = path_of(prob0, x)
    d_box, _ = continuous_min(lambda t: hand_sdf(p(t), lo, hi), T)
    d_via, _ = continuous_min(lambda t: np.linalg.norm(p(t) - via, axis=-1), T)
    d_grid = hand_sdf(p(np.linspace(0.0, T, prob0.n_grid)), lo, hi).min()
    assert 0.5 * MM < d_box < d_grid < 1.5 * MM and d_via < 3.5 * MM  # as meant
    # A margin between the continuous and the sampled closest approach: every sample is
    # outside the grown box, the path is not, by margin - d_box.
    margin = 0.5 * (d_box + d_grid)
    path = PathLimits(keep_out=[lo, hi], margin=margin, via=[via], via_tolerance=1.0 * MM)
    prob = base_problem(kind, path)
    viol = prob.evaluate(x).violations()
    assert viol["path"] == pytest.approx(margin - d_box, abs=1e-9)
    assert viol["via"] == pytest.approx(d_via - 1.0 * MM, abs=1e-9)
    # The dense check reports the same continuous values.
    check = prob.dense_check(x)
    assert check.limits["keep_out1"].worst == pytest.approx(d_box, abs=1e-9)
    assert check.limits["via1"].worst == pytest.approx(d_via, abs=1e-9)
    assert check.limits["via1"].ratio == pytest.approx(d_via / (1.0 * MM), rel=1e-6)
    assert not check.passed and {"keep_out1", "via1"} <= {f.split()[0] for f in check.failures()}
    # With a margin well below the closest approach the box holds; the dense check then
    # reports its grid's closest sample (not minimised: it cannot reach the margin), above
    # the continuous minimum by d'' h^2 / 8 (measured 9e-9 m on CaPaMan; tolerance 1e-7 m).
    ok = base_problem(kind, PathLimits(keep_out=[lo, hi], margin=0.5 * MM))
    assert ok.evaluate(x).violations()["path"] == 0.0
    worst = ok.dense_check(x).limits["keep_out1"].worst
    assert d_box - 1e-12 <= worst <= d_box + 1e-7


@pytest.mark.parametrize("kind", ROBOT_KINDS)
def test_box_crossed_between_samples(kind):
    """A wall thinner than the sample spacing, across the guess path between two
    quadrature samples: every sample is outside the grown wall, the path is not; the
    problem's constraint (continuous minima between the samples) and the dense check
    both report it, at the crossing."""
    prob0 = base_problem(kind)
    x = prob0.x_guess
    n = prob0.n_grid
    k = (n - 1) // 2
    t = np.linspace(0.0, float(x[-1]), n)
    p = path_of(prob0, x)
    a, b = p(t[k : k + 2])
    step = b - a
    axis = int(np.argmax(np.abs(step)))
    lo = np.minimum(a, b) - 10.0 * MM
    hi = np.maximum(a, b) + 10.0 * MM
    lo[axis] = min(a[axis], b[axis]) + abs(step[axis]) / 3.0
    hi[axis] = max(a[axis], b[axis]) - abs(step[axis]) / 3.0
    margin = abs(step[axis]) / 10.0
    prob = base_problem(kind, PathLimits(keep_out=[lo, hi], margin=margin))
    # Pointwise, on the quadrature grid: every sample is outside the wall grown by the margin.
    assert hand_sdf(p(t), lo, hi).min() >= margin
    ev = prob.evaluate(x)
    depth, t_cross = continuous_min(lambda s: hand_sdf(p(s), lo, hi), float(x[-1]))
    assert depth < 0.0 and t[k] < t_cross < t[k + 1]
    # Inside the wall the distance has a kink (the nearest face switches), so the zoom finds
    # its minimum to one spacing of its last round: 1/512 of the chord between the samples.
    res = float(np.linalg.norm(step)) / 512
    assert ev.violations()["path"] == pytest.approx(margin - depth, abs=res)
    check = prob.dense_check(x)
    worst = check.limits["keep_out1"]
    assert not check.passed and worst.ratio > 1.0
    assert abs(worst.time - t_cross) <= 2.0 / check.rate_hz  # at the crossing
    # A constraint point at the hotspot imposes it pointwise too.
    refined = prob.refined(check.hotspots)
    assert any(t[k] < u * x[-1] < t[k + 1] for u in refined.constraint_points)


def test_optimised_move_clears_a_thin_wall_at_20khz():
    """The Delta's move with the thin wall across its straight path: the optimiser goes
    around it, and a 20 kHz resampling (independent of the problem) never enters the wall
    grown by the margin (tolerance 1e-6 of the margin, issue 9)."""
    prob0 = base_problem("delta")
    p = path_of(prob0, prob0.x_guess)
    mid = p(np.array([0.5 * prob0.x_guess[-1]]))[0]
    lo = mid - np.array([0.5, 30.0, 20.0]) * MM
    hi = mid + np.array([0.5, 30.0, 20.0]) * MM
    prob = base_problem("delta", PathLimits(keep_out=[lo, hi], margin=1.0 * MM))
    r = pp.minimize(prob, "hybrid", seed=0, budget=1500)
    assert r.feasible, r.message
    ct = r.settings["continuous_time"]
    assert ct["rounds"] == 0  # the constraint already held between the samples
    t = np.linspace(0.0, r.time, math.ceil(20000 * r.time) + 1)
    d = hand_sdf(path_of(prob, r.x)(t), lo, hi)
    assert d.min() >= 1.0 * MM * (1.0 - DENSE_RTOL)


# ------------------------------------------------------------------- the example cycle


def example_with_via():
    cfg = {k: dict(v) for k, v in PICK_PLACE.items()}
    cfg["path"].update(via_mm=[[0.0, 0.0, -1065.0]], via_tolerance_mm=2.0)
    return problem_from_config(cfg)[0]


def test_pick_and_place_move_holds_in_continuous_time():
    """examples/delta_pick_place.toml with a via point 35 mm above the middle: out of the
    box and through the via point on a 20 kHz check (1e-6 of the margin and tolerance)."""
    prob = example_with_via()
    assert prob.constraint_names[-2:] == ("path", "via")
    r = pp.minimize(prob, "hybrid", seed=0, budget=1500)
    assert r.feasible, r.message
    path = prob.path
    lo, hi = path.boxes[0]
    p = path_of(prob, r.x)
    t = np.linspace(0.0, r.time, math.ceil(20000 * r.time) + 1)
    assert hand_sdf(p(t), lo, hi).min() >= path.margin * (1.0 - DENSE_RTOL)
    d_via, t_via = continuous_min(lambda s: np.linalg.norm(p(s) - path.points[0], axis=-1), r.time)
    assert d_via <= path.via_tolerance * (1.0 + DENSE_RTOL)
    dense = r.dense_check.limits["via1"]
    # The dense check's zoomed minimum is above the true one by its resolution, about
    # (v dt_zoom)^2 / (2 d) = (1 m/s x 2 us)^2 / (2 x 1.3 mm) = 1.5e-9 m.
    assert dense.worst == pytest.approx(d_via, abs=5e-9)
    # The time the optimiser chose, to about one zoom step (1/512 of a dense step, 2 us).
    assert dense.time == pytest.approx(t_via, abs=1e-5)
    # The platform lifts: above the box's 20 mm plus the 5 mm margin while over it.
    over = (p(t)[:, 0] > lo[0]) & (p(t)[:, 0] < hi[0])
    assert p(t)[over, 2].min() >= hi[2] + path.margin * (1.0 - DENSE_RTOL)
    rec = problem_to_dict(prob)
    assert rec["path"]["keep_out_mm"] == [[[-127.5, -200.0, -1300.0], [127.5, 200.0, -1080.0]]]
    assert rec["path"]["via_tolerance_mm"] == pytest.approx(2.0)


def reversed_design(problem: TrajectoryProblem, x: np.ndarray) -> np.ndarray:
    """The design of q(T - t): free control points in reverse order per joint."""
    free = x[:-1].reshape(problem.n_joints, problem.n_free)[:, ::-1]
    return np.concatenate([free.ravel(), x[-1:]])


def test_cycle_summary_and_the_way_back():
    """The way back as the time reversal of the way out: without friction tau(q, -qd, qdd)
    = tau(q, qd, qdd), so |tau q_dot| is mirrored in time and the reversed move has the
    same actuator work and peaks (1e-9 relative: quadrature on mirrored grids)."""
    out = problem_from_config(PICK_PLACE)[0]
    back = return_problem(out)
    np.testing.assert_array_equal(back.task.start, out.task.end)
    assert back.path is out.path and back.limits == out.limits
    r_out = pp.minimize(out, "slsqp", seed=0, budget=600)
    xb = reversed_design(out, r_out.x)
    assert back.evaluate(xb).violations() == pytest.approx(out.evaluate(r_out.x).violations())
    r_back = dataclasses.replace(r_out, x=xb, problem=back, dense_check=back.dense_check(xb))
    assert r_back.dense_check.passed == r_out.dense_check.passed
    s = cycle_summary([r_out, r_back])
    assert s.time_s == pytest.approx(2.0 * r_out.time, rel=1e-12)
    assert s.cycles_per_minute == pytest.approx(60.0 / s.time_s, rel=1e-12)
    assert s.move_energies_j[1] == pytest.approx(s.move_energies_j[0], rel=1e-9)
    assert s.move_energies_j[0] == pytest.approx(r_out.energy, rel=1e-12)  # measure absolute
    single = cycle_summary([r_out])
    np.testing.assert_allclose(s.peak_torque, single.peak_torque, rtol=1e-9)
    assert "cycles/min" in s.line() and s.to_dict()["move_times_s"] == list(s.move_times_s)
    with pytest.raises(ParapathInputError, match="at least one"):
        cycle_summary([])


# ---------------------------------------------------------------- the problem's layout


def test_no_path_changes_nothing():
    prob = TrajectoryProblem()
    assert prob.path is None and prob.constraint_names == CONSTRAINT_NAMES
    assert "path" not in problem_to_dict(prob)
    # An empty PathLimits is no path at all.
    assert TrajectoryProblem(path=PathLimits()).constraint_names == CONSTRAINT_NAMES


def test_sample_constraints_carry_the_path_blocks():
    """One g entry per sample for each box, one per via point; g <= 0 exactly when the
    path and via groups report no violation."""
    prob = example_with_via()
    plain = problem_from_config({"robot": {"kind": "delta"}})[0]
    x = np.vstack([prob.x_guess, plain.x_guess])
    ev = prob.evaluate(x, sample_constraints=True)
    n_plain = plain.evaluate(x, sample_constraints=True).g.shape[1]
    assert ev.g.shape == (2, n_plain + prob.n_grid + 1)
    g_box = ev.g[:, n_plain : n_plain + prob.n_grid]
    g_via = ev.g[:, -1]
    viol = ev.violation[:, [prob.constraint_names.index(k) for k in ("path", "via")]]
    np.testing.assert_allclose(g_box.max(axis=1) * PATH_SCALE, viol[:, 0], atol=1e-15)
    np.testing.assert_allclose(np.maximum(g_via, 0.0) * PATH_SCALE, viol[:, 1], atol=1e-15)


def test_platform_pose_is_called_batched(monkeypatch):
    """The platform positions come from one platform_pose call on all P x N samples, plus
    one per zoom round between the samples: the count does not grow with P."""
    prob = example_with_via()
    robot = prob.robot
    calls = []
    orig = type(robot).platform_pose

    def counting(self, q):
        calls.append(np.shape(q))
        return orig(self, q)

    monkeypatch.setattr(type(robot), "platform_pose", counting)
    rng = np.random.default_rng(1)
    counts = {}
    for n_pop in (1, 40):
        x = np.repeat(prob.x_guess[None], n_pop, axis=0)
        x[:, :-1] += rng.normal(0.0, 0.01, (n_pop, prob.n_var - 1))
        calls.clear()
        prob.evaluate(x)
        counts[n_pop] = len(calls)
        assert calls[0][:2] == (n_pop, prob.n_grid)
    # one call, then the zoom rounds and the parabola's vertex for the box and the via point
    assert counts[1] == counts[40] <= 1 + 2 * (PATH_ZOOM_ROUNDS + 2)


# ----------------------------------------------------------------------------- config


@pytest.mark.parametrize(
    ("path", "match"),
    [
        ({"keep_out_mm": [1, 2, 3]}, r"path.keep_out_mm' = \[1, 2, 3\] must be a box"),
        ({"keep_out_mm": [[0, 0, 0], [1, 1]]}, "must be a box"),
        ({"keep_out_mm": [[0, 0, 0], [1, -1, 1]]}, r"box 1 .* below the second on every axis"),
        ({"keep_out_mm": [[0, 0, math.nan], [1, 1, 1]]}, r"coordinate nan mm outside"),
        ({"keep_out_mm": [[0, 0, 0], [1, 1, 1e6]]}, r"coordinate 1e\+06 mm outside .*10000\]"),
        ({"keep_out_mm": [[[0, 0, 0], [1, 1, 1]]] * 33}, r"33 entries, over the 32 allowed"),
        ({"keep_out_margin_mm": -1}, r"keep_out_margin_mm' = -1 mm is outside .*\[0, 1000\]"),
        ({"via_mm": [[0, 0]]}, "must be a list of points"),
        ({"via_mm": "up"}, "has the wrong type: expected list"),
        ({"via_tolerance_mm": 0}, r"via_tolerance_mm' = 0 mm is outside .*\[0.001, 1000\]"),
        ({"via_tolerance_mm": True}, "has the wrong type"),
        ({"radius_mm": 3}, r"unknown config key 'path.radius_mm'; allowed: keep_out_margin_mm"),
        (
            {"keep_out_mm": [[-200, -200, -1300], [200, 200, -1080]]},
            r"task start: the platform centre .* inside|task start: .* from keep-out box 1",
        ),
        ({"via_mm": [[0, 0, -3000]]}, r"path via point 1 \(\[0.0, 0.0, -3000.0\] mm\) cannot"),
    ],
)
def test_config_errors(path, match):
    cfg = {"robot": {"kind": "delta"}, "path": path}
    with pytest.raises(ParapathInputError, match=match) as info:
        problem_from_config(cfg)
    assert "\n" not in str(info.value)


def test_python_api_errors():
    with pytest.raises(ParapathInputError, match=r"path margin = -0.001 m is outside"):
        PathLimits(keep_out=[[0, 0, 0], [1, 1, 1]], margin=-1e-3)
    with pytest.raises(ParapathInputError, match="path keep_out has shape"):
        PathLimits(keep_out=[[0, 0, 0]])
    with pytest.raises(ParapathInputError, match=r"must be a parapath\.problem\.PathLimits"):
        TrajectoryProblem(path={"via": [0, 0, 0]})  # type: ignore[arg-type]


def test_samples_on_the_margin_still_see_the_dip_between_them():
    # A design that the optimiser reached on examples/delta_electrical.toml (hybrid,
    # budget 600, before the fix): the samples at u = 0.22 and 0.23 sit on the 5 mm margin
    # (d = margin - 7e-14, within the feasibility tolerance), and between them the centre
    # comes 2.32 mm from the box (a 20001-point grid of the spline). Their entries must be
    # the continuous minimum, not their own values, so the design is infeasible on the
    # samples as on the dense grid.
    p, _ = load_config(EXAMPLES / "delta_electrical.toml")
    x = np.array(
        [
            [0.345763728552149, 0.12425148176776318, -0.09693607062628981,
             -0.06013501336695583, 0.2134241776830575, 0.43563037784654074,
             0.3861527675866295, 0.24873886625506722, -0.15727090378192082,
             -0.24925710042600419, 0.04813236996416276, 0.16315550938542242,
             0.6187658920908338]
        ]
    )  # fmt: skip
    u = np.linspace(0.0, 1.0, 20001)
    pos = p.robot.platform_pose(p.sampling.positions_at(p.sampling.control_points(x), u[None]))[0]
    lo, hi = p.path.boxes[0]
    fine = float(box_signed_distance(pos, lo, hi).min())
    assert fine < p.path.margin - 2e-3  # the dip: 2.32 mm from the box
    ev = p.evaluate(x, sample_constraints=True)
    assert ev.cv[0] > 1e-2  # 2.7 mm / PATH_SCALE (0.1 m)
    d = dynamics(p, x, p.n_grid, singularity=False)
    # Within the zoom's resolution above the true minimum (1e-9 m) and the 20001-point
    # grid's own resolution below it (measured 2.2e-8 m).
    assert -1e-7 <= float(d["keep_out1"].min()) - fine <= 1e-9
