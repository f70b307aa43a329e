"""A robot's compiled kernel as the problem sees it: :class:`CompiledKernel`, the packing of
the problem's constraints and drive model into the drivers' tables, and the kernel choice.

Which path runs: ``PARAPATH_KERNEL=numpy`` (or ``TrajectoryProblem(kernel="numpy")``) forces
numpy; ``auto`` (the default) takes the compiled kernel when numba imports and the robot has
one. Without numba (not installed, or no wheel for the Python version) every problem runs on
numpy, with the same results.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Literal

import numpy as np

from .fused import _C_KEY, _D_HEAD, KEY_ROWS, MAX_DRIVES, REGENERATION_CODES
from .numba_jit import _nb

if TYPE_CHECKING:
    from .driver import Drivers

__all__ = [
    "KERNEL_CHOICES",
    "PARALLEL_MIN_CANDIDATES",
    "CompiledKernel",
    "KernelChoice",
    "MeasureCode",
    "kernel_choice",
    "pack_constraints",
    "pack_drive",
]

#: ``"auto"``: compiled where available; ``"numpy"``: always the numpy reference;
#: ``"compiled"``: compiled or an error naming why not.
KernelChoice = Literal["auto", "numpy", "compiled"]
KERNEL_CHOICES: tuple[str, ...] = ("auto", "numpy", "compiled")

#: Candidates from which the parallel driver is used (below: one thread; SLSQP's
#: finite-difference stencils are about n_var + 1 = 20 candidates). Measured with
#: ``benchmarks/bench_compiled.py --threshold`` (docs/kernels.md).
PARALLEL_MIN_CANDIDATES = 48


class MeasureCode:
    """Integer codes of the energy measures inside the drivers (EnergyMeasure order)."""

    ABSOLUTE = 0
    MEAN_ABSOLUTE_POWER = 1
    POSITIVE = 2
    TORQUE_SQUARED = 3
    NET = 4
    ELECTRICAL = 5
    MEAN_ELECTRICAL_POWER = 6

    BY_NAME: ClassVar[dict[str, int]] = {
        "absolute": 0,
        "mean_absolute_power": 1,
        "positive": 2,
        "torque_squared": 3,
        "net": 4,
        "electrical": 5,
        "mean_electrical_power": 6,
    }


def kernel_choice(choice: str | None = None) -> KernelChoice:
    """The kernel choice: ``choice`` if given, else ``PARAPATH_KERNEL``, else ``"auto"``.

    Raises ValueError naming the allowed values (the problem turns it into an input error).
    """
    value = choice if choice is not None else os.environ.get("PARAPATH_KERNEL", "auto")
    value = str(value).strip().lower() or "auto"
    if value not in KERNEL_CHOICES:
        raise ValueError(
            f"kernel = {value!r} is not known; use one of {', '.join(KERNEL_CHOICES)} "
            "(argument kernel= or environment variable PARAPATH_KERNEL)"
        )
    return value  # type: ignore[return-value]


# ------------------------------------------------------------------ Python side


def pack_constraints(
    constraints: Sequence[Any], n_samples: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """The problem's constraint objects as the drivers' tables.

    Returns ``(cint (C, 6) int64, cbound (C, kmax), cscale (C,), goff (C,) int64, n_g)``:
    key row, components, upper, absolute, needs_assembly, in g; the bounds; the scales; the
    column of each constraint's first g entry (blocks of k * n_samples, in order) and the
    number of g columns.
    """
    kmax = max([1, *(c.bound.size for c in constraints)])
    cint = np.zeros((len(constraints), 6), dtype=np.int64)
    cbound = np.zeros((len(constraints), kmax))
    cscale = np.ones(len(constraints))
    goff = np.zeros(len(constraints), dtype=np.int64)
    col = 0
    for i, c in enumerate(constraints):
        if c.over != "every":
            raise ValueError(f"constraint {c.name} (over = {c.over!r}) has no compiled form")
        k = c.bound.size
        cint[i] = (KEY_ROWS[c.key], k, c.upper, c.absolute, c.needs_assembly, c.gradient)
        cbound[i, :k] = c.bound
        cscale[i] = c.scale
        goff[i] = col
        if c.gradient:
            col += k * n_samples
    return cint, cbound, cscale, goff, col


_DRIVE_PARAMS = (
    "ratio",
    "efficiency",
    "rotor_inertia",
    "torque_constant",
    "resistance",
    "viscous",
    "coulomb",
)


def pack_drive(actuators: Any | None) -> np.ndarray:
    """A drive model (``parapath.actuators.ActuatorSet``, or None) as the drivers' float
    vector, so that every drive model shares one compiled signature.

    Returns
    -------
    ndarray (4 + 7 n,)
        n (0: no drive model), the regeneration mode (REGENERATION_CODES), the regeneration
        efficiency, the regularisation speed omega_s (rad/s); then ratio, efficiency, rotor
        inertia (kg m^2), torque constant (N m/A), resistance (ohm), viscous (N m s/rad) and
        Coulomb friction (N m), n values each. The motor limits travel as constraint bounds
        (:func:`pack_constraints`).
    """
    if actuators is None:
        return np.zeros(_D_HEAD)
    n = int(actuators.n_joints)
    if n > MAX_DRIVES:
        raise ValueError(
            f"the compiled kernels take at most {MAX_DRIVES} drives, got {n}; use kernel='numpy'"
        )
    head = [
        float(n),
        float(REGENERATION_CODES[str(actuators.regeneration.value)]),
        float(actuators.regeneration_efficiency),
        float(actuators.coulomb_speed),
    ]
    params = [np.asarray(getattr(actuators, k), dtype=float) for k in _DRIVE_PARAMS]
    return np.concatenate([np.array(head), *params])


@dataclass(frozen=True, eq=False)
class CompiledKernel:
    """A robot's compiled drivers and constants (what ``robot.compiled_kernel()`` returns,
    made by ``Drivers.kernel(consts)``).

    Attributes
    ----------
    consts : ndarray (K,)
        The robot's packed constants (the robot's kernel module defines the layout).
    drivers : parapath.kernels.driver.Drivers
        The robot's state loop and drivers, made from its state function
        (:func:`parapath.kernels.driver.robot_drivers`).
    """

    consts: np.ndarray
    drivers: Drivers
    #: :meth:`evaluate` compiles what it would, but the robot's state loop, and evaluates
    #: nothing (:meth:`shared_blocks`).
    shared_only: bool = False

    @property
    def name(self) -> str:
        """The robot kind, e.g. ``"capaman"``."""
        return self.drivers.name

    @property
    def n_joints(self) -> int:
        return self.drivers.n_joints

    @property
    def n_passive(self) -> int:
        return self.drivers.n_passive

    def inverse_dynamics(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
    ) -> dict[str, np.ndarray]:
        """Joint-first (n, M) states -> ``tau`` (n, M), ``passive`` (n_p, M), ``ok`` (M,),
        ``singularity`` (M,), by the compiled kernel (NaN where unassembled)."""
        q, qd, qdd = (np.ascontiguousarray(a, dtype=float) for a in (q, qd, qdd))
        m = q.shape[-1]
        tau = np.empty((self.n_joints, m))
        passive = np.empty((self.n_passive, m))
        ok = np.empty(m, dtype=np.bool_)
        sing = np.empty(m)
        self.drivers.motion(self.consts, q, qd, qdd, tau, passive, ok, sing)
        return {"tau": tau, "passive": passive, "ok": ok, "singularity": sing}

    def evaluate(
        self,
        cp: np.ndarray,
        T: np.ndarray,
        basis: Any,
        n_quad: int,
        weights: np.ndarray,
        measure: str,
        eps: float,
        tables: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int],
        want_g: bool,
        drive: np.ndarray | None = None,
    ) -> dict[str, Any]:
        """One fused pass over a population.

        Parameters
        ----------
        cp : ndarray (P, n, m)
            Control points (SI).
        T : ndarray (P,), s
        basis : banded basis (``parapath.trajectory.BandedBasis``)
            Spline basis and its first three derivatives at L normalised times (the first
            ``n_quad`` are the uniform quadrature grid), banded: ``start`` (L,) the first
            control point of each sample's span and ``values`` (4, L, W) the W non-zero
            basis values (W = 5; start 0 and W = m is the dense basis).
        weights : ndarray (n_quad,)
            Simpson weights of unit spacing.
        measure : str
            An ``EnergyMeasure`` value.
        eps : float, W
            Smoothing of |p| and max(p, 0) (0: exact).
        tables : the result of :func:`pack_constraints` for L samples.
        want_g : bool
            Also fill the per-sample constraints g (P, n_g).
        drive : ndarray, optional
            The drive model (:func:`pack_drive`): needed by the electrical measures and the
            motor constraints; None: no drive model.

        Returns
        -------
        dict with ``energy``, ``exact`` (P,), ``peak`` (P, n), ``n_ok`` (P,), ``cmax``
        (P, C) (largest excess of each constraint, -inf if none counted) and ``g``;
        ``{"compiled": bool}`` for a :meth:`shared_blocks` kernel.
        """
        cint, cbound, cscale, goff, n_g = tables
        drive = pack_drive(None) if drive is None else np.ascontiguousarray(drive, dtype=float)
        code = int(MeasureCode.BY_NAME[str(measure)])
        uses_drive = code >= MeasureCode.ELECTRICAL or bool(
            np.any(cint[:, _C_KEY] >= KEY_ROWS["motor_torque"])
        )
        if uses_drive and int(drive[0]) != self.n_joints:
            raise ValueError(
                f"measure {measure!r} or the motor constraints need a drive model of "
                f"{self.n_joints} drives (pack_drive), got {int(drive[0])}"
            )
        if not uses_drive:  # no motor rows to fill
            drive = pack_drive(None)
        n_pop = cp.shape[0]
        energy = np.zeros(n_pop)
        exact = np.zeros(n_pop)
        peak = np.zeros((n_pop, cp.shape[1]))
        n_ok = np.zeros(n_pop)
        cmax = np.full((n_pop, cint.shape[0]), -np.inf)
        g = np.empty((n_pop, n_g)) if want_g else np.empty((1, 1))
        threads = _nb.get_num_threads() if _nb is not None else 1
        parallel = n_pop >= PARALLEL_MIN_CANDIDATES and threads > 1
        args = (
            self.consts,
            np.ascontiguousarray(cp, dtype=float),
            np.ascontiguousarray(T, dtype=float),
            np.ascontiguousarray(basis.start, dtype=np.int64),
            np.ascontiguousarray(np.swapaxes(basis.values, 1, 2), dtype=float),
            int(n_quad),
            np.ascontiguousarray(weights, dtype=float),
            code,
            float(eps),
            drive,
            (cint, cbound, cscale, goff),
            bool(want_g),
            (energy, exact, peak, n_ok, cmax),
            g,
        )
        if self.shared_only:
            return {"compiled": not parallel and self.drivers.compile_shared(args)}
        (self.drivers.parallel if parallel else self.drivers.serial)(*args)
        return {
            "energy": energy,
            "exact": exact,
            "peak": peak,
            "n_ok": n_ok,
            "cmax": cmax,
            "g": g if want_g else None,
        }

    def shared_blocks(self) -> CompiledKernel:
        """This kernel with an ``evaluate`` that compiles, on a cold cache, the blocks the
        serial driver calls but the robot's state loop (:meth:`.driver.Drivers.compile_shared`)
        and evaluates nothing: it returns ``{"compiled": bool}``. What
        ``parapath.problem.compiled_eval.run_compiled`` takes to compile ahead."""
        return dataclasses.replace(self, shared_only=True)
