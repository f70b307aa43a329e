"""A parallel robot read from an MJCF file: closure, inverse dynamics and the protocol.

The file describes the mechanism as MuJoCo does: a spanning tree of bodies and joints, and
``equality`` constraints (``connect``, ``weld``, ``joint``, ...) that close the loops. Given
the names of the actuated joints, :class:`MjcfModel` solves, state by state,

* the position closure: the passive coordinates that make every equality residual zero
  (Gauss-Newton on MuJoCo's ``efc_pos`` and ``efc_J`` equality rows, minimum-norm steps by
  SVD so that redundant rows are harmless), warm-started from the previous state;
* the velocity and acceleration closure, ``J qd = 0`` and ``J qdd + Jdot qd = 0``
  (``Jdot qd`` exact by ``mj_jacDot`` for ``connect`` rows, by central differences of
  ``J`` along ``qd`` for any other equality);
* the inverse dynamics: MuJoCo's recursive Newton-Euler on the tree (``mj_rne``) less the
  passive forces, projected onto the actuated joints by virtual power,
  ``tau_a = G^T tau_tree`` with ``G = dqd/dqd_a`` (the constraint forces do no work on the
  closure-consistent velocities, so they drop out whatever the spanning tree).

The equations, the limits and a worked example are in ``docs/mjcf.md``. States are solved
in a Python loop (MuJoCo's calls are per state); a batch is split over a thread pool with
one ``MjData`` per thread.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from ...core.errors import ParapathInputError
from ..base import Joint, JointKind, RobotMotion
from ..skeleton import Skeleton
from .audit import audit, refusal
from .build import Closure, build_model, read_closures, read_lock
from .ik import euler_zyx_from_matrix
from .transmissions import FileActuator, moment_rows, read_actuators

__all__ = ["MjcfModel"]

_EQ = int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)
_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)
_FREE = int(mujoco.mjtJoint.mjJNT_FREE)
_CONNECT = int(mujoco.mjtEq.mjEQ_CONNECT)
_OBJ_SITE = int(mujoco.mjtObj.mjOBJ_SITE)

#: Gauss-Newton of the position closure: iterations, and the residual (times the length
#: scale) below which one more step is taken and the state is accepted.
_MAX_ITER = 40
_TOL = 1e-10
#: Largest change of an actuated coordinate per continuation step: rad, and times the
#: length scale for slides.
_MAX_STEP = 0.1
#: Relative singular-value cut-off of the minimum-norm solves and of the structural rank.
_RCOND = 1e-9
#: Step of the central differences of J along qd (non-connect equalities), in units of
#: the largest |qd| (rad or length scales).
_FD_STEP = 1e-5
#: States per thread below which a batch is solved on the calling thread.
_MIN_CHUNK = 64


@dataclass
class _Work:
    """One thread's MuJoCo data and warm start."""

    data: Any
    qpos: np.ndarray  # last assembled qpos (warm start)
    before: np.ndarray | None = None  # the assembled qpos before it (for the predictor)


@dataclass
class _Batch:
    """Closure of M states: assembled mask, qpos (M, nq), equality Jacobian (M, rows, nv),
    mass matrix (M, nv, nv), potential energy (M,), velocity map G_p (M, n_p, n) and
    actuator efforts (M, n)."""

    ok: np.ndarray
    qpos: np.ndarray
    jac: np.ndarray
    mass: np.ndarray
    epot: np.ndarray
    gp: np.ndarray | None = None
    tau: np.ndarray | None = None


class MjcfModel:
    """A parallel robot from an MJCF file, as a :class:`~parapath.robots.base.RobotModel`.

    Build it with :meth:`from_file` (or ``robot_model("mjcf", {"file": ..., "actuated":
    [...]})``); see ``docs/mjcf.md`` for what the file must contain.

    Parameters
    ----------
    path : path-like
        The MJCF file.
    actuated : sequence of str
        Names of the actuated joints, in design-vector order: hinge (rad) or slide (m)
        joints, each with a ``range`` (their limits).
    platform : str, optional
        A site or body name whose frame is the task's platform pose (position and Z-Y-X
        angles). Default: the body named ``platform``.
    name : str, optional
        Display name (default: the MJCF ``model`` attribute).
    threads : int, optional
        Worker threads of :meth:`motion` (default 1: the per-state Python work around the
        MuJoCo calls holds the GIL, and on the idle 2-core VM two threads were 2.3x slower
        than one, ``benchmarks/bench_mjcf.py``).
    """

    kind = "mjcf"
    joint_group = "q"
    passive_group = "passive"

    def __init__(
        self,
        path: str | os.PathLike[str],
        actuated: Sequence[str] | str | None = None,
        platform: str | None = None,
        name: str | None = None,
        *,
        threads: int | None = None,
        urdf: bool = False,
        lock: Sequence[str] = (),
        closures: Sequence[Closure | Mapping[str, Any]] = (),
    ) -> None:
        from .files import check_mjcf_file

        self.kind = "urdf" if urdf else "mjcf"
        # A folder, a device, a file too large, an XML bomb: refused before MuJoCo reads it.
        self.file = check_mjcf_file(path)
        self.lock = read_lock(lock)
        self.closures = read_closures(list(closures))
        names = [] if isinstance(actuated, str) or actuated is None else list(actuated)
        m = build_model(
            self.file, urdf=urdf, lock=self.lock, closures=self.closures, actuated=names
        )
        # Equality rows only, dense Jacobian: no contacts, joint limits or friction loss.
        m.opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
        m.opt.disableflags |= (
            mujoco.mjtDisableBit.mjDSBL_CONTACT
            | mujoco.mjtDisableBit.mjDSBL_LIMIT
            | mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS
        )
        self.model = m
        self.name = name or m.names[: m.names.index(b"\0")].decode() or self.file.stem
        self._threads = 1 if threads is None else max(1, int(threads))
        self._from_file = (actuated is None and m.nu > 0) or actuated == "from-file"
        self.file_actuators: tuple[FileActuator, ...] = ()
        if self._from_file:
            self.file_actuators = read_actuators(m, self.file.name)
            if not self.file_actuators:
                raise ParapathInputError(
                    f"robot file {self.file.name}: actuated = 'from-file', but the file has no "
                    "<actuator> elements; name the actuated joints (actuated = [...])"
                )
            actuated = [a.joint for a in self.file_actuators]
        self._actuated = self._read_actuated(actuated or [])
        self._platform = self._read_platform(platform)
        self._platform_name = platform
        act = [self._joint_id(j.name) for j in self._actuated]
        self._adof = np.array([m.jnt_dofadr[j] for j in act], dtype=int)
        self._aqpos = np.array([m.jnt_qposadr[j] for j in act], dtype=int)
        self._pdof = np.setdiff1d(np.arange(m.nv), self._adof)
        self._passive = tuple(
            Joint(
                mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}",
                JointKind.REVOLUTE if m.jnt_type[j] == _HINGE else JointKind.PRISMATIC,
                float(m.jnt_range[j, 0]),
                float(m.jnt_range[j, 1]),
            )
            for j in range(m.njnt)
            if j not in act and m.jnt_type[j] in (_HINGE, _SLIDE) and m.jnt_limited[j]
        )
        self._pqpos = np.array(
            [
                m.jnt_qposadr[j]
                for j in range(m.njnt)
                if j not in act and m.jnt_type[j] in (_HINGE, _SLIDE) and m.jnt_limited[j]
            ],
            dtype=int,
        )
        # Length scale: revolute coordinates and Jacobian columns are made commensurate
        # with slides by it (continuation steps, singularity measure).
        self.length_scale = float(m.stat.extent) if m.stat.extent > 0 else 1.0
        rot = np.ones(m.nv, dtype=bool)
        for j in range(m.njnt):
            t, a = m.jnt_type[j], m.jnt_dofadr[j]
            if t == _SLIDE:
                rot[a] = False
            elif t == _FREE:
                rot[a : a + 3] = False
        self._col_scale = np.where(rot, 1.0 / self.length_scale, 1.0)
        self._act_scale = np.array(
            [
                1.0 if j.kind is JointKind.REVOLUTE else 1.0 / self.length_scale
                for j in self._actuated
            ]
        )
        self._lock = threading.Lock()
        self._pool: list[_Work] = []
        self._jdot_mode = "exact"
        probe = mujoco.MjData(m)
        mujoco.mj_fwdPosition(m, probe)
        self._nrows = int(probe.nefc)
        if m.neq == 0 or self._nrows == 0:
            raise ParapathInputError(
                f"{self.kind.upper()} file {self.file.name} has no loop closure (no active "
                "<equality> connect or weld): parapath's MJCF robots are closed chains; add "
                "the equalities that close the loops (docs/mjcf.md)"
            )
        jp0 = self._jac(probe)[:, self._pdof]
        self._chol_floor = 1e-14 * float(np.sum(jp0 * jp0)) / max(min(jp0.shape), 1) + 1e-300
        self._home = self._find_home()
        self._structure()
        self.audit = audit(self)
        why = refusal(self, self.audit)
        if why is not None:
            raise ParapathInputError(why)
        check = self._custom("parapath_check_region", 2 * self.n)
        if check is None:
            lo = np.array([j.lower for j in self._actuated])
            hi = np.array([j.upper for j in self._actuated])
            qh = self._home[self._aqpos]
            w = 0.05 * (hi - lo)
            check = np.r_[np.maximum(qh - w, lo), np.minimum(qh + w, hi)]
        self._region = (check[: self.n].copy(), check[self.n :].copy())
        move = self._custom("parapath_check_move", 2 * self.n)
        if move is None:
            lo, hi = self._region
            move = np.r_[lo + 0.25 * (hi - lo), lo + 0.75 * (hi - lo)]
        self._move = (move[: self.n].copy(), move[self.n :].copy())
        self._ratio, self._effort_limits = self._transmissions()
        from .tree import TreePath

        #: The compiled path of :meth:`motion` (``tree.py``), or why the reference runs.
        self.tree_path = TreePath(self)

    @classmethod
    def from_file(
        cls,
        path: str | os.PathLike[str],
        actuated: Sequence[str],
        platform: str | None = None,
        name: str | None = None,
    ) -> MjcfModel:
        """The robot of an MJCF file with the given actuated joints (see the class)."""
        return cls(path, actuated, platform, name)

    # -- reading the file -------------------------------------------------------------

    def _joint_id(self, name: str) -> int:
        return int(mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, name))

    def _read_actuated(self, actuated: Sequence[str]) -> tuple[Joint, ...]:
        m = self.model
        if isinstance(actuated, str) or not all(isinstance(a, str) for a in actuated):
            raise ParapathInputError(
                f"MJCF robot: actuated = {actuated!r} must be a list of joint names"
            )
        names = list(actuated)
        choices = [
            mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
            for j in range(m.njnt)
            if m.jnt_type[j] in (_HINGE, _SLIDE)
        ]
        if not names:
            raise ParapathInputError(
                f"MJCF file {self.file.name}: name the actuated joints (actuated = [...]); "
                f"hinge and slide joints of the file: {', '.join(map(str, choices))}"
            )
        if len(set(names)) != len(names):
            raise ParapathInputError(f"MJCF robot: actuated = {names!r} names a joint twice")
        out = []
        for a in names:
            j = self._joint_id(a)
            if j < 0 or m.jnt_type[j] not in (_HINGE, _SLIDE):
                raise ParapathInputError(
                    f"MJCF file {self.file.name}: actuated joint {a!r} is not a hinge or slide "
                    f"joint of the file; choose from: {', '.join(map(str, choices))}"
                )
            if not m.jnt_limited[j]:
                raise ParapathInputError(
                    f"MJCF file {self.file.name}: actuated joint {a!r} has no range; add "
                    'range="lower upper" (its limits) to the joint in the file'
                )
            kind = JointKind.REVOLUTE if m.jnt_type[j] == _HINGE else JointKind.PRISMATIC
            lo, hi = (float(v) for v in m.jnt_range[j])
            out.append(Joint(a, kind, lo, hi))
        return tuple(out)

    def _read_platform(self, platform: str | None) -> tuple[str, int]:
        m = self.model
        if platform is None:
            b = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "platform"))
            if b < 0:
                raise ParapathInputError(
                    f"MJCF file {self.file.name}: no body named 'platform'; give platform = "
                    '"<site or body name>" (the frame of the task pose)'
                )
            return "body", b
        if not isinstance(platform, str):
            raise ParapathInputError(f"MJCF robot: platform = {platform!r} must be a name")
        s = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, platform))
        if s >= 0:
            return "site", s
        b = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, platform))
        if b >= 0:
            return "body", b
        raise ParapathInputError(
            f"MJCF file {self.file.name}: platform = {platform!r} is neither a site nor a body "
            "of the file"
        )

    def _custom(self, name: str, size: int) -> np.ndarray | None:
        m = self.model
        i = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, name))
        if i < 0:
            return None
        adr, n = int(m.numeric_adr[i]), int(m.numeric_size[i])
        if n != size:
            raise ParapathInputError(
                f"MJCF file {self.file.name}: custom numeric {name!r} has {n} values; it needs "
                f"{size} (lower then upper, one per actuated joint)"
            )
        return np.array(m.numeric_data[adr : adr + n], dtype=float)

    def _find_home(self) -> np.ndarray:
        """An assembled qpos: keyframe ``home`` (else the first keyframe, else qpos0)
        closed by Newton at its actuated coordinates."""
        m = self.model
        k = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home"))
        if k < 0 and m.nkey > 0:
            k = 0
        qpos = m.key_qpos[k].copy() if k >= 0 else m.qpos0.copy()
        work = self._new_work(qpos)
        if not self._newton(work.data, qpos[self._aqpos]):
            raise ParapathInputError(
                f"MJCF file {self.file.name}: its home configuration (keyframe 'home', the "
                "first keyframe or qpos0) does not assemble; add a keyframe 'home' with an "
                "assembled qpos"
            )
        return work.data.qpos.copy()

    def _structure(self) -> None:
        """Equality rows, connect anchors and the structural ranks, at the home pose."""
        m = self.model
        d = mujoco.MjData(m)
        d.qpos[:] = self._home
        mujoco.mj_fwdPosition(m, d)
        rows = np.flatnonzero(d.efc_type[: d.nefc] == _EQ)
        if rows.size != d.nefc or rows.size != self._nrows:  # pragma: no cover
            raise RuntimeError("constraint rows other than equality rows")
        ids = d.efc_id[rows]
        self._connect: list[tuple[np.ndarray, int, int, int, int]] = []
        fd = np.ones(rows.size, dtype=bool)
        for e in np.unique(ids):
            r = np.flatnonzero(ids == e)
            if int(m.eq_type[e]) == _CONNECT:
                self._connect.append(
                    (r, int(m.eq_objtype[e]), int(m.eq_obj1id[e]), int(m.eq_obj2id[e]), int(e))
                )
                fd[r] = False
        self._fd_rows = np.flatnonzero(fd)
        # Connect anchors, vectorised: sites (ids) and body anchors (body, anchor, eq id).
        cs = [c for c in self._connect if c[1] == _OBJ_SITE]
        cb = [c for c in self._connect if c[1] != _OBJ_SITE]
        self._site_ids = np.array([[c[2], c[3]] for c in cs], dtype=int).reshape(-1, 2)
        self._site_rows = np.concatenate([c[0] for c in cs]) if cs else np.zeros(0, int)
        self._site_bodies = [int(m.site_bodyid[s]) for s in self._site_ids.ravel()]
        self._body_conn = cb
        jac = self._jac(d).copy()
        self._home_jac = jac
        self._home_mass = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, self._home_mass)
        jp = jac[:, self._pdof]
        normal = jp.T @ jp if self._nrows >= self._pdof.size else jp @ jp.T
        #: Pivot floor of the Newton steps' Cholesky factorisation (1e-14 of the mean
        #: pivot at the home pose).
        self._chol_floor = 1e-14 * float(np.trace(normal)) / max(normal.shape[0], 1) + 1e-300
        s_p = np.linalg.svd(jp * self._col_scale[self._pdof], compute_uv=False)
        self._rank = int(np.sum(s_p > _RCOND * (s_p[0] if s_p.size else 0.0)))
        #: Internal motions: passive motions the closure leaves free (e.g. a rod between
        #: two ball joints spinning about its axis), moved with minimum kinetic energy.
        self.n_internal = int(self._pdof.size - self._rank)

    def _new_work(self, qpos: np.ndarray) -> _Work:
        d = mujoco.MjData(self.model)
        d.qpos[:] = qpos
        return _Work(d, qpos.copy())

    def _transmissions(self) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray] | None]:
        """Transmission ratios r (n,) of the file's actuators (ones for named joints) and
        the effort limits at the coordinates (forcerange x r; for named joints the joints'
        actuatorfrcrange, a URDF's effort limit), or None."""
        m = self.model
        if not self.file_actuators:
            ids = [self._joint_id(j.name) for j in self._actuated]
            if all(m.jnt_actfrclimited[j] for j in ids):
                lim = np.array([m.jnt_actfrcrange[j] for j in ids], dtype=float)
                return np.ones(self.n), (lim[:, 0].copy(), lim[:, 1].copy())
            return np.ones(self.n), None
        rows = moment_rows(m, self.file_actuators)
        qa = self._region[0] + np.linspace(0.0, 1.0, 5)[:, None] * (
            self._region[1] - self._region[0]
        )
        b = self._positions(np.vstack([self._home[self._aqpos], qa]))
        gp = self._passive_solve(b, -b.jac[:, :, self._adof], None)
        g = np.zeros((gp.shape[0], m.nv, self.n))
        g[:, self._adof] = np.eye(self.n)
        g[:, self._pdof] = gp
        ag = np.einsum("kv,mva->mka", rows, g)[b.ok]
        ratio = ag[0].diagonal().copy()
        off = ag - ratio[None, :, None] * np.eye(self.n)
        scale = float(np.abs(ratio).max(initial=0.0))
        for k, a in enumerate(self.file_actuators):
            if not abs(ratio[k]) > 1e-9 * scale or float(np.abs(off[:, k]).max()) > 1e-9 * scale:
                moved = [
                    self._actuated[j].name
                    for j in range(self.n)
                    if np.abs(ag[:, k, j]).max() > 1e-9 * scale
                ]
                raise ParapathInputError(
                    f"robot file {self.file.name}: actuator {a.name!r} ({a.transmission} "
                    f"{a.target!r}) moves the coordinates {moved}, not {a.joint!r} alone, or with "
                    "a ratio that changes with the pose; parapath needs one coordinate per "
                    "actuator: name the actuated joints instead (actuated = [...])"
                )
        if not all(a.forcerange for a in self.file_actuators):
            return ratio, None
        fr = np.array([a.forcerange for a in self.file_actuators], dtype=float) * ratio[:, None]
        return ratio, (fr.min(axis=1), fr.max(axis=1))

    @property
    def effort_limits(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Lower and upper efforts (n,) at the actuated coordinates (N m or N) that the file
        gives (actuator ``forcerange`` times the transmission ratio, or the joints'
        ``actuatorfrcrange``), or None; a config's ``[limits]`` overrides them."""
        if self._effort_limits is None:
            return None
        return self._effort_limits[0].copy(), self._effort_limits[1].copy()

    @property
    def transmission_ratios(self) -> np.ndarray:
        """d(actuator length)/d(coordinate) (n,) of the file's actuators (ones for joints)."""
        return self._ratio.copy()

    def actuator_efforts(self, tau: np.ndarray) -> np.ndarray:
        """Efforts at the file's actuators (n, ...) of coordinate efforts tau (n, ...):
        tau / ratio (the actuator force or torque before its gear)."""
        t = np.asarray(tau, dtype=float)
        return t / self._ratio.reshape((-1,) + (1,) * (t.ndim - 1))

    # -- the protocol's members -------------------------------------------------------

    @property
    def n(self) -> int:
        """Number of actuated joints."""
        return len(self._actuated)

    @property
    def actuated(self) -> tuple[Joint, ...]:
        """The actuated joints (their MJCF names, ranges as limits)."""
        return self._actuated

    @property
    def passive(self) -> tuple[Joint, ...]:
        """The limited passive hinge and slide joints (``passive_limits``)."""
        return self._passive

    passive_limits = passive

    @property
    def check_move(self) -> tuple[np.ndarray, np.ndarray]:
        """Custom numeric ``parapath_check_move`` of the file, else the diagonal from 25 %
        to 75 % of :attr:`check_region`."""
        return self._move[0].copy(), self._move[1].copy()

    @property
    def check_region(self) -> tuple[np.ndarray, np.ndarray]:
        """Custom numeric ``parapath_check_region``, else home +- 5 % of each range."""
        return self._region[0].copy(), self._region[1].copy()

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, MjcfModel)
            and other.file == self.file
            and other._actuated == self._actuated
            and other._platform == self._platform
            and other.name == self.name
            and other.kind == self.kind
            and other.lock == self.lock
            and other.closures == self.closures
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        names = [j.name for j in self._actuated]
        return f"MjcfModel({str(self.file)!r}, actuated={names!r}, name={self.name!r})"

    def to_config(self) -> dict[str, Any]:
        """``{"file": <absolute path>, "actuated": [...] or "from-file", "lock": [...],
        "closures": [...], "platform": ..., "name": ..., "threads": ...}``."""
        acts: Any = "from-file" if self._from_file else [j.name for j in self.actuated]
        out: dict[str, Any] = {"file": str(self.file), "actuated": acts}
        if self.lock:
            out["lock"] = list(self.lock)
        if self.closures:
            out["closures"] = [c.to_config() for c in self.closures]
        if self._platform_name is not None:
            out["platform"] = self._platform_name
        out["name"] = self.name
        out["threads"] = self._threads
        return out

    # -- per-state machinery ----------------------------------------------------------

    def _jac(self, d: Any) -> np.ndarray:
        """Equality rows of the dense constraint Jacobian after a position pass (contacts,
        limits and friction loss are disabled: every row is an equality row)."""
        nv = self.model.nv
        return d.efc_J[: self._nrows * nv].reshape(self._nrows, nv)

    def _residual(self, d: Any) -> np.ndarray:
        return d.efc_pos[: self._nrows]

    def _newton(self, d: Any, qa: np.ndarray) -> bool:
        """Position closure at actuated coordinates qa from the passive coordinates in
        ``d.qpos``; True if it converged (``d`` then holds the assembled position pass)."""
        m = self.model
        d.qpos[self._aqpos] = qa
        tol = _TOL * self.length_scale
        v = np.zeros(m.nv)
        extra = False
        pdof = self._pdof
        tall = self._nrows >= pdof.size
        for _ in range(_MAX_ITER):
            mujoco.mj_fwdPosition(m, d)
            if self._nrows == 0:
                return True
            r = self._residual(d)
            err = float(np.abs(r).max())
            if not err < 1e3 * self.length_scale:  # NaN or diverged
                return False
            if extra or err < 1e-4 * tol:  # one step after tol, or at rounding level
                return err < tol
            if err < tol:
                extra = True
            jp = self._jac(d)[:, pdof]
            # Minimum-norm Gauss-Newton step by the normal equations, Cholesky with a floor
            # on the pivots (redundant rows or free internal motions make them singular).
            a = jp.T @ jp if tall else jp @ jp.T
            mujoco.mju_cholFactor(a, self._chol_floor)
            if tall:
                x = np.zeros(pdof.size)
                mujoco.mju_cholSolve(x, a, jp.T @ r)
                step = -x
            else:
                y = np.zeros(self._nrows)
                mujoco.mju_cholSolve(y, a, np.ascontiguousarray(r))
                step = -(jp.T @ y)
            big = float(np.abs(step).max())
            if big > 0.5:  # damp large steps (far from the solution)
                step *= 0.5 / big
            v[pdof] = step
            mujoco.mj_integratePos(m, d.qpos, v, 1.0)
        return False

    def _assemble(self, work: _Work, qa: np.ndarray) -> bool:
        """Newton by continuation from the warm start to ``qa``; updates the warm start."""
        d = work.data
        prev = work.qpos
        qa_prev = prev[self._aqpos]
        if not np.all(np.isfinite(qa)):
            return False
        delta = qa - qa_prev
        n_sub = max(1, int(np.ceil(np.max(np.abs(delta) * self._act_scale) / _MAX_STEP)))
        d.qpos[:] = prev
        if n_sub == 1 and work.before is not None:
            # Secant predictor along a trajectory: the passive coordinates move on as they
            # did from the state before (saves about one Newton iteration per state).
            last = qa_prev - work.before[self._aqpos]
            norm = float(last @ last)
            if norm > 0.0:
                ratio = float(delta @ last) / norm
                if 0.0 < ratio < 2.0:
                    vel = np.zeros(self.model.nv)
                    mujoco.mj_differentiatePos(self.model, vel, 1.0, work.before, prev)
                    mujoco.mj_integratePos(self.model, d.qpos, vel, ratio)
        for k in range(1, n_sub + 1):
            if not self._newton(d, qa_prev + (k / n_sub) * delta):
                d.qpos[:] = prev
                work.before = None
                return False
        work.before = prev
        work.qpos = d.qpos.copy()
        return True

    # -- batches ----------------------------------------------------------------------

    def _acquire(self) -> _Work:
        with self._lock:
            if self._pool:
                return self._pool.pop()
        return self._new_work(self._home)

    def _release(self, work: _Work) -> None:
        with self._lock:
            self._pool.append(work)

    def _map(self, fn: Callable[[_Work, int], None], count: int, warm: bool = True) -> None:
        """Run ``fn(work, i)`` for i in order in contiguous chunks, one MjData per chunk;
        every chunk starts from the home assembly (the same branch whatever the chunking)."""
        n_chunks = max(1, min(self._threads, count // _MIN_CHUNK))
        bounds = np.linspace(0, count, n_chunks + 1).astype(int)

        def run(c: int) -> None:
            work = self._acquire()
            work.qpos = self._home.copy()
            work.before = None
            try:
                for i in range(bounds[c], bounds[c + 1]):
                    fn(work, i)
            finally:
                self._release(work)

        if n_chunks == 1:
            run(0)
        else:
            with ThreadPoolExecutor(n_chunks) as ex:
                list(ex.map(run, range(n_chunks)))

    def _rows(self, q: np.ndarray, what: str) -> np.ndarray:
        a = np.asarray(q, dtype=float)
        if a.shape[-1:] != (self.n,):
            raise ParapathInputError(
                f"{what} must have shape (..., {self.n}) for the {self.name} robot, got {a.shape}"
            )
        return a.reshape(-1, self.n)

    def _positions(self, qa: np.ndarray, energy: bool = False) -> _Batch:
        """Position closure of states qa (M, n), in order: qpos, J, M, ok (pass 1)."""
        m = self.model
        count = qa.shape[0]
        b = _Batch(
            ok=np.zeros(count, dtype=bool),
            qpos=np.full((count, m.nq), np.nan),
            jac=np.zeros((count, self._nrows, m.nv)),
            mass=np.zeros((count, m.nv, m.nv)),
            epot=np.full(count, np.nan),
        )

        def one(work: _Work, i: int) -> None:
            if self._assemble(work, qa[i]):
                d = work.data
                b.ok[i] = True
                b.qpos[i] = d.qpos
                b.jac[i] = self._jac(d)
                mujoco.mj_fullM(m, d, b.mass[i])
                if energy:
                    mujoco.mj_energyPos(m, d)
                    b.epot[i] = d.energy[0]

        self._map(one, count)
        return b

    def _passive_solve(
        self, b: _Batch, c: np.ndarray, lin: np.ndarray | None = None
    ) -> np.ndarray:
        """Passive solution x (M, n_p, k) of J_p x = c (M, rows, k) (least squares,
        minimum norm over redundant rows); with internal motions, the x that minimises
        x^T M_pp x / 2 + lin^T x (lin (M, n_p, k), default 0) on J_p x = c (Gauss)."""
        jp = b.jac[:, :, self._pdof]
        npd = self._pdof.size
        if self.n_internal == 0:
            jt = np.swapaxes(jp, 1, 2)
            a = jt @ jp
            tr = np.trace(a, axis1=1, axis2=2)[:, None, None] / max(npd, 1)
            a = a + (1e-16 * tr + 1e-300) * np.eye(npd)
            return np.linalg.solve(a, jt @ c)
        mpp = b.mass[:, self._pdof][:, :, self._pdof]
        rows = self._nrows
        kkt = np.zeros((jp.shape[0], npd + rows, npd + rows))
        kkt[:, :npd, :npd] = mpp
        kkt[:, :npd, npd:] = np.swapaxes(jp, 1, 2)
        kkt[:, npd:, :npd] = jp
        scale = np.einsum("mij,mij->m", jp, jp) / np.maximum(
            np.trace(mpp, axis1=1, axis2=2), 1e-300
        )
        kkt[:, npd:, npd:] = -1e-16 * scale[:, None, None] * np.eye(rows)
        rhs = np.concatenate(
            [np.zeros((c.shape[0], npd, c.shape[2])) if lin is None else -lin, c], 1
        )
        return np.linalg.solve(kkt, rhs)[:, :npd]

    def _closure(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray | None, energy: bool = False
    ) -> tuple[_Batch, np.ndarray]:
        """Closure of states (M, n): position (pass 1), velocity (batched) and, with qdd,
        acceleration and efforts; returns the batch (invalid states zeroed) and qvel."""
        m = self.model
        b = self._positions(q, energy)
        count = q.shape[0]
        okq = b.ok
        # placeholders (the home pose) where unassembled, masked at the end
        b.qpos[~okq] = self._home
        b.jac[~okq] = self._home_jac
        b.mass[~okq] = self._home_mass
        qd = np.where(okq[:, None], qd, 0.0)
        ja = b.jac[:, :, self._adof]
        m_pa = b.mass[:, self._pdof][:, :, self._adof]
        # G_p = dqd_p/dqd_a: J_p G_p = -J_a (kinetic-energy minimal along internal motions)
        gp = self._passive_solve(b, -ja, m_pa)
        b.gp = gp
        qvel = np.zeros((count, m.nv))
        qvel[:, self._adof] = qd
        qvel[:, self._pdof] = np.einsum("mpa,ma->mp", gp, qd)
        if qdd is None:
            return b, qvel
        qdd = np.where(okq[:, None], qdd, 0.0)
        gamma = np.zeros((count, self._nrows))
        bias = np.zeros((count, m.nv))

        def one(work: _Work, i: int) -> None:
            if okq[i]:
                gamma[i], bias[i] = self._velocity_terms(work.data, b.qpos[i], qvel[i])

        self._map(one, count)
        # J_p qdd_p = -J_a qdd_a - Jdot qd (internal motions: Gauss's least constraint)
        c = -(np.einsum("mra,ma->mr", ja, qdd) + gamma)[:, :, None]
        lin = None
        if self.n_internal:
            lin = (np.einsum("mpa,ma->mp", m_pa, qdd) + bias[:, self._pdof])[:, :, None]
        qacc = np.zeros((count, m.nv))
        qacc[:, self._adof] = qdd
        qacc[:, self._pdof] = self._passive_solve(b, c, lin)[:, :, 0]
        tree = np.einsum("mij,mj->mi", b.mass, qacc) + bias
        b.tau = tree[:, self._adof] + np.einsum("mpa,mp->ma", gp, tree[:, self._pdof])
        return b, qvel

    def _velocity_terms(
        self, d: Any, qpos: np.ndarray, qvel: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Jdot qd of the equality rows and the tree bias c(q, qd) - passive forces at one
        closed state (pass 2)."""
        m = self.model
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        gamma = self._jdot_qd(d)
        bias = np.zeros(m.nv)
        mujoco.mj_rne(m, d, 0, bias)
        mujoco.mj_passive(m, d)
        return gamma, bias - d.qfrc_passive

    def _jdot_qd(self, d: Any, mode: str | None = None) -> np.ndarray:
        """Jdot qd of the equality rows at the state in ``d`` (kinematics, com and
        ``mj_comVel`` done): ``mj_jacDot`` for connect rows, central differences of J
        along qd for the others (or all, ``_jdot_mode = "fd"``)."""
        m = self.model
        out = np.zeros(self._nrows)
        qvel = np.array(d.qvel)
        if (mode or self._jdot_mode) == "exact":
            # connect rows are jac(p1, b1) - jac(p2, b2) of the two anchor points
            if self._site_rows.size:
                pts = d.site_xpos[self._site_ids.ravel()]
                buf = np.empty((pts.shape[0], 3, m.nv))
                for i, b in enumerate(self._site_bodies):
                    mujoco.mj_jacDot(m, d, buf[i], None, pts[i], b)
                out[self._site_rows] = ((buf[0::2] - buf[1::2]) @ qvel).ravel()
            jp1 = np.zeros((3, m.nv))
            jp2 = np.zeros((3, m.nv))
            for rows, _, b1, b2, e in self._body_conn:
                p1 = d.xpos[b1] + d.xmat[b1].reshape(3, 3) @ m.eq_data[e, 0:3]
                p2 = d.xpos[b2] + d.xmat[b2].reshape(3, 3) @ m.eq_data[e, 3:6]
                mujoco.mj_jacDot(m, d, jp1, None, p1, b1)
                mujoco.mj_jacDot(m, d, jp2, None, p2, b2)
                out[rows] = (jp1 - jp2) @ qvel
            fd_rows = self._fd_rows
        else:
            fd_rows = np.arange(self._nrows)
        vmax = float(np.max(np.abs(qvel), initial=0.0))
        if fd_rows.size and vmax > 0.0:
            qpos = np.array(d.qpos)
            h = _FD_STEP / vmax
            jacs = []
            for sign in (1.0, -1.0):
                d.qpos[:] = qpos
                mujoco.mj_integratePos(m, d.qpos, qvel, sign * h)
                mujoco.mj_fwdPosition(m, d)
                jacs.append(self._jac(d).copy())
            out[fd_rows] = ((jacs[0] - jacs[1]) @ qvel / (2.0 * h))[fd_rows]
            d.qpos[:] = qpos
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            mujoco.mj_comVel(m, d)
        return out

    def _singularity(self, b: _Batch) -> np.ndarray:
        """Inverse condition number sigma_r / sigma_1 (M,) of the scaled passive block
        J_p diag(1/L or 1), r its structural rank (home pose); 0 where unassembled."""
        if self._rank == 0:
            return np.where(b.ok, 1.0, 0.0)
        jp = b.jac[:, :, self._pdof] * self._col_scale[self._pdof]
        s = np.linalg.svd(jp, compute_uv=False)
        out = s[:, self._rank - 1] / np.maximum(s[:, 0], 1e-300)
        return np.where(b.ok, np.clip(out, 0.0, 1.0), 0.0)

    def motion(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, *, singularity: bool = False
    ) -> RobotMotion:
        """Inverse dynamics of joint-first states (n, M): closure, inverse dynamics of the
        tree, projection; compiled (:attr:`tree_path`) where it can, else
        :meth:`reference_motion`.

        States are solved in order (warm start from the previous one); a state whose
        closure fails gets NaN and ``ok = False``. ``singularity``: the measure of
        ``docs/mjcf.md`` (inverse condition number of the scaled passive Jacobian).
        """
        q, qd, qdd = (np.asarray(x, dtype=float) for x in (q, qd, qdd))
        if q.ndim != 2 or q.shape[0] != self.n or qd.shape != q.shape or qdd.shape != q.shape:
            raise ParapathInputError(
                f"motion takes joint-first arrays of shape ({self.n}, M), got {q.shape}, "
                f"{qd.shape}, {qdd.shape}"
            )
        fast = self.tree_path.motion(q, qd, qdd, singularity)
        return self.reference_motion(q, qd, qdd, singularity=singularity) if fast is None else fast

    def reference_motion(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, *, singularity: bool = False
    ) -> RobotMotion:
        """:meth:`motion` by MuJoCo per state (``mj_fwdPosition``, ``mj_rne``): the
        reference of the compiled path."""
        q, qd, qdd = (np.asarray(x, dtype=float) for x in (q, qd, qdd))
        with np.errstate(all="ignore"):
            b, _ = self._closure(q.T, qd.T, qdd.T)
            assert b.tau is not None
            ok = b.ok & np.isfinite(b.tau).all(axis=1)
            tau = np.where(ok[:, None], b.tau, np.nan).T.copy()
            passive = np.where(ok[:, None], b.qpos[:, self._pqpos], np.nan).T.copy()
            sing = self._singularity(b) if singularity else None
        return RobotMotion(tau=tau, ok=ok, passive=passive, singularity=sing)

    def mujoco_agreement(self, seed: int = 0) -> float:
        """Max |tau - tau_fwd| / peak |tau|: the efforts of :meth:`motion` against MuJoCo's
        constrained forward dynamics with hard closures.

        States: the rest-to-rest cubic of :attr:`check_move` in 1 s (21 instants), 12
        seeded random states in :attr:`check_region` (rates N(0, 1), accelerations N(0, 5)
        per SI unit) and the same poses at rest. At each state the efforts are applied to
        the tree and MuJoCo's mass matrix (``mj_fullM``), bias and passive forces
        (``mj_fwdVelocity``), the equality Jacobian and Jdot qd by central differences of
        J give the accelerations, ``[M, -J^T; J, 0] [qacc; lambda] = [S tau - c; -Jdot qd]``
        (least squares). The error is the reduced mass matrix ``G^T M G`` times the
        difference of the actuated accelerations from the commanded ones, N m (N).
        """
        from ...trajectory import polynomial_trajectory

        lo, hi = self.check_region
        start, end = self.check_move
        traj = polynomial_trajectory(start, end, 1.0)
        t = np.linspace(0.0, 1.0, 21)
        path = [traj.evaluate(t, k) for k in range(3)]
        rng = np.random.default_rng(seed)
        qr = rng.uniform(lo, hi, (12, self.n))
        rand = [qr, rng.normal(0.0, 1.0, qr.shape), rng.normal(0.0, 5.0, qr.shape)]
        q = np.concatenate([path[0], rand[0], qr])
        qd = np.concatenate([path[1], rand[1], 0 * qr])
        qdd = np.concatenate([path[2], rand[2], 0 * qr])
        mo = self.motion(q.T, qd.T, qdd.T)
        if not mo.ok.all():
            return float("inf")
        b, qvel = self._closure(q, qd, None)
        assert b.gp is not None
        m = self.model
        d = mujoco.MjData(m)
        worst = 0.0
        for i in range(q.shape[0]):
            d.qpos[:] = b.qpos[i]
            d.qvel[:] = qvel[i]
            mujoco.mj_fwdPosition(m, d)
            mujoco.mj_fwdVelocity(m, d)
            full = np.zeros((m.nv, m.nv))
            mujoco.mj_fullM(m, d, full)
            jac = self._jac(d).copy()
            gamma = self._jdot_qd(d, "fd")
            force = d.qfrc_passive - d.qfrc_bias
            force[self._adof] += mo.tau[:, i]
            kkt = np.block([[full, -jac.T], [jac, np.zeros((self._nrows, self._nrows))]])
            sol = np.linalg.lstsq(kkt, np.r_[force, -gamma], rcond=None)[0]
            err = sol[self._adof] - qdd[i]
            g = np.zeros((m.nv, self.n))
            g[self._adof] = np.eye(self.n)
            g[self._pdof] = b.gp[i]
            worst = max(worst, float(np.max(np.abs(g.T @ full @ g @ err))))
        peak = float(np.max(np.abs(mo.tau)))
        return worst / peak if peak > 0 else worst

    def _platform_frame(self, d: Any) -> tuple[np.ndarray, np.ndarray]:
        kind, i = self._platform
        if kind == "site":
            return np.array(d.site_xpos[i]), np.array(d.site_xmat[i]).reshape(3, 3)
        return np.array(d.xpos[i]), np.array(d.xmat[i]).reshape(3, 3)

    def platform_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Platform frame position (..., 3), m, and Z-Y-X angles (..., 3), rad, of q (..., n);
        NaN where the closure fails."""
        q = np.asarray(q, dtype=float)
        rows = self._rows(q, "q")
        pos = np.full((rows.shape[0], 3), np.nan)
        ang = np.full((rows.shape[0], 3), np.nan)

        def one(work: _Work, i: int) -> None:
            if self._assemble(work, rows[i]):
                p, r = self._platform_frame(work.data)
                pos[i], ang[i] = p, euler_zyx_from_matrix(r)

        self._map(one, rows.shape[0])
        shape = (*q.shape[:-1], 3)
        return pos.reshape(shape), ang.reshape(shape)

    @property
    def has_damping(self) -> bool:
        """The file has joint damping (which :meth:`dissipated_power` accounts for)."""
        return bool(np.any(self.model.dof_damping > 0))

    def dissipated_power(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Power (...,), W, that the joint dampers of the file take out of the mechanism,
        ``v^T diag(damping) v`` with the closure velocities v (0 without damping)."""
        q = np.asarray(q, dtype=float)
        qr, qdr = self._rows(q, "q"), self._rows(np.broadcast_to(qd, q.shape), "qd")
        with np.errstate(all="ignore"):
            b, qvel = self._closure(qr, qdr, None)
            out = np.where(
                b.ok, np.einsum("mi,i,mi->m", qvel, self.model.dof_damping, qvel), np.nan
            )
        return out.reshape(q.shape[:-1])

    def mechanical_energy(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Kinetic plus potential energy (...,), J: ``mj_energyPos`` (gravity and the
        file's springs) at the closed pose plus
        qvel^T M qvel / 2 (what ``mj_energyVel`` computes) with the closure velocities;
        no inverse dynamics."""
        q = np.asarray(q, dtype=float)
        qr, qdr = self._rows(q, "q"), self._rows(np.broadcast_to(qd, q.shape), "qd")
        with np.errstate(all="ignore"):
            b, qvel = self._closure(qr, qdr, None, energy=True)
            kin = 0.5 * np.einsum("mi,mij,mj->m", qvel, b.mass, qvel)
            out = np.where(b.ok, b.epot + kin, np.nan)
        return out.reshape(q.shape[:-1])

    def inverse_kinematics(
        self,
        position: np.ndarray,
        reference: np.ndarray | None = None,
        orientation: np.ndarray | None = None,
    ) -> np.ndarray:
        """Actuated coordinates (n,) that put the platform frame at ``position`` (3,), m,
        and, if given, at Z-Y-X angles ``orientation`` (3,), rad
        (:func:`.ik.inverse_kinematics`)."""
        from .ik import inverse_kinematics

        return inverse_kinematics(self, position, reference, orientation)

    def skeleton(self, q: np.ndarray) -> Skeleton:
        """The drawable mechanism at states q (n, M) (:func:`.drawing.skeleton`)."""
        from .drawing import skeleton

        return skeleton(self, q)
