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

import mujoco
import numpy as np

from ...core.errors import ParapathInputError

__all__ = ["FileActuator", "moment_rows", "read_actuators"]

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
