"""Drive model: motor, gearbox and drive electronics of every actuated joint (SI, batched).

:mod:`.drive` holds the model (:class:`ActuatorSet`: joint efforts, speeds and
accelerations to motor states and electrical power; its formulas in its docstring and
``docs/actuators.md``), :mod:`.config` the robot tables it is built from.
"""

from .config import actuators_from_config, robot_actuators, shipped_actuator_config
from .drive import BREAKDOWN_TERMS, ActuatorSet, Regeneration
from .drive import RPM as RPM

__all__ = [
    "BREAKDOWN_TERMS",
    "ActuatorSet",
    "Regeneration",
    "actuators_from_config",
    "robot_actuators",
    "shipped_actuator_config",
]
