"""GAOT's settings, per-generation records and output (``docs/gaot.md``)."""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
EvaluateFunction = Callable[[FloatArray], tuple[npt.ArrayLike, npt.ArrayLike]]
"""``evaluate(X) -> (f, violation)`` with ``X`` of shape (n, d) and both outputs of shape (n,)."""

GaotVariant = Literal["exact", "plus"]
"""``"exact"``: GAOT as published; ``"plus"``: parapath's first, improved variant."""
IndexDraw = Literal["gaot", "uniform"]
"""How an index in ``0 .. n-1`` is drawn: GAOT's ``round(rand * (n - 1))``, or uniformly."""
RatioCap = Literal["gaot", "min"]
"""Ratio ``r`` of the non-uniform step: GAOT's ``t / G`` (0.99 if above 1), or
``min(t / G, 0.99)``."""

_VARIANTS: tuple[GaotVariant, ...] = ("exact", "plus")
_INDEX_DRAWS: tuple[IndexDraw, ...] = ("gaot", "uniform")
_RATIO_CAPS: tuple[RatioCap, ...] = ("gaot", "min")

#: GAOT's constant in the ratio rule of the non-uniform step (``delta.m``): the ratio t/G is
#: set to it when above 1 (GAOT), or capped at it (``min`` rule of the ``plus`` variant).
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
    variant : {"exact", "plus"}
        ``"exact"`` (default): GAOT as published: GAOT's index draws, every new child
        evaluated, ``generations - 1`` reproduction cycles, GAOT's ratio rule.  ``"plus"``:
        uniform index draws, only the surviving new individuals evaluated, ``generations``
        generations, ratio ``min(t / G, 0.99)`` (see ``docs/gaot.md``).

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
    variant: GaotVariant = "exact"

    def __post_init__(self) -> None:
        if self.variant not in _VARIANTS:
            raise ValueError(
                f"variant must be one of {', '.join(map(repr, _VARIANTS))}, got {self.variant!r}"
            )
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
    def n_cycles(self) -> int:
        """Reproduction cycles a complete run makes.

        ``"plus"``: ``generations``.  ``"exact"``: as GAOT's ``maxGenTerm`` (the counter
        starts at 1 and the loop ends once it reaches ``generations``, tested after each
        cycle): ``generations - 1``, and 1 for ``generations = 1``; ``generations = 0`` makes
        none (GAOT would still make one).
        """
        if self.variant == "plus" or self.generations == 0:
            return self.generations
        return max(self.generations - 1, 1)

    @property
    def index_draw(self) -> IndexDraw:
        """The index draw of the variant: ``"gaot"`` (exact) or ``"uniform"`` (plus)."""
        return "gaot" if self.variant == "exact" else "uniform"

    @property
    def ratio_cap(self) -> RatioCap:
        """The non-uniform ratio rule of the variant: ``"gaot"`` (exact) or ``"min"``."""
        return "gaot" if self.variant == "exact" else "min"

    @property
    def max_new_per_generation(self) -> int:
        """Upper bound on the individuals evaluated per generation (both variants).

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
        Best individual of the final population (feasibility-first order), as GAOT returns it.
        Elitism keeps the best individual of each population.  In the ``"plus"`` variant every
        evaluated individual is in a population, so ``x`` is also the best ever evaluated; in
        the ``"exact"`` variant a child overwritten in its own generation is lost, as in GAOT.
    f : float
        Objective at ``x``.
    violation : float
        Constraint violation at ``x`` (0 = feasible).
    n_evaluations : int
        Individuals passed to ``evaluate`` in completed calls: ``pop_size`` plus the sizes of
        all later batches (a batch of an interrupted generation included).
    n_generations : int
        Generations (reproduction cycles) actually completed.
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
