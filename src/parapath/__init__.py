"""parapath: energy- and time-optimal trajectory planning for parallel manipulators.

The first robot is CaPaMan (Cassino Parallel Manipulator). One module per concept:
:mod:`~parapath.robot` (data), :mod:`~parapath.kinematics`, :mod:`~parapath.dynamics`,
:mod:`~parapath.trajectory`, :mod:`~parapath.problem`, :mod:`~parapath.config`,
:mod:`~parapath.optimizers`, :mod:`~parapath.checks` and :mod:`~parapath.verification`
(MuJoCo), :mod:`~parapath.reporting`, :mod:`~parapath.paper`, :mod:`~parapath.cli`.
Units are SI throughout (m, kg, s, rad, N m).
"""

from importlib import import_module
from typing import Any

# The public names and their modules. They are imported on first use (PEP 562), so that
# `parapath --help` or `parapath fk` does not pay for scipy.interpolate and pymoo.
_LAZY = {
    "PAPER_WEIGHTS": "config",
    "load_config": "config",
    "paper_problem": "config",
    "problem_from_config": "config",
    "ball_joint_forces": "dynamics",
    "inverse_dynamics": "dynamics",
    "mechanical_energy": "dynamics",
    "ParapathInputError": "errors",
    "check_configuration": "kinematics",
    "forward_kinematics": "kinematics",
    "inverse_kinematics_plane": "kinematics",
    "inverse_kinematics_position": "kinematics",
    "motion_kinematics": "kinematics",
    "Result": "optimizers",
    "minimize": "optimizers",
    "pareto": "optimizers",
    "EnergyMeasure": "problem",
    "Limits": "problem",
    "Task": "problem",
    "TrajectoryProblem": "problem",
    "Geometry": "robot",
    "MassModel": "robot",
    "RigidBody": "robot",
    "Robot": "robot",
    "default_robot": "robot",
    "load_robot": "robot",
    "RestToRest": "trajectory",
    "SplineTrajectory": "trajectory",
    "polynomial_guess": "trajectory",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'parapath' has no attribute {name!r}")
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY])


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
