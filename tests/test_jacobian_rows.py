"""The Jacobian of chosen rows only (``constraint_jacobian(..., rows=...)``), the local
solver's working set.

A row asked for is the row of the full Jacobian bit for bit (the same per-row arithmetic of
the chain); every other row is empty. The local solver gives the same end point with the
rows of its working set as a problem that always fills every row (the SLSQP iterates are
the same numbers: it reads only the working-set rows).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from parapath.actuators import robot_actuators
from parapath.config import load_config
from parapath.optimizers.base import EvaluationCounter
from parapath.optimizers.local import SCREEN_MARGIN, SCREEN_MIN_ROWS, slsqp_refine
from parapath.problem import Limits, PathLimits, TrajectoryProblem

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _design(p: TrajectoryProblem, seed: int, scale: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x = p.x_guess
    x[:-1] += scale * (p.upper - p.lower)[:-1] * rng.standard_normal(p.n_var - 1)
    return np.clip(x, p.lower, p.upper)


def _problems() -> dict[str, tuple[TrajectoryProblem, np.ndarray]]:
    capaman = TrajectoryProblem(limits=Limits(torque_max=[4.0], velocity_max=2.0))
    robot = capaman.robot
    act = robot_actuators(robot)
    motor = TrajectoryProblem(robot=robot, energy_measure="electrical", actuators=act)
    x_motor = _design(motor, 2, 0.01)
    d = motor._dynamics(x_motor[None], motor.n_grid, True)
    peak = {k: np.abs(d[f"motor_{k}"]).max(axis=(1, 2)) for k in ("torque", "speed")}
    limited = dataclasses.replace(
        act, torque_max=0.8 * peak["torque"], speed_max=0.8 * peak["speed"]
    )
    motor = dataclasses.replace(motor, actuators=limited)
    pick, _ = load_config(EXAMPLES / "delta_pick_place.toml")
    path = PathLimits(
        keep_out=pick.path.keep_out,
        margin=pick.path.margin,
        via=[[0.0, 0.0, -1.075]],
        via_tolerance=2e-3,
    )
    pick = dataclasses.replace(pick, path=path)
    return {
        "capaman": (capaman, _design(capaman, 1, 0.01)),
        "capaman_numpy": (dataclasses.replace(capaman, kernel="numpy"), _design(capaman, 1, 0.01)),
        "motor": (motor, x_motor),
        "path": (pick, _design(pick, 3, 0.002)),
    }


PROBLEMS = _problems()


@pytest.mark.parametrize("name", sorted(PROBLEMS))
def test_rows_are_the_full_jacobians_rows(name):
    p, x = PROBLEMS[name]
    assert {"motor": "motor_speed", "path": "via"}.get(name, "torque") in p.constraint_names
    g, full = p.constraint_jacobian(x)
    rng = np.random.default_rng(7)
    # A random third of the rows, and the rows of the last constraint (path: the via row).
    rows = np.union1d(np.flatnonzero(rng.random(g.size) < 1.0 / 3.0), [g.size - 1])
    g_rows, part = p.constraint_jacobian(x, rows=rows)
    np.testing.assert_array_equal(g_rows, g)
    assert part.shape == full.shape
    counts = np.diff(part.indptr)
    others = np.setdiff1d(np.arange(g.size), rows)
    assert counts[others].max() == 0
    np.testing.assert_array_equal(part[rows].toarray(), full[rows].toarray())
    assert abs(full[rows]).sum() > 0.0  # the test compares non-empty rows
    _, none = p.constraint_jacobian(x, rows=np.zeros(0, dtype=int))
    assert none.nnz == 0


class _EveryRow:
    """A problem whose ``constraint_jacobian`` takes no ``rows`` (fills every row)."""

    def __init__(self, problem: TrajectoryProblem) -> None:
        self._p = problem

    def __getattr__(self, name: str) -> Any:
        return getattr(self._p, name)

    def constraint_jacobian(self, x: np.ndarray, *, smoothing: float = 0.0) -> Any:
        return self._p.constraint_jacobian(x, smoothing=smoothing)


def test_working_set_rows_leave_the_solve_unchanged():
    # examples/torque_limits.toml at n_ctrl 12 from the guess: the working set grows (SLSQP
    # starts again at points whose derivatives are held, asking for more rows there).
    p, _ = load_config(EXAMPLES / "torque_limits.toml")
    p = dataclasses.replace(p, n_ctrl=12, n_samples=None)
    x0 = p.x_guess
    g = p.evaluate(x0, sample_constraints=True).g[0]
    assert g.size > SCREEN_MIN_ROWS and (g < -SCREEN_MARGIN).mean() > 0.5  # a working set
    ca, cb = EvaluationCounter(p), EvaluationCounter(_EveryRow(p))
    more = []
    ca_rows = ca.jacobian_rows
    ca.jacobian_rows = lambda x, rows: more.append(rows) or ca_rows(x, rows)  # type: ignore[method-assign]
    a = slsqp_refine(ca, x0)
    b = slsqp_refine(cb, x0)
    assert more  # rows asked for again at a held design
    np.testing.assert_array_equal(a.x, b.x)
    assert a.n_iter == b.n_iter
    # Those rows are not counted again: the same evaluation count as a problem that fills
    # every row, so a budget ends at the same point.
    assert ca.n_evaluations == cb.n_evaluations
    assert a.first_order_optimality == pytest.approx(b.first_order_optimality, rel=1e-9)
