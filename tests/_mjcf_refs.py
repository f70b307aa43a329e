"""Closed-form references of the two example MJCF mechanisms (examples/robots/*.xml).

Written from the geometry stated in the files' header comments, independently of the files'
numbers and of parapath's MJCF robot, so that the tests compare two derivations:

* the planar five-bar: elbow positions by circle intersection, crank angles by atan2;
* the 6-UPS Stewart platform: leg length l_i = |p + R b_i - a_i| (the inverse kinematics of
  every Gough-Stewart platform), R = Rz(yaw) Ry(pitch) Rx(roll).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
FIVE_BAR_XML = EXAMPLES / "robots" / "five_bar.xml"
STEWART_XML = EXAMPLES / "robots" / "stewart.xml"

# -- five-bar (x-z plane), m ------------------------------------------------------------
FB_BASE = np.array([[-0.05, 0.0], [0.05, 0.0]])  # A1, A2 as (x, z)
FB_CRANK = 0.20
FB_DISTAL = 0.25
#: Home tip (x, z): the symmetric pose with the cranks at 120 and 60 deg.
FB_HOME_TIP = np.array([0.0, 0.2 * np.sin(np.pi / 3) + 0.2])


def five_bar_ik(tip_xz: np.ndarray) -> np.ndarray:
    """Crank angles (q1, q2), rad from +x towards +z, putting the tip at (x, z), m.

    The working mode of the file's home pose: both elbows outboard (left elbow left of the
    line A1-P, right elbow right of A2-P).
    """
    tip = np.asarray(tip_xz, dtype=float)
    out = []
    for a, side in zip(FB_BASE, (1.0, -1.0), strict=True):
        v = tip - a
        dist = float(np.hypot(*v))
        # Angle at A between A->P and A->B (law of cosines), then turn towards the outboard side.
        cos_b = (FB_CRANK**2 + dist**2 - FB_DISTAL**2) / (2.0 * FB_CRANK * dist)
        if abs(cos_b) > 1.0:
            raise ValueError(f"tip {tip} is out of reach")
        out.append(np.arctan2(v[1], v[0]) + side * np.arccos(cos_b))
    return np.array(out)


def five_bar_elbows(q: np.ndarray) -> np.ndarray:
    """Elbow positions (2, 2) as (x, z), m, of crank angles q (2,), rad."""
    q = np.asarray(q, dtype=float)
    return FB_BASE + FB_CRANK * np.stack([np.cos(q), np.sin(q)], axis=-1)


# -- Stewart platform, m ---------------------------------------------------------------
ST_BASE_RADIUS = 0.25
ST_PLATFORM_RADIUS = 0.15
ST_HOME_HEIGHT = 0.40
ST_BASE_ANGLES_DEG = np.array([-10.0, 10.0, 110.0, 130.0, 230.0, 250.0])
ST_PLATFORM_ANGLES_DEG = np.array([-50.0, 50.0, 70.0, 170.0, 190.0, 290.0])
ST_LEG_RANGE = (0.36, 0.51)


def _circle(radius: float, angles_deg: np.ndarray) -> np.ndarray:
    t = np.radians(angles_deg)
    return np.stack([radius * np.cos(t), radius * np.sin(t), np.zeros_like(t)], axis=-1)


#: Base joint centres a_i (6, 3) and platform joint centres b_i in the platform frame (6, 3).
ST_A = _circle(ST_BASE_RADIUS, ST_BASE_ANGLES_DEG)
ST_B = _circle(ST_PLATFORM_RADIUS, ST_PLATFORM_ANGLES_DEG)


def rotation_zyx(angles: np.ndarray) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) of (yaw, pitch, roll), rad (scipy's intrinsic ZYX)."""
    return Rotation.from_euler("ZYX", np.asarray(angles, dtype=float)).as_matrix()


def stewart_leg_lengths(position: np.ndarray, angles_zyx: np.ndarray) -> np.ndarray:
    """Leg lengths l_i = |p + R b_i - a_i| (6,), m, of the platform pose (p in m, Z-Y-X rad)."""
    rot = rotation_zyx(angles_zyx)
    legs = np.asarray(position, dtype=float) + ST_B @ rot.T - ST_A
    return np.linalg.norm(legs, axis=-1)


def stewart_jacobian(position: np.ndarray, angles_zyx: np.ndarray) -> np.ndarray:
    """Inverse Jacobian (6, 6): leg rates = J (v, omega); rows (n_i, (R b_i) x n_i)."""
    rot = rotation_zyx(angles_zyx)
    rb = ST_B @ rot.T
    legs = np.asarray(position, dtype=float) + rb - ST_A
    n = legs / np.linalg.norm(legs, axis=-1, keepdims=True)
    return np.hstack([n, np.cross(rb, n)])
