"""CaPaMan, the Cassino Parallel Manipulator, behind the robot protocol.

:class:`CapamanModel` adapts the closed-form model (geometry and masses in
:mod:`.model`, the kernel in :mod:`._kernel`, :mod:`.kinematics`, :mod:`.dynamics`, the
MuJoCo verification in :mod:`.mujoco_model`, data in ``data/capaman.toml``) to
:class:`parapath.robots.base.RobotModel`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ...core import chunks as _chunks
from ...core.errors import ParapathInputError
from ..base import Joint, JointKind, RobotMotion, check_position_only
from ..skeleton import Link, Skeleton
from . import _kernel
from .dynamics import mechanical_energy
from .inverse_kinematics import inverse_kinematics_position
from .kinematics import forward_kinematics

if TYPE_CHECKING:
    from ...kernels import CompiledKernel
from .model import (
    PAPER_ALPHA_END,
    PAPER_ALPHA_START,
    Geometry,
    Robot,
    default_robot,
    robot_to_config,
)

__all__ = ["CapamanModel", "default_capaman"]


@dataclass(frozen=True, eq=False)
class CapamanModel:
    """CaPaMan as a :class:`~parapath.robots.base.RobotModel`.

    Parameters
    ----------
    data : parapath.robots.capaman.model.Robot
        Geometry, mass properties and gravity (``parapath/robots/capaman/data/capaman.toml``).
    """

    data: Robot
    kind = "capaman"
    name = "CaPaMan"

    def __post_init__(self) -> None:
        if not isinstance(self.data, Robot):
            raise TypeError(f"CapamanModel needs a robots.capaman.model.Robot, got {self.data!r}")
        object.__setattr__(self, "_c", _kernel.geometry_constants(self.data.geometry))
        object.__setattr__(self, "_m", _kernel.mass_constants(self.data))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, CapamanModel) and other.data == self.data

    __hash__ = None  # type: ignore[assignment]

    @property
    def geometry(self) -> Geometry:
        """CaPaMan's kinematic dimensions (for CaPaMan-specific code)."""
        return self.data.geometry

    @property
    def actuated(self) -> tuple[Joint, ...]:
        """The three cranks alpha1..3 (rad)."""
        g = self.data.geometry
        return tuple(
            Joint(f"alpha{k}", JointKind.REVOLUTE, g.alpha_min, g.alpha_max, f"crank {k}")
            for k in (1, 2, 3)
        )

    @property
    def passive(self) -> tuple[Joint, ...]:
        """The three prismatic strokes s1..3 (m)."""
        g = self.data.geometry
        return tuple(
            Joint(f"s{k}", JointKind.PRISMATIC, g.stroke_min, g.stroke_max, f"stroke {k}")
            for k in (1, 2, 3)
        )

    joint_group = "alpha"
    passive_group = "stroke"

    def motion(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, *, singularity: bool = False
    ) -> RobotMotion:
        """Closed-form inverse dynamics of (3, M) states (see ``docs/dynamics.md``)."""
        c, m = self._c, self._m  # type: ignore[attr-defined]
        raw = _chunks.run_chunked(
            lambda u, v, w: _kernel.motion_chunk(c, u, v, w, mass=m, singularity=singularity),
            q,
            qd,
            qdd,
        )
        tau, stroke = raw["tau"], raw["stroke"]
        ok = np.isfinite(tau).all(axis=0) & np.isfinite(stroke).all(axis=0)
        return RobotMotion(
            tau=tau,
            ok=ok,
            passive=stroke,
            singularity=raw.get("det_ratio") if singularity else None,
            extra={"tau_p": raw["tau_p"], "tau_m": raw["tau_m"]},
        )

    def compiled_kernel(self) -> CompiledKernel | None:
        """The numba kernel of this CaPaMan (``docs/kernels.md``); None without numba."""
        from ._compiled import capaman_kernel

        return capaman_kernel(self._c, self._m)  # type: ignore[attr-defined]

    def platform_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Platform centre (..., 3), m, and yaw, pitch, roll (..., 3), rad."""
        pose = forward_kinematics(self.data.geometry, q)
        return pose.position, pose.euler_zyx

    def inverse_kinematics(
        self,
        position: np.ndarray,
        reference: np.ndarray | None = None,
        orientation: np.ndarray | None = None,
    ) -> np.ndarray:
        """The crank angles nearest ``reference`` that place the platform centre.

        ``orientation`` must be None: the platform's orientation follows from its position
        (3 degrees of freedom).
        """
        check_position_only(self.name, orientation)
        sol = inverse_kinematics_position(self.data.geometry, position, reference=reference)
        return np.asarray(sol.alpha[0], dtype=float)

    def mechanical_energy(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Kinetic plus potential energy from the body states, J."""
        return mechanical_energy(self.data, q, qd).total

    def skeleton(self, q: np.ndarray) -> Skeleton:
        """The drawable mechanism at joint-first states q (3, M), rad (``docs/robots.md``).

        Per leg k = 1..3 (``docs/kinematics.md``, section 1): the frame link ``A{k}-D{k}``
        (a) on the base, the crank ``A{k}-B{k}`` (b), the follower ``D{k}-C{k}`` (d), the
        coupler ``B{k}-C{k}`` (c), the prismatic stroke from the coupler midpoint ``M{k}``
        to the slider ``S{k}`` (length |s_k|), the connecting bar ``S{k}-H{k}`` (h); the
        platform triangle ``H1 H2 H3`` (sides sqrt(3) r_p) and its centre ``H``.
        """
        g = self.data.geometry
        q = np.asarray(q, dtype=float)
        if q.ndim != 2 or q.shape[0] != 3:
            raise ParapathInputError(f"q has shape {q.shape}; it must be (3, M): crank angles")
        pose = forward_kinematics(g, q.T)
        a, b = g.frame_link, g.crank
        rad, tan = g.radial, g.tangential  # (3 legs, xyz)
        ez = np.array([0.0, 0.0, 1.0])
        mid = g.base_radius * rad  # O_k
        ca, sa = np.cos(q.T)[..., None], np.sin(q.T)[..., None]  # (M, 3, 1)
        u = ca * tan + sa * ez  # crank direction u_k, (M, 3, 3)
        stroke = pose.stroke  # (M, 3)
        pts: dict[str, np.ndarray] = {}
        links: list[Link] = []
        var: dict[str, np.ndarray] = {}
        for k in range(3):
            n = k + 1
            pa = mid[k] - 0.5 * a * tan[k]
            pd = mid[k] + 0.5 * a * tan[k]
            pm = mid[k] + b * u[:, k]
            ps = pm + stroke[:, k, None] * rad[k]
            pts.update(
                {
                    f"A{n}": np.broadcast_to(pa, pm.shape),
                    f"D{n}": np.broadcast_to(pd, pm.shape),
                    f"B{n}": pa + b * u[:, k],
                    f"C{n}": pd + b * u[:, k],
                    f"M{n}": pm,
                    f"S{n}": ps,
                    f"H{n}": pose.joints[:, k],
                }
            )
            links += [
                Link(f"frame{n}", f"A{n}", f"D{n}", g.frame_link, "frame"),
                Link(f"crank{n}", f"A{n}", f"B{n}", g.crank, "crank"),
                Link(f"follower{n}", f"D{n}", f"C{n}", g.follower, "follower"),
                Link(f"coupler{n}", f"B{n}", f"C{n}", g.coupler, "coupler"),
                Link(f"stroke{n}", f"M{n}", f"S{n}", None, "stroke"),
                Link(f"bar{n}", f"S{n}", f"H{n}", g.bar, "bar"),
            ]
            var[f"stroke{n}"] = np.abs(stroke[:, k])
        side = float(np.sqrt(3.0) * g.platform_radius)
        links += [
            Link(f"platform{i + 1}{j + 1}", f"H{i + 1}", f"H{j + 1}", side, "platform")
            for i, j in ((0, 1), (1, 2), (2, 0))
        ]
        pts["H"] = pose.position
        return Skeleton(
            points=pts,
            links=tuple(links),
            base=("A1", "D1", "A2", "D2", "A3", "D3"),
            platform=("H1", "H2", "H3"),
            centre="H",
            variable_lengths=var,
        )

    def to_config(self) -> dict[str, Any]:
        """The ``capaman.toml`` layout (mm, deg)."""
        return robot_to_config(self.data)

    @property
    def check_move(self) -> tuple[np.ndarray, np.ndarray]:
        """The paper's example move, (60, 50, 80) -> (90, 120, 100) deg."""
        return PAPER_ALPHA_START.copy(), PAPER_ALPHA_END.copy()

    @property
    def check_region(self) -> tuple[np.ndarray, np.ndarray]:
        """Crank angles in [55, 125] deg (every such state assembles, paper-notes 2)."""
        return np.full(3, np.radians(55.0)), np.full(3, np.radians(125.0))

    def mujoco_agreement(self, seed: int = 0) -> float:
        """The MuJoCo closed-chain model of :mod:`parapath.robots.capaman.mujoco_model`."""
        from .mujoco_model import verify_against_mujoco

        rep = verify_against_mujoco(self.data, seed=seed)
        return float(max(rep.path_error, rep.random_error, rep.gravity_error))


def default_capaman() -> CapamanModel:
    """CaPaMan with the shipped data (Table 1 and the documented mass estimates)."""
    return CapamanModel(default_robot())
