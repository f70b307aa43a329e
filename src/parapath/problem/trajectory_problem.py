"""The trajectory optimisation problem of the paper (Eqs. 7-14): the composition.

A design vector holds the free control points of the robot's actuated-joint splines (SI;
those the rest-to-rest conditions fix are not design variables) followed by the travel time
T (s). The robot enters only through the robot protocol
(:class:`parapath.robots.base.RobotModel`): its joints, limits and batched inverse dynamics.
:class:`TrajectoryProblem` holds the definition and composes the package's parts: the task
and its checks (:mod:`.task`), the limits as constraint objects (:mod:`.limits`), the
sampling of designs (:mod:`.sampling`), the dynamics (:mod:`.dynamics`), the energy
(:mod:`.energy`), the batched evaluation (:mod:`.evaluation`) and the continuous-time check
(:mod:`.dense`). Formulas: ``docs/problem.md``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from ..actuators import ActuatorSet
from ..core.errors import ParapathInputError
from ..core.validation import (
    check_design_array,
    check_guess_shape,
    check_int,
    check_n_samples,
    check_weights,
)
from ..robots.base import RobotModel
from ..trajectory import DEGREE, RestToRest, SplineTrajectory, refine_control_points
from . import dense, derivatives, evaluation, linearisation, sampling
from . import task as task_checks
from .compiled_eval import CompiledKernel, KernelChoice, choose_kernel, pack_drive
from .dense import DenseCheck
from .dynamics import dynamics, sampled_states
from .energy import EnergyMeasure, energy_unit
from .evaluation import Evaluation
from .limits import Constraint, Limits, build_constraints, group_names
from .path import PathLimits
from .sampling import DEFAULT_SAMPLES_PER_SPAN, Sampling
from .task import Task

__all__ = ["DEFAULT_N_CTRL", "TIME_DOMINANT_W2", "TrajectoryProblem"]

#: Control points per joint when none is given.
DEFAULT_N_CTRL = 8
#: A problem whose n_ctrl was not given and whose (normalised) time weight w2 is at least
#: this lets the optimiser refine the spline itself (:attr:`TrajectoryProblem.auto_refine`).
TIME_DOMINANT_W2 = 0.9


@dataclass(frozen=True, eq=False)
class TrajectoryProblem:
    """The paper's problem: minimise w1 E/E0 + w2 T/T0 over splines and travel time.

    Parameters
    ----------
    robot : RobotModel
        The robot (parapath.robots; CaPaMan's ``robots.capaman.model.Robot`` data is wrapped).
    task : Task
        Start and end crank angles (rest to rest).
    weights : (float, float)
        (w1, w2); normalised to sum to one so that f(guess) = 1.
    energy_measure : EnergyMeasure or str
    limits : Limits
    time_guess : float, s
        Travel time T0 of the guess trajectory (paper: 2 s).
    n_ctrl : int, optional
        Control points per crank, m (>= 5, or >= 7 with zero end accelerations). Not given:
        ``DEFAULT_N_CTRL`` (8), and with a time-dominant weighting (w2 >=
        ``TIME_DOMINANT_W2``) :func:`parapath.minimize` refines the spline itself
        (:attr:`auto_refine`, ``docs/optimizers.md``).
    n_samples : int, optional
        Uniform time samples N for the quadrature and the constraints (odd). Default:
        ``samples_per_span`` per knot span, so that the grid follows the spline when
        ``n_ctrl`` grows (101 at the default ``n_ctrl = 8``). A value below
        ``MIN_SAMPLES_PER_SPAN`` per span is refused.
    samples_per_span : int
        Samples per knot span of the default grid (default 25).
    constraint_points : tuple of float
        Extra normalised times u in [0, 1] at which every limit is also imposed (not used by
        the quadrature): the refined constraint set of the continuous-time check
        (:meth:`dense_check`, :meth:`refined`).
    zero_acceleration : bool
        Also impose zero crank accelerations at both ends.
    guess_shape : float
        Shape parameter c of the guess polynomial 3u^2 - 2u^3 + c u^2 (1 - u)^2.
    path : PathLimits, optional
        Cartesian limits on the platform centre: keep-out boxes (group ``path``) and via
        points (group ``via``); ``docs/problem.md``, section 9. The platform positions are
        sampled only when it is given.
    kernel : {"auto", "numpy", "compiled"}, optional
        Which evaluation kernel runs :meth:`evaluate` (``docs/kernels.md``): the robot's
        compiled (numba) kernel where there is one (``"auto"``), always the numpy reference
        (``"numpy"``), or the compiled one or an error (``"compiled"``). Default: the
        environment variable ``PARAPATH_KERNEL``, else ``"auto"``. Same results to 1e-12.
    actuators : ActuatorSet, optional
        The drives (motor, gearbox, regeneration: ``docs/actuators.md``): needed by the
        electrical energy measures; their motor torque, current and speed limits become the
        constraint groups ``motor_torque``, ``motor_current``, ``motor_speed``.
    """

    robot: RobotModel = field(default_factory=task_checks.default_robot)
    task: Task = field(
        default_factory=lambda: Task.from_degrees((60.0, 50.0, 80.0), (90.0, 120.0, 100.0))
    )
    weights: tuple[float, float] = (0.8, 0.2)
    energy_measure: EnergyMeasure = EnergyMeasure.ABSOLUTE
    limits: Limits = field(default_factory=Limits)
    time_guess: float = 2.0
    # None (the default): not given, DEFAULT_N_CTRL; __post_init__ stores the int, so the
    # attribute is an int for every reader (hence the cast of the default).
    n_ctrl: int = cast(int, None)
    # None (the default): the grid of samples_per_span; __post_init__ stores the int.
    n_samples: int | None = None
    zero_acceleration: bool = False
    guess_shape: float = 0.0
    samples_per_span: int = DEFAULT_SAMPLES_PER_SPAN
    constraint_points: tuple[float, ...] = ()
    path: PathLimits | None = None
    kernel: KernelChoice | None = None
    actuators: ActuatorSet | None = None

    # Derived in __post_init__ (not arguments; dataclasses.replace derives them anew).
    _sampling: Sampling = field(init=False, repr=False)
    _constraints: tuple[Constraint, ...] = field(init=False, repr=False)
    _x_guess: np.ndarray = field(init=False, repr=False)
    _power_scale: float = field(init=False, repr=False)
    _e0: float = field(init=False, repr=False)
    _compiled: CompiledKernel | None = field(init=False, repr=False)
    _drive: np.ndarray | None = field(init=False, repr=False)
    _n_ctrl_default: bool = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._check_arguments()
        robot, start, end = self.robot, self.task.start, self.task.end
        task_checks.check_task(robot, self.task, self.limits, self.time_guess)
        task_checks.check_actuators(robot, self.actuators, self.energy_measure)
        task_checks.check_endpoints(robot, self.task, self.limits)
        task_checks.check_holding_drives(robot, self.task, self.actuators)
        task_checks.check_path(robot, self.task, self.path)
        rest = RestToRest(start, end, self.n_ctrl, self.zero_acceleration)
        self._set("_sampling", Sampling(rest, self.constraint_points))
        self._set("_constraints", build_constraints(robot, self.limits, self.path, self.actuators))
        x0 = sampling.guess_design(rest, start, end, self.guess_shape, self.time_guess)
        self._set("_x_guess", x0)
        power_scale, e0 = evaluation.guess_energy(self, x0)
        self._set("_power_scale", power_scale)  # W: the unit of `smoothing`
        self._set("_e0", e0)
        choice, kernel = choose_kernel(self)
        self._set("kernel", choice)
        self._set("_compiled", kernel)
        # The drive model as the compiled kernel's float vector (packed once).
        self._set("_drive", pack_drive(self.actuators) if kernel is not None else None)

    def _set(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)

    def _check_arguments(self) -> None:
        """Normalise and check the arguments that need no robot evaluation."""
        self._set("robot", task_checks.as_robot_model(self.robot))
        if self.path is not None and not isinstance(self.path, PathLimits):
            raise ParapathInputError(
                f"path = {self.path!r} must be a parapath.problem.PathLimits or None"
            )
        if self.path is not None and not self.path.active:
            self._set("path", None)
        self._set("energy_measure", EnergyMeasure.parse(self.energy_measure))
        # Normalised to sum to one (dividing by the larger first: no overflow at 1e308).
        self._set("weights", check_weights(self.weights))
        self._set("guess_shape", check_guess_shape(self.guess_shape))
        self._set("_n_ctrl_default", self.n_ctrl is None)
        n_ctrl = DEFAULT_N_CTRL if self.n_ctrl is None else self.n_ctrl
        self._set("n_ctrl", sampling.check_n_ctrl_for(n_ctrl, self.zero_acceleration))
        sps = sampling.check_samples_per_span(self.samples_per_span)
        self._set("samples_per_span", sps)
        self._set("n_samples", sampling.resolve_n_samples(self.n_samples, self.n_ctrl, sps))
        self._set("constraint_points", sampling.check_constraint_points(self.constraint_points))

    # ------------------------------------------------------------------ design vector

    @property
    def auto_refine(self) -> bool:
        """Whether the optimiser may refine the spline itself: n_ctrl was not given and the
        weighting is time-dominant (w2 >= ``TIME_DOMINANT_W2``)."""
        return self._n_ctrl_default and self.weights[1] >= TIME_DOMINANT_W2

    def with_weights(self, weights: tuple[float, float]) -> TrajectoryProblem:
        """The same problem (and control-point count) with another weighting (w1, w2)."""
        return dataclasses.replace(self, weights=weights)

    def at_n_ctrl(self, n_ctrl: int) -> TrajectoryProblem:
        """The same problem with ``n_ctrl`` control points per joint (and the default grid
        of ``samples_per_span`` per span; the constraint points are kept)."""
        return dataclasses.replace(self, n_ctrl=int(n_ctrl), n_samples=None)

    def refine_design(self, x: np.ndarray, n_ctrl: int) -> tuple[TrajectoryProblem, np.ndarray]:
        """The problem at ``n_ctrl`` control points and the design x carried over to it.

        Knot insertion when the spline spaces are nested (the span count of ``n_ctrl`` a
        multiple of this problem's: the same trajectory to rounding), else the least-squares
        projection (``parapath.trajectory.refine_control_points``); T is kept.

        Parameters
        ----------
        x : array-like (n_var,)
        n_ctrl : int
            At least this problem's ``n_ctrl``.

        Returns
        -------
        (TrajectoryProblem, ndarray (n_var of the new problem,))
        """
        if int(n_ctrl) < self.n_ctrl:
            raise ParapathInputError(
                f"n_ctrl = {n_ctrl} is below the problem's {self.n_ctrl}: refinement only adds "
                "control points"
            )
        fine = self.at_n_ctrl(n_ctrl)
        x = self.check_x(x)[:1]
        cp = self._sampling.control_points(x)[0]  # (n, m)
        cp_fine = refine_control_points(cp, fine.n_ctrl, self.rest_to_rest.n_fixed_per_end)
        free = fine.rest_to_rest.free_points(cp_fine).ravel()
        x_fine = np.concatenate([free, x[0, -1:]])
        return fine, np.clip(x_fine, fine.lower, fine.upper)

    @property
    def n_grid(self) -> int:
        """N, the size of the quadrature grid (``n_samples`` as resolved)."""
        return cast(int, self.n_samples)

    @property
    def n_spans(self) -> int:
        """Knot spans of each joint spline: n_ctrl - 4."""
        return int(self.n_ctrl) - DEGREE

    @property
    def n_joints(self) -> int:
        """Actuated joints of the robot, n."""
        return len(self.robot.actuated)

    @property
    def constraint_names(self) -> tuple[str, ...]:
        """Violation groups, in the column order of :attr:`Evaluation.violation`."""
        return group_names(self.robot, self.path, self.actuators)

    @property
    def constraints(self) -> tuple[Constraint, ...]:
        """Every limit as a constraint object (:func:`.limits.build_constraints`)."""
        return self._constraints

    @property
    def sampling(self) -> Sampling:
        """The map from design vectors to sampled joint states."""
        return self._sampling

    @property
    def rest_to_rest(self) -> RestToRest:
        """The rest-to-rest parametrisation of the control points."""
        return self._sampling.rest

    @property
    def n_free(self) -> int:
        """Free control points per joint."""
        return self.rest_to_rest.n_free

    @property
    def n_var(self) -> int:
        """Number of design variables: n_joints n_free + 1."""
        rest = self.rest_to_rest  # its joint count is the robot's (checked at construction)
        return rest.n_joints * rest.n_free + 1

    @property
    def lower(self) -> np.ndarray:
        """Lower bounds of the design vector (joint limits joint-major, then s)."""
        lo = np.repeat([j.lower for j in self.robot.actuated], self.n_free)
        return np.concatenate([lo, [self.limits.time_min]])

    @property
    def upper(self) -> np.ndarray:
        """Upper bounds of the design vector (joint limits joint-major, then s)."""
        hi = np.repeat([j.upper for j in self.robot.actuated], self.n_free)
        return np.concatenate([hi, [self.limits.time_max]])

    @property
    def x_guess(self) -> np.ndarray:
        """Design vector of the guess trajectory (f = 1 there)."""
        return self._x_guess.copy()

    @property
    def x_starts(self) -> np.ndarray:
        """Starting designs for optimizers: the guess shape at T0, T_min and T_max, (3, n_var).

        The energy hardly depends on the time scaling for a gravity-dominated robot, so the
        cheapest good starts are the guess stretched to either time bound.
        """
        xs = np.repeat(self.x_guess[None, :], 3, axis=0)
        xs[1, -1] = self.limits.time_min
        xs[2, -1] = self.limits.time_max
        return xs

    @property
    def energy_guess(self) -> float:
        """E0, the guess trajectory's energy (unit of the energy measure)."""
        return self._e0

    @property
    def energy_unit(self) -> str:
        """Unit of E for this problem's energy measure and robot (``torque_squared``:
        N^2 m^2 s for revolute actuators, N^2 s for prismatic ones)."""
        return energy_unit(self.energy_measure, self.robot)

    @property
    def power_scale(self) -> float:
        """The guess's mean absolute joint power, W: the unit of ``smoothing``."""
        return self._power_scale

    @property
    def compiled_kernel(self) -> CompiledKernel | None:
        """The robot's compiled kernel when :meth:`evaluate` runs on it, else None."""
        return self._compiled

    @property
    def drive_vector(self) -> np.ndarray | None:
        """The drive model packed for the compiled kernel (None on numpy)."""
        return self._drive

    def cost(self, energy: np.ndarray, T: np.ndarray) -> np.ndarray:
        """The cost ``w1 E / E0 + w2 T / T0`` of energies and travel times (P,)."""
        w1, w2 = self.weights
        return w1 * energy / self.energy_guess + w2 * T / self.time_guess

    def check_x(self, x: np.ndarray) -> np.ndarray:
        """Validate a design array of shape (n_var,) or (P, n_var); returns (P, n_var).

        Real and finite, with travel time T > 0 (a T outside the time bounds is allowed:
        it gives a ``time`` violation).
        """
        return check_design_array(x, self.n_var)

    def trajectory(self, x: np.ndarray) -> SplineTrajectory:
        """The spline trajectories of design vectors (P, n_var) -> batch (P,)."""
        x = self.check_x(x)
        return SplineTrajectory(self._sampling.control_points(x), x[:, -1])

    def holding_torque(self) -> np.ndarray:
        """Efforts that hold the start and end poses at rest, shape (2, n), N m (or N)."""
        return task_checks.holding_torque(self.robot, self.task)

    # --------------------------------------------------------------------- evaluation

    def evaluate(
        self,
        x: np.ndarray,
        *,
        n_samples: int | None = None,
        sample_constraints: bool = False,
        smoothing: float = 0.0,
    ) -> Evaluation:
        """Evaluate a population of design vectors in one batched call.

        Parameters
        ----------
        x : array-like, shape (P, n_var) or (n_var,)
        n_samples : int, optional
            Override the sample count (odd), e.g. to check a result on a finer grid.
        sample_constraints : bool
            Also return the per-sample constraints ``g`` (same pass, no extra cost).
        smoothing : float
            Relative smoothing of the |.| in the energy (0 = exact), as a fraction of the
            guess trajectory's mean absolute crank power; for gradient methods.

        Returns
        -------
        Evaluation
            Finite f, E, T for every individual; an individual that leaves the assembly
            region gets a positive ``assembly`` violation (its unassembled samples
            contribute no energy), never NaN.
        """
        x = self.check_x(x)
        n = self.n_grid if n_samples is None else check_n_samples(n_samples)
        ev = evaluation.evaluate(self, x, n, sample_constraints, smoothing)
        if sample_constraints and n_samples is None and x.shape[0] == 1:
            # The derivatives at this design (SLSQP asks for them where it has just asked
            # for the value) reuse this evaluation.
            linearisation.remember(self, x, float(smoothing), ev)
        return ev

    def sample_constraints(self, x: np.ndarray) -> np.ndarray:
        """Per-sample constraints in g <= 0 form, normalised, for gradient methods.

        Returns
        -------
        ndarray, shape (P, n_g)
            Passive-joint limits (both bounds, every sample and joint), the singularity
            margin, and the optional torque and rate bounds, in that order. Actuated-joint
            limits are not included: the design-vector bounds imply them (convex hull).
            Samples that do not assemble give +1.
        """
        return self.evaluate(x, sample_constraints=True).g  # type: ignore[return-value]

    # ------------------------------------------------------------------ derivatives

    @property
    def has_exact_derivatives(self) -> bool:
        """:meth:`objective_gradient` and :meth:`constraint_jacobian` are exact (to
        rounding, almost everywhere for the exact |.| and max(., 0)): the optimizers use
        them instead of finite differences (``docs/optimizers.md``, "Derivatives")."""
        return True

    def objective_gradient(
        self, x: np.ndarray, *, smoothing: float = 0.0
    ) -> tuple[float, np.ndarray]:
        """The cost f of one design (n_var,) and its gradient (n_var,) (per unit of the
        design variables: rad or m, and s), with ``smoothing`` as in :meth:`evaluate`."""
        return derivatives.objective_gradient(self, x, smoothing)

    def constraint_jacobian(
        self, x: np.ndarray, *, smoothing: float = 0.0, rows: np.ndarray | None = None
    ) -> tuple[np.ndarray, Any]:
        """The per-sample constraints g (n_g,) of one design (:meth:`sample_constraints`)
        and their Jacobian, a ``scipy.sparse.csr_matrix`` (n_g, n_var); with ``rows``
        (indices into g) only those rows are filled, the others left empty."""
        return derivatives.constraint_jacobian(self, x, smoothing, rows=rows)

    def energy_breakdown(self, x: np.ndarray, n_samples: int | None = None) -> dict[str, Any]:
        """Where the electrical energy of one design goes (``docs/actuators.md``).

        Parameters
        ----------
        x : array-like, shape (n_var,)
        n_samples : int, optional
            Odd sample count of the quadrature (default: the problem's grid).

        Returns
        -------
        dict
            The terms of :meth:`parapath.actuators.ActuatorSet.breakdown` (J; the mean
            power in W), the peak motor torque (N m), current (A) and speed (rad/s) per
            drive, and the mechanical measures of the same samples; ``{}`` without a drive
            model.
        """
        return evaluation.energy_breakdown(self, x, n_samples)

    def states(self, x: np.ndarray, n_samples: int) -> dict[str, np.ndarray]:
        """Sampled states of one design vector on a uniform grid of n_samples.

        Returns a dict of arrays (N, n): ``q``, ``q_dot``, ``q_ddot``, ``q_dddot``, ``tau``,
        the robot's extras (CaPaMan: ``tau_p``, ``tau_m``); ``passive`` (N, n_p); ``ok``
        and ``t`` (N,).
        """
        x = self.check_x(x)[:1]
        return sampled_states(self, x, check_int("n_samples", n_samples, 2))

    def _samples(self, x: np.ndarray, n_samples: int, extra: bool = True) -> list[np.ndarray]:
        """Joint-first samples q, q_dot, q_ddot, q_dddot (n, P, N [+ K]) (benchmarks)."""
        return self._sampling.states(x, n_samples, extra)

    def _basis(self, n_samples: int, extra: bool) -> Any:
        """Banded basis (values (4, N [+ K], 5)) of the grid and the constraint points
        (tests)."""
        return self._sampling.basis(n_samples, extra)

    def _dynamics(self, x: np.ndarray, n_samples: int, singularity: bool) -> dict[str, Any]:
        """Sampled states and dynamics on the grid and the constraint points (tests)."""
        return dynamics(self, x, n_samples, singularity)

    # ------------------------------------------------------------ continuous time

    def dense_samples(self, duration: float) -> int:
        """Size of the dense grid for a travel time (s): >= 1 kHz and >= 32 per span."""
        return dense.dense_grid_size(float(duration), self.n_spans)

    def dense_check(self, x: np.ndarray) -> DenseCheck:
        """The continuous-time verdict on one design (docs/problem.md).

        Parameters
        ----------
        x : array-like, shape (n_var,)

        Returns
        -------
        DenseCheck
            Cost and energy on the dense grid, the worst value of every limit, and the
            hotspots to refine on where a limit is broken.
        """
        return self.dense_checks(np.atleast_2d(x)[:1])[0]

    def dense_checks(self, x: np.ndarray) -> list[DenseCheck]:
        """:meth:`dense_check` for a batch (P, n_var), each design on its own dense grid."""
        return dense.dense_checks(self, x)

    def refined(self, points: Sequence[float]) -> TrajectoryProblem:
        """The same problem with more constraint points (normalised times in [0, 1]).

        Points closer than 1e-9 to one already present are dropped; the quadrature, E0 and
        the design vector are unchanged, so a design means the same in both problems.
        """
        return dataclasses.replace(self, constraint_points=dense.refined_points(self, points))
