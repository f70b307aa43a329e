"""The Delta robot (Clavel's design): model data, kinematics, dynamics and checks.

Three revolute actuators on the base drive upper arms; parallelogram forearms (rod pairs
with ball joints) keep the platform's orientation fixed, so it only translates. Modules:

* :mod:`~parapath.robots.delta.model`: geometry and masses from ``data/delta.toml`` (SI);
* :mod:`~parapath.robots.delta.kinematics`: closed-form inverse and forward kinematics,
  velocity and acceleration kinematics, Jacobians, singularity measure;
* :mod:`~parapath.robots.delta.dynamics`: inverse dynamics by virtual power (rigid or
  lumped forearms), body states and mechanical energy;
* :mod:`~parapath.robots.delta.mujoco_model`: an independent MuJoCo model of the closed
  chain and the torque cross-check;
* :mod:`~parapath.robots.delta.robot`: :class:`DeltaModel`, the Delta behind the robot
  protocol (registry kind ``"delta"``), which the physics checks of
  :mod:`parapath.verification.physics` and the problem layer use;
* :mod:`~parapath.robots.delta.paths`: the standard pick-and-place (Adept) cycle.

Derivations: ``docs/delta.md``.
"""

from .dynamics import body_states, inverse_dynamics, mechanical_energy
from .kinematics import (
    forward_kinematics,
    inverse_kinematics,
    jacobians,
    joint_motion,
    motion_kinematics,
    singularity_measure,
)
from .model import DeltaGeometry, DeltaMasses, DeltaRobot, Forearm, default_delta, load_delta
from .paths import adept_cycle

__all__ = [
    "DeltaGeometry",
    "DeltaMasses",
    "DeltaRobot",
    "Forearm",
    "adept_cycle",
    "body_states",
    "default_delta",
    "forward_kinematics",
    "inverse_dynamics",
    "inverse_kinematics",
    "jacobians",
    "joint_motion",
    "load_delta",
    "mechanical_energy",
    "motion_kinematics",
    "singularity_measure",
]
