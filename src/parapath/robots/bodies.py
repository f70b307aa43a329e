"""Rigid bodies and mechanical energies, shared by every robot model.

:class:`RigidBody` holds one body's mass properties (SI) with the checks every robot data
file needs (finite mass >= 0, a symmetric positive semidefinite inertia that satisfies the
triangle inequality); :func:`combine_bodies` joins two bodies rigidly; :class:`Energies` is
what a robot's ``mechanical_energy`` computes from its body states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..core.errors import ParapathInputError

__all__ = [
    "BodyStates",
    "Energies",
    "RigidBody",
    "combine_bodies",
    "energies_from_states",
    "frozen_vector3",
    "leg_frames",
]


def frozen_vector3(name: str, value: Any) -> np.ndarray:
    """A read-only float copy of a 3-vector; ParapathInputError if not 3 finite numbers."""
    arr = np.array(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ParapathInputError(f"{name} = {value!r} must be 3 finite numbers")
    arr.setflags(write=False)
    return arr


def _as_inertia(name: str, value: Any) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape == (9,):
        arr = arr.reshape(3, 3)
    if arr.shape != (3, 3) or not np.all(np.isfinite(arr)):
        raise ParapathInputError(
            f"{name}.inertia = {value!r} is not allowed: give 9 finite numbers (row-major 3x3)"
        )
    if not np.allclose(arr, arr.T, atol=1e-12, rtol=1e-9):
        raise ParapathInputError(f"{name}.inertia = {arr.tolist()} must be symmetric")
    eig = np.linalg.eigvalsh(arr)
    tol = 1e-12 * max(1.0, float(np.abs(eig).max()))
    if eig.min() < -tol:
        raise ParapathInputError(
            f"{name}.inertia has eigenvalue {eig.min():.3g} < 0: it must be positive semidefinite"
        )
    # Triangle inequality of principal moments (a physical rigid body).
    e = np.sort(eig)
    if e[0] + e[1] < e[2] - 1e-9 * max(1e-30, e[2]):
        raise ParapathInputError(
            f"{name}.inertia principal moments {e.tolist()} violate I1 + I2 >= I3: no rigid "
            "body has them"
        )
    arr = arr.copy()
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class RigidBody:
    """Mass properties of one rigid body (SI).

    Attributes
    ----------
    mass : float, kg
    com : ndarray, shape (3,), m
        Centre of mass in the body frame.
    inertia : ndarray, shape (3, 3), kg m^2
        Inertia tensor about the centre of mass, body-frame axes.
    """

    mass: float
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    name: str = "body"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mass) and self.mass >= 0.0):
            raise ParapathInputError(
                f"{self.name}.mass = {self.mass!r} kg is not allowed: it must be finite and >= 0"
            )
        object.__setattr__(self, "com", frozen_vector3(f"{self.name}.com", self.com))
        object.__setattr__(self, "inertia", _as_inertia(self.name, self.inertia))

    def scaled(self, factor: float) -> RigidBody:
        """The same body with mass and inertia multiplied by ``factor``."""
        return replace(self, mass=self.mass * factor, inertia=self.inertia * factor)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RigidBody):
            return NotImplemented
        return (
            self.mass == other.mass
            and np.array_equal(self.com, other.com)
            and np.array_equal(self.inertia, other.inertia)
        )

    __hash__ = None  # type: ignore[assignment]


def combine_bodies(a: RigidBody, b: RigidBody, name: str) -> RigidBody:
    """Two bodies rigidly joined in one frame: mass, centre of mass and inertia."""
    m = a.mass + b.mass
    if m == 0.0:
        return RigidBody(0.0, np.zeros(3), np.zeros((3, 3)), name=name)
    com = (a.mass * a.com + b.mass * b.com) / m
    inertia = np.zeros((3, 3))
    for body in (a, b):
        d = body.com - com
        inertia += body.inertia + body.mass * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
    return RigidBody(m, com, inertia, name=name)


@dataclass(frozen=True)
class Energies:
    """Kinetic and potential energy of the whole mechanism, shape (...), J."""

    kinetic: np.ndarray
    potential: np.ndarray

    @property
    def total(self) -> np.ndarray:
        """Kinetic plus potential energy, J."""
        return self.kinetic + self.potential


@dataclass(frozen=True)
class BodyStates:
    """Centre-of-mass positions and velocities, angular velocities and world inertias.

    Each field maps a body name to an array with leading shape (...) for the platform and
    (..., 3) (one per leg) for the leg bodies: ``position`` and ``velocity`` (..., [3,] 3),
    ``angular_velocity`` (..., [3,] 3), ``inertia`` (..., [3,] 3, 3) about the centre of mass.
    """

    mass: dict[str, float]
    position: dict[str, np.ndarray]
    velocity: dict[str, np.ndarray]
    angular_velocity: dict[str, np.ndarray]
    inertia: dict[str, np.ndarray]


def energies_from_states(states: Any, gravity: np.ndarray) -> Energies:
    """Kinetic and potential energy of body states (any object with BodyStates' fields).

    ``K = sum_i (m_i |v_i|^2 + omega_i . I_i omega_i) / 2`` and ``V = -sum_i m_i g . x_i``;
    every body except ``platform`` has one entry per leg (summed).
    """
    g = np.asarray(gravity, dtype=float)
    kin: Any = 0.0
    pot: Any = 0.0
    for name, m in states.mass.items():
        v = states.velocity[name]
        om = states.angular_velocity[name]
        iom = (states.inertia[name] @ om[..., None])[..., 0]
        kin_b = 0.5 * m * (v * v).sum(axis=-1) + 0.5 * (om * iom).sum(axis=-1)
        pot_b = -m * (states.position[name] @ g)
        if name != "platform":  # one per leg
            kin_b = kin_b.sum(axis=-1)
            pot_b = pot_b.sum(axis=-1)
        kin = kin + kin_b
        pot = pot + pot_b
    return Energies(kinetic=np.asarray(kin), potential=np.asarray(pot))


def leg_frames(azimuth_offset: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Azimuths (3,), radial and tangential unit vectors (3, 3) [leg, xyz] of three legs
    spaced 120 deg apart in the base plane, starting at ``azimuth_offset`` (rad)."""
    az = azimuth_offset + np.array([0.0, 2.0 * np.pi / 3.0, 4.0 * np.pi / 3.0])
    radial = np.stack([np.cos(az), np.sin(az), np.zeros(3)], axis=-1)
    tangential = np.stack([-np.sin(az), np.cos(az), np.zeros(3)], axis=-1)
    return az, radial, tangential
