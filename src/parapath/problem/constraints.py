"""How far a population breaks the limits: violations per group and per-sample constraints.

The constraint objects (:class:`.limits.Constraint`) give the excess of every sample over
its bound; :func:`violations` reduces them to one violation per group and individual (the
columns of :attr:`.evaluation.Evaluation.violation`), :func:`compiled_violations` does the
same from the compiled kernel's per-constraint maxima, and :func:`sample_g` stacks the
normalised per-sample constraints in g <= 0 form for gradient methods.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .limits import Constraint, Limits

__all__ = [
    "compiled_violations",
    "group_violations",
    "sample_g",
    "time_violation",
    "violations",
]


def time_violation(limits: Limits, T: np.ndarray) -> tuple[np.ndarray, float]:
    """A travel time outside its bounds (P,), s, and the scale of the ``time`` group, s."""
    viol = np.maximum(np.maximum(limits.time_min - T, T - limits.time_max), 0.0)
    return viol, max(limits.time_max - limits.time_min, limits.time_min)


def group_violations(
    names: Sequence[str],
    constraints: Sequence[Constraint],
    limits: Limits,
    T: np.ndarray,
    assembly: np.ndarray,
    excess_max: Sequence[np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """Violation per group (P, len(names)) in the groups' units, and the groups' scales.

    Parameters
    ----------
    names : sequence of str
        The violation groups, in column order (``TrajectoryProblem.constraint_names``).
    constraints : sequence of Constraint
    limits : Limits
    T : ndarray (P,), s
    assembly : ndarray (P,)
        Fraction of samples that do not assemble.
    excess_max : sequence of ndarray (P,)
        The largest excess of each constraint over its samples (unit of the constraint).
    """
    col = {name: i for i, name in enumerate(names)}
    viol = np.zeros((T.shape[0], len(names)))
    scale = np.ones(len(names))
    viol[:, col["assembly"]] = assembly
    for c, ex in zip(constraints, excess_max, strict=True):
        i = col[c.group]
        viol[:, i] = np.maximum(viol[:, i], np.maximum(ex, 0.0))
        scale[i] = c.scale
    viol[:, col["time"]], scale[col["time"]] = time_violation(limits, T)
    return viol, scale


def violations(
    names: Sequence[str],
    constraints: Sequence[Constraint],
    limits: Limits,
    T: np.ndarray,
    d: dict[str, np.ndarray],
    ok: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`group_violations` of sampled states ``d`` (:func:`.dynamics.dynamics`) with
    the assembled samples ``ok`` (P, N): a constraint that needs the assembly counts only
    on assembled samples."""
    excess_max = []
    for c in constraints:
        excess = c.excess(d)
        if c.needs_assembly:
            excess = np.where(ok[None], excess, -np.inf)
        excess_max.append(excess.max(axis=(0, 2)))
    return group_violations(names, constraints, limits, T, 1.0 - ok.mean(axis=-1), excess_max)


def compiled_violations(
    names: Sequence[str],
    constraints: Sequence[Constraint],
    limits: Limits,
    T: np.ndarray,
    n_ok: np.ndarray,
    cmax: np.ndarray,
    n_samples: int,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`group_violations` from the compiled kernel's results: ``n_ok`` (P,)
    assembled samples out of ``n_samples`` and ``cmax`` (P, len(constraints)), the largest
    excess of each constraint (:func:`parapath.kernels.pack_constraints` order)."""
    excess_max = [cmax[:, k] for k in range(len(constraints))]
    return group_violations(names, constraints, limits, T, 1.0 - n_ok / n_samples, excess_max)


def sample_g(
    constraints: Sequence[Constraint], d: dict[str, np.ndarray], ok: np.ndarray
) -> np.ndarray:
    """Per-sample constraints in g <= 0 form, normalised, (P, n_g): the blocks of the
    constraints with ``gradient`` set, each (k, P, N) flattened to k * N columns; +1 where a
    constraint that needs the assembly meets an unassembled sample."""
    parts = []
    for c in constraints:
        if not c.gradient:
            continue
        g = c.excess(d) / c.scale
        parts.append(np.where(ok[None], g, 1.0) if c.needs_assembly else g)
    # each part (k, P, N) -> (P, k * N)
    n_pop = ok.shape[0]
    return np.concatenate([np.moveaxis(p, 1, 0).reshape(n_pop, -1) for p in parts], axis=1)
