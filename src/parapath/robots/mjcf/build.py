"""parapath's MuJoCo model of a robot file: MJCF or URDF, locked joints and loop closures.

The file is read by MuJoCo itself (``mujoco.MjSpec.from_file``: MJCF, or URDF through
MuJoCo's own URDF import) and edited as a spec before it is compiled:

* ``lock``: the named passive joints are deleted, which welds each child body to its parent
  at the pose the file writes it in, the joint's reference position (``ref``, qpos0); the
  keyframes lose the locked coordinates;
* ``closures`` (URDF, or an MJCF tree without its loops): one equality constraint per entry
  between two frames (bodies; a URDF link is a body), on sites added at the frames' origins:
  ``ball`` a ``connect`` (the origins coincide), ``weld`` a ``weld`` (the frames coincide),
  ``revolute`` two ``connect`` (the origins and points on the frames' z axes coincide:
  rotation about the common z axis stays free).

URDF links joined by fixed joints are kept as bodies (``fusestatic`` off) so that a closure
can name a frame link; massless frame links carry no joint and need no inertia.
"""

from __future__ import annotations

import enum
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from ...core.errors import ParapathInputError

__all__ = [
    "Closure",
    "ClosureType",
    "build_model",
    "default_platform",
    "read_closures",
    "read_lock",
]

_CONNECT = int(mujoco.mjtEq.mjEQ_CONNECT)
_WELD = int(mujoco.mjtEq.mjEQ_WELD)
_OBJ_SITE = int(mujoco.mjtObj.mjOBJ_SITE)


class ClosureType(enum.Enum):
    """How the two frames of a loop closure are joined."""

    BALL = "ball"
    REVOLUTE = "revolute"
    WELD = "weld"


@dataclass(frozen=True)
class Closure:
    """A loop closure between two frames (body names) of the file."""

    frames: tuple[str, str]
    type: ClosureType

    def to_config(self) -> dict[str, Any]:
        """``{"frames": [a, b], "type": "ball" | "revolute" | "weld"}``."""
        return {"frames": list(self.frames), "type": self.type.value}


#: Distance (times the model's extent) of the second point of a revolute closure along z.
_AXIS_POINT = 0.1


def read_closures(value: Any) -> tuple[Closure, ...]:
    """``closures = [{frames = ["a", "b"], type = "ball"}, ...]`` of a config, checked."""
    if value is None:
        return ()
    if not isinstance(value, list | tuple):
        raise ParapathInputError(
            f"robot 'closures' = {value!r} must be a list of tables "
            '{ frames = ["a", "b"], type = "ball" | "revolute" | "weld" }'
        )
    out = []
    kinds = ", ".join(t.value for t in ClosureType)
    for k, item in enumerate(value):
        where = f"robot 'closures[{k}]'"
        if isinstance(item, Closure):
            out.append(item)
            continue
        if not isinstance(item, Mapping) or set(item) - {"frames", "type"}:
            raise ParapathInputError(
                f"{where} = {item!r} must be a table with keys 'frames' and 'type'"
            )
        frames = item.get("frames")
        if (
            not isinstance(frames, list | tuple)
            or len(frames) != 2
            or not all(isinstance(f, str) for f in frames)
            or frames[0] == frames[1]
        ):
            raise ParapathInputError(
                f"{where}: frames = {frames!r} must be two different frame (link or body) names"
            )
        kind = item.get("type", "ball")
        if kind not in {t.value for t in ClosureType}:
            raise ParapathInputError(f"{where}: type = {kind!r} is not one of: {kinds}")
        out.append(Closure((frames[0], frames[1]), ClosureType(kind)))
    return tuple(out)


def read_lock(value: Any) -> tuple[str, ...]:
    """``lock = ["joint", ...]`` of a config, checked (names only)."""
    if value is None:
        return ()
    if (
        isinstance(value, str)
        or not isinstance(value, list | tuple)
        or not all(isinstance(v, str) for v in value)
    ):
        raise ParapathInputError(f"robot 'lock' = {value!r} must be a list of joint names")
    if len(set(value)) != len(value):
        raise ParapathInputError(f"robot 'lock' = {list(value)!r} names a joint twice")
    return tuple(value)


def _compile(spec: Any, file: Path) -> Any:
    try:
        return spec.compile()
    except ValueError as exc:
        msg = " ".join(str(exc).split())
        raise ParapathInputError(f"robot file {file}: MuJoCo cannot compile it: {msg}") from None


def _lock(spec: Any, names: Sequence[str], actuated: Sequence[str], file: Path) -> None:
    """Delete the named joints from the spec and their coordinates from its keyframes."""
    model = _compile(spec, file)
    joints = [
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or "" for j in range(model.njnt)
    ]
    drop: list[int] = []
    for name in names:
        if name not in joints:
            raise ParapathInputError(
                f"robot file {file.name}: lock names {name!r}, which is not a joint of the file; "
                f"joints: {', '.join(j for j in joints if j)}"
            )
        if name in actuated:
            raise ParapathInputError(
                f"robot file {file.name}: lock names {name!r}, an actuated joint; lock passive "
                "joints only"
            )
        j = joints.index(name)
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            raise ParapathInputError(
                f"robot file {file.name}: lock names the free joint {name!r}; fix the base in the "
                "file instead (remove the free joint)"
            )
        adr = int(model.jnt_qposadr[j])
        width = {int(mujoco.mjtJoint.mjJNT_BALL): 4}.get(int(model.jnt_type[j]), 1)
        drop.extend(range(adr, adr + width))
    for key in spec.keys:
        qpos = np.asarray(key.qpos, dtype=float)
        if qpos.size == model.nq:
            key.qpos = np.delete(qpos, drop)
    for name in names:
        spec.delete(spec.joint(name))


def _closures(spec: Any, closures: Sequence[Closure], file: Path) -> None:
    """Sites at the two frames' origins and the equality constraints between them."""
    model = _compile(spec, file)
    extent = float(model.stat.extent) if model.stat.extent > 0 else 1.0
    bodies = {b.name for b in spec.bodies}
    for k, c in enumerate(closures):
        for f in c.frames:
            if f not in bodies:
                near = ", ".join(sorted(b for b in bodies if b and b != "world"))
                raise ParapathInputError(
                    f"robot file {file.name}: closure frame {f!r} is not a link (body) of the "
                    f"file; links: {near}"
                )
        offsets = [np.zeros(3)]
        if c.type is ClosureType.REVOLUTE:
            offsets.append(np.array([0.0, 0.0, _AXIS_POINT * extent]))
        for i, off in enumerate(offsets):
            names = []
            for side, f in zip("ab", c.frames, strict=True):
                site = spec.body(f).add_site()
                site.name = f"parapath_closure{k}_{i}{side}"
                site.pos = off
                names.append(site.name)
            eq = spec.add_equality()
            eq.name = f"parapath_closure{k}" + (f"_{i}" if len(offsets) > 1 else "")
            eq.type = (
                mujoco.mjtEq.mjEQ_WELD if c.type is ClosureType.WELD else mujoco.mjtEq.mjEQ_CONNECT
            )
            eq.objtype = mujoco.mjtObj.mjOBJ_SITE
            eq.name1, eq.name2 = names


def build_model(
    path: str | os.PathLike[str],
    *,
    urdf: bool = False,
    lock: Sequence[str] = (),
    closures: Sequence[Closure] = (),
    actuated: Sequence[str] = (),
) -> Any:
    """The compiled ``mujoco.MjModel`` of a robot file with its locks and closures.

    Parameters
    ----------
    path : path-like
        An MJCF or (``urdf=True``) URDF file; an existing file (checked by the caller).
    lock : sequence of str
        Passive joints to lock at their reference positions.
    closures : sequence of Closure
        Loop closures to add.
    actuated : sequence of str
        The actuated joint names (a lock may not name one).
    """
    file = Path(path)
    kind = "URDF" if urdf else "MJCF"
    try:
        spec = mujoco.MjSpec.from_file(str(file))
    except ValueError as exc:
        msg = " ".join(str(exc).split())
        raise ParapathInputError(f"{kind} file {file}: MuJoCo cannot load it: {msg}") from None
    if urdf:
        spec.compiler.fusestatic = False  # keep the frame links a closure may name
    if lock:
        _lock(spec, lock, actuated, file)
    if closures:
        _closures(spec, closures, file)
    return _compile(spec, file)


def _closure_bodies(m: Any) -> list[int]:
    """Bodies (ids) that the file's active connect and weld equalities join (site
    equalities: the sites' bodies), the world excluded."""
    out = []
    for e in range(m.neq):
        if int(m.eq_type[e]) not in (_CONNECT, _WELD) or not m.eq_active0[e]:
            continue
        for o in (int(m.eq_obj1id[e]), int(m.eq_obj2id[e])):
            b = int(m.site_bodyid[o]) if int(m.eq_objtype[e]) == _OBJ_SITE else o
            if b > 0:
                out.append(b)
    return out


def default_platform(m: Any) -> tuple[int, str]:
    """The platform body of a file with no body named ``platform``, and why it was chosen.

    Of the bodies the loop closures join, the one deepest in the tree (most bodies between
    it and the world); ties go to the one carrying the largest subtree mass (it holds the
    end effector), then to the first in the file. A file with no connect or weld closure:
    its last body.
    """
    cands = sorted(set(_closure_bodies(m)))
    if not cands:
        return m.nbody - 1, "the file's last body (no connect or weld closure names a body)"

    def depth(b: int) -> int:
        k = 0
        while b > 0:
            b, k = int(m.body_parentid[b]), k + 1
        return k

    best = max(cands, key=lambda b: (depth(b), float(m.body_subtreemass[b]), -b))
    return best, (
        f"the body deepest in the tree ({depth(best)} bodies from the world) of those the loop "
        "closures join, with the largest mass below it"
    )
