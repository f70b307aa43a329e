"""Population methods: the paper's GAOT and pymoo's GA, DE and CMA-ES, on one counter.

Constraint handling: GAOT ranks feasibility first (docs/gaot.md); pymoo methods get the
aggregate violation ``cv`` as one inequality constraint ``G = cv <= 0`` and use pymoo's own
feasibility-first survival.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pymoo.core.problem import Problem as PymooProblem

from .base import BudgetExhausted, EvaluationCounter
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
        out["G"] = np.asarray(ev.cv)[:, None]


@dataclass(frozen=True)
class PopulationOutcome:
    """What a population method returns."""

    x: np.ndarray
    n_generations: int
    message: str
    stopped_early: bool
    settings: dict[str, Any]
    front: np.ndarray | None = None  # (n, n_var) non-dominated designs (multi-objective)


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
        from pymoo.algorithms.soo.nonconvex.cmaes import CMAES

        x0 = np.clip(counter.problem.x_guess, counter.problem.lower, counter.problem.upper)
        kw: dict[str, Any] = {"x0": x0, "sigma": 0.1, "restarts": 0}
        if pop_size:
            kw["popsize"] = pop_size
        return CMAES(**kw), {"sigma": 0.1, "x0": "guess", "pop_size": pop_size or "cma default"}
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
    # pymoo seeds its own operators from this integer; cma (behind CMAES) treats 0 as
    # "seed from the clock", so every method gets seed + 1 (never 0).
    algorithm.setup(adapter, termination=termination, seed=int(seed) + 1, verbose=False)
    generations = 0
    message = "termination criterion met"
    stopped = False
    try:
        while algorithm.has_next():
            algorithm.next()
            generations += 1
            counter.record()
            if counter.stop_requested:
                message, stopped = "stopped by callback", True
                break
    except BudgetExhausted:
        message = "evaluation budget exhausted"
    except KeyboardInterrupt:
        message, stopped = "interrupted", True
    front = None
    if method == "nsga2" and algorithm.opt is not None:
        front = np.asarray(algorithm.opt.get("X"))
    x = counter.best_x if counter.best_x is not None else counter.problem.x_guess
    return PopulationOutcome(np.asarray(x), generations, message, stopped, settings, front)


def run_gaot(
    counter: EvaluationCounter,
    *,
    seed: int,
    settings: GaotSettings | None = None,
) -> PopulationOutcome:
    """The paper's GAOT genetic algorithm (own implementation, parapath.optimizers.gaot)."""
    st = settings or GaotSettings()
    rng = np.random.default_rng(seed)
    problem = counter.problem
    message = "generation limit reached"

    def evaluate(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ev = counter.evaluate(x)
        return np.asarray(ev.f), np.maximum(np.asarray(ev.cv), 0.0)

    def callback(info: GenerationInfo) -> bool:
        counter.record()
        return counter.stop_requested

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
    except BudgetExhausted:
        generations, stopped = len(counter.history().best_f), False
        message = "evaluation budget exhausted"
    x = counter.best_x if counter.best_x is not None else problem.x_guess
    return PopulationOutcome(
        np.asarray(x),
        generations,
        message,
        stopped,
        {
            "pop_size": st.pop_size,
            "generations": st.generations,
            "q": st.q,
            "nonuniform_b": st.nonuniform_b,
            "initial_population": "problem starts (guess at T0, T_min, T_max) + uniform random",
        },
    )
