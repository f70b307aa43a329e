"""The Delta robot as data: geometry and mass properties, loaded from TOML.

The shipped robot (``parapath/robots/delta/data/delta.toml``) has the kinematic dimensions
of the ABB FlexPicker IRB 360-1/1600 as published by Williams (cited in the file) and
estimated masses (marked as such there). A user's TOML file of the same layout, or a
mapping, overrides any subset of the keys. Config files use millimetres and degrees (key
suffixes ``_mm``, ``_deg``); every object of this module is in SI (m, rad, kg, kg m^2,
m/s^2).

Conventions (``docs/delta.md``): z up, the base plane z = 0, the platform below it. Leg k
(k = 0, 1, 2) sits at azimuth phi_k = phi_0 + 2 pi k / 3 with radial unit vector
r_k = (cos phi_k, sin phi_k, 0) and tangential unit vector t_k = (-sin phi_k, cos phi_k, 0);
its shoulder axis passes through A_k = R r_k along t_k.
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

from parapath.core.errors import ParapathInputError
from parapath.core.validation import read_toml
from parapath.robots._toml import config_number, config_vector, exact_display, merge_config
from parapath.robots.bodies import RigidBody, combine_bodies, leg_frames

__all__ = [
    "DeltaGeometry",
    "DeltaMasses",
    "DeltaRobot",
    "Forearm",
    "default_delta",
    "delta_from_config",
    "delta_to_config",
    "load_delta",
]

_GEOMETRY_KEYS = {
    "base_radius_mm": "base_radius",
    "platform_radius_mm": "platform_radius",
    "upper_arm_mm": "upper_arm",
    "forearm_mm": "forearm",
    "rod_spacing_mm": "rod_spacing",
    "azimuth_offset_deg": "azimuth_offset",
    "theta_min_deg": "theta_min",
    "theta_max_deg": "theta_max",
}
_RIGID_BODIES = ("upper_arm", "platform", "payload")
_FOREARM_KEYS = {
    "mass_kg": ("mass", 1.0),
    "com_from_elbow_mm": ("com_from_elbow", 1e-3),
    "inertia_transverse_kg_m2": ("inertia_transverse", 1.0),
    "inertia_axial_kg_m2": ("inertia_axial", 1.0),
    "lumped_elbow_fraction": ("lumped_elbow_fraction", 1.0),
}


def _positive(name: str, value: float, unit: str, what: str) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise ParapathInputError(
            f"{name} = {value!r} {unit} is not allowed: it must be finite and > 0; {what}"
        )


@dataclass(frozen=True)
class DeltaGeometry:
    """Kinematic dimensions of a Delta robot (SI units).

    Attributes
    ----------
    base_radius : float, m
        R: distance of each shoulder axis from the base centre (along r_k).
    platform_radius : float, m
        r: distance of each wrist (the forearm's lower end, the midpoint of the rod pair's
        lower ball centres) from the platform centre.
    upper_arm : float, m
        L: shoulder axis to the elbow (midpoint of the upper ball centres).
    forearm : float, m
        l: length of the parallelogram rods, ball centre to ball centre.
    rod_spacing : float, m
        Distance between the two rods of a parallelogram (MuJoCo model only).
    azimuth_offset : float, rad
        phi_0, the azimuth of leg 0.
    theta_min, theta_max : float, rad
        Crank-angle range; theta = 0 is a horizontal upper arm, positive downwards.
    """

    base_radius: float = 0.1636788
    platform_radius: float = 0.0438786
    upper_arm: float = 0.524
    forearm: float = 1.244
    rod_spacing: float = 0.131
    azimuth_offset: float = 0.0
    theta_min: float = math.radians(-40.0)
    theta_max: float = math.radians(80.0)

    def __post_init__(self) -> None:
        hint = "give the dimension in mm in [geometry]"
        _positive("geometry.base_radius", self.base_radius, "m", hint)
        _positive("geometry.upper_arm", self.upper_arm, "m", hint)
        _positive("geometry.forearm", self.forearm, "m", hint)
        _positive("geometry.rod_spacing", self.rod_spacing, "m", hint)
        if not (math.isfinite(self.platform_radius) and self.platform_radius >= 0.0):
            raise ParapathInputError(
                f"geometry.platform_radius = {self.platform_radius!r} m is not allowed: it "
                "must be finite and >= 0"
            )
        if not math.isfinite(self.azimuth_offset):
            raise ParapathInputError(
                f"geometry.azimuth_offset = {self.azimuth_offset!r} rad must be finite"
            )
        lo, hi = self.theta_min, self.theta_max
        if not (math.isfinite(lo) and math.isfinite(hi) and -math.pi < lo < hi < math.pi):
            raise ParapathInputError(
                f"crank-angle range [{math.degrees(lo):g}, {math.degrees(hi):g}] deg is not "
                "allowed: need -180 < theta_min < theta_max < 180 deg"
            )

    @property
    def azimuths(self) -> np.ndarray:
        """Leg azimuths phi_k, shape (3,), rad."""
        return leg_frames(self.azimuth_offset)[0]

    @property
    def radial(self) -> np.ndarray:
        """Radial unit vectors r_k, shape (3, 3) [leg, xyz]."""
        return leg_frames(self.azimuth_offset)[1]

    @property
    def tangential(self) -> np.ndarray:
        """Tangential unit vectors t_k (the shoulder axes), shape (3, 3) [leg, xyz]."""
        return leg_frames(self.azimuth_offset)[2]

    @property
    def shoulders(self) -> np.ndarray:
        """Shoulder points A_k = R r_k, shape (3, 3) [leg, xyz], m."""
        return self.base_radius * self.radial

    @property
    def theta_limits(self) -> tuple[float, float]:
        """(theta_min, theta_max), rad."""
        return (self.theta_min, self.theta_max)


@dataclass(frozen=True)
class Forearm:
    """Mass properties of one parallelogram rod pair, taken as one axisymmetric rod.

    Attributes
    ----------
    mass : float, kg
        Both rods together.
    com_from_elbow : float, m
        Distance of the centre of mass from the elbow along the rods (0 .. forearm).
    inertia_transverse : float, kg m^2
        Sum of both rods' moments of inertia about their own centres of mass, axis normal to
        the rods.
    inertia_axial : float, kg m^2
        The same about the rod axis (enters only the MuJoCo model: the rods do not spin).
    lumped_elbow_fraction : float
        Share of ``mass`` put at the elbow by the lumped-mass model (the rest goes to the
        platform), in [0, 1].
    """

    mass: float = 0.352
    com_from_elbow: float = 0.622
    inertia_transverse: float = 6.6036e-2
    inertia_axial: float = 1.65e-5
    lumped_elbow_fraction: float = 0.5

    def __post_init__(self) -> None:
        for name in ("mass", "com_from_elbow", "inertia_transverse", "inertia_axial"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ParapathInputError(
                    f"forearm.{name} = {value!r} is not allowed: it must be finite and >= 0"
                )
        f = self.lumped_elbow_fraction
        if not (math.isfinite(f) and 0.0 <= f <= 1.0):
            raise ParapathInputError(
                f"forearm.lumped_elbow_fraction = {f!r} is not allowed: it must be in [0, 1]"
            )
        if self.inertia_axial > 2.0 * self.inertia_transverse * (1 + 1e-12):
            raise ParapathInputError(
                f"forearm inertia_axial = {self.inertia_axial:g} kg m^2 exceeds 2 x "
                f"inertia_transverse = {2 * self.inertia_transverse:g} kg m^2: no rigid "
                "axisymmetric body has these moments; check the values"
            )

    def scaled(self, factor: float) -> Forearm:
        """The same rods with mass and inertias multiplied by ``factor``."""
        return replace(
            self,
            mass=self.mass * factor,
            inertia_transverse=self.inertia_transverse * factor,
            inertia_axial=self.inertia_axial * factor,
        )


@dataclass(frozen=True)
class DeltaMasses:
    """Mass properties of every body of a Delta robot (identical legs).

    Body frames (``docs/delta.md``, section 1): ``upper_arm`` at the shoulder, x along the
    arm, y along the shoulder axis t_k; ``platform`` and ``payload`` at the platform centre
    with world axes (the platform only translates); ``forearm`` is described by
    :class:`Forearm`.
    """

    upper_arm: RigidBody
    forearm: Forearm
    platform: RigidBody
    payload: RigidBody

    @property
    def moving_platform(self) -> RigidBody:
        """Platform and payload combined into one rigid body (platform frame)."""
        return combine_bodies(self.platform, self.payload, "moving_platform")

    def scaled(self, factor: float) -> DeltaMasses:
        """Every mass and inertia multiplied by ``factor``."""
        return DeltaMasses(
            upper_arm=self.upper_arm.scaled(factor),
            forearm=self.forearm.scaled(factor),
            platform=self.platform.scaled(factor),
            payload=self.payload.scaled(factor),
        )


@dataclass(frozen=True, eq=False)
class DeltaRobot:
    """A Delta robot: geometry, mass properties and gravity (SI)."""

    geometry: DeltaGeometry
    masses: DeltaMasses
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.80665]))

    def __post_init__(self) -> None:
        g = np.array(self.gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ParapathInputError(f"gravity = {self.gravity!r} must be 3 finite numbers")
        g.setflags(write=False)
        object.__setattr__(self, "gravity", g)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, DeltaRobot):
            return NotImplemented
        return (
            self.geometry == other.geometry
            and self.masses == other.masses
            and np.array_equal(self.gravity, other.gravity)
        )

    __hash__ = None  # type: ignore[assignment]

    def with_masses(self, masses: DeltaMasses) -> DeltaRobot:
        """The same robot with other mass properties."""
        return replace(self, masses=masses)


# --------------------------------------------------------------------------- config files


def _default_config() -> dict[str, Any]:
    text = resources.files("parapath.robots.delta").joinpath("data/delta.toml").read_text("utf-8")
    return tomllib.loads(text)


def delta_from_config(config: Mapping[str, Any] | None = None) -> DeltaRobot:
    """Build a Delta robot from a mapping of the ``delta.toml`` layout.

    Parameters
    ----------
    config : mapping, optional
        Sections ``geometry``, ``gravity``, ``upper_arm``, ``forearm``, ``platform`` and
        ``payload`` with the units of the key suffixes (mm, deg, kg, kg m^2). Only the keys
        given replace the shipped values.

    Raises
    ------
    ParapathInputError
        Unknown keys, wrong types or physically impossible values, naming the key.
    """
    data = merge_config(_default_config(), config or {}, "Delta robot")
    geo: dict[str, float] = {}
    for key, attr in _GEOMETRY_KEYS.items():
        value = config_number(f"geometry.{key}", data["geometry"][key])
        if key.endswith("_mm"):
            value *= 1e-3
        elif key.endswith("_deg"):
            value = math.radians(value)
        geo[attr] = value
    geometry = DeltaGeometry(**geo)
    bodies = {}
    for name in _RIGID_BODIES:
        sec = data[name]
        bodies[name] = RigidBody(
            config_number(f"{name}.mass_kg", sec["mass_kg"]),
            config_vector(f"{name}.com_mm", sec["com_mm"], 3) * 1e-3,
            config_vector(f"{name}.inertia_kg_m2", sec["inertia_kg_m2"], 9),
            name=name,
        )
    fore = {
        attr: config_number(f"forearm.{key}", data["forearm"][key]) * scale
        for key, (attr, scale) in _FOREARM_KEYS.items()
    }
    forearm = Forearm(**fore)
    if forearm.com_from_elbow > geometry.forearm:
        raise ParapathInputError(
            f"forearm.com_from_elbow = {forearm.com_from_elbow * 1e3:g} mm is not allowed: it "
            f"must lie on the rods, in [0, {geometry.forearm * 1e3:g}] mm"
        )
    gravity = config_vector("gravity.vector_m_s2", data["gravity"]["vector_m_s2"], 3)
    masses = DeltaMasses(
        upper_arm=bodies["upper_arm"],
        forearm=forearm,
        platform=bodies["platform"],
        payload=bodies["payload"],
    )
    return DeltaRobot(geometry, masses, gravity)


def load_delta(path: str | Path | None = None) -> DeltaRobot:
    """Load a Delta robot from a TOML file (``None``: the shipped IRB 360 data).

    The file may give any subset of the keys of ``delta.toml``, at top level or under a
    ``[robot]`` table; the rest keep the shipped values.
    """
    if path is None:
        return delta_from_config(None)
    data = read_toml(path, "Delta robot file")
    section = data.get("robot", data)
    if isinstance(section, Mapping) and "kind" in section:
        section = {k: v for k, v in section.items() if k != "kind"}
    return delta_from_config(section)


def default_delta() -> DeltaRobot:
    """The shipped Delta robot (IRB 360-1/1600 geometry, estimated masses)."""
    return delta_from_config(None)


def delta_to_config(robot: DeltaRobot) -> dict[str, Any]:
    """The robot as a config mapping (mm, deg, kg) that :func:`delta_from_config` reloads.

    Values round-trip exactly (the mm and deg values are nudged by a few ulps where needed).
    """
    geo = robot.geometry
    out: dict[str, Any] = {"geometry": {}}
    for key, attr in _GEOMETRY_KEYS.items():
        value = float(getattr(geo, attr))
        if key.endswith("_mm"):
            value = exact_display(value, 1e3, lambda v: v * 1e-3)
        elif key.endswith("_deg"):
            value = exact_display(value, 180.0 / math.pi, math.radians)
        out["geometry"][key] = value
    out["gravity"] = {"vector_m_s2": [float(v) for v in robot.gravity]}
    for name in _RIGID_BODIES:
        body: RigidBody = getattr(robot.masses, name)
        out[name] = {
            "mass_kg": float(body.mass),
            "com_mm": [exact_display(float(v), 1e3, lambda e: e * 1e-3) for v in body.com],
            "inertia_kg_m2": [float(v) for v in body.inertia.ravel()],
        }
    fa = robot.masses.forearm
    out["forearm"] = {
        key: exact_display(float(getattr(fa, attr)), 1.0 / scale, lambda v, s=scale: v * s)
        for key, (attr, scale) in _FOREARM_KEYS.items()
    }
    return out
