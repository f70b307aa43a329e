"""The audit of an MJCF or URDF robot at load: what the closure leaves free and what acts on it.

An inverse dynamics projected on the actuated joints is right only if the closure determines
every passive motion, or if what it leaves free (an *internal motion*) carries no load. The
audit computes, at the home pose and at assembled poses near it (moved along the closure's
own null space and closed again by Gauss-Newton on every coordinate):

* the rank of the equality Jacobian ``J`` and of its passive block ``J_p``; their generic
  (largest) values give the mobility, which a singular home pose would overstate;
* the free internal motions (null space of ``J_p``), the joints that move in them, and the
  generalised forces on them of gravity, joint springs and joint damping;
* free joints between the world and the mechanism that move in an internal motion (a
  floating base).

:func:`refusal` turns what must not be solved into one line (exit 2 from the CLI).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import scipy.linalg

if TYPE_CHECKING:
    from .model import MjcfModel

__all__ = ["Audit", "audit", "refusal"]

#: Relative singular-value cut-off of the ranks (as the closure's).
_RCOND = 1e-9
#: Generalised force along an internal motion, relative to the largest generalised force
#: of the same kind over the tree, above which it does work.
_LOAD_TOL = 1e-8
#: Perturbed poses and their distance from home (rad, or length scales for slides).
_N_POSES = 6
_STEP = 0.05
_FREE = int(mujoco.mjtJoint.mjJNT_FREE)


@dataclass(frozen=True)
class Audit:
    """What the audit found (names are the file's joint names)."""

    #: Ranks of J and J_p at home, and their largest values at the perturbed poses.
    rank_home: int
    rank_passive_home: int
    rank_generic: int
    rank_passive_generic: int
    #: Assembled perturbed poses the generic ranks come from.
    n_poses: int
    #: Joints moving in the free internal motions, and what does work on them.
    internal_joints: tuple[str, ...]
    gravity_on: tuple[str, ...]
    springs_on: tuple[str, ...]
    damping_on: tuple[str, ...]
    floating: tuple[str, ...]
    #: Passive joints whose locking removes the free internal motions (home pose).
    lock_hint: tuple[str, ...] = ()

    @property
    def loaded(self) -> bool:
        """Gravity, springs or damping do work on a free internal motion."""
        return bool(self.gravity_on or self.springs_on or self.damping_on)


def _rank(a: np.ndarray) -> int:
    if a.size == 0:
        return 0
    s = np.linalg.svd(a, compute_uv=False)
    return int(np.sum(s > _RCOND * s[0])) if s[0] > 0 else 0


def _null(a: np.ndarray) -> np.ndarray:
    """Orthonormal basis (cols, k) of the null space of a (rows, cols)."""
    if a.shape[1] == 0:
        return np.zeros((0, 0))
    if a.shape[0] == 0:
        return np.eye(a.shape[1])
    _, s, vt = np.linalg.svd(a, full_matrices=True)
    r = int(np.sum(s > _RCOND * s[0])) if s.size and s[0] > 0 else 0
    return vt[r:].T


def _perturbed(robot: MjcfModel, seed: int = 0) -> list[np.ndarray]:
    """Assembled poses near home: a step along the null space of J (all coordinates, scaled),
    then Gauss-Newton (minimum-norm) on every coordinate back onto the closure."""
    m = robot.model
    rng = np.random.default_rng(seed)
    d = mujoco.MjData(m)
    sc = robot._col_scale
    tol = 1e-12 * robot.length_scale
    out = []
    for _ in range(_N_POSES):
        d.qpos[:] = robot._home
        mujoco.mj_fwdPosition(m, d)
        n = _null(robot._jac(d) * sc)
        if n.shape[1] == 0:
            break
        v = n @ rng.normal(size=n.shape[1])
        v *= _STEP / max(float(np.linalg.norm(v)), 1e-300)
        mujoco.mj_integratePos(m, d.qpos, v * sc, 1.0)
        for _ in range(60):
            mujoco.mj_fwdPosition(m, d)
            res = robot._residual(d)
            if float(np.abs(res).max(initial=0.0)) < tol:
                out.append(d.qpos.copy())
                break
            dq = -np.linalg.lstsq(robot._jac(d), res, rcond=None)[0]
            mujoco.mj_integratePos(m, d.qpos, dq, 1.0)
    return out


def _dof_joint_names(robot: MjcfModel) -> list[str]:
    m = robot.model
    return [
        mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, int(m.dof_jntid[i]))
        or f"joint{int(m.dof_jntid[i])}"
        for i in range(m.nv)
    ]


def audit(robot: MjcfModel) -> Audit:
    """Ranks, free internal motions and their loads at home and at perturbed poses."""
    m = robot.model
    d = mujoco.MjData(m)
    pdof = robot._pdof
    sc = robot._col_scale
    names = _dof_joint_names(robot)
    poses = [robot._home, *_perturbed(robot)]
    weight = float(np.sum(m.body_mass)) * float(np.linalg.norm(m.opt.gravity))
    ranks = []
    moving: set[str] = set()
    grav: set[str] = set()
    spring: set[str] = set()
    damp: set[str] = set()
    floating: set[str] = set()
    hint: list[str] = []
    for k, qpos in enumerate(poses):
        d.qpos[:] = qpos
        d.qvel[:] = 0.0
        mujoco.mj_fwdPosition(m, d)
        jac = robot._jac(d).copy()
        ranks.append((_rank(jac * sc), _rank(jac[:, pdof] * sc[pdof])))
        n = _null(jac[:, pdof] * sc[pdof]) * sc[pdof][:, None]
        if n.shape[1] == 0:
            continue
        if k == 0:  # one joint per internal motion: the pivots of a QR of N^T
            piv = scipy.linalg.qr(n.T / sc[pdof], pivoting=True)[2][: n.shape[1]]
            hint = list(dict.fromkeys(names[pdof[i]] for i in piv))
        # generalised forces at rest: gravity (-bias at zero velocity), joint springs
        bias = np.zeros(m.nv)
        mujoco.mj_rne(m, d, 0, bias)
        mujoco.mj_passive(m, d)
        forces = {"gravity": -bias, "springs": np.array(d.qfrc_spring)}
        # damping: the force along the internal motions of the closure velocities
        b = robot._positions(qpos[robot._aqpos][None, :])
        if b.ok[0]:
            gp = robot._passive_solve(b, -b.jac[:, :, robot._adof], None)[0]
            dmp = np.zeros((m.nv, robot.n))
            dmp[pdof] = -m.dof_damping[pdof][:, None] * gp
            dmp[robot._adof] = -m.dof_damping[robot._adof][:, None] * np.eye(robot.n)
            forces["damping"] = dmp
        rows = np.abs(n).max(axis=1) > 1e-6 * max(float(np.abs(n).max()), 1e-300)
        here = {names[pdof[i]] for i in np.flatnonzero(rows)}
        moving |= here
        # one force scale for every kind: the weight times the model's size, or the
        # largest generalised force of any kind at this pose
        scale = max(
            weight * robot.length_scale,
            *(float(np.abs(f).max(initial=0.0)) for f in forces.values()),
        )
        for what, f in forces.items():
            f2 = f.reshape(m.nv, -1)
            work = n.T @ f2[pdof]
            if scale > 0 and float(np.abs(work).max()) > _LOAD_TOL * scale:
                # the joints whose own forces push along the internal motions
                push = np.abs(f2[pdof]).max(axis=1) > _LOAD_TOL * scale
                hit = {names[pdof[i]] for i in np.flatnonzero(push & rows)} or here
                {"gravity": grav, "springs": spring, "damping": damp}[what].update(hit)
        for j in range(m.njnt):
            if m.jnt_type[j] == _FREE and m.body_parentid[m.jnt_bodyid[j]] == 0:
                adr = int(m.jnt_dofadr[j])
                where = np.flatnonzero((pdof >= adr) & (pdof < adr + 6))
                if where.size and np.abs(n[where]).max() > 1e-6 * np.abs(n).max():
                    floating.add(names[adr])
    gen = max(ranks[1:] or ranks[:1])
    return Audit(
        rank_home=ranks[0][0],
        rank_passive_home=ranks[0][1],
        rank_generic=max(gen[0], ranks[0][0]),
        rank_passive_generic=max(gen[1], ranks[0][1]),
        n_poses=len(poses) - 1,
        internal_joints=tuple(sorted(moving)),
        gravity_on=tuple(sorted(grav)),
        springs_on=tuple(sorted(spring)),
        damping_on=tuple(sorted(damp)),
        floating=tuple(sorted(floating)),
        lock_hint=tuple(hint),
    )


def _list(names: tuple[str, ...]) -> str:
    return ", ".join(repr(n) for n in names)


def refusal(robot: MjcfModel, a: Audit) -> str | None:
    """One line saying why the robot must not be solved, or None."""
    file = robot.file.name
    act = [j.name for j in robot.actuated]
    if a.floating:
        return (
            f"robot file {file}: free joint {_list(a.floating)} between the world and the "
            "mechanism is a floating base (nothing holds it: the mechanism falls freely and no "
            "effort of the actuated joints is right); fix the base: remove the free joint, or "
            "weld its body to the world"
        )
    dof = robot.model.nv - a.rank_generic
    internal = robot._pdof.size - a.rank_passive_generic
    if a.rank_generic > a.rank_passive_generic:
        return (
            f"robot file {file}: the {len(act)} actuated joints {act} are not independent at "
            f"assembled poses near home: the mechanism has {dof - internal} degree(s) of "
            f"freedom besides {internal} free internal motion(s) (closure rank "
            f"{a.rank_generic} of {robot.model.nv} coordinates at {a.n_poses} perturbed poses, "
            f"{a.rank_home} at home, which is singular); actuate {dof - internal} joint(s)"
        )
    if a.rank_passive_home < a.rank_passive_generic:
        return (
            f"robot file {file}: the home pose is singular (the closure's passive block has "
            f"rank {a.rank_passive_home} there, {a.rank_passive_generic} at poses near it: the "
            f"actuated joints {act} cannot hold the mechanism); give a keyframe 'home' away "
            "from the singularity"
        )
    if a.loaded:
        causes = [
            f"{what} of {_list(on)}" if what != "gravity" else "gravity"
            for what, on in (
                ("gravity", a.gravity_on),
                ("springs", a.springs_on),
                ("damping", a.damping_on),
            )
            if on
        ]
        verb = "does" if causes == ["gravity"] else "do"
        hint = ", ".join(f'"{j}"' for j in (a.lock_hint or a.internal_joints[:1]))
        return (
            f"robot file {file}: {' and '.join(causes)} {verb} work on the free internal "
            f"motion(s) of joints {_list(a.internal_joints)} (the closure leaves them free and "
            "no actuator holds them, so no effort is right); lock one joint per motion at its "
            f"reference position ([robot] lock = [{hint}]), actuate it, or close the loop "
            "that leaves it free"
        )
    return None
