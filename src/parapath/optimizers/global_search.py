"""Population methods: the paper's GAOT and pymoo's GA, DE and CMA-ES, on one counter.

Constraint handling (docs/optimizers.md, "Constraint handling in population methods"): every
method ranks feasibility first, with "feasible" meaning ``cv <= FEASIBILITY_TOL``. GAOT ranks
by (violation, f) (docs/gaot.md); GA and DE get the violation as one pymoo inequality
constraint ``G = cv <= 0`` and use pymoo's feasibility-first survival; CMA-ES gets Deb's
parameter-free fitness (:func:`~parapath.optimizers.base.feasibility_first_fitness`) instead
of pymoo's ``f = inf`` for infeasible candidates, which made cma stop on a flat fitness.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pymoo.core.problem import Problem as PymooProblem

from .base import (
    BudgetExhausted,
    EvaluationCounter,
    feasibility_first_fitness,
    ranking_violation,
    run_notes,
)
from .gaot import GaotSettings, GenerationInfo, gaot_minimize

__all__ = ["PymooMethod", "initial_population", "run_gaot", "run_pymoo"]

PymooMethod = Literal["ga", "de", "cmaes"]


def initial_population(
    counter: EvaluationCounter,
    size: int,
    rng: np.random.Generator,
    extra_starts: np.ndarray | None = None,
) -> np.ndarray:
    """Starting designs, then uniform random points within the bounds, shape (size, n_var).

    The starts are the problem's ``x_starts`` if it has them (e.g. the guess at several
    travel times), else its ``x_guess``.
    """
    problem = counter.problem
    lo, hi = np.asarray(problem.lower, float), np.asarray(problem.upper, float)
    pop = rng.uniform(lo, hi, size=(size, lo.size))
    starts = np.atleast_2d(getattr(problem, "x_starts", problem.x_guess))
    if extra_starts is not None:
        starts = np.vstack([starts, extra_starts])
    starts = starts[:size]
    pop[: len(starts)] = np.clip(starts, lo, hi)
    return pop


def _notes(counter: EvaluationCounter) -> list[str]:
    """Notes for a population run's message: no feasible design, a stall, start returned."""
    notes = run_notes(counter.history())
    problem = counter.problem
    starts = np.atleast_2d(getattr(problem, "x_starts", problem.x_guess))
    starts = np.clip(starts, problem.lower, problem.upper)
    if counter.best_x is not None and np.any(np.all(starts == counter.best_x, axis=1)):
        notes.append("no evaluated design beat the starting design(s)")
    return notes


class _PymooAdapter(PymooProblem):
    """A pymoo Problem evaluating whole populations through the counter."""

    def __init__(self, counter: EvaluationCounter, objectives: Literal["f", "energy_time"]):
        p = counter.problem
        n_obj = 1 if objectives == "f" else 2
        super().__init__(
            n_var=p.n_var, n_obj=n_obj, n_ieq_constr=1, xl=np.asarray(p.lower), xu=p.upper
        )
        self.counter = counter
        self.objectives = objectives

    def _evaluate(self, x: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
        ev = self.counter.evaluate(x)
        if self.objectives == "f":
            out["F"] = np.asarray(ev.f)[:, None]
        else:
            out["F"] = np.column_stack([ev.energy, ev.time])
        # Feasible within FEASIBILITY_TOL counts as feasible for pymoo too (CV = 0).
        out["G"] = ranking_violation(ev.cv)[:, None]


@dataclass(frozen=True)
class PopulationOutcome:
    """What a population method returns."""

    x: np.ndarray
    n_generations: int
    message: str
    stopped_early: bool
    settings: dict[str, Any]
    front: np.ndarray | None = None  # (n, n_var) non-dominated designs (multi-objective)


@functools.cache
def _cmaes_class() -> type:
    """pymoo's CMAES with a feasibility-first fitness and cma's stopping reason kept.

    pymoo's ``CMAES._advance`` gives every infeasible candidate ``f = inf``. When a whole
    generation is infeasible (from a start on or near an active constraint), cma sees a flat
    fitness and stops at once (``tolflatfitness``), and the run returns its start after a
    few dozen evaluations. Here cma ranks with Deb's fitness instead (feasible: f; infeasible:
    worst feasible f of the generation + cv), so an infeasible generation is ordered by its
    violation and the search moves toward the feasible set. Built on first use: importing
    pymoo's CMAES imports cma (slow).
    """
    from pymoo.algorithms.soo.nonconvex.cmaes import CMAES

    class FeasibilityFirstCMAES(CMAES):
        stop_reason: dict[str, Any] | None = None

        def _advance(self, infills: Any = None, **kwargs: Any) -> None:
            if infills is None:
                self.termination.force_termination = True
                return
            fit = feasibility_first_fitness(infills.get("F")[:, 0], infills.get("CV")[:, 0])
            send = fit.tolist() if self.send_array_to_yield else float(fit[0])
            frame = self.es.gi_frame
            if frame is not None and "es" in frame.f_locals:
                self._cma = frame.f_locals["es"]  # the live CMAEvolutionStrategy
            cma_es = getattr(self, "_cma", None)
            try:
                self.next_X = self.es.send(send)
            except StopIteration:  # cma's own termination ended the generator
                self.next_X = None
            except TypeError:
                # Once cma has stopped, pymoo 0.6.2's vendored my_fmin fails to build its
                # return value with cma 4 (``es.result + (...)``: the result is no longer a
                # tuple); pymoo's bare ``except`` hid it. Any other TypeError is a real error.
                if cma_es is None or not cma_es.stop(check=False):
                    raise
                self.next_X = None
            if self.next_X is None:
                self.stop_reason = None if cma_es is None else dict(cma_es.stop(check=False))
                self.termination.force_termination = True

    return FeasibilityFirstCMAES


def _library_reason(algorithm: Any, termination: Any) -> str:
    """Why pymoo (or cma) ended a run that had no budget or generation limit of ours."""
    reason = getattr(algorithm, "stop_reason", None)
    if reason:
        items = ", ".join(
            f"{k} = {v:g}" if isinstance(v, int | float) and not isinstance(v, bool) else k
            for k, v in reason.items()
        )
        return f"cma-es stopped ({items})"
    names = {
        "x": "the best design moved less than xtol (normalised)",
        "cv": "the best violation improved by less than cvtol",
        "f": "the best feasible f improved by less than ftol",
        "max_gen": "generation limit",
        "max_evals": "evaluation limit",
    }
    for attr, text in names.items():
        crit = getattr(termination, attr, None)
        if crit is not None and crit.has_terminated():
            inner = getattr(crit, "termination", None)
            tol = getattr(inner, "tol", None)
            if tol is not None:
                text = f"{text} = {tol:g} per generation, {PYMOO_PERIOD} generations running"
            for limit in ("n_max_gen", "n_max_evals"):
                if getattr(crit, limit, None) is not None:
                    text = f"{text} ({getattr(crit, limit):g})"
            return f"pymoo default termination: {text}"
    return "pymoo default termination"


#: Window of pymoo's default single-objective termination (its default, stated here so the
#: message can say it).
PYMOO_PERIOD = 30


def _make_algorithm(
    method: str, counter: EvaluationCounter, rng: np.random.Generator, pop_size: int | None
):
    # Import only the algorithm used: pymoo's CMAES imports the cma package, which pulls in
    # scipy.stats and matplotlib.pyplot (seconds of start-up).
    if method == "ga":
        from pymoo.algorithms.soo.nonconvex.ga import GA

        size = pop_size or 100  # pymoo's default
        return GA(pop_size=size, sampling=initial_population(counter, size, rng)), {
            "pop_size": size
        }
    if method == "de":
        from pymoo.algorithms.soo.nonconvex.de import DE

        size = pop_size or 100
        alg = DE(pop_size=size, sampling=initial_population(counter, size, rng))
        return alg, {"pop_size": size, "variant": "DE/best/1/bin"}
    if method == "cmaes":
        x0 = np.clip(counter.problem.x_guess, counter.problem.lower, counter.problem.upper)
        kw: dict[str, Any] = {"x0": x0, "sigma": 0.1, "restarts": 0}
        if pop_size:
            kw["popsize"] = pop_size
        return _cmaes_class()(**kw), {
            "sigma": 0.1,
            "x0": "guess",
            "pop_size": pop_size or "cma default",
            "fitness": "feasibility first (Deb): f if feasible, else worst feasible f + cv",
        }
    raise ValueError(f"unknown pymoo method {method!r}; use 'ga', 'de' or 'cmaes'")


def run_pymoo(
    counter: EvaluationCounter,
    method: PymooMethod | Literal["nsga2"],
    *,
    seed: int,
    n_evals: int | None = None,
    n_gen: int | None = None,
    pop_size: int | None = None,
    extra_starts: np.ndarray | None = None,
) -> PopulationOutcome:
    """Run a pymoo algorithm generation by generation (Ctrl-C and budgets stop cleanly).

    Without ``n_evals`` or ``n_gen`` the algorithm's default termination is used.
    """
    rng = np.random.default_rng(seed)
    if method == "nsga2":
        from pymoo.algorithms.moo.nsga2 import NSGA2

        size = pop_size or 100
        algorithm = NSGA2(
            pop_size=size, sampling=initial_population(counter, size, rng, extra_starts)
        )
        settings: dict[str, Any] = {"pop_size": size}
        adapter = _PymooAdapter(counter, "energy_time")
    else:
        algorithm, settings = _make_algorithm(method, counter, rng, pop_size)
        adapter = _PymooAdapter(counter, "f")
    termination: Any = None
    if n_evals is not None:
        termination = ("n_evals", int(n_evals))
    elif n_gen is not None:
        termination = ("n_gen", int(n_gen))
    settings.update(termination=termination or "pymoo default")
    if termination is None:  # pymoo's default, built here so that the message can name it
        from pymoo.termination.default import (
            DefaultMultiObjectiveTermination,
            DefaultSingleObjectiveTermination,
        )

        termination = (
            DefaultMultiObjectiveTermination()
            if method == "nsga2"
            else DefaultSingleObjectiveTermination(period=PYMOO_PERIOD)
        )
    # pymoo seeds its own operators from this integer; cma (behind CMAES) treats 0 as
    # "seed from the clock", so every method gets seed + 1 (never 0).
    algorithm.setup(adapter, termination=termination, seed=int(seed) + 1, verbose=False)
    generations = 0
    if n_evals is not None:
        message = "evaluation budget exhausted"
    elif n_gen is not None:
        message = "generation limit reached"
    else:
        message = "termination criterion met"  # replaced by the library's reason below
    stopped = exhausted = False
    try:
        while algorithm.has_next():
            algorithm.next()
            generations += 1
            counter.record()
            if counter.stop_requested:
                message, stopped = "stopped by callback", True
                break
    except BudgetExhausted:
        message, exhausted = "evaluation budget exhausted", True
    except KeyboardInterrupt:
        message, stopped = "interrupted", True
    if not (stopped or exhausted):
        # The library ended the run: say which criterion (cma's own stop, or pymoo's
        # default termination), unless it is our budget or generation limit.
        reason = set(getattr(algorithm, "stop_reason", None) or {})
        if (n_evals is None and n_gen is None) or (
            reason and not {"maxfevals", "maxiter"} & reason
        ):
            message = _library_reason(algorithm, algorithm.termination)
    if not stopped and method != "nsga2":
        message = "; ".join([message, *_notes(counter)])
    front = None
    if method == "nsga2" and algorithm.opt is not None:
        front = np.asarray(algorithm.opt.get("X"))
    x = counter.best_x if counter.best_x is not None else counter.problem.x_guess
    return PopulationOutcome(np.asarray(x), generations, message, stopped, settings, front)


def _set_best(counter: EvaluationCounter, best: tuple[np.ndarray, float, float]) -> None:
    """Make ``best`` (design, f, raw cv) the counter's best-so-far."""
    counter.best_x = np.array(best[0], dtype=float)
    counter.best_f, counter.best_cv = float(best[1]), float(best[2])


def run_gaot(
    counter: EvaluationCounter,
    *,
    seed: int,
    settings: GaotSettings | None = None,
) -> PopulationOutcome:
    """The paper's GAOT genetic algorithm (own implementation, parapath.optimizers.gaot).

    ``settings.variant == "exact"`` (method ``gaot``): GAOT as published, from a purely
    uniform initial population. The result is the best of the final population, as GAOT
    returns it: the counter's best-so-far (history, Ctrl-C, budget) is set to the
    population's best after each generation, so that a child overwritten in its own
    generation is lost, as in GAOT. ``"plus"`` (method ``gaot_plus``): the problem's starts
    seed the initial population and the result is the best design ever evaluated.
    """
    st = settings or GaotSettings()
    exact = st.variant == "exact"
    rng = np.random.default_rng(seed)
    problem = counter.problem
    message = "generation limit reached"
    # exact: the raw violations of the designs that can be the population's next best (the
    # last best and the designs evaluated since), and the last population's best.
    raw_cv: dict[bytes, float] = {}
    population_best: list[tuple[np.ndarray, float, float]] = []

    def evaluate(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ev = counter.evaluate(x)
        cv = np.asarray(ev.cv, dtype=float)
        if exact:
            raw_cv.update(zip((row.tobytes() for row in x), cv.tolist(), strict=True))
            if not population_best and counter.best_x is not None:  # the initial population
                population_best.append((counter.best_x.copy(), counter.best_f, counter.best_cv))
        return np.asarray(ev.f), ranking_violation(np.maximum(cv, 0.0))

    def keep_population_best(x: np.ndarray, f: float, violation: float) -> None:
        key = x.tobytes()
        best = (x, f, raw_cv.get(key, violation))
        raw_cv.clear()
        raw_cv[key] = best[2]
        population_best[:] = [best]
        _set_best(counter, best)

    def callback(info: GenerationInfo) -> bool:
        if exact:
            keep_population_best(info.best_x, info.best_f, info.best_violation)
        counter.record()
        return counter.stop_requested

    init = None
    if not exact:
        starts = np.atleast_2d(getattr(problem, "x_starts", problem.x_guess))[: st.pop_size]
        init = np.clip(starts, problem.lower, problem.upper)
    try:
        out = gaot_minimize(
            evaluate,
            problem.lower,
            problem.upper,
            rng=rng,
            settings=st,
            initial_population=init,
            callback=callback,
        )
        generations, stopped = out.n_generations, out.stopped_early
        if stopped:
            message = "stopped by callback" if counter.stop_requested else "interrupted"
        if exact:  # the final population's best (the initial one's if no cycle completed)
            keep_population_best(out.x, out.f, out.violation)
    except BudgetExhausted:
        generations, stopped = len(counter.history().best_f), False
        message = "evaluation budget exhausted"
        if population_best:  # exact: not a child of the unfinished generation
            _set_best(counter, population_best[0])
    if not stopped:
        message = "; ".join([message, *_notes(counter)])
    x = counter.best_x if counter.best_x is not None else problem.x_guess
    return PopulationOutcome(
        np.asarray(x),
        generations,
        message,
        stopped,
        _gaot_record(st),
    )


def _gaot_record(st: GaotSettings) -> dict[str, Any]:
    """The GAOT settings as a run records them (the variant said in words)."""
    exact = st.variant == "exact"
    return {
        "variant": "exact (GAOT as published)" if exact else "plus (parapath's GAOT)",
        "pop_size": st.pop_size,
        "generations": st.generations,
        "reproduction_cycles": st.n_cycles,
        "q": st.q,
        "nonuniform_b": st.nonuniform_b,
        "index_draws": (
            "GAOT's round(rand*(n-1))+1, first and last index at half weight"
            if exact
            else "uniform"
        ),
        "evaluated": (
            "every new child, as GAOT" if exact else "the new individuals of a generation"
        ),
        "initial_population": (
            "uniform random (GAOT)"
            if exact
            else "problem starts (guess at T0, T_min, T_max) + uniform random"
        ),
    }
