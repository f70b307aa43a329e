"""Compiled (numba) evaluation of trajectory problems: the robot-independent half.

A robot with a compiled kernel (:meth:`compiled_kernel` on the robot model, optional in the
robot protocol: ``docs/kernels.md``) gives :class:`CompiledKernel`, whose drivers evaluate a
whole population in one fused pass: for each candidate and sample, the spline values from
the basis, the robot's kinematics and inverse dynamics, and the running energy quadrature,
peak efforts and per-constraint maxima, without (P, N) temporaries. This module holds what
every robot's driver shares: the jit decorator with its fallbacks, the per-sample spline,
energy and constraint bookkeeping (:func:`spline_state`, :func:`record_sample`,
:func:`finish_candidate`), the constraint packing and the dispatch between the serial and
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
from typing import Any, Literal

import numpy as np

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
#: Columns of the packed integer constraint table.
_C_KEY, _C_K, _C_UPPER, _C_ABS, _C_NEEDS, _C_GRAD = range(6)


class MeasureCode:
    """Integer codes of the energy measures inside the drivers (EnergyMeasure order)."""

    ABSOLUTE = 0
    MEAN_ABSOLUTE_POWER = 1
    POSITIVE = 2
    TORQUE_SQUARED = 3
    NET = 4

    BY_NAME = {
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


def jit(parallel: bool = False) -> Callable[[Callable[..., Any]], Any]:
    """``numba.njit(cache=True, fastmath=False, error_model="numpy")``, with fallbacks.

    * ``error_model="numpy"``: 1 / 0 and sqrt(-1) give inf and NaN as in the numpy kernels
      (unassembled states), never an exception;
    * no ``fastmath``: the sums keep the reference's order of operations (the 1e-12 test);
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


prange = _nb.prange if _nb is not None else range


# ------------------------------------------------------------------ shared per-sample code


@jit()
def spline_state(basis, cp, p, i, t1, t2, t3, s):  # pragma: no cover - compiled
    """Rows 0..3 of s: q, q_dot, q_ddot, q_dddot of candidate p at sample i.

    basis (4, L, m), cp (P, n, m); t1, t2, t3 = T, T^2, T^3 (s).
    """
    n = cp.shape[1]
    m = cp.shape[2]
    for j in range(4):
        for k in range(n):
            v = 0.0
            for r in range(m):
                v += basis[j, i, r] * cp[p, k, r]
            if j == 1:
                v = v / t1
            elif j == 2:
                v = v / t2
            elif j == 3:
                v = v / t3
            s[j, k] = v


@jit()
def record_sample(
    p, i, ok, s, n, n_quad, wq, measure, eps, acc, cint, cbound, cscale, goff, want_g, peak, cmax, g, n_all
):  # pragma: no cover - compiled
    """Energy integrand, peak efforts and constraint excesses of one sample.

    acc (3,): smoothed energy sum, exact energy sum, assembled samples; peak (P, n);
    cmax (P, C) (running maxima of the excess where it counts); g (P, n_g) when want_g.
    """
    if ok:
        acc[2] += 1.0
    if i < n_quad:
        integ = 0.0
        exact = 0.0
        for j in range(n):
            t = s[4, j] if ok else 0.0
            pw = t * s[1, j]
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
            exact += x
        acc[0] += wq[i] * integ
        acc[1] += wq[i] * exact
    for j in range(n):
        t = abs(s[4, j]) if ok else 0.0
        if t > peak[p, j]:
            peak[p, j] = t
    for c in range(cint.shape[0]):
        key = cint[c, 0]
        k = cint[c, 1]
        upper = cint[c, 2] != 0
        absolute = cint[c, 3] != 0
        masked = cint[c, 4] != 0 and not ok
        for r in range(k):
            if masked:
                if want_g and cint[c, 5] != 0:
                    g[p, goff[c] + r * n_all + i] = 1.0
                continue
            v = s[key, r]
            if absolute:
                v = abs(v)
            ex = v - cbound[c, r] if upper else cbound[c, r] - v
            if ex > cmax[p, c]:
                cmax[p, c] = ex
            if want_g and cint[c, 5] != 0:
                g[p, goff[c] + r * n_all + i] = ex / cscale[c]


@jit()
def finish_candidate(p, T, n_quad, measure, acc, energy, exact, n_ok):  # pragma: no cover
    """Energy (smoothed and exact) of candidate p from the running sums."""
    dt = T / (n_quad - 1)
    e = acc[0] * dt
    x = acc[1] * dt
    if measure == 1:
        e = e / T
        x = x / T
    energy[p] = e
    exact[p] = x
    n_ok[p] = acc[2]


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
        ``driver(consts, cp, T, basis, n_quad, wq, measure, eps, cint, cbound, cscale, goff,
        want_g, energy, exact, peak, n_ok, cmax, g)``: one population, single-threaded or
        with ``prange`` over candidates (outputs filled in place).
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
    ) -> dict[str, np.ndarray]:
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
        energy = np.empty(n_pop)
        exact = np.empty(n_pop)
        peak = np.zeros((n_pop, cp.shape[1]))
        n_ok = np.empty(n_pop)
        cmax = np.full((n_pop, cint.shape[0]), -np.inf)
        g = np.empty((n_pop, n_g)) if want_g else np.empty((1, 1))
        threads = _nb.get_num_threads() if _nb is not None else 1
        driver = self.parallel if (n_pop >= PARALLEL_MIN_CANDIDATES and threads > 1) else self.serial
        driver(
            self.consts,
            np.ascontiguousarray(cp, dtype=float),
            np.ascontiguousarray(T, dtype=float),
            np.ascontiguousarray(basis, dtype=float),
            int(n_quad),
            np.ascontiguousarray(weights, dtype=float),
            int(MeasureCode.BY_NAME[str(measure)]),
            float(eps),
            cint,
            cbound,
            cscale,
            goff,
            bool(want_g),
            energy,
            exact,
            peak,
            n_ok,
            cmax,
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
