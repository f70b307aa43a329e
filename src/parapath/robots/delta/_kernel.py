"""The Delta robot's inverse-dynamics kernel: the hot path of :func:`inverse_dynamics`.

Internal. The same equations as :func:`parapath.robots.delta.dynamics._reference_core`
(``docs/delta.md``, sections 2-4), written component by component in the leg-first layout
of :mod:`robots.capaman._kernel`: per-leg quantities are arrays of shape (3, M) (one row per
leg), platform quantities (M,). Evaluated in cache-sized chunks on parapath's thread pool
(:func:`parapath.core.chunks.run_chunked`); every operation is element-wise in M, so the
result does not depend on the chunking.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import DeltaRobot

# Leg k's two partners in the adjugate columns s_{k+1} x s_{k+2}.
_J = [1, 2, 0]
_JJ = [2, 0, 1]


@dataclass(frozen=True)
class DeltaConstants:
    """Geometry, mass and gravity constants in the kernel's (3, 1) column layout."""

    big_l: float
    ell: float
    offset: float  # R - r
    rx: np.ndarray
    ry: np.ndarray
    g: np.ndarray  # (3,)
    g_r: np.ndarray  # (3, 1): g . r_k
    i_arm: float  # arm inertia about its shoulder axis
    m_arm_cx: float
    m_arm_cz: float
    m_p: float
    m_f: float
    lam: float  # centre of mass of the rod pair from the elbow, over l
    i_rod: float  # I_f / l^2
    elbow_fraction: float


def constants(robot: DeltaRobot) -> DeltaConstants:
    """Kernel constants of a robot."""
    geo, ms = robot.geometry, robot.masses
    arm, fa = ms.upper_arm, ms.forearm
    cx, cz = float(arm.com[0]), float(arm.com[2])
    col = lambda v: np.ascontiguousarray(np.asarray(v, dtype=float).reshape(3, 1))  # noqa: E731
    return DeltaConstants(
        big_l=geo.upper_arm,
        ell=geo.forearm,
        offset=geo.base_radius - geo.platform_radius,
        rx=col(geo.radial[:, 0]),
        ry=col(geo.radial[:, 1]),
        g=np.array(robot.gravity),
        g_r=col(geo.radial @ robot.gravity),
        i_arm=float(arm.inertia[1, 1]) + arm.mass * (cx * cx + cz * cz),
        m_arm_cx=arm.mass * cx,
        m_arm_cz=arm.mass * cz,
        m_p=ms.platform.mass + ms.payload.mass,
        m_f=fa.mass,
        lam=fa.com_from_elbow / geo.forearm,
        i_rod=fa.inertia_transverse / geo.forearm**2,
        elbow_fraction=fa.lumped_elbow_fraction,
    )


def dynamics_chunk(
    c: DeltaConstants,
    th: np.ndarray,
    thd: np.ndarray,
    thdd: np.ndarray,
    rigid: bool,
    below: bool,
) -> dict[str, np.ndarray]:
    """Torques and platform position of (3, M) joint states (NaN where not assembled).

    One concept: the closed-form chain of ``docs/delta.md`` (sphere intersection, rates,
    virtual power) component-wise on (3, M) arrays; each step's intermediates feed the next.
    """
    big_l = c.big_l
    cs, sn = np.cos(th), np.sin(th)
    rho = c.offset + big_l * cs
    # Sphere centres C_k (3, M) per component and the circumcentre of C_0 C_1 C_2.
    cx_, cy_, cz_ = rho * c.rx, rho * c.ry, -big_l * sn
    ax, ay, az = cx_[1] - cx_[0], cy_[1] - cy_[0], cz_[1] - cz_[0]
    bx, by, bz = cx_[2] - cx_[0], cy_[2] - cy_[0], cz_[2] - cz_[0]
    nx, ny, nz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    nn = nx * nx + ny * ny + nz * nz
    aa, bb = ax * ax + ay * ay + az * az, bx * bx + by * by + bz * bz
    mx, my, mz = aa * bx - bb * ax, aa * by - bb * ay, aa * bz - bb * az
    inv2 = 0.5 / nn
    qx = (my * nz - mz * ny) * inv2
    qy = (mz * nx - mx * nz) * inv2
    qz = (mx * ny - my * nx) * inv2
    d2 = c.ell * c.ell - (qx * qx + qy * qy + qz * qz)
    valid = (d2 >= 0.0) & (nn > 1e-20 * aa * bb)
    sgn = np.where(nz > 0.0, -1.0, 1.0)
    if not below:
        sgn = -sgn
    hh = sgn * np.sqrt(np.where(valid, d2, np.nan) / nn)
    px, py, pz = cx_[0] + qx + hh * nx, cy_[0] + qy + hh * ny, cz_[0] + qz + hh * nz
    # Forearm vectors s_k = p - C_k; E'_k = -L w_k; E''_k = -L u_k; g_k = s_k . E'_k.
    sx, sy, sz = px - cx_, py - cy_, pz - cz_
    e1x, e1y, e1z = -big_l * sn * c.rx, -big_l * sn * c.ry, -big_l * cs
    e2x, e2y, e2z = -big_l * cs * c.rx, -big_l * cs * c.ry, big_l * sn
    g = sx * e1x + sy * e1y + sz * e1z
    # Adjugate columns of J_x (rows s_k): col_k = s_{k+1} x s_{k+2}; det = s_0 . col_0.
    sxj, syj, szj = sx[_J], sy[_J], sz[_J]
    sxjj, syjj, szjj = sx[_JJ], sy[_JJ], sz[_JJ]
    colx = syj * szjj - szj * syjj
    coly = szj * sxjj - sxj * szjj
    colz = sxj * syjj - syj * sxjj
    inv_det = 1.0 / (sx[0] * colx[0] + sy[0] * coly[0] + sz[0] * colz[0])
    gd = g * thd
    vx = (colx * gd).sum(axis=0) * inv_det
    vy = (coly * gd).sum(axis=0) * inv_det
    vz = (colz * gd).sum(axis=0) * inv_det
    thd2 = thd * thd
    sdx, sdy, sdz = vx - e1x * thd, vy - e1y * thd, vz - e1z * thd
    rhs = g * thdd + (sx * e2x + sy * e2y + sz * e2z) * thd2 - (sdx * sdx + sdy * sdy + sdz * sdz)
    ax_ = (colx * rhs).sum(axis=0) * inv_det
    ay_ = (coly * rhs).sum(axis=0) * inv_det
    az_ = (colz * rhs).sum(axis=0) * inv_det
    # Elbow accelerations.
    edx = e1x * thdd + e2x * thd2
    edy = e1y * thdd + e2y * thd2
    edz = e1z * thdd + e2z * thd2
    gx, gy, gz = (float(v) for v in c.g)
    # Upper arms: I theta_ddot - m g . (-c_x w + c_z u).
    g_w = sn * c.g_r + cs * gz
    g_u = cs * c.g_r - sn * gz
    tau_arm = c.i_arm * thdd + c.m_arm_cx * g_w - c.m_arm_cz * g_u
    # Forearm shares: platform side phi, elbow side psi.
    if rigid:
        lam, lam1 = c.lam, 1.0 - c.lam
        fx = c.m_f * (lam1 * edx + lam * ax_ - gx)
        fy = c.m_f * (lam1 * edy + lam * ay_ - gy)
        fz = c.m_f * (lam1 * edz + lam * az_ - gz)
        sddx, sddy, sddz = ax_ - edx, ay_ - edy, az_ - edz
        proj = (sx * sddx + sy * sddy + sz * sddz) / (c.ell * c.ell)
        rx_, ry_, rz_ = (
            c.i_rod * (sddx - sx * proj),
            c.i_rod * (sddy - sy * proj),
            c.i_rod * (sddz - sz * proj),
        )
        phx = (lam * fx + rx_).sum(axis=0)
        phy = (lam * fy + ry_).sum(axis=0)
        phz = (lam * fz + rz_).sum(axis=0)
        psi_e = e1x * (lam1 * fx - rx_) + e1y * (lam1 * fy - ry_) + e1z * (lam1 * fz - rz_)
    else:
        me = c.elbow_fraction * c.m_f
        mw = 3.0 * (1.0 - c.elbow_fraction) * c.m_f
        phx, phy, phz = mw * (ax_ - gx), mw * (ay_ - gy), mw * (az_ - gz)
        psi_e = me * (e1x * (edx - gx) + e1y * (edy - gy) + e1z * (edz - gz))
    # J^T v: (J^T v)_j = g_j (col_j . v) / det.
    fpx, fpy, fpz = c.m_p * (ax_ - gx), c.m_p * (ay_ - gy), c.m_p * (az_ - gz)
    gi = g * inv_det
    tau_plat = gi * (colx * fpx + coly * fpy + colz * fpz)
    tau_fore = psi_e + gi * (colx * phx + coly * phy + colz * phz)
    tau = tau_arm + tau_fore + tau_plat
    return {
        "tau": tau,
        "tau_arm": tau_arm,
        "tau_fore": tau_fore,
        "tau_plat": tau_plat,
        "p": np.stack([px, py, pz]),
    }
