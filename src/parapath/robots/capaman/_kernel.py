"""The closed-chain evaluation kernel: kinematics and inverse dynamics on the hot path.

Internal. The public, documented entry points are :mod:`parapath.robots.capaman.kinematics` and
:mod:`parapath.robots.capaman.dynamics`; the equations are in ``docs/kinematics.md`` and
``docs/dynamics.md``. This module evaluates them for M states at once in a leg-first
layout (arrays of shape (3, M) for per-leg quantities, (M,) for platform quantities),
in cache-sized chunks spread over a small thread pool (numpy releases the GIL inside its
loops). The results do not depend on the chunking: every operation is element-wise in M.

Two choices keep it fast:

* the closure system's 3x3 matrix has a cyclic sparsity pattern, so its inverse is written
  out (adjugate) once and reused for the stroke rates, accelerations and the transposed
  solve;
* the platform's share of the torques is obtained by virtual power without forming the
  Jacobians: tau_p = J_s^T (Phi . r - f_r) + Phi_j . v_j with per-leg effective forces
  Phi_k = W_f / 3 + (I_g^-1 W_m) x rho_k.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .model import Geometry, Robot

# Pair p couples legs (p, p + 1 mod 3); _J rolls a (3, M) array to the second leg of each
# pair, _JB rolls it back (row j takes row j - 1).
_J = [1, 2, 0]
_JB = [2, 0, 1]
_CANON_ANGLE = 5.0 * np.pi / 6.0


@dataclass(frozen=True)
class GeometryConstants:
    """Per-geometry constants in the kernel's (3, 1) column layout."""

    b: float
    h: float
    rp: float
    rf: float
    rx: np.ndarray
    ry: np.ndarray
    tx: np.ndarray
    ty: np.ndarray
    rxj: np.ndarray
    ryj: np.ndarray
    txj: np.ndarray
    tyj: np.ndarray
    c0: float
    s0: float
    scale: float  # 2 / (3 r_p^2): I_g^-1 = scale (I - n n^T / 2)


@lru_cache(maxsize=64)
def geometry_constants(geometry: Geometry) -> GeometryConstants:
    """Kernel constants of a geometry (cached; Geometry is frozen and hashable)."""
    rad, tan = geometry.radial, geometry.tangential
    col = lambda v: np.ascontiguousarray(v.reshape(3, 1))  # noqa: E731
    ang = _CANON_ANGLE + geometry.azimuth_offset
    return GeometryConstants(
        b=geometry.crank,
        h=geometry.bar,
        rp=geometry.platform_radius,
        rf=geometry.base_radius,
        rx=col(rad[:, 0]),
        ry=col(rad[:, 1]),
        tx=col(tan[:, 0]),
        ty=col(tan[:, 1]),
        rxj=col(rad[_J, 0]),
        ryj=col(rad[_J, 1]),
        txj=col(tan[_J, 0]),
        tyj=col(tan[_J, 1]),
        c0=float(np.cos(ang)),
        s0=float(np.sin(ang)),
        scale=2.0 / (3.0 * geometry.platform_radius**2),
    )


@dataclass(frozen=True)
class MassConstants:
    """Per-robot mass constants of the kernel."""

    m_p: float
    com: np.ndarray  # (3,) platform-frame COM of platform + payload
    has_com: bool
    inertia: np.ndarray  # (3, 3) about the COM, platform frame
    axisym: bool  # inertia = diag(i_xy, i_xy, i_z)
    i_xy: float
    i_z: float
    m_bar: float
    g: np.ndarray  # (3,)
    g_r: np.ndarray  # (3, 1) radial component of g per leg
    i_leg: float  # I_b,pivot + I_d,pivot + (m_c + m_bar) b^2
    grav_c: np.ndarray  # (3, 1): tau_M gravity = grav_c cos(a) + grav_s sin(a)
    grav_s: np.ndarray


def mass_constants(robot: Robot) -> MassConstants:
    """Kernel constants of a robot's mass model and gravity."""
    geo, ms, g = robot.geometry, robot.masses, robot.gravity
    mp = ms.moving_platform
    inertia = np.array(mp.inertia)
    axisym = bool(np.all(inertia == np.diag(np.diag(inertia))) and inertia[0, 0] == inertia[1, 1])
    g_t = geo.tangential @ g
    g_z = float(g[2])
    b = geo.crank
    i_leg = 0.0
    grav_c = np.zeros(3)
    grav_s = np.zeros(3)
    for link in (ms.crank, ms.follower):
        lu, lw = float(link.com[0]), float(link.com[1])
        i_leg += float(link.inertia[2, 2]) + link.mass * (lu * lu + lw * lw)
        # -m g . (lu w - lw u), u = cos t + sin z, w = -sin t + cos z
        grav_c += -link.mass * lu * g_z + link.mass * lw * g_t
        grav_s += link.mass * lu * g_t + link.mass * lw * g_z
    m_tr = ms.coupler.mass + ms.bar.mass
    i_leg += m_tr * b * b
    grav_c += -m_tr * b * g_z
    grav_s += m_tr * b * g_t
    return MassConstants(
        m_p=mp.mass,
        com=np.array(mp.com),
        has_com=bool(np.any(mp.com != 0.0)),
        inertia=inertia,
        axisym=axisym,
        i_xy=float(inertia[0, 0]),
        i_z=float(inertia[2, 2]),
        m_bar=ms.bar.mass,
        g=np.array(g),
        g_r=(geo.radial @ g).reshape(3, 1),
        i_leg=i_leg,
        grav_c=grav_c.reshape(3, 1),
        grav_s=grav_s.reshape(3, 1),
    )


# ------------------------------------------------------------------------------ kernel


def _rows(*rows: np.ndarray) -> np.ndarray:
    out = np.empty((len(rows), rows[0].shape[-1]))
    for i, r in enumerate(rows):
        out[i] = r
    return out


def sin_cos(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """sin and cos by the half-angle tangent (about 4x faster than np.sin + np.cos here).

    Accurate to a few ulp for |a| < 3 rad; angles closer to +-pi fall back to np.sin/np.cos.
    """
    t = np.tan(0.5 * a)
    tt = t * t
    d = 1.0 / (1.0 + tt)
    sa = 2.0 * t * d
    ca = (1.0 - tt) * d
    far = np.abs(a) > 3.0
    if far.any():
        sa = np.where(far, np.sin(a), sa)
        ca = np.where(far, np.cos(a), ca)
    return sa, ca


def position_chunk(c: GeometryConstants, a: np.ndarray) -> dict[str, np.ndarray]:
    """Forward kinematics of a (3, M) chunk of crank angles."""
    sa, ca = sin_cos(a)
    ct = c.b * ca
    z = c.b * sa + c.h
    dz = z - z[_J]
    d2 = 3.0 * c.rp * c.rp - dz * dz
    d12 = np.sqrt(d2[0])
    x3 = (d2[0] + d2[2] - d2[1]) / (2.0 * d12)
    y3 = np.sqrt(d2[2] - x3 * x3)
    gx = (d12 + x3) * (1.0 / 3.0)
    gy = y3 * (1.0 / 3.0)
    qx0 = _rows(-gx, d12 - gx, x3 - gx)
    qy0 = _rows(-gy, -gy, y3 - gy)
    qx = c.c0 * qx0 - c.s0 * qy0
    qy = c.s0 * qx0 + c.c0 * qy0
    tq = c.tx * qx + c.ty * qy
    rq = c.rx * qx + c.ry * qy
    a_sum = tq.sum(axis=0)
    beta = rq.sum(axis=0)
    gamma = ct.sum(axis=0)
    inv_rho = 1.0 / np.sqrt(a_sum * a_sum + beta * beta)
    ah = a_sum * inv_rho
    bh = beta * inv_rho
    kappa = gamma * inv_rho
    sigma = np.sqrt(1.0 - kappa * kappa)
    cphi = ah * kappa + bh * sigma
    sphi = bh * kappa - ah * sigma
    e = ct - (cphi * tq + sphi * rq)
    px = (2.0 / 3.0) * (e * c.tx).sum(axis=0)
    py = (2.0 / 3.0) * (e * c.ty).sum(axis=0)
    hx = px + cphi * qx - sphi * qy
    hy = py + sphi * qx + cphi * qy
    stroke = hx * c.rx + hy * c.ry - c.rf
    return {"ca": ca, "sa": sa, "ct": ct, "hx": hx, "hy": hy, "hz": z, "dz": dz, "stroke": stroke}


def _inverse_entries(A: np.ndarray, B: np.ndarray) -> list[list[np.ndarray]]:
    """Entries m[i][p] of the inverse of [[A0,-B0,0],[0,A1,-B1],[-B2,0,A2]]."""
    A0, A1, A2 = A
    B0, B1, B2 = B
    idet = 1.0 / (A0 * A1 * A2 - B0 * B1 * B2)
    return [
        [A1 * A2 * idet, A2 * B0 * idet, B0 * B1 * idet],
        [B1 * B2 * idet, A0 * A2 * idet, A0 * B1 * idet],
        [A1 * B2 * idet, B0 * B2 * idet, A0 * A1 * idet],
    ]


def hadamard_ratio(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """|det M| / prod of M's row norms, in [0, 1]; 0 at a forward (type II) singularity.

    M = [[A0,-B0,0],[0,A1,-B1],[-B2,0,A2]] is the closure-constraint Jacobian with respect
    to the strokes (rows: the three rigid-triangle conditions).
    """
    det = A[0] * A[1] * A[2] - B[0] * B[1] * B[2]
    norms = np.sqrt((A * A + B * B).prod(axis=0))
    return np.abs(det) / norms


def _solve(m: list[list[np.ndarray]], y: np.ndarray) -> np.ndarray:
    return _rows(*(m[i][0] * y[0] + m[i][1] * y[1] + m[i][2] * y[2] for i in range(3)))


def _solve_t(m: list[list[np.ndarray]], y: np.ndarray) -> np.ndarray:
    return _rows(*(m[0][p] * y[0] + m[1][p] * y[1] + m[2][p] * y[2] for p in range(3)))


def motion_chunk(
    c: GeometryConstants,
    a: np.ndarray,
    ad: np.ndarray,
    add: np.ndarray,
    *,
    mass: MassConstants | None = None,
    jacobians: bool = False,
    full: bool = False,
    singularity: bool = False,
) -> dict[str, np.ndarray]:
    """Kinematics (and, given ``mass``, torques) of a (3, M) chunk.

    Always returns ``stroke``; with ``mass`` also ``tau``, ``tau_p``, ``tau_m``; with
    ``full`` every kinematic quantity; with ``jacobians`` the stroke Jacobian ``js``;
    with ``singularity`` the Hadamard ratio ``det_ratio`` of the closure matrix.

    One concept: the closed-form chain position -> rates -> torques of ``docs/dynamics.md``
    written component-wise on (3, M) arrays; the intermediate quantities of each step feed
    the next, so split functions would pass a dozen arrays back and forth.
    """
    p = position_chunk(c, a)
    ca, sa, ct = p["ca"], p["sa"], p["ct"]
    hx, hy, hz = p["hx"], p["hy"], p["hz"]
    dx = hx - hx[_J]
    dy = hy - hy[_J]
    dz = p["dz"]
    A = dx * c.rx + dy * c.ry
    B = dx * c.rxj + dy * c.ryj
    dti = dx * c.tx + dy * c.ty
    dtj = dx * c.txj + dy * c.tyj
    vt = -c.b * sa
    vz = ct
    E = dti * vt + dz * vz
    F = dtj * vt[_J] + dz * vz[_J]
    minv = _inverse_entries(A, B)

    sd = _solve(minv, F * ad[_J] - E * ad)
    adt = ad * vt
    vx = sd * c.rx + adt * c.tx
    vy = sd * c.ry + adt * c.ty
    vzk = ad * vz

    ad2 = ad * ad
    acc_t = -ad2 * ct
    acc_z = -ad2 * (hz - c.h)
    dvx = vx - vx[_J]
    dvy = vy - vy[_J]
    dvz = vzk - vzk[_J]
    y = F * add[_J] - E * add
    y -= dti * acc_t + dz * acc_z - (dtj * acc_t[_J] + dz * acc_z[_J])
    y -= dvx * dvx + dvy * dvy + dvz * dvz
    sdd = _solve(minv, y)
    tang = add * vt + acc_t
    ax = sdd * c.rx + tang * c.tx
    ay = sdd * c.ry + tang * c.ty
    azk = add * vz + acc_z

    # Platform: centre, relative joint positions, frame, angular velocity/acceleration.
    third = 1.0 / 3.0
    cx, cy, cz = hx.sum(axis=0) * third, hy.sum(axis=0) * third, hz.sum(axis=0) * third
    rhx, rhy, rhz = hx - cx, hy - cy, hz - cz
    k1 = 2.0 / (3.0 * c.rp)
    e1 = [k1 * (rhx * c.rx).sum(0), k1 * (rhy * c.rx).sum(0), k1 * (rhz * c.rx).sum(0)]
    e2 = [k1 * (rhx * c.ry).sum(0), k1 * (rhy * c.ry).sum(0), k1 * (rhz * c.ry).sum(0)]
    n = [
        e1[1] * e2[2] - e1[2] * e2[1],
        e1[2] * e2[0] - e1[0] * e2[2],
        e1[0] * e2[1] - e1[1] * e2[0],
    ]
    sc = c.scale

    def ginv(v: list[np.ndarray]) -> list[np.ndarray]:
        nv = 0.5 * (n[0] * v[0] + n[1] * v[1] + n[2] * v[2])
        return [sc * (v[i] - n[i] * nv) for i in range(3)]

    def rho_cross(wx, wy, wz) -> list[np.ndarray]:
        return [
            (rhy * wz - rhz * wy).sum(0),
            (rhz * wx - rhx * wz).sum(0),
            (rhx * wy - rhy * wx).sum(0),
        ]

    om = ginv(rho_cross(vx, vy, vzk))
    nom = n[0] * om[0] + n[1] * om[1] + n[2] * om[2]
    igw = [(om[i] + n[i] * nom) / sc for i in range(3)]
    tq = rho_cross(ax, ay, azk)
    tq = [
        tq[0] - (om[1] * igw[2] - om[2] * igw[1]),
        tq[1] - (om[2] * igw[0] - om[0] * igw[2]),
        tq[2] - (om[0] * igw[1] - om[1] * igw[0]),
    ]
    omd = ginv(tq)
    acc = [ax.sum(axis=0) * third, ay.sum(axis=0) * third, azk.sum(axis=0) * third]
    out: dict[str, np.ndarray] = {"stroke": p["stroke"], "sdd": sdd}
    if singularity:
        out["det_ratio"] = hadamard_ratio(A, B)

    if mass is not None:
        tau_p = _platform_share(c, mass, rhx, rhy, rhz, e1, e2, n, om, omd, acc, vt, vz)
        gk = tau_p.pop("phi_r") - mass.m_bar * (mass.g_r - sdd)
        zeta = _solve_t(minv, gk)
        ez = E * zeta
        fz = F * zeta
        tp = tau_p.pop("phi_v") + fz[_JB] - ez
        tm = mass.i_leg * add + mass.grav_c * ca + mass.grav_s * sa
        out.update(tau=tp + tm, tau_p=tp, tau_m=tm)
    if full:
        out.update(
            ca=ca,
            sa=sa,
            hx=hx,
            hy=hy,
            hz=hz,
            sd=sd,
            vx=vx,
            vy=vy,
            vz=vzk,
            ax=ax,
            ay=ay,
            az=azk,
            centre=_rows(cx, cy, cz),
            e1=_rows(*e1),
            e2=_rows(*e2),
            n=_rows(*n),
            omega=_rows(*om),
            omega_dot=_rows(*omd),
            acc=_rows(*acc),
            vel=_rows(vx.sum(0) * third, vy.sum(0) * third, vzk.sum(0) * third),
        )
    if jacobians:
        # J_s = -Minv G_alpha, G_alpha[p, p] = E_p, G_alpha[p, p+1] = -F_p.
        js = np.empty((3, 3, a.shape[-1]))
        for k in range(3):
            for j in range(3):
                pj = (j - 1) % 3  # the pair whose second leg is j
                js[k, j] = -(minv[k][j] * E[j] - minv[k][pj] * F[pj])
        out["js"] = js
    return out


def _platform_share(c, mass, rhx, rhy, rhz, e1, e2, n, om, omd, acc, vt, vz):
    """Per-leg effective forces Phi_k: returns Phi . r_k and Phi_k . v_k (3, M) each."""
    g = mass.g
    if mass.has_com:
        rc = [mass.com[0] * e1[i] + mass.com[1] * e2[i] + mass.com[2] * n[i] for i in range(3)]
        w_x_rc = _cross3(om, rc)
        acc_g = [acc[i] + _cross3(omd, rc)[i] + _cross3(om, w_x_rc)[i] for i in range(3)]
    else:
        rc = None
        acc_g = acc
    wf = [mass.m_p * (acc_g[i] - g[i]) for i in range(3)]
    if mass.axisym:
        dI = mass.i_z - mass.i_xy
        nw = n[0] * om[0] + n[1] * om[1] + n[2] * om[2]
        nwd = n[0] * omd[0] + n[1] * omd[1] + n[2] * omd[2]
        iw = [mass.i_xy * om[i] + dI * n[i] * nw for i in range(3)]
        iwd = [mass.i_xy * omd[i] + dI * n[i] * nwd for i in range(3)]
    else:
        iw = _apply_inertia(mass.inertia, e1, e2, n, om)
        iwd = _apply_inertia(mass.inertia, e1, e2, n, omd)
    wxiw = _cross3(om, iw)
    wm = [iwd[i] + wxiw[i] for i in range(3)]
    if rc is not None:
        rcxf = _cross3(rc, wf)
        wm = [wm[i] + rcxf[i] for i in range(3)]
    sc = c.scale
    nm = 0.5 * (n[0] * wm[0] + n[1] * wm[1] + n[2] * wm[2])
    mu = [sc * (wm[i] - n[i] * nm) for i in range(3)]
    third = [wf[i] * (1.0 / 3.0) for i in range(3)]
    phx = third[0] + (mu[1] * rhz - mu[2] * rhy)
    phy = third[1] + (mu[2] * rhx - mu[0] * rhz)
    phz = third[2] + (mu[0] * rhy - mu[1] * rhx)
    phi_r = phx * c.rx + phy * c.ry
    phi_v = (phx * c.tx + phy * c.ty) * vt + phz * vz
    return {"phi_r": phi_r, "phi_v": phi_v}


def _cross3(a: list[np.ndarray], b: list[np.ndarray]) -> list[np.ndarray]:
    return [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]


def _apply_inertia(inertia, e1, e2, n, v):
    """R I R^T v with R = [e1 e2 n] given by components."""
    cols = (e1, e2, n)
    body = [cols[j][0] * v[0] + cols[j][1] * v[1] + cols[j][2] * v[2] for j in range(3)]
    ib = [sum(inertia[i, j] * body[j] for j in range(3)) for i in range(3)]
    return [e1[i] * ib[0] + e2[i] * ib[1] + n[i] * ib[2] for i in range(3)]
