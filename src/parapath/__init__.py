"""parapath: energy- and time-optimal trajectory planning for parallel manipulators.

Robots plug in through a protocol: CaPaMan (the Cassino Parallel Manipulator, the paper's
robot) and the Delta robot ship. One module per concept: :mod:`~parapath.robots` (the
protocol, the registry, one package per robot), :mod:`~parapath.trajectory`,
:mod:`~parapath.problem`, :mod:`~parapath.config`,
:mod:`~parapath.optimizers`, :mod:`~parapath.verification.physics`, :mod:`~parapath.reporting`,
:mod:`~parapath.studies.paper`, :mod:`~parapath.cli`. Units are SI throughout (m, kg, s, rad, N m).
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
    "ball_joint_forces": "robots.capaman.dynamics",
    "inverse_dynamics": "robots.capaman.dynamics",
    "mechanical_energy": "robots.capaman.dynamics",
    "ParapathInputError": "core.errors",
    "check_configuration": "robots.capaman.kinematics",
    "forward_kinematics": "robots.capaman.kinematics",
    "inverse_kinematics_plane": "robots.capaman.inverse_kinematics",
    "inverse_kinematics_position": "robots.capaman.inverse_kinematics",
    "motion_kinematics": "robots.capaman.kinematics",
    "Result": "optimizers",
    "minimize": "optimizers",
    "pareto": "optimizers",
    "EnergyMeasure": "problem",
    "Limits": "problem",
    "PathLimits": "problem",
    "cycle_summary": "problem",
    "Task": "problem",
    "TrajectoryProblem": "problem",
    "Geometry": "robots.capaman.model",
    "MassModel": "robots.capaman.model",
    "RigidBody": "robots.capaman.model",
    "Robot": "robots.capaman.model",
    "default_robot": "robots.capaman.model",
    "load_robot": "robots.capaman.model",
    "RestToRest": "trajectory",
    "SplineTrajectory": "trajectory",
    "polynomial_guess": "trajectory",
    "sweep": "studies.sweeps",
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


from .core.version import __version__ as __version__  # noqa: E402

__all__ = [
    "PAPER_WEIGHTS",
    "EnergyMeasure",
    "Geometry",
    "Limits",
    "MassModel",
    "ParapathInputError",
    "PathLimits",
    "RestToRest",
    "Result",
    "RigidBody",
    "Robot",
    "SplineTrajectory",
    "Task",
    "TrajectoryProblem",
    "ball_joint_forces",
    "check_configuration",
    "cycle_summary",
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
    "sweep",
]
