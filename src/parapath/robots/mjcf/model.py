"""A parallel robot read from an MJCF or URDF file, as a :class:`~parapath.robots.base.RobotModel`.

The file describes the mechanism as MuJoCo does: a spanning tree of bodies and joints, and
``equality`` constraints (``connect``, ``weld``, ``joint``, ...) that close the loops. Given
the names of the actuated joints, :class:`MjcfModel` reads the file (:mod:`.build`: locks
and closures; :mod:`.transmissions`: the file's actuators), finds an assembled home pose,
audits the mechanism (:mod:`.audit`) and answers the protocol with

* the closure of one state, :mod:`.closure` (Gauss-Newton on MuJoCo's equality rows,
  continuation, ``Jdot qd``);
* batches of states, :mod:`.dynamics` (velocity and acceleration closure, MuJoCo's
  Newton-Euler on the tree projected onto the actuated joints by virtual power);
* the independent check against MuJoCo's forward dynamics, :mod:`.agreement`.

The equations, the limits and a worked example are in ``docs/mjcf.md``. States are solved
in a Python loop (MuJoCo's calls are per state); a batch may be split over a thread pool
with one ``MjData`` per thread.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import mujoco
import numpy as np

from ...core.errors import ParapathInputError
from ..base import Joint, JointKind, RobotMotion
from ..skeleton import Skeleton
from .audit import audit, refusal
from .build import Closure, build_model, default_platform, read_closures, read_lock
from .closure import Layout, Work, assemble, equality_rows, jacobian, new_work, newton, residual
from .dynamics import Batch, Home, WorkPool, closure, passive_solve, positions, singularity
from .ik import euler_zyx_from_matrix
from .transmissions import FileActuator, coordinate_transmissions, read_actuators
from .tree import TreePath

__all__ = ["MjcfModel"]

_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)
_FREE = int(mujoco.mjtJoint.mjJNT_FREE)


#: Relative singular-value cut-off of the structural rank.
_RCOND = 1e-9


class MjcfModel:
    """A parallel robot from an MJCF file, as a :class:`~parapath.robots.base.RobotModel`.

    Build it with :meth:`from_file` (or ``robot_model("mjcf", {"file": ..., "actuated":
    [...]})``); see ``docs/mjcf.md`` for what the file must contain.

    Parameters
    ----------
    path : path-like
        The MJCF (or, ``urdf=True``, URDF) file.
    actuated : sequence of str or "from-file", optional
        Names of the actuated joints, in design-vector order: hinge (rad) or slide (m)
        joints, each with a ``range`` (their limits); ``"from-file"`` (the default when the
        file has ``<actuator>`` elements) takes the file's actuators.
    platform : str, optional
        A site or body name whose frame is the task's platform pose (position and Z-Y-X
        angles). Default: the body named ``platform``, else :func:`.build.default_platform` (a
        body the loop closures join).
    name : str, optional
        Display name (default: the MJCF ``model`` attribute).
    threads : int, optional
        Worker threads of :meth:`motion` (default 1: the per-state Python work around the
        MuJoCo calls holds the GIL, and on the idle 2-core VM two threads were 2.3x slower
        than one, ``benchmarks/bench_mjcf.py``).
    urdf : bool
        The file is a URDF (read by MuJoCo's URDF import).
    lock : sequence of str
        Passive joints locked at their reference positions (:mod:`.build`).
    closures : sequence of Closure or mappings
        Loop closures added between frames (:mod:`.build`).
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
        self._layout = self._index()
        self._home_state = self._find_home()
        self._pool = WorkPool(m, self._home, self._threads)
        self.audit = audit(self)
        why = refusal(self, self.audit)
        if why is not None:
            raise ParapathInputError(why)
        self._region, self._move = self._check_states()
        self._ratio, self._effort_limits = coordinate_transmissions(self)
        #: The compiled path of :meth:`motion` (``tree.py``), or why the reference runs.
        self.tree_path = TreePath(self)

    def _index(self) -> Layout:
        """The layout of the per-state functions: index arrays, scales, the passive joints
        (``passive``) and the Cholesky floor at qpos0 (refined at home)."""
        m = self.model
        act = [self._joint_id(j.name) for j in self._actuated]
        adof = np.array([m.jnt_dofadr[j] for j in act], dtype=int)
        passive = [
            j
            for j in range(m.njnt)
            if j not in act and m.jnt_type[j] in (_HINGE, _SLIDE) and m.jnt_limited[j]
        ]
        self._passive = tuple(
            Joint(
                mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}",
                JointKind.REVOLUTE if m.jnt_type[j] == _HINGE else JointKind.PRISMATIC,
                float(m.jnt_range[j, 0]),
                float(m.jnt_range[j, 1]),
            )
            for j in passive
        )
        self._pqpos = np.array([m.jnt_qposadr[j] for j in passive], dtype=int)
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
        probe = mujoco.MjData(m)
        mujoco.mj_fwdPosition(m, probe)
        if m.neq == 0 or int(probe.nefc) == 0:
            raise ParapathInputError(
                f"{self.kind.upper()} file {self.file.name} has no loop closure (no active "
                "<equality> connect or weld): parapath's MJCF robots are closed chains; add "
                "the equalities that close the loops (docs/mjcf.md)"
            )
        lay = Layout(
            model=m,
            nrows=int(probe.nefc),
            adof=adof,
            aqpos=np.array([m.jnt_qposadr[j] for j in act], dtype=int),
            pdof=np.setdiff1d(np.arange(m.nv), adof),
            length_scale=self.length_scale,
            col_scale=np.where(rot, 1.0 / self.length_scale, 1.0),
            act_scale=np.array(
                [
                    1.0 if j.kind is JointKind.REVOLUTE else 1.0 / self.length_scale
                    for j in self._actuated
                ]
            ),
            chol_floor=1.0,
        )
        jp0 = jacobian(lay, probe)[:, lay.pdof]
        lay.chol_floor = 1e-14 * float(np.sum(jp0 * jp0)) / max(min(jp0.shape), 1) + 1e-300
        # aliases read by the audit, the drawing and parapath info
        self._adof, self._aqpos, self._pdof = lay.adof, lay.aqpos, lay.pdof
        self._nrows, self._col_scale = lay.nrows, lay.col_scale
        return lay

    def _find_home(self) -> Home:
        """The assembled home pose: keyframe ``home`` (else the first keyframe, else qpos0)
        closed by Newton at its actuated coordinates; its equality rows, Jacobian, mass
        matrix and the structural rank of the passive block there."""
        m, lay = self.model, self._layout
        k = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home"))
        if k < 0 and m.nkey > 0:
            k = 0
        qpos = m.key_qpos[k].copy() if k >= 0 else m.qpos0.copy()
        d = new_work(m, qpos).data
        if not newton(lay, d, qpos[lay.aqpos]):
            raise ParapathInputError(
                f"MJCF file {self.file.name}: its home configuration (keyframe 'home', the "
                "first keyframe or qpos0) does not assemble; add a keyframe 'home' with an "
                "assembled qpos"
            )
        self._home = d.qpos.copy()
        lay.rows = equality_rows(lay, d)
        jac = jacobian(lay, d).copy()
        mass = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, mass)
        jp = jac[:, lay.pdof]
        normal = jp.T @ jp if lay.nrows >= lay.pdof.size else jp @ jp.T
        # Pivot floor of the Newton steps' Cholesky factorisation (1e-14 of the mean pivot
        # at the home pose).
        lay.chol_floor = 1e-14 * float(np.trace(normal)) / max(normal.shape[0], 1) + 1e-300
        s_p = np.linalg.svd(jp * lay.col_scale[lay.pdof], compute_uv=False)
        rank = int(np.sum(s_p > _RCOND * (s_p[0] if s_p.size else 0.0)))
        #: Internal motions: passive motions the closure leaves free (e.g. a rod between
        #: two ball joints spinning about its axis), moved with minimum kinetic energy.
        self.n_internal = int(lay.pdof.size - rank)
        self._rank = rank
        return Home(self._home, jac, mass, rank, self.n_internal)

    def _check_states(
        self,
    ) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
        """The check region (custom numeric ``parapath_check_region``, else home +- 5 % of
        each range) and the check move (``parapath_check_move``, else 25 % to 75 % of the
        region's diagonal), each as (lower (n,), upper (n,))."""
        n = self.n
        check = self._custom("parapath_check_region", 2 * n)
        if check is None:
            lo = np.array([j.lower for j in self._actuated])
            hi = np.array([j.upper for j in self._actuated])
            qh = self._home[self._aqpos]
            w = 0.05 * (hi - lo)
            check = np.r_[np.maximum(qh - w, lo), np.minimum(qh + w, hi)]
        region = (check[:n].copy(), check[n:].copy())
        move = self._custom("parapath_check_move", 2 * n)
        if move is None:
            lo, hi = region
            move = np.r_[lo + 0.25 * (hi - lo), lo + 0.75 * (hi - lo)]
        return region, (move[:n].copy(), move[n:].copy())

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
        #: How the platform was chosen when the config names none (``parapath info``).
        self.platform_default: str | None = None
        if platform is None:
            b = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "platform"))
            if b < 0:
                b, why = default_platform(m)
                self.platform_default = why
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

    # -- the per-state and batch functions, bound to this robot ------------------------

    def _jac(self, d: Any) -> np.ndarray:
        return jacobian(self._layout, d)

    def _residual(self, d: Any) -> np.ndarray:
        return residual(self._layout, d)

    def _assemble(self, work: Work, qa: np.ndarray) -> bool:
        return assemble(self._layout, work, qa)

    def _map(self, fn: Callable[[Work, int], None], count: int) -> None:
        self._pool.map(fn, count)

    def _positions(self, qa: np.ndarray, energy: bool = False) -> Batch:
        return positions(self._layout, self._pool, qa, energy)

    def _passive_solve(self, b: Batch, c: np.ndarray, lin: np.ndarray | None = None) -> np.ndarray:
        return passive_solve(self._layout, b, c, lin, self.n_internal)

    def _closure(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray | None, energy: bool = False
    ) -> tuple[Batch, np.ndarray]:
        return closure(self._layout, self._pool, self._home_state, q, qd, qdd, energy)

    def _singularity(self, b: Batch) -> np.ndarray:
        return singularity(self._layout, self._rank, b)

    def _rows(self, q: np.ndarray, what: str) -> np.ndarray:
        a = np.asarray(q, dtype=float)
        if a.shape[-1:] != (self.n,):
            raise ParapathInputError(
                f"{what} must have shape (..., {self.n}) for the {self.name} robot, got {a.shape}"
            )
        return a.reshape(-1, self.n)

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

    def motion_partials(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, steps: np.ndarray
    ) -> dict[str, np.ndarray] | None:
        """The optimiser's per-state partials of joint-first states (n, L) of one
        trajectory, steps (3, n) of q, q_dot, q_ddot, by the compiled stencil
        (:mod:`._compiled_stencil`: the rate steps share the base closure); None where the
        compiled path does not run (the caller then differences :meth:`motion`)."""
        return self.tree_path.partials(q, qd, qdd, steps)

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
        constrained forward dynamics with hard closures (:func:`.agreement.mujoco_agreement`,
        its states :func:`.agreement.check_states`)."""
        from .agreement import mujoco_agreement

        return mujoco_agreement(self, seed)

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

        def one(work: Work, i: int) -> None:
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
