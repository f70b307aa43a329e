"""The robot-independent blocks of the fused pass, and the layout of its work block.

For each candidate and block of BL samples the one driver (:mod:`.driver`) calls
:func:`candidate_block` (the spline values from the basis), the robot's state loop, and
:func:`reduce_block` (with :func:`drive_block`: the drive model; the running energy
quadrature, peak efforts and per-constraint maxima), then :func:`finish_candidate`. Every
block works on one 1-D work block of ``ROWS * BL`` floats, row r at ``r * BL``.
:func:`sin_cos` is the call-free sine and cosine of the state functions.

The numpy kernels of the robots and :mod:`parapath.actuators` stay the reference: every
compiled output is held to them to 1e-12 relative in ``tests/test_compiled.py``.
"""

from __future__ import annotations

import math

import numpy as np

from .numba_jit import jit

__all__ = [
    "BL",
    "KEY_ROWS",
    "MAX_DRIVES",
    "REGENERATION_CODES",
    "ROWS",
    "STRIDE",
    "candidate_block",
    "drive_block",
    "finish_candidate",
    "reduce_block",
    "sin_cos",
]

#: Codes of the constrained quantities (``Constraint.key``) in the drivers' work block:
#: the state rows (q .. singularity, filled by the robot) and the motor rows (filled by
#: :func:`drive_block`).
KEY_ROWS = {
    "q": 0,
    "q_dot": 1,
    "q_ddot": 2,
    "q_dddot": 3,
    "tau": 4,
    "passive": 5,
    "singularity": 6,
    "motor_torque": 7,
    "motor_current": 8,
    "motor_speed": 9,
}
#: Rows of the robot's state in the drivers' work block (1-D, row r at r * BL: a
#: compile-time row length lets the state loops vectorise without run-time alias checks):
#: q, q_dot, q_ddot, q_dddot, tau (n each), passive (n_p), ok, singularity;
#: 5 n + n_p + 2 <= STRIDE.
STRIDE = 20
#: Drives at most (the motor rows of the work block).
MAX_DRIVES = 3
#: Rows of the work block: the state rows, then motor torque, current and speed (n each,
#: from row STRIDE, :func:`drive_block`).
ROWS = STRIDE + 3 * MAX_DRIVES
BL = 128
#: Regeneration modes inside the drivers (``parapath.actuators.Regeneration`` values).
REGENERATION_CODES = {"none": 0, "bus": 1, "full": 2}
#: Scalars at the head of the packed drive vector (:func:`pack_drive`), then the 7
#: per-joint parameters (ratio, efficiency, rotor inertia, torque constant, resistance,
#: viscous, Coulomb), n each.
_D_HEAD = 4
#: Columns of the packed integer constraint table.
_C_KEY, _C_K, _C_UPPER, _C_ABS, _C_NEEDS, _C_GRAD = range(6)

# pi / 2 in three parts (Cody-Waite): the first with 33 significant bits, so that k * part1
# is exact for |k| < 2^20; the last is pi / 2 - fl(pi / 2).
_PIO2 = math.pi / 2.0
_PIO2_1 = float(np.frombuffer((np.frombuffer(np.float64(_PIO2).tobytes(), np.uint64)
                 & np.uint64(0xFFFFFFFFFFE00000)).tobytes(), np.float64)[0])  # fmt: skip
_PIO2_2 = _PIO2 - _PIO2_1
_PIO2_3 = 6.123233995736766e-17
_TWO_OVER_PI = 2.0 / math.pi
# Taylor coefficients (-1)^k / (2k + 1)! of sin (from r^3) and (-1)^k / (2k)! of cos (from r^4).
_S3, _S5, _S7, _S9, _S11, _S13, _S15, _S17 = (
    (-1.0) ** k / math.factorial(2 * k + 1) for k in range(1, 9)
)
_C4, _C6, _C8, _C10, _C12, _C14, _C16, _C18 = (
    (-1.0) ** k / math.factorial(2 * k) for k in range(2, 10)
)


# ------------------------------------------------------------------ shared per-sample code


@jit(inline=True)
def sin_cos(x):  # pragma: no cover - compiled
    """sin and cos of one angle (rad) by Cody-Waite reduction to [-pi/4, pi/4] and Taylor
    polynomials (error below 1e-19 there): a few ulp like libm for |x| < 1e5 rad, without a
    call, so that the state loops vectorise."""
    k = math.floor(x * _TWO_OVER_PI + 0.5)
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    r2 = r * r
    sp = _S17
    sp = sp * r2 + _S15
    sp = sp * r2 + _S13
    sp = sp * r2 + _S11
    sp = sp * r2 + _S9
    sp = sp * r2 + _S7
    sp = sp * r2 + _S5
    sp = sp * r2 + _S3
    sr = r + r * r2 * sp
    cp = _C18
    cp = cp * r2 + _C16
    cp = cp * r2 + _C14
    cp = cp * r2 + _C12
    cp = cp * r2 + _C10
    cp = cp * r2 + _C8
    cp = cp * r2 + _C6
    cp = cp * r2 + _C4
    cr = 1.0 - 0.5 * r2 + r2 * r2 * cp
    quad = int(k) & 3  # x = k pi / 2 + r: swap in odd quadrants, signs by quadrant
    odd = (quad & 1) == 1
    s0 = cr if odd else sr
    c0 = sr if odd else cr
    s = -s0 if (quad & 2) == 2 else s0
    c = -c0 if ((quad + 1) & 2) == 2 else c0
    return s, c


@jit()
def candidate_block(p, w, cp, T, basis_t, n, start, nb):  # pragma: no cover - compiled
    """Rows 0 .. 4n - 1 of the block w (q, q_dot, q_ddot, q_dddot per joint; row r at
    r * BL) for samples start .. start + nb - 1 of candidate p: basis_t (4, m, L) times
    the control points cp[p] (n, m), / T^j."""
    t1 = T[p]
    t2 = t1 * t1
    t3 = t1**3.0
    m = basis_t.shape[1]
    for j in range(4):
        for k in range(n):
            o = (j * n + k) * BL
            for i in range(nb):
                w[o + i] = 0.0
            for r in range(m):
                b = cp[p, k, r]
                for i in range(nb):
                    w[o + i] += basis_t[j, r, start + i] * b
            if j > 0:
                tj = t1 if j == 1 else (t2 if j == 2 else t3)
                for i in range(nb):
                    w[o + i] = w[o + i] / tj


@jit(inline=True)
def _sign(x):  # pragma: no cover - compiled
    """np.sign of a float (NaN stays NaN), as selects."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else (0.0 if x == 0.0 else x))


@jit()
def drive_block(w, n, n_p, nb, drive):  # pragma: no cover - compiled
    """Motor torque, current and speed of the block's samples 0 .. nb - 1 into the motor
    rows (STRIDE + j, STRIDE + n + j, STRIDE + 2 n + j for joint j).

    A transcription of ``parapath.actuators.ActuatorSet._motor`` and ``motor_states`` (the
    reference), one sample at a time in the same order of operations; the effort is 0
    where the sample is unassembled (as the problem's energy; the motor torque and current
    constraints skip those samples). ``drive``: :func:`pack_drive`.
    """
    okr = (5 * n + n_p) * BL
    ws = drive[3]
    for j in range(n):
        r = drive[_D_HEAD + j]
        eta = drive[_D_HEAD + n + j]
        rotor = drive[_D_HEAD + 2 * n + j]
        kt = drive[_D_HEAD + 3 * n + j]
        viscous = drive[_D_HEAD + 5 * n + j]
        coulomb = drive[_D_HEAD + 6 * n + j]
        o_tau, o_qd, o_qdd = (4 * n + j) * BL, (n + j) * BL, (2 * n + j) * BL
        o_tm, o_i, o_w = (STRIDE + j) * BL, (STRIDE + n + j) * BL, (STRIDE + 2 * n + j) * BL
        for i in range(nb):
            tau = w[o_tau + i] if w[okr + i] != 0.0 else 0.0
            omega = r * w[o_qd + i]
            sign = omega / math.sqrt(omega * omega + ws * ws) if ws > 0.0 else _sign(omega)
            # Power flows to the load (driving: 1) or back (back-driven: 0).
            driving = 0.5 * (1.0 + _sign(tau) * sign)
            tau_g = tau / r * (eta + (1.0 / eta - eta) * driving)
            tau_m = tau_g + rotor * r * w[o_qdd + i] + viscous * omega
            tau_m = tau_m + coulomb * sign
            w[o_tm + i] = tau_m
            w[o_i + i] = tau_m / kt
            w[o_w + i] = omega


@jit()
def reduce_block(
    p, w, n, n_p, start, nb, n_all, n_quad, wq, measure, eps, drive, tables, want_g, out, g
):  # pragma: no cover - compiled
    """Running energy sums, assembled count, peak efforts and constraint maxima of
    candidate p over the block's samples start .. start + nb - 1 (of n_all).

    w rows (at r * BL): q, q_dot, q_ddot, q_dddot, tau (n each), passive (n_p), ok (1.0 /
    0.0), singularity; from row STRIDE the motor rows, filled here by :func:`drive_block`
    when the problem has a drive model (``drive[0]`` = n > 0). out = (energy, exact, peak,
    n_ok, cmax): energy, exact and n_ok hold the running sums until
    :func:`finish_candidate`; peak starts at 0 and cmax at -inf. g (P, n_g) is filled when
    want_g (1.0 where a constraint that needs the assembly is unassembled).

    One concept: the one pass over the block's samples that the fused driver makes; each
    sample's energy, peaks and constraint rows are folded in while it is in registers.
    """
    energy, exact, peak, n_ok, cmax = out
    cint, cbound, cscale, goff = tables
    okr = (5 * n + n_p) * BL
    if drive[0] > 0.0:
        drive_block(w, n, n_p, nb, drive)
    cnt = n_ok[p]
    for i in range(nb):
        cnt += w[okr + i]
    n_ok[p] = cnt
    acc = energy[p]
    accx = exact[p]
    if measure >= 5:  # electrical: ActuatorSet.electrical_power and drawn_power
        mode = int(drive[1])
        eta_r = drive[2]
        for i in range(min(nb, n_quad - start)):
            integ = 0.0
            ex = 0.0
            for j in range(n):
                tau_m = w[(STRIDE + j) * BL + i]
                cur = w[(STRIDE + n + j) * BL + i]
                omega = w[(STRIDE + 2 * n + j) * BL + i]
                resistance = drive[_D_HEAD + 4 * n + j]
                p_e = tau_m * omega + resistance * cur * cur
                x = max(p_e, 0.0)
                v = 0.5 * (p_e + math.sqrt(p_e * p_e + eps * eps) - eps) if eps > 0.0 else x
                if mode != 0:  # p^+ + eta_r p^-
                    v = v + eta_r * (p_e - v)
                    x = x + eta_r * (p_e - x)
                integ += v
                ex += x
            if mode == 1:  # a shared bus: a negative total is lost
                ex = max(ex, 0.0)
                integ = (
                    0.5 * (integ + math.sqrt(integ * integ + eps * eps) - eps)
                    if eps > 0.0
                    else max(integ, 0.0)
                )
            acc += wq[start + i] * integ
            accx += wq[start + i] * ex
    for i in range(min(nb, n_quad - start) if measure < 5 else 0):
        ok = w[okr + i] != 0.0
        integ = 0.0
        ex = 0.0
        for j in range(n):
            t = w[(4 * n + j) * BL + i] if ok else 0.0
            pw = t * w[(n + j) * BL + i]
            if measure == 3:
                v = t * t
                x = v
            elif measure == 4:
                v = pw
                x = v
            elif measure == 2:
                x = max(pw, 0.0)
                v = 0.5 * (pw + math.sqrt(pw * pw + eps * eps) - eps) if eps > 0.0 else x
            else:
                x = abs(pw)
                v = (math.sqrt(pw * pw + eps * eps) - eps) if eps > 0.0 else x
            integ += v
            ex += x
        acc += wq[start + i] * integ
        accx += wq[start + i] * ex
    energy[p] = acc
    exact[p] = accx
    for j in range(n):
        mx = peak[p, j]
        o = (4 * n + j) * BL
        for i in range(nb):
            t = abs(w[o + i]) if w[okr + i] != 0.0 else 0.0
            if t > mx:
                mx = t
        peak[p, j] = mx
    for c in range(cint.shape[0]):
        key = cint[c, 0]
        base = key * n if key <= 5 else (5 * n + n_p + 1 if key == 6 else STRIDE + (key - 7) * n)
        upper = cint[c, 2] != 0
        absolute = cint[c, 3] != 0
        needs = cint[c, 4] != 0
        grad = want_g and cint[c, 5] != 0
        mx = cmax[p, c]
        for r in range(cint[c, 1]):
            o = (base + r) * BL
            col = goff[c] + r * n_all + start
            b = cbound[c, r]
            for i in range(nb):
                if needs and w[okr + i] == 0.0:
                    if grad:
                        g[p, col + i] = 1.0
                    continue
                v = w[o + i]
                if absolute:
                    v = abs(v)
                e = v - b if upper else b - v
                if e > mx:
                    mx = e
                if grad:
                    g[p, col + i] = e / cscale[c]
        cmax[p, c] = mx


@jit()
def finish_candidate(p, T, n_quad, measure, out):  # pragma: no cover - compiled
    """Energy (smoothed and exact) of candidate p from its running sums."""
    energy, exact, _, _, _ = out
    t = T[p]
    if measure >= 5:  # TrajectoryProblem._energy: the sum times T / (N - 1)
        e = energy[p] * t / (n_quad - 1)
        x = exact[p] * t / (n_quad - 1)
    else:  # energy_from_power: the sum times dt
        dt = t / (n_quad - 1)
        e = energy[p] * dt
        x = exact[p] * dt
    if measure == 1 or measure == 6:
        e = e / t
        x = x / t
    energy[p] = e
    exact[p] = x
