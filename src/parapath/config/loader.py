"""A config (a TOML file or a mapping) turned into a problem and its optimiser settings."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..actuators import ActuatorSet, robot_actuators
from ..core.errors import ParapathInputError
from ..core.validation import (
    LIMITS,
    check_budget,
    check_int,
    check_real,
    check_seed,
    check_weights,
    read_toml,
)
from ..problem import EnergyMeasure, TrajectoryProblem
from ..robots import _mjcf_model, load_robot_model, robot_model
from ..robots.base import RobotModel
from .presets import DEFAULT_PRESET, PRESETS, OptimizerConfig, check_config_types, merge_config
from .sections import _limits_from_config, _numbers, _path_from_config, _task_from_config


def problem_from_config(
    config: Mapping[str, Any] | None = None, base_dir: Path | None = None
) -> tuple[TrajectoryProblem, OptimizerConfig]:
    """Build the problem and optimizer settings from a config mapping.

    Raises
    ------
    ParapathInputError
        Unknown keys, wrong types, inverted bounds, bad weights, too few control points,
        endpoints outside the limits: a one-line message naming key, value and range.
    """
    config, data = _merged_config(config)
    task_in, user_task = data["task"], config.get("task", {})
    robot, act_file, act_over = _robot_from_config(data, base_dir)
    task = _task_from_config(robot, task_in, user_task)

    obj = data["objective"]
    weights = _numbers("objective.weights", obj["weights"], n=2)
    measure = EnergyMeasure.parse(obj["energy_measure"])
    actuators = _drives_from_config(robot, obj, measure, act_file, act_over)
    t_min, t_max, t_guess = _time_from_config(data["time"])
    limits = _limits_from_config(robot, data["limits"], t_min, t_max)
    tr = data["trajectory"]
    # Not given in the config: TrajectoryProblem's default (DEFAULT_N_CTRL, and with a
    # time-dominant weighting the optimiser refines it: docs/optimizers.md).
    n_ctrl_given: dict[str, Any] = (
        {"n_ctrl": int(tr["n_ctrl"])} if "n_ctrl" in dict(config.get("trajectory", {})) else {}
    )
    path_limits = _path_from_config(data.get("path", {}))
    problem = TrajectoryProblem(
        robot=robot,
        task=task,
        weights=(float(weights[0]), float(weights[1])),
        energy_measure=measure,
        limits=limits,
        time_guess=t_guess,
        **n_ctrl_given,
        n_samples=None if tr.get("n_samples") is None else int(tr["n_samples"]),
        samples_per_span=int(tr["samples_per_span"]),
        zero_acceleration=bool(tr["zero_acceleration"]),
        guess_shape=check_real("config 'trajectory.guess_shape'", tr["guess_shape"]),
        path=path_limits,
        actuators=actuators,
    )
    return problem, _optimizer_from_config(data["optimizer"])


def _merged_config(config: Mapping[str, Any] | None) -> tuple[dict[str, Any], dict[str, Any]]:
    """The user's config (checked types) and its merge onto its preset."""
    from ..core.validation import check_nesting

    check_nesting(config, "config")
    config = dict(config or {})
    rob_in = config.get("robot", {})
    kind = rob_in.get("kind", "capaman") if isinstance(rob_in, Mapping) else "capaman"
    preset = config.pop("preset", DEFAULT_PRESET.get(kind, "paper"))
    if not isinstance(preset, str) or preset not in PRESETS:
        raise ParapathInputError(
            f"preset = {preset!r} is not known; available: {', '.join(sorted(PRESETS))}"
        )
    check_config_types(config)
    data = merge_config(PRESETS[preset], config)
    user_task = config.get("task", {})
    if ("position_start_mm" in user_task) != ("position_end_mm" in user_task):
        raise ParapathInputError(
            "config 'task' needs both position_start_mm and position_end_mm, or neither"
        )
    return config, data


def _robot_from_config(
    data: Mapping[str, Any], base_dir: Path | None
) -> tuple[RobotModel, Mapping[str, Any], Mapping[str, Any] | None]:
    """The robot of ``[robot]`` (a kind with overrides, a robot file or an MJCF/URDF file),
    a robot file's ``[actuators]`` table and the config's ``robot.actuators`` overrides."""
    if not isinstance(data.get("robot", {}), Mapping):
        raise ParapathInputError(
            f"config 'robot' must be a table of robot overrides, got {data['robot']!r}"
        )
    rob = dict(data.get("robot", {}))
    act_over = rob.pop("actuators", None)
    if act_over is not None and not isinstance(act_over, Mapping):
        raise ParapathInputError(
            f"config 'robot.actuators' must be a table of drive settings, got {act_over!r}"
        )
    act_file: Mapping[str, Any] = {}
    if rob.get("kind") in ("mjcf", "urdf"):  # robot.file: the file, relative to the config
        robot = _mjcf_model(rob, base_dir, rob.pop("kind"))
    elif "file" in rob:
        if not isinstance(rob["file"], str):
            raise ParapathInputError(
                f"config 'robot.file' = {rob['file']!r} must be a path (a string)"
            )
        path = Path(rob.pop("file"))
        if base_dir is not None and not path.is_absolute():
            path = base_dir / path
        if set(rob) - {"kind"}:
            raise ParapathInputError("config 'robot' takes either 'file' or overrides, not both")
        robot = load_robot_model(path)
        raw = read_toml(path, "robot file")
        act_file = dict(raw.get("robot", raw)).get("actuators", {}) or {}
        if not isinstance(act_file, Mapping):
            raise ParapathInputError(f"robot file {path}: 'actuators' must be a table")
        if "kind" in rob and rob["kind"] != robot.kind:
            raise ParapathInputError(
                f"config 'robot.kind' = {rob['kind']!r} but the robot file is a {robot.kind!r}"
            )
    else:
        robot = robot_model(rob.pop("kind", "capaman"), rob)
    return robot, act_file, act_over


def _drives_from_config(
    robot: RobotModel,
    obj: Mapping[str, Any],
    measure: EnergyMeasure,
    act_file: Mapping[str, Any],
    act_over: Mapping[str, Any] | None,
) -> ActuatorSet | None:
    """The drive model if the objective asks for it (an electrical measure or
    ``objective.actuators``), else None; overrides without a drive model are an error."""
    actuators = None
    if obj.get("actuators", measure.electrical):
        try:
            actuators = robot_actuators(robot, act_file, act_over)
        except ParapathInputError as exc:
            raise ParapathInputError(f"config 'robot.actuators': {exc}") from None
    elif act_over:
        raise ParapathInputError(
            "config 'robot.actuators' is given but the drive model is off: set "
            "objective.actuators = true or use an electrical energy measure"
        )
    return actuators


def _time_from_config(tm: Mapping[str, Any]) -> tuple[float, float, float]:
    """``[time]``: min_s, max_s and guess_s (s), with 0 < min_s <= max_s."""
    t_min, t_max, t_guess = (
        check_real(f"config 'time.{k}'", tm[k]) for k in ("min_s", "max_s", "guess_s")
    )
    if not (math.isfinite(t_min) and math.isfinite(t_max)) or not (0.0 < t_min <= t_max):
        raise ParapathInputError(
            f"config time bounds min_s = {t_min:g}, max_s = {t_max:g} are not allowed: need "
            "0 < min_s <= max_s"
        )
    return t_min, t_max, t_guess


def _optimizer_from_config(o: Mapping[str, Any]) -> OptimizerConfig:
    """``[optimizer]``: method, budget, pop_size, generations and seed, checked."""
    from ..optimizers.api import METHODS

    if o.get("method", "hybrid") not in METHODS:
        raise ParapathInputError(
            f"config 'optimizer.method' = {o['method']!r} is not known; use one of: "
            f"{', '.join(METHODS)}"
        )

    check_budget(o.get("budget"), "config 'optimizer.budget'")
    for key in ("pop_size", "generations"):
        if key in o:
            lo, hi, why = LIMITS[key]
            check_int(f"config 'optimizer.{key}'", o[key], int(lo), int(hi), why)
    check_seed(o.get("seed", 0), "config 'optimizer.seed'")
    return OptimizerConfig(
        method=str(o.get("method", "hybrid")),
        seed=int(o.get("seed", 0)),
        budget=o.get("budget"),
        pop_size=o.get("pop_size"),
        generations=o.get("generations"),
    )


def load_config(path: str | Path) -> tuple[TrajectoryProblem, OptimizerConfig]:
    """Load a problem config file (TOML); see the module docstring for the layout."""
    data = read_toml(path, "config file")
    return problem_from_config(data, base_dir=Path(path).parent)


def paper_problem(
    weights: tuple[float, float] = (0.8, 0.2),
    energy_measure: str | EnergyMeasure = EnergyMeasure.MEAN_ABSOLUTE_POWER,
    **trajectory: Any,
) -> TrajectoryProblem:
    """The paper's Section 5 example with the given weighting and energy measure.

    Extra keyword arguments override ``[trajectory]`` settings (``n_ctrl``, ``n_samples``,
    ``samples_per_span``, ``zero_acceleration``, ``guess_shape``).
    """
    w = check_weights(weights)  # exactly two, finite, >= 0
    cfg: dict[str, Any] = {
        "objective": {
            "weights": [w[0], w[1]],
            "energy_measure": EnergyMeasure.parse(energy_measure).value,
        }
    }
    if trajectory:
        cfg["trajectory"] = dict(trajectory)
    return problem_from_config(cfg)[0]
