"""One front for every optimizer: :func:`minimize` (the E-T front is in ``pareto_front.py``)."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from typing import Any, Literal

import numpy as np

from ..core.errors import ParapathInputError
from ..core.validation import (
    METHOD_OPTIONS,
    check_budget,
    check_options,
    check_seed,
)
from .base import (
    FEASIBILITY_TOL,
    BudgetExhausted,
    EvaluationCounter,
    OptimizationProblem,
    Progress,
    Result,
    best_index,
    is_feasible,
    package_versions,
)
from .front import takes_smoothing
from .gaot import GaotSettings
from .global_search import run_gaot, run_pymoo
from .levels import (
    AUTO_SAMPLES_PER_SPAN,
    AUTO_SPAN_FACTORS,
    AUTO_STALL_WINDOW,
    REFINE_RTOL,
    auto_grid,
    auto_ladder_follows,
    carry,
    coarse_levels,
    coarse_start,
    level_record,
    refinement_ladder,
)
from .local import LocalSettings, kkt_residual, slsqp_refine

__all__ = ["METHODS", "Method", "minimize", "one_blas_thread"]

Method = Literal["hybrid", "gaot", "gaot_plus", "ga", "de", "cmaes", "slsqp"]
#: Every method :func:`minimize` accepts.
METHODS: tuple[str, ...] = ("hybrid", "gaot", "gaot_plus", "ga", "de", "cmaes", "slsqp")

#: Smoothing continuation of the local phase: (relative smoothing, SLSQP iterations).
SMOOTHING_SCHEDULE: tuple[tuple[float, int], ...] = ((3e-2, 25), (3e-3, 25))
#: The local phase's stopping rule: after its schedule it polishes at the final smoothing
#: (central differences when the problem has no exact derivatives) with SLSQP runs of up to
#: POLISH_ITER iterations (one long run: a restart loses SLSQP's quasi-Newton Hessian;
#: measured at n_ctrl 32, three runs of 100 ended at KKT 3e-3, one run converged in 456)
#: until the first-order optimality (KKT residual) is <= KKT_TOL, or a run no longer lowers
#: f by more than STALL_FTOL (relative: the derivatives' noise floor), or MAX_EXTRA_ITER
#: iterations are spent. "converged" in the message means the first case.
#: A polish run also stops when f has not decreased by more than STALL_FTOL (relative) in
#: STALL_WINDOW iterations (measured: minimum time under torque limits at n_ctrl 8 spent
#: 30,000 evaluations in 100 iterations at a constant f).
KKT_TOL = 1e-6
STALL_WINDOW = 50
POLISH_ITER = 600
MAX_EXTRA_ITER = 1200
STALL_FTOL = 1e-12
#: Relative margin by which another design must beat the local phase's end point (a KKT
#: point of the smoothed problem) to be returned instead: above finite-difference noise and
#: the smoothing bias (~1e-5), far below the accuracy that matters (0.1 %).
END_MARGIN = 1e-4
#: Most rounds of the continuous-time refinement (each adds the dense hotspots and runs
#: the local phase again).
MAX_REFINE_ROUNDS = 8


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """BLAS (and OpenMP) pools limited to one thread (threadpoolctl), as a context manager
    or a decorator.

    A multi-threaded BLAS sums in another order: values differ in the 8th to 10th digit
    and the optimiser's path may then part, so a result would depend on the machine's
    thread settings. :func:`minimize`, :func:`pareto`, ``parapath optimize`` and every run
    of a sweep use it, so a sweep row is bit for bit what ``parapath optimize`` gives on
    the same config and machine (docs/sweeps.md).
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        yield


@contextlib.contextmanager
def _progress_display(enabled: bool, description: str) -> Iterator[Callable | None]:
    """A rich progress line (generation, evaluations, best f, violation), or nothing."""
    if not enabled:
        yield None
        return
    from rich.progress import Progress as RichProgress
    from rich.progress import SpinnerColumn, TextColumn, TimeElapsedColumn

    columns = (
        SpinnerColumn(),
        TextColumn("[bold]{task.description}"),
        TextColumn("{task.fields[phase]:>6} it {task.fields[it]:>4}"),
        TextColumn("evals {task.fields[evals]:>7}"),
        TextColumn("best f {task.fields[best]:>10}"),
        TextColumn("viol {task.fields[viol]:>8}"),
        TimeElapsedColumn(),
    )
    from rich.console import Console

    with RichProgress(*columns, transient=True, console=Console(stderr=True)) as bar:
        task = bar.add_task(description, total=None, phase="", it=0, evals=0, best="-", viol="-")

        def update(info: Progress) -> None:
            bar.update(
                task,
                phase=info.phase,
                it=info.iteration,
                evals=info.n_evaluations,
                best=f"{info.best_f:.6f}",
                viol=f"{info.best_violation:.1e}",
            )

        yield update


@one_blas_thread()
def minimize(
    problem: OptimizationProblem,
    method: Method = "hybrid",
    *,
    seed: int = 0,
    budget: int | None = None,
    callback: Callable[[Progress], bool | None] | None = None,
    progress: bool = False,
    options: dict[str, Any] | None = None,
) -> Result:
    """Minimise the problem's cost under its constraints.

    Parameters
    ----------
    problem : OptimizationProblem
        E.g. :class:`parapath.problem.TrajectoryProblem`.
    method : {"hybrid", "gaot", "gaot_plus", "ga", "de", "cmaes", "slsqp"}
        ``hybrid`` (default): a short DE (guess in its initial population) followed by
        SLSQP with a smoothing continuation; ``gaot``: the paper's GA exactly as published
        (GAOT, 80 x 100 by default); ``gaot_plus``: the same GA with uniform index draws,
        the problem's starts in its initial population and one evaluation batch per
        generation (docs/gaot.md); ``ga``, ``de``, ``cmaes``: pymoo at its defaults;
        ``slsqp``: local refinement of the guess only.
    seed : int
        All randomness derives from it: same seed, same result.
    budget : int, optional
        Maximum number of trajectory evaluations.
    callback : callable, optional
        Called with a :class:`Progress` after every generation or iteration; returning
        True stops the run (the best point so far is returned).
    progress : bool
        Show a rich progress line (for interactive runs).
    options : dict, optional
        Method settings: ``pop_size``, ``generations`` (gaot, gaot_plus, ga, de, cmaes),
        ``global_pop``, ``global_generations`` (hybrid), ``max_iter`` (slsqp), ``smoothing``
        (a schedule of (relative smoothing, iterations) pairs for hybrid and slsqp). A key
        the method does not use is an error (``parapath.core.validation.check_options``).

    Returns
    -------
    Result
        Frozen; ``Ctrl-C`` during a run returns the best point so far with
        ``stopped_early=True``.
    """
    _check_problem(problem, "minimize")
    if not isinstance(method, str) or method not in METHODS:
        raise ParapathInputError(
            f"method = {method!r} is not known; use one of: {', '.join(METHODS)}"
        )
    seed = check_seed(seed)  # parapath.core.validation: one-line errors with the ranges
    budget = check_budget(budget)
    if callback is not None and not callable(callback):
        raise ParapathInputError(f"callback = {callback!r} must be callable or None")
    opts = check_options(method, options)
    with _progress_display(progress, method) as show:
        counter = EvaluationCounter(problem, budget=budget, callback=callback, on_record=show)
        try:
            x, settings, message, stopped, kkt = _run(counter, method, int(seed), opts)
            if not stopped and not auto_ladder_follows(problem, method, opts):
                x, message, kkt = _continuous_time(counter, x, message, kkt, settings, opts)
                stopped = counter.stop_requested
            if not stopped and "refine" in METHOD_OPTIONS[method]:  # hybrid and slsqp
                problem, x, message, kkt = _refine(
                    counter, problem, x, message, kkt, settings, opts
                )
                stopped = counter.stop_requested
        except KeyboardInterrupt:
            best = counter.best_x
            # The best so far may belong to another level (a coarser start, a finer level).
            x = best if best is not None and best.size == problem.n_var else problem.x_guess
            settings, message, stopped, kkt = dict(opts), "interrupted", True, None
        finally:
            counter.switch_problem(problem)
    ev = problem.evaluate(np.atleast_2d(x))
    violations = ev.violations(0) if hasattr(ev, "violations") else {}
    dense = problem.dense_check(x) if hasattr(problem, "dense_check") else None
    if dense is not None and not dense.passed and "dense check" not in message:
        message = f"{message}; dense check failed: {', '.join(dense.failures())}"
    return Result(
        x=np.asarray(x, dtype=float).copy(),
        f=float(ev.f[0]) if dense is None else dense.f,
        energy=float(ev.energy[0]) if dense is None else dense.energy,
        time=float(ev.time[0]),
        cv=float(ev.cv[0]),
        violations=violations,
        n_evaluations=counter.n_evaluations,
        wall_time=counter.wall_time,
        history=counter.history(),
        method=method,
        settings=settings,
        seed=int(seed),
        first_order_optimality=kkt,
        stopped_early=stopped,
        message=message,
        versions=package_versions(),
        problem=problem,
        dense_check=dense,
    )


def _continuous_time(
    counter: EvaluationCounter,
    x: np.ndarray,
    message: str,
    kkt: float | None,
    settings: dict[str, Any],
    opts: dict[str, Any],
    stall_window: int = STALL_WINDOW,
) -> tuple[np.ndarray, str, float | None]:
    """Continue the solve until the result holds on the dense grid (docs/problem.md).

    Each round adds the dense check's hotspots (peaks between the samples) to the
    problem's constraint points and runs the local phase again from the current design
    (its polish with ``stall_window``). Problems without ``dense_check``/``refined`` are
    returned unchanged.
    """
    problem = counter.problem
    if not (hasattr(problem, "dense_check") and hasattr(problem, "refined")):
        return x, message, kkt
    check = problem.dense_check(x)
    record: dict[str, Any] = {
        "rounds": 0,
        "constraint_points": 0,
        "worst_ratio": [check.worst_ratio],
        "passed": check.passed,
    }
    settings["continuous_time"] = record
    schedule = tuple(tuple(s) for s in opts.get("smoothing", SMOOTHING_SCHEDULE))
    final_stage = ((schedule[-1][0], 25),) if schedule else ((0.0, 25),)
    refined: Any = problem
    while not check.passed and record["rounds"] < MAX_REFINE_ROUNDS:
        if counter.stop_requested or counter.remaining <= 0 or not check.hotspots:
            break
        refined = refined.refined(check.hotspots)
        counter.switch_problem(refined)
        counter.phase = "refine"
        x, message, kkt = _local(counter, x, final_stage, {}, stall_window)
        check = problem.dense_check(x)
        record["rounds"] += 1
        record["constraint_points"] = len(refined.constraint_points)
        record["worst_ratio"].append(check.worst_ratio)
    record["passed"] = check.passed
    if record["rounds"]:
        record["constraint_point_times"] = list(refined.constraint_points)
    return x, message, kkt


def _refine(
    counter: EvaluationCounter,
    given: Any,
    x: np.ndarray,
    message: str,
    kkt: float | None,
    settings: dict[str, Any],
    opts: dict[str, Any],
) -> tuple[Any, np.ndarray, str, float | None]:
    """Solve again with more control points, each from the coarser optimum carried over.

    ``given`` is the problem :func:`minimize` was given (it decides the ladder);
    ``counter.problem`` the one solved last (with the continuous-time constraint points,
    which the finer levels keep). Returns the problem of the returned design (the finest
    level solved), its design, message and first-order optimality. Each level runs the local
    phase at the final smoothing from the carried-over design, then the continuous-time
    check (the automatic ladder: on the level it ends on only,
    :func:`~.levels.auto_ladder_follows`).
    """
    problem = counter.problem
    ladder, until_flat = refinement_ladder(given, opts)
    if not ladder:
        return problem, x, message, kkt
    schedule = tuple(tuple(s) for s in opts.get("smoothing", SMOOTHING_SCHEDULE))
    final_stage = ((schedule[-1][0], 25),) if schedule else ((0.0, 25),)
    f_prev = float(problem.evaluate(np.atleast_2d(x)).f[0])
    levels = [level_record(problem, f_prev, kkt, counter)]
    settings["refinement"] = {
        "rule": (
            f"span count times {', then '.join(map(str, AUTO_SPAN_FACTORS))} while f "
            f"improves by more than {REFINE_RTOL:g} (relative); {AUTO_SAMPLES_PER_SPAN} "
            f"samples per span on the finer levels"
            if until_flat
            else "the given control-point counts"
        ),
        "levels": levels,
    }
    base_settings = settings.get("local")
    stall = AUTO_STALL_WINDOW if until_flat else STALL_WINDOW
    for i, n_ctrl in enumerate(ladder):
        if counter.stop_requested or counter.remaining <= 0:
            break
        fine, x_fine = problem.refine_design(x, n_ctrl)  # type: ignore[attr-defined]
        if until_flat:
            fine = auto_grid(fine)
        counter.switch_problem(fine)
        counter.phase = f"n_ctrl {n_ctrl}"
        level_settings: dict[str, Any] = {}
        x_new, msg_new, kkt_new = _local(counter, x_fine, final_stage, level_settings, stall)
        f_new = float(fine.evaluate(np.atleast_2d(x_new)).f[0])
        improved = f_new < f_prev - REFINE_RTOL * abs(f_prev)
        last = i == len(ladder) - 1 or (until_flat and not improved)
        if last or not until_flat:  # the automatic ladder checks its last level only
            x_new, msg_new, kkt_new = _continuous_time(
                counter, x_new, msg_new, kkt_new, level_settings, opts, stall
            )
            f_new = float(fine.evaluate(np.atleast_2d(x_new)).f[0])
            if until_flat:
                settings["continuous_time"] = level_settings["continuous_time"]
        levels.append(level_record(fine, f_new, kkt_new, counter))
        problem, x, message, kkt = fine, x_new, msg_new, kkt_new
        f_prev = min(f_prev, f_new)
        if until_flat and not improved:
            break
    if base_settings is not None:
        settings["local"] = base_settings
    message = f"{message}; refined to n_ctrl = {problem.n_ctrl}"  # type: ignore[attr-defined]
    return problem, x, message, kkt


def _local(
    counter: EvaluationCounter,
    x0: np.ndarray,
    schedule,
    settings: dict[str, Any],
    stall_window: int = STALL_WINDOW,
) -> tuple[np.ndarray, str, float | None]:
    """SLSQP with the smoothing continuation and the stopping rule of KKT_TOL (a polish
    run stalls after ``stall_window`` iterations without progress); keeps the exact best
    of start and end."""
    counter.phase = "local"
    problem = counter.problem
    smooth_ok = _supports_smoothing(problem)
    stages = list(schedule if smooth_ok else ((0.0, sum(i for _, i in schedule)),))
    x, message, kkt, last_smoothing = x0, "", None, 0.0
    for rel, iters in stages:
        last_smoothing = float(rel)
        x, message, kkt, _ = _slsqp_stage(counter, x, rel, LocalSettings(max_iter=int(iters)))
        if counter.stop_requested or counter.remaining <= 0:
            break
    extra = 0
    stop_reason = ""
    polish = LocalSettings(
        max_iter=POLISH_ITER, fd_scheme="central", ftol=1e-14, stall_window=stall_window
    )
    f_after, cv = _stage_f(counter, x, last_smoothing)
    restored = False
    while not (counter.stop_requested or counter.remaining <= 0):
        if kkt is not None and kkt <= KKT_TOL:
            # Converged, unless the point violates a limit by more than FEASIBILITY_TOL
            # (SLSQP's iteration-limit ends may, by ~1e-8): then one more run restores it.
            if is_feasible(cv) or restored:
                break
            restored = True
        if extra >= MAX_EXTRA_ITER:
            stop_reason = f"polish iteration limit ({MAX_EXTRA_ITER}) reached"
            break
        f_before = f_after
        x, message, kkt, n_iter = _slsqp_stage(counter, x, last_smoothing, polish)
        extra += n_iter
        f_after, cv = _stage_f(counter, x, last_smoothing)
        if (
            kkt is not None
            and kkt > KKT_TOL
            and not (f_after < f_before - STALL_FTOL * max(abs(f_before), 1e-300))
        ):
            stop_reason = (
                f"SLSQP no longer lowers f (by more than {STALL_FTOL:g} relative in "
                "a polish run): the noise floor of the derivatives"
            )
            break
    exact = counter.exact_derivatives()
    settings["local"] = {
        "method": "SLSQP",
        "derivatives": (
            "exact (the problem's objective_gradient and constraint_jacobian)"
            if exact
            else "batched finite differences: forward in the schedule, central in the polish "
            "and the KKT check"
        ),
        "smoothing_schedule": [list(s) for s in schedule] if smooth_ok else "none",
        "kkt_tolerance": KKT_TOL,
        "extra_iterations": extra,
    }
    kkt_end = kkt
    x, kkt, note = _choose_end(counter, x0, x, kkt, last_smoothing)
    if note and kkt_end is not None:
        note = f"{note} (the end point's first-order optimality: {kkt_end:.1e})"
    if note and not stop_reason:
        stop_reason, note = note, ""
    # The message states the optimality of the point returned: one figure, computed once.
    message = _stop_message(counter, message, kkt, stop_reason)
    return x, f"{message}; {note}" if note else message, kkt


def _slsqp_stage(counter: EvaluationCounter, x: np.ndarray, rel: float, st: LocalSettings):
    """One SLSQP run at a relative smoothing: (x, message, KKT residual, iterations)."""
    counter.smoothing = float(rel)
    try:
        out = slsqp_refine(counter, x, st)
    finally:
        counter.smoothing = 0.0
    return out.x, out.message, out.first_order_optimality, out.n_iter


def _stage_f(counter: EvaluationCounter, x: np.ndarray, rel: float) -> tuple[float, float]:
    """The cost SLSQP minimises (smoothed by ``rel``) and the aggregate violation at x
    (one evaluation, counted; NaN when the budget is spent)."""
    counter.smoothing = float(rel)
    try:
        ev = counter.evaluate(x[None, :])
        return float(ev.f[0]), float(ev.cv[0])
    except BudgetExhausted:
        return float("nan"), float("nan")
    finally:
        counter.smoothing = 0.0


def _stop_message(counter: EvaluationCounter, slsqp: str, kkt: float | None, why: str) -> str:
    """Why the local phase stopped: converged (KKT <= KKT_TOL) or the reason it did not."""
    if counter.stop_requested:
        return slsqp or "stopped by callback"
    if kkt is None:
        return f"{slsqp}; first-order optimality not computed (evaluation budget exhausted)"
    if kkt <= KKT_TOL:
        return f"converged: first-order optimality {kkt:.1e} <= {KKT_TOL:g} (SLSQP: {slsqp})"
    why = why or "evaluation budget exhausted"
    return f"not converged: first-order optimality {kkt:.1e} > {KKT_TOL:g}; {why} (SLSQP: {slsqp})"


def _choose_end(
    counter: EvaluationCounter,
    x0: np.ndarray,
    x: np.ndarray,
    kkt: float | None,
    last_smoothing: float,
) -> tuple[np.ndarray, float | None, str]:
    """The end point unless the start or the best exactly evaluated design beats it:
    (design, its first-order optimality, a note for the message, "" for the end point).

    Compared by an exact, feasibility-first evaluation (feasible within FEASIBILITY_TOL: an
    optimum on an active constraint violates it by round-off). The end point is kept unless
    another candidate is better by more than END_MARGIN (relative): points met on the way
    can be lower by noise or smoothing bias. The KKT figure is that of the point returned.
    """
    problem = counter.problem
    cands = [x, x0] + ([counter.best_x] if counter.best_x is not None else [])
    ev = problem.evaluate(np.vstack(cands))
    i = best_index(ev.f, ev.cv)
    keep_end = is_feasible(float(ev.cv[0])) == is_feasible(float(ev.cv[i])) and float(
        ev.f[0]
    ) <= float(ev.f[i]) + END_MARGIN * abs(float(ev.f[i]))
    if keep_end or np.array_equal(cands[i], x):
        return x, kkt, ""
    counter.smoothing = last_smoothing
    try:
        kkt = kkt_residual(counter, cands[i])
    except BudgetExhausted:
        kkt = None
    finally:
        counter.smoothing = 0.0
    why = (
        f"the end point violates a limit (cv {float(ev.cv[0]):.1e} > {FEASIBILITY_TOL:g})"
        if not is_feasible(float(ev.cv[0]))
        else f"a design met on the way is lower by more than {END_MARGIN:g} (relative)"
    )
    return cands[i], kkt, f"{why}: a design met on the way is returned"


def _supports_smoothing(problem: Any) -> bool:
    """Whether the problem's ``evaluate`` takes a ``smoothing`` keyword (no evaluation)."""
    return takes_smoothing(problem)


def _run(counter: EvaluationCounter, method: str, seed: int, opts: dict[str, Any]):
    schedule = tuple(tuple(s) for s in opts.get("smoothing", SMOOTHING_SCHEDULE))
    settings: dict[str, Any] = {}
    kkt = None
    stopped = False
    if method in ("gaot", "gaot_plus"):
        st = GaotSettings(
            pop_size=int(opts.get("pop_size", 80)),
            generations=int(opts.get("generations", 100)),
            variant="exact" if method == "gaot" else "plus",
        )
        out = run_gaot(counter, seed=seed, settings=st)
        return out.x, out.settings, out.message, out.stopped_early, None
    if method in ("ga", "de", "cmaes"):
        out = run_pymoo(
            counter,
            method,  # type: ignore[arg-type]
            seed=seed,
            n_gen=opts.get("generations"),
            pop_size=opts.get("pop_size"),
            n_evals=counter.budget,
        )
        return out.x, out.settings, out.message, out.stopped_early, None
    given = counter.problem
    levels = coarse_levels(given, opts)
    if levels:
        counter.switch_problem(given.at_n_ctrl(levels[0]))  # type: ignore[attr-defined]
    x0 = np.clip(counter.problem.x_guess, counter.problem.lower, counter.problem.upper)
    if method == "hybrid":
        out = run_pymoo(
            counter,
            "de",
            seed=seed,
            n_gen=int(opts.get("global_generations", 4)),
            pop_size=int(opts.get("global_pop", 12)),
        )
        settings["global"] = {"method": "DE (pymoo)", **out.settings}
        stopped = out.stopped_early
        x0 = out.x
        if stopped:
            return carry(counter, given, x0), settings, out.message, True, None
    elif "max_iter" in opts:
        schedule = tuple((s, int(opts["max_iter"])) for s, _ in schedule)
    if levels:
        x0, stopped = coarse_start(counter, given, x0, levels, schedule, settings, _local)
        if stopped:
            return x0, settings, "stopped by callback", True, None
        schedule = ((schedule[-1][0], 25),) if schedule else ((0.0, 25),)
    x, message, kkt = _local(counter, x0, schedule, settings)
    return x, settings, message, counter.stop_requested or stopped, kkt


def _check_problem(problem: Any, what: str) -> None:
    """``problem`` is an optimisation problem (``pp.minimize("paper")`` names the mistake)."""
    need = ("n_var", "lower", "upper", "x_guess", "evaluate")
    missing = [a for a in need if not hasattr(problem, a)]
    if missing:
        raise ParapathInputError(
            f"{what}: problem = {problem!r:.60} is not an optimisation problem (it has no "
            f"{', '.join(missing)}): give a TrajectoryProblem, e.g. pp.paper_problem() or "
            "pp.load_config('examples/paper.toml')[0]"
        )
