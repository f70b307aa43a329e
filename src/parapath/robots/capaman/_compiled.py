"""CaPaMan's compiled kernel: :mod:`._kernel`'s equations, one state at a time, in numba.

Internal. The numpy kernel (:mod:`._kernel`) is the reference: this is a line-by-line
transcription of :func:`._kernel.position_chunk`, :func:`._kernel.motion_chunk` and
:func:`._kernel._platform_share` on 3-tuples (one entry per leg, kept in registers) in
the same order of operations, held to it to 1e-12 in ``tests/test_compiled.py``. A change
of the equations goes into both (``docs/kernels.md``).

The drivers (:data:`DRIVERS`) are made from :func:`_state` by the one driver of
:mod:`parapath.kernels.driver`.
"""

from __future__ import annotations

import math

import numpy as np

from ...kernels import CompiledKernel, expand_tuple_ops, jit, robot_drivers, sin_cos
from ...kernels.ast_tools import (
    _add,
    _cross,
    _mul,
    _pick,
    _r,
    _rb,
    _sm,
    _solve,
    _solve_t,
    _sub,
    _sum,
    _t3,
)
from ._kernel import GeometryConstants, MassConstants

__all__ = ["DRIVERS", "capaman_kernel", "pack"]

# Offsets in the packed constants.
_B, _H, _RP, _RF = 0, 1, 2, 3
_RX, _RY, _TX, _TY = 4, 7, 10, 13
_C0, _S0, _SC = 16, 17, 18
_MP, _COM, _HAS_COM, _INERTIA, _AXISYM, _IXY, _IZ, _MBAR = 19, 20, 23, 24, 33, 34, 35, 36
_G, _GR, _ILEG, _GC, _GS = 37, 40, 43, 44, 47
_SIZE = 50


def pack(c: GeometryConstants, m: MassConstants) -> np.ndarray:
    """The kernel constants of a geometry and a mass model as one float vector."""
    out = np.zeros(_SIZE)
    out[[_B, _H, _RP, _RF]] = c.b, c.h, c.rp, c.rf
    for off, v in ((_RX, c.rx), (_RY, c.ry), (_TX, c.tx), (_TY, c.ty)):
        out[off : off + 3] = v.ravel()
    out[[_C0, _S0, _SC]] = c.c0, c.s0, c.scale
    out[_MP] = m.m_p
    out[_COM : _COM + 3] = m.com
    out[_HAS_COM] = float(m.has_com)
    out[_INERTIA : _INERTIA + 9] = np.asarray(m.inertia, dtype=float).ravel()
    out[[_AXISYM, _IXY, _IZ, _MBAR]] = float(m.axisym), m.i_xy, m.i_z, m.m_bar
    out[_G : _G + 3] = m.g
    out[_GR : _GR + 3] = m.g_r.ravel()
    out[_ILEG] = m.i_leg
    out[_GC : _GC + 3] = m.grav_c.ravel()
    out[_GS : _GS + 3] = m.grav_s.ravel()
    return out


# ---------------------------------------------------------------- helpers


@jit(inline=True)
@expand_tuple_ops
def _ginv(sc, n, v):  # pragma: no cover - compiled
    nv = 0.5 * (n[0] * v[0] + n[1] * v[1] + n[2] * v[2])
    return (sc * (v[0] - n[0] * nv), sc * (v[1] - n[1] * nv), sc * (v[2] - n[2] * nv))


@jit(inline=True)
@expand_tuple_ops
def _rho_cross(rhx, rhy, rhz, wx, wy, wz):  # pragma: no cover - compiled
    return (
        _sum(_sub(_mul(rhy, wz), _mul(rhz, wy))),
        _sum(_sub(_mul(rhz, wx), _mul(rhx, wz))),
        _sum(_sub(_mul(rhx, wy), _mul(rhy, wx))),
    )


@jit(inline=True)
@expand_tuple_ops
def _apply_inertia(c, e1, e2, n, v):  # pragma: no cover - compiled
    """R I R^T v with R = [e1 e2 n] (_kernel._apply_inertia)."""
    b0 = e1[0] * v[0] + e1[1] * v[1] + e1[2] * v[2]
    b1 = e2[0] * v[0] + e2[1] * v[1] + e2[2] * v[2]
    b2 = n[0] * v[0] + n[1] * v[1] + n[2] * v[2]
    o = _INERTIA
    i0 = c[o] * b0 + c[o + 1] * b1 + c[o + 2] * b2
    i1 = c[o + 3] * b0 + c[o + 4] * b1 + c[o + 5] * b2
    i2 = c[o + 6] * b0 + c[o + 7] * b1 + c[o + 8] * b2
    return (
        e1[0] * i0 + e2[0] * i1 + n[0] * i2,
        e1[1] * i0 + e2[1] * i1 + n[1] * i2,
        e1[2] * i0 + e2[2] * i1 + n[2] * i2,
    )


# ---------------------------------------------------------------- one state


def _state(c, q0, q1, q2, qd0, qd1, qd2, qdd0, qdd1, qdd2):  # pragma: no cover - compiled
    """Inverse dynamics of one state (crank angles, rates, accelerations).

    Returns (tau0, tau1, tau2, stroke0, stroke1, stroke2, assembled (1.0 or 0.0), Hadamard
    ratio of the closure matrix).

    One concept: the scalar transcription of ``_kernel.motion_chunk`` that numba inlines
    into the driver's sample loop; split into calls, its locals would travel as tuples of
    a dozen floats between them.
    """
    b, h, rp, rf = c[_B], c[_H], c[_RP], c[_RF]
    rx, ry, tx, ty = _t3(c, _RX), _t3(c, _RY), _t3(c, _TX), _t3(c, _TY)
    rxj, ryj, txj, tyj = _r(rx), _r(ry), _r(tx), _r(ty)
    c0, s0 = c[_C0], c[_S0]
    s_0, c_0 = sin_cos(q0)
    s_1, c_1 = sin_cos(q1)
    s_2, c_2 = sin_cos(q2)
    sa, ca = (s_0, s_1, s_2), (c_0, c_1, c_2)
    ad = (qd0, qd1, qd2)
    add = (qdd0, qdd1, qdd2)
    # position_chunk
    ct = _sm(b, ca)
    z = (b * sa[0] + h, b * sa[1] + h, b * sa[2] + h)
    dz = _sub(z, _r(z))
    k3 = 3.0 * rp * rp
    d2 = (k3 - dz[0] * dz[0], k3 - dz[1] * dz[1], k3 - dz[2] * dz[2])
    d12 = math.sqrt(d2[0])
    x3 = (d2[0] + d2[2] - d2[1]) / (2.0 * d12)
    y3 = math.sqrt(d2[2] - x3 * x3)
    gx = (d12 + x3) * (1.0 / 3.0)
    gy = y3 * (1.0 / 3.0)
    qx0 = (-gx, d12 - gx, x3 - gx)
    qy0 = (-gy, -gy, y3 - gy)
    qx = _sub(_sm(c0, qx0), _sm(s0, qy0))
    qy = _add(_sm(s0, qx0), _sm(c0, qy0))
    tq = _add(_mul(tx, qx), _mul(ty, qy))
    rq = _add(_mul(rx, qx), _mul(ry, qy))
    a_sum = _sum(tq)
    beta = _sum(rq)
    gamma = _sum(ct)
    inv_rho = 1.0 / math.sqrt(a_sum * a_sum + beta * beta)
    ah = a_sum * inv_rho
    bh = beta * inv_rho
    kappa = gamma * inv_rho
    sigma = math.sqrt(1.0 - kappa * kappa)
    cphi = ah * kappa + bh * sigma
    sphi = bh * kappa - ah * sigma
    e = _sub(ct, _add(_sm(cphi, tq), _sm(sphi, rq)))
    px = (2.0 / 3.0) * _sum(_mul(e, tx))
    py = (2.0 / 3.0) * _sum(_mul(e, ty))
    hx = (
        px + cphi * qx[0] - sphi * qy[0],
        px + cphi * qx[1] - sphi * qy[1],
        px + cphi * qx[2] - sphi * qy[2],
    )
    hy = (
        py + sphi * qx[0] + cphi * qy[0],
        py + sphi * qx[1] + cphi * qy[1],
        py + sphi * qx[2] + cphi * qy[2],
    )
    hz = z
    stroke = _sub(_add(_mul(hx, rx), _mul(hy, ry)), (rf, rf, rf))
    # motion_chunk
    dx = _sub(hx, _r(hx))
    dy = _sub(hy, _r(hy))
    A = _add(_mul(dx, rx), _mul(dy, ry))
    B = _add(_mul(dx, rxj), _mul(dy, ryj))
    dti = _add(_mul(dx, tx), _mul(dy, ty))
    dtj = _add(_mul(dx, txj), _mul(dy, tyj))
    vt = _sm(-b, sa)
    vz = ct
    E = _add(_mul(dti, vt), _mul(dz, vz))
    F = _add(_mul(dtj, _r(vt)), _mul(dz, _r(vz)))
    A0, A1, A2 = A
    B0, B1, B2 = B
    det = A0 * A1 * A2 - B0 * B1 * B2
    idet = 1.0 / det
    minv = (
        A1 * A2 * idet,
        A2 * B0 * idet,
        B0 * B1 * idet,
        B1 * B2 * idet,
        A0 * A2 * idet,
        A0 * B1 * idet,
        A1 * B2 * idet,
        B0 * B2 * idet,
        A0 * A1 * idet,
    )
    sd = _solve(minv, _sub(_mul(F, _r(ad)), _mul(E, ad)))
    adt = _mul(ad, vt)
    vx = _add(_mul(sd, rx), _mul(adt, tx))
    vy = _add(_mul(sd, ry), _mul(adt, ty))
    vzk = _mul(ad, vz)
    ad2 = _mul(ad, ad)
    acc_t = _mul((-ad2[0], -ad2[1], -ad2[2]), ct)
    acc_z = _mul((-ad2[0], -ad2[1], -ad2[2]), (hz[0] - h, hz[1] - h, hz[2] - h))
    dvx = _sub(vx, _r(vx))
    dvy = _sub(vy, _r(vy))
    dvz = _sub(vzk, _r(vzk))
    y = _sub(_mul(F, _r(add)), _mul(E, add))
    y = _sub(
        y,
        _sub(
            _add(_mul(dti, acc_t), _mul(dz, acc_z)),
            _add(_mul(dtj, _r(acc_t)), _mul(dz, _r(acc_z))),
        ),
    )
    y = _sub(y, _add(_add(_mul(dvx, dvx), _mul(dvy, dvy)), _mul(dvz, dvz)))
    sdd = _solve(minv, y)
    tang = _add(_mul(add, vt), acc_t)
    ax = _add(_mul(sdd, rx), _mul(tang, tx))
    ay = _add(_mul(sdd, ry), _mul(tang, ty))
    azk = _add(_mul(add, vz), acc_z)
    third = 1.0 / 3.0
    cx, cy, cz = _sum(hx) * third, _sum(hy) * third, _sum(hz) * third
    rhx = (hx[0] - cx, hx[1] - cx, hx[2] - cx)
    rhy = (hy[0] - cy, hy[1] - cy, hy[2] - cy)
    rhz = (hz[0] - cz, hz[1] - cz, hz[2] - cz)
    k1 = 2.0 / (3.0 * rp)
    e1 = (k1 * _sum(_mul(rhx, rx)), k1 * _sum(_mul(rhy, rx)), k1 * _sum(_mul(rhz, rx)))
    e2 = (k1 * _sum(_mul(rhx, ry)), k1 * _sum(_mul(rhy, ry)), k1 * _sum(_mul(rhz, ry)))
    n = _cross(e1, e2)
    sc = c[_SC]
    rcv = _rho_cross(rhx, rhy, rhz, vx, vy, vzk)
    om = _ginv(sc, n, rcv)
    nom = n[0] * om[0] + n[1] * om[1] + n[2] * om[2]
    igw = ((om[0] + n[0] * nom) / sc, (om[1] + n[1] * nom) / sc, (om[2] + n[2] * nom) / sc)
    rca = _rho_cross(rhx, rhy, rhz, ax, ay, azk)
    tq2 = _sub(rca, _cross(om, igw))
    omd = _ginv(sc, n, tq2)
    acc = (_sum(ax) * third, _sum(ay) * third, _sum(azk) * third)
    norms = math.sqrt((A0 * A0 + B0 * B0) * (A1 * A1 + B1 * B1) * (A2 * A2 + B2 * B2))
    ratio = abs(det) / norms
    # _platform_share
    g = _t3(c, _G)
    # Both branches of the numpy kernel's `if` are evaluated and one is selected (a loop
    # without branches vectorises); a zero centre of mass adds exact zeros.
    com = _t3(c, _COM)
    rc = (
        com[0] * e1[0] + com[1] * e2[0] + com[2] * n[0],
        com[0] * e1[1] + com[1] * e2[1] + com[2] * n[1],
        com[0] * e1[2] + com[1] * e2[2] + com[2] * n[2],
    )
    w_x_rc = _cross(om, rc)
    acc_g = _add(_add(acc, _cross(omd, rc)), _cross(om, w_x_rc))
    m_p = c[_MP]
    wf = (m_p * (acc_g[0] - g[0]), m_p * (acc_g[1] - g[1]), m_p * (acc_g[2] - g[2]))
    i_xy = c[_IXY]
    dI = c[_IZ] - i_xy
    nw = n[0] * om[0] + n[1] * om[1] + n[2] * om[2]
    nwd = n[0] * omd[0] + n[1] * omd[1] + n[2] * omd[2]
    iw_a = (
        i_xy * om[0] + dI * n[0] * nw,
        i_xy * om[1] + dI * n[1] * nw,
        i_xy * om[2] + dI * n[2] * nw,
    )
    iwd_a = (
        i_xy * omd[0] + dI * n[0] * nwd,
        i_xy * omd[1] + dI * n[1] * nwd,
        i_xy * omd[2] + dI * n[2] * nwd,
    )
    iw_g = _apply_inertia(c, e1, e2, n, om)
    iwd_g = _apply_inertia(c, e1, e2, n, omd)
    axisym = c[_AXISYM] != 0.0
    iw = _pick(axisym, iw_a, iw_g)
    iwd = _pick(axisym, iwd_a, iwd_g)
    wm = _add(_add(iwd, _cross(om, iw)), _cross(rc, wf))
    nm = 0.5 * (n[0] * wm[0] + n[1] * wm[1] + n[2] * wm[2])
    mu = (sc * (wm[0] - n[0] * nm), sc * (wm[1] - n[1] * nm), sc * (wm[2] - n[2] * nm))
    th = (wf[0] * (1.0 / 3.0), wf[1] * (1.0 / 3.0), wf[2] * (1.0 / 3.0))
    phx = _add((th[0], th[0], th[0]), _sub(_sm(mu[1], rhz), _sm(mu[2], rhy)))
    phy = _add((th[1], th[1], th[1]), _sub(_sm(mu[2], rhx), _sm(mu[0], rhz)))
    phz = _add((th[2], th[2], th[2]), _sub(_sm(mu[0], rhy), _sm(mu[1], rhx)))
    phi_r = _add(_mul(phx, rx), _mul(phy, ry))
    phi_v = _add(_mul(_add(_mul(phx, tx), _mul(phy, ty)), vt), _mul(phz, vz))
    m_bar = c[_MBAR]
    g_r = _t3(c, _GR)
    gk = _sub(phi_r, _sm(m_bar, _sub(g_r, sdd)))
    zeta = _solve_t(minv, gk)
    ez = _mul(E, zeta)
    fz = _mul(F, zeta)
    tp = _sub(_add(phi_v, _rb(fz)), ez)
    i_leg = c[_ILEG]
    gc, gs = _t3(c, _GC), _t3(c, _GS)
    tau = _add(tp, _add(_add(_sm(i_leg, add), _mul(gc, ca)), _mul(gs, sa)))
    fin = math.isfinite(tau[0]) & math.isfinite(tau[1]) & math.isfinite(tau[2])
    fin = fin & math.isfinite(stroke[0]) & math.isfinite(stroke[1]) & math.isfinite(stroke[2])
    ok = 1.0 if fin else 0.0
    return tau[0], tau[1], tau[2], stroke[0], stroke[1], stroke[2], ok, ratio


# ---------------------------------------------------------------- drivers

#: CaPaMan's state loop and drivers (:func:`parapath.kernels.robot_drivers`).
DRIVERS = robot_drivers("capaman", _state, 3, 3, _SIZE, inline=(_ginv, _rho_cross, _apply_inertia))


def capaman_kernel(c: GeometryConstants, m: MassConstants) -> CompiledKernel | None:
    """The compiled kernel of a CaPaMan (None without numba)."""
    return DRIVERS.kernel(pack(c, m))
