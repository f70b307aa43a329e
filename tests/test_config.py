"""Tests for parapath.config (presets, TOML configs, input validation)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from parapath.config import (
    PAPER_WEIGHTS,
    PRESETS,
    OptimizerConfig,
    load_config,
    paper_problem,
    problem_from_config,
)
from parapath.core.errors import ParapathInputError
from parapath.problem import EnergyMeasure
from parapath.robots.capaman.kinematics import forward_kinematics
from parapath.robots.capaman.model import default_robot

DEG = math.pi / 180.0


def assert_section5(problem) -> None:
    """The paper's Section 5 example (paper-notes section 7)."""
    # Degrees -> radians: one multiplication, rounding only (1e-15 rad).
    np.testing.assert_allclose(np.degrees(problem.task.start), [60, 50, 80], atol=1e-12)
    np.testing.assert_allclose(np.degrees(problem.task.end), [90, 120, 100], atol=1e-12)
    assert problem.time_guess == 2.0
    assert (problem.limits.time_min, problem.limits.time_max) == (1.0, 3.0)
    assert problem.energy_measure is EnergyMeasure.MEAN_ABSOLUTE_POWER
    assert problem.weights == (0.8, 0.2)
    assert problem.n_ctrl == 8
    assert problem.n_samples == 101
    assert problem.zero_acceleration is False
    assert problem.robot.data == default_robot()


def test_paper_preset_values():
    assert PAPER_WEIGHTS == ((0.8, 0.2), (0.5, 0.5), (0.2, 0.8))
    assert "paper" in PRESETS
    problem, opt = problem_from_config()
    assert_section5(problem)
    assert opt == OptimizerConfig(method="hybrid", seed=0)
    assert_section5(problem_from_config({"preset": "paper"})[0])
    assert_section5(paper_problem())


@pytest.mark.parametrize("weights", PAPER_WEIGHTS)
def test_paper_problem_weights(weights):
    problem = paper_problem(weights)
    assert problem.weights == pytest.approx(weights, rel=1e-15)  # normalisation rounding
    assert problem.energy_measure is EnergyMeasure.MEAN_ABSOLUTE_POWER


def test_presets_are_not_mutated():
    before = repr(PRESETS)
    problem_from_config({"objective": {"weights": [1.0, 3.0]}, "time": {"max_s": 4.0}})
    assert repr(PRESETS) == before


def test_load_toml_file(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text(
        """
preset = "paper"

[task]
alpha_start_deg = [70, 60, 80]
alpha_end_deg = [95, 110, 100]

[objective]
weights = [1, 3]
energy_measure = "torque_squared"

[time]
guess_s = 1.5
min_s = 1.0
max_s = 2.5

[trajectory]
n_ctrl = 9
n_samples = 151
zero_acceleration = true
guess_shape = 0.5

[limits]
torque_max_nm = [1.0, 2.0, 3.0]
torque_min_nm = -1.5
velocity_max_deg_s = 180
acceleration_max_deg_s2 = 360
jerk_max_deg_s3 = 720
min_singularity = 0.2

[optimizer]
method = "ga"
seed = 7
pop_size = 40
""",
        encoding="utf-8",
    )
    problem, opt = load_config(path)
    np.testing.assert_allclose(problem.task.start, np.radians([70, 60, 80]), atol=1e-15)
    np.testing.assert_allclose(problem.task.end, np.radians([95, 110, 100]), atol=1e-15)
    assert problem.weights == pytest.approx((0.25, 0.75), rel=1e-15)  # normalised
    assert problem.energy_measure is EnergyMeasure.TORQUE_SQUARED
    assert (problem.time_guess, problem.limits.time_min, problem.limits.time_max) == (
        1.5,
        1.0,
        2.5,
    )
    assert (problem.n_ctrl, problem.n_samples, problem.zero_acceleration) == (9, 151, True)
    assert problem.guess_shape == 0.5
    lim = problem.limits
    np.testing.assert_array_equal(lim.torque_max, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(lim.torque_min, [-1.5, -1.5, -1.5])  # scalar broadcast
    # deg -> rad conversions: rounding only (1e-15 relative).
    assert lim.velocity_max == pytest.approx(math.pi, rel=1e-15)
    assert lim.acceleration_max == pytest.approx(2 * math.pi, rel=1e-15)
    assert lim.jerk_max == pytest.approx(4 * math.pi, rel=1e-15)
    assert lim.min_singularity == 0.2
    assert opt == OptimizerConfig(method="ga", seed=7, pop_size=40)
    # The loaded problem evaluates: f(guess) = 1 (rounding, 1e-12).
    assert problem.evaluate(problem.x_guess).f[0] == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("layout", ["top-level", "robot-table"])
def test_robot_file_relative_to_config(tmp_path, monkeypatch, layout):
    sub = tmp_path / "configs"
    sub.mkdir()
    body = "[geometry]\nplatform_radius_mm = 112.0\n\n[platform]\nmass_kg = 0.5\n"
    if layout == "robot-table":
        body = body.replace("[geometry]", "[robot.geometry]").replace(
            "[platform]", "[robot.platform]"
        )
    (sub / "robot.toml").write_text(body, encoding="utf-8")
    (sub / "run.toml").write_text('[robot]\nfile = "robot.toml"\n', encoding="utf-8")
    monkeypatch.chdir(tmp_path)  # the file is not in the working directory
    problem, _ = load_config("configs/run.toml")
    # mm -> m: rounding only (1e-15 m).
    assert problem.robot.geometry.platform_radius == pytest.approx(0.112, abs=1e-15)
    assert problem.robot.data.masses.platform.mass == 0.5
    assert problem.robot.geometry.crank == default_robot().geometry.crank  # untouched default


def test_robot_overrides_inline():
    problem, _ = problem_from_config({"robot": {"payload": {"mass_kg": 0.2}}})
    assert problem.robot.data.masses.payload.mass == 0.2


def test_cartesian_task(tmp_path):
    geo = default_robot().geometry
    p0 = forward_kinematics(geo, np.radians([60.0, 50.0, 80.0])).position
    p1 = forward_kinematics(geo, np.radians([90.0, 120.0, 100.0])).position
    fmt = lambda p: "[" + ", ".join(repr(float(v) * 1e3) for v in p) + "]"  # noqa: E731
    path = tmp_path / "cartesian.toml"
    path.write_text(
        f"[task]\nposition_start_mm = {fmt(p0)}\nposition_end_mm = {fmt(p1)}\n",
        encoding="utf-8",
    )
    problem, _ = load_config(path)
    # Inverse kinematics converges to 1e-12 m; mm -> m rounding ~1e-17 m: spec 1e-9 m.
    np.testing.assert_allclose(
        forward_kinematics(geo, problem.task.start).position, p0, rtol=0, atol=1e-9
    )
    np.testing.assert_allclose(
        forward_kinematics(geo, problem.task.end).position, p1, rtol=0, atol=1e-9
    )


# ------------------------------------------------------------------------------ bad input

BAD_CONFIGS = {
    "unknown top-level key": ({"solver": {}}, ["'solver'"]),
    "unknown key in section": ({"time": {"max_seconds": 3}}, ["time.max_seconds"]),
    "wrong type": ({"time": {"min_s": "1"}}, ["time.min_s", "'1'"]),
    "wrong type bool for int": ({"trajectory": {"n_ctrl": True}}, ["trajectory.n_ctrl", "True"]),
    "section not a table": ({"time": 3}, ["'time'", "3"]),
    "inverted time bounds": (
        {"time": {"min_s": 3.0, "max_s": 1.0}},
        ["min_s = 3", "max_s = 1"],
    ),
    "inverted torque bounds": (
        {"limits": {"torque_min_nm": 1.0, "torque_max_nm": -1.0}},
        ["torque_min", "torque_max", "1.0", "-1.0"],
    ),
    "negative weight": ({"objective": {"weights": [-0.5, 1.0]}}, ["weights", "-0.5"]),
    "nan weight": ({"objective": {"weights": [math.nan, 1.0]}}, ["weights", "nan"]),
    "both weights zero": ({"objective": {"weights": [0.0, 0.0]}}, ["weights", "0.0, 0.0"]),
    "one weight": ({"objective": {"weights": [1.0]}}, ["weights", "[1.0]"]),
    "n_ctrl too small": ({"trajectory": {"n_ctrl": 4}}, ["n_ctrl = 4"]),
    "n_ctrl too small zero acc": (
        {"trajectory": {"n_ctrl": 6, "zero_acceleration": True}},
        ["n_ctrl = 6"],
    ),
    "even n_samples": ({"trajectory": {"n_samples": 100}}, ["n_samples = 100"]),
    "start outside crank limits": (
        {"task": {"alpha_start_deg": [30, 50, 80]}},
        ["task start: alpha1 = 30 deg", "[45, 135] deg"],
    ),
    "end outside crank limits": (
        {"task": {"alpha_end_deg": [90, 140, 100]}},
        ["task end: alpha2 = 140 deg", "[45, 135] deg"],
    ),
    "unknown energy measure": (
        {"objective": {"energy_measure": "joules"}},
        ["energy_measure", "'joules'"],
    ),
    "unknown preset": ({"preset": "paper2"}, ["preset", "'paper2'"]),
    "position start without end": (
        {"task": {"position_start_mm": [0.0, 0.0, 170.0]}},
        ["position_start_mm", "position_end_mm"],
    ),
    "position end without start": (
        {"task": {"position_end_mm": [0.0, 0.0, 170.0]}},
        ["position_start_mm", "position_end_mm"],
    ),
    "unreachable height": (
        {"task": {"position_start_mm": [0.0, 0.0, 500.0], "position_end_mm": [0, 0, 170]}},
        ["500.000"],
    ),
    "unreachable radius": (
        {"task": {"position_start_mm": [0, 0, 170], "position_end_mm": [300.0, 0.0, 170.0]}},
        ["300.000"],
    ),
    "missing robot file": ({"robot": {"file": "/nonexistent/robot.toml"}}, ["robot.toml"]),
    "unknown robot key": ({"robot": {"geometri": {}}}, ["geometri"]),
    "time guess outside bounds": ({"time": {"guess_s": 5.0}}, ["time_guess", "5"]),
    "negative seed": ({"optimizer": {"seed": -1}}, ["optimizer.seed", "-1"]),
}


@pytest.mark.parametrize(("config", "expected"), BAD_CONFIGS.values(), ids=BAD_CONFIGS.keys())
def test_bad_config_raises_one_line_error(config, expected):
    with pytest.raises(ParapathInputError) as info:
        problem_from_config(config)
    msg = str(info.value)
    assert "\n" not in msg
    for part in expected:
        assert part in msg, (part, msg)


def test_nan_weight_from_toml(tmp_path):
    path = tmp_path / "nan.toml"
    path.write_text("[objective]\nweights = [nan, 0.2]\n", encoding="utf-8")
    with pytest.raises(ParapathInputError) as info:
        load_config(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert "objective.weights" in msg and "nan" in msg


def test_missing_config_file(tmp_path):
    path = tmp_path / "absent.toml"
    with pytest.raises(ParapathInputError) as info:
        load_config(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert str(path) in msg


def test_config_path_is_directory(tmp_path):
    with pytest.raises(ParapathInputError) as info:
        load_config(tmp_path)
    assert "\n" not in str(info.value)
    assert str(tmp_path) in str(info.value)


@pytest.mark.parametrize(
    "text",
    ["[time\nmin_s = 1\n", "weights = \n", "[time]\nmin_s = 1\nmin_s = 2\n", '[task]\nx = "a\n'],
    ids=["unclosed-table", "missing-value", "duplicate-key", "unclosed-string"],
)
def test_invalid_toml(tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ParapathInputError) as info:
        load_config(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert str(path) in msg and "not valid TOML" in msg


def test_invalid_robot_toml(tmp_path):
    (tmp_path / "robot.toml").write_text("[geometry\n", encoding="utf-8")
    (tmp_path / "run.toml").write_text('[robot]\nfile = "robot.toml"\n', encoding="utf-8")
    with pytest.raises(ParapathInputError) as info:
        load_config(tmp_path / "run.toml")
    assert "\n" not in str(info.value)
    assert "robot.toml" in str(info.value)


# ------------------------------------------------------------------------------ known src bugs

MORE_BAD_CONFIGS = {
    # config.py does not type-check the [robot] section: dict(3) / dict("x.toml").
    "robot not a table (int)": ({"robot": 3}, ["robot"]),
    "robot not a table (str)": ({"robot": "robot.toml"}, ["robot"]),
    # _numbers(..., n=None) accepts any length; np.broadcast_to then raises ValueError.
    "torque list of two": ({"limits": {"torque_max_nm": [1.0, 2.0]}}, ["torque_max_nm"]),
    # inverse-kinematics messages do not name the config key.
    "unreachable target names key": (
        {"task": {"position_start_mm": [0.0, 0.0, 500.0], "position_end_mm": [0, 0, 170]}},
        ["position_start_mm", "500"],
    ),
    # Limits reports rad/s under the attribute name, not the config key in deg/s.
    "negative velocity names key": (
        {"limits": {"velocity_max_deg_s": -5.0}},
        ["velocity_max_deg_s", "-5"],
    ),
}


@pytest.mark.parametrize(
    ("config", "expected"), MORE_BAD_CONFIGS.values(), ids=MORE_BAD_CONFIGS.keys()
)
def test_more_bad_config_classes(config, expected):
    with pytest.raises(ParapathInputError) as info:
        problem_from_config(config)
    msg = str(info.value)
    assert "\n" not in msg
    for part in expected:
        assert part in msg, (part, msg)
