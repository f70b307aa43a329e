"""What every optimizer shares: the problem protocol, evaluation bookkeeping, the Result.

The algorithms never import the robot: they see a problem only through
:class:`OptimizationProblem` (bounds, a guess and a batched ``evaluate``), and, where the
problem has them, its exact derivatives (:class:`DifferentiableProblem`,
:func:`has_exact_derivatives`).
"""

from __future__ import annotations

import functools
import importlib.metadata
import inspect
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from scipy import sparse

__all__ = [
    "FEASIBILITY_TOL",
    "STALL_GENERATIONS",
    "STALL_RTOL",
    "BudgetExhausted",
    "DifferentiableProblem",
    "EvaluationCounter",
    "EvaluationLike",
    "History",
    "OptimizationProblem",
    "Progress",
    "Result",
    "best_index",
    "better",
    "feasibility_first_fitness",
    "feasibility_first_order",
    "has_exact_derivatives",
    "is_feasible",
    "package_versions",
    "ranking_violation",
    "run_notes",
]


class EvaluationLike(Protocol):
    """What an optimizer reads from a batched evaluation (read-only attributes).

    Optional attribute: ``f_exact`` (P,), the exact cost of a smoothed evaluation.
    """

    @property
    def f(self) -> np.ndarray: ...  # (P,)

    @property
    def energy(self) -> np.ndarray: ...  # (P,)

    @property
    def time(self) -> np.ndarray: ...  # (P,)

    @property
    def cv(self) -> np.ndarray: ...  # (P,) aggregate violation, 0 = feasible

    @property
    def g(self) -> np.ndarray | None: ...  # (P, n_g) per-sample constraints (g <= 0)


class OptimizationProblem(Protocol):
    """The interface the optimizers need (see parapath.problem.TrajectoryProblem).

    Optional: the exact derivatives of :class:`DifferentiableProblem` (``objective_gradient``,
    ``constraint_jacobian``, ``has_exact_derivatives``); test with
    :func:`has_exact_derivatives` before using them.
    """

    @property
    def n_var(self) -> int: ...

    @property
    def lower(self) -> np.ndarray: ...

    @property
    def upper(self) -> np.ndarray: ...

    @property
    def x_guess(self) -> np.ndarray: ...

    def evaluate(self, x: np.ndarray, *, sample_constraints: bool = False) -> EvaluationLike: ...


class DifferentiableProblem(OptimizationProblem, Protocol):
    """A problem with exact derivatives of its cost and per-sample constraints
    (``docs/optimizers.md``, "Derivatives").

    ``smoothing`` has the meaning of ``evaluate``'s (relative smoothing of the energy's
    |.| and max(., 0); 0: exact, whose derivative holds almost everywhere).
    """

    @property
    def has_exact_derivatives(self) -> bool: ...

    def objective_gradient(
        self, x: np.ndarray, *, smoothing: float = 0.0
    ) -> tuple[float, np.ndarray]:
        """The cost f and its gradient (n_var,) at one design x (n_var,)."""
        ...

    def constraint_jacobian(
        self, x: np.ndarray, *, smoothing: float = 0.0
    ) -> tuple[np.ndarray, Any]:
        """The per-sample constraints g (n_g,) (``evaluate(..., sample_constraints=True).g``)
        and their Jacobian, a ``scipy.sparse.csr_matrix`` (n_g, n_var), at one design x.

        It may also take ``rows`` (indices into g, or None for all): then only those rows
        need be filled (the local solver's working set), the others may be left empty."""
        ...


def has_exact_derivatives(problem: Any) -> bool:
    """Whether ``problem`` is a :class:`DifferentiableProblem` that says its derivatives
    are exact (else an optimizer falls back to finite differences of ``evaluate``)."""
    return bool(getattr(problem, "has_exact_derivatives", False)) and all(
        callable(getattr(problem, name, None))
        for name in ("objective_gradient", "constraint_jacobian")
    )


def _takes(fn: Any, name: str) -> bool:
    """Whether the callable ``fn`` has a parameter ``name``."""
    try:
        return name in inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False


#: Fewest design variables at which the local phase uses a problem's exact derivatives
#: instead of batched finite differences: 0, every size. Measured (CPU per gradient of f
#: and of every per-sample constraint, ``benchmarks/bench_derivatives.py``, 2026-12-21,
#: load 8-10 on 2 cores): with one linearisation per design and the compiled stencil and
#: chain, the exact pair costs 2.5 ms against 1.0 ms forward differences at n_var 13 and
#: is cheaper from n_var 37 on (3.3 / 4.5 ms; 18 / 262 ms at 289); Table 2's three
#: solves take 0.88 CPU-s exact against 1.01 with differences (the polish's central
#: differences cost 2 n + 1 designs), and on the Delta the exact solves converge (KKT
#: 8e-8) where the differences stall (2e-5). Was 64 when a derivative call cost 20-60 ms.
EXACT_DERIVATIVES_MIN_VARS = 0


#: Evaluations one call of ``objective_gradient`` or ``constraint_jacobian`` counts for in
#: ``n_evaluations`` and the budget.
DERIVATIVE_CALL_COST = 1


#: Aggregate violation below which a design counts as feasible. Normalised violations are
#: dimensionless; an optimum on an active constraint violates it by round-off (~1e-14).
FEASIBILITY_TOL = 1e-9


def is_feasible(cv: float) -> bool:
    """Feasible within :data:`FEASIBILITY_TOL`."""
    return cv <= FEASIBILITY_TOL


class BudgetExhausted(Exception):
    """Raised inside an evaluation when the evaluation budget is used up."""


@dataclass(frozen=True)
class Progress:
    """Passed to a user callback after each generation or iteration."""

    iteration: int
    n_evaluations: int
    best_f: float
    best_violation: float
    phase: str


@dataclass(frozen=True, eq=False)
class History:
    """Per-generation (or per-iteration) history of a run.

    Attributes
    ----------
    n_evaluations, best_f, mean_f, best_violation : ndarray (n_records,)
        Evaluations so far; best f (feasibility first); mean f of the generation's
        evaluated individuals; aggregate violation of the best.
    phase : tuple of str
        The phase of each record (e.g. ``"global"``, ``"local"``).
    """

    n_evaluations: np.ndarray
    best_f: np.ndarray
    mean_f: np.ndarray
    best_violation: np.ndarray
    phase: tuple[str, ...]

    def to_dict(self) -> dict[str, list]:
        """JSON-ready lists."""
        return {
            "n_evaluations": self.n_evaluations.tolist(),
            "best_f": self.best_f.tolist(),
            "mean_f": self.mean_f.tolist(),
            "best_violation": self.best_violation.tolist(),
            "phase": list(self.phase),
        }


def better(f_a: float, cv_a: float, f_b: float, cv_b: float) -> bool:
    """Feasibility-first order (feasible within FEASIBILITY_TOL beats infeasible)."""
    fa, fb = is_feasible(cv_a), is_feasible(cv_b)
    if fa and fb:
        return f_a < f_b
    if fa or fb:
        return fa
    return cv_a < cv_b


def ranking_violation(cv: np.ndarray) -> np.ndarray:
    """The violation the rankings use: 0 within :data:`FEASIBILITY_TOL`, else ``cv``, (P,).

    Every population method ranks with it (pymoo's ``G``, GAOT's violation, CMA-ES's
    fitness), so that "feasible" means the same as in :func:`is_feasible` everywhere.
    """
    cv = np.asarray(cv, dtype=float)
    return np.where(cv <= FEASIBILITY_TOL, 0.0, cv)


def feasibility_first_order(f: np.ndarray, cv: np.ndarray) -> np.ndarray:
    """Permutation that sorts a batch best first by constraint domination (Deb's rules).

    Feasible designs (``cv <= FEASIBILITY_TOL``) come first, by increasing ``f``; then the
    infeasible ones by increasing ``cv``, equal violations by increasing ``f``. Exact ties
    keep their original order (stable).

    Parameters
    ----------
    f : ndarray (P,)
        Cost (minimised).
    cv : ndarray (P,)
        Aggregate violation, >= 0.

    Returns
    -------
    ndarray of intp (P,)
    """
    # lexsort sorts by the last key first: violation (0 for every feasible design), then f.
    return np.lexsort((np.asarray(f, dtype=float), ranking_violation(cv)))


def best_index(f: np.ndarray, cv: np.ndarray) -> int:
    """Index of the best design of a batch in the feasibility-first order."""
    return int(feasibility_first_order(f, cv)[0])


def feasibility_first_fitness(f: np.ndarray, cv: np.ndarray) -> np.ndarray:
    """A scalar fitness that ranks a batch like :func:`feasibility_first_order`, (P,).

    Deb's parameter-free penalty (Deb 2000, "An efficient constraint handling method for
    genetic algorithms", CMAME 186): a feasible design keeps ``f``; an infeasible one gets
    ``f_worst + cv``, with ``f_worst`` the largest ``f`` of the batch's feasible designs (0 if
    there is none). So every feasible design of the batch beats every infeasible one, and
    infeasible designs are ordered by their violation (monotone in ``cv``). Used for CMA-ES,
    which needs one number per candidate and ranks the candidates of one generation.

    Parameters
    ----------
    f, cv : ndarray (P,)
        Cost and aggregate violation.

    Returns
    -------
    ndarray (P,)
        Finite wherever ``f`` of the feasible designs is finite.
    """
    f = np.asarray(f, dtype=float)
    v = ranking_violation(cv)
    feasible = v == 0.0
    finite = feasible & np.isfinite(f)
    f_worst = float(f[finite].max()) if finite.any() else 0.0
    # nextafter: an infeasible design stays strictly behind f_worst even when cv is below
    # the resolution of f_worst.
    penalised = np.maximum(f_worst + v, np.nextafter(f_worst, np.inf))
    return np.where(feasible, f, penalised)


#: A population run "stalls" when its best design (feasibility first: the best feasible f,
#: or the smallest violation while none is feasible) has not improved by more than
#: STALL_RTOL (relative) over the last STALL_GENERATIONS generations. The window matches
#: the period of pymoo's default termination (30 generations).
STALL_GENERATIONS = 30
STALL_RTOL = 1e-6


def run_notes(history: History, window: int = STALL_GENERATIONS) -> list[str]:
    """What a population run's message must add to its stopping reason.

    Parameters
    ----------
    history : History
        One record per generation (``EvaluationCounter.history``).
    window : int
        Generations without improvement that count as a stall.

    Returns
    -------
    list of str
        ``"no feasible design found (best violation ...)"`` if the best is infeasible, and
        ``"stalled: ..."`` if the best has not improved over the last ``window`` generations
        (improvement: the first feasible design, or a decrease of the best feasible f, or of
        the best violation while none is feasible, by more than ``STALL_RTOL`` relative).
    """
    n = len(history.best_f)
    if n == 0:
        return []
    f, v = history.best_f, history.best_violation
    feasible = v <= FEASIBILITY_TOL
    notes = []
    if not feasible[-1]:
        notes.append(f"no feasible design found (best violation {v[-1]:.3g})")
    # The last record that improved on the best of the previous improvement by more than
    # STALL_RTOL (so that many steps below STALL_RTOL add up). Once per run, n records.
    last = 0
    for i in range(1, n):
        ref = f[last] if feasible[last] else v[last]
        cur = f[i] if feasible[i] else v[i]
        if (feasible[i] and not feasible[last]) or (
            feasible[i] == feasible[last] and cur < ref - STALL_RTOL * max(abs(ref), 1e-300)
        ):
            last = i
    since = n - 1 - last
    if since >= window:
        what = "best feasible f" if feasible[-1] else "best violation (none feasible)"
        notes.append(
            f"stalled: the {what} has not improved by more than {STALL_RTOL:g} (relative) "
            f"over the last {since} generations (best found by evaluation "
            f"{int(history.n_evaluations[last])} of {int(history.n_evaluations[-1])})"
        )
    return notes


class EvaluationCounter:
    """Wraps a problem: counts evaluations, keeps the best point, enforces a budget.

    Every optimizer evaluates through one counter, so the evaluation count, the history,
    the progress display and the best-so-far (returned on Ctrl-C) are handled once.
    """

    def __init__(
        self,
        problem: OptimizationProblem,
        budget: int | None = None,
        callback: Callable[[Progress], Any] | None = None,
        on_record: Callable[[Progress], None] | None = None,
    ) -> None:
        self.problem = problem
        self._lower = np.asarray(problem.lower, dtype=float)
        self._upper = np.asarray(problem.upper, dtype=float)
        self._jacobian_rows = _takes(getattr(problem, "constraint_jacobian", None), "rows")
        self.budget = budget
        self.callback = callback
        self.on_record = on_record
        self.n_evaluations = 0
        self.best_x: np.ndarray | None = None
        self.best_f = np.inf
        self.best_cv = np.inf
        self._records: list[tuple[int, float, float, float, str]] = []
        self._batch_f: list[np.ndarray] = []
        self.phase = "global"
        self.smoothing = 0.0  # > 0: evaluate with smoothed energy (best tracked by f_exact)
        self.stop_requested = False
        self.t_start = time.perf_counter()

    def switch_problem(self, problem: OptimizationProblem) -> None:
        """Evaluate another problem from now on (same design vector, e.g. with more
        constraint points, or more control points); the best-so-far restarts, the count
        and history go on."""
        self.problem = problem
        self._lower = np.asarray(problem.lower, dtype=float)
        self._upper = np.asarray(problem.upper, dtype=float)
        self._jacobian_rows = _takes(getattr(problem, "constraint_jacobian", None), "rows")
        self.best_x = None
        self.best_f = np.inf
        self.best_cv = np.inf

    def exact_derivatives(self) -> bool:
        """Whether the local phase uses the problem's exact derivatives (it has them, at the
        current smoothing, and has at least ``EXACT_DERIVATIVES_MIN_VARS`` variables)."""
        p = self.problem
        if not has_exact_derivatives(p) or int(p.n_var) < EXACT_DERIVATIVES_MIN_VARS:
            return False
        if self.smoothing <= 0.0:
            return True
        return _takes(p.objective_gradient, "smoothing") and _takes(  # type: ignore[attr-defined]
            p.constraint_jacobian,  # type: ignore[attr-defined]
            "smoothing",
        )

    def derivatives(
        self, x: np.ndarray, rows: np.ndarray | None = None
    ) -> tuple[float, np.ndarray, np.ndarray, Any]:
        """Exact f, grad f (n_var,), g (n_g,) and its Jacobian (n_g, n_var) at x: a
        ``scipy.sparse`` CSR matrix or array (an ndarray if the problem gives a dense one).

        ``rows`` (indices into g, None: all): the Jacobian rows needed; a problem whose
        ``constraint_jacobian`` takes ``rows`` may leave the others empty.
        Counts ``2 * DERIVATIVE_CALL_COST`` evaluations against the budget. The best-so-far
        is not updated (the caller compares its end points by :meth:`evaluate`).
        """
        x = np.asarray(x, dtype=float)
        if self.budget is not None and self.n_evaluations + 2 * DERIVATIVE_CALL_COST > self.budget:
            raise BudgetExhausted
        p: Any = self.problem
        kw = {"smoothing": self.smoothing} if self.smoothing > 0.0 else {}
        f, grad = p.objective_gradient(x, **kw)
        g, jac = self._jacobian(x, rows)
        self.n_evaluations += 2 * DERIVATIVE_CALL_COST
        return float(f), np.asarray(grad, dtype=float), g, jac

    def jacobian_rows(self, x: np.ndarray, rows: np.ndarray | None) -> Any:
        """The Jacobian (n_g, n_var) at x with the rows ``rows`` (None: all) filled, for
        more rows at the design of the last :meth:`derivatives` call: not counted again
        (that call paid for the design; a problem without ``rows`` fills every row for
        the same count)."""
        return self._jacobian(np.asarray(x, dtype=float), rows)[1]

    def _jacobian(self, x: np.ndarray, rows: np.ndarray | None) -> tuple[np.ndarray, Any]:
        """(g, Jacobian) from the problem's ``constraint_jacobian``: a CSR matrix as given
        (a conversion costs a scipy construction), else a CSR array or an ndarray."""
        p: Any = self.problem
        kw: dict[str, Any] = {"smoothing": self.smoothing} if self.smoothing > 0.0 else {}
        if rows is not None and self._jacobian_rows:
            kw["rows"] = rows
        g, jac = p.constraint_jacobian(x, **kw)
        if sparse.issparse(jac):
            jac = jac if jac.format == "csr" else sparse.csr_array(jac)
        else:
            jac = np.asarray(jac, dtype=float)
        return np.asarray(g, dtype=float), jac

    @property
    def remaining(self) -> float:
        """Evaluations left in the budget (inf without one)."""
        return np.inf if self.budget is None else self.budget - self.n_evaluations

    def evaluate(self, x: np.ndarray, *, sample_constraints: bool = False) -> EvaluationLike:
        """Evaluate a batch (P, n_var) and update the bookkeeping."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        if self.budget is not None and self.n_evaluations + x.shape[0] > self.budget:
            raise BudgetExhausted  # a batch that does not fit is not evaluated at all
        if self.smoothing > 0.0:
            ev = self.problem.evaluate(  # type: ignore[call-arg]
                x, sample_constraints=sample_constraints, smoothing=self.smoothing
            )
        else:
            ev = self.problem.evaluate(x, sample_constraints=sample_constraints)
        self.n_evaluations += x.shape[0]
        # Bookkeeping in exact terms: a smoothed evaluation may carry the exact cost.
        f = ev.f if self.smoothing <= 0.0 else getattr(ev, "f_exact", None)
        if f is None:
            return ev
        f = np.asarray(f, dtype=float)
        self._batch_f.append(f)
        # Only designs within the bounds can become the best (finite-difference stencils
        # may step just outside them).
        inside = np.all((x >= self._lower) & (x <= self._upper), axis=1)
        if not inside.any():
            return ev
        cv = np.where(inside, np.asarray(ev.cv, dtype=float), np.inf)
        i = best_index(np.where(inside, f, np.inf), cv)
        if self.best_x is None or better(float(f[i]), float(ev.cv[i]), self.best_f, self.best_cv):
            self.best_x = x[i].copy()
            self.best_f = float(f[i])
            self.best_cv = float(ev.cv[i])
        return ev

    def record(self) -> None:
        """Close a generation/iteration: append a history row, call the callbacks."""
        fs = np.concatenate(self._batch_f) if self._batch_f else np.array([np.nan])
        self._batch_f = []
        self._records.append(
            (self.n_evaluations, self.best_f, float(np.mean(fs)), self.best_cv, self.phase)
        )
        info = Progress(
            iteration=len(self._records) - 1,
            n_evaluations=self.n_evaluations,
            best_f=self.best_f,
            best_violation=self.best_cv,
            phase=self.phase,
        )
        if self.on_record is not None:
            self.on_record(info)
        if self.callback is not None and self.callback(info) is True:
            self.stop_requested = True

    def history(self) -> History:
        """The records so far."""
        if not self._records:
            return History(np.zeros(0, int), np.zeros(0), np.zeros(0), np.zeros(0), ())
        n, bf, mf, bv, ph = zip(*self._records, strict=True)
        return History(np.array(n), np.array(bf), np.array(mf), np.array(bv), tuple(ph))

    @property
    def wall_time(self) -> float:
        """Seconds since the counter was created."""
        return time.perf_counter() - self.t_start


def package_versions() -> dict[str, str]:
    """Versions of parapath, Python and the numerical dependencies (a fresh copy)."""
    return dict(_versions())


@functools.lru_cache(maxsize=1)
def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in ("parapath", "numpy", "scipy", "pymoo", "matplotlib", "rich", "mujoco"):
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


@dataclass(frozen=True, eq=False)
class Result:
    """Outcome of :func:`parapath.minimize`.

    Attributes
    ----------
    x : ndarray (n_var,)
        Best design vector (feasibility first).
    f, energy, time, cv : float
        Cost, energy (unit of the problem's measure), travel time (s), aggregate violation.
    violations : dict of str to float
        Per constraint group (see ``parapath.problem.CONSTRAINT_NAMES``).
    n_evaluations : int
        Trajectory evaluations spent (each row of a batch counts once).
    wall_time : float, s
    history : History
    method : str
    settings : dict
        The method's settings, as run.
    seed : int
    first_order_optimality : float or None
        KKT residual ||grad f + A^T lambda||_inf / max(1, ||grad f||_inf) at x (with
        lambda >= 0 on the active constraints and bounds); None if not computed.
    stopped_early : bool
        Interrupted (Ctrl-C) or stopped by the callback.
    message : str
    versions : dict of str to str
    problem : object
        The problem solved (for ``trajectory`` and reproduction).
    dense_check : object or None
        The continuous-time verdict (``parapath.problem.DenseCheck``) when the problem
        provides one; ``f`` and ``energy`` are then its dense-grid values.
    """

    x: np.ndarray
    f: float
    energy: float
    time: float
    cv: float
    violations: dict[str, float]
    n_evaluations: int
    wall_time: float
    history: History
    method: str
    settings: dict[str, Any]
    seed: int
    first_order_optimality: float | None
    stopped_early: bool
    message: str
    versions: dict[str, str] = field(default_factory=package_versions)
    problem: Any = None
    dense_check: Any = None

    @property
    def feasible(self) -> bool:
        """Every limit holds: on the dense grid when the problem has a dense check (to its
        tolerance), else on the problem's samples (within FEASIBILITY_TOL)."""
        if self.dense_check is not None:
            return bool(self.dense_check.passed)
        return is_feasible(self.cv)

    @property
    def interrupted(self) -> bool:
        """Stopped by Ctrl-C (not by a callback or a budget)."""
        return self.stopped_early and self.message == "interrupted"

    @property
    def trajectory(self) -> Any:
        """The optimal trajectory (a ``SplineTrajectory``), if the problem builds one."""
        build = getattr(self.problem, "trajectory", None)
        return None if build is None else build(self.x)[0]
