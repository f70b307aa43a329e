"""GAOT's ranking, selection and the seven float operators (``docs/gaot.md``).

Each operator is a function of its parents, the bounds and a ``numpy.random.Generator``;
the formulas and their GAOT file names are in ``docs/gaot.md``.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from .settings import (
    _INDEX_DRAWS,
    _RATIO_CAPS,
    NONUNIFORM_RATIO_CAP,
    TOWARD_UPPER_PROBABILITY,
    FloatArray,
    IndexDraw,
    RatioCap,
    _check_integer,
)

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


def _gaot_rank_order(f: FloatArray, violation: FloatArray) -> npt.NDArray[np.intp]:
    """Best first, with MATLAB's tie rule of GAOT's ``normGeomSelect``: among exact ties the
    higher index ranks better (GAOT sorts the fitness ascending, stably, and ranks from the
    end), so the last entry is the lowest index among the worst, as MATLAB's ``min`` picks."""
    index = np.arange(f.shape[0])
    return np.lexsort((-index, f, violation))


def _gaot_select(
    f: FloatArray, violation: FloatArray, selection_p: FloatArray, rng: np.random.Generator
) -> npt.NDArray[np.intp]:
    """GAOT's ``normGeomSelect``: indices of the ``n`` selected individuals.

    Each individual gets the probability of its rank (:func:`_gaot_rank_order`), the
    probabilities are summed up in the order of the population, and ``n`` sorted uniform
    draws are looked up in that cumulative sum; so the selection keeps the population order.
    """
    p_of_row = np.empty_like(selection_p)
    p_of_row[_gaot_rank_order(f, violation)] = selection_p
    cumulative = np.cumsum(p_of_row)
    u = np.sort(rng.random(f.shape[0]))
    # GAOT takes the first individual whose cumulative sum exceeds the draw; the minimum
    # guards against a last cumulative sum below 1 by round-off.
    chosen = np.searchsorted(cumulative, u, side="right")
    return np.minimum(chosen, f.shape[0] - 1)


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
# Index draws
# --------------------------------------------------------------------------------------------


def draw_index(n: int, rng: np.random.Generator, draw: IndexDraw = "gaot") -> int:
    """One random index in ``0 .. n - 1``, drawn as GAOT draws it or uniformly.

    GAOT picks parents, the mutated variable and the cut point with
    ``round(rand * (n - 1)) + 1`` (1-based), so that index 0 and index ``n - 1`` each have
    probability ``1 / (2 (n - 1))`` and every other index ``1 / (n - 1)`` (``n >= 2``).
    ``draw="uniform"`` gives each index ``1 / n``.

    Parameters
    ----------
    n : int
        Number of indices, >= 1.
    rng : numpy.random.Generator
        Random source (one draw).
    draw : {"gaot", "uniform"}
        GAOT's rounding rule or a uniform draw.

    Returns
    -------
    int
        The index, ``0 <= index < n``.

    Raises
    ------
    ValueError
        If ``n < 1`` or ``draw`` is not known.
    """
    _check_integer("n", n, 1)
    return _draw(n, rng, draw)


def _draw(n: int, rng: np.random.Generator, draw: IndexDraw) -> int:
    """:func:`draw_index` without the check of ``n`` (the GA's inner loop)."""
    if draw == "gaot":
        # MATLAB's round is half away from zero; rand * (n - 1) >= 0, so floor(v + 0.5).
        return math.floor(rng.random() * (n - 1) + 0.5)
    if draw == "uniform":
        return int(rng.integers(n))
    raise ValueError(f"draw must be one of {', '.join(map(repr, _INDEX_DRAWS))}, got {draw!r}")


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
    p1: FloatArray, p2: FloatArray, *, rng: np.random.Generator, draw: IndexDraw = "gaot"
) -> tuple[FloatArray, FloatArray]:
    """GAOT simple (one-point) crossover: swap the tails after a random cut.

    The cut ``k`` is in ``1 .. d - 1``, drawn as GAOT does (``round(rand * (d - 2)) + 1``:
    the cuts 1 and ``d - 1`` at half weight) or uniformly; ``c1 = [p1[:k], p2[k:]]`` and
    ``c2 = [p2[:k], p1[k:]]``.  With ``d == 1`` there is no interior cut and the children
    are copies of the parents (no draw is made).

    Parameters
    ----------
    p1, p2 : numpy.ndarray, shape (d,)
        Parents.
    rng : numpy.random.Generator
        Random source (one draw if ``d > 1``).
    draw : {"gaot", "uniform"}
        How the cut is drawn (:func:`draw_index` over the ``d - 1`` interior cuts).

    Returns
    -------
    tuple of numpy.ndarray, each shape (d,)
        Children ``(c1, c2)``.
    """
    n_var = p1.shape[0]
    if n_var == 1:
        return p1.copy(), p2.copy()
    cut = 1 + _draw(n_var - 1, rng, draw)
    c1 = np.concatenate((p1[:cut], p2[cut:]))
    c2 = np.concatenate((p2[:cut], p1[cut:]))
    return c1, c2


def boundary_mutation(
    x: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    *,
    rng: np.random.Generator,
    draw: IndexDraw = "gaot",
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
    draw : {"gaot", "uniform"}
        How the variable is drawn (:func:`draw_index`).

    Returns
    -------
    numpy.ndarray, shape (d,)
        Child.
    """
    child = x.copy()
    index = _draw(x.shape[0], rng, draw)
    toward_upper = rng.random() < TOWARD_UPPER_PROBABILITY
    child[index] = upper[index] if toward_upper else lower[index]
    return child


def nonuniform_step(
    distance: npt.ArrayLike,
    u: npt.ArrayLike,
    generation: int,
    max_generations: int,
    b: float,
    *,
    ratio_cap: RatioCap = "gaot",
) -> FloatArray:
    """GAOT's non-uniform step ``y (u (1 - r))**b``.

    GAOT's ``delta.m`` takes ``r = t / G`` and sets ``r = 0.99`` only when ``r > 1`` (so the
    step is zero at ``t = G``); ``ratio_cap="min"`` takes ``r = min(t / G, 0.99)`` instead.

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
    ratio_cap : {"gaot", "min"}
        The ratio rule.

    Returns
    -------
    numpy.ndarray
        Step lengths; ``0 <= step < distance`` for ``distance > 0`` (as ``u < 1``).

    Raises
    ------
    ValueError
        If ``ratio_cap`` is not known.
    """
    ratio = generation / max_generations
    if ratio_cap == "min":
        ratio = min(ratio, NONUNIFORM_RATIO_CAP)
    elif ratio_cap != "gaot":
        raise ValueError(
            f"ratio_cap must be one of {', '.join(map(repr, _RATIO_CAPS))}, got {ratio_cap!r}"
        )
    elif ratio > 1.0:
        ratio = NONUNIFORM_RATIO_CAP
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
    ratio_cap: RatioCap,
) -> FloatArray:
    distance = np.where(toward_upper, upper - values, values - lower)
    step = nonuniform_step(distance, u, generation, max_generations, b, ratio_cap=ratio_cap)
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
    ratio_cap: RatioCap = "gaot",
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
    ratio_cap : {"gaot", "min"}
        Ratio rule of the non-uniform step (:func:`nonuniform_step`).

    Returns
    -------
    numpy.ndarray, shape (d,)
        Child.
    """
    n_var = int(x.shape[0])  # an int: selects the array overload of Generator.random
    toward_upper = rng.random(n_var) < TOWARD_UPPER_PROBABILITY
    u = rng.random(n_var)
    return _nonuniform_move(
        x, lower, upper, toward_upper, u, generation, max_generations, b, ratio_cap
    )


def nonuniform_mutation(
    x: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    *,
    rng: np.random.Generator,
    generation: int,
    max_generations: int,
    b: float = 3.0,
    ratio_cap: RatioCap = "gaot",
    draw: IndexDraw = "gaot",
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
    ratio_cap : {"gaot", "min"}
        Ratio rule of the non-uniform step (:func:`nonuniform_step`).
    draw : {"gaot", "uniform"}
        How the variable is drawn (:func:`draw_index`).

    Returns
    -------
    numpy.ndarray, shape (d,)
        Child.
    """
    child = x.copy()
    i = _draw(x.shape[0], rng, draw)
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
        ratio_cap,
    )
    return child


def uniform_mutation(
    x: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    *,
    rng: np.random.Generator,
    draw: IndexDraw = "gaot",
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
    draw : {"gaot", "uniform"}
        How the variable is drawn (:func:`draw_index`).

    Returns
    -------
    numpy.ndarray, shape (d,)
        Child.
    """
    child = x.copy()
    i = _draw(x.shape[0], rng, draw)
    child[i] = lower[i] + rng.random() * (upper[i] - lower[i])
    child[i] = min(max(child[i], lower[i]), upper[i])
    return child
