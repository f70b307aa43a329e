"""Compiled (numba) evaluation of trajectory problems: the robot-independent half.

A robot with a compiled kernel (:meth:`compiled_kernel` on the robot model, optional in the
robot protocol: ``docs/kernels.md``) gives :class:`CompiledKernel`, whose drivers evaluate a
whole population in one fused pass: for each candidate and sample, the spline values from
the basis, the robot's kinematics and inverse dynamics, and the running energy quadrature,
peak efforts and per-constraint maxima, without (P, N) temporaries. This module holds what
every robot's driver shares: the jit decorator with its fallbacks, the per-sample spline,
energy and constraint bookkeeping (:func:`candidate_block`, :func:`reduce_block`, the
call-free :func:`sin_cos`), the constraint packing and the dispatch between the serial and
the parallel driver. It never imports a robot package.

The numpy kernels of the robots stay the reference: every compiled output is held to them
to 1e-12 relative in ``tests/test_compiled.py``.

Which path runs: ``PARAPATH_KERNEL=numpy`` (or ``TrajectoryProblem(kernel="numpy")``) forces
numpy; ``auto`` (the default) takes the compiled kernel when numba imports and the robot has
one. Without numba (not installed, or no wheel for the Python version) every problem runs on
numpy, with the same results.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np

_nb: Any
try:  # numba is a dependency, but a missing wheel must not break parapath
    import numba as _nb
except ImportError:  # pragma: no cover - exercised by a subprocess test
    _nb = None

__all__ = [
    "KERNEL_CHOICES",
    "PARALLEL_MIN_CANDIDATES",
    "CompiledKernel",
    "KernelChoice",
    "MeasureCode",
    "jit",
    "kernel_choice",
    "numba_available",
    "pack_constraints",
    "prange",
    "to_fixed_tuple",
]

#: ``"auto"``: compiled where available; ``"numpy"``: always the numpy reference;
#: ``"compiled"``: compiled or an error naming why not.
KernelChoice = Literal["auto", "numpy", "compiled"]
KERNEL_CHOICES: tuple[str, ...] = ("auto", "numpy", "compiled")

#: Candidates from which the parallel driver is used (below: one thread; SLSQP's
#: finite-difference stencils are about n_var + 1 = 20 candidates). Measured with
#: ``benchmarks/bench_compiled.py --threshold`` (docs/kernels.md).
PARALLEL_MIN_CANDIDATES = 48

#: Row keys of the per-sample state block ``s`` (7, kmax) the drivers fill.
KEY_ROWS = {
    "q": 0,
    "q_dot": 1,
    "q_ddot": 2,
    "q_dddot": 3,
    "tau": 4,
    "passive": 5,
    "singularity": 6,
}
#: Values per sample in the drivers' state blocks (1-D, sample-major: a compile-time stride
#: lets the state loops vectorise without run-time alias checks): q, q_dot, q_ddot, q_dddot,
#: tau (n each), passive (n_p), ok, singularity; 5 n + n_p + 2 <= STRIDE.
STRIDE = 20
BL = 128
#: Columns of the packed integer constraint table.
_C_KEY, _C_K, _C_UPPER, _C_ABS, _C_NEEDS, _C_GRAD = range(6)


class MeasureCode:
    """Integer codes of the energy measures inside the drivers (EnergyMeasure order)."""

    ABSOLUTE = 0
    MEAN_ABSOLUTE_POWER = 1
    POSITIVE = 2
    TORQUE_SQUARED = 3
    NET = 4

    BY_NAME: ClassVar[dict[str, int]] = {
        "absolute": 0,
        "mean_absolute_power": 1,
        "positive": 2,
        "torque_squared": 3,
        "net": 4,
    }


def numba_available() -> bool:
    """numba imported (the compiled path is possible)."""
    return _nb is not None


def kernel_choice(choice: str | None = None) -> KernelChoice:
    """The kernel choice: ``choice`` if given, else ``PARAPATH_KERNEL``, else ``"auto"``.

    Raises ValueError naming the allowed values (the problem turns it into an input error).
    """
    value = choice if choice is not None else os.environ.get("PARAPATH_KERNEL", "auto")
    value = str(value).strip().lower() or "auto"
    if value not in KERNEL_CHOICES:
        raise ValueError(
            f"kernel = {value!r} is not known; use one of {', '.join(KERNEL_CHOICES)} "
            "(argument kernel= or environment variable PARAPATH_KERNEL)"
        )
    return value  # type: ignore[return-value]


def jit(parallel: bool = False, inline: bool = False) -> Callable[[Callable[..., Any]], Any]:
    """``numba.njit(cache=True, fastmath=False, error_model="numpy")``, with fallbacks.

    * ``error_model="numpy"``: 1 / 0 and sqrt(-1) give inf and NaN as in the numpy kernels
      (unassembled states), never an exception;
    * no ``fastmath``: the sums keep the reference's order of operations (the 1e-12 test);
    * ``inline=True``: inlined into the callers in numba's IR (the per-state bodies);
    * when no cache location is writable (the package folder read-only and
      ``NUMBA_CACHE_DIR`` unusable), numba refuses ``cache=True``: the function is then
      compiled in every process (a few seconds) instead of loaded;
    * without numba the plain Python function is returned (never called on a hot path:
      :meth:`compiled_kernel` of the robots returns None then).
    """

    def deco(fn: Callable[..., Any]) -> Any:
        if _nb is None:
            return fn
        opts: dict[str, Any] = {"fastmath": False, "error_model": "numpy", "parallel": parallel}
        if inline:  # inlined in numba's IR: the state loops see one body, and vectorise
            opts["inline"] = "always"
        try:
            return _nb.njit(cache=True, **opts)(fn)
        except RuntimeError as exc:  # "cannot cache function ...: no locator available"
            warnings.warn(
                f"numba cannot cache {fn.__qualname__} ({exc}); compiling it in every process "
                "(set NUMBA_CACHE_DIR to a writable folder to keep the compiled code)",
                stacklevel=2,
            )
            return _nb.njit(cache=False, **opts)(fn)

    return deco


prange: Any = _nb.prange if _nb is not None else range
to_fixed_tuple: Any = None  # an array's first entries as a tuple (constants into registers)
if _nb is not None:
    from numba.np.unsafe.ndarray import to_fixed_tuple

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


@jit()
def reduce_block(
    p, w, n, n_p, start, nb, n_all, n_quad, wq, measure, eps, tables, want_g, out, g
):  # pragma: no cover - compiled
    """Running energy sums, assembled count, peak efforts and constraint maxima of
    candidate p over the block's samples start .. start + nb - 1 (of n_all).

    w rows (at r * BL): q, q_dot, q_ddot, q_dddot, tau (n each), passive (n_p), ok (1.0 /
    0.0), singularity. out = (energy, exact, peak, n_ok, cmax): energy, exact and n_ok hold
    the running sums until :func:`finish_candidate`; peak starts at 0 and cmax at -inf. g
    (P, n_g) is filled when want_g (1.0 where a constraint that needs the assembly is
    unassembled).
    """
    energy, exact, peak, n_ok, cmax = out
    cint, cbound, cscale, goff = tables
    okr = (5 * n + n_p) * BL
    cnt = n_ok[p]
    for i in range(nb):
        cnt += w[okr + i]
    n_ok[p] = cnt
    acc = energy[p]
    accx = exact[p]
    for i in range(min(nb, n_quad - start)):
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
        base = key * n if key <= 5 else 5 * n + n_p + 1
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
    dt = t / (n_quad - 1)
    e = energy[p] * dt
    x = exact[p] * dt
    if measure == 1:
        e = e / t
        x = x / t
    energy[p] = e
    exact[p] = x


# ------------------------------------------------------------------ Python side


def pack_constraints(
    constraints: Sequence[Any], n_samples: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """The problem's constraint objects as the drivers' tables.

    Returns ``(cint (C, 6) int64, cbound (C, kmax), cscale (C,), goff (C,) int64, n_g)``:
    key row, components, upper, absolute, needs_assembly, in g; the bounds; the scales; the
    column of each constraint's first g entry (blocks of k * n_samples, in order) and the
    number of g columns.
    """
    kmax = max([1, *(c.bound.size for c in constraints)])
    cint = np.zeros((len(constraints), 6), dtype=np.int64)
    cbound = np.zeros((len(constraints), kmax))
    cscale = np.ones(len(constraints))
    goff = np.zeros(len(constraints), dtype=np.int64)
    col = 0
    for i, c in enumerate(constraints):
        if c.over != "every":
            raise ValueError(f"constraint {c.name} (over = {c.over!r}) has no compiled form")
        k = c.bound.size
        cint[i] = (KEY_ROWS[c.key], k, c.upper, c.absolute, c.needs_assembly, c.gradient)
        cbound[i, :k] = c.bound
        cscale[i] = c.scale
        goff[i] = col
        if c.gradient:
            col += k * n_samples
    return cint, cbound, cscale, goff, col


@dataclass(frozen=True, eq=False)
class CompiledKernel:
    """A robot's compiled drivers and constants (what ``robot.compiled_kernel()`` returns).

    Attributes
    ----------
    name : str
        E.g. ``"capaman"``.
    consts : ndarray (K,)
        The robot's packed constants (the robot's kernel module defines the layout).
    serial, parallel : callable
        ``driver(consts, cp, T, basis_t, n_quad, wq, measure, eps, (cint, cbound, cscale,
        goff), want_g, (energy, exact, peak, n_ok, cmax), g)``: one population,
        single-threaded or with ``prange`` over candidates (outputs filled in place), by
        :func:`candidate_block`, the robot's state loop and :func:`reduce_block`.
    motion : callable
        ``motion(consts, q, qd, qdd, tau, passive, ok, singularity)``: batched inverse
        dynamics of joint-first (n, M) states into the given outputs (benchmarks, tests).
    n_joints, n_passive : int
    """

    name: str
    consts: np.ndarray
    serial: Callable[..., None]
    parallel: Callable[..., None]
    motion: Callable[..., None]
    n_joints: int
    n_passive: int

    def inverse_dynamics(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
    ) -> dict[str, np.ndarray]:
        """Joint-first (n, M) states -> ``tau`` (n, M), ``passive`` (n_p, M), ``ok`` (M,),
        ``singularity`` (M,), by the compiled kernel (NaN where unassembled)."""
        q, qd, qdd = (np.ascontiguousarray(a, dtype=float) for a in (q, qd, qdd))
        m = q.shape[-1]
        tau = np.empty((self.n_joints, m))
        passive = np.empty((self.n_passive, m))
        ok = np.empty(m, dtype=np.bool_)
        sing = np.empty(m)
        self.motion(self.consts, q, qd, qdd, tau, passive, ok, sing)
        return {"tau": tau, "passive": passive, "ok": ok, "singularity": sing}

    def evaluate(
        self,
        cp: np.ndarray,
        T: np.ndarray,
        basis: np.ndarray,
        n_quad: int,
        weights: np.ndarray,
        measure: str,
        eps: float,
        tables: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int],
        want_g: bool,
    ) -> dict[str, Any]:
        """One fused pass over a population.

        Parameters
        ----------
        cp : ndarray (P, n, m)
            Control points (SI).
        T : ndarray (P,), s
        basis : ndarray (4, L, m)
            Spline basis and its first three derivatives at L normalised times (the first
            ``n_quad`` are the uniform quadrature grid).
        weights : ndarray (n_quad,)
            Simpson weights of unit spacing.
        measure : str
            An ``EnergyMeasure`` value.
        eps : float, W
            Smoothing of |p| (0: exact).
        tables : the result of :func:`pack_constraints` for L samples.
        want_g : bool
            Also fill the per-sample constraints g (P, n_g).

        Returns
        -------
        dict with ``energy``, ``exact`` (P,), ``peak`` (P, n), ``n_ok`` (P,), ``cmax``
        (P, C) (largest excess of each constraint, -inf if none counted) and ``g``.
        """
        cint, cbound, cscale, goff, n_g = tables
        n_pop = cp.shape[0]
        energy = np.zeros(n_pop)
        exact = np.zeros(n_pop)
        peak = np.zeros((n_pop, cp.shape[1]))
        n_ok = np.zeros(n_pop)
        cmax = np.full((n_pop, cint.shape[0]), -np.inf)
        g = np.empty((n_pop, n_g)) if want_g else np.empty((1, 1))
        threads = _nb.get_num_threads() if _nb is not None else 1
        parallel = n_pop >= PARALLEL_MIN_CANDIDATES and threads > 1
        driver = self.parallel if parallel else self.serial
        driver(
            self.consts,
            np.ascontiguousarray(cp, dtype=float),
            np.ascontiguousarray(T, dtype=float),
            np.ascontiguousarray(np.swapaxes(basis, 1, 2), dtype=float),
            int(n_quad),
            np.ascontiguousarray(weights, dtype=float),
            int(MeasureCode.BY_NAME[str(measure)]),
            float(eps),
            (cint, cbound, cscale, goff),
            bool(want_g),
            (energy, exact, peak, n_ok, cmax),
            g,
        )
        return {
            "energy": energy,
            "exact": exact,
            "peak": peak,
            "n_ok": n_ok,
            "cmax": cmax,
            "g": g if want_g else None,
        }
