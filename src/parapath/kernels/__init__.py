"""Compiled (numba) evaluation of trajectory problems: the robot-independent half.

A robot with a compiled kernel (:meth:`compiled_kernel` on the robot model, optional in the
robot protocol: ``docs/kernels.md``) gives a :class:`CompiledKernel`, whose drivers
evaluate a whole population in one fused pass: for each candidate and sample, the spline
values from the basis, the robot's kinematics and inverse dynamics, and the running energy
quadrature, peak efforts and per-constraint maxima, without (P, N) temporaries. The
package never imports a robot package:

* :mod:`.numba_jit`: the jit decorator, its fallbacks and the cache folder;
* :mod:`.ast_tools`: the 3-tuple helpers of the state functions and their expansion;
* :mod:`.fused`: the per-sample blocks (spline, drive model, reductions) and the work
  block's layout;
* :mod:`.driver`: the one driver, made for each robot from its state function;
* :mod:`.kernel`: :class:`CompiledKernel`, the packing of constraints and drive models and
  the kernel choice.

The numpy kernels of the robots and :mod:`parapath.actuators` stay the reference: every
compiled output is held to them to 1e-12 relative in ``tests/test_compiled.py``.
"""

from .ast_tools import TUPLE_OPS, expand_tree, expand_tuple_ops
from .driver import Drivers, robot_drivers
from .fused import BL, KEY_ROWS, MAX_DRIVES, ROWS, STRIDE, sin_cos
from .kernel import (
    KERNEL_CHOICES,
    PARALLEL_MIN_CANDIDATES,
    CompiledKernel,
    KernelChoice,
    MeasureCode,
    kernel_choice,
    pack_constraints,
    pack_drive,
)
from .numba_jit import (
    KERNEL_SOURCES,
    jit,
    kernel_cache_dir,
    kernel_digest,
    numba_available,
    prange,
    to_fixed_tuple,
)

__all__ = [
    "BL",
    "KERNEL_CHOICES",
    "KERNEL_SOURCES",
    "KEY_ROWS",
    "MAX_DRIVES",
    "PARALLEL_MIN_CANDIDATES",
    "ROWS",
    "STRIDE",
    "TUPLE_OPS",
    "CompiledKernel",
    "Drivers",
    "KernelChoice",
    "MeasureCode",
    "expand_tree",
    "expand_tuple_ops",
    "jit",
    "kernel_cache_dir",
    "kernel_choice",
    "kernel_digest",
    "numba_available",
    "pack_constraints",
    "pack_drive",
    "prange",
    "robot_drivers",
    "sin_cos",
    "to_fixed_tuple",
]
