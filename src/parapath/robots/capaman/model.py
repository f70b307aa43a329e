"""The robot model as data: CaPaMan's geometry and mass properties.

The prototype's values ship in ``robots/capaman/data/capaman.toml`` (Table 1 of the paper
for the geometry; documented estimates for the masses, which the paper does not publish).
A user's TOML file of the same layout overrides any subset of them. Config files use
millimetres and degrees (key suffixes ``_mm``, ``_deg``); everything in this module's
objects is SI (m, rad, kg, kg m^2, m/s^2).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ...core.errors import ParapathInputError
from ...core.validation import (
    check_com,
    check_gravity,
    check_inertia_scale,
    check_length,
    check_mass,
    read_toml,
)
from .._toml import config_number, config_vector, exact_display, merge_config
from ..bodies import RigidBody, combine_bodies, frozen_vector3, leg_frames

__all__ = [
    "BODY_NAMES",
    "PAPER_ALPHA_END",
    "PAPER_ALPHA_START",
    "PAPER_DURATION",
    "PAPER_END_DEG",
    "PAPER_START_DEG",
    "Geometry",
    "MassModel",
    "RigidBody",
    "Robot",
    "default_robot",
    "load_robot",
    "robot_from_config",
    "robot_to_config",
]

#: The paper's example move (Section 5): crank angles at the start and the end, deg, and
#: the guess trajectory's travel time, s. One definition for the preset, the checks and the
#: MuJoCo verification.
PAPER_START_DEG = (60.0, 50.0, 80.0)
PAPER_END_DEG = (90.0, 120.0, 100.0)
PAPER_DURATION = 2.0
PAPER_ALPHA_START = np.radians(PAPER_START_DEG)
PAPER_ALPHA_END = np.radians(PAPER_END_DEG)

#: The rigid bodies whose mass properties the model needs, in config-section order.
BODY_NAMES = ("platform", "crank", "follower", "coupler", "bar", "payload")

_GEOMETRY_KEYS = {
    "frame_link_mm": "frame_link",
    "crank_mm": "crank",
    "coupler_mm": "coupler",
    "follower_mm": "follower",
    "bar_mm": "bar",
    "platform_radius_mm": "platform_radius",
    "base_radius_mm": "base_radius",
    "azimuth_offset_deg": "azimuth_offset",
    "alpha_min_deg": "alpha_min",
    "alpha_max_deg": "alpha_max",
    "stroke_min_mm": "stroke_min",
    "stroke_max_mm": "stroke_max",
}
_BODY_KEYS = ("mass_kg", "com_mm", "inertia_kg_m2")


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise ParapathInputError(f"{name} = {value!r} is not allowed: it must be finite and > 0")


@dataclass(frozen=True)
class Geometry:
    """Kinematic dimensions of CaPaMan (SI units).

    Attributes
    ----------
    frame_link, crank, coupler, follower, bar : float, m
        Link lengths a, b, c, d, h of each leg (identical legs). The articulated
        parallelogram needs ``frame_link == coupler`` and ``crank == follower``.
    platform_radius, base_radius : float, m
        r_p (ball-joint centres about the platform centre H) and r_f (frame-link
        midpoints O_k about the base centre O).
    azimuth_offset : float, rad
        Azimuth of leg 1; legs 2 and 3 sit at +2 pi/3 and +4 pi/3.
    alpha_min, alpha_max : float, rad
        Crank-angle range (Table 1: 45 to 135 deg).
    stroke_min, stroke_max : float, m
        Prismatic stroke range (Table 1: -50 to 50 mm).
    """

    frame_link: float = 0.200
    crank: float = 0.080
    coupler: float = 0.200
    follower: float = 0.080
    bar: float = 0.100
    platform_radius: float = 0.1095
    base_radius: float = 0.1095
    azimuth_offset: float = 0.0
    alpha_min: float = math.radians(45.0)
    alpha_max: float = math.radians(135.0)
    stroke_min: float = -0.050
    stroke_max: float = 0.050

    def __post_init__(self) -> None:
        for name in ("frame_link", "crank", "coupler", "follower", "bar"):
            _positive(name, getattr(self, name))
            check_length(name, getattr(self, name))
        for name in ("platform_radius", "base_radius"):
            _positive(name, getattr(self, name))
            check_length(name, getattr(self, name))
        if not math.isclose(self.frame_link, self.coupler, rel_tol=1e-12):
            raise ParapathInputError(
                f"frame_link = {self.frame_link} m and coupler = {self.coupler} m differ: an "
                "articulated parallelogram needs a = c; set both to the same length"
            )
        if not math.isclose(self.crank, self.follower, rel_tol=1e-12):
            raise ParapathInputError(
                f"crank = {self.crank} m and follower = {self.follower} m differ: an "
                "articulated parallelogram needs b = d; set both to the same length"
            )
        if not (0.0 <= self.alpha_min < self.alpha_max <= math.pi):
            raise ParapathInputError(
                f"crank-angle range [{math.degrees(self.alpha_min):g}, "
                f"{math.degrees(self.alpha_max):g}] deg is not allowed: need "
                "0 <= alpha_min < alpha_max <= 180 deg"
            )
        if not (abs(self.stroke_min) <= 10.0 and abs(self.stroke_max) <= 10.0) or not (
            self.stroke_min < self.stroke_max
        ):
            raise ParapathInputError(
                f"stroke range [{self.stroke_min * 1e3:g}, {self.stroke_max * 1e3:g}] mm is not "
                "allowed: need stroke_min < stroke_max, both within +-10 m"
            )
        if not math.isfinite(self.azimuth_offset):
            raise ParapathInputError(f"azimuth_offset = {self.azimuth_offset!r} must be finite")

    @property
    def azimuths(self) -> np.ndarray:
        """Leg azimuths theta_k, shape (3,), rad."""
        return leg_frames(self.azimuth_offset)[0]

    @property
    def radial(self) -> np.ndarray:
        """Radial unit vectors r_k (prismatic guide directions), shape (3, 3) [leg, xyz]."""
        return leg_frames(self.azimuth_offset)[1]

    @property
    def tangential(self) -> np.ndarray:
        """Tangential unit vectors t_k (in the parallelogram planes), shape (3, 3)."""
        return leg_frames(self.azimuth_offset)[2]

    @property
    def platform_points(self) -> np.ndarray:
        """Ball-joint centres u_k in the platform frame, shape (3, 3) [leg, xyz], m."""
        return self.platform_radius * self.radial

    @property
    def alpha_limits(self) -> tuple[float, float]:
        """(alpha_min, alpha_max), rad."""
        return (self.alpha_min, self.alpha_max)

    @property
    def stroke_limits(self) -> tuple[float, float]:
        """(stroke_min, stroke_max), m."""
        return (self.stroke_min, self.stroke_max)


@dataclass(frozen=True)
class MassModel:
    """Mass properties of every body of the robot.

    Body frames (docs/dynamics.md): ``platform`` at the platform centre H with the platform
    axes; ``crank`` and ``follower`` at their pivots, x along the link, z along the pivot
    axis r_k; ``coupler`` at the coupler midpoint and ``bar`` at the foot of the connecting
    bar, both with the leg-frame axes (r_k, t_k, z) since they only translate; ``payload``
    in the platform frame.
    """

    platform: RigidBody
    crank: RigidBody
    follower: RigidBody
    coupler: RigidBody
    bar: RigidBody
    payload: RigidBody

    @property
    def moving_platform(self) -> RigidBody:
        """Platform and payload combined into one rigid body (platform frame)."""
        return combine_bodies(self.platform, self.payload, "moving_platform")

    def scaled(self, factor: float) -> MassModel:
        """Every mass and inertia multiplied by ``factor``."""
        return MassModel(**{n: getattr(self, n).scaled(factor) for n in BODY_NAMES})


@dataclass(frozen=True, eq=False)
class Robot:
    """A CaPaMan robot: geometry, mass properties and gravity (SI)."""

    geometry: Geometry
    masses: MassModel
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.80665]))

    def __post_init__(self) -> None:
        object.__setattr__(self, "gravity", frozen_vector3("gravity", self.gravity))
        check_gravity(self.gravity)
        # Physical ranges of every body (parapath.core.validation.LIMITS), so that the
        # dynamics, the checks and MuJoCo stay well conditioned.
        for name in BODY_NAMES:
            body: RigidBody = getattr(self.masses, name)
            check_mass(f"{name}.mass", body.mass)
            check_com(f"{name}.com", body.com)
            check_inertia_scale(f"{name}.inertia", body.inertia)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Robot):
            return NotImplemented
        return (
            self.geometry == other.geometry
            and self.masses == other.masses
            and np.array_equal(self.gravity, other.gravity)
        )

    __hash__ = None  # type: ignore[assignment]

    def with_masses(self, masses: MassModel) -> Robot:
        """The same robot with other mass properties."""
        return replace(self, masses=masses)


# --------------------------------------------------------------------------- config files


def _default_config() -> dict[str, Any]:
    data = resources.files("parapath.robots.capaman").joinpath("data/capaman.toml")
    text = data.read_text("utf-8")
    return tomllib.loads(text)


def robot_from_config(config: Mapping[str, Any] | None = None) -> Robot:
    """Build a robot from a config mapping of the ``capaman.toml`` layout.

    Parameters
    ----------
    config : mapping, optional
        Sections ``geometry``, ``gravity`` and the bodies of :data:`BODY_NAMES`, with the
        units of the key suffixes (mm, deg, kg, kg m^2). Only the keys given replace the
        prototype's defaults.

    Raises
    ------
    ParapathInputError
        Unknown keys, wrong types or physically impossible values, naming the key.
    """
    data = merge_config(_default_config(), config or {}, "robot")
    geo_in = data["geometry"]
    kwargs: dict[str, float] = {}
    for key, attr in _GEOMETRY_KEYS.items():
        value = config_number(f"geometry.{key}", geo_in[key])
        if key.endswith("_mm"):
            value *= 1e-3
        elif key.endswith("_deg"):
            value = math.radians(value)
        kwargs[attr] = value
    geometry = Geometry(**kwargs)
    bodies = {}
    for name in BODY_NAMES:
        sec = data[name]
        mass = config_number(f"{name}.mass_kg", sec["mass_kg"])
        com = config_vector(f"{name}.com_mm", sec["com_mm"], 3) * 1e-3
        inertia = config_vector(f"{name}.inertia_kg_m2", sec["inertia_kg_m2"], 9)
        bodies[name] = RigidBody(mass, com, inertia, name=name)
    gravity = config_vector("gravity.vector_m_s2", data["gravity"]["vector_m_s2"], 3)
    return Robot(geometry, MassModel(**bodies), gravity)


def load_robot(path: str | Path | None = None) -> Robot:
    """Load a robot from a TOML file (``None``: the shipped CaPaMan prototype).

    The file may give any subset of the keys of ``robots/capaman/data/capaman.toml``, at
    top level or under a ``[robot]`` table; the rest keep the prototype's values.
    """
    if path is None:
        return robot_from_config(None)
    data = read_toml(path, "robot file")
    return robot_from_config(data.get("robot", data))


def default_robot() -> Robot:
    """The CaPaMan prototype of the paper (Table 1 geometry, estimated masses)."""
    return robot_from_config(None)


def robot_to_config(robot: Robot) -> dict[str, Any]:
    """The robot as a config mapping (mm, deg, kg) that :func:`robot_from_config` reloads."""
    geo = robot.geometry
    out: dict[str, Any] = {"geometry": {}}
    for key, attr in _GEOMETRY_KEYS.items():
        value = float(getattr(geo, attr))
        if key.endswith("_mm"):
            edge = exact_display(value, 1e3, lambda v: v * 1e-3)
        elif key.endswith("_deg"):
            edge = exact_display(value, 180.0 / math.pi, math.radians)
        else:
            edge = value
        out["geometry"][key] = edge
    out["gravity"] = {"vector_m_s2": [float(v) for v in robot.gravity]}
    for name in BODY_NAMES:
        body: RigidBody = getattr(robot.masses, name)
        out[name] = {
            "mass_kg": float(body.mass),
            "com_mm": [exact_display(float(v), 1e3, lambda e: e * 1e-3) for v in body.com],
            "inertia_kg_m2": [float(v) for v in body.inertia.ravel()],
        }
    return out
