"""Tests for parapath.reporting.outputs: trajectory.csv sampling and content, result.json."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import BSpline

import parapath as pp
from parapath.config import load_config, paper_problem
from parapath.problem import CONSTRAINT_NAMES
from parapath.reporting.outputs import (
    RATE_HZ,
    TRAJECTORY_COLUMNS,
    result_to_dict,
    sample_count,
    trajectory_table,
    write_json,
    write_trajectory_csv,
)
from parapath.robots import robot_model
from parapath.robots.capaman.kinematics import forward_kinematics, matrix_from_euler_zyx
from parapath.robots.capaman.model import robot_from_config, robot_to_config

ROOT = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------------- sample_count


@pytest.mark.parametrize(
    ("duration", "n"),
    [
        (1.0, 1001),
        (2.0, 2001),
        (3.0, 3001),
        (1.0005, 1002),  # 1000.5 intervals -> rounded up: spacing 0.9995 ms
        (1.1, 1101),  # 1.1 * 1000 = 1100.0000000000002 in floats: still 1100 intervals
        (0.3, 301),  # 0.3 * 1000 = 300.00000000000006
        (0.001, 2),
        (1.9641781322031704, 1966),
    ],
)
def test_sample_count(duration, n):
    assert sample_count(duration) == n
    assert RATE_HZ == 1000.0


def test_sample_count_is_the_fewest_samples_at_1khz():
    # Spacing T/(N-1) <= 1 ms (slack 1e-15 relative for rounding), and N - 1 samples
    # would not do: N = ceil(1000 T) + 1 (docs/outputs.md).
    rng = np.random.default_rng(0)
    for duration in [*rng.uniform(0.5, 3.0, 200), *np.round(rng.uniform(0.5, 3.0, 200), 3)]:
        n = sample_count(float(duration))
        assert duration / (n - 1) <= 1e-3 * (1 + 1e-12)
        assert duration / (n - 2) > 1e-3 * (1 - 1e-12)
        assert n == math.ceil(round(1000.0 * duration, 9)) + 1


# ---------------------------------------------------------------------- trajectory table


@pytest.fixture(scope="module")
def solved():
    """A short, deterministic optimisation of the paper's (0.8, 0.2) case."""
    problem = paper_problem((0.8, 0.2), "mean_absolute_power")
    return pp.minimize(problem, "slsqp", budget=60)


@pytest.mark.parametrize("which", ["guess", "optimum"])
def test_trajectory_table_consistent(solved, which):
    problem = solved.problem
    x = problem.x_guess if which == "guess" else solved.x
    table = trajectory_table(problem, x)
    n = sample_count(float(x[-1]))
    assert table.shape == (n, len(TRAJECTORY_COLUMNS)) == (n, 25)
    col = {name: table[:, i] for i, name in enumerate(TRAJECTORY_COLUMNS)}

    def triple(fmt: str) -> np.ndarray:
        return np.stack([col[fmt.format(k)] for k in (1, 2, 3)], axis=-1)

    st = problem.states(x, n)
    # Same computation as problem.states (exact equality).
    np.testing.assert_array_equal(col["t"], st["t"])
    for fmt, key in (
        ("alpha{}", "q"),
        ("alpha{}_dot", "q_dot"),
        ("alpha{}_ddot", "q_ddot"),
        ("alpha{}_dddot", "q_dddot"),
        ("tau{}", "tau"),
        ("s{}", "passive"),
    ):
        np.testing.assert_array_equal(triple(fmt), st[key])
    # Independent of parapath's B-spline code: scipy's BSpline on the stored knots and
    # control points (derivative order nu); agreement to 1e-9 relative to each column's scale.
    traj = problem.trajectory(x)[0]
    for nu, fmt in enumerate(("alpha{}", "alpha{}_dot", "alpha{}_ddot", "alpha{}_dddot")):
        ref = BSpline(traj.knots, np.asarray(traj.control_points).T, 4)(col["t"], nu)
        scale = max(1.0, np.abs(ref).max())
        np.testing.assert_allclose(triple(fmt), ref, rtol=0, atol=1e-9 * scale)
    # Pose columns are forward_kinematics of the angle columns (exact).
    pose = forward_kinematics(problem.robot.geometry, triple("alpha{}"))
    np.testing.assert_array_equal(triple("s{}"), pose.stroke)
    np.testing.assert_array_equal(np.stack([col["x"], col["y"], col["z"]], -1), pose.position)
    euler = np.stack([col["yaw"], col["pitch"], col["roll"]], -1)
    np.testing.assert_array_equal(euler, pose.euler_zyx)
    # Z-Y-X convention R = Rz(yaw) Ry(pitch) Rx(roll), checked with explicit elementary
    # rotations (orthonormal matrices: 1e-12).
    for i in (0, n // 3, n - 1):
        yaw, pitch, roll = euler[i]
        c, s = np.cos, np.sin
        rz = np.array([[c(yaw), -s(yaw), 0], [s(yaw), c(yaw), 0], [0, 0, 1]])
        ry = np.array([[c(pitch), 0, s(pitch)], [0, 1, 0], [-s(pitch), 0, c(pitch)]])
        rx = np.array([[1, 0, 0], [0, c(roll), -s(roll)], [0, s(roll), c(roll)]])
        np.testing.assert_allclose(rz @ ry @ rx, pose.rotation[i], atol=1e-12)
        np.testing.assert_allclose(matrix_from_euler_zyx(euler[i]), pose.rotation[i], atol=1e-12)


def test_write_trajectory_csv_round_trips(solved, tmp_path):
    path = write_trajectory_csv(tmp_path / "trajectory.csv", solved.problem, solved.x)
    assert path == tmp_path / "trajectory.csv"
    assert [p.name for p in tmp_path.iterdir()] == ["trajectory.csv"]  # no temp file left
    with path.open(newline="") as fh:
        assert tuple(next(csv.reader(fh))) == TRAJECTORY_COLUMNS
    # "%.17g" round-trips doubles: the file holds the table exactly.
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(data, trajectory_table(solved.problem, solved.x))
    # The documented numpy recipe (docs/outputs.md).
    named = np.genfromtxt(path, delimiter=",", names=True)
    np.testing.assert_array_equal(named["alpha2_dot"], data[:, 5])


# ---------------------------------------------------------------------------- result.json


def _example_configs():
    """Every example config."""
    return sorted((ROOT / "examples").glob("*.toml"))


def _example_results():
    out = [paper_problem((0.8, 0.2), "mean_absolute_power")]
    out += [load_config(p)[0] for p in _example_configs()]
    return out


@pytest.mark.parametrize("index", range(1 + len(_example_configs())))
def test_result_to_dict_json_and_robot(index, tmp_path):
    problem = _example_results()[index]
    res = pp.minimize(problem, "slsqp", budget=30)
    data = result_to_dict(res)
    text = json.dumps(data, allow_nan=False)  # strict JSON: no NaN/inf
    back = json.loads(text)
    assert back == data  # JSON-native values only
    assert back["format"] == "parapath-result/1"
    keys = {"format", "problem", "result", "trajectory_csv", "dense_check", "run", "versions"}
    if problem.actuators is not None:  # the electrical examples: the drive record too
        keys.add("energy_breakdown")
        b = back["energy_breakdown"]
        # The breakdown of the reported energy (same grid: 1e-12 relative, rounding only).
        assert b["electrical"] == pytest.approx(res.energy, rel=1e-12)
        assert back["problem"]["actuators"]["regeneration"] == b["regeneration"]
    assert set(back) == keys
    # CaPaMan's groups, or the robot's own (and path, via) for the Delta example.
    assert set(back["result"]["violations"]) == set(problem.constraint_names)
    if problem.robot.kind == "capaman":
        motor = ("motor_torque", "motor_current", "motor_speed") if problem.actuators else ()
        assert problem.constraint_names == (*CONSTRAINT_NAMES, *motor)
    assert back["result"]["design_vector"] == res.x.tolist()
    assert back["result"]["f"] == res.f and back["result"]["time_s"] == res.time
    assert back["run"]["n_evaluations"] == res.n_evaluations
    assert back["problem"]["objective"]["E0"] == problem.energy_guess
    assert robot_model(problem.robot.kind, back["problem"]["robot"]) == problem.robot
    # write_json writes the same record (atomically, nothing else in the folder).
    path = write_json(tmp_path / "result.json", data)
    assert json.loads(path.read_text()) == back
    assert [p.name for p in tmp_path.iterdir()] == ["result.json"]


def test_result_to_dict_non_finite_values_stay_strict_json(solved):
    # An infeasible run may carry inf; result.json stays strict JSON: null stands for a
    # value that is not finite (docs/outputs.md), never the string "nan".
    from dataclasses import replace

    bad = replace(solved, f=math.inf, cv=math.nan)
    data = result_to_dict(bad)
    text = json.dumps(data, allow_nan=False)
    assert data["result"]["f"] is None and data["result"]["constraint_violation"] is None
    assert '"nan"' not in text and '"inf"' not in text


def test_robot_round_trip_exact_for_any_length():
    robot = robot_from_config({"geometry": {"bar_mm": 109.615}})
    again = robot_from_config(json.loads(json.dumps(robot_to_config(robot))))
    assert again == robot
