"""Clamped uniform quartic B-spline joint trajectories.

Each joint (crank) angle of the manipulator is a B-spline of degree 4 (order 5) on the
normalised time ``u = t / T`` in ``[0, 1]`` with a clamped ("open") uniform knot vector:

.. math::

    \\alpha_k(t) = \\sum_{i=0}^{m-1} N_{i,4}(t / T)\\, p_{k,i},

where ``N_{i,4}`` are the Cox-de Boor basis functions (Eq. 11 of the reference paper) and
``p_{k,i}`` the control points of joint ``k``. On the interior spans that are far enough from the
ends the basis coincides with the paper's uniform segment basis (Eq. 14); the clamped ends make
the rest-to-rest boundary conditions exact linear constraints on the control points.

The module is robot agnostic: nothing here knows about kinematics or dynamics. It depends only on
:mod:`numpy` and :class:`scipy.interpolate.BSpline`.

Conventions
-----------
* Angles in rad, times in s; derivatives in rad/s, rad/s^2, rad/s^3.
* Control points have shape ``(..., J, m)``: leading batch dimensions (e.g. a population of an
  evolutionary optimiser), ``J`` joints (3 for CaPaMan) and ``m`` control points per joint.
* Sampled quantities have shape ``(..., N, J)`` (time along the second-to-last axis).

See ``docs/trajectory.md`` for the derivations.
"""

from .basis import (
    DEGREE,
    BandedBasis,
    banded_basis,
    basis_matrices,
    knot_vector,
    uniform_basis_matrices,
    uniform_grid,
    uniform_segment_basis,
    uniform_segment_coefficients,
)
from .refine import insert_knot, is_nested, refine_control_points
from .rest_to_rest import (
    RestToRest,
    control_point_bounds_hold,
    polynomial_guess,
    polynomial_trajectory,
)
from .spline import SplineTrajectory, TrajectorySamples

__all__ = [
    "DEGREE",
    "BandedBasis",
    "RestToRest",
    "SplineTrajectory",
    "TrajectorySamples",
    "banded_basis",
    "basis_matrices",
    "control_point_bounds_hold",
    "insert_knot",
    "is_nested",
    "knot_vector",
    "polynomial_guess",
    "polynomial_trajectory",
    "refine_control_points",
    "uniform_basis_matrices",
    "uniform_grid",
    "uniform_segment_basis",
    "uniform_segment_coefficients",
]
