"""parapath: energy- and time-optimal trajectory planning for parallel manipulators.

The first robot is CaPaMan (Cassino Parallel Manipulator). One module per concept:
:mod:`~parapath.robot` (data), :mod:`~parapath.kinematics`, :mod:`~parapath.dynamics`,
:mod:`~parapath.trajectory`, :mod:`~parapath.problem`, :mod:`~parapath.config`,
:mod:`~parapath.optimizers`, :mod:`~parapath.checks` and :mod:`~parapath.verification`
(MuJoCo), :mod:`~parapath.reporting`, :mod:`~parapath.paper`, :mod:`~parapath.cli`.
Units are SI throughout (m, kg, s, rad, N m).
"""

from .config import PAPER_WEIGHTS, load_config, paper_problem, problem_from_config
from .dynamics import ball_joint_forces, inverse_dynamics, mechanical_energy
from .errors import ParapathInputError
from .kinematics import (
    check_configuration,
    forward_kinematics,
    inverse_kinematics_plane,
    inverse_kinematics_position,
    motion_kinematics,
)
from .optimizers import Result, minimize, pareto
from .problem import EnergyMeasure, Limits, Task, TrajectoryProblem
from .robot import Geometry, MassModel, RigidBody, Robot, default_robot, load_robot
from .trajectory import RestToRest, SplineTrajectory, polynomial_guess

__version__ = "0.1.0"

__all__ = [
    "PAPER_WEIGHTS",
    "EnergyMeasure",
    "Geometry",
    "Limits",
    "MassModel",
    "ParapathInputError",
    "RestToRest",
    "Result",
    "RigidBody",
    "Robot",
    "SplineTrajectory",
    "Task",
    "TrajectoryProblem",
    "ball_joint_forces",
    "check_configuration",
    "default_robot",
    "forward_kinematics",
    "inverse_dynamics",
    "inverse_kinematics_plane",
    "inverse_kinematics_position",
    "load_config",
    "load_robot",
    "mechanical_energy",
    "minimize",
    "motion_kinematics",
    "paper_problem",
    "pareto",
    "polynomial_guess",
    "problem_from_config",
]
