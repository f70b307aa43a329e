"""Reading robot data files: numbers, vectors and overrides, with one-line errors.

Every robot's TOML (``robots/<kind>/data/<kind>.toml``) is merged with a user's overrides by
:func:`merge_config` (unknown keys refused) and its values read by :func:`config_number` and
:func:`config_vector`, which name the key and the expected type when a value is wrong.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..core.errors import ParapathInputError

__all__ = ["config_number", "config_vector", "exact_display", "merge_config"]


def config_number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParapathInputError(f"{where} = {value!r} must be a number")
    try:
        return float(value)
    except OverflowError:  # a TOML integer beyond the float range
        raise ParapathInputError(f"{where} = {value!r} is too large") from None


def config_vector(where: str, value: Any, n: int) -> np.ndarray:
    ok = (
        isinstance(value, list | tuple)
        and len(value) == n
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    )
    if not ok:
        raise ParapathInputError(f"{where} = {value!r} must be a list of {n} numbers")
    return np.array([config_number(f"{where}[{i}]", v) for i, v in enumerate(value)])


def exact_display(value: float, factor: float, back: Any) -> float:
    """``value * factor`` (SI to display units, e.g. m to mm), nudged by a few ulps so that
    ``back(result) == value`` exactly: a record in display units rebuilds the same robot
    bit for bit (``to_config``)."""
    edge = value * factor
    for _ in range(8):
        if back(edge) == value:
            return edge
        edge = float(np.nextafter(edge, np.inf if back(edge) < value else -np.inf))
    return value * factor


def merge_config(
    base: dict[str, Any], override: Mapping[str, Any], label: str, where: str = ""
) -> dict[str, Any]:
    """``base`` with the keys of ``override`` replaced, recursively; an unknown key or a
    value where a table belongs is an error naming the key and the allowed ones."""
    out = dict(base)
    for key, value in override.items():
        path = f"{where}{key}"
        if key not in base:
            allowed = ", ".join(sorted(base))
            raise ParapathInputError(f"unknown {label} config key '{path}'; allowed: {allowed}")
        if isinstance(base[key], dict):
            if not isinstance(value, Mapping):
                raise ParapathInputError(f"{label} config '{path}' must be a table, got {value!r}")
            out[key] = merge_config(base[key], value, label, f"{path}.")
        else:
            out[key] = value
    return out
