"""Optimizers: the paper's GAOT, pymoo's GA/DE/CMA-ES, the hybrid default, and NSGA-II.

Problem, algorithm and result are kept apart behind one front, :func:`minimize`
(and :func:`pareto` for the energy-time front).
"""

from .api import METHODS, Method, minimize
from .base import History, OptimizationProblem, Progress, Result, package_versions
from .gaot import GaotSettings, gaot_minimize
from .pareto_front import ParetoResult, non_dominated, pareto

__all__ = [
    "METHODS",
    "GaotSettings",
    "History",
    "Method",
    "OptimizationProblem",
    "ParetoResult",
    "Progress",
    "Result",
    "gaot_minimize",
    "minimize",
    "non_dominated",
    "package_versions",
    "pareto",
]
