"""The Delta robot's compiled kernel: :func:`._kernel.dynamics_chunk` for one state, in numba.

Internal. The numpy kernel (:mod:`._kernel`, lower platform branch) and
:func:`.kinematics.singularity_measure` are the reference: this is their transcription on
3-tuples (one entry per leg) in the same order of operations, held to them to 1e-12 in
``tests/test_compiled.py``; rigid and lumped forearms (a flag in the constants). A change
of the equations goes into both (``docs/kernels.md``).
"""

from __future__ import annotations

import math

import numpy as np

from ...kernels import CompiledKernel, robot_drivers, sin_cos
from ...kernels.ast_tools import _add, _cross, _dot, _mul, _pick, _r, _rb, _sm, _sub, _sum, _t3
from ._kernel import DeltaConstants

__all__ = ["DRIVERS", "delta_kernel", "pack"]

_L, _ELL, _OFF, _RX, _RY, _G, _GR = 0, 1, 2, 3, 6, 9, 12
_IARM, _MCX, _MCZ, _MP, _MF, _LAM, _IROD, _EF, _RIGID = 15, 16, 17, 18, 19, 20, 21, 22, 23
_SIZE = 24


def pack(c: DeltaConstants, rigid: bool) -> np.ndarray:
    """The kernel constants and the forearm model (rigid or lumped) as one float vector."""
    out = np.zeros(_SIZE)
    out[[_L, _ELL, _OFF]] = c.big_l, c.ell, c.offset
    out[_RX : _RX + 3] = c.rx.ravel()
    out[_RY : _RY + 3] = c.ry.ravel()
    out[_G : _G + 3] = c.g
    out[_GR : _GR + 3] = c.g_r.ravel()
    out[[_IARM, _MCX, _MCZ, _MP, _MF]] = c.i_arm, c.m_arm_cx, c.m_arm_cz, c.m_p, c.m_f
    out[[_LAM, _IROD, _EF, _RIGID]] = c.lam, c.i_rod, c.elbow_fraction, float(rigid)
    return out


def _state(c, q0, q1, q2, qd0, qd1, qd2, qdd0, qdd1, qdd2):  # pragma: no cover - compiled
    """Inverse dynamics of one state (arm angles, rates, accelerations).

    Returns (tau0, tau1, tau2, assembled (1.0 or 0.0), singularity measure mu, 0 where
    NaN).

    One concept: the scalar transcription of ``_kernel.dynamics_chunk`` that numba inlines
    into the driver's sample loop (sphere intersection, rates, virtual power).
    """
    big_l, ell, off = c[_L], c[_ELL], c[_OFF]
    rx, ry = _t3(c, _RX), _t3(c, _RY)
    thd = (qd0, qd1, qd2)
    thdd = (qdd0, qdd1, qdd2)
    sn0, cs0 = sin_cos(q0)
    sn1, cs1 = sin_cos(q1)
    sn2, cs2 = sin_cos(q2)
    cs = (cs0, cs1, cs2)
    sn = (sn0, sn1, sn2)
    rho = (off + big_l * cs[0], off + big_l * cs[1], off + big_l * cs[2])
    cx_, cy_, cz_ = _mul(rho, rx), _mul(rho, ry), _sm(-big_l, sn)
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
    d2 = ell * ell - (qx * qx + qy * qy + qz * qz)
    valid = (d2 >= 0.0) & (nn > 1e-20 * aa * bb)
    sgn = -1.0 if nz > 0.0 else 1.0
    hh = sgn * math.sqrt((d2 if valid else math.nan) / nn)
    px, py, pz = cx_[0] + qx + hh * nx, cy_[0] + qy + hh * ny, cz_[0] + qz + hh * nz
    sx = (px - cx_[0], px - cx_[1], px - cx_[2])
    sy = (py - cy_[0], py - cy_[1], py - cy_[2])
    sz = (pz - cz_[0], pz - cz_[1], pz - cz_[2])
    msn, mcs = _sm(-big_l, sn), _sm(-big_l, cs)
    e1x, e1y, e1z = _mul(msn, rx), _mul(msn, ry), mcs
    e2x, e2y, e2z = _mul(mcs, rx), _mul(mcs, ry), _sm(big_l, sn)
    g = _add(_add(_mul(sx, e1x), _mul(sy, e1y)), _mul(sz, e1z))
    sxj, syj, szj = _r(sx), _r(sy), _r(sz)
    sxjj, syjj, szjj = _rb(sx), _rb(sy), _rb(sz)
    colx = _sub(_mul(syj, szjj), _mul(szj, syjj))
    coly = _sub(_mul(szj, sxjj), _mul(sxj, szjj))
    colz = _sub(_mul(sxj, syjj), _mul(syj, sxjj))
    inv_det = 1.0 / (sx[0] * colx[0] + sy[0] * coly[0] + sz[0] * colz[0])
    gd = _mul(g, thd)
    vx = _sum(_mul(colx, gd)) * inv_det
    vy = _sum(_mul(coly, gd)) * inv_det
    vz = _sum(_mul(colz, gd)) * inv_det
    thd2 = _mul(thd, thd)
    sdx = (vx - e1x[0] * thd[0], vx - e1x[1] * thd[1], vx - e1x[2] * thd[2])
    sdy = (vy - e1y[0] * thd[0], vy - e1y[1] * thd[1], vy - e1y[2] * thd[2])
    sdz = (vz - e1z[0] * thd[0], vz - e1z[1] * thd[1], vz - e1z[2] * thd[2])
    rhs = _sub(
        _add(_mul(g, thdd), _mul(_add(_add(_mul(sx, e2x), _mul(sy, e2y)), _mul(sz, e2z)), thd2)),
        _add(_add(_mul(sdx, sdx), _mul(sdy, sdy)), _mul(sdz, sdz)),
    )
    ax_ = _sum(_mul(colx, rhs)) * inv_det
    ay_ = _sum(_mul(coly, rhs)) * inv_det
    az_ = _sum(_mul(colz, rhs)) * inv_det
    edx = _add(_mul(e1x, thdd), _mul(e2x, thd2))
    edy = _add(_mul(e1y, thdd), _mul(e2y, thd2))
    edz = _add(_mul(e1z, thdd), _mul(e2z, thd2))
    gx, gy, gz = c[_G], c[_G + 1], c[_G + 2]
    g_r = _t3(c, _GR)
    g_w = _add(_mul(sn, g_r), _sm(gz, cs))
    g_u = _sub(_mul(cs, g_r), _sm(gz, sn))
    i_arm, m_cx, m_cz = c[_IARM], c[_MCX], c[_MCZ]
    tau_arm = _sub(_add(_sm(i_arm, thdd), _sm(m_cx, g_w)), _sm(m_cz, g_u))
    m_f = c[_MF]
    # Both forearm models are evaluated and one selected (no branch: the loop vectorises).
    lam = c[_LAM]
    lam1 = 1.0 - lam
    i_rod = c[_IROD]
    fx = (
        m_f * (lam1 * edx[0] + lam * ax_ - gx),
        m_f * (lam1 * edx[1] + lam * ax_ - gx),
        m_f * (lam1 * edx[2] + lam * ax_ - gx),
    )
    fy = (
        m_f * (lam1 * edy[0] + lam * ay_ - gy),
        m_f * (lam1 * edy[1] + lam * ay_ - gy),
        m_f * (lam1 * edy[2] + lam * ay_ - gy),
    )
    fz = (
        m_f * (lam1 * edz[0] + lam * az_ - gz),
        m_f * (lam1 * edz[1] + lam * az_ - gz),
        m_f * (lam1 * edz[2] + lam * az_ - gz),
    )
    sddx = (ax_ - edx[0], ax_ - edx[1], ax_ - edx[2])
    sddy = (ay_ - edy[0], ay_ - edy[1], ay_ - edy[2])
    sddz = (az_ - edz[0], az_ - edz[1], az_ - edz[2])
    ell2 = ell * ell
    pr = _add(_add(_mul(sx, sddx), _mul(sy, sddy)), _mul(sz, sddz))
    proj = (pr[0] / ell2, pr[1] / ell2, pr[2] / ell2)
    rx_ = _sm(i_rod, _sub(sddx, _mul(sx, proj)))
    ry_ = _sm(i_rod, _sub(sddy, _mul(sy, proj)))
    rz_ = _sm(i_rod, _sub(sddz, _mul(sz, proj)))
    phx_r = _sum(_add(_sm(lam, fx), rx_))
    phy_r = _sum(_add(_sm(lam, fy), ry_))
    phz_r = _sum(_add(_sm(lam, fz), rz_))
    psi_r = _add(
        _add(_mul(e1x, _sub(_sm(lam1, fx), rx_)), _mul(e1y, _sub(_sm(lam1, fy), ry_))),
        _mul(e1z, _sub(_sm(lam1, fz), rz_)),
    )
    ef = c[_EF]
    me = ef * m_f
    mw = 3.0 * (1.0 - ef) * m_f
    phx_l, phy_l, phz_l = mw * (ax_ - gx), mw * (ay_ - gy), mw * (az_ - gz)
    psi_l = _sm(
        me,
        _add(
            _add(
                _mul(e1x, (edx[0] - gx, edx[1] - gx, edx[2] - gx)),
                _mul(e1y, (edy[0] - gy, edy[1] - gy, edy[2] - gy)),
            ),
            _mul(e1z, (edz[0] - gz, edz[1] - gz, edz[2] - gz)),
        ),
    )
    rigid = c[_RIGID] != 0.0
    phx = phx_r if rigid else phx_l
    phy = phy_r if rigid else phy_l
    phz = phz_r if rigid else phz_l
    psi_e = _pick(rigid, psi_r, psi_l)
    m_p = c[_MP]
    fpx, fpy, fpz = m_p * (ax_ - gx), m_p * (ay_ - gy), m_p * (az_ - gz)
    gi = (g[0] * inv_det, g[1] * inv_det, g[2] * inv_det)
    tau_plat = _mul(gi, _add(_add(_sm(fpx, colx), _sm(fpy, coly)), _sm(fpz, colz)))
    tau_fore = _add(psi_e, _mul(gi, _add(_add(_sm(phx, colx), _sm(phy, coly)), _sm(phz, colz))))
    tau = _add(_add(tau_arm, tau_fore), tau_plat)
    fin = math.isfinite(px) & math.isfinite(py) & math.isfinite(pz)
    fin = fin & math.isfinite(tau[0]) & math.isfinite(tau[1]) & math.isfinite(tau[2])
    # singularity_measure: |det(s_k / l)| min_k |g_k| / (L l)
    d0 = (sx[0] / ell, sy[0] / ell, sz[0] / ell)
    d1 = (sx[1] / ell, sy[1] / ell, sz[1] / ell)
    d2v = (sx[2] / ell, sy[2] / ell, sz[2] / ell)
    det = _dot(d0, _cross(d1, d2v))
    le = big_l * ell
    gmin = min(abs(g[0] / le), min(abs(g[1] / le), abs(g[2] / le)))
    mu = abs(det) * gmin
    mu = mu if math.isfinite(mu) else 0.0
    return tau[0], tau[1], tau[2], 1.0 if fin else 0.0, mu


#: The Delta's state loop and drivers (:func:`parapath.kernels.robot_drivers`).
DRIVERS = robot_drivers("delta", _state, 3, 0, _SIZE)


def delta_kernel(c: DeltaConstants, rigid: bool) -> CompiledKernel | None:
    """The compiled kernel of a Delta robot (None without numba)."""
    return DRIVERS.kernel(pack(c, rigid))
