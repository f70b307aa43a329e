"""Float-coded genetic algorithm after GAOT (Houck, Joines & Kay, 1995).

A re-implementation of the float-coded GA of the *Genetic Algorithm Optimization Toolbox* for
MATLAB that the reference paper used: normalised geometric ranking selection, elitism, and the
seven float operators (arithmetic, heuristic and simple crossover; boundary, multi-non-uniform,
non-uniform and uniform mutation) each applied a fixed number of times per generation.  See
``docs/gaot.md`` for the formulas.

The algorithm knows nothing about robots: it minimises ``f(x)`` over a box
``lower <= x <= upper`` subject to a non-negative constraint violation ``g(x)``
(``g(x) == 0`` means feasible), both supplied by a vectorised callable.

Two variants (:attr:`GaotSettings.variant`):

* ``"exact"`` (default): GAOT's float path as published (``ga.m`` RCS 1.10 and its operator
  files).  Indices are drawn as GAOT draws them, ``round(rand * (n - 1)) + 1``, which gives the
  first and last index half the weight of the others; every child that differs from its
  parents is evaluated (and counted), also one overwritten later in the same generation; a
  run with ``generations = G`` makes GAOT's ``G - 1`` reproduction cycles (``maxGenTerm``); the
  non-uniform step uses ``delta.m``'s ratio rule.  Evaluations are deferred and batched, which
  changes nothing but the number of ``evaluate`` calls: a batch is sent when a fitness is
  needed (the heuristic crossover's better parent, the end of the generation).
* ``"plus"``: the variant parapath shipped first: uniform index draws, one evaluation batch
  per generation with only the surviving new individuals, ``G`` generations, the ratio
  ``min(t / G, 0.99)``.  It is measurably better than GAOT on multimodal problems.

The one addition to GAOT in both variants: GAOT maximises a single fitness; here individuals
are ranked *feasibility first* (Deb's rules): any feasible individual beats any infeasible
one, infeasible individuals are ranked by smaller violation, feasible ones by smaller
objective, ties in the violation of infeasible individuals are broken by the objective.
"""

from .loop import gaot_minimize
from .operators import (
    arithmetic_crossover,
    boundary_mutation,
    draw_index,
    feasibility_first_order,
    geometric_ranking_probabilities,
    heuristic_crossover,
    multi_nonuniform_mutation,
    nonuniform_mutation,
    nonuniform_step,
    simple_crossover,
    uniform_mutation,
)
from .settings import (
    EvaluateFunction,
    GaotOutput,
    GaotSettings,
    GaotVariant,
    GenerationInfo,
    IndexDraw,
    RatioCap,
)

__all__ = [
    "EvaluateFunction",
    "GaotOutput",
    "GaotSettings",
    "GaotVariant",
    "GenerationInfo",
    "IndexDraw",
    "RatioCap",
    "arithmetic_crossover",
    "boundary_mutation",
    "draw_index",
    "feasibility_first_order",
    "gaot_minimize",
    "geometric_ranking_probabilities",
    "heuristic_crossover",
    "multi_nonuniform_mutation",
    "nonuniform_mutation",
    "nonuniform_step",
    "simple_crossover",
    "uniform_mutation",
]
