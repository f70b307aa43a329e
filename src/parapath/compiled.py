"""Compiled (numba) evaluation of trajectory problems: the robot-independent half.

A robot with a compiled kernel (:meth:`compiled_kernel` on the robot model, optional in the
robot protocol: ``docs/kernels.md``) gives :class:`CompiledKernel`, whose drivers evaluate a
whole population in one fused pass: for each candidate and sample, the spline values from
the basis, the robot's kinematics and inverse dynamics, and the running energy quadrature,
peak efforts and per-constraint maxima, without (P, N) temporaries. This module holds what
every robot's driver shares: the jit decorator with its fallbacks, the per-sample spline,
drive model, energy and constraint bookkeeping (:func:`candidate_block`,
:func:`drive_block`, :func:`reduce_block`, the call-free :func:`sin_cos`), the constraint
and drive packing and the dispatch between the serial and the parallel driver. It never
imports a robot package.

The numpy kernels of the robots and :mod:`parapath.actuators` stay the reference: every
compiled output is held to them to 1e-12 relative in ``tests/test_compiled.py``.

Which path runs: ``PARAPATH_KERNEL=numpy`` (or ``TrajectoryProblem(kernel="numpy")``) forces
numpy; ``auto`` (the default) takes the compiled kernel when numba imports and the robot has
one. Without numba (not installed, or no wheel for the Python version) every problem runs on
numpy, with the same results.
"""

from __future__ import annotations

import ast
import hashlib
import inspect
import math
import os
import tempfile
import textwrap
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np

_nb: Any
try:  # numba is a dependency, but a missing wheel must not break parapath
    import numba as _nb
except ImportError:  # pragma: no cover - exercised by a subprocess test
    _nb = None

#: The files whose jitted functions make up the kernels (this one and the robots' drivers).
KERNEL_SOURCES: tuple[Path, ...] = (
    Path(__file__).resolve(),
    *sorted(Path(__file__).resolve().parent.glob("robots/*/_compiled.py")),
)


def kernel_cache_dir() -> Path | None:
    """The numba cache folder of this version of the kernels, or None (numba's own).

    numba checks a cached function against the modification stamp of its own file only,
    but the robots' drivers compile this module's blocks into their own cache entries: an
    edit of this file alone would leave them loading the old machine code. So, unless the
    user sets ``NUMBA_CACHE_DIR``, the cache lives in a folder named by a hash of every
    kernel source, ``$XDG_CACHE_HOME/parapath/numba-<hash>`` (default ``~/.cache``): a
    changed source gets a fresh folder. None when that folder cannot be written (numba then
    uses ``__pycache__`` beside the sources, or compiles in every process).
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    digest = hashlib.sha256()
    for path in KERNEL_SOURCES:
        digest.update(path.read_bytes())
    root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    folder = root / "parapath" / f"numba-{digest.hexdigest()[:16]}"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return None
    return folder


if _nb is not None:
    _cache = kernel_cache_dir()
    if _cache is not None:  # read by numba when a function is decorated (cache=True)
        _nb.config.CACHE_DIR = str(_cache)

__all__ = [
    "KERNEL_CHOICES",
    "KERNEL_SOURCES",
    "PARALLEL_MIN_CANDIDATES",
    "CompiledKernel",
    "KernelChoice",
    "MeasureCode",
    "expand_tuple_ops",
    "jit",
    "kernel_cache_dir",
    "kernel_choice",
    "numba_available",
    "pack_constraints",
    "pack_drive",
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


class MeasureCode:
    """Integer codes of the energy measures inside the drivers (EnergyMeasure order)."""

    ABSOLUTE = 0
    MEAN_ABSOLUTE_POWER = 1
    POSITIVE = 2
    TORQUE_SQUARED = 3
    NET = 4
    ELECTRICAL = 5
    MEAN_ELECTRICAL_POWER = 6

    BY_NAME: ClassVar[dict[str, int]] = {
        "absolute": 0,
        "mean_absolute_power": 1,
        "positive": 2,
        "torque_squared": 3,
        "net": 4,
        "electrical": 5,
        "mean_electrical_power": 6,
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


# ------------------------------------------------------------------ 3-tuple arithmetic


def _elem(node: ast.expr, k: int) -> ast.expr:
    """Entry k of a 3-tuple expression, expanding the tuple helpers (TUPLE_OPS)."""
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
        rule = TUPLE_OPS.get(node.func.id)
        if rule is not None and rule[0] == "tuple":
            return rule[1](node.args, k)
    if isinstance(node, ast.Tuple):
        return node.elts[k]
    if isinstance(node, ast.Name | ast.Subscript | ast.Attribute):
        return ast.Subscript(node, ast.Constant(k), ast.Load())
    raise ValueError(f"expand_tuple_ops: cannot take entry {k} of {ast.unparse(node)}")


def _bin(a: ast.expr, op: ast.operator, b: ast.expr) -> ast.expr:
    return ast.BinOp(a, op, b)


def _sum3(x: list[ast.expr]) -> ast.expr:
    return _bin(_bin(x[0], ast.Add(), x[1]), ast.Add(), x[2])


def _cross_k(a: ast.expr, b: ast.expr, k: int) -> ast.expr:
    i, j = (k + 1) % 3, (k + 2) % 3
    return _bin(
        _bin(_elem(a, i), ast.Mult(), _elem(b, j)),
        ast.Sub(),
        _bin(_elem(a, j), ast.Mult(), _elem(b, i)),
    )


def _matvec(m: ast.expr, y: ast.expr, idx: list[int]) -> ast.expr:
    return _sum3([_bin(_elem(m, i), ast.Mult(), _elem(y, j)) for j, i in enumerate(idx)])


#: The 3-tuple helpers that :func:`expand_tuple_ops` writes out entry by entry: name ->
#: ("tuple", entry k of the result) or ("scalar", the result). The same formulas (and
#: order of operations) as the helpers themselves (robots/capaman/_compiled.py).
TUPLE_OPS: dict[str, tuple[str, Callable[..., ast.expr]]] = {
    "_r": ("tuple", lambda a, k: _elem(a[0], (k + 1) % 3)),
    "_rb": ("tuple", lambda a, k: _elem(a[0], (k + 2) % 3)),
    "_add": ("tuple", lambda a, k: _bin(_elem(a[0], k), ast.Add(), _elem(a[1], k))),
    "_sub": ("tuple", lambda a, k: _bin(_elem(a[0], k), ast.Sub(), _elem(a[1], k))),
    "_mul": ("tuple", lambda a, k: _bin(_elem(a[0], k), ast.Mult(), _elem(a[1], k))),
    "_sm": ("tuple", lambda a, k: _bin(a[0], ast.Mult(), _elem(a[1], k))),
    "_cross": ("tuple", lambda a, k: _cross_k(a[0], a[1], k)),
    "_solve": ("tuple", lambda a, k: _matvec(a[0], a[1], [3 * k, 3 * k + 1, 3 * k + 2])),
    "_solve_t": ("tuple", lambda a, k: _matvec(a[0], a[1], [k, 3 + k, 6 + k])),
    "_t3": (
        "tuple",
        lambda a, k: ast.Subscript(a[0], _bin(a[1], ast.Add(), ast.Constant(k)), ast.Load()),
    ),
    "_pick": ("tuple", lambda a, k: ast.IfExp(a[0], _elem(a[1], k), _elem(a[2], k))),
    "_sum": ("scalar", lambda a: _sum3([_elem(a[0], k) for k in range(3)])),
    "_dot": (
        "scalar",
        lambda a: _sum3([_bin(_elem(a[0], k), ast.Mult(), _elem(a[1], k)) for k in range(3)]),
    ),
}


class _Expand(ast.NodeTransformer):
    def visit_Call(self, node: ast.Call) -> ast.AST:
        if isinstance(node.func, ast.Name) and node.func.id in TUPLE_OPS:
            kind, rule = TUPLE_OPS[node.func.id]
            if kind == "scalar":
                out = rule(node.args)
            else:
                out = ast.Tuple([_elem(node, k) for k in range(3)], ast.Load())
            return self.generic_visit(ast.copy_location(out, node))
        return self.generic_visit(node)


class _Rename(ast.NodeTransformer):
    def __init__(self, names: set[str], prefix: str) -> None:
        self.names, self.prefix = names, prefix

    def visit_Name(self, node: ast.Name) -> ast.Name:
        if node.id in self.names:
            return ast.copy_location(ast.Name(self.prefix + node.id, node.ctx), node)
        return node


class _InlineBodies(ast.NodeTransformer):
    """``targets = f(args)`` with f from ``bodies`` -> f's statements in place (locals
    prefixed, parameters bound to the arguments, the final ``return e`` -> ``targets =
    e``)."""

    def __init__(self, bodies: dict[str, ast.FunctionDef]) -> None:
        self.bodies = bodies
        self.count = 0

    def visit_Assign(self, node: ast.Assign) -> Any:
        call = node.value
        if not (
            isinstance(call, ast.Call)
            and isinstance(call.func, ast.Name)
            and call.func.id in self.bodies
        ):
            return node
        fdef = self.bodies[call.func.id]
        params = [a.arg for a in fdef.args.args]
        local = set(params) | {
            n.id
            for n in ast.walk(fdef)
            if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)
        }
        self.count += 1
        prefix = f"_{call.func.id.strip('_')}{self.count}_"
        body = [_Rename(local, prefix).visit(st) for st in _copy(fdef).body]
        if isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
            body = body[1:]  # the docstring
        ret = body[-1]
        if (
            not isinstance(ret, ast.Return)
            or ret.value is None
            or any(isinstance(n, ast.Return) for s in body[:-1] for n in ast.walk(s))
        ):
            raise ValueError(f"{call.func.id}: only a single final return can be inlined")
        binds = [
            ast.Assign([ast.Name(prefix + p, ast.Store())], a)
            for p, a in zip(params, call.args, strict=True)
        ]
        out = [*binds, *body[:-1], ast.Assign(node.targets, ret.value)]
        done: list[ast.stmt] = []
        for st in out:  # calls inside the pasted body, recursively
            new = self.visit(ast.copy_location(st, node))
            done.extend(new if isinstance(new, list) else [new])
        return done


def _copy(node: ast.FunctionDef) -> ast.FunctionDef:
    return ast.parse(ast.unparse(node)).body[0]  # type: ignore[return-value]


def _function_ast(fn: Callable[..., Any]) -> ast.Module:
    tree = ast.parse(textwrap.dedent(inspect.getsource(getattr(fn, "py_func", fn))))
    fdef = tree.body[0]
    if not isinstance(fdef, ast.FunctionDef):
        raise TypeError(f"expand_tuple_ops needs a function, got {fn!r}")
    fdef.decorator_list = []
    return tree


def expand_tuple_ops(fn: Callable[..., Any] | None = None, *, inline: tuple = ()) -> Any:
    """``fn`` with every call of a 3-tuple helper (TUPLE_OPS) written out in place, and the
    bodies of the functions in ``inline`` (themselves expanded) pasted at their calls.

    The state bodies are written with helpers (``_add(a, b)``, ``_cross(a, b)``, ...) for
    readability. Left as calls, numba compiles each on its own (LLVM's SLP vectoriser then
    packs the three legs there, which keeps the sample loop from vectorising); inlined in
    numba's IR (``inline="always"``) each call site costs a copy of the callee's IR, tens
    of seconds for the state loop. Expanded in the source at import, the loop is plain
    scalar code with the same operations in the same order. The new function keeps the
    file and line numbers (numba's cache and tracebacks point at the source).
    """

    def deco(f: Callable[..., Any]) -> Callable[..., Any]:
        tree = _function_ast(f)
        if inline:
            bodies = {getattr(g, "py_func", g).__name__: _function_ast(g).body[0] for g in inline}
            tree = _InlineBodies(bodies).visit(tree)  # type: ignore[arg-type]
        tree = ast.fix_missing_locations(_Expand().visit(tree))
        ast.increment_lineno(tree, f.__code__.co_firstlineno - 1)
        ns: dict[str, Any] = {}
        exec(compile(tree, f.__code__.co_filename, "exec"), f.__globals__, ns)
        out = ns[f.__name__]
        out.__doc__ = f.__doc__
        return out

    return deco(fn) if fn is not None else deco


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


_DRIVE_PARAMS = (
    "ratio",
    "efficiency",
    "rotor_inertia",
    "torque_constant",
    "resistance",
    "viscous",
    "coulomb",
)


def pack_drive(actuators: Any | None) -> np.ndarray:
    """A drive model (``parapath.actuators.ActuatorSet``, or None) as the drivers' float
    vector, so that every drive model shares one compiled signature.

    Returns
    -------
    ndarray (4 + 7 n,)
        n (0: no drive model), the regeneration mode (REGENERATION_CODES), the regeneration
        efficiency, the regularisation speed omega_s (rad/s); then ratio, efficiency, rotor
        inertia (kg m^2), torque constant (N m/A), resistance (ohm), viscous (N m s/rad) and
        Coulomb friction (N m), n values each. The motor limits travel as constraint bounds
        (:func:`pack_constraints`).
    """
    if actuators is None:
        return np.zeros(_D_HEAD)
    n = int(actuators.n_joints)
    if n > MAX_DRIVES:
        raise ValueError(
            f"the compiled kernels take at most {MAX_DRIVES} drives, got {n}; use kernel='numpy'"
        )
    head = [
        float(n),
        float(REGENERATION_CODES[str(actuators.regeneration.value)]),
        float(actuators.regeneration_efficiency),
        float(actuators.coulomb_speed),
    ]
    params = [np.asarray(getattr(actuators, k), dtype=float) for k in _DRIVE_PARAMS]
    return np.concatenate([np.array(head), *params])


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
        ``driver(consts, cp, T, basis_t, n_quad, wq, measure, eps, drive, (cint, cbound,
        cscale, goff), want_g, (energy, exact, peak, n_ok, cmax), g)``: one population,
        single-threaded or with ``prange`` over candidates (outputs filled in place), by
        :func:`candidate_block`, the robot's state loop and :func:`reduce_block` (with
        :func:`drive_block`), on a work block of ROWS * BL floats.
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
        drive: np.ndarray | None = None,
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
            Smoothing of |p| and max(p, 0) (0: exact).
        tables : the result of :func:`pack_constraints` for L samples.
        want_g : bool
            Also fill the per-sample constraints g (P, n_g).
        drive : ndarray, optional
            The drive model (:func:`pack_drive`): needed by the electrical measures and the
            motor constraints; None: no drive model.

        Returns
        -------
        dict with ``energy``, ``exact`` (P,), ``peak`` (P, n), ``n_ok`` (P,), ``cmax``
        (P, C) (largest excess of each constraint, -inf if none counted) and ``g``.
        """
        cint, cbound, cscale, goff, n_g = tables
        drive = pack_drive(None) if drive is None else np.ascontiguousarray(drive, dtype=float)
        code = int(MeasureCode.BY_NAME[str(measure)])
        uses_drive = code >= MeasureCode.ELECTRICAL or bool(
            np.any(cint[:, _C_KEY] >= KEY_ROWS["motor_torque"])
        )
        if uses_drive and int(drive[0]) != self.n_joints:
            raise ValueError(
                f"measure {measure!r} or the motor constraints need a drive model of "
                f"{self.n_joints} drives (pack_drive), got {int(drive[0])}"
            )
        if not uses_drive:  # no motor rows to fill
            drive = pack_drive(None)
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
            code,
            float(eps),
            drive,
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
