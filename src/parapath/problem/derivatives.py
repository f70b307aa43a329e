"""Exact derivatives of the cost and of the per-sample constraints (docs/optimizers.md).

First version: central differences of the whole evaluation (correct, slow); the structured
derivatives replace it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

if TYPE_CHECKING:
    from .trajectory_problem import TrajectoryProblem

__all__ = ["constraint_jacobian", "objective_gradient", "whole_differences"]

#: Step of the reference differences of the whole evaluation, in design units (rad, m, s).
REFERENCE_STEP = 1e-6


def whole_differences(
    problem: TrajectoryProblem, x: np.ndarray, smoothing: float = 0.0, h: float = REFERENCE_STEP
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """(f, grad f (n_var,), g (n_g,), dg/dx (n_g, n_var)) of one design by central
    differences of the whole evaluation (2 n_var + 1 trajectories): the reference."""
    x = problem.check_x(x)[0]
    n = x.size
    steps = h * np.eye(n)
    ev = problem.evaluate(
        np.vstack([x[None], x + steps, x - steps]), sample_constraints=True, smoothing=smoothing
    )
    f, g = np.asarray(ev.f), np.asarray(ev.g)
    grad = (f[1 : n + 1] - f[n + 1 :]) / (2.0 * h)
    jac = ((g[1 : n + 1] - g[n + 1 :]) / (2.0 * h)).T
    return float(f[0]), grad, g[0], jac


def objective_gradient(
    problem: TrajectoryProblem, x: np.ndarray, smoothing: float = 0.0
) -> tuple[float, np.ndarray]:
    """The cost f and its gradient (n_var,) at one design (n_var,)."""
    f, grad, _, _ = whole_differences(problem, x, smoothing)
    return f, grad


def constraint_jacobian(
    problem: TrajectoryProblem, x: np.ndarray, smoothing: float = 0.0
) -> tuple[np.ndarray, sp.csr_matrix]:
    """The per-sample constraints g (n_g,) and their Jacobian (n_g, n_var), sparse."""
    _, _, g, jac = whole_differences(problem, x, smoothing)
    return g, sp.csr_matrix(jac)
