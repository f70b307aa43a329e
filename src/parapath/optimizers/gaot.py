"""Float-coded genetic algorithm after GAOT (Houck, Joines & Kay, 1995).

This is a faithful re-implementation of the float-coded GA of the *Genetic Algorithm
Optimization Toolbox* for MATLAB that the reference paper used: normalised geometric ranking
selection, elitism, and the seven float operators (arithmetic, heuristic and simple crossover;
boundary, multi-non-uniform, non-uniform and uniform mutation) each applied a fixed number of
times per generation.  See ``docs/gaot.md`` for the formulas.

The algorithm knows nothing about robots: it minimises ``f(x)`` over a box
``lower <= x <= upper`` subject to a non-negative constraint violation ``g(x)``
(``g(x) == 0`` means feasible), both supplied by a vectorised callable.

Differences from GAOT, all forced by the interface and documented in ``docs/gaot.md``:

* GAOT maximises a single fitness.  Here individuals are ranked *feasibility first*
  (Deb's rules): any feasible individual beats any infeasible one, infeasible individuals are
  ranked by smaller violation, feasible ones by smaller objective.  Ties in the violation of
  infeasible individuals are broken by the objective.
* GAOT evaluates every new child immediately.  Here all new individuals of a generation are
  evaluated in one batch after the operators ran, so the heuristic crossover, which needs to
  know which parent is better, draws its parents among the individuals not yet changed in the
  current generation.
* GAOT draws indices as ``round(rand * (n - 1)) + 1``, which gives the first and last index half
  the probability of the others; here indices are drawn uniformly.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = [
    "EvaluateFunction",
    "GaotOutput",
    "GaotSettings",
    "GenerationInfo",
    "arithmetic_crossover",
    "boundary_mutation",
    "feasibility_first_order",
    "gaot_minimize",
    "geometric_ranking_probabilities",
    "heuristic_crossover",
    "multi_nonuniform_mutation",
    "nonuniform_mutation",
    "nonuniform_step",
    "simple_crossover",
    "uniform_mutation",
]

FloatArray = npt.NDArray[np.float64]
EvaluateFunction = Callable[[FloatArray], tuple[npt.ArrayLike, npt.ArrayLike]]
"""``evaluate(X) -> (f, violation)`` with ``X`` of shape (n, d) and both outputs of shape (n,)."""

#: GAOT caps the generation ratio t/G of the non-uniform step at this value, so the step never
#: collapses to exactly zero (GAOT's own constant).
NONUNIFORM_RATIO_CAP = 0.99

#: Probability of the coin flip that sends a mutated variable toward its upper bound.
TOWARD_UPPER_PROBABILITY = 0.5

# Smallest population that allows two distinct parents.
_MIN_POP_SIZE = 2

# Settings fields that count operator applications per generation.
_OPERATOR_COUNT_FIELDS = (
    "arith_xover",
    "heuristic_xover",
    "simple_xover",
    "boundary_mutation",
    "multi_nonuniform_mutation",
    "nonuniform_mutation",
    "uniform_mutation",
)


# --------------------------------------------------------------------------------------------
# Settings and results
# --------------------------------------------------------------------------------------------


def _check_integer(name: str, value: object, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value}")


@dataclass(frozen=True)
class GaotSettings:
    """Parameters of the GAOT float GA; the defaults are GAOT's own defaults.

    Parameters
    ----------
    pop_size : int
        Number of individuals, >= 2 (GAOT default 80).
    generations : int
        Number of generations to run, >= 0 (GAOT default 100).
    q : float
        Probability of selecting the best individual in normalised geometric ranking,
        0 < q < 1 (GAOT default 0.08).
    nonuniform_b : float
        Shape exponent ``b`` of the non-uniform step, > 0 (GAOT default 3).
    arith_xover, heuristic_xover, simple_xover : int
        Applications per generation of the arithmetic, heuristic and simple crossover, >= 0
        (GAOT default 2 each).
    heuristic_retries : int
        Attempts of the heuristic crossover to create an in-bounds child, >= 1 (GAOT default 3).
    boundary_mutation, multi_nonuniform_mutation, nonuniform_mutation, uniform_mutation : int
        Applications per generation of each mutation, >= 0 (GAOT defaults 4, 6, 4, 4).

    Raises
    ------
    ValueError
        If a field is outside its allowed range; the message names the field and its value.
    """

    pop_size: int = 80
    generations: int = 100
    q: float = 0.08
    nonuniform_b: float = 3.0
    arith_xover: int = 2
    heuristic_xover: int = 2
    heuristic_retries: int = 3
    simple_xover: int = 2
    boundary_mutation: int = 4
    multi_nonuniform_mutation: int = 6
    nonuniform_mutation: int = 4
    uniform_mutation: int = 4

    def __post_init__(self) -> None:
        _check_integer("pop_size", self.pop_size, _MIN_POP_SIZE)
        _check_integer("generations", self.generations, 0)
        _check_integer("heuristic_retries", self.heuristic_retries, 1)
        for name in _OPERATOR_COUNT_FIELDS:
            _check_integer(name, getattr(self, name), 0)
        q = self.q
        if (
            isinstance(q, bool)
            or not isinstance(q, numbers.Real)
            or not math.isfinite(q)
            or not 0.0 < q < 1.0
        ):
            raise ValueError(f"q must be a real number with 0 < q < 1, got {q!r}")
        b = self.nonuniform_b
        if (
            isinstance(b, bool)
            or not isinstance(b, numbers.Real)
            or not math.isfinite(b)
            or not b > 0.0
        ):
            raise ValueError(f"nonuniform_b must be a finite real number > 0, got {b!r}")

    @property
    def max_new_per_generation(self) -> int:
        """Upper bound on the individuals evaluated per generation.

        Arithmetic and simple crossover create up to two new individuals per application,
        heuristic crossover at most one (its second child is a copy of the better parent),
        each mutation at most one.
        """
        return (
            2 * self.arith_xover
            + self.heuristic_xover
            + 2 * self.simple_xover
            + self.boundary_mutation
            + self.multi_nonuniform_mutation
            + self.nonuniform_mutation
            + self.uniform_mutation
        )


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class GenerationInfo:
    """Progress report passed to the callback after each completed generation.

    Attributes
    ----------
    generation : int
        Number of the generation just completed, 1-based.
    n_evaluations : int
        Individuals evaluated so far, initial population included.
    best_f : float
        Objective of the best individual (feasibility-first order).
    mean_f : float
        Mean objective of the population.
    best_violation : float
        Constraint violation of the best individual (0 = feasible).
    best_x : numpy.ndarray, shape (d,)
        The best individual (read-only copy).
    """

    generation: int
    n_evaluations: int
    best_f: float
    mean_f: float
    best_violation: float
    best_x: np.ndarray


@dataclass(frozen=True, eq=False)
class GaotOutput:
    """Result of :func:`gaot_minimize`.

    Attributes
    ----------
    x : numpy.ndarray, shape (d,)
        Best individual of the final population (feasibility-first order).  Elitism keeps the
        best individual ever found in the population, so this is also the best ever evaluated.
    f : float
        Objective at ``x``.
    violation : float
        Constraint violation at ``x`` (0 = feasible).
    n_evaluations : int
        Individuals passed to ``evaluate`` in completed calls: ``pop_size`` plus the sizes of
        all generation batches.
    n_generations : int
        Generations actually completed.
    history_best_f, history_mean_f, history_best_violation : numpy.ndarray,
            shape (n_generations + 1,)
        Best objective, mean objective and violation of the best individual of the
        population; entry 0 is the initial population, entry ``t`` the population after
        generation ``t``.
    stopped_early : bool
        True if the callback asked to stop or a ``KeyboardInterrupt`` ended the run.
    """

    x: np.ndarray
    f: float
    violation: float
    n_evaluations: int
    n_generations: int
    history_best_f: np.ndarray
    history_mean_f: np.ndarray
    history_best_violation: np.ndarray
    stopped_early: bool


# --------------------------------------------------------------------------------------------
# Ranking and selection
# --------------------------------------------------------------------------------------------


def feasibility_first_order(f: npt.ArrayLike, violation: npt.ArrayLike) -> npt.NDArray[np.intp]:
    """Indices that sort individuals best first by Deb's feasibility rules.

    Any feasible individual (violation 0) comes before any infeasible one; infeasible ones are
    ordered by increasing violation, feasible ones by increasing objective.  Equal violations
    are ordered by objective, exact ties keep their original order (stable sort).

    Parameters
    ----------
    f : array_like, shape (n,)
        Objective values (minimised).
    violation : array_like, shape (n,)
        Non-negative constraint violations.

    Returns
    -------
    numpy.ndarray of intp, shape (n,)
        Permutation, best individual first.
    """
    # lexsort sorts by the last key first: violation, then objective.
    return np.lexsort((np.asarray(f, dtype=float), np.asarray(violation, dtype=float)))


def _is_strictly_better(f_a: float, v_a: float, f_b: float, v_b: float) -> bool:
    """True if individual a is strictly better than b in the feasibility-first order."""
    if v_a != v_b:
        return v_a < v_b
    return f_a < f_b


def geometric_ranking_probabilities(n: int, q: float) -> FloatArray:
    """Selection probabilities of normalised geometric ranking.

    Rank ``r`` (1 = best) of ``n`` is chosen with probability ``q' (1 - q)**(r - 1)`` with
    ``q' = q / (1 - (1 - q)**n)``, so the probabilities sum to one.

    Parameters
    ----------
    n : int
        Population size, >= 1.
    q : float
        Probability of selecting the best individual before normalisation, 0 < q < 1.

    Returns
    -------
    numpy.ndarray, shape (n,)
        Probability of each rank, best rank first.

    Raises
    ------
    ValueError
        If ``n < 1`` or ``q`` is not in (0, 1).
    """
    _check_integer("n", n, 1)
    if not 0.0 < q < 1.0:
        raise ValueError(f"q must satisfy 0 < q < 1, got {q!r}")
    q_normalised = q / (1.0 - (1.0 - q) ** n)
    return q_normalised * (1.0 - q) ** np.arange(n, dtype=float)


# --------------------------------------------------------------------------------------------
# Operators
# --------------------------------------------------------------------------------------------


def _inside(x: FloatArray, lower: FloatArray, upper: FloatArray) -> FloatArray:
    """Clip against floating-point round-off only; operators keep bounds by construction."""
    return np.clip(x, lower, upper)


def arithmetic_crossover(
    p1: FloatArray, p2: FloatArray, *, rng: np.random.Generator
) -> tuple[FloatArray, FloatArray]:
    """GAOT arithmetic crossover: two complementary convex combinations of the parents.

    ``a ~ U(0, 1)``, ``c1 = a p1 + (1 - a) p2``, ``c2 = (1 - a) p1 + a p2``.

    Parameters
    ----------
    p1, p2 : numpy.ndarray, shape (d,)
        Parents.
    rng : numpy.random.Generator
        Random source (one draw).

    Returns
    -------
    tuple of numpy.ndarray, each shape (d,)
        Children ``(c1, c2)``; ``c1 + c2 == p1 + p2`` up to round-off.
    """
    a = rng.random()
    c1 = a * p1 + (1.0 - a) * p2
    c2 = (1.0 - a) * p1 + a * p2
    return c1, c2


def heuristic_crossover(
    better: FloatArray,
    worse: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    *,
    rng: np.random.Generator,
    retries: int = 3,
) -> tuple[FloatArray, FloatArray]:
    """GAOT heuristic crossover: extrapolate beyond the better parent.

    ``c1 = better + a (better - worse)`` with ``a ~ U(0, 1)``, redrawn up to ``retries`` times
    until ``c1`` lies inside ``[lower, upper]``; if no attempt does, ``c1 = worse``.
    ``c2 = better``.

    Parameters
    ----------
    better, worse : numpy.ndarray, shape (d,)
        The better and the worse parent.
    lower, upper : numpy.ndarray, shape (d,)
        Variable bounds.
    rng : numpy.random.Generator
        Random source (one draw per attempt).
    retries : int
        Number of attempts, >= 1.

    Returns
    -------
    tuple of numpy.ndarray, each shape (d,)
        Children ``(c1, c2)``.
    """
    for _ in range(retries):
        a = rng.random()
        child = better + a * (better - worse)
        if np.all((child >= lower) & (child <= upper)):
            return child, better.copy()
    return worse.copy(), better.copy()


def simple_crossover(
    p1: FloatArray, p2: FloatArray, *, rng: np.random.Generator
) -> tuple[FloatArray, FloatArray]:
    """GAOT simple (one-point) crossover: swap the tails after a random cut.

    The cut ``k`` is uniform in ``1 .. d - 1``; ``c1 = [p1[:k], p2[k:]]`` and
    ``c2 = [p2[:k], p1[k:]]``.  With ``d == 1`` there is no interior cut and the children
    are copies of the parents (no draw is made).

    Parameters
    ----------
    p1, p2 : numpy.ndarray, shape (d,)
        Parents.
    rng : numpy.random.Generator
        Random source (one draw if ``d > 1``).

    Returns
    -------
    tuple of numpy.ndarray, each shape (d,)
        Children ``(c1, c2)``.
    """
    n_var = p1.shape[0]
    if n_var == 1:
        return p1.copy(), p2.copy()
    cut = int(rng.integers(1, n_var))
    c1 = np.concatenate((p1[:cut], p2[cut:]))
    c2 = np.concatenate((p2[:cut], p1[cut:]))
    return c1, c2


def boundary_mutation(
    x: FloatArray, lower: FloatArray, upper: FloatArray, *, rng: np.random.Generator
) -> FloatArray:
    """GAOT boundary mutation: set one random variable to its lower or upper bound.

    Parameters
    ----------
    x : numpy.ndarray, shape (d,)
        Parent.
    lower, upper : numpy.ndarray, shape (d,)
        Variable bounds.
    rng : numpy.random.Generator
        Random source (variable index, then coin flip).

    Returns
    -------
    numpy.ndarray, shape (d,)
        Child.
    """
    child = x.copy()
    index = int(rng.integers(x.shape[0]))
    toward_upper = rng.random() < TOWARD_UPPER_PROBABILITY
    child[index] = upper[index] if toward_upper else lower[index]
    return child


def nonuniform_step(
    distance: npt.ArrayLike,
    u: npt.ArrayLike,
    generation: int,
    max_generations: int,
    b: float,
) -> FloatArray:
    """GAOT's non-uniform step ``y (u (1 - r))**b`` with ``r = min(t / G, 0.99)``.

    Parameters
    ----------
    distance : array_like
        ``y``, distance from the variable to the bound it moves toward, >= 0.
    u : array_like
        Uniform draws in [0, 1), broadcastable with ``distance``.
    generation : int
        Current generation ``t``.
    max_generations : int
        Total generations ``G``, >= 1.
    b : float
        Shape exponent, > 0.

    Returns
    -------
    numpy.ndarray
        Step lengths, ``0 <= step < distance`` for ``distance > 0``.
    """
    ratio = min(generation / max_generations, NONUNIFORM_RATIO_CAP)
    distance = np.asarray(distance, dtype=float)
    return distance * (np.asarray(u, dtype=float) * (1.0 - ratio)) ** b


def _nonuniform_move(
    values: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    toward_upper: npt.NDArray[np.bool_],
    u: FloatArray,
    generation: int,
    max_generations: int,
    b: float,
) -> FloatArray:
    distance = np.where(toward_upper, upper - values, values - lower)
    step = nonuniform_step(distance, u, generation, max_generations, b)
    moved = np.where(toward_upper, values + step, values - step)
    return _inside(moved, lower, upper)


def multi_nonuniform_mutation(
    x: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    *,
    rng: np.random.Generator,
    generation: int,
    max_generations: int,
    b: float = 3.0,
) -> FloatArray:
    """GAOT multi-non-uniform mutation: move every variable by the non-uniform step.

    Each variable gets its own coin flip for the direction and its own ``u``.

    Parameters
    ----------
    x : numpy.ndarray, shape (d,)
        Parent.
    lower, upper : numpy.ndarray, shape (d,)
        Variable bounds.
    rng : numpy.random.Generator
        Random source (d directions, then d step draws).
    generation, max_generations : int
        ``t`` and ``G`` of the non-uniform step.
    b : float
        Shape exponent of the non-uniform step.

    Returns
    -------
    numpy.ndarray, shape (d,)
        Child.
    """
    n_var = x.shape[0]
    toward_upper = rng.random(n_var) < TOWARD_UPPER_PROBABILITY
    u = rng.random(n_var)
    return _nonuniform_move(x, lower, upper, toward_upper, u, generation, max_generations, b)


def nonuniform_mutation(
    x: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    *,
    rng: np.random.Generator,
    generation: int,
    max_generations: int,
    b: float = 3.0,
) -> FloatArray:
    """GAOT non-uniform mutation: move one random variable by the non-uniform step.

    Parameters
    ----------
    x : numpy.ndarray, shape (d,)
        Parent.
    lower, upper : numpy.ndarray, shape (d,)
        Variable bounds.
    rng : numpy.random.Generator
        Random source (index, direction, step draw).
    generation, max_generations : int
        ``t`` and ``G`` of the non-uniform step.
    b : float
        Shape exponent of the non-uniform step.

    Returns
    -------
    numpy.ndarray, shape (d,)
        Child.
    """
    child = x.copy()
    i = int(rng.integers(x.shape[0]))
    toward_upper = np.array([rng.random() < TOWARD_UPPER_PROBABILITY])
    u = np.array([rng.random()])
    child[i : i + 1] = _nonuniform_move(
        x[i : i + 1],
        lower[i : i + 1],
        upper[i : i + 1],
        toward_upper,
        u,
        generation,
        max_generations,
        b,
    )
    return child


def uniform_mutation(
    x: FloatArray, lower: FloatArray, upper: FloatArray, *, rng: np.random.Generator
) -> FloatArray:
    """GAOT uniform mutation: redraw one random variable uniformly within its bounds.

    Parameters
    ----------
    x : numpy.ndarray, shape (d,)
        Parent.
    lower, upper : numpy.ndarray, shape (d,)
        Variable bounds.
    rng : numpy.random.Generator
        Random source (index, then value).

    Returns
    -------
    numpy.ndarray, shape (d,)
        Child.
    """
    child = x.copy()
    i = int(rng.integers(x.shape[0]))
    child[i] = lower[i] + rng.random() * (upper[i] - lower[i])
    child[i] = min(max(child[i], lower[i]), upper[i])
    return child


# --------------------------------------------------------------------------------------------
# Working population with a "known fitness" mask
# --------------------------------------------------------------------------------------------


class _Population:
    """Population matrix with objective, violation and a mask of up-to-date evaluations."""

    def __init__(self, x: FloatArray, f: FloatArray, violation: FloatArray) -> None:
        self.x = x
        self.f = f
        self.violation = violation
        self.known = np.ones(x.shape[0], dtype=bool)

    def _snapshot(self, row: int) -> tuple[FloatArray, float, float, bool]:
        return self.x[row].copy(), self.f[row], self.violation[row], bool(self.known[row])

    def _store(
        self,
        row: int,
        child: FloatArray,
        parents: tuple[tuple[FloatArray, float, float, bool], ...],
    ) -> None:
        # As GAOT: a child identical to one of its parents inherits its evaluation.
        self.x[row] = child
        for parent_x, parent_f, parent_v, parent_known in parents:
            if np.array_equal(child, parent_x):
                self.f[row], self.violation[row], self.known[row] = (
                    parent_f,
                    parent_v,
                    parent_known,
                )
                return
        self.f[row] = np.nan
        self.violation[row] = np.nan
        self.known[row] = False

    def write_pair(self, a: int, b: int, c1: FloatArray, c2: FloatArray) -> None:
        parents = (self._snapshot(a), self._snapshot(b))
        self._store(a, c1, parents)
        self._store(b, c2, parents)

    def write_one(self, a: int, child: FloatArray) -> None:
        self._store(a, child, (self._snapshot(a),))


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


def _pick(n: int, rng: np.random.Generator) -> int:
    return int(rng.integers(n))


def _apply_operators(
    pop: _Population,
    lower: FloatArray,
    upper: FloatArray,
    generation: int,
    settings: GaotSettings,
    rng: np.random.Generator,
) -> None:
    """Apply all GAOT operators by count, in GAOT's order, in place."""
    n = pop.x.shape[0]
    for _ in range(settings.arith_xover):
        a, b = _pick(n, rng), _pick(n, rng)
        c1, c2 = arithmetic_crossover(pop.x[a], pop.x[b], rng=rng)
        # Convex combinations stay in the box; the clip only removes round-off.
        pop.write_pair(a, b, _inside(c1, lower, upper), _inside(c2, lower, upper))
    for _ in range(settings.heuristic_xover):
        # Which parent is better must be known without an extra evaluation call, so the
        # parents are drawn among the individuals not changed yet in this generation.
        candidates = np.flatnonzero(pop.known)
        if candidates.size == 0:
            break
        a = int(candidates[_pick(candidates.size, rng)])
        b = int(candidates[_pick(candidates.size, rng)])
        # GAOT: parent a is the better one only if strictly better, otherwise b.
        a_better = _is_strictly_better(pop.f[a], pop.violation[a], pop.f[b], pop.violation[b])
        better, worse = (pop.x[a], pop.x[b]) if a_better else (pop.x[b], pop.x[a])
        c1, c2 = heuristic_crossover(
            better, worse, lower, upper, rng=rng, retries=settings.heuristic_retries
        )
        pop.write_pair(a, b, c1, c2)
    for _ in range(settings.simple_xover):
        a, b = _pick(n, rng), _pick(n, rng)
        pop.write_pair(a, b, *simple_crossover(pop.x[a], pop.x[b], rng=rng))
    for _ in range(settings.boundary_mutation):
        a = _pick(n, rng)
        pop.write_one(a, boundary_mutation(pop.x[a], lower, upper, rng=rng))
    nonuniform_kwargs = {
        "generation": generation,
        "max_generations": settings.generations,
        "b": settings.nonuniform_b,
    }
    for _ in range(settings.multi_nonuniform_mutation):
        a = _pick(n, rng)
        child = multi_nonuniform_mutation(pop.x[a], lower, upper, rng=rng, **nonuniform_kwargs)
        pop.write_one(a, child)
    for _ in range(settings.nonuniform_mutation):
        a = _pick(n, rng)
        child = nonuniform_mutation(pop.x[a], lower, upper, rng=rng, **nonuniform_kwargs)
        pop.write_one(a, child)
    for _ in range(settings.uniform_mutation):
        a = _pick(n, rng)
        pop.write_one(a, uniform_mutation(pop.x[a], lower, upper, rng=rng))


def _next_generation(
    x: FloatArray,
    f: FloatArray,
    violation: FloatArray,
    evaluate: EvaluateFunction,
    lower: FloatArray,
    upper: FloatArray,
    generation: int,
    selection_p: FloatArray,
    settings: GaotSettings,
    rng: np.random.Generator,
) -> tuple[FloatArray, FloatArray, FloatArray, int]:
    """One GAOT generation; returns the new population and the number of evaluations."""
    n = x.shape[0]
    order = feasibility_first_order(f, violation)
    elite = int(order[0])
    # Normalised geometric ranking, n draws with replacement; index 0 of selection_p = best.
    chosen = order[rng.choice(n, size=n, replace=True, p=selection_p)]
    pop = _Population(x[chosen].copy(), f[chosen].copy(), violation[chosen].copy())
    _apply_operators(pop, lower, upper, generation, settings, rng)
    changed = np.flatnonzero(~pop.known)
    if changed.size:
        pop.f[changed], pop.violation[changed] = _evaluate_batch(evaluate, pop.x[changed])
    # Elitism: the best of the old population replaces the worst of the new one.
    worst = int(feasibility_first_order(pop.f, pop.violation)[-1])
    pop.x[worst] = x[elite]
    pop.f[worst] = f[elite]
    pop.violation[worst] = violation[elite]
    return pop.x, pop.f, pop.violation, int(changed.size)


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
        population and at most once per generation with only the individuals changed in it.
    lower, upper : array_like, shape (d,)
        Finite bounds with ``lower < upper``.
    rng : numpy.random.Generator
        The only source of randomness: the same seed gives bit-identical results.
    settings : GaotSettings, optional
        GA parameters; GAOT's defaults if omitted.
    initial_population : array_like, shape (k, d), optional
        Up to ``pop_size`` individuals within the bounds used as the first rows of the initial
        population; the remaining rows are drawn uniformly within the bounds.
    callback : callable, optional
        Called with a :class:`GenerationInfo` after each generation; returning True stops the
        run (``stopped_early=True``).

    Returns
    -------
    GaotOutput
        Best individual and run history.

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
        with the best individual so far and ``stopped_early=True``.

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

    x = _initial_population(initial_population, lo, hi, settings.pop_size, rng)
    f, violation = _evaluate_batch(evaluate, x)
    n_evaluations = settings.pop_size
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
    for generation in range(1, settings.generations + 1):
        try:
            x, f, violation, n_new = _next_generation(
                x, f, violation, evaluate, lo, hi, generation, selection_p, settings, rng
            )
        except KeyboardInterrupt:
            stopped_early = True
            break
        n_evaluations += n_new
        n_generations = generation
        best = record(f, violation)
        if callback is None:
            continue
        info = GenerationInfo(
            generation=generation,
            n_evaluations=n_evaluations,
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
        n_evaluations=n_evaluations,
        n_generations=n_generations,
        history_best_f=_readonly(np.array(history_best_f)),
        history_mean_f=_readonly(np.array(history_mean_f)),
        history_best_violation=_readonly(np.array(history_best_violation)),
        stopped_early=stopped_early,
    )
