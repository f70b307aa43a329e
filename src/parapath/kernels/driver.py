"""The one compiled driver: every robot's jitted drivers made from its state function.

A robot's compiled kernel is its state function (the inverse dynamics of one state on
scalars, ``docs/kernels.md``) and its packed constants. :func:`robot_drivers` makes from
the state function, at import of the robot's kernel module:

* the state loop ``block(c, w, nb)``: the state function's body pasted into a loop over
  the block's samples, its 3-tuple helpers written out (:func:`.ast_tools.expand_tree`),
  reading q, q_dot, q_ddot from the work block's rows and writing tau, the passive
  coordinates, the assembly flag and the singularity measure;
* the drivers: one candidate (:func:`_candidate`: per block of BL samples the spline
  (:func:`.fused.candidate_block`), the state loop and the reductions
  (:func:`.fused.reduce_block`)), a population on one thread (:func:`_serial`) or with
  ``prange`` over chunks of 8 candidates (:func:`_parallel`), and batched inverse dynamics
  (:func:`_motion`).

The templates below are written once; each robot gets its own copy with its constants
bound as globals (the joint counts, its state loop), which numba freezes at compile
time. numba caches a function by file, qualified name and line and checks the file's
stamp only: each copy is named ``<robot>_<hash of the kernel sources>.<template>``, so a
changed source anywhere in the kernels (this file, :mod:`.fused`, a robot's state) gets
new cache entries even in a ``NUMBA_CACHE_DIR`` of the user's. A change of the per-sample
code (the spline basis, say) goes into :mod:`.fused` and the templates here, once, for
every robot.
"""

from __future__ import annotations

import ast
import inspect
import types
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .ast_tools import expand_tree
from .fused import BL, MAX_DRIVES, ROWS, STRIDE, candidate_block, finish_candidate, reduce_block
from .numba_jit import jit, kernel_digest, numba_available, prange, to_fixed_tuple

if TYPE_CHECKING:
    from .kernel import CompiledKernel

__all__ = ["Drivers", "robot_drivers"]

# The per-robot globals of the templates, bound by robot_drivers (placeholders here).
N_JOINTS = 0  # actuated joints n
N_PASSIVE = 0  # passive coordinates n_p


def _block(c, w, nb):  # pragma: no cover - the robot's state loop, generated per robot
    raise NotImplementedError


# ------------------------------------------------------------------ templates


def _candidate(
    p, c, w, cp, T, bstart, basis_t, n_quad, wq, measure, eps, drive, tables, want_g, out, g
):  # pragma: no cover - compiled
    """Every sample of candidate p, BL at a time: spline, states, reductions."""
    n_all = basis_t.shape[2]
    for start in range(0, n_all, BL):
        nb = min(BL, n_all - start)
        candidate_block(p, w, cp, T, bstart, basis_t, N_JOINTS, start, nb)
        _block(c, w, nb)
        reduce_block(
            p,
            w,
            N_JOINTS,
            N_PASSIVE,
            start,
            nb,
            n_all,
            n_quad,
            wq,
            measure,
            eps,
            drive,
            tables,
            want_g,
            out,
            g,
        )
    finish_candidate(p, T, n_quad, measure, out)


def _serial(
    c, cp, T, bstart, basis_t, n_quad, wq, measure, eps, drive, tables, want_g, out, g
):  # pragma: no cover - compiled
    """A population on one thread (outputs filled in place)."""
    w = np.zeros(ROWS * BL)
    for p in range(cp.shape[0]):
        _candidate(
            p,
            c,
            w,
            cp,
            T,
            bstart,
            basis_t,
            n_quad,
            wq,
            measure,
            eps,
            drive,
            tables,
            want_g,
            out,
            g,
        )


def _parallel(
    c, cp, T, bstart, basis_t, n_quad, wq, measure, eps, drive, tables, want_g, out, g
):  # pragma: no cover - compiled
    """A population with ``prange`` over chunks of 8 candidates, one work block each."""
    n_pop = cp.shape[0]
    n_chunks = (n_pop + 7) // 8
    for ch in prange(n_chunks):
        w = np.zeros(ROWS * BL)
        for p in range(ch * 8, min(n_pop, ch * 8 + 8)):
            _candidate(
                p,
                c,
                w,
                cp,
                T,
                bstart,
                basis_t,
                n_quad,
                wq,
                measure,
                eps,
                drive,
                tables,
                want_g,
                out,
                g,
            )


def _motion(c, q, qd, qdd, tau, passive, ok, sing):  # pragma: no cover - compiled
    """Batched inverse dynamics of joint-first (n, M) states (blocks of BL)."""
    m = q.shape[1]
    n_chunks = (m + BL - 1) // BL
    n = N_JOINTS
    r_ok = 5 * N_JOINTS + N_PASSIVE
    for ch in prange(n_chunks):
        w = np.zeros(ROWS * BL)
        lo = ch * BL
        nb = min(m, lo + BL) - lo
        for k in range(n):
            for i in range(nb):
                w[k * BL + i] = q[k, lo + i]
                w[(n + k) * BL + i] = qd[k, lo + i]
                w[(2 * n + k) * BL + i] = qdd[k, lo + i]
        _block(c, w, nb)
        for i in range(nb):
            for k in range(n):
                tau[k, lo + i] = w[(4 * n + k) * BL + i]
            for k in range(N_PASSIVE):
                passive[k, lo + i] = w[(5 * n + k) * BL + i]
            ok[lo + i] = w[r_ok * BL + i] != 0.0
            sing[lo + i] = w[(r_ok + 1) * BL + i]


def _no_states(c, w, nb):  # pragma: no cover - compiled
    """A state loop that computes nothing: the robot's, in :meth:`Drivers.compile_shared`."""
    return None


# ------------------------------------------------------------------ the generator


def _block_source(state: str, n: int, n_p: int, size: int) -> str:
    """The state loop of a robot with n joints and n_p passive coordinates, as source:
    ``state(k, q_1..q_n, qd_1..qd_n, qdd_1..qdd_n)`` per sample, its n + n_p + 2 results
    into rows 4 n .. 5 n + n_p + 1 (tau, passive, ok, singularity)."""
    ins = ", ".join(f"w[{r} * BL + i]" for r in range(3 * n))
    outs = [f"o{j}" for j in range(n + n_p + 2)]
    stores = "\n".join(f"        w[{4 * n + j} * BL + i] = {o}" for j, o in enumerate(outs))
    return (
        "def _block(c, w, nb):\n"
        f"    k = to_fixed_tuple(c, {size})  # scalars, not the array: no reference counts\n"
        "    for i in range(nb):\n"
        f"        {', '.join(outs)} = {state}(k, {ins})\n"
        f"{stores}\n"
    )


def _copy_of(
    template: Callable[..., Any], namespace: dict[str, Any], qualname: str, inline: bool = False
) -> Any:
    """``template`` with the globals ``namespace`` and the name ``qualname``, jitted;
    ``inline``: inlined in numba's IR into its callers (a function called only from other
    jitted functions: as one of its own, numba makes its machine code, with that of every
    function it calls linked in, once more for itself)."""
    fn = types.FunctionType(template.__code__, namespace, template.__name__)
    fn.__qualname__ = qualname
    fn.__doc__ = template.__doc__
    return jit(parallel=template in (_parallel, _motion), inline=inline)(fn)


@dataclass(frozen=True, eq=False)
class Drivers:
    """A robot's jitted state loop and drivers (:func:`robot_drivers`).

    Attributes
    ----------
    name : str
        The robot kind, e.g. ``"capaman"``.
    n_joints, n_passive : int
    block : callable
        ``block(consts, w, nb)``: the states of the work block's first nb samples.
    serial, parallel : callable
        ``driver(consts, cp, T, bstart, basis_t, n_quad, wq, measure, eps, drive, (cint, cbound,
        cscale, goff), want_g, (energy, exact, peak, n_ok, cmax), g)``: one population,
        single-threaded or with ``prange`` over candidates (outputs filled in place).
    motion : callable
        ``motion(consts, q, qd, qdd, tau, passive, ok, singularity)``: batched inverse
        dynamics of joint-first (n, M) states into the given outputs.
    """

    name: str
    n_joints: int
    n_passive: int
    block: Callable[..., None]
    serial: Callable[..., None]
    parallel: Callable[..., None]
    motion: Callable[..., None]

    def compile_shared(self, args: tuple) -> bool:
        """Compile the robot-independent blocks the serial driver calls for these arguments
        (:func:`.fused.candidate_block`, :func:`.fused.reduce_block`,
        :func:`.fused.finish_candidate`, into numba's cache), not the robot's state loop;
        only when the serial driver itself is not cached for them. Returns whether it did.

        A first run compiles the driver in one process, its parts in the order it calls
        them: the state loop (about half of the compile) second. Another process compiling
        the blocks meanwhile (``parapath paper``'s worker, issue 25) lets the first load
        them from the cache after the state loop instead. Here numba types the candidate
        template with a state loop that does nothing, which compiles (and caches) each
        block it calls, and lowers nothing itself. A numba whose internals differ compiles
        nothing here (False): the speed-up is lost, never a result.
        """
        if not numba_available():
            return False
        import numba
        from numba.core import compiler, typed_passes
        from numba.core import types as nbt
        from numba.core.compiler_lock import global_compiler_lock
        from numba.core.registry import cpu_target

        sig = tuple(numba.typeof(a) for a in args)
        driver: Any = self.serial  # a numba dispatcher
        holds = getattr(getattr(driver, "_cache", None), "holds", None)  # numba_jit's guard
        if holds is None or holds(sig, driver.targetctx):
            return False
        ns = {**driver.py_func.__globals__, "_block": numba.njit(cache=False)(_no_states)}
        fn = types.FunctionType(_candidate.__code__, ns, _candidate.__name__)
        # _serial calls _candidate(p, c, w, cp, ...): its other arguments and w, zeros.
        cand = (nbt.int64, sig[0], nbt.float64[::1], *sig[1:])
        try:
            with global_compiler_lock:
                cpu_target.target_context.refresh()
                typed_passes.type_inference_stage(
                    cpu_target.typing_context,
                    cpu_target.target_context,
                    compiler.run_frontend(fn),
                    cand,
                    None,
                )
        except Exception:  # numba's internals moved: the main process compiles them
            return False
        return True

    def _block_signature(self, consts: np.ndarray) -> tuple:
        """numba's signature of the state loop for these constants (a work block, nb)."""
        import numba

        return (numba.typeof(consts), numba.typeof(np.zeros(ROWS * BL)), numba.int64)

    def compile_block(self, consts: np.ndarray) -> bool:
        """Compile the robot's state loop alone (into numba's cache) when it is not cached;
        returns whether it did.

        The first call of a driver compiles the state loop inside it; compiled first and
        alone, it is in the cache early, so that another process can compile the code that
        calls it meanwhile (``parapath paper``'s worker: the derivatives' stencil, issue 25)
        and load it from there. It computes nothing (no samples).
        """
        block: Any = self.block  # a numba dispatcher
        holds = getattr(getattr(block, "_cache", None), "holds", None)
        if not numba_available() or holds is None:
            return False
        if holds(self._block_signature(consts), block.targetctx):
            return False
        self.block(consts, np.zeros(ROWS * BL), 0)
        return True

    def block_cached(self, consts: np.ndarray) -> bool:
        """Whether the robot's state loop for these constants can be loaded from numba's
        cache now (False without numba or when that cannot be told)."""
        block: Any = self.block  # a numba dispatcher
        ready = getattr(getattr(block, "_cache", None), "ready", None)
        if not numba_available() or ready is None:
            return False
        return bool(ready(self._block_signature(consts), block.targetctx))

    def kernel(self, consts: np.ndarray) -> CompiledKernel | None:
        """The compiled kernel of a robot with these packed constants (None without
        numba)."""
        from .kernel import CompiledKernel

        if not numba_available():
            return None
        return CompiledKernel(np.ascontiguousarray(consts, dtype=float), self)


def robot_drivers(
    name: str,
    state: Callable[..., tuple],
    n_joints: int,
    n_passive: int,
    n_consts: int,
    inline: tuple[Callable[..., Any], ...] = (),
) -> Drivers:
    """The drivers of a robot from its state function.

    Parameters
    ----------
    name : str
        The robot kind (names the cache entries).
    state : callable
        ``state(k, q_1..q_n, qd_1..qd_n, qdd_1..qdd_n) -> (tau_1..tau_n, passive_1..
        passive_np, ok, singularity)``: the inverse dynamics of one state, SI, with ``k``
        the robot's constants as a tuple; ok is 1.0 (assembled) or 0.0, the singularity
        measure 0 where it is NaN. Plain Python (not jitted) on scalars and 3-tuples
        (:mod:`.ast_tools`), with no branches and no libm calls but ``math.sqrt`` and
        ``math.isfinite`` (:func:`.fused.sin_cos`), so that the state loop vectorises.
    n_joints, n_passive : int
        n (at most MAX_DRIVES) and n_p, 5 n + n_p + 2 <= STRIDE.
    n_consts : int
        Length of the packed constants.
    inline : tuple of callables
        Helpers of the state function whose bodies are pasted at their calls (they may
        call the 3-tuple helpers).
    """
    if not 0 < n_joints <= MAX_DRIVES or n_passive < 0 or 5 * n_joints + n_passive + 2 > STRIDE:
        raise ValueError(
            f"{name}: n_joints = {n_joints} and n_passive = {n_passive} do not fit the work "
            f"block (0 < n <= {MAX_DRIVES}, 5 n + n_p + 2 <= {STRIDE})"
        )
    prefix = f"{name}_{kernel_digest()[:8]}"
    code = state.__code__
    ns_block = {**state.__globals__, "BL": BL, "to_fixed_tuple": to_fixed_tuple}
    tree = ast.parse(_block_source(state.__name__, n_joints, n_passive, n_consts))
    made = expand_tree(tree, code.co_filename, code.co_firstlineno, ns_block, (state, *inline))
    block_fn = made["_block"]
    block_fn.__qualname__ = f"{prefix}._block"
    block_fn.__doc__ = f"The state loop of {name} ({inspect.getsourcefile(state)})."
    ns = {**globals(), "N_JOINTS": n_joints, "N_PASSIVE": n_passive}
    ns["_block"] = jit()(block_fn)
    # The candidate inlined into the two drivers: as a function of its own, it made the
    # state loop's machine code once more (about 1.5 s of a first run, issue 25).
    ns["_candidate"] = _copy_of(_candidate, ns, f"{prefix}._candidate", inline=True)
    return Drivers(
        name,
        n_joints,
        n_passive,
        ns["_block"],
        _copy_of(_serial, ns, f"{prefix}._serial"),
        _copy_of(_parallel, ns, f"{prefix}._parallel"),
        _copy_of(_motion, ns, f"{prefix}._motion"),
    )
