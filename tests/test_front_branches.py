"""The continuation front on a problem with two branches of local optima (issue 24, item 6).

A multimodal problem (the Delta's keep-out box: 4.41 J, 4.27 J and 6.50 J at T = 1 s from
hybrid seeds 0, 1 and 2) has fixed-T optima on several branches, and a forward sweep from
the minimum-time end follows the branch it starts on. Here the local phase and the ends are
replaced by a model with two branches, so that the sweeps' logic is checked exactly and in
milliseconds: branch A, E = 2 - T at every T; branch B, E = 1.5 - T, reachable where
T >= 0.45 only (a polish started on B at a shorter T falls to A). The forward sweep starts
on A; the minimum-energy end is on B; the backward sweep must carry B down to T = 0.5 and
stop there.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import parapath.optimizers.api as api
import parapath.optimizers.front as front
from parapath.core.errors import ParapathInputError

B_FROM_S = 0.45  # branch B exists for T >= this


class TwoBranches:
    """x = (branch, T): branch 0.0 is A, 1.0 is B; the energy is the cost."""

    n_var = 2
    lower = np.array([0.0, 0.1])
    upper = np.array([1.0, 1.0])
    x_guess = np.array([0.0, 0.5])

    def with_weights(self, weights):
        return self

    def evaluate(self, x, **kwargs):
        x = np.atleast_2d(x)
        on_b = (x[:, 0] > 0.5) & (x[:, 1] >= B_FROM_S)
        e = np.where(on_b, 1.5 - x[:, 1], 2.0 - x[:, 1])
        return SimpleNamespace(f=e, energy=e, time=x[:, 1], cv=np.zeros(len(x)))


def _polish(counter, x0, schedule, settings):
    """The model's local phase: a start on B stays there where B exists, else falls to A."""
    x = np.array(x0, dtype=float)
    x[0] = 1.0 if (x[0] > 0.5 and x[1] >= B_FROM_S) else 0.0
    counter.evaluate(x[None, :])
    return x, "converged", 0.0


def run_front(monkeypatch, thriftiest_branch: float, n_points: int):
    """continuation_front on the model: minimum time on A at T = 0.1, minimum energy on
    ``thriftiest_branch`` at T = 1 (as if a later seed had won there)."""
    ends = iter(
        [
            SimpleNamespace(x=np.array([0.0, 0.1]), time=0.1, message="fastest"),
            SimpleNamespace(x=np.array([thriftiest_branch, 1.0]), time=1.0, message="thriftiest"),
        ]
    )
    monkeypatch.setattr(api, "_local", _polish)
    monkeypatch.setattr(api, "_continuous_time", lambda c, x, m, k, s, o: (x, m, k))
    monkeypatch.setattr(front, "_best_end", lambda problem, seed, n, cb: (next(ends), 0))
    return front.continuation_front(
        TwoBranches(), seed=0, n_points=n_points, seeds_x=None, callback=None
    )


def test_backward_sweep_carries_the_better_branch_to_where_it_ends(monkeypatch):
    xs, _, _, record, _ = run_front(monkeypatch, thriftiest_branch=1.0, n_points=10)
    times = np.array(record["times_s"])
    branch = np.array([x[0] for x in xs])
    expected = (times >= B_FROM_S).astype(float)  # B wherever it exists, A below
    np.testing.assert_array_equal(branch, expected)
    # Every point on B was reached by the backward sweep but the last (the end itself).
    assert record["backward_improved"] == int(expected.sum()) - 1
    energy = np.array([TwoBranches().evaluate(x).energy[0] for x in xs])
    np.testing.assert_allclose(
        energy, np.where(expected > 0, 1.5, 2.0) - times, rtol=0, atol=1e-15
    )


def test_no_backward_sweep_where_the_forward_branch_wins(monkeypatch):
    # The minimum-energy end on A as well: nothing beats the neighbour's start.
    xs, _, _, record, _ = run_front(monkeypatch, thriftiest_branch=0.0, n_points=5)
    assert record["backward_improved"] == 0
    assert all(x[0] == 0.0 for x in xs)


def test_n_starts_is_checked():
    import parapath as pp
    from parapath.config import paper_problem

    with pytest.raises(
        ParapathInputError, match=r"n_starts = 0 is outside the allowed range \[1, 20\]"
    ):
        pp.pareto(paper_problem(), n_starts=0)
