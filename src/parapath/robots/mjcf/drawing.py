"""What an MJCF robot draws: joint anchors, closure sites and the links between them."""

from __future__ import annotations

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


def skeleton(robot: MjcfModel, q: np.ndarray) -> Skeleton:
    """The drawable mechanism at states q (n, M): joint anchors of the bodies and the
    ``connect`` sites; links parent anchor -> child anchor and anchor -> its sites."""
    m = robot.model
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[0] != robot.n:
        raise ParapathInputError(f"skeleton takes q of shape ({robot.n}, M), got {q.shape}")
    count = q.shape[1]
    topo = _topology(robot)
    pts = {name: np.full((count, 3), np.nan) for name in topo["points"]}
    var = {k.name: np.full(count, np.nan) for k in topo["links"] if k.length is None}

    def one(work: Any, i: int) -> None:
        if not robot._assemble(work, q[:, i]):
            return
        d = work.data
        for name, (kind, idx) in topo["points"].items():
            pts[name][i] = (
                d.xanchor[idx]
                if kind == "joint"
                else (d.site_xpos[idx] if kind == "site" else d.xpos[idx])
            )
        for k in topo["links"]:
            if k.length is None:
                if k.name in topo["slides"]:
                    j, p0, axis, anchor = topo["slides"][k.name]
                    s = d.qpos[m.jnt_qposadr[j]]
                    var[k.name][i] = float(np.linalg.norm(p0 + axis * s - anchor))
                else:  # several joints in the body: the drawn length
                    var[k.name][i] = float(np.linalg.norm(pts[k.b][i] - pts[k.a][i]))

    robot._map(one, count)
    return Skeleton(
        points=pts,
        links=topo["links"],
        base=topo["base"],
        platform=topo["platform"],
        centre=topo["centre"],
        variable_lengths=var,
    )


def _topology(robot: MjcfModel) -> dict[str, Any]:
    """Points, links and slide formulas of :meth:`skeleton` (from the home pose)."""
    m = robot.model
    d = mujoco.MjData(m)
    d.qpos[:] = robot._home
    mujoco.mj_kinematics(m, d)

    def bname(b: int) -> str:
        return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"

    points: dict[str, tuple[str, int]] = {}

    def anchor(b: int) -> str:
        name = bname(b)
        if name not in points:
            jnts = range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b])
            if b == 0 or any(m.jnt_type[j] == _SLIDE for j in jnts):
                # a slide's xanchor stays in the parent: draw the body origin
                points[name] = ("body", b)
            elif m.body_jntnum[b] > 0:
                points[name] = ("joint", int(m.body_jntadr[b]))
            else:
                points[name] = ("body", b)
        return name

    def pos_of(name: str) -> np.ndarray:
        kind, idx = points[name]
        return np.array(
            d.xanchor[idx]
            if kind == "joint"
            else d.site_xpos[idx]
            if kind == "site"
            else d.xpos[idx]
        )

    links: list[Link] = []
    slides: dict[str, tuple[int, np.ndarray, np.ndarray, np.ndarray]] = {}
    base: list[str] = []
    kind, obj = robot._platform
    pbody = int(m.site_bodyid[obj]) if kind == "site" else obj
    # Bodies welded to the world (no joint up to it: CAD base plates and mounts) are the
    # ground, not links; massless bodies without a joint (CAD frames) are not drawn.
    fixed = np.zeros(m.nbody, dtype=bool)
    fixed[0] = True
    for b in range(1, m.nbody):
        fixed[b] = fixed[m.body_parentid[b]] and m.body_jntnum[b] == 0
    for b in range(1, m.nbody):
        parent = int(m.body_parentid[b])
        jnts = range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b])
        if fixed[b] or (m.body_jntnum[b] == 0 and m.body_subtreemass[b] <= 0.0 and b != pbody):
            continue
        child = anchor(b)
        if fixed[parent]:
            if m.body_jntnum[b] and m.jnt_type[m.body_jntadr[b]] != _FREE:
                base.append(child)
            continue
        par = anchor(parent)
        name = f"{par}-{child}"
        if any(m.jnt_type[j] == _SLIDE for j in jnts):
            sl = [j for j in jnts if m.jnt_type[j] == _SLIDE]
            j = sl[0]
            if len(list(jnts)) == 1:
                # child anchor in the parent frame = p0 + axis * s
                rp = d.xmat[parent].reshape(3, 3)
                a_par = rp.T @ (pos_of(par) - d.xpos[parent])
                a_ch = rp.T @ (pos_of(child) - d.xpos[parent])
                axis = rp.T @ d.xaxis[j]
                s = float(d.qpos[m.jnt_qposadr[j]])
                slides[name] = (int(j), a_ch - axis * s, axis, a_par)
            links.append(Link(name, par, child, None, "slide"))
        else:
            length = float(np.linalg.norm(pos_of(child) - pos_of(par)))
            links.append(Link(name, par, child, length, "link"))
    # connect sites: a point each, a rigid link from its body's anchor
    sites_on: dict[int, list[str]] = {}
    for _, objtype, o1, o2, _e in robot._connect:
        if objtype != _OBJ_SITE:
            continue
        for s in (o1, o2):
            sname = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SITE, s) or f"site{s}"
            if sname in points:
                continue
            points[sname] = ("site", s)
            b = int(m.site_bodyid[s])
            sites_on.setdefault(b, []).append(sname)
            if b != 0:
                par = anchor(b)
                length = float(np.linalg.norm(pos_of(sname) - pos_of(par)))
                links.append(Link(f"{par}-{sname}", par, sname, length, "link"))
    centre = "platform_centre"
    points[centre] = (kind, obj) if kind == "site" else ("body", obj)
    plat_pts = list(sites_on.get(pbody, []))
    if m.body_jntnum[pbody] and m.jnt_type[m.body_jntadr[pbody]] != _FREE:
        plat_pts.insert(0, anchor(pbody))  # the tree joint that carries the platform
    plat = tuple(plat_pts) or (centre,)
    return {
        "points": points,
        "links": tuple(links),
        "slides": slides,
        "base": tuple(base),
        "platform": plat,
        "centre": centre,
    }
