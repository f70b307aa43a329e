"""The trajectory optimisation problem of the paper (Eqs. 7-14), batched, one module per part.

A design vector holds the free control points of the robot's actuated-joint splines (SI)
followed by the travel time T (s). :meth:`TrajectoryProblem.evaluate` maps a (population,
n_var) array to the cost ``f = w1 E / E0 + w2 T / T0``, the energy, the time and the
constraint violations in one batched call. Formulas: ``docs/problem.md``.

Modules (at run time each imports only modules above it in this list; :mod:`.trajectory_problem`,
which composes them, is imported by :mod:`.pick_place` alone):

- :mod:`.sampling`: grid settings, the guess design, design vectors -> control points ->
  sampled joint states (the spline basis);
- :mod:`.path`: Cartesian path limits (keep-out boxes, via points) and their evaluation
  in continuous time;
- :mod:`.dynamics`: sampled states through the robot and the drive model (numpy);
- :mod:`.energy`: energy measures, units and their Simpson quadrature;
- :mod:`.dense`: the continuous-time check on a dense grid and its refinement points;
- :mod:`.limits`: the user's limits and the constraint objects and groups;
- :mod:`.constraints`: violations per group and per-sample constraints g <= 0;
- :mod:`.compiled_eval`: the numpy / compiled kernel choice and the compiled pass;
- :mod:`.evaluation`: :class:`Evaluation` and the batched evaluation (dispatch, chunks);
- :mod:`.linearisation`: one design's samples and per-state partials (kept per design),
  the chain through the banded basis (compiled or numpy);
- :mod:`.derivatives`: the exact gradient of the cost and the sparse Jacobian of the
  per-sample constraints;
- :mod:`.task`: the rest-to-rest task and the up-front checks;
- :mod:`.trajectory_problem`: :class:`TrajectoryProblem`;
- :mod:`.pick_place`: the way back of a move and the per-cycle figures.
"""

from .dense import (
    DENSE_RATE_HZ,
    DENSE_RTOL,
    DENSE_SAMPLES_PER_SPAN,
    MAX_CONSTRAINT_POINTS,
    NEAR_ACTIVE,
    ZOOM_POINTS,
    DenseCheck,
    LimitCheck,
    LimitSeries,
    dense_grid_size,
    hotspots,
    peak_windows,
    summarise_limits,
    worse,
    zoom_grid,
)
from .energy import ENERGY_UNITS, EnergyMeasure, energy_from_power, energy_unit, simpson_weights
from .evaluation import Evaluation
from .limits import CONSTRAINT_NAMES, Constraint, Limits
from .path import (
    PATH_ARC_FACTOR,
    PATH_SCALE,
    PATH_ZOOM_POINTS,
    PATH_ZOOM_ROUNDS,
    PathLimits,
    box_signed_distance,
    via_distance,
)
from .pick_place import CycleSummary, cycle_summary, return_problem
from .sampling import (
    DEFAULT_SAMPLES_PER_SPAN,
    MAX_SAMPLES_PER_SPAN,
    MIN_SAMPLES_PER_SPAN,
    grid_size,
)
from .task import Task, as_robot_model
from .trajectory_problem import TrajectoryProblem

__all__ = [
    "CONSTRAINT_NAMES",
    "DEFAULT_SAMPLES_PER_SPAN",
    "DENSE_RATE_HZ",
    "DENSE_RTOL",
    "DENSE_SAMPLES_PER_SPAN",
    "ENERGY_UNITS",
    "MAX_CONSTRAINT_POINTS",
    "MAX_SAMPLES_PER_SPAN",
    "MIN_SAMPLES_PER_SPAN",
    "NEAR_ACTIVE",
    "PATH_ARC_FACTOR",
    "PATH_SCALE",
    "PATH_ZOOM_POINTS",
    "PATH_ZOOM_ROUNDS",
    "ZOOM_POINTS",
    "Constraint",
    "CycleSummary",
    "DenseCheck",
    "EnergyMeasure",
    "Evaluation",
    "LimitCheck",
    "LimitSeries",
    "Limits",
    "PathLimits",
    "Task",
    "TrajectoryProblem",
    "as_robot_model",
    "box_signed_distance",
    "cycle_summary",
    "dense_grid_size",
    "energy_from_power",
    "energy_unit",
    "grid_size",
    "hotspots",
    "peak_windows",
    "return_problem",
    "simpson_weights",
    "summarise_limits",
    "via_distance",
    "worse",
    "zoom_grid",
]
