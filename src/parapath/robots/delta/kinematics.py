"""Closed-form kinematics of the Delta robot: position, velocity and acceleration.

Conventions (derivations in ``docs/delta.md``, sections 2 and 3):

* z up, base plane z = 0; leg k has radial and tangential unit vectors r_k, t_k
  (:class:`~parapath.robots.delta.model.DeltaGeometry`); the shoulder axis is t_k through
  A_k = R r_k.
* The crank angle theta_k is 0 for a horizontal upper arm pointing outwards and positive
  downwards (a positive rotation about t_k). The elbow is
  ``E_k = A_k + L u_k`` with ``u_k = cos(theta_k) r_k - sin(theta_k) z``.
* The platform only translates; its centre is p and leg k's wrist W_k = p + r r_k. The
  closure of leg k is ``|W_k - E_k| = l``; ``s_k = W_k - E_k`` is the forearm vector.

Every function takes arrays with a trailing axis of 3 (one entry per leg for angles, x, y, z
for positions) and broadcasts over any leading batch shape. Where there is no assembly
(unreachable point, crank angles whose three spheres do not meet) the outputs are NaN and
``valid`` is False.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from parapath.core.errors import ParapathInputError

from .model import DeltaGeometry

__all__ = [
    "ArmBranch",
    "DeltaIK",
    "DeltaMotion",
    "DeltaPose",
    "JointMotion",
    "PlatformBranch",
    "check_position",
    "check_theta",
    "elbow_points",
    "forward_kinematics",
    "inverse_kinematics",
    "jacobians",
    "joint_motion",
    "motion_kinematics",
    "singularity_measure",
]

#: Inverse-kinematics branch of each arm: the elbow on the outer side of the line from the
#: shoulder to the wrist (``"elbow_out"``, the working mode of industrial Deltas) or inner.
ArmBranch = Literal["elbow_out", "elbow_in"]
#: Forward-kinematics branch: the platform below the three elbows' plane (``"below"``, the
#: working assembly) or its mirror image above it.
PlatformBranch = Literal["below", "above"]

_EZ = np.array([0.0, 0.0, 1.0])


def _check(x: np.ndarray | Sequence[float], name: str, what: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise ParapathInputError(f"{name} has shape {arr.shape}; it must be (..., 3): {what}")
    if not np.all(np.isfinite(arr)):
        raise ParapathInputError(f"{name} contains non-finite values; all must be finite")
    return arr


def check_theta(theta: np.ndarray | Sequence[float], name: str = "theta") -> np.ndarray:
    """Validate crank angles (or rates): a float array of shape (..., 3), finite.

    Raises
    ------
    ParapathInputError
        If the last axis is not 3 or an entry is not finite.
    """
    return _check(theta, name, "one value per arm")


def check_position(p: np.ndarray | Sequence[float], name: str = "p") -> np.ndarray:
    """Validate platform positions (or velocities): shape (..., 3) [x, y, z], finite."""
    return _check(p, name, "x, y, z of the platform centre")


def _check_branch(branch: str, allowed: tuple[str, ...], name: str) -> None:
    if branch not in allowed:
        raise ParapathInputError(
            f"{name} = {branch!r} is not allowed; use one of {', '.join(map(repr, allowed))}"
        )


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a * b).sum(axis=-1)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=-1)


def _arm_vectors(geometry: DeltaGeometry, theta: np.ndarray):
    """u_k (arm direction), w_k = du_k/dtheta * (-1), both (..., 3, 3), and cos, sin."""
    c, s = np.cos(theta)[..., None], np.sin(theta)[..., None]
    rad = geometry.radial
    u = c * rad - s * _EZ
    w = s * rad + c * _EZ
    return u, w, c, s


def elbow_points(geometry: DeltaGeometry, theta: np.ndarray | Sequence[float]) -> np.ndarray:
    """Elbows E_k = R r_k + L u_k, shape (..., 3, 3) [leg, xyz], m."""
    theta = check_theta(theta)
    u, _, _, _ = _arm_vectors(geometry, theta)
    return geometry.shoulders + geometry.upper_arm * u


# ---------------------------------------------------------------------------- position


@dataclass(frozen=True)
class DeltaPose:
    """Result of forward kinematics.

    Attributes
    ----------
    theta : ndarray, shape (..., 3), rad
    position : ndarray, shape (..., 3), m
        Platform centre p.
    elbows : ndarray, shape (..., 3, 3), m
        Elbows E_k [leg, xyz].
    forearms : ndarray, shape (..., 3, 3), m
        Forearm vectors s_k = W_k - E_k (length l) [leg, xyz].
    valid : ndarray of bool, shape (...)
        False where the three spheres do not meet (outputs NaN there).
    """

    theta: np.ndarray
    position: np.ndarray
    elbows: np.ndarray
    forearms: np.ndarray
    valid: np.ndarray

    @property
    def wrists(self) -> np.ndarray:
        """Wrist points W_k = E_k + s_k, shape (..., 3, 3), m."""
        return self.elbows + self.forearms


def _forward_core(geometry: DeltaGeometry, theta: np.ndarray, branch: str) -> dict:
    """Three-sphere intersection; NaN where there is no assembly."""
    ell = geometry.forearm
    u, w, c, s = _arm_vectors(geometry, theta)
    elbows = geometry.shoulders + geometry.upper_arm * u
    # Sphere centres C_k = E_k - r r_k: the platform centre is at distance l from each.
    cen = elbows - geometry.platform_radius * geometry.radial
    c0 = cen[..., 0, :]
    a = cen[..., 1, :] - c0
    b = cen[..., 2, :] - c0
    n = _cross(a, b)
    nn = _dot(n, n)
    with np.errstate(invalid="ignore", divide="ignore"):
        # Circumcentre of the triangle of centres: c0 + ((|a|^2 b - |b|^2 a) x n) / (2 |n|^2).
        m = _dot(a, a)[..., None] * b - _dot(b, b)[..., None] * a
        q = c0 + _cross(m, n) / (2.0 * nn[..., None])
        d2 = ell * ell - _dot(q - c0, q - c0)
        # A degenerate triangle (collinear centres) has no unique intersection.
        valid = (d2 >= 0.0) & (nn > 1e-20 * _dot(a, a) * _dot(b, b))
        nhat = n / np.sqrt(nn)[..., None]
        sign = np.where(nhat[..., 2] > 0.0, -1.0, 1.0)
        if branch == "above":
            sign = -sign
        p = q + (sign * np.sqrt(np.where(valid, d2, np.nan)))[..., None] * nhat
    p = np.where(valid[..., None], p, np.nan)
    forearms = p[..., None, :] - cen
    return {"p": p, "E": elbows, "s": forearms, "u": u, "w": w, "c": c, "sn": s, "valid": valid}


def forward_kinematics(
    geometry: DeltaGeometry,
    theta: np.ndarray | Sequence[float],
    branch: PlatformBranch = "below",
) -> DeltaPose:
    """Platform position from the crank angles (closed form: three-sphere intersection).

    The platform centre p is at distance l from the three points C_k = E_k - r r_k. The
    intersection of the spheres is the circumcentre q of C_0 C_1 C_2 plus or minus
    sqrt(l^2 - |q - C_0|^2) along the triangle's unit normal (``docs/delta.md``, 2.2).

    Parameters
    ----------
    geometry : DeltaGeometry
    theta : array-like, shape (..., 3), rad
    branch : {"below", "above"}
        Which of the two intersections: the lower one (the robot's working assembly) or
        the upper one.

    Returns
    -------
    DeltaPose
    """
    theta = check_theta(theta)
    _check_branch(branch, ("below", "above"), "branch")
    k = _forward_core(geometry, theta, branch)
    nanmask = ~k["valid"][..., None, None]
    return DeltaPose(
        theta=theta,
        position=k["p"],
        elbows=np.where(nanmask, np.nan, k["E"]),
        forearms=k["s"],
        valid=k["valid"],
    )


@dataclass(frozen=True)
class DeltaIK:
    """Result of inverse kinematics.

    Attributes
    ----------
    theta : ndarray, shape (..., 3), rad
        Crank angles in (-pi, pi] (NaN where unreachable).
    valid : ndarray of bool, shape (...)
        The point is reachable by all three arms (each forearm sphere meets its elbow
        circle).
    within_limits : ndarray of bool, shape (...)
        Reachable and every angle in [theta_min, theta_max].
    """

    theta: np.ndarray
    valid: np.ndarray
    within_limits: np.ndarray


def _inverse_core(geometry: DeltaGeometry, p: np.ndarray, branch: str) -> dict:
    rad, tan = geometry.radial, geometry.tangential
    big_l, ell = geometry.upper_arm, geometry.forearm
    # q_k = W_k - A_k = p - (R - r) r_k, in the leg frame (r_k, t_k, z): (a, b, c).
    q = p[..., None, :] - (geometry.base_radius - geometry.platform_radius) * rad
    a = _dot(q, rad)
    b = _dot(q, tan)
    cz = q[..., 2]
    kk = (a * a + b * b + cz * cz + big_l * big_l - ell * ell) / (2.0 * big_l)
    rho = np.hypot(a, cz)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = kk / rho
    reach = np.abs(ratio) <= 1.0
    psi = np.arctan2(cz, a)
    beta = np.arccos(np.clip(ratio, -1.0, 1.0))
    th = -(psi + beta) if branch == "elbow_out" else -(psi - beta)
    th = np.mod(th + np.pi, 2.0 * np.pi) - np.pi
    valid = reach.all(axis=-1)
    th = np.where(valid[..., None], th, np.nan)
    return {"theta": th, "valid": valid}


def inverse_kinematics(
    geometry: DeltaGeometry,
    p: np.ndarray | Sequence[float],
    branch: ArmBranch = "elbow_out",
) -> DeltaIK:
    """Crank angles that put the platform centre at p (closed form, per arm).

    With q_k = p - (R - r) r_k = (a_k, b_k, c_k) in the leg frame (r_k, t_k, z), the
    closure |q_k - L u_k| = l reads ``a_k cos(theta) - c_k sin(theta) = K_k``,
    ``K_k = (|q_k|^2 + L^2 - l^2) / (2 L)``, so ``theta_k = -(psi_k +- beta_k)`` with
    ``psi_k = atan2(c_k, a_k)`` and ``beta_k = acos(K_k / sqrt(a_k^2 + c_k^2))``
    (``docs/delta.md``, 2.1). Reachable iff ``|K_k| <= sqrt(a_k^2 + c_k^2)``.

    Parameters
    ----------
    geometry : DeltaGeometry
    p : array-like, shape (..., 3), m
    branch : {"elbow_out", "elbow_in"}
        ``"elbow_out"`` (sign +): each elbow on the outer side of its shoulder-wrist line.

    Returns
    -------
    DeltaIK
    """
    p = check_position(p)
    _check_branch(branch, ("elbow_out", "elbow_in"), "branch")
    k = _inverse_core(geometry, p, branch)
    th = k["theta"]
    with np.errstate(invalid="ignore"):
        inside = ((th >= geometry.theta_min) & (th <= geometry.theta_max)).all(axis=-1)
    return DeltaIK(theta=th, valid=k["valid"], within_limits=k["valid"] & inside)


# ---------------------------------------------------------------------------- velocity


def _motion_core(
    geometry: DeltaGeometry,
    theta: np.ndarray,
    theta_dot: np.ndarray,
    theta_ddot: np.ndarray,
    branch: str = "below",
) -> dict[str, np.ndarray]:
    """Positions, velocities, accelerations and Jacobians of (..., 3) joint states."""
    k = _forward_core(geometry, theta, branch)
    big_l = geometry.upper_arm
    s, u, w = k["s"], k["u"], k["w"]
    e1 = -big_l * w  # dE_k/dtheta_k
    e2 = -big_l * u  # d^2E_k/dtheta_k^2
    g = _dot(s, e1)  # diagonal of J_theta
    # Inverse of J_x (rows s_k) by its adjugate: columns s_{k+1} x s_{k+2}, over det.
    cols = np.stack(
        [
            _cross(s[..., 1, :], s[..., 2, :]),
            _cross(s[..., 2, :], s[..., 0, :]),
            _cross(s[..., 0, :], s[..., 1, :]),
        ],
        axis=-1,
    )  # (..., xyz, leg)
    with np.errstate(invalid="ignore", divide="ignore"):
        det = _dot(s[..., 0, :], cols[..., :, 0])
        jx_inv = cols / det[..., None, None]
        jac = jx_inv * g[..., None, :]  # forward Jacobian, p_dot = J theta_dot
    p_dot = (jac @ theta_dot[..., None])[..., 0]
    e_dot = e1 * theta_dot[..., None]
    s_dot = p_dot[..., None, :] - e_dot
    rhs = g * theta_ddot + _dot(s, e2) * theta_dot**2 - _dot(s_dot, s_dot)
    p_ddot = (jx_inv @ rhs[..., None])[..., 0]
    e_ddot = e1 * theta_ddot[..., None] + e2 * (theta_dot**2)[..., None]
    s_ddot = p_ddot[..., None, :] - e_ddot
    k.update(
        e1=e1,
        e2=e2,
        g=g,
        det=det,
        jx_inv=jx_inv,
        jac=jac,
        p_dot=p_dot,
        p_ddot=p_ddot,
        e_dot=e_dot,
        e_ddot=e_ddot,
        s_dot=s_dot,
        s_ddot=s_ddot,
    )
    return k


@dataclass(frozen=True)
class DeltaMotion:
    """Positions, velocities, accelerations and Jacobians of a batch of joint states.

    Attributes
    ----------
    pose : DeltaPose
    theta_dot, theta_ddot : ndarray, shape (..., 3), rad/s and rad/s^2
    velocity, acceleration : ndarray, shape (..., 3), m/s and m/s^2
        Platform velocity p_dot and acceleration p_ddot.
    elbow_velocity, elbow_acceleration : ndarray, shape (..., 3, 3), [leg, xyz]
    forearm_rate, forearm_acceleration : ndarray, shape (..., 3, 3), [leg, xyz]
        s_dot_k and s_ddot_k.
    jacobian : ndarray, shape (..., 3, 3), m/rad
        Forward Jacobian J = J_x^-1 J_theta: p_dot = J theta_dot.
    jacobian_x : ndarray, shape (..., 3, 3), m
        J_x, rows s_k^T.
    jacobian_theta : ndarray, shape (..., 3), m^2/rad
        Diagonal of J_theta, s_k . dE_k/dtheta_k.
    """

    pose: DeltaPose
    theta_dot: np.ndarray
    theta_ddot: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    elbow_velocity: np.ndarray
    elbow_acceleration: np.ndarray
    forearm_rate: np.ndarray
    forearm_acceleration: np.ndarray
    jacobian: np.ndarray
    jacobian_x: np.ndarray
    jacobian_theta: np.ndarray


def _prepare(theta, theta_dot, theta_ddot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    theta = check_theta(theta)
    theta_dot = check_theta(theta_dot, "theta_dot")
    theta_ddot = (
        np.zeros_like(theta) if theta_ddot is None else check_theta(theta_ddot, "theta_ddot")
    )
    a, ad, add = np.broadcast_arrays(theta, theta_dot, theta_ddot)
    return a, ad, add


def motion_kinematics(
    geometry: DeltaGeometry,
    theta: np.ndarray | Sequence[float],
    theta_dot: np.ndarray | Sequence[float],
    theta_ddot: np.ndarray | Sequence[float] | None = None,
    branch: PlatformBranch = "below",
) -> DeltaMotion:
    """Platform velocity and acceleration from the joint motion (analytic).

    Differentiating the closures ``|s_k|^2 = l^2`` once and twice (``docs/delta.md``, 3):

    ``J_x p_dot = J_theta theta_dot`` and
    ``J_x p_ddot = J_theta theta_ddot + (s_k . E''_k) theta_dot_k^2 - |s_dot_k|^2``,

    with ``J_x`` = rows s_k^T, ``J_theta = diag(s_k . E'_k)``, ``E'_k = -L w_k``,
    ``E''_k = -L u_k``.

    Parameters
    ----------
    geometry : DeltaGeometry
    theta : array-like, shape (..., 3), rad
    theta_dot : array-like, shape (..., 3), rad/s
    theta_ddot : array-like, shape (..., 3), rad/s^2, optional (default zero)
    branch : {"below", "above"}
        Forward-kinematics branch.

    Returns
    -------
    DeltaMotion
    """
    theta, theta_dot, theta_ddot = _prepare(theta, theta_dot, theta_ddot)
    _check_branch(branch, ("below", "above"), "branch")
    k = _motion_core(geometry, theta, theta_dot, theta_ddot, branch)
    valid = k["valid"]
    pose = DeltaPose(
        theta=theta,
        position=k["p"],
        elbows=np.where(valid[..., None, None], k["E"], np.nan),
        forearms=k["s"],
        valid=valid,
    )
    jx = np.where(valid[..., None, None], k["s"], np.nan)
    return DeltaMotion(
        pose=pose,
        theta_dot=theta_dot,
        theta_ddot=theta_ddot,
        velocity=k["p_dot"],
        acceleration=k["p_ddot"],
        elbow_velocity=k["e_dot"],
        elbow_acceleration=k["e_ddot"],
        forearm_rate=k["s_dot"],
        forearm_acceleration=k["s_ddot"],
        jacobian=k["jac"],
        jacobian_x=jx,
        jacobian_theta=k["g"],
    )


def jacobians(
    geometry: DeltaGeometry,
    theta: np.ndarray | Sequence[float],
    branch: PlatformBranch = "below",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The velocity Jacobians at crank angles theta.

    Returns
    -------
    (J_x, J_theta, J) : ndarrays of shapes (..., 3, 3), (..., 3, 3), (..., 3, 3)
        ``J_x p_dot = J_theta theta_dot`` (J_theta diagonal) and the forward Jacobian
        ``J = J_x^-1 J_theta`` (m/rad); NaN where there is no assembly.
    """
    theta = check_theta(theta)
    mk = motion_kinematics(geometry, theta, np.zeros_like(theta), branch=branch)
    jt = mk.jacobian_theta[..., None] * np.eye(3)
    return mk.jacobian_x, jt, mk.jacobian


@dataclass(frozen=True)
class JointMotion:
    """Joint motion that produces a given platform motion (inverse velocity kinematics).

    Attributes
    ----------
    theta, theta_dot, theta_ddot : ndarray, shape (..., 3)
        rad, rad/s, rad/s^2 (NaN where not reachable or at a type-1 singularity).
    valid : ndarray of bool, shape (...)
    within_limits : ndarray of bool, shape (...)
    """

    theta: np.ndarray
    theta_dot: np.ndarray
    theta_ddot: np.ndarray
    valid: np.ndarray
    within_limits: np.ndarray


def joint_motion(
    geometry: DeltaGeometry,
    p: np.ndarray | Sequence[float],
    p_dot: np.ndarray | Sequence[float],
    p_ddot: np.ndarray | Sequence[float] | None = None,
    branch: ArmBranch = "elbow_out",
) -> JointMotion:
    """Crank angles, rates and accelerations of a platform motion (closed form).

    ``theta_dot_k = s_k . p_dot / g_k`` and
    ``theta_ddot_k = (s_k . p_ddot - (s_k . E''_k) theta_dot_k^2 + |s_dot_k|^2) / g_k``
    with ``g_k = s_k . E'_k`` (the rows of the closure derivatives, ``docs/delta.md``, 3).

    Parameters
    ----------
    geometry : DeltaGeometry
    p, p_dot : array-like, shape (..., 3), m and m/s
    p_ddot : array-like, shape (..., 3), m/s^2, optional (default zero)
    branch : {"elbow_out", "elbow_in"}

    Returns
    -------
    JointMotion
    """
    p = check_position(p)
    p_dot = check_position(p_dot, "p_dot")
    p_ddot = np.zeros_like(p) if p_ddot is None else check_position(p_ddot, "p_ddot")
    p, p_dot, p_ddot = np.broadcast_arrays(p, p_dot, p_ddot)
    ik = inverse_kinematics(geometry, p, branch)
    th = ik.theta
    u, w, _, _ = _arm_vectors(geometry, th)
    big_l = geometry.upper_arm
    elbows = geometry.shoulders + big_l * u
    s = p[..., None, :] + geometry.platform_radius * geometry.radial - elbows
    e1, e2 = -big_l * w, -big_l * u
    g = _dot(s, e1)
    with np.errstate(invalid="ignore", divide="ignore"):
        th_dot = _dot(s, p_dot[..., None, :]) / g
        s_dot = p_dot[..., None, :] - e1 * th_dot[..., None]
        th_ddot = (
            _dot(s, p_ddot[..., None, :]) - _dot(s, e2) * th_dot**2 + _dot(s_dot, s_dot)
        ) / g
    ok = ik.valid & np.isfinite(th_dot).all(-1) & np.isfinite(th_ddot).all(-1)
    nan = ~ok[..., None]
    return JointMotion(
        theta=np.where(nan, np.nan, th),
        theta_dot=np.where(nan, np.nan, th_dot),
        theta_ddot=np.where(nan, np.nan, th_ddot),
        valid=ok,
        within_limits=ok & ik.within_limits,
    )


def singularity_measure(
    geometry: DeltaGeometry,
    theta: np.ndarray | Sequence[float],
    branch: PlatformBranch = "below",
) -> np.ndarray:
    """Normalised distance from both kinds of singularity, shape (...), in [0, 1].

    ``mu = |det D| * min_k |g_k| / (L l)`` with D the matrix of unit forearm directions
    (rows s_k / l) and ``g_k = s_k . E'_k`` the diagonal of J_theta (``docs/delta.md``,
    3.3). The first factor is 0 where the forearms are coplanar (det J_x = 0: the platform
    gains a direction of free motion) and 1 where they are mutually orthogonal; the second
    is 0 where a forearm lies along its arm (g_k = 0: the platform loses a direction, e.g.
    at the edge of the workspace) and 1 where every forearm is along its elbow's direction
    of motion. ``mu`` is dimensionless and independent of the robot's size. NaN where there
    is no assembly.
    """
    theta = check_theta(theta)
    _check_branch(branch, ("below", "above"), "branch")
    k = _forward_core(geometry, theta, branch)
    big_l, ell = geometry.upper_arm, geometry.forearm
    d = k["s"] / ell
    det = _dot(d[..., 0, :], _cross(d[..., 1, :], d[..., 2, :]))
    g = _dot(k["s"], -big_l * k["w"]) / (big_l * ell)
    return np.abs(det) * np.abs(g).min(axis=-1)
