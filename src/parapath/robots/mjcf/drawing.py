"""What an MJCF robot draws: joint anchors, closure points and the links between them."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from ...core.errors import ParapathInputError
from ..skeleton import Link, Skeleton

if TYPE_CHECKING:
    from .model import MjcfModel

__all__ = ["skeleton"]

_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)
_FREE = int(mujoco.mjtJoint.mjJNT_FREE)
_OBJ_SITE = int(mujoco.mjtObj.mjOBJ_SITE)
_CONNECT = int(mujoco.mjtEq.mjEQ_CONNECT)
_WELD = int(mujoco.mjtEq.mjEQ_WELD)


def skeleton(robot: MjcfModel, q: np.ndarray) -> Skeleton:
    """The drawable mechanism at states q (n, M): joint anchors of the bodies and the
    closure points (sites of connect and weld equalities, anchors of body connects); links
    parent anchor -> child anchor and anchor -> its closure points."""
    m = robot.model
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[0] != robot.n:
        raise ParapathInputError(f"skeleton takes q of shape ({robot.n}, M), got {q.shape}")
    count = q.shape[1]
    topo = _topology(robot)
    pts = {name: np.full((count, 3), np.nan) for name in topo.points}
    var = {k.name: np.full(count, np.nan) for k in topo.links if k.length is None}

    def one(work: Any, i: int) -> None:
        if not robot._assemble(work, q[:, i]):
            return
        d = work.data
        for name, where in topo.points.items():
            pts[name][i] = _point(d, where)
        for k in topo.links:
            if k.length is None:
                if k.name in topo.slides:
                    j, p0, axis, anchor = topo.slides[k.name]
                    s = d.qpos[m.jnt_qposadr[j]]
                    var[k.name][i] = float(np.linalg.norm(p0 + axis * s - anchor))
                else:  # several joints in the body: the drawn length
                    var[k.name][i] = float(np.linalg.norm(pts[k.b][i] - pts[k.a][i]))

    robot._map(one, count)
    return Skeleton(
        points=pts,
        links=tuple(topo.links),
        base=topo.base,
        platform=topo.platform,
        centre=topo.centre,
        variable_lengths=var,
    )


#: Where a drawn point is: ("joint", joint id) its anchor, ("site", site id), ("body",
#: body id) the body origin, or ("point", body id, local offset (3,), m).
_Where = tuple[Any, ...]


def _point(d: Any, where: _Where) -> np.ndarray:
    kind, idx = where[0], where[1]
    if kind == "joint":
        return np.array(d.xanchor[idx])
    if kind == "site":
        return np.array(d.site_xpos[idx])
    if kind == "point":
        return np.array(d.xpos[idx] + d.xmat[idx].reshape(3, 3) @ where[2])
    return np.array(d.xpos[idx])


@dataclass
class _Topology:
    """Points, links and slide formulas of :func:`skeleton` (from the home pose)."""

    points: dict[str, _Where] = field(default_factory=dict)
    links: list[Link] = field(default_factory=list)
    slides: dict[str, tuple[int, np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=dict)
    base: tuple[str, ...] = ()
    platform: tuple[str, ...] = ()
    centre: str = "platform_centre"


def _bname(m: Any, b: int) -> str:
    return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"


def _anchor(m: Any, topo: _Topology, b: int) -> str:
    """The drawn point of body b (its joint's anchor, or its origin), added once."""
    name = _bname(m, b)
    if name not in topo.points:
        jnts = range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b])
        if b == 0 or any(m.jnt_type[j] == _SLIDE for j in jnts):
            # a slide's xanchor stays in the parent: draw the body origin
            topo.points[name] = ("body", b)
        elif m.body_jntnum[b] > 0:
            topo.points[name] = ("joint", int(m.body_jntadr[b]))
        else:
            topo.points[name] = ("body", b)
    return name


def _tree_links(robot: MjcfModel, d: Any, topo: _Topology, pbody: int) -> None:
    """Links parent anchor -> child anchor of the tree. Bodies welded to the world (no
    joint up to it: CAD base plates and mounts) are the ground, not links; massless bodies
    without a joint (CAD frames) are not drawn; children of the ground are the base."""
    m = robot.model
    base: list[str] = []
    fixed = np.zeros(m.nbody, dtype=bool)
    fixed[0] = True
    for b in range(1, m.nbody):
        fixed[b] = fixed[m.body_parentid[b]] and m.body_jntnum[b] == 0
    for b in range(1, m.nbody):
        parent = int(m.body_parentid[b])
        jnts = range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b])
        if fixed[b] or (m.body_jntnum[b] == 0 and m.body_subtreemass[b] <= 0.0 and b != pbody):
            continue
        child = _anchor(m, topo, b)
        if fixed[parent]:
            if m.body_jntnum[b] and m.jnt_type[m.body_jntadr[b]] != _FREE:
                base.append(child)
            continue
        par = _anchor(m, topo, parent)
        name = f"{par}-{child}"
        sl = [j for j in jnts if m.jnt_type[j] == _SLIDE]
        if sl:
            if len(jnts) == 1:
                # child anchor in the parent frame = p0 + axis * s
                rp = d.xmat[parent].reshape(3, 3)
                a_par = rp.T @ (_point(d, topo.points[par]) - d.xpos[parent])
                a_ch = rp.T @ (_point(d, topo.points[child]) - d.xpos[parent])
                axis = rp.T @ d.xaxis[sl[0]]
                s = float(d.qpos[m.jnt_qposadr[sl[0]]])
                topo.slides[name] = (int(sl[0]), a_ch - axis * s, axis, a_par)
            topo.links.append(Link(name, par, child, None, "slide"))
        else:
            length = float(
                np.linalg.norm(_point(d, topo.points[child]) - _point(d, topo.points[par]))
            )
            topo.links.append(Link(name, par, child, length, "link"))
    topo.base = tuple(base)


def _closure_points(robot: MjcfModel, d: Any, topo: _Topology) -> dict[int, list[str]]:
    """The points of the loop closures (the sites of site connects and welds, the two
    anchors of body connects), each with a rigid link from its body's anchor; returns
    the points on each body."""
    m = robot.model
    on: dict[int, list[str]] = {}
    for e in range(m.neq):
        if int(m.eq_type[e]) not in (_CONNECT, _WELD) or not m.eq_active0[e]:
            continue
        ends: list[tuple[str, int, _Where]] = []
        if int(m.eq_objtype[e]) == _OBJ_SITE:
            for s in (int(m.eq_obj1id[e]), int(m.eq_obj2id[e])):
                sname = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SITE, s) or f"site{s}"
                ends.append((sname, int(m.site_bodyid[s]), ("site", s)))
        elif int(m.eq_type[e]) == _CONNECT:
            for k, b in enumerate((int(m.eq_obj1id[e]), int(m.eq_obj2id[e]))):
                local = np.array(m.eq_data[e, 3 * k : 3 * k + 3], dtype=float)
                ends.append((f"closure{e}_{'ab'[k]}", b, ("point", b, local)))
        for pname, b, where in ends:
            if pname in topo.points:
                continue
            topo.points[pname] = where
            on.setdefault(b, []).append(pname)
            if b != 0:
                par = _anchor(m, topo, b)
                length = float(np.linalg.norm(_point(d, where) - _point(d, topo.points[par])))
                topo.links.append(Link(f"{par}-{pname}", par, pname, length, "link"))
    return on


def _topology(robot: MjcfModel) -> _Topology:
    """Points, links and slide formulas of :func:`skeleton` (from the home pose)."""
    m = robot.model
    d = mujoco.MjData(m)
    d.qpos[:] = robot._home
    mujoco.mj_kinematics(m, d)
    topo = _Topology()
    kind, obj = robot._platform
    pbody = int(m.site_bodyid[obj]) if kind == "site" else obj
    _tree_links(robot, d, topo, pbody)
    on = _closure_points(robot, d, topo)
    topo.points[topo.centre] = (kind, obj)
    plat_pts = list(on.get(pbody, []))
    if m.body_jntnum[pbody] and m.jnt_type[m.body_jntadr[pbody]] != _FREE:
        plat_pts.insert(0, _anchor(m, topo, pbody))  # the tree joint that carries the platform
    topo.platform = tuple(plat_pts) or (topo.centre,)
    return topo
