"""Expanding a sweep into its runs: the axis groups combined, each run's config resolved.

:func:`resolve_runs` turns a :class:`~.spec.SweepSpec` into :class:`~.spec.RunSpec` s: the
base config with the fixed settings and one value of every axis group (``product`` or
``zip``), counted before they are made (:data:`~.spec.MAX_RUNS`), each with its key (a hash
of the resolved config and every file it reads, :mod:`.inputs`) and, with ``check``, its
config checked against the robot (a refused run becomes a failed row, not an error).
"""

from __future__ import annotations

import copy
import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ...core.errors import ParapathInputError
from .spec import RunSpec, SweepSpec, _combinations, _set_key, config_key

__all__ = ["resolve_runs"]


def _canonical(config: Mapping[str, Any]) -> str:
    return json.dumps(config, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _resolved(config: dict[str, Any]) -> dict[str, Any]:
    """The config with its preset merged in (what problem_from_config builds from)."""
    from ...config import DEFAULT_PRESET, PRESETS, merge_config

    rob = config.get("robot", {})
    kind = rob.get("kind", "capaman") if isinstance(rob, Mapping) else "capaman"
    preset = config.get("preset", DEFAULT_PRESET.get(kind, "paper"))
    if not isinstance(preset, str) or preset not in PRESETS:
        return copy.deepcopy(config)  # refused by problem_from_config, naming it
    out = merge_config(PRESETS[preset], {k: v for k, v in config.items() if k != "preset"})
    out["preset"] = preset
    user_task = config.get("task", {})
    if isinstance(user_task, Mapping) and user_task:
        # problem_from_config reads the task the user gave: positions replace the preset's
        # task, joint angles complete it.
        if any(k.startswith("position_") for k in user_task):
            out["task"] = copy.deepcopy(dict(user_task))
        else:
            out["task"] = {k: v for k, v in out["task"].items() if not k.startswith("position_")}
    return out


def _check_robot_keys(config: Mapping[str, Any]) -> None:
    """Robot overrides against the robot's own data layout (unknown keys named)."""
    from ...robots import ROBOT_KINDS, robot_model

    rob = config.get("robot", {})
    if not isinstance(rob, Mapping) or "file" in rob:
        return
    kind = rob.get("kind", "capaman")
    if kind not in ROBOT_KINDS:
        return
    layout = robot_model(kind).to_config()
    for section, keys in rob.items():
        if section in ("kind", "forearm_model", "actuators"):
            continue  # the drives: checked per run (problem_from_config), naming the key
        if section not in layout or not isinstance(keys, Mapping):
            raise ParapathInputError(
                f"sweep key 'robot.{section}': not a section of the {kind} robot; "
                f"sections: {', '.join(sorted(layout))}"
            )
        allowed = layout[section] if isinstance(layout[section], Mapping) else {}
        for k in keys:
            if k not in allowed:
                raise ParapathInputError(
                    f"sweep key 'robot.{section}.{k}': unknown {kind} robot key; allowed in "
                    f"[{section}]: {', '.join(sorted(allowed))}"
                )


def resolve_runs(spec: SweepSpec, *, check: bool = True) -> list[RunSpec]:
    """Expand a sweep into its runs, each with its resolved config and key.

    Parameters
    ----------
    spec : SweepSpec
    check : bool
        Build each run's problem (``problem_from_config``) so that a config the robot
        refuses (an unreachable goal, ...) is marked with its one-line error and not started.

    Raises
    ------
    ParapathInputError
        Unknown robot keys, or every run refused (the first run's error).
    """
    from ...config import problem_from_config
    from .inputs import run_identity

    runs = []
    digests: dict[Path, str] = {}
    robot_keys_checked = False
    for index, combo in enumerate(_combinations(spec)):
        config = copy.deepcopy(spec.base)
        swept: dict[str, Any] = {}
        for group, i in combo:
            for a in group:
                if a.labels is not None:
                    swept[a.group] = a.labels[i]
        for group, i in combo:
            for a in group:
                v = a.values[i]
                _set_key(config, config_key(a.key), v)
                comps = v if isinstance(v, list) else [v]
                swept.update(zip(a.columns, comps, strict=True))
        if not robot_keys_checked:
            _check_robot_keys(config)
            robot_keys_checked = True
        resolved = _resolved(config)
        rob = resolved.get("robot", {})
        if isinstance(rob, dict) and isinstance(rob.get("file"), str):
            rob["file"] = str((spec.base_dir / rob["file"]).resolve())
        # Every input by content (robot, included and mesh files), the version, the kernel.
        identity = run_identity(resolved, digests)
        key = hashlib.sha256(_canonical(identity).encode()).hexdigest()
        error = None
        if check:
            try:
                problem_from_config(resolved, base_dir=spec.base_dir)
            except ParapathInputError as exc:
                error = str(exc)
        runs.append(RunSpec(index, key, resolved, swept, error))
    if check and runs and all(r.error is not None for r in runs):
        raise ParapathInputError(f"every run of the sweep is refused; run 1: {runs[0].error}")
    return runs
