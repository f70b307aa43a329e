"""Small, honest robots behind the robot protocol, to test parapath for 2 and 6 joints and
for prismatic actuators without an MJCF model.

* :class:`TwoLinkArm`: a 2R arm in the vertical x-z plane (gravity -z) with point masses at
  the elbow and at the tip. Inverse dynamics tau = sum_i m_i J_i^T (p_ddot_i + g e_z) in
  closed form, mechanical energy from the same point positions: the power balance holds to
  rounding. Tip = "platform centre"; it positions only, so it refuses an orientation.
* :class:`SixSliders`: six prismatic actuators, each moving a point mass m_i along a fixed
  unit direction u_i (tau_i = m_i (q_ddot_i + g u_i . e_z), N). Its "platform pose" is a
  fixed invertible affine map of the six lengths (3 positions, 3 Z-Y-X angles), so that
  inverse kinematics of a full pose (position and orientation) is exact; the three angles
  are its passive joints (revolute, limited to +-30 deg).

Both have a MuJoCo twin (built here from a few MJCF lines) for ``mujoco_agreement``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from parapath.core.errors import ParapathInputError
from parapath.robots.base import Joint, JointKind, RobotMotion
from parapath.robots.skeleton import Link, Skeleton

G = 9.81


def _mujoco_error(xml: str, tau_fn, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> float:
    """max |tau - tau_MuJoCo| / peak |tau| over states (M, n), MuJoCo's mj_inverse."""
    import mujoco

    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    ref = np.empty_like(q)
    for k in range(q.shape[0]):  # a test double: a loop over a few dozen states is fine
        data.qpos[:], data.qvel[:], data.qacc[:] = q[k], qd[k], qdd[k]
        mujoco.mj_inverse(model, data)
        ref[k] = data.qfrc_inverse
    tau = tau_fn(q.T, qd.T, qdd.T).T
    return float(np.max(np.abs(tau - ref)) / np.max(np.abs(tau)))


class TwoLinkArm:
    """A 2R arm (links 0.3 m and 0.25 m, masses 1.0 kg at the elbow, 0.5 kg at the tip)."""

    kind = "fake2r"
    name = "two-link arm"
    joint_group = "q"
    passive_group = "passive"
    lengths = (0.30, 0.25)
    masses = (1.0, 0.5)

    @property
    def actuated(self) -> tuple[Joint, ...]:
        return (
            Joint("q1", JointKind.REVOLUTE, np.radians(-10.0), np.radians(190.0), "shoulder"),
            Joint("q2", JointKind.REVOLUTE, np.radians(10.0), np.radians(170.0), "elbow"),
        )

    @property
    def passive(self) -> tuple[Joint, ...]:
        return ()

    def _points(self, q, qd, qdd):
        """Elbow and tip position, velocity, acceleration (x, z), each (2, 2, M)."""
        l1, l2 = self.lengths
        th = np.stack([q[0], q[0] + q[1]])
        thd = np.stack([qd[0], qd[0] + qd[1]])
        thdd = np.stack([qdd[0], qdd[0] + qdd[1]])
        ln = np.array([l1, l2])[:, None, None]
        c, s = np.cos(th), np.sin(th)
        seg = ln * np.stack([c, s], axis=1)  # (2 segments, 2 coords, M)
        segd = ln * thd[:, None] * np.stack([-s, c], axis=1)
        segdd = ln * (
            thdd[:, None] * np.stack([-s, c], axis=1) - (thd**2)[:, None] * np.stack([c, s], 1)
        )
        return np.cumsum(seg, axis=0), np.cumsum(segd, axis=0), np.cumsum(segdd, axis=0)

    def _tau(self, q, qd, qdd):
        l1, l2 = self.lengths
        _, _, pdd = self._points(q, qd, qdd)
        m = np.array(self.masses)[:, None, None]
        f = m * (pdd + np.array([0.0, G])[None, :, None])  # (2 points, 2, M), N
        th = np.stack([q[0], q[0] + q[1]])
        # Jacobian columns: d p_i / d q1 = sum of segment normals up to i; d p_2 / d q2 =
        # the second segment's normal.
        n1 = l1 * np.stack([-np.sin(th[0]), np.cos(th[0])])
        n2 = l2 * np.stack([-np.sin(th[1]), np.cos(th[1])])
        tau1 = (n1 * f[0]).sum(0) + ((n1 + n2) * f[1]).sum(0)
        tau2 = (n2 * f[1]).sum(0)
        return np.stack([tau1, tau2])

    def motion(self, q, qd, qdd, *, singularity: bool = False) -> RobotMotion:
        q, qd, qdd = (np.asarray(a, dtype=float) for a in (q, qd, qdd))
        tau = self._tau(q, qd, qdd)
        sing = np.abs(np.sin(q[1])) if singularity else None
        return RobotMotion(tau, np.isfinite(tau).all(0), np.zeros((0, q.shape[1])), sing)

    def skeleton(self, q) -> Skeleton:
        """Base, elbow and tip; two rigid links of the modelled lengths."""
        q = np.asarray(q, dtype=float)
        pts, _, _ = self._points(q, np.zeros_like(q), np.zeros_like(q))  # (2, 2, M)
        m = q.shape[1]
        xyz = lambda p: np.stack([p[0], np.zeros(m), p[1]], axis=-1)  # noqa: E731
        points = {"base": np.zeros((m, 3)), "elbow": xyz(pts[0]), "tip": xyz(pts[1])}
        l1, l2 = self.lengths
        links = (Link("upper", "base", "elbow", l1, "arm"), Link("fore", "elbow", "tip", l2))
        return Skeleton(points, links, ("base",), ("tip",), "tip")

    def platform_pose(self, q):
        q = np.asarray(q, dtype=float)
        l1, l2 = self.lengths
        a, b = q[..., 0], q[..., 0] + q[..., 1]
        x = l1 * np.cos(a) + l2 * np.cos(b)
        z = l1 * np.sin(a) + l2 * np.sin(b)
        pos = np.stack([x, np.zeros_like(x), z], axis=-1)
        ang = np.stack([np.zeros_like(x), -b, np.zeros_like(x)], axis=-1)
        return pos, ang

    def inverse_kinematics(self, position, reference=None, orientation=None):
        if orientation is not None:
            raise ParapathInputError(
                f"the {self.name} positions its tip only: it cannot take an orientation"
            )
        x, y, z = np.asarray(position, dtype=float)
        l1, l2 = self.lengths
        c2 = (x * x + z * z - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        if abs(y) > 1e-9 or abs(c2) > 1.0:
            raise ParapathInputError(
                f"position {np.round(np.asarray(position) * 1e3, 3).tolist()} mm is out of reach"
            )
        q2 = np.arccos(c2)  # elbow-up branch, q2 in (0, pi)
        q1 = np.arctan2(z, x) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
        return np.array([q1, q2])

    def mechanical_energy(self, q, qd):
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        shape = q.shape[:-1]
        qq, vv = q.reshape(-1, 2).T, qd.reshape(-1, 2).T
        p, pd, _ = self._points(qq, vv, np.zeros_like(qq))
        m = np.array(self.masses)[:, None]
        e = (0.5 * m * (pd**2).sum(1) + m * G * p[:, 1]).sum(0)
        return e.reshape(shape)

    def to_config(self) -> dict[str, Any]:
        return {"kind": self.kind, "lengths_mm": [1e3 * v for v in self.lengths]}

    @property
    def check_move(self):
        return np.radians([30.0, 60.0]), np.radians([80.0, 100.0])

    @property
    def check_region(self):
        return np.radians([0.0, 30.0]), np.radians([150.0, 150.0])

    def mujoco_agreement(self, seed: int = 0) -> float:
        l1, l2 = self.lengths
        m1, m2 = self.masses
        xml = f"""<mujoco><option gravity="0 0 -{G}"><flag contact="disable"/></option>
          <worldbody><body><joint name="q1" axis="0 -1 0"/>
            <inertial pos="{l1} 0 0" mass="{m1}" diaginertia="1e-12 1e-12 1e-12"/>
            <body pos="{l1} 0 0"><joint name="q2" axis="0 -1 0"/>
              <inertial pos="{l2} 0 0" mass="{m2}" diaginertia="1e-12 1e-12 1e-12"/>
            </body></body></worldbody></mujoco>"""
        rng = np.random.default_rng(seed)
        q = rng.uniform(*self.check_region, (20, 2))
        qd, qdd = rng.normal(0, 2, (20, 2)), rng.normal(0, 10, (20, 2))
        return _mujoco_error(xml, self._tau, q, qd, qdd)


class SixSliders:
    """Six prismatic actuators (point masses 0.8-1.3 kg on tilted slides, 0.35-0.55 m)."""

    kind = "fake6p"
    name = "six sliders"
    joint_group = "s"
    passive_group = "tilt"

    def __init__(self) -> None:
        rng = np.random.default_rng(6)  # a fixed, well-conditioned design
        u = rng.normal(size=(6, 3)) + np.array([0.0, 0.0, 1.5])
        self.directions = u / np.linalg.norm(u, axis=1, keepdims=True)
        self.masses = np.linspace(0.8, 1.3, 6)
        self.home = np.full(6, 0.45)
        # Pose = pose0 + A (q - home): 0.5 m of platform per m of leg, 1.5 rad per m of
        # leg plus a fixed mixing, cond(A) about 3.
        mix = np.eye(6) + 0.3 * rng.uniform(-1, 1, (6, 6))
        self.A = np.diag([0.5, 0.5, 0.5, 1.5, 1.5, 1.5]) @ mix
        self.pose0 = np.array([0.0, 0.0, 0.40, 0.0, 0.0, 0.0])

    @property
    def actuated(self) -> tuple[Joint, ...]:
        return tuple(
            Joint(f"s{k}", JointKind.PRISMATIC, 0.35, 0.55, f"leg {k}") for k in range(1, 7)
        )

    @property
    def passive(self) -> tuple[Joint, ...]:
        lim = np.radians(30.0)
        return tuple(
            Joint(n, JointKind.REVOLUTE, -lim, lim, f"platform {n}")
            for n in ("yaw", "pitch", "roll")
        )

    def _tau(self, q, qd, qdd):
        uz = self.directions[:, 2][:, None]
        return self.masses[:, None] * (qdd + G * uz) + 0.0 * qd

    def _pose(self, q):
        """Pose (..., 6) of q (..., 6): position m, Z-Y-X angles rad."""
        return self.pose0 + (np.asarray(q, dtype=float) - self.home) @ self.A.T

    def motion(self, q, qd, qdd, *, singularity: bool = False) -> RobotMotion:
        q, qd, qdd = (np.asarray(a, dtype=float) for a in (q, qd, qdd))
        tau = self._tau(q, qd, qdd)
        passive = self._pose(q.T).T[3:]
        sing = np.ones(q.shape[1]) if singularity else None
        return RobotMotion(tau, np.isfinite(tau).all(0), passive, sing)

    def skeleton(self, q) -> Skeleton:
        """Six slides from base anchors on a 0.3 m circle; their lengths are the joints."""
        q = np.asarray(q, dtype=float)
        ang = np.linspace(0.0, 2.0 * np.pi, 6, endpoint=False)
        anchors = 0.3 * np.stack([np.cos(ang), np.sin(ang), np.zeros(6)], axis=-1)
        points: dict[str, np.ndarray] = {"centre": self.platform_pose(q.T)[0]}
        links, lengths = [], {}
        for k in range(6):
            points[f"a{k + 1}"] = np.broadcast_to(anchors[k], (q.shape[1], 3))
            points[f"b{k + 1}"] = anchors[k] + q[k][:, None] * self.directions[k]
            links.append(Link(f"s{k + 1}", f"a{k + 1}", f"b{k + 1}", None, "slide"))
            lengths[f"s{k + 1}"] = q[k]
        names = tuple(f"a{k + 1}" for k in range(6)), tuple(f"b{k + 1}" for k in range(6))
        return Skeleton(points, tuple(links), names[0], names[1], "centre", lengths)

    def platform_pose(self, q):
        pose = self._pose(q)
        return pose[..., :3], pose[..., 3:]

    def inverse_kinematics(self, position, reference=None, orientation=None):
        ang = np.zeros(3) if orientation is None else np.asarray(orientation, dtype=float)
        target = np.concatenate([np.asarray(position, dtype=float), ang])
        q = self.home + np.linalg.solve(self.A, target - self.pose0)
        lo, hi = 0.35, 0.55
        if np.any((q < lo) | (q > hi)):
            raise ParapathInputError(
                f"pose {np.round(target, 4).tolist()} needs leg lengths "
                f"{np.round(q * 1e3, 1).tolist()} mm, outside [{lo * 1e3:g}, {hi * 1e3:g}] mm"
            )
        return q

    def mechanical_energy(self, q, qd):
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        uz = self.directions[:, 2]
        return (0.5 * self.masses * qd**2 + self.masses * G * uz * q).sum(-1)

    def to_config(self) -> dict[str, Any]:
        return {"kind": self.kind}

    @property
    def check_move(self):
        return self.home - 0.05, self.home + 0.05

    @property
    def check_region(self):
        return self.home - 0.08, self.home + 0.08

    def mujoco_agreement(self, seed: int = 0) -> float:
        bodies = "".join(
            f'<body><joint type="slide" axis="{" ".join(map(str, u))}"/>'
            f'<inertial pos="0 0 0" mass="{m}" diaginertia="1e-3 1e-3 1e-3"/></body>'
            for u, m in zip(self.directions, self.masses, strict=True)
        )
        xml = f"""<mujoco><option gravity="0 0 -{G}"><flag contact="disable"/></option>
          <worldbody>{bodies}</worldbody></mujoco>"""
        rng = np.random.default_rng(seed)
        q = rng.uniform(*self.check_region, (20, 6))
        qd, qdd = rng.normal(0, 0.2, (20, 6)), rng.normal(0, 2, (20, 6))
        return _mujoco_error(xml, self._tau, q, qd, qdd)
