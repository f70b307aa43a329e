"""The problem's side of the compiled (numba) kernel: whether it can run, and one call.

:func:`choose_kernel` decides per problem whether :meth:`TrajectoryProblem.evaluate` runs
on the robot's compiled kernel or on the numpy reference (``docs/kernels.md``);
:func:`run_compiled` packs the problem (banded basis, quadrature weights, constraint tables, drive
model) and makes the kernel's one fused pass. This module and :mod:`.derivatives` (the
compiled stencil and chain of the exact derivatives) are the ones of the package that
import :mod:`parapath.kernels`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..core.errors import ParapathInputError
from ..kernels import (
    KEY_ROWS,
    MAX_DRIVES,
    CompiledKernel,
    KernelChoice,
    MeasureCode,
    kernel_choice,
    pack_constraints,
    pack_drive,
)
from .energy import simpson_weights

if TYPE_CHECKING:
    from .trajectory_problem import TrajectoryProblem

__all__ = ["CompiledKernel", "KernelChoice", "choose_kernel", "pack_drive", "run_compiled"]


def choose_kernel(problem: TrajectoryProblem) -> tuple[KernelChoice, CompiledKernel | None]:
    """The kernel choice (``problem.kernel`` resolved) and the robot's compiled kernel
    when this problem can use it (docs/kernels.md): chosen, available (numba,
    ``robot.compiled_kernel()``), and every part of the problem has a compiled form (no
    Cartesian path constraints, known keys and energy measure, at most MAX_DRIVES drives);
    else None (numpy). ``kernel = "compiled"`` without a usable kernel is an input error."""
    try:
        choice = kernel_choice(problem.kernel)
    except ValueError as exc:
        raise ParapathInputError(str(exc)) from None
    if choice == "numpy":
        return choice, None
    hook = getattr(problem.robot, "compiled_kernel", None)
    kernel = hook() if callable(hook) else None
    why = None
    if kernel is None:
        why = f"{problem.robot.name} has no compiled kernel here (or numba is not installed)"
    elif problem.path is not None:
        why = "Cartesian path constraints run on the numpy kernel"
    elif problem.actuators is not None and problem.actuators.n_joints > MAX_DRIVES:
        why = f"the compiled kernels take at most {MAX_DRIVES} drives"
    elif problem.energy_measure.value not in MeasureCode.BY_NAME or any(
        c.key not in KEY_ROWS or c.over != "every" for c in problem.constraints
    ):
        why = "a constraint or the energy measure has no compiled form"
    if why is None:
        return choice, kernel
    if choice == "compiled":
        raise ParapathInputError(f"kernel = 'compiled' is not possible: {why}; use 'auto'")
    return choice, None


def run_compiled(
    problem: TrajectoryProblem,
    kernel: CompiledKernel,
    x: np.ndarray,
    n: int,
    sample_constraints: bool,
    eps: float,
) -> tuple[dict[str, Any], int]:
    """One fused pass of the compiled kernel over designs x (P, n_var) on the grid of n
    samples (and the constraint points), with absolute smoothing ``eps`` (W).

    Returns the kernel's results (``energy``, ``exact``, ``peak``, ``n_ok``, ``cmax``,
    ``g``: :meth:`parapath.kernels.CompiledKernel.evaluate`) and the number of samples
    the limits were checked on (N + K).
    """
    sampling = problem.sampling
    basis = sampling.basis(n, True)
    r = kernel.evaluate(
        sampling.control_points(x),
        x[:, -1],
        basis,
        n,
        simpson_weights(n),
        problem.energy_measure.value,
        eps,
        pack_constraints(problem.constraints, basis.start.size),
        sample_constraints,
        problem.drive_vector,
    )
    return r, int(basis.start.size)
