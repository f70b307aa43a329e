"""The Delta robot behind the robot protocol (:class:`parapath.robots.base.RobotModel`).

:class:`DeltaModel` adapts the closed-form model of this package (kinematics, virtual-power
dynamics with rigid or lumped forearms, the MuJoCo cross-check) to what the problem layer,
configs, reporting and the checks use.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ...core.chunks import run_chunked
from ...core.errors import ParapathInputError
from ..base import Joint, JointKind, RobotMotion, check_position_only
from ..skeleton import Link, Skeleton
from . import _kernel
from .dynamics import ForearmModel, mechanical_energy
from .kinematics import forward_kinematics, inverse_kinematics, singularity_measure

if TYPE_CHECKING:
    from ...kernels import CompiledKernel
from .model import DeltaRobot, default_delta, delta_to_config

__all__ = ["DeltaModel", "default_delta_model"]


@dataclass(frozen=True, eq=False)
class DeltaModel:
    """A Delta robot as a :class:`~parapath.robots.base.RobotModel`.

    Parameters
    ----------
    data : DeltaRobot
        Geometry, masses and gravity (``robots/delta/data/delta.toml``).
    forearm_model : {"rigid", "lumped"}
        Forearm rods as rigid bodies (exact, default) or as point masses at the elbow and
        the platform (``docs/delta.md``, section 4).
    """

    data: DeltaRobot
    forearm_model: ForearmModel = "rigid"
    kind = "delta"
    name = "Delta"
    joint_group = "theta"
    passive_group = "passive"

    def __post_init__(self) -> None:
        if not isinstance(self.data, DeltaRobot):
            raise TypeError(f"DeltaModel needs a DeltaRobot, got {self.data!r}")
        if self.forearm_model not in ("rigid", "lumped"):
            raise ParapathInputError(
                f"forearm_model = {self.forearm_model!r} is not known; use 'rigid' or 'lumped'"
            )
        object.__setattr__(self, "_c", _kernel.constants(self.data))

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, DeltaModel)
            and other.data == self.data
            and other.forearm_model == self.forearm_model
        )

    __hash__ = None  # type: ignore[assignment]

    @property
    def actuated(self) -> tuple[Joint, ...]:
        """The three arm angles theta1..3 (rad; 0 = horizontal, positive downwards)."""
        g = self.data.geometry
        return tuple(
            Joint(f"theta{k}", JointKind.REVOLUTE, g.theta_min, g.theta_max, f"arm {k}")
            for k in (1, 2, 3)
        )

    @property
    def passive(self) -> tuple[Joint, ...]:
        """No passive-joint limits are modelled (ball joints assumed unrestricted)."""
        return ()

    def motion(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, *, singularity: bool = False
    ) -> RobotMotion:
        """Inverse dynamics of (3, M) states by the closed-form kernel."""
        c = self._c  # type: ignore[attr-defined]
        rigid = self.forearm_model == "rigid"
        raw = run_chunked(
            lambda a, ad, add: _kernel.dynamics_chunk(c, a, ad, add, rigid, True), q, qd, qdd
        )
        tau = raw["tau"]
        ok = np.isfinite(tau).all(axis=0) & np.isfinite(raw["p"]).all(axis=0)
        sing = None
        if singularity:
            with np.errstate(all="ignore"):
                sing = np.nan_to_num(
                    singularity_measure(self.data.geometry, np.ascontiguousarray(q.T)), nan=0.0
                )
        return RobotMotion(
            tau=tau,
            ok=ok,
            passive=np.zeros((0, q.shape[-1])),
            singularity=sing,
            extra={"tau_arm": raw["tau_arm"], "tau_fore": raw["tau_fore"]},
        )

    def compiled_kernel(self) -> CompiledKernel | None:
        """The numba kernel of this Delta (``docs/kernels.md``); None without numba."""
        from ._compiled import delta_kernel

        return delta_kernel(self._c, self.forearm_model == "rigid")  # type: ignore[attr-defined]

    def platform_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Platform centre (..., 3), m; the platform only translates (angles 0)."""
        pose = forward_kinematics(self.data.geometry, q)
        return pose.position, np.zeros_like(pose.position)

    def inverse_kinematics(
        self,
        position: np.ndarray,
        reference: np.ndarray | None = None,
        orientation: np.ndarray | None = None,
    ) -> np.ndarray:
        """The elbow-out solution (unique within the working mode); ``reference`` unused.

        ``orientation`` must be None: the platform's orientation follows from its position
        (3 degrees of freedom).
        """
        check_position_only(self.name, orientation)
        p = np.asarray(position, dtype=float)
        ik = inverse_kinematics(self.data.geometry, p)
        if not bool(np.all(ik.valid)):
            raise ParapathInputError(
                f"platform position {np.round(p * 1e3, 3).tolist()} mm is out of the Delta's "
                "reach; choose a point inside the workspace"
            )
        if not bool(np.all(ik.within_limits)):
            g = self.data.geometry
            raise ParapathInputError(
                f"platform position {np.round(p * 1e3, 3).tolist()} mm needs arm angles "
                f"{np.round(np.degrees(ik.theta), 3).tolist()} deg, outside "
                f"[{np.degrees(g.theta_min):g}, {np.degrees(g.theta_max):g}] deg"
            )
        return np.asarray(ik.theta, dtype=float)

    def mechanical_energy(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Kinetic plus potential energy from the body states, J."""
        return mechanical_energy(self.data, q, qd, forearm_model=self.forearm_model).total

    def skeleton(self, q: np.ndarray) -> Skeleton:
        """The drawable mechanism at joint-first states q (3, M), rad (``docs/robots.md``).

        Per leg k = 1..3: the upper arm ``A{k}-E{k}`` (L) from the shoulder to the elbow,
        the forearm parallelogram (``docs/delta.md``): two rods ``E{k}a-W{k}a`` and
        ``E{k}b-W{k}b`` (l) a rod spacing apart along the shoulder axis t_k, closed by the
        elbow bar ``E{k}a-E{k}b`` and the wrist bar ``W{k}a-W{k}b``; the base triangle of
        the shoulders, the platform hexagon of the wrist ends and its centre ``P``.
        """
        g = self.data.geometry
        q = np.asarray(q, dtype=float)
        if q.ndim != 2 or q.shape[0] != 3:
            raise ParapathInputError(f"q has shape {q.shape}; it must be (3, M): arm angles")
        pose = forward_kinematics(g, q.T)
        valid = pose.valid[:, None, None]
        elbows = pose.elbows  # (M, 3 legs, xyz)
        wrists = np.where(valid, pose.wrists, np.nan)
        half = 0.5 * g.rod_spacing * g.tangential  # (3 legs, xyz)
        w = g.rod_spacing
        pts: dict[str, np.ndarray] = {"P": pose.position}
        links: list[Link] = []
        for k in range(3):
            n = k + 1
            pts.update(
                {
                    f"A{n}": np.broadcast_to(g.shoulders[k], elbows[:, k].shape),
                    f"E{n}": elbows[:, k],
                    f"E{n}a": elbows[:, k] - half[k],
                    f"E{n}b": elbows[:, k] + half[k],
                    f"W{n}a": wrists[:, k] - half[k],
                    f"W{n}b": wrists[:, k] + half[k],
                }
            )
            links += [
                Link(f"arm{n}", f"A{n}", f"E{n}", g.upper_arm, "arm"),
                Link(f"elbow{n}", f"E{n}a", f"E{n}b", w, "elbow"),
                Link(f"rod{n}a", f"E{n}a", f"W{n}a", g.forearm, "forearm"),
                Link(f"rod{n}b", f"E{n}b", f"W{n}b", g.forearm, "forearm"),
                Link(f"wrist{n}", f"W{n}a", f"W{n}b", w, "platform"),
            ]
        return Skeleton(
            points=pts,
            links=tuple(links),
            base=("A1", "A2", "A3"),
            platform=("W1a", "W1b", "W2a", "W2b", "W3a", "W3b"),
            centre="P",
        )

    def to_config(self) -> dict[str, Any]:
        """The ``delta.toml`` layout (mm, deg) and ``forearm_model``: what
        ``robot_model("delta", ...)`` rebuilds this robot from."""
        return {**delta_to_config(self.data), "forearm_model": self.forearm_model}

    @property
    def check_move(self) -> tuple[np.ndarray, np.ndarray]:
        """A 150 mm drop with 300 mm of horizontal travel (a potential-energy change for
        the net-work check), platform (-200, 100, -950) -> (100, -50, -1100) mm."""
        return (
            self.inverse_kinematics(np.array([-0.20, 0.10, -0.95])),
            self.inverse_kinematics(np.array([0.10, -0.05, -1.10])),
        )

    @property
    def check_region(self) -> tuple[np.ndarray, np.ndarray]:
        """Arm angles in [0, 40] deg: every such state assembles (tested)."""
        return np.full(3, np.radians(0.0)), np.full(3, np.radians(40.0))

    def mujoco_agreement(self, seed: int = 0) -> float:
        """The independent MuJoCo model of :mod:`.mujoco_model` (rigid forearms)."""
        from .mujoco_model import verify_delta_against_mujoco

        rep = verify_delta_against_mujoco(self.data, seed=seed)
        return float(max(rep.cycle_error, rep.random_error, rep.static_error))


def default_delta_model() -> DeltaModel:
    """The shipped Delta (IRB 360-1/1600 geometry, estimated masses)."""
    return DeltaModel(default_delta())
