"""The robot protocol: what the problem, configs, reporting and CLI need from a robot.

A parallel robot plugs into parapath by implementing :class:`RobotModel`: its actuated and
passive joints with their limits, batched inverse dynamics with an assembly mask and a
singularity measure, the platform pose, inverse kinematics for Cartesian tasks, the
mechanical energy (for the physics checks) and its own config section. The problem layer
(:mod:`parapath.problem`) uses nothing else, so it never imports a robot's modules, as
toppra's constraints take an inverse-dynamics callable. How to add a robot:
``docs/robots.md``.

Optional: ``compiled_kernel()`` returning a :class:`parapath.kernels.CompiledKernel` (or
None), the robot's numba kernel for :meth:`TrajectoryProblem.evaluate`
(``docs/kernels.md``). It is not part of the protocol class, so robots without it (user
robots, MJCF robots) still satisfy ``isinstance(robot, RobotModel)`` and run on numpy.

Array convention of :meth:`RobotModel.motion`: *joint-first* arrays of shape (n, M), one
row per joint and M states, so that a robot's kernel can work on contiguous rows.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..core.errors import ParapathInputError
from .skeleton import Skeleton

__all__ = ["Joint", "JointKind", "RobotModel", "RobotMotion", "check_position_only"]


class JointKind(StrEnum):
    """Kind of a joint coordinate, and so its SI unit."""

    REVOLUTE = "revolute"  #: an angle, rad
    PRISMATIC = "prismatic"  #: a length, m

    @property
    def unit(self) -> str:
        """``"rad"`` or ``"m"``."""
        return "rad" if self is JointKind.REVOLUTE else "m"

    @property
    def display_unit(self) -> str:
        """Unit of configs and tables: ``"deg"`` or ``"mm"``."""
        return "deg" if self is JointKind.REVOLUTE else "mm"

    @property
    def display_factor(self) -> float:
        """SI value times this = display value (rad -> deg, m -> mm)."""
        return 180.0 / np.pi if self is JointKind.REVOLUTE else 1e3


@dataclass(frozen=True)
class Joint:
    """One joint coordinate of a robot.

    Attributes
    ----------
    name : str
        Column name in outputs, e.g. ``"alpha1"`` or ``"s2"``.
    kind : JointKind
    lower, upper : float
        Limits in SI (rad or m).
    label : str
        Human-readable name for figures and messages, e.g. ``"crank 1"``.
    """

    name: str
    kind: JointKind
    lower: float
    upper: float
    label: str = ""

    def __post_init__(self) -> None:
        if not (np.isfinite(self.lower) and np.isfinite(self.upper) and self.lower < self.upper):
            raise ValueError(
                f"joint {self.name}: limits [{self.lower!r}, {self.upper!r}] must be finite "
                "with lower < upper"
            )
        if not self.label:
            object.__setattr__(self, "label", self.name)

    @property
    def unit(self) -> str:
        """SI unit of the coordinate."""
        return self.kind.unit


@dataclass(frozen=True, eq=False)
class RobotMotion:
    """Batched inverse dynamics of M states (joint-first arrays).

    Attributes
    ----------
    tau : ndarray, shape (n, M)
        Actuator efforts (N m for revolute, N for prismatic actuators); NaN where the
        mechanism does not assemble.
    ok : ndarray, shape (M,), bool
        The mechanism assembles (every returned quantity is finite).
    passive : ndarray, shape (n_p, M)
        Passive-joint coordinates (SI), for their limits; (0, M) if the robot has none.
    singularity : ndarray, shape (M,) or None
        A singularity measure in [0, 1] (1 = far from singular, 0 = singular), when asked.
    extra : dict of str to ndarray
        Robot-specific (n, M) arrays, e.g. CaPaMan's torque split ``tau_p``, ``tau_m``.
    """

    tau: np.ndarray
    ok: np.ndarray
    passive: np.ndarray
    singularity: np.ndarray | None = None
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)


@runtime_checkable
class RobotModel(Protocol):
    """What parapath needs from a parallel robot (see ``docs/robots.md``)."""

    #: Registry key (``[robot] kind = "..."`` in configs, ``--robot`` on the CLI).
    kind: str
    #: Display name, e.g. ``"CaPaMan"``.
    name: str

    @property
    def actuated(self) -> tuple[Joint, ...]:
        """The actuated joints, in design-vector order."""
        ...

    @property
    def passive(self) -> tuple[Joint, ...]:
        """Passive joints with limits (may be empty)."""
        ...

    @property
    def joint_group(self) -> str:
        """Name of the actuated-joint limit group in violations (CaPaMan: ``"alpha"``)."""
        ...

    @property
    def passive_group(self) -> str:
        """Name of the passive-joint limit group (CaPaMan: ``"stroke"``)."""
        ...

    def motion(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, *, singularity: bool = False
    ) -> RobotMotion:
        """Inverse dynamics of joint-first states (n, M): q (SI), qd (/s), qdd (/s^2)."""
        ...

    def platform_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Platform-centre position (..., 3), m, and Z-Y-X angles (..., 3), rad, of q (..., n).

        NaN where the mechanism does not assemble.
        """
        ...

    def inverse_kinematics(
        self,
        position: np.ndarray,
        reference: np.ndarray | None = None,
        orientation: np.ndarray | None = None,
    ) -> np.ndarray:
        """Joint coordinates (n,) that put the platform centre at ``position`` (3,), m,
        and, if given, the platform at Z-Y-X angles ``orientation`` (3,), rad.

        The solution nearest ``reference`` (n,) where there are several. Raises
        ``ParapathInputError`` naming the pose if it is unreachable, or if the robot cannot
        prescribe an orientation (CaPaMan and the Delta: their orientation follows from
        the position).
        """
        ...

    def mechanical_energy(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Kinetic plus potential energy (...,), J, of states q, qd (..., n)."""
        ...

    def to_config(self) -> dict[str, Any]:
        """The robot's config section (display units), enough to rebuild it."""
        ...

    def skeleton(self, q: np.ndarray) -> Skeleton:
        """The drawable mechanism (points, links with modelled lengths, base and platform
        polygons, centre) at joint-first states q (n, M), for animations and reports."""
        ...

    # -- for the physics checks (parapath.verification.physics) ---------------------------

    @property
    def check_move(self) -> tuple[np.ndarray, np.ndarray]:
        """A reference rest-to-rest move (start, end), each (n,), inside the workspace."""
        ...

    @property
    def check_region(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint bounds (lo, hi), each (n,), of a box of assembled, non-singular states."""
        ...

    def mujoco_agreement(self, seed: int = 0) -> float:
        """Max |tau - tau_MuJoCo| / peak |tau| of an independent MuJoCo model of the robot
        on the reference move, random states and static states."""
        ...


def check_position_only(robot_name: str, orientation: Any) -> None:
    """Refuse an orientation for a robot whose platform orientation follows from its
    position (3 degrees of freedom: CaPaMan, the Delta); ``None`` passes."""
    if orientation is not None:
        raise ParapathInputError(
            f"the {robot_name} platform's orientation follows from its position: give "
            f"only a position (orientation = {np.asarray(orientation).tolist()!r} refused)"
        )
