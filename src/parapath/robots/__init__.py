"""Robot models of parapath, one package per robot, and the registry that picks one.

``[robot] kind = "..."`` in a config, ``--robot`` on the CLI and :func:`robot_model` in
Python name a robot by its registry key. Every robot implements
:class:`~parapath.robots.base.RobotModel` (``docs/robots.md``).

=========== ====================================================== =======================
kind        robot                                                  data
=========== ====================================================== =======================
``capaman`` CaPaMan, the Cassino Parallel Manipulator (the paper)  ``capaman/data/*.toml``
``delta``   Delta robot (Clavel), IRB 360-1/1600 geometry          ``delta/data/delta.toml``
``mjcf``    any closed-chain MJCF model (``docs/mjcf.md``)          the user's MJCF file
``urdf``    a URDF tree plus its loop closures (``docs/mjcf.md``)   the user's URDF file
=========== ====================================================== =======================
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..core.errors import ParapathInputError
from ..core.validation import read_toml
from .base import Joint, JointKind, RobotModel, RobotMotion

__all__ = [
    "MODEL_KINDS",
    "ROBOT_KINDS",
    "Joint",
    "JointKind",
    "RobotModel",
    "RobotMotion",
    "load_robot_model",
    "robot_model",
]

#: Registry keys of the robots parapath ships (with their data).
ROBOT_KINDS: tuple[str, ...] = ("capaman", "delta")
#: Every registry key: the shipped robots and ``"mjcf"`` (a robot from the user's file).
MODEL_KINDS: tuple[str, ...] = (*ROBOT_KINDS, "mjcf", "urdf")
#: Robots from the user's file (MjcfModel), their config keys.
FILE_KINDS: tuple[str, ...] = ("mjcf", "urdf")
_MJCF_KEYS = ("file", "actuated", "platform", "name", "lock", "closures", "threads")


def _check_kind(kind: Any) -> str:
    if not isinstance(kind, str) or kind not in MODEL_KINDS:
        raise ParapathInputError(
            f"robot kind = {kind!r} is not known; use one of: {', '.join(MODEL_KINDS)}"
        )
    return kind


def _mjcf_model(
    over: Mapping[str, Any], base_dir: Path | None = None, kind: str = "mjcf"
) -> RobotModel:
    """``kind = "mjcf"`` or ``"urdf"``: ``file`` (relative to ``base_dir``), optional
    ``actuated`` (joint names, or ``"from-file"``: the default when the file has
    ``<actuator>`` elements), ``platform``, ``name``, ``lock`` (passive joints),
    ``closures`` (``[{frames = [a, b], type = "ball"}, ...]``) and ``threads`` (of
    :meth:`MjcfModel.motion`, default 1)."""
    from .mjcf import MjcfModel

    unknown = sorted(set(over) - set(_MJCF_KEYS))
    if unknown:
        raise ParapathInputError(
            f"unknown {kind} robot config key '{unknown[0]}'; allowed: {', '.join(_MJCF_KEYS)}"
        )
    if "file" not in over:
        raise ParapathInputError(
            f"robot kind = '{kind}' needs 'file' (the {kind.upper()} path) and, unless the "
            "file has <actuator> elements, 'actuated' (the list of actuated joint names)"
        )
    file = over["file"]
    if not isinstance(file, str | Path):
        raise ParapathInputError(f"{kind} robot 'file' = {file!r} must be a path (a string)")
    path = Path(file)
    if base_dir is not None and not path.is_absolute():
        path = base_dir / path
    actuated = over.get("actuated")
    if actuated is not None and actuated != "from-file" and not isinstance(actuated, list | tuple):
        raise ParapathInputError(
            f"{kind} robot 'actuated' = {actuated!r} must be a list of joint names or "
            '"from-file" (the file\'s <actuator> elements)'
        )
    for key in ("platform", "name"):
        if key in over and not isinstance(over[key], str):
            raise ParapathInputError(f"{kind} robot '{key}' = {over[key]!r} must be a string")
    threads = over.get("threads", 1)
    if isinstance(threads, bool) or not isinstance(threads, int) or not 1 <= threads <= 1024:
        raise ParapathInputError(
            f"{kind} robot 'threads' = {threads!r} must be a whole number in [1, 1024] (worker "
            "threads of the inverse dynamics; 1 is the default)"
        )
    return MjcfModel(
        path,
        actuated if actuated is None or isinstance(actuated, str) else list(actuated),
        over.get("platform"),
        over.get("name"),
        threads=threads,
        urdf=kind == "urdf",
        lock=over.get("lock") or (),
        closures=over.get("closures") or (),
    )


def robot_model(kind: str = "capaman", overrides: Mapping[str, Any] | None = None) -> RobotModel:
    """A robot by registry key, with config overrides of its data file (display units).

    Parameters
    ----------
    kind : {"capaman", "delta", "mjcf", "urdf"}
    overrides : mapping, optional
        The robot's config section without ``kind``: any subset of its TOML keys
        (``docs/robots.md``); for the Delta also ``forearm_model = "rigid" | "lumped"``;
        for ``"mjcf"`` and ``"urdf"`` ``file`` and optionally ``actuated``, ``platform``,
        ``name``, ``lock``, ``closures``, ``threads`` (``docs/mjcf.md``).
        ``robot_model(robot.kind, robot.to_config())`` rebuilds any robot.
    """
    kind = _check_kind(kind)
    over = dict(overrides or {})
    over.pop("actuators", None)  # the drives: parapath.actuators (config.problem_from_config)
    if kind in FILE_KINDS:
        return _mjcf_model(over, kind=kind)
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
    if kind in FILE_KINDS:  # its MJCF or URDF file is relative to the robot file
        return _mjcf_model(data, Path(spec).parent, kind)
    return robot_model(_check_kind(kind), data)
