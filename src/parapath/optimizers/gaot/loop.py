"""The GAOT generation loop: population, evaluation bookkeeping, :func:`gaot_minimize`."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from .operators import (
    _draw,
    _gaot_rank_order,
    _gaot_select,
    _inside,
    _is_strictly_better,
    arithmetic_crossover,
    boundary_mutation,
    feasibility_first_order,
    geometric_ranking_probabilities,
    heuristic_crossover,
    multi_nonuniform_mutation,
    nonuniform_mutation,
    simple_crossover,
    uniform_mutation,
)
from .settings import (
    EvaluateFunction,
    FloatArray,
    GaotOutput,
    GaotSettings,
    GenerationInfo,
    _readonly,
)

# --------------------------------------------------------------------------------------------
# Evaluation bookkeeping
# --------------------------------------------------------------------------------------------


class _Evaluator:
    """``evaluate`` with its output checked and the evaluations of completed calls counted."""

    def __init__(self, evaluate: EvaluateFunction) -> None:
        self.evaluate = evaluate
        self.n_evaluations = 0

    def __call__(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        f, v = _evaluate_batch(self.evaluate, x)
        self.n_evaluations += x.shape[0]
        return f, v


# Snapshot of a row: values, objective, violation, evaluated?, index of its queued evaluation.
_Snapshot = tuple[FloatArray, float, float, bool, int]


class _Population:
    """Working population of one generation, with the evaluations still to be made.

    ``known[row]`` says whether the objective and violation of a row are up to date.  With
    ``queue_children`` (variant ``"exact"``) every new child is queued for evaluation when it
    is made, as GAOT evaluates it, also if a later operator overwrites it; ``pending_of[row]``
    is the queue entry whose result the row takes (-1: none).  Without it (``"plus"``) the
    rows not known at the end of the generation are evaluated, once each.
    """

    def __init__(
        self, x: FloatArray, f: FloatArray, violation: FloatArray, *, queue_children: bool
    ) -> None:
        self.x = x
        self.f = f
        self.violation = violation
        self.known = np.ones(x.shape[0], dtype=bool)
        self.pending_of = np.full(x.shape[0], -1, dtype=np.intp)
        self.queue: list[FloatArray] = []
        self.queue_children = queue_children

    def _snapshot(self, row: int) -> _Snapshot:
        return (
            self.x[row].copy(),
            float(self.f[row]),
            float(self.violation[row]),
            bool(self.known[row]),
            int(self.pending_of[row]),
        )

    def _store(self, row: int, child: FloatArray, parents: tuple[_Snapshot, ...]) -> None:
        # As GAOT: a child identical to one of its parents inherits its evaluation.
        self.x[row] = child
        for parent_x, parent_f, parent_v, parent_known, parent_pending in parents:
            if np.array_equal(child, parent_x):
                self.f[row] = parent_f
                self.violation[row] = parent_v
                self.known[row] = parent_known
                self.pending_of[row] = parent_pending
                return
        self.f[row] = np.nan
        self.violation[row] = np.nan
        self.known[row] = False
        self.pending_of[row] = -1
        if self.queue_children:
            self.pending_of[row] = len(self.queue)
            self.queue.append(self.x[row].copy())

    def write_pair(self, a: int, b: int, c1: FloatArray, c2: FloatArray) -> None:
        parents = (self._snapshot(a), self._snapshot(b))
        self._store(a, c1, parents)
        self._store(b, c2, parents)

    def write_one(self, a: int, child: FloatArray) -> None:
        self._store(a, child, (self._snapshot(a),))

    def evaluate_pending(self, evaluator: _Evaluator) -> None:
        """Evaluate what is due: the queued children (exact) or the unknown rows (plus)."""
        if self.queue_children:
            if not self.queue:
                return
            f, v = evaluator(np.array(self.queue))
            rows = np.flatnonzero(self.pending_of >= 0)
            self.f[rows] = f[self.pending_of[rows]]
            self.violation[rows] = v[self.pending_of[rows]]
            self.known[rows] = True
            self.pending_of[rows] = -1
            self.queue = []
            return
        rows = np.flatnonzero(~self.known)
        if rows.size:
            self.f[rows], self.violation[rows] = evaluator(self.x[rows])
            self.known[rows] = True


# --------------------------------------------------------------------------------------------
# Validation helpers
# --------------------------------------------------------------------------------------------


def _validate_bounds(lower: npt.ArrayLike, upper: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    lo = np.array(lower, dtype=float)
    hi = np.array(upper, dtype=float)
    if lo.ndim != 1 or lo.size == 0:
        raise ValueError(f"lower must be a non-empty 1-D array, got shape {lo.shape}")
    if hi.shape != lo.shape:
        raise ValueError(f"upper must have the shape of lower {lo.shape}, got shape {hi.shape}")
    for name, arr in (("lower", lo), ("upper", hi)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"{name}[{i}] must be finite, got {arr[i]}")
    bad = np.flatnonzero(~(lo < hi))
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"lower[{i}] must be < upper[{i}], got lower[{i}]={lo[i]} >= upper[{i}]={hi[i]}"
        )
    lo.setflags(write=False)
    hi.setflags(write=False)
    return lo, hi


def _initial_population(
    initial_population: npt.ArrayLike | None,
    lower: FloatArray,
    upper: FloatArray,
    pop_size: int,
    rng: np.random.Generator,
) -> FloatArray:
    n_var = lower.shape[0]
    if initial_population is None:
        given = np.empty((0, n_var))
    else:
        given = np.array(initial_population, dtype=float)
        if given.ndim != 2 or given.shape[1] != n_var:
            raise ValueError(
                f"initial_population must have shape (k, {n_var}), got shape {given.shape}"
            )
        if given.shape[0] > pop_size:
            raise ValueError(
                f"initial_population must have at most pop_size={pop_size} rows, "
                f"got {given.shape[0]}"
            )
        bad_rows, bad_cols = np.nonzero(~np.isfinite(given) | (given < lower) | (given > upper))
        if bad_rows.size:
            r, c = int(bad_rows[0]), int(bad_cols[0])
            raise ValueError(
                f"initial_population[{r}, {c}]={given[r, c]} must be finite and within "
                f"[lower[{c}], upper[{c}]] = [{lower[c]}, {upper[c]}]"
            )
    n_fill = pop_size - given.shape[0]
    fill = lower + rng.random((n_fill, n_var)) * (upper - lower)
    return _inside(np.vstack((given, fill)), lower, upper)


def _evaluate_batch(evaluate: EvaluateFunction, x: FloatArray) -> tuple[FloatArray, FloatArray]:
    n = x.shape[0]
    result = evaluate(x.copy())
    try:
        f_raw, v_raw = result
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"evaluate must return a pair (f, violation), got {type(result).__name__}"
        ) from exc
    f = np.array(f_raw, dtype=float)
    v = np.array(v_raw, dtype=float)
    if f.shape != (n,):
        raise ValueError(f"evaluate returned f of shape {f.shape}, expected ({n},)")
    if v.shape != (n,):
        raise ValueError(f"evaluate returned violation of shape {v.shape}, expected ({n},)")
    if np.isnan(f).any():
        i = int(np.flatnonzero(np.isnan(f))[0])
        raise ValueError(f"evaluate returned f[{i}]=nan; f must not be NaN")
    bad = np.flatnonzero(~(v >= 0.0))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"evaluate returned violation[{i}]={v[i]}; violation must be >= 0")
    return f, v


# --------------------------------------------------------------------------------------------
# The GA
# --------------------------------------------------------------------------------------------


def _apply_operators(
    pop: _Population,
    lower: FloatArray,
    upper: FloatArray,
    generation: int,
    settings: GaotSettings,
    evaluator: _Evaluator,
    rng: np.random.Generator,
) -> None:
    """Apply all GAOT operators by count, in GAOT's order, in place."""
    n = pop.x.shape[0]
    draw = settings.index_draw
    exact = settings.variant == "exact"
    for _ in range(settings.arith_xover):
        a, b = _draw(n, rng, draw), _draw(n, rng, draw)
        c1, c2 = arithmetic_crossover(pop.x[a], pop.x[b], rng=rng)
        # Convex combinations stay in the box; the clip only removes round-off.
        pop.write_pair(a, b, _inside(c1, lower, upper), _inside(c2, lower, upper))
    for _ in range(settings.heuristic_xover):
        if exact:
            # GAOT compares the evaluated parents: evaluate the queued children first if a
            # parent is one of them.
            a, b = _draw(n, rng, draw), _draw(n, rng, draw)
            if not (pop.known[a] and pop.known[b]):
                pop.evaluate_pending(evaluator)
        else:
            # One batch per generation: the parents are drawn among the individuals not
            # changed yet in this generation.
            candidates = np.flatnonzero(pop.known)
            if candidates.size == 0:
                break
            a = int(candidates[_draw(candidates.size, rng, draw)])
            b = int(candidates[_draw(candidates.size, rng, draw)])
        # GAOT: parent a is the better one only if strictly better, otherwise b.
        a_better = _is_strictly_better(pop.f[a], pop.violation[a], pop.f[b], pop.violation[b])
        better, worse = (pop.x[a], pop.x[b]) if a_better else (pop.x[b], pop.x[a])
        c1, c2 = heuristic_crossover(
            better, worse, lower, upper, rng=rng, retries=settings.heuristic_retries
        )
        pop.write_pair(a, b, c1, c2)
    for _ in range(settings.simple_xover):
        a, b = _draw(n, rng, draw), _draw(n, rng, draw)
        pop.write_pair(a, b, *simple_crossover(pop.x[a], pop.x[b], rng=rng, draw=draw))
    for _ in range(settings.boundary_mutation):
        a = _draw(n, rng, draw)
        pop.write_one(a, boundary_mutation(pop.x[a], lower, upper, rng=rng, draw=draw))
    g_max, b_shape, cap = settings.generations, settings.nonuniform_b, settings.ratio_cap
    for _ in range(settings.multi_nonuniform_mutation):
        a = _draw(n, rng, draw)
        child = multi_nonuniform_mutation(
            pop.x[a],
            lower,
            upper,
            rng=rng,
            generation=generation,
            max_generations=g_max,
            b=b_shape,
            ratio_cap=cap,
        )
        pop.write_one(a, child)
    for _ in range(settings.nonuniform_mutation):
        a = _draw(n, rng, draw)
        child = nonuniform_mutation(
            pop.x[a],
            lower,
            upper,
            rng=rng,
            generation=generation,
            max_generations=g_max,
            b=b_shape,
            ratio_cap=cap,
            draw=draw,
        )
        pop.write_one(a, child)
    for _ in range(settings.uniform_mutation):
        a = _draw(n, rng, draw)
        pop.write_one(a, uniform_mutation(pop.x[a], lower, upper, rng=rng, draw=draw))


def _next_generation(
    x: FloatArray,
    f: FloatArray,
    violation: FloatArray,
    evaluator: _Evaluator,
    lower: FloatArray,
    upper: FloatArray,
    generation: int,
    selection_p: FloatArray,
    settings: GaotSettings,
    rng: np.random.Generator,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """One GAOT generation (selection, operators, evaluation, elitism): the new population."""
    n = x.shape[0]
    exact = settings.variant == "exact"
    order = feasibility_first_order(f, violation)
    # Elitism keeps the best of the old population (MATLAB's max: the first of equal bests).
    elite = int(order[0])
    # Normalised geometric ranking, n draws with replacement; index 0 of selection_p = best.
    if exact:
        chosen = _gaot_select(f, violation, selection_p, rng)
    else:
        chosen = order[rng.choice(n, size=n, replace=True, p=selection_p)]
    pop = _Population(
        x[chosen].copy(), f[chosen].copy(), violation[chosen].copy(), queue_children=exact
    )
    _apply_operators(pop, lower, upper, generation, settings, evaluator, rng)
    pop.evaluate_pending(evaluator)
    # Elitism: the best of the old population replaces the worst of the new one (exact:
    # MATLAB's min, the first of equal worsts).
    if exact:
        worst = int(_gaot_rank_order(pop.f, pop.violation)[-1])
    else:
        worst = int(feasibility_first_order(pop.f, pop.violation)[-1])
    pop.x[worst] = x[elite]
    pop.f[worst] = f[elite]
    pop.violation[worst] = violation[elite]
    return pop.x, pop.f, pop.violation


def gaot_minimize(
    evaluate: EvaluateFunction,
    lower: npt.ArrayLike,
    upper: npt.ArrayLike,
    *,
    rng: np.random.Generator,
    settings: GaotSettings | None = None,
    initial_population: npt.ArrayLike | None = None,
    callback: Callable[[GenerationInfo], bool | None] | None = None,
) -> GaotOutput:
    """Minimise a box-bounded, optionally constrained function with GAOT's float GA.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(X) -> (f, violation)``: ``X`` has shape (n, d) (a copy, free to modify);
        ``f`` and ``violation`` have shape (n,), ``violation >= 0`` with 0 meaning feasible;
        ``f`` must not be NaN (``inf`` is allowed).  It is called once for the initial
        population, then with new individuals only: in the ``"exact"`` variant with the
        children queued so far whenever a fitness is needed (a heuristic crossover whose
        parent is a new child; the end of the generation), in the ``"plus"`` variant at most
        once per generation.  It must be deterministic: when it is called does not matter.
    lower, upper : array_like, shape (d,)
        Finite bounds with ``lower < upper``.
    rng : numpy.random.Generator
        The only source of randomness: the same seed gives bit-identical results.
    settings : GaotSettings, optional
        GA parameters and variant; GAOT's defaults (variant ``"exact"``) if omitted.
    initial_population : array_like, shape (k, d), optional
        Up to ``pop_size`` individuals within the bounds used as the first rows of the initial
        population; the remaining rows are drawn uniformly within the bounds (GAOT: all).
    callback : callable, optional
        Called with a :class:`GenerationInfo` after each generation; returning True stops the
        run (``stopped_early=True``).

    Returns
    -------
    GaotOutput
        Best individual of the final population and run history.

    Raises
    ------
    ValueError
        For invalid bounds, initial population or ``evaluate`` output.
    TypeError
        If ``rng`` is not a :class:`numpy.random.Generator` or ``settings`` not a
        :class:`GaotSettings`.
    KeyboardInterrupt
        Only if raised while evaluating the initial population (nothing to return yet).
        Raised inside ``evaluate`` or ``callback`` during a generation it ends the run cleanly
        with the best individual of the last completed generation and ``stopped_early=True``.

    Notes
    -----
    Individuals are ranked feasibility first (Deb's rules), for selection, elitism and the
    heuristic crossover: feasible beats infeasible, smaller violation beats larger, and among
    feasible individuals smaller ``f`` wins.
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    if settings is None:
        settings = GaotSettings()
    elif not isinstance(settings, GaotSettings):
        raise TypeError(f"settings must be a GaotSettings, got {type(settings).__name__}")
    if not callable(evaluate):
        raise TypeError(f"evaluate must be callable, got {type(evaluate).__name__}")
    lo, hi = _validate_bounds(lower, upper)

    evaluator = _Evaluator(evaluate)
    x = _initial_population(initial_population, lo, hi, settings.pop_size, rng)
    f, violation = evaluator(x)
    selection_p = geometric_ranking_probabilities(settings.pop_size, settings.q)

    history_best_f: list[float] = []
    history_mean_f: list[float] = []
    history_best_violation: list[float] = []

    def record(f: FloatArray, violation: FloatArray) -> int:
        best = int(feasibility_first_order(f, violation)[0])
        history_best_f.append(float(f[best]))
        history_mean_f.append(float(np.mean(f)))
        history_best_violation.append(float(violation[best]))
        return best

    best = record(f, violation)
    n_generations = 0
    stopped_early = False
    for generation in range(1, settings.n_cycles + 1):
        try:
            x, f, violation = _next_generation(
                x, f, violation, evaluator, lo, hi, generation, selection_p, settings, rng
            )
        except KeyboardInterrupt:
            stopped_early = True
            break
        n_generations = generation
        best = record(f, violation)
        if callback is None:
            continue
        info = GenerationInfo(
            generation=generation,
            n_evaluations=evaluator.n_evaluations,
            best_f=history_best_f[-1],
            mean_f=history_mean_f[-1],
            best_violation=history_best_violation[-1],
            best_x=_readonly(x[best].copy()),
        )
        try:
            stop = callback(info)
        except KeyboardInterrupt:
            stopped_early = True
            break
        if stop:
            stopped_early = True
            break

    return GaotOutput(
        x=_readonly(x[best].copy()),
        f=float(f[best]),
        violation=float(violation[best]),
        n_evaluations=evaluator.n_evaluations,
        n_generations=n_generations,
        history_best_f=_readonly(np.array(history_best_f)),
        history_mean_f=_readonly(np.array(history_mean_f)),
        history_best_violation=_readonly(np.array(history_best_violation)),
        stopped_early=stopped_early,
    )
