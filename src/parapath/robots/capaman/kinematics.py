"""Closed-form forward kinematics of CaPaMan: position, velocity and acceleration.

The inverse kinematics are in :mod:`.inverse_kinematics`.

Conventions (derivation in ``docs/kinematics.md``):

* Leg k (k = 0, 1, 2 in code, 1..3 in the paper) sits at azimuth theta_k. Its radial unit
  vector is r_k = (cos theta_k, sin theta_k, 0) and its tangential one
  t_k = (-sin theta_k, cos theta_k, 0); (r_k, t_k, z) is right-handed.
* The parallelogram plane is vertical and tangential; the crank angle alpha_k is measured
  from t_k towards z. The ball-joint centre is
  ``H_k = (r_f + s_k) r_k + b cos(alpha_k) t_k + (b sin(alpha_k) + h) z``.
* The platform frame has its origin at the centre H of the ball-joint triangle; its
  ball-joint centres are u_k = r_p r_k (home orientation = world axes).
* Orientation angles are intrinsic Z-Y-X (yaw, pitch, roll): R = Rz(yaw) Ry(pitch) Rx(roll).

All functions take ``alpha`` of shape (..., 3) in rad and broadcast over any leading batch
shape. A configuration with no real assembly gives NaN outputs and ``valid = False``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ...core import chunks as _chunks
from ...core.errors import ParapathInputError
from . import _kernel
from .model import Geometry

__all__ = [
    "ConfigurationReport",
    "LegMode",
    "MotionState",
    "Pose",
    "check_alpha",
    "check_configuration",
    "euler_zyx_from_matrix",
    "forward_kinematics",
    "matrix_from_euler_zyx",
    "motion_kinematics",
]

#: Working mode of one leg for inverse kinematics: the crank angle below 90 deg
#: (``"acute"``, alpha = asin(.)) or above (``"obtuse"``, alpha = pi - asin(.)).
LegMode = Literal["acute", "obtuse"]

# Pairs of legs (i, j) for the three rigid-triangle conditions |H_i - H_j| = sqrt(3) r_p.
_I = np.array([0, 1, 2])
_J = np.array([1, 2, 0])


def check_alpha(alpha: np.ndarray | Sequence[float], name: str = "alpha") -> np.ndarray:
    """Validate crank angles: a float array of shape (..., 3) with finite entries.

    Raises
    ------
    ParapathInputError
        If it is not numbers, the last axis is not 3 or an entry is not finite.
    """
    try:
        arr = np.asarray(alpha, dtype=float)
    except (TypeError, ValueError):
        raise ParapathInputError(
            f"{name} = {alpha!r} is not an array of numbers: give crank angles in rad, "
            "shape (..., 3)"
        ) from None
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise ParapathInputError(
            f"{name} has shape {arr.shape}; it must be (..., 3): one angle per crank"
        )
    if not np.all(np.isfinite(arr)):
        raise ParapathInputError(f"{name} contains non-finite values; all must be finite")
    return arr


@dataclass(frozen=True)
class Pose:
    """Result of forward kinematics.

    Attributes
    ----------
    alpha : ndarray, shape (..., 3), rad
    stroke : ndarray, shape (..., 3), m
        Passive prismatic strokes s_k.
    joints : ndarray, shape (..., 3, 3), m
        Ball-joint centres H_k, indexed [leg, xyz].
    position : ndarray, shape (..., 3), m
        Platform centre H.
    rotation : ndarray, shape (..., 3, 3)
        Platform rotation matrix (platform frame to world).
    valid : ndarray of bool, shape (...)
        False where the configuration has no real assembly (outputs are NaN there).
    """

    alpha: np.ndarray
    stroke: np.ndarray
    joints: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    valid: np.ndarray

    @property
    def euler_zyx(self) -> np.ndarray:
        """Platform orientation (yaw, pitch, roll), shape (..., 3), rad."""
        return euler_zyx_from_matrix(self.rotation)

    @property
    def normal(self) -> np.ndarray:
        """Platform normal (third column of the rotation), shape (..., 3)."""
        return self.rotation[..., :, 2]


@dataclass(frozen=True)
class MotionState:
    """Positions, velocities, accelerations and Jacobians of a batch of states.

    Attributes
    ----------
    pose : Pose
    alpha_dot, alpha_ddot : ndarray, shape (..., 3), rad/s and rad/s^2
    stroke_dot, stroke_ddot : ndarray, shape (..., 3), m/s and m/s^2
    joint_velocity, joint_acceleration : ndarray, shape (..., 3, 3), [leg, xyz]
        Velocities (m/s) and accelerations (m/s^2) of the ball-joint centres.
    velocity, acceleration : ndarray, shape (..., 3)
        Platform centre H velocity (m/s) and acceleration (m/s^2).
    angular_velocity, angular_acceleration : ndarray, shape (..., 3)
        Platform angular velocity (rad/s) and acceleration (rad/s^2), world frame.
    stroke_jacobian : ndarray, shape (..., 3, 3)
        ds/dalpha (m/rad), [stroke, crank].
    position_jacobian : ndarray, shape (..., 3, 3)
        dH/dalpha (m/rad), [xyz, crank]: velocity = position_jacobian @ alpha_dot.
    angular_jacobian : ndarray, shape (..., 3, 3)
        omega = angular_jacobian @ alpha_dot (rad/rad), [xyz, crank].
    """

    pose: Pose
    alpha_dot: np.ndarray
    alpha_ddot: np.ndarray
    stroke_dot: np.ndarray
    stroke_ddot: np.ndarray
    joint_velocity: np.ndarray
    joint_acceleration: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    angular_velocity: np.ndarray
    angular_acceleration: np.ndarray
    stroke_jacobian: np.ndarray
    position_jacobian: np.ndarray
    angular_jacobian: np.ndarray


# ---------------------------------------------------------------------------- position


def _position_core(geometry: Geometry, alpha: np.ndarray) -> dict[str, np.ndarray]:
    """Forward kinematics on (..., 3) angles via the kernel; NaN where invalid."""
    batch = alpha.shape[:-1]
    c = _kernel.geometry_constants(geometry)
    out = _chunks.run_chunked(lambda a: _kernel.position_chunk(c, a), _chunks.to_leg_first(alpha))
    res = {k: _chunks.from_leg_first(out[k], batch) for k in ("hx", "hy", "hz", "stroke")}
    res["valid"] = np.isfinite(res["stroke"]).all(axis=-1)
    return res


def _rotation_from_joints(geometry: Geometry, joints: np.ndarray) -> np.ndarray:
    """Rotation matrix from the ball-joint centres, (..., 3, 3) -> (..., 3, 3)."""
    rp = geometry.platform_radius
    u = geometry.platform_points  # (3 legs, xyz)
    rho = joints - joints.mean(axis=-2, keepdims=True)
    # sum_k rho_k u_k^T = R sum_k u_k u_k^T = R (3 r_p^2 / 2) diag(1, 1, 0)
    scale = 2.0 / (3.0 * rp * rp)
    e1 = scale * np.einsum("...kx,k->...x", rho, u[:, 0])
    e2 = scale * np.einsum("...kx,k->...x", rho, u[:, 1])
    e3 = np.cross(e1, e2)
    return np.stack([e1, e2, e3], axis=-1)


def forward_kinematics(geometry: Geometry, alpha: np.ndarray | Sequence[float]) -> Pose:
    """Closed-form forward kinematics (working assembly branch).

    Parameters
    ----------
    geometry : Geometry
    alpha : array-like, shape (..., 3), rad
        Crank angles.

    Returns
    -------
    Pose
        Strokes, ball-joint centres, platform centre and rotation; NaN and
        ``valid = False`` where the angles admit no assembly.
    """
    alpha = check_alpha(alpha)
    core = _position_core(geometry, alpha)
    joints = np.stack([core["hx"], core["hy"], core["hz"]], axis=-1)
    joints = np.where(core["valid"][..., None, None], joints, np.nan)
    stroke = np.where(core["valid"][..., None], core["stroke"], np.nan)
    rotation = _rotation_from_joints(geometry, joints)
    return Pose(
        alpha=alpha,
        stroke=stroke,
        joints=joints,
        position=joints.mean(axis=-2),
        rotation=rotation,
        valid=core["valid"],
    )


# ---------------------------------------------------------------------- rates (analytic)


def _motion_core(
    geometry: Geometry,
    alpha: np.ndarray,
    alpha_dot: np.ndarray,
    alpha_ddot: np.ndarray,
    *,
    jacobians: bool = True,
) -> dict[str, np.ndarray]:
    """All kinematic quantities on (..., 3) inputs, in the public (..., 3) layout."""
    batch = np.broadcast_shapes(alpha.shape, alpha_dot.shape, alpha_ddot.shape)[:-1]
    alpha, alpha_dot, alpha_ddot = (
        np.broadcast_to(x, (*batch, 3)) for x in (alpha, alpha_dot, alpha_ddot)
    )
    c = _kernel.geometry_constants(geometry)
    raw = _chunks.run_chunked(
        lambda a, ad, add: _kernel.motion_chunk(c, a, ad, add, full=True, jacobians=jacobians),
        *(_chunks.to_leg_first(x) for x in (alpha, alpha_dot, alpha_ddot)),
    )

    def leg(key: str) -> np.ndarray:
        return _chunks.from_leg_first(raw[key], batch)

    def vec3(*keys: str) -> np.ndarray:
        return np.stack([leg(k) for k in keys], axis=-1)

    out: dict[str, np.ndarray] = {
        "ca": leg("ca"),
        "sa": leg("sa"),
        "stroke": leg("stroke"),
        "stroke_dot": leg("sd"),
        "stroke_ddot": leg("sdd"),
        "joints": vec3("hx", "hy", "hz"),
        "joint_velocity": vec3("vx", "vy", "vz"),
        "joint_acceleration": vec3("ax", "ay", "az"),
        "centre": leg("centre"),
        "rotation": np.stack([leg("e1"), leg("e2"), leg("n")], axis=-1),
        "velocity": leg("vel"),
        "acceleration": leg("acc"),
        "angular_velocity": leg("omega"),
        "angular_acceleration": leg("omega_dot"),
    }
    out["valid"] = np.isfinite(out["stroke"]).all(axis=-1)
    if jacobians:
        js = _chunks.from_leg_first(raw["js"], batch)  # (..., stroke k, crank j)
        b = geometry.crank
        rad, tan = geometry.radial, geometry.tangential
        ca, sa = out["ca"], out["sa"]
        # v_j = b (-sin a_j t_j + cos a_j z): dH_k/dalpha_j = r_k js[k, j] + delta_kj v_j, so
        #   J_H[:, j] = (sum_k r_k js[k, j] + v_j) / 3,
        #   sum_k rho_k x dH_k/dalpha_j = sum_k (rho_k x r_k) js[k, j] + rho_j x v_j.
        v = np.concatenate([(-b * sa)[..., None] * tan[:, :2], (b * ca)[..., None]], axis=-1)
        rho = out["joints"] - out["centre"][..., None, :]
        jh = (rad.T @ js + np.swapaxes(v, -1, -2)) / 3.0
        rho_r = np.cross(rho, rad)  # (..., k, xyz)
        cross = np.swapaxes(rho_r, -1, -2) @ js + np.swapaxes(np.cross(rho, v), -1, -2)
        n = out["rotation"][..., :, 2:3]
        jw = c.scale * (cross - 0.5 * n * (n * cross).sum(axis=-2, keepdims=True))
        out.update(stroke_jacobian=js, position_jacobian=jh, angular_jacobian=jw)
    return out


def motion_kinematics(
    geometry: Geometry,
    alpha: np.ndarray | Sequence[float],
    alpha_dot: np.ndarray | Sequence[float],
    alpha_ddot: np.ndarray | Sequence[float] | None = None,
) -> MotionState:
    """Analytic velocity and acceleration kinematics.

    Parameters
    ----------
    geometry : Geometry
    alpha : array-like, shape (..., 3), rad
    alpha_dot : array-like, shape (..., 3), rad/s
    alpha_ddot : array-like, shape (..., 3), rad/s^2, optional (default zero)

    Returns
    -------
    MotionState
        Strokes and their rates, ball-joint and platform velocities and accelerations,
        angular velocity and acceleration, and the velocity Jacobians. NaN where the
        configuration has no assembly.
    """
    alpha = check_alpha(alpha)
    alpha_dot = check_alpha(alpha_dot, "alpha_dot")
    alpha_ddot = (
        np.zeros_like(alpha_dot) if alpha_ddot is None else check_alpha(alpha_ddot, "alpha_ddot")
    )
    alpha, alpha_dot, alpha_ddot = np.broadcast_arrays(alpha, alpha_dot, alpha_ddot)
    with np.errstate(invalid="ignore", divide="ignore"):
        k = _motion_core(geometry, alpha, alpha_dot, alpha_ddot)
    valid = k["valid"]
    if not valid.all():  # NaN everywhere a configuration does not assemble
        for key, value in k.items():
            if key != "valid":
                mask = valid.reshape(valid.shape + (1,) * (value.ndim - valid.ndim))
                k[key] = np.where(mask, value, np.nan)
    pose = Pose(
        alpha=alpha,
        stroke=k["stroke"],
        joints=k["joints"],
        position=k["centre"],
        rotation=k["rotation"],
        valid=valid,
    )
    return MotionState(
        pose=pose,
        alpha_dot=alpha_dot,
        alpha_ddot=alpha_ddot,
        stroke_dot=k["stroke_dot"],
        stroke_ddot=k["stroke_ddot"],
        joint_velocity=k["joint_velocity"],
        joint_acceleration=k["joint_acceleration"],
        velocity=k["velocity"],
        acceleration=k["acceleration"],
        angular_velocity=k["angular_velocity"],
        angular_acceleration=k["angular_acceleration"],
        stroke_jacobian=k["stroke_jacobian"],
        position_jacobian=k["position_jacobian"],
        angular_jacobian=k["angular_jacobian"],
    )


# ------------------------------------------------------------------------ orientation


def matrix_from_euler_zyx(angles: np.ndarray) -> np.ndarray:
    """Rotation matrices R = Rz(yaw) Ry(pitch) Rx(roll).

    Parameters
    ----------
    angles : array-like, shape (..., 3), rad
        (yaw, pitch, roll).

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    a = np.asarray(angles, dtype=float)
    cy, sy = np.cos(a[..., 0]), np.sin(a[..., 0])
    cp, sp = np.cos(a[..., 1]), np.sin(a[..., 1])
    cr, sr = np.cos(a[..., 2]), np.sin(a[..., 2])
    r = np.empty((*a.shape[:-1], 3, 3))
    r[..., 0, 0] = cy * cp
    r[..., 0, 1] = cy * sp * sr - sy * cr
    r[..., 0, 2] = cy * sp * cr + sy * sr
    r[..., 1, 0] = sy * cp
    r[..., 1, 1] = sy * sp * sr + cy * cr
    r[..., 1, 2] = sy * sp * cr - cy * sr
    r[..., 2, 0] = -sp
    r[..., 2, 1] = cp * sr
    r[..., 2, 2] = cp * cr
    return r


def euler_zyx_from_matrix(rotation: np.ndarray) -> np.ndarray:
    """(yaw, pitch, roll) of R = Rz(yaw) Ry(pitch) Rx(roll), shape (..., 3), rad.

    Pitch is in [-pi/2, pi/2]; the platform of CaPaMan never reaches the gimbal-lock pose
    (pitch = +-90 deg).
    """
    r = np.asarray(rotation, dtype=float)
    yaw = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    pitch = -np.arcsin(np.clip(r[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    return np.stack([yaw, pitch, roll], axis=-1)


@dataclass(frozen=True)
class ConfigurationReport:
    """Limits and singularity measures per configuration.

    Attributes
    ----------
    assembled : bool array (...)
        A real assembly exists.
    alpha_ok, stroke_ok : bool array (...)
        Crank angles / strokes within their limits.
    alpha_margin, stroke_margin : ndarray (...)
        Smallest distance to a limit (rad, m); negative when violated.
    constraint_condition : ndarray (...)
        Condition number of the closure-constraint Jacobian with respect to the strokes
        (infinite at a forward, "type II", singularity where the two assembly branches meet).
    position_condition : ndarray (...)
        Condition number of dH/dalpha (infinite where the platform centre cannot move in
        some direction, e.g. all cranks at 90 deg).
    """

    assembled: np.ndarray
    alpha_ok: np.ndarray
    stroke_ok: np.ndarray
    alpha_margin: np.ndarray
    stroke_margin: np.ndarray
    constraint_condition: np.ndarray
    position_condition: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        """Assembled and inside all limits."""
        return self.assembled & self.alpha_ok & self.stroke_ok


def check_configuration(
    geometry: Geometry, alpha: np.ndarray | Sequence[float]
) -> ConfigurationReport:
    """Report limits and distance to singularity for each configuration.

    Parameters
    ----------
    geometry : Geometry
    alpha : array-like, shape (..., 3), rad
    """
    alpha = check_alpha(alpha)
    zeros = np.zeros_like(alpha)
    with np.errstate(invalid="ignore", divide="ignore"):
        k = _motion_core(geometry, alpha, zeros, zeros)
        # Closure Jacobian wrt strokes: rows (A_p, -B_p) in the cyclic pattern.
        hx, hy = k["joints"][..., 0], k["joints"][..., 1]
        rad = geometry.radial
        Dx = hx[..., _I] - hx[..., _J]
        Dy = hy[..., _I] - hy[..., _J]
        m = np.zeros((*alpha.shape[:-1], 3, 3))
        for p in range(3):
            m[..., p, _I[p]] = Dx[..., p] * rad[_I[p], 0] + Dy[..., p] * rad[_I[p], 1]
            m[..., p, _J[p]] = -(Dx[..., p] * rad[_J[p], 0] + Dy[..., p] * rad[_J[p], 1])
        valid = k["valid"]
        m = np.where(valid[..., None, None], m, 0.0)
        jh = np.where(valid[..., None, None], k["position_jacobian"], 0.0)
        ccond = np.where(valid, np.linalg.cond(m), np.inf)
        pcond = np.where(valid, np.linalg.cond(jh), np.inf)
    am = np.minimum(alpha - geometry.alpha_min, geometry.alpha_max - alpha).min(axis=-1)
    s = k["stroke"]
    sm = np.minimum(s - geometry.stroke_min, geometry.stroke_max - s).min(axis=-1)
    sm = np.where(valid, sm, -np.inf)
    return ConfigurationReport(
        assembled=valid,
        alpha_ok=am >= 0.0,
        stroke_ok=sm >= 0.0,
        alpha_margin=am,
        stroke_margin=sm,
        constraint_condition=np.where(np.isnan(ccond), np.inf, ccond),
        position_condition=np.where(np.isnan(pcond), np.inf, pcond),
    )
