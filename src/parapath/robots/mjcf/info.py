"""``parapath info``: the audit of an MJCF or URDF robot as text lines (no rich, no files)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

if TYPE_CHECKING:
    from .model import MjcfModel

__all__ = ["info_lines"]

#: Random actuated states (seeded) of the reachable box and of the singularity range.
_N_SAMPLES = 64


def _joint_line(j: object) -> str:
    kind = j.kind  # type: ignore[attr-defined]
    f, unit = kind.display_factor, kind.display_unit
    return f"{j.name} ({kind.value}, {j.lower * f:.6g} .. {j.upper * f:.6g} {unit})"  # type: ignore[attr-defined]


def info_lines(robot: MjcfModel, seed: int = 0) -> list[str]:
    """The model audit of ``robot``, one fact per line (SI inside, mm/deg printed)."""
    m, a = robot.model, robot.audit
    n_int = robot._pdof.size - a.rank_passive_generic
    dof = m.nv - a.rank_generic
    out = [
        f"robot: {robot.name} ({robot.kind.upper()} file {robot.file})",
        f"tree: {m.nbody - 1} bodies, {m.njnt} joints, {m.nv} velocity coordinates; "
        f"closure: {robot._nrows} equality rows",
        f"closure rank: {a.rank_home} at home, {a.rank_generic} at {a.n_poses} perturbed "
        f"assembled poses (passive block {a.rank_passive_home} / {a.rank_passive_generic})",
        f"degrees of freedom: {dof} = {robot.n} actuated + {n_int} free internal motion(s)",
        "actuated: " + "; ".join(_joint_line(j) for j in robot.actuated),
        *_actuator_lines(robot),
        "passive (limited): " + ("; ".join(_joint_line(j) for j in robot.passive) or "none"),
    ]
    if robot.lock:
        out.append(f"locked at their reference positions: {', '.join(robot.lock)}")
    if robot.closures:
        out.append(
            "closures: "
            + "; ".join(f"{c.frames[0]} - {c.frames[1]} ({c.type.value})" for c in robot.closures)
        )
    if a.internal_joints:
        out.append(
            f"free internal motions: joints {', '.join(a.internal_joints)}; gravity, springs "
            f"and damping do no work on them (home and {a.n_poses} poses): they carry no load "
            "and are moved with the least kinetic energy (e.g. a rod spinning about its axis)"
        )
    else:
        out.append("free internal motions: none (the closure determines every passive joint)")
    out.append("floating bases: none")
    return out + _pose_lines(robot, seed)


def _actuator_lines(robot: MjcfModel) -> list[str]:
    """The file's actuators (transmission, gear, ratio, forcerange) or the joints' limits."""
    out = []
    lim = robot.effort_limits
    for k, act in enumerate(robot.file_actuators):
        fr = "" if act.forcerange is None else f", forcerange {act.forcerange[0]:.6g} .. "
        if act.forcerange is not None and lim is not None:
            fr += f"{act.forcerange[1]:.6g} (at the joint {lim[0][k]:.6g} .. {lim[1][k]:.6g})"
        out.append(
            f"  actuator {act.name}: {act.transmission} {act.target!r} -> coordinate "
            f"{act.joint}, gear {act.gear:.6g}, ratio {robot.transmission_ratios[k]:.6g}{fr}"
        )
    if not robot.file_actuators and lim is not None:
        out.append(f"  effort limits of the file (joints): {lim[0].tolist()} .. {lim[1].tolist()}")
    return out


def _pose_lines(robot: MjcfModel, seed: int) -> list[str]:
    """Platform, holding efforts, singularity measure, reachable box and task keys."""
    qa = robot._home[robot._aqpos]
    pos, ang = robot.platform_pose(qa)
    pname = f"{robot._platform[0]} '{_platform_name(robot)}'"
    out = []
    if robot.platform_default is not None:
        out.append(
            f"platform: {pname}, chosen as {robot.platform_default} (the file has no body "
            'named "platform"); pick another with [robot] platform = "<site or body name>"'
        )
    else:
        out.append(f'platform: {pname} (another: [robot] platform = "<site or body name>")')
    out.append(
        f"platform at home: {np.round(pos * 1e3, 3).tolist()} mm, Z-Y-X angles "
        f"{np.round(np.degrees(ang), 3).tolist()} deg"
    )
    units = [j.kind.display_unit for j in robot.actuated]
    mo = robot.motion(qa[:, None], np.zeros((robot.n, 1)), np.zeros((robot.n, 1)))
    effort_unit = "N m" if all(u == "deg" for u in units) else "N m or N"
    hold = mo.tau[:, 0]
    line = f"holding efforts at home: {np.round(hold, 6).tolist()} {effort_unit} (joints)"
    if robot.file_actuators:
        line += f", {np.round(robot.actuator_efforts(hold), 6).tolist()} (actuators)"
    out.append(line)
    rng = np.random.default_rng(seed)
    lo, hi = robot.check_region
    region = rng.uniform(lo, hi, (_N_SAMPLES, robot.n))
    b = robot._positions(np.vstack([qa, region]))
    sing = robot._singularity(b)
    out.append(
        f"singularity measure: {sing[0]:.3g} at home, {sing[1:][b.ok[1:]].min(initial=1):.3g} "
        f".. {sing[1:][b.ok[1:]].max(initial=0):.3g} over {_N_SAMPLES} states of the check region"
    )
    lo_r = np.array([j.lower for j in robot.actuated])
    hi_r = np.array([j.upper for j in robot.actuated])
    full = rng.uniform(lo_r, hi_r, (_N_SAMPLES, robot.n))
    full = full[np.argsort(np.linalg.norm(full - qa, axis=1))]  # near home first
    p, _ = robot.platform_pose(full)
    ok = np.isfinite(p).all(axis=1)
    if ok.any():
        box_lo, box_hi = p[ok].min(axis=0) * 1e3, p[ok].max(axis=0) * 1e3
        out.append(
            f"reachable platform positions ({int(ok.sum())} of {_N_SAMPLES} random states in "
            f"the actuated ranges assembled): x {box_lo[0]:.1f} .. {box_hi[0]:.1f}, "
            f"y {box_lo[1]:.1f} .. {box_hi[1]:.1f}, z {box_lo[2]:.1f} .. {box_hi[2]:.1f} mm"
        )
    unit = units[0] if len(set(units)) == 1 else "deg"
    grp = robot.joint_group
    home_disp = [v * j.kind.display_factor for v, j in zip(qa, robot.actuated, strict=True)]
    out.append(
        f"task keys: [task] {grp}_start_{unit} / {grp}_end_{unit} (actuated coordinates, home "
        f"= {np.round(home_disp, 3).tolist()}), or position_start_mm / position_end_mm (the "
        f"platform {pname}, inside the box above)"
        + (" with orientation_start_deg / orientation_end_deg" if robot.n >= 6 else "")
    )
    return out


def _platform_name(robot: MjcfModel) -> str:
    kind, i = robot._platform
    obj = mujoco.mjtObj.mjOBJ_SITE if kind == "site" else mujoco.mjtObj.mjOBJ_BODY
    return mujoco.mj_id2name(robot.model, obj, i) or str(i)
