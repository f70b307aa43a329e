"""The actuators of a robot file (``<actuator>``): transmissions, gear ratios, effort limits.

``actuated = "from-file"`` (the default when the file has actuators) takes one coordinate
per actuator: the joint of a joint transmission, or, for a fixed tendon, its joint of
largest coefficient not already taken. An actuator's length is ``gear * (its joint or tendon
length)``, so its moment on the tree is a constant row ``A_k`` (``gear * coef`` at the
tendon's dofs). On closure-consistent velocities ``v = G qd`` the actuator lengths move as
``A G qd``; parapath needs ``A G`` diagonal (each actuator moves its own coordinate only)
with a constant diagonal ``r`` (the transmission ratio), checked at the audit's poses. Then
the effort at the actuator is ``tau / r`` (``tau`` at the coordinate, N m or N), its power
equals the coordinate's, and ``forcerange`` bounds ``tau`` to ``r * forcerange``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from ...core.errors import ParapathInputError
from .dynamics import passive_solve, positions

if TYPE_CHECKING:
    from .model import MjcfModel

__all__ = ["FileActuator", "coordinate_transmissions", "moment_rows", "read_actuators"]

_TRN_JOINT = int(mujoco.mjtTrn.mjTRN_JOINT)
_TRN_TENDON = int(mujoco.mjtTrn.mjTRN_TENDON)
_WRAP_JOINT = int(mujoco.mjtWrap.mjWRAP_JOINT)
_HINGE_SLIDE = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


@dataclass(frozen=True)
class FileActuator:
    """One ``<actuator>`` of the file and the coordinate it drives."""

    name: str
    joint: str  # the coordinate (a hinge or slide joint)
    transmission: str  # "joint" or "tendon"
    target: str  # the joint or tendon name
    gear: float
    forcerange: tuple[float, float] | None


def _name(m: mujoco.MjModel, obj: mujoco.mjtObj, i: int, prefix: str) -> str:
    return mujoco.mj_id2name(m, obj, i) or f"{prefix}{i}"


def read_actuators(m: mujoco.MjModel, file: str) -> tuple[FileActuator, ...]:
    """The file's actuators with their coordinate joints (see the module)."""
    out: list[FileActuator] = []
    used: set[int] = set()
    for a in range(m.nu):
        name = _name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a, "actuator")
        trn, obj = int(m.actuator_trntype[a]), int(m.actuator_trnid[a, 0])
        gear = float(m.actuator_gear[a, 0])
        fr = (
            (float(m.actuator_forcerange[a, 0]), float(m.actuator_forcerange[a, 1]))
            if m.actuator_forcelimited[a]
            else None
        )
        if trn == _TRN_JOINT and int(m.jnt_type[obj]) in _HINGE_SLIDE:
            joint, target, kind = obj, _name(m, mujoco.mjtObj.mjOBJ_JOINT, obj, "joint"), "joint"
        elif trn == _TRN_TENDON:
            target, kind = _name(m, mujoco.mjtObj.mjOBJ_TENDON, obj, "tendon"), "tendon"
            adr, num = int(m.tendon_adr[obj]), int(m.tendon_num[obj])
            wraps = range(adr, adr + num)
            if any(int(m.wrap_type[w]) != _WRAP_JOINT for w in wraps):
                raise ParapathInputError(
                    f"robot file {file}: actuator {name!r} drives the spatial tendon {target!r}; "
                    "parapath reads joint and fixed-tendon transmissions: name the actuated "
                    "joints instead (actuated = [...])"
                )
            cands = sorted(
                (w for w in wraps if int(m.wrap_objid[w]) not in used),
                key=lambda w: -abs(float(m.wrap_prm[w])),
            )
            if not cands:
                raise ParapathInputError(
                    f"robot file {file}: actuator {name!r}: every joint of tendon {target!r} is "
                    "driven by another actuator; name the actuated joints instead"
                )
            joint = int(m.wrap_objid[cands[0]])
        else:
            raise ParapathInputError(
                f"robot file {file}: actuator {name!r} has a transmission parapath does not "
                "read (only joint and fixed-tendon transmissions); name the actuated joints "
                "instead (actuated = [...])"
            )
        if joint in used:
            raise ParapathInputError(
                f"robot file {file}: actuators drive joint "
                f"{_name(m, mujoco.mjtObj.mjOBJ_JOINT, joint, 'joint')!r} twice; name the "
                "actuated joints instead (actuated = [...])"
            )
        used.add(joint)
        jname = _name(m, mujoco.mjtObj.mjOBJ_JOINT, joint, "joint")
        out.append(FileActuator(name, jname, kind, target, gear, fr))
    return tuple(out)


def moment_rows(m: mujoco.MjModel, acts: tuple[FileActuator, ...]) -> np.ndarray:
    """The constant moment rows A (n, nv) of the actuators: d(length)/dq."""
    out = np.zeros((len(acts), m.nv))
    for k, a in enumerate(acts):
        if a.transmission == "joint":
            j = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, a.target))
            out[k, m.jnt_dofadr[j]] = a.gear
        else:
            t = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, a.target))
            for w in range(m.tendon_adr[t], m.tendon_adr[t] + m.tendon_num[t]):
                out[k, m.jnt_dofadr[m.wrap_objid[w]]] += a.gear * float(m.wrap_prm[w])
    return out


def coordinate_transmissions(
    robot: MjcfModel,
) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray] | None]:
    """Transmission ratios r (n,) of the robot's file actuators (ones for named joints) and
    the effort limits at the coordinates (forcerange x r; for named joints the joints'
    ``actuatorfrcrange``, a URDF's effort limit), or None.

    The ratios are ``A G`` at the home pose and five poses along the check region's
    diagonal; an actuator that moves another coordinate, or with a ratio that changes with
    the pose, is refused.
    """
    lay = robot._layout
    m, n = lay.model, robot.n
    if not robot.file_actuators:
        ids = [robot._joint_id(j.name) for j in robot.actuated]
        if all(m.jnt_actfrclimited[j] for j in ids):
            lim = np.array([m.jnt_actfrcrange[j] for j in ids], dtype=float)
            return np.ones(n), (lim[:, 0].copy(), lim[:, 1].copy())
        return np.ones(n), None
    rows = moment_rows(m, robot.file_actuators)
    lo, hi = robot.check_region
    qa = lo + np.linspace(0.0, 1.0, 5)[:, None] * (hi - lo)
    home = robot._home_state
    b = positions(lay, robot._pool, np.vstack([home.qpos[lay.aqpos], qa]))
    gp = passive_solve(lay, b, -b.jac[:, :, lay.adof], None, home.n_internal)
    g = np.zeros((gp.shape[0], m.nv, n))
    g[:, lay.adof] = np.eye(n)
    g[:, lay.pdof] = gp
    ag = np.einsum("kv,mva->mka", rows, g)[b.ok]
    ratio = ag[0].diagonal().copy()
    off = ag - ratio[None, :, None] * np.eye(n)
    scale = float(np.abs(ratio).max(initial=0.0))
    for k, a in enumerate(robot.file_actuators):
        if not abs(ratio[k]) > 1e-9 * scale or float(np.abs(off[:, k]).max()) > 1e-9 * scale:
            moved = [
                robot.actuated[j].name
                for j in range(n)
                if np.abs(ag[:, k, j]).max() > 1e-9 * scale
            ]
            raise ParapathInputError(
                f"robot file {robot.file.name}: actuator {a.name!r} ({a.transmission} "
                f"{a.target!r}) moves the coordinates {moved}, not {a.joint!r} alone, or with "
                "a ratio that changes with the pose; parapath needs one coordinate per "
                "actuator: name the actuated joints instead (actuated = [...])"
            )
    if not all(a.forcerange for a in robot.file_actuators):
        return ratio, None
    fr = np.array([a.forcerange for a in robot.file_actuators], dtype=float) * ratio[:, None]
    return ratio, (fr.min(axis=1), fr.max(axis=1))
