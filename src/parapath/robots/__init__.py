"""Robot models of parapath, one package per robot, and the registry that picks one.

``[robot] kind = "..."`` in a config, ``--robot`` on the CLI and :func:`robot_model` in
Python name a robot by its registry key. Every robot implements
:class:`~parapath.robots.base.RobotModel` (``docs/robots.md``).

=========== ====================================================== =======================
kind        robot                                                  data
=========== ====================================================== =======================
``capaman`` CaPaMan, the Cassino Parallel Manipulator (the paper)  ``capaman/data/*.toml``
``delta``   Delta robot (Clavel), IRB 360-1/1600 geometry          ``delta/data/delta.toml``
=========== ====================================================== =======================
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..errors import ParapathInputError, read_toml
from .base import Joint, JointKind, RobotModel, RobotMotion

__all__ = [
    "ROBOT_KINDS",
    "Joint",
    "JointKind",
    "RobotModel",
    "RobotMotion",
    "load_robot_model",
    "robot_model",
]

#: Registry keys of the robots parapath ships.
ROBOT_KINDS: tuple[str, ...] = ("capaman", "delta")


def _check_kind(kind: Any) -> str:
    if not isinstance(kind, str) or kind not in ROBOT_KINDS:
        raise ParapathInputError(
            f"robot kind = {kind!r} is not known; use one of: {', '.join(ROBOT_KINDS)}"
        )
    return kind


def robot_model(kind: str = "capaman", overrides: Mapping[str, Any] | None = None) -> RobotModel:
    """A robot by registry key, with config overrides of its data file (display units).

    Parameters
    ----------
    kind : {"capaman", "delta"}
    overrides : mapping, optional
        The robot's config section without ``kind``: any subset of its TOML keys
        (``docs/robots.md``); for the Delta also ``forearm_model = "rigid" | "lumped"``.
    """
    kind = _check_kind(kind)
    over = dict(overrides or {})
    over.pop("actuators", None)  # the drives: parapath.actuators (config.problem_from_config)
    if kind == "capaman":
        from .capaman import CapamanModel
        from .capaman.model import robot_from_config

        return CapamanModel(robot_from_config(over))
    from .delta.model import delta_from_config
    from .delta.robot import DeltaModel

    forearm = over.pop("forearm_model", "rigid")
    return DeltaModel(delta_from_config(over), forearm_model=forearm)


def load_robot_model(spec: str | Path | None = None) -> RobotModel:
    """A robot from a registry key (``"delta"``) or a robot TOML file.

    A file may name its robot with a top-level ``kind = "..."`` key (default
    ``"capaman"``); its other keys override that robot's shipped data. ``None`` gives
    CaPaMan.
    """
    if spec is None:
        return robot_model("capaman")
    if isinstance(spec, str) and spec in ROBOT_KINDS:
        return robot_model(spec)
    if not Path(spec).exists():
        raise ParapathInputError(
            f"robot = {str(spec)!r} is neither a known kind ({', '.join(ROBOT_KINDS)}) nor an "
            "existing robot TOML file"
        )
    raw = read_toml(spec, "robot file")
    section = raw.get("robot", raw)
    if not isinstance(section, Mapping):
        raise ParapathInputError(f"robot file {spec}: 'robot' must be a table")
    data = dict(section)
    kind = data.pop("kind", "capaman")
    return robot_model(_check_kind(kind), data)
