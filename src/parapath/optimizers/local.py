"""Gradient-based local refinement: SLSQP with exact or finite-difference derivatives, KKT.

With a problem that has exact derivatives (``has_exact_derivatives``, ``objective_gradient``,
``constraint_jacobian``), SLSQP and the KKT check use them. Otherwise one gradient costs one
batched evaluation of n + 1 design vectors (forward differences of the cost and of every
per-sample constraint at once) or 2 n + 1 (central differences, the final polish and the
KKT check).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from scipy import sparse
from scipy.optimize import Bounds, minimize, nnls

from .base import DERIVATIVE_CALL_COST, BudgetExhausted, EvaluationCounter

__all__ = ["LocalSettings", "first_order_optimality", "kkt_residual", "slsqp_refine"]


#: Working-set margin of the per-sample constraints (normalised g <= 0; LocalSettings).
#: SLSQP's QP costs O(rows x n_var^2) per iteration, and most rows are far from their
#: bound (examples/paper.toml at n_ctrl 50: 8,057 rows, none above -0.2, the QP 60 % of
#: the solve's CPU time). SLSQP starts with the rows within SCREEN_MARGIN of their bound;
#: when an iterate it accepts violates a row outside the set, or its end point has one
#: within half the margin, the rows within SCREEN_GROW x SCREEN_MARGIN join and SLSQP
#: starts again there (a restart loses its quasi-Newton Hessian: measured on
#: torque_limits at n_ctrl 32, growing on "within half the margin" and by 1x the margin
#: took 1200 polish iterations without converging, growing on violation by 3x converged
#: in 29 runs, f equal to the all-rows solve's to 1e-10).
#: Problems with at most SCREEN_MIN_ROWS rows give SLSQP every row (the QP is cheap, and
#: a user problem's g need not be normalised).
SCREEN_MARGIN = 0.1
SCREEN_GROW = 3.0
SCREEN_MIN_ROWS = 200


@dataclass(frozen=True)
class LocalSettings:
    """Settings of the SLSQP refinement.

    Attributes
    ----------
    max_iter : int
        SLSQP iterations.
    ftol : float
        SLSQP's tolerance on the cost decrease.
    fd_step : float
        Finite-difference step in design units (rad, s).
    fd_scheme : {"forward", "central"}
        Differences for the SLSQP iterations (n + 1 or 2 n + 1 points per gradient); the
        final KKT check always uses central differences.
    active_tol : float
        A normalised constraint g > -active_tol counts as active in the KKT check.
    stall_window : int or None
        Stop the run when the cost SLSQP minimises has not decreased by more than
        ``stall_rtol`` (relative) over this many iterations (None: never).
    stall_rtol : float
    screen_margin : float or None
        SLSQP sees only the per-sample constraints with g > -screen_margin at its start
        (the working set, see SCREEN_MARGIN); None: every row, always.
    """

    max_iter: int = 100
    ftol: float = 1e-10
    fd_step: float = 1e-6
    fd_scheme: Literal["forward", "central"] = "forward"
    active_tol: float = 1e-6
    stall_window: int | None = None
    stall_rtol: float = 1e-12
    screen_margin: float | None = SCREEN_MARGIN

    def __post_init__(self) -> None:
        if self.max_iter < 1:
            raise ValueError(f"max_iter = {self.max_iter} must be >= 1")
        if not (0.0 < self.ftol < 1.0):
            raise ValueError(f"ftol = {self.ftol} must be in (0, 1)")
        if not (0.0 < self.fd_step < 1e-2):
            raise ValueError(f"fd_step = {self.fd_step} must be in (0, 1e-2)")
        if self.fd_scheme not in ("forward", "central"):
            raise ValueError(f"fd_scheme = {self.fd_scheme!r}: use 'forward' or 'central'")


class _Model:
    """Cached cost, constraints and their derivatives at points x.

    Derivatives are the problem's exact ones (``objective_gradient``,
    ``constraint_jacobian``) where it has them at the counter's smoothing
    (:meth:`EvaluationCounter.exact_derivatives`), else batched finite differences
    (forward or central) of ``evaluate``.
    """

    def __init__(
        self, counter: EvaluationCounter, h: float, central: bool, eager: bool = False
    ) -> None:
        self.counter = counter
        self.h = h
        self.central = central
        self.eager = eager
        self.exact = counter.exact_derivatives()
        self._key: bytes | None = None
        self._val: tuple[float, np.ndarray] | None = None
        self._dkey: bytes | None = None
        self._der: tuple[np.ndarray, np.ndarray] | None = None
        #: The Jacobian rows SLSQP sees (its working set; None: every row), and the rows
        #: the held Jacobian has: exact derivatives fill only the rows asked for.
        self.rows: np.ndarray | None = None
        self._drows: np.ndarray | None = None
        self._dval: tuple[float, np.ndarray] | None = None
        self.last_x: np.ndarray | None = None
        #: The last iterate SLSQP accepted and its cost: the last point where it asked
        #: for the gradient (it asks only there; the point its callback sees is the first
        #: trial of the next line search, measured on scipy 1.17).
        self.accepted_x: np.ndarray | None = None
        self.accepted_f = np.inf
        self.accepted_g: np.ndarray | None = None

    def values(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        self.last_x = np.array(x, dtype=float)
        key = x.tobytes()
        if key != self._key:
            if key == self._dkey:
                self._key, self._val = key, self._dval
            elif self.eager and not self.exact:
                # A batched stencil costs little more than a single row, and SLSQP asks
                # for the gradient at most points it asks the value at.
                self.derivatives(x)
            else:
                # Exact derivatives cost a linearisation (several evaluations): only at
                # the points SLSQP accepts, not at the rejected line-search trials.
                ev = self.counter.evaluate(x[None, :], sample_constraints=True)
                self._key, self._val = key, (float(ev.f[0]), np.asarray(ev.g)[0])
        return self._val  # type: ignore[return-value]

    def accept(self, x: np.ndarray) -> np.ndarray:
        """The gradient of f at x, SLSQP's new iterate (recorded as :attr:`accepted_x`)."""
        grad = self.derivatives(x, self.rows)[0]
        self.accepted_x = np.array(x, dtype=float)
        self.accepted_f, self.accepted_g = self.values(x)
        return grad

    def derivatives(
        self, x: np.ndarray, rows: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(grad f (n_var,), Jacobian (n_g, n_var)) at x, the Jacobian with at least the
        rows ``rows`` (indices into g, ascending; None: every row) filled."""
        key = x.tobytes()
        if key == self._dkey and not _covers(self._drows, rows):
            # More rows at the same x (a grown working set, the KKT check): counted with
            # the derivatives already paid for there.
            assert self._der is not None and self._drows is not None  # held for this key
            drows = None if rows is None else np.union1d(self._drows, rows)
            jac = self.counter.jacobian_rows(x, drows)
            self._der, self._drows = (self._der[0], jac), drows
        elif key != self._dkey:
            drows = rows
            if self.exact:
                f0, grad, g0, jac = self.counter.derivatives(x, drows)
            else:
                drows = None
                n = x.size
                steps = self.h * np.eye(n)
                parts = [x[None, :], x + steps] + ([x - steps] if self.central else [])
                ev = self.counter.evaluate(np.vstack(parts), sample_constraints=True)
                g = np.asarray(ev.g)
                f = np.asarray(ev.f)
                if self.central:
                    grad = (f[1 : n + 1] - f[n + 1 :]) / (2.0 * self.h)
                    jac = ((g[1 : n + 1] - g[n + 1 :]) / (2.0 * self.h)).T  # (n_g, n)
                else:
                    grad = (f[1:] - f[0]) / self.h
                    jac = ((g[1:] - g[0]) / self.h).T
                f0, g0 = float(f[0]), g[0]
            self._dkey, self._der, self._dval = key, (grad, jac), (f0, g0)
            self._key, self._val, self._drows = key, (f0, g0), drows
        return self._der  # type: ignore[return-value]

    def optimality(self, x: np.ndarray, settings: LocalSettings) -> float | None:
        """First-order optimality at x (:func:`first_order_optimality`), from the
        derivatives held for x if they are exact or central, else by :func:`kkt_residual`
        (central differences, or None when the budget cannot pay for them)."""
        if not (x.tobytes() == self._dkey and (self.exact or self.central)):
            return kkt_residual(self.counter, x, settings)
        problem = self.counter.problem
        _, g = self.values(x)
        grad, jac = self.derivatives(x, np.flatnonzero(g > -settings.active_tol))
        lower, upper = np.asarray(problem.lower), np.asarray(problem.upper)
        return first_order_optimality(grad, g, jac, x, lower, upper, settings.active_tol)


def first_order_optimality(
    grad: np.ndarray,
    g: np.ndarray,
    jac: np.ndarray,
    x: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    active_tol: float = 1e-6,
) -> float:
    """KKT residual of ``min f s.t. g <= 0, lower <= x <= upper`` at x.

    Solves ``min ||grad + A^T lam||`` over ``lam >= 0`` (non-negative least squares) for the
    gradients A of the active constraints and bounds, and returns the residual's infinity
    norm divided by ``max(1, ||grad||_inf)``. Zero at an exact KKT point.
    """
    span = np.maximum(upper - lower, 1e-300)
    rows = [_dense_rows(jac, np.flatnonzero(g > -active_tol))]
    at_lo = (x - lower) <= 1e-9 * span
    at_hi = (upper - x) <= 1e-9 * span
    eye = np.eye(x.size)
    rows.append(-eye[at_lo])
    rows.append(eye[at_hi])
    a = np.vstack(rows)
    if a.shape[0] == 0:
        res = grad
    else:
        lam, _ = nnls(a.T, -grad, maxiter=50 * max(1, a.shape[0]))
        res = grad + a.T @ lam
    return float(np.max(np.abs(res)) / max(1.0, float(np.max(np.abs(grad)))))


def _covers(held: np.ndarray | None, rows: np.ndarray | None) -> bool:
    """Whether a Jacobian with the rows ``held`` (None: all) has the rows ``rows``."""
    if held is None:
        return True
    if rows is None:
        return False
    return rows is held or bool(np.isin(rows, held, assume_unique=True).all())


def _dense_rows(jac: Any, rows: np.ndarray) -> np.ndarray:
    """Rows of a dense or sparse (n_g, n) Jacobian as a dense (len(rows), n) array."""
    part = jac[rows]
    return part.toarray() if sparse.issparse(part) else np.asarray(part, dtype=float)


class _Stalled(Exception):
    """Raised in SLSQP's callback when the run stalls (LocalSettings.stall_window)."""


class _Grow(Exception):
    """Raised in SLSQP's callback when a row outside the working set nears its bound."""


@dataclass(frozen=True)
class LocalOutcome:
    """What the refinement returns."""

    x: np.ndarray
    n_iter: int
    success: bool
    message: str
    first_order_optimality: float | None


class _End(enum.Enum):
    """How one SLSQP run ended."""

    RETURNED = "SLSQP returned"
    STALLED = "the stall rule"
    STOPPED = "a stop request"
    GROW = "a row outside the working set came near its bound"


def slsqp_refine(
    counter: EvaluationCounter,
    x0: np.ndarray,
    settings: LocalSettings | None = None,
) -> LocalOutcome:
    """Refine ``x0`` by SLSQP on the working set of the per-sample constraints.

    The evaluations go through ``counter`` (budget, history, best-so-far); the derivatives
    are exact or batched finite differences (:class:`_Model`). SLSQP sees the rows of the
    working set (``LocalSettings.screen_margin``); when an iterate SLSQP accepts violates a
    row outside the set, or its end point has one within half the margin of its bound, the
    set grows (every row within ``SCREEN_GROW`` margins there) and SLSQP starts again from
    that point (``max_iter`` counts the iterations of all runs). Returns SLSQP's final
    iterate, or on budget exhaustion, a stall or a stop request the last iterate it
    accepted (never a rejected line-search trial); the caller compares it with the start
    by an exact evaluation. The first-order optimality is that of the point returned, on every row.
    """
    st = settings or LocalSettings()
    problem = counter.problem
    lower, upper = np.asarray(problem.lower, float), np.asarray(problem.upper, float)
    model = _Model(counter, st.fd_step, central=st.fd_scheme == "central", eager=True)
    x = np.clip(np.asarray(x0, dtype=float), lower, upper)
    n_iter, message, success = 0, "", False
    margin = np.inf if st.screen_margin is None else st.screen_margin
    try:
        g = model.values(x)[1]
        if g.size <= SCREEN_MIN_ROWS:
            margin = np.inf
        work = g > -margin
        while True:
            x, run_iter, success, message, end = _slsqp_run(model, x, work, st, n_iter)
            n_iter += run_iter
            if end in (_End.STALLED, _End.STOPPED) or n_iter >= st.max_iter:
                break
            g = model.values(x)[1]
            if end is _End.RETURNED and not (g[~work] > -0.5 * margin).any():
                break
            work |= g > -SCREEN_GROW * margin
    except BudgetExhausted:
        message = "evaluation budget exhausted"
        if model.accepted_x is not None:
            x = np.clip(model.accepted_x, lower, upper)
    return LocalOutcome(x, n_iter, success, message, model.optimality(x, st))


def _slsqp_run(
    model: _Model, x0: np.ndarray, work: np.ndarray, st: LocalSettings, n_done: int
) -> tuple[np.ndarray, int, bool, str, _End]:
    """One SLSQP run with the constraint rows ``work`` (boolean, n_g) from x0, after
    ``n_done`` iterations: (end point, iterations, success, message, how it ended)."""
    counter = model.counter
    lower = np.asarray(counter.problem.lower, float)
    upper = np.asarray(counter.problem.upper, float)
    rows = np.flatnonzero(work)
    model.rows = rows
    n_iter = 0
    f_hist: list[float] = []

    def cb(xk: np.ndarray) -> None:
        nonlocal n_iter
        n_iter += 1
        # xk is the first trial point of the line search that follows: the iterate is the
        # point SLSQP last asked the gradient at.
        f_hist.append(model.accepted_f)
        # The history, the progress display and the best-so-far (returned on Ctrl-C) stay
        # in exact terms: smoothed evaluations carry the exact cost (Evaluation.f_exact).
        counter.record()
        if counter.stop_requested:
            raise StopIteration
        g = model.accepted_g
        if g is not None and (g[~work] > 0.0).any():
            raise _Grow
        w = st.stall_window
        if w is not None and len(f_hist) > w:
            ref = f_hist[-1 - w]
            if not f_hist[-1] < ref - st.stall_rtol * max(abs(ref), 1e-300):
                raise _Stalled

    constraints = [
        {
            "type": "ineq",
            "fun": lambda x: -model.values(x)[1][rows],
            "jac": lambda x: -_dense_rows(model.derivatives(x, rows)[1], rows),
        }
    ]
    try:
        res = minimize(
            lambda x: model.values(x)[0],
            x0,
            jac=model.accept,
            method="SLSQP",
            bounds=Bounds(lower, upper),
            constraints=constraints if rows.size else [],
            callback=cb,
            options={"maxiter": max(1, st.max_iter - n_done), "ftol": st.ftol},
        )
    except StopIteration:
        return _accepted(model, x0), n_iter, False, "stopped by callback", _End.STOPPED
    except _Grow:
        return _accepted(model, x0), n_iter, False, "working set grown", _End.GROW
    except _Stalled:
        message = (
            f"stalled: f decreased by at most {st.stall_rtol:g} (relative) in "
            f"{st.stall_window} iterations"
        )
        return _accepted(model, x0), n_iter, False, message, _End.STALLED
    if counter.stop_requested:
        return np.clip(res.x, lower, upper), n_iter, False, "stopped by callback", _End.STOPPED
    return np.clip(res.x, lower, upper), n_iter, bool(res.success), str(res.message), _End.RETURNED


def _accepted(model: _Model, x0: np.ndarray) -> np.ndarray:
    """The last iterate SLSQP accepted (x0 if none), within the bounds."""
    problem = model.counter.problem
    x = x0 if model.accepted_x is None else model.accepted_x
    return np.clip(x, np.asarray(problem.lower, float), np.asarray(problem.upper, float))


def kkt_residual(
    counter: EvaluationCounter, x: np.ndarray, settings: LocalSettings | None = None
) -> float | None:
    """First-order optimality at x, by central differences through ``counter``.

    Uses the counter's current smoothing, and the problem's exact derivatives where it has
    them. None if the budget cannot pay for the 2 n + 1 evaluations of the differences
    (or the two calls of the exact derivatives).
    """
    st = settings or LocalSettings()
    check = _Model(counter, st.fd_step, central=True)
    cost = 2 * DERIVATIVE_CALL_COST if check.exact else 2 * x.size + 1
    if counter.remaining < cost:
        return None
    lower, upper = np.asarray(counter.problem.lower), np.asarray(counter.problem.upper)
    grad, jac = check.derivatives(x)
    _, g = check.values(x)
    return first_order_optimality(grad, g, jac, x, lower, upper, st.active_tol)
