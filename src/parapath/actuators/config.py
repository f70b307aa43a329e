"""The drives of a robot from its TOML tables: ``[actuators]`` keys in display units to SI.

:func:`actuators_from_config` checks one table (every key, type, range and the ratio / lead
that fits the joint kind) and builds the :class:`~.drive.ActuatorSet`;
:func:`robot_actuators` layers a robot's shipped table, a robot file's and a config's
overrides. The keys and their units: ``docs/actuators.md``.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from importlib import resources
from typing import Any

import numpy as np

from ..core.errors import ParapathInputError
from ..robots.base import Joint, JointKind
from .drive import RPM, ActuatorSet, Regeneration

__all__ = ["actuators_from_config", "robot_actuators", "shipped_actuator_config"]

# key: (attribute, factor to SI, lower bound, lower bound open, unit shown)
_KEYS: dict[str, tuple[str, float, float, bool, str]] = {
    "gear_efficiency": ("efficiency", 1.0, 0.0, True, ""),
    "rotor_inertia_kg_m2": ("rotor_inertia", 1.0, 0.0, False, "kg m^2"),
    "torque_constant_nm_a": ("torque_constant", 1.0, 0.0, True, "N m/A"),
    "resistance_ohm": ("resistance", 1.0, 0.0, False, "ohm"),
    "viscous_nm_s_rad": ("viscous", 1.0, 0.0, False, "N m s/rad"),
    "coulomb_nm": ("coulomb", 1.0, 0.0, False, "N m"),
    "torque_max_nm": ("torque_max", 1.0, 0.0, True, "N m"),
    "current_max_a": ("current_max", 1.0, 0.0, True, "A"),
    "speed_max_rpm": ("speed_max", RPM, 0.0, True, "rpm"),
}
_TEXT_KEYS = ("motor", "gearbox", "source")
_ALLOWED = (
    "ratio",
    "lead_mm",
    *_KEYS,
    "regeneration",
    "regeneration_efficiency",
    "coulomb_speed_rpm",
    *_TEXT_KEYS,
)


def shipped_actuator_config(kind: str) -> dict[str, Any]:
    """The ``[actuators]`` table of a shipped robot's TOML (``{}`` if it has none)."""
    try:
        text = resources.files(f"parapath.robots.{kind}").joinpath(f"data/{kind}.toml")
        data = tomllib.loads(text.read_text("utf-8"))
    except (ModuleNotFoundError, FileNotFoundError):
        return {}
    return dict(data.get("actuators", {}))


def _values(key: str, value: Any, n: int) -> np.ndarray:
    """A number or a list of n numbers from a config, as (n,) floats."""
    items = value if isinstance(value, list | tuple) else [value]
    ok = all(isinstance(v, int | float) and not isinstance(v, bool) for v in items)
    if not ok or len(items) not in (1, n):
        raise ParapathInputError(
            f"actuators.{key} = {value!r} must be a number or a list of {n} numbers (one per "
            "actuated joint)"
        )
    try:
        return np.broadcast_to(np.array(items, dtype=float), (n,)).copy()
    except OverflowError:
        raise ParapathInputError(f"actuators.{key} = {value!r} is too large") from None


def _merged(section: Mapping[str, Any], overrides: Mapping[str, Any] | None) -> dict[str, Any]:
    """``section`` with the ``overrides`` applied (a lead replaces a ratio and back), checked
    for unknown keys and for being empty."""
    data = dict(section)
    for key, value in (overrides or {}).items():
        if key not in _ALLOWED:
            raise ParapathInputError(
                f"unknown actuators key '{key}'; allowed: {', '.join(_ALLOWED)}"
            )
        if key == "lead_mm":
            data.pop("ratio", None)
        if key == "ratio":
            data.pop("lead_mm", None)
        data[key] = value
    unknown = sorted(set(data) - set(_ALLOWED))
    if unknown:
        raise ParapathInputError(
            f"unknown actuators key '{unknown[0]}'; allowed: {', '.join(_ALLOWED)}"
        )
    if not data:
        raise ParapathInputError(
            "the robot has no [actuators] section: give one (docs/actuators.md) to use the "
            "electrical energy measures or the motor limits"
        )
    return data


def _gear_ratio(data: Mapping[str, Any], joints: Sequence[Joint]) -> np.ndarray:
    """The gear ratios (n,): ``ratio`` for revolute joints, 2 pi / lead for ball screws."""
    n = len(joints)
    missing = [k for k in ("torque_constant_nm_a",) if k not in data]
    if missing or not ({"ratio", "lead_mm"} & set(data)):
        raise ParapathInputError(
            "actuators needs 'ratio' (revolute joints) or 'lead_mm' (ball screws) and "
            "'torque_constant_nm_a'"
        )
    prismatic = np.array([j.kind is JointKind.PRISMATIC for j in joints])
    if "ratio" in data:
        if prismatic.any():
            raise ParapathInputError(
                "actuators.ratio is for revolute joints; the robot's joints "
                f"{[j.name for j, p in zip(joints, prismatic, strict=True) if p]} are "
                "prismatic: give the ball screw's lead_mm instead"
            )
        ratio = _values("ratio", data["ratio"], n)
    else:
        if not prismatic.all():
            raise ParapathInputError(
                "actuators.lead_mm is for prismatic joints (ball screws); the robot's "
                "revolute joints need 'ratio' instead"
            )
        lead = _values("lead_mm", data["lead_mm"], n) * 1e-3
        if np.any(lead <= 0.0) or not np.all(np.isfinite(lead)):
            raise ParapathInputError(
                f"actuators.lead_mm = {data['lead_mm']!r} must be finite and > 0"
            )
        ratio = 2.0 * math.pi / lead
    return ratio


def _drive_constants(data: Mapping[str, Any], n: int) -> dict[str, np.ndarray]:
    """The per-joint constants of :data:`_KEYS` (n,) in SI, defaults filled, ranges checked."""
    kw: dict[str, np.ndarray] = {}
    defaults = {
        "gear_efficiency": 1.0,
        "rotor_inertia_kg_m2": 0.0,
        "resistance_ohm": 0.0,
        "viscous_nm_s_rad": 0.0,
        "coulomb_nm": 0.0,
        "torque_max_nm": math.inf,
        "current_max_a": math.inf,
        "speed_max_rpm": math.inf,
    }
    for key, (attr, factor, lo, lo_open, unit) in _KEYS.items():
        v = _values(key, data.get(key, defaults.get(key)), n) * factor
        bad = (v <= lo) if lo_open else (v < lo)
        if np.any(bad) or np.any(np.isnan(v)):
            rel = ">" if lo_open else ">="
            shown = data.get(key, defaults.get(key))
            raise ParapathInputError(
                f"actuators.{key} = {shown!r} {unit} is not allowed: need {rel} {lo:g} for every "
                "joint; check the datasheet value".replace("  ", " ")
            )
        kw[attr] = v
    if np.any(kw["efficiency"] > 1.0):
        raise ParapathInputError(
            f"actuators.gear_efficiency = {data['gear_efficiency']!r} must be in (0, 1]"
        )
    return kw


def _description(data: Mapping[str, Any]) -> dict[str, str]:
    """The text keys (motor, gearbox, source) of the table."""
    desc = {}
    for key in _TEXT_KEYS:
        if key in data:
            if not isinstance(data[key], str):
                raise ParapathInputError(f"actuators.{key} = {data[key]!r} must be a string")
            desc[key] = data[key]
    return desc


def actuators_from_config(
    section: Mapping[str, Any],
    joints: Sequence[Joint],
    overrides: Mapping[str, Any] | None = None,
) -> ActuatorSet:
    """The drives of a robot from an ``[actuators]`` table (display units in the key names).

    Parameters
    ----------
    section : mapping
        The robot TOML's ``[actuators]`` table (:func:`shipped_actuator_config`).
    joints : sequence of Joint
        The robot's actuated joints: revolute ones take ``ratio``, prismatic ones (ball
        screws) ``lead_mm``.
    overrides : mapping, optional
        Keys replacing those of ``section`` (a config's ``[robot.actuators]``).

    Raises
    ------
    ParapathInputError
        An unknown key, a wrong type, a value out of range, or a ratio / lead that does not
        fit the joint kind, naming the key.
    """
    data = _merged(section, overrides)
    n = len(joints)
    ratio = _gear_ratio(data, joints)
    kw = _drive_constants(data, n)
    eta_r = data.get("regeneration_efficiency", 1.0)
    if isinstance(eta_r, bool) or not isinstance(eta_r, int | float) or not 0 <= eta_r <= 1:
        raise ParapathInputError(
            f"actuators.regeneration_efficiency = {eta_r!r} must be a number in [0, 1]"
        )
    ws = data.get("coulomb_speed_rpm", 1.0)
    if isinstance(ws, bool) or not isinstance(ws, int | float) or not 0 <= ws < math.inf:
        raise ParapathInputError(
            f"actuators.coulomb_speed_rpm = {ws!r} must be a finite number >= 0 (rpm)"
        )
    desc = _description(data)
    return ActuatorSet(
        ratio=ratio,
        regeneration=Regeneration.parse(data.get("regeneration", "none")),
        regeneration_efficiency=float(eta_r),
        coulomb_speed=float(ws) * RPM,
        description=desc,
        **kw,
    )


def robot_actuators(
    robot: Any,
    file_section: Mapping[str, Any] | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> ActuatorSet:
    """The drives of a robot: its shipped ``[actuators]`` table (by ``robot.kind``), then a
    robot file's table, then a config's ``[robot.actuators]`` overrides, key by key."""
    data = shipped_actuator_config(robot.kind)
    for layer in (file_section, overrides):
        if layer:
            data = {**data, **_checked_layer(layer)}
            if "lead_mm" in layer:
                data.pop("ratio", None)
            if "ratio" in layer:
                data.pop("lead_mm", None)
    return actuators_from_config(data, robot.actuated)


def _checked_layer(layer: Mapping[str, Any]) -> dict[str, Any]:
    if not isinstance(layer, Mapping):
        raise ParapathInputError(f"actuators must be a table of drive settings, got {layer!r}")
    for key in layer:
        if key not in _ALLOWED:
            raise ParapathInputError(
                f"unknown actuators key '{key}'; allowed: {', '.join(_ALLOWED)}"
            )
    return dict(layer)
