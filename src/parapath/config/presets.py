"""The named presets of a config (``paper``, ``delta``, ``mjcf``), the keys and types a
config may hold, the optimiser section."""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..core.errors import ParapathInputError
from ..robots.capaman.model import (
    PAPER_DURATION,
    PAPER_END_DEG,
    PAPER_START_DEG,
)
from .sections import _JOINT_KEY

#: The three weightings (w1, w2) of the paper's Table 2.
PAPER_WEIGHTS = ((0.8, 0.2), (0.5, 0.5), (0.2, 0.8))


#: Named presets. ``paper``: Section 5 with the energy measure that reproduces Table 2.
PRESETS: dict[str, dict[str, Any]] = {
    "paper": {
        "task": {
            "alpha_start_deg": list(PAPER_START_DEG),
            "alpha_end_deg": list(PAPER_END_DEG),
        },
        "objective": {"weights": [0.8, 0.2], "energy_measure": "mean_absolute_power"},
        "time": {"guess_s": PAPER_DURATION, "min_s": 1.0, "max_s": 3.0},
        "trajectory": {
            "n_ctrl": 8,
            "samples_per_span": 25,
            "zero_acceleration": False,
            "guess_shape": 0.0,
        },
        "limits": {"min_singularity": 0.1},
        "robot": {},
        "optimizer": {"method": "hybrid", "seed": 0},
    },
    # A Delta pick-to-place move: the outbound ground segment of the Adept cycle (305 mm
    # across at 1.1 m below the base), rest to rest.
    "delta": {
        "task": {
            "position_start_mm": [-152.5, 0.0, -1100.0],
            "position_end_mm": [152.5, 0.0, -1100.0],
        },
        "objective": {"weights": [0.5, 0.5], "energy_measure": "absolute"},
        "time": {"guess_s": 0.5, "min_s": 0.1, "max_s": 1.0},
        "trajectory": {
            "n_ctrl": 8,
            "samples_per_span": 25,
            "zero_acceleration": False,
            "guess_shape": 0.0,
        },
        "limits": {"min_singularity": 0.05},
        "robot": {"kind": "delta"},
        "optimizer": {"method": "hybrid", "seed": 0},
    },
    # A robot from an MJCF file (docs/mjcf.md): no task of its own (the config gives it);
    # the singularity bound is off, as the MJCF measure is scaled differently from the
    # closed forms' (give limits.min_singularity for the file's mechanism).
    "mjcf": {
        "task": {},
        "objective": {"weights": [0.5, 0.5], "energy_measure": "absolute"},
        "time": {"guess_s": 1.0, "min_s": 0.2, "max_s": 5.0},
        "trajectory": {
            "n_ctrl": 8,
            "samples_per_span": 25,
            "zero_acceleration": False,
            "guess_shape": 0.0,
        },
        "limits": {"min_singularity": 0.0},
        "robot": {"kind": "mjcf"},
        "optimizer": {"method": "hybrid", "seed": 0},
    },
}


#: The preset a config starts from when it names none: by its robot kind.
DEFAULT_PRESET = {"capaman": "paper", "delta": "delta", "mjcf": "mjcf", "urdf": "mjcf"}


CONFIG_SCHEMA: dict[str, dict[str, tuple[type, ...]]] = {
    "task": {
        "alpha_start_deg": (list,),
        "alpha_end_deg": (list,),
        "theta_start_deg": (list,),
        "theta_end_deg": (list,),
        "position_start_mm": (list,),
        "position_end_mm": (list,),
        "orientation_start_deg": (list,),
        "orientation_end_deg": (list,),
    },
    "objective": {"weights": (list,), "energy_measure": (str,), "actuators": (bool,)},
    "time": {"guess_s": (int, float), "min_s": (int, float), "max_s": (int, float)},
    "trajectory": {
        "n_ctrl": (int,),
        "n_samples": (int,),
        "samples_per_span": (int,),
        "zero_acceleration": (bool,),
        "guess_shape": (int, float),
    },
    "limits": {
        "torque_max_nm": (int, float, list),
        "torque_min_nm": (int, float, list),
        "velocity_max_deg_s": (int, float),
        "acceleration_max_deg_s2": (int, float),
        "jerk_max_deg_s3": (int, float),
        "force_max_n": (int, float, list),
        "force_min_n": (int, float, list),
        "velocity_max_mm_s": (int, float),
        "acceleration_max_mm_s2": (int, float),
        "jerk_max_mm_s3": (int, float),
        "min_singularity": (int, float),
    },
    "path": {
        "keep_out_mm": (list,),
        "keep_out_margin_mm": (int, float),
        "via_mm": (list,),
        "via_tolerance_mm": (int, float),
    },
    "optimizer": {
        "method": (str,),
        "seed": (int,),
        "budget": (int,),
        "pop_size": (int,),
        "generations": (int,),
    },
}


@dataclass(frozen=True)
class OptimizerConfig:
    """The ``[optimizer]`` section: method name, seed and optional budget settings."""

    method: str = "hybrid"
    seed: int = 0
    budget: int | None = None
    pop_size: int | None = None
    generations: int | None = None

    @property
    def options(self) -> dict[str, int]:
        """The method options the config sets (``pop_size``, ``generations``)."""
        given = (("pop_size", self.pop_size), ("generations", self.generations))
        return {k: v for k, v in given if v is not None}


def _type_name(types: tuple[type, ...]) -> str:
    names = {int: "integer", float: "number", list: "list", str: "string", bool: "true/false"}
    return " or ".join(dict.fromkeys(names[t] for t in types))


def check_config_types(data: Mapping[str, Any]) -> None:
    allowed_top = {"preset", "robot", *CONFIG_SCHEMA}
    for key in data:
        if key not in allowed_top:
            raise ParapathInputError(
                f"unknown config key '{key}'; allowed sections: {', '.join(sorted(allowed_top))}"
            )
    for section, keys in CONFIG_SCHEMA.items():
        sec = data.get(section, {})
        if not isinstance(sec, Mapping):
            raise ParapathInputError(f"config '{section}' must be a table, got {sec!r}")
        for key, value in sec.items():
            if section == "task" and _JOINT_KEY.fullmatch(key):
                keys = {**keys, key: (list,)}  # <group>_start_deg etc.: checked with the robot
            if key not in keys:
                raise ParapathInputError(
                    f"unknown config key '{section}.{key}'; allowed: {', '.join(sorted(keys))}"
                )
            types = keys[key]
            ok = isinstance(value, types) and not (isinstance(value, bool) and bool not in types)
            if not ok:
                raise ParapathInputError(
                    f"config '{section}.{key}' = {value!r} has the wrong type: expected "
                    f"{_type_name(types)}"
                )


def merge_config(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), dict):
            out[key] = merge_config(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out
