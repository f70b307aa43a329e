"""Inverse kinematics of an MJCF robot: the actuated coordinates of a platform pose."""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from ...core.errors import ParapathInputError
from .closure import new_work

if TYPE_CHECKING:
    from .model import MjcfModel

__all__ = ["euler_zyx_from_matrix", "inverse_kinematics", "matrix_from_euler_zyx"]

_MAX_ITER = 40
_TOL = 1e-10
_RCOND = 1e-9


def euler_zyx_from_matrix(rotation: np.ndarray) -> np.ndarray:
    """(yaw, pitch, roll) (..., 3), rad, of R = Rz(yaw) Ry(pitch) Rx(roll) (..., 3, 3)."""
    r = np.asarray(rotation, dtype=float)
    yaw = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    pitch = -np.arcsin(np.clip(r[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    return np.stack([yaw, pitch, roll], axis=-1)


def matrix_from_euler_zyx(a: np.ndarray) -> np.ndarray:
    cy, sy, cp, sp, cr, sr = (
        np.cos(a[0]),
        np.sin(a[0]),
        np.cos(a[1]),
        np.sin(a[1]),
        *(
            np.cos(a[2]),
            np.sin(a[2]),
        ),
    )
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


def inverse_kinematics(
    robot: MjcfModel,
    position: np.ndarray,
    reference: np.ndarray | None = None,
    orientation: np.ndarray | None = None,
) -> np.ndarray:
    """Actuated coordinates (n,) that put the platform frame at ``position`` (3,), m,
    and, if given, at Z-Y-X angles ``orientation`` (3,), rad.

    Gauss-Newton on all coordinates with the closure residual and the pose error
    stacked (minimum-norm steps), started from the assembly at ``reference`` (n,)
    (default: the home pose). Raises ``ParapathInputError`` naming the pose if it is
    not reached or needs actuated coordinates outside their ranges.
    """
    target = np.asarray(position, dtype=float)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise ParapathInputError(f"platform position {position!r} must be 3 finite numbers (m)")
    rot_t = None
    if orientation is not None:
        ang = np.asarray(orientation, dtype=float)
        if ang.shape != (3,) or not np.all(np.isfinite(ang)):
            raise ParapathInputError(
                f"platform orientation {orientation!r} must be 3 finite Z-Y-X angles (rad)"
            )
        rot_t = matrix_from_euler_zyx(ang)
    where = f"platform position {np.round(target * 1e3, 3).tolist()} mm" + (
        ""
        if orientation is None
        else f", angles {np.round(np.degrees(np.asarray(orientation)), 3).tolist()} deg"
    )
    m = robot.model
    work = new_work(m, robot._home)
    qa = robot._home[robot._aqpos].copy()
    if reference is not None:
        ref = np.asarray(reference, dtype=float)
        if ref.shape == (robot.n,) and robot._assemble(work, ref):
            qa = ref.copy()
    kind, obj = robot._platform
    body = int(m.site_bodyid[obj]) if kind == "site" else obj
    jacp = np.zeros((3, m.nv))
    jacr = np.zeros((3, m.nv))
    tol = _TOL * robot.length_scale
    converged = False
    # Gauss-Newton in the actuated coordinates; the passive ones follow by the closure
    # (continuation from the previous iterate: the assembly mode of the reference).
    for _ in range(2 * _MAX_ITER):
        if not robot._assemble(work, qa):
            break
        d = work.data
        p, r = robot._platform_frame(d)
        err = [p - target] if rot_t is None else [p - target, _world_rotvec(r, rot_t)]
        e = np.concatenate(err)
        if float(np.abs(e).max()) < tol:
            converged = True
            break
        jac = robot._jac(d)
        gp = -np.linalg.lstsq(jac[:, robot._pdof], jac[:, robot._adof], rcond=_RCOND)[0]
        mujoco.mj_jac(m, d, jacp, jacr, p, body)
        rows = [jacp] if rot_t is None else [jacp, jacr]
        jpose = np.vstack([j[:, robot._adof] + j[:, robot._pdof] @ gp for j in rows])
        step = -np.linalg.lstsq(jpose, e, rcond=_RCOND)[0]
        big = float(np.max(np.abs(step * robot._layout.act_scale)))
        if big > 0.2:
            step *= 0.2 / big
        qa = qa + step
    if not converged:
        raise ParapathInputError(
            f"{where} is out of the {robot.name} robot's reach (no assembly found from the "
            "reference pose); choose a pose inside the workspace"
        )
    for j, v in zip(robot.actuated, qa, strict=True):
        if not j.lower <= v <= j.upper:
            f = j.kind.display_factor
            raise ParapathInputError(
                f"{where} needs {j.name} = {v * f:.6g} {j.kind.display_unit}, outside "
                f"[{j.lower * f:.6g}, {j.upper * f:.6g}] {j.kind.display_unit}"
            )
    return qa


def _world_rotvec(r: np.ndarray, r_target: np.ndarray) -> np.ndarray:
    """Rotation vector (world frame), rad, of R R_target^T: the orientation error whose
    Jacobian is the world angular-velocity Jacobian (to first order)."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(r @ r_target.T).ravel())
    w = quat[0]
    v = quat[1:]
    sn = float(np.linalg.norm(v))
    if sn < 1e-15:
        return 2.0 * v
    angle = 2.0 * np.arctan2(sn, w)
    return angle * v / sn
