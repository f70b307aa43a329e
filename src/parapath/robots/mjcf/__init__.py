"""Bring your own parallel robot: any closed-chain MJCF model (``docs/mjcf.md``).

:class:`MjcfModel` reads an MJCF file (a spanning tree of bodies and joints plus
``equality`` constraints that close the loops) and the names of the actuated joints, and
implements :class:`parapath.robots.base.RobotModel` with MuJoCo: position, velocity and
acceleration closure, inverse dynamics projected onto the actuators, a singularity
measure. CaPaMan and the Delta ship as MJCF files too (``data/capaman.xml``,
``data/delta.xml``, :mod:`.shipped`), for the cross-checks against their closed forms.
"""

from __future__ import annotations

from .ik import euler_zyx_from_matrix
from .model import MjcfModel
from .shipped import CAPAMAN_ACTUATED, DELTA_ACTUATED, shipped_file

__all__ = [
    "CAPAMAN_ACTUATED",
    "DELTA_ACTUATED",
    "MjcfModel",
    "euler_zyx_from_matrix",
    "mjcf_capaman",
    "mjcf_delta",
    "shipped_file",
]


def mjcf_capaman() -> MjcfModel:
    """CaPaMan from the shipped ``data/capaman.xml``."""
    return MjcfModel.from_file(shipped_file("capaman.xml"), CAPAMAN_ACTUATED, "platform")


def mjcf_delta() -> MjcfModel:
    """The Delta robot (rigid forearms) from the shipped ``data/delta.xml``."""
    return MjcfModel.from_file(shipped_file("delta.xml"), DELTA_ACTUATED, "platform")
