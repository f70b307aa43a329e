"""The compiled pieces of the exact derivatives against their numpy reference.

``parapath.kernels.derivatives`` runs the per-state stencil on the robot's compiled state
loop and sums the chain through the banded basis (gradient, CSR Jacobian) in numba;
``parapath.problem.derivatives`` and ``.linearisation`` keep the numpy forms
(``compiled=False``). Same arithmetic up to the order of a few sums: held to 1e-12
relative to the largest entry.
The derivatives themselves are held to the whole evaluation in tests/test_derivatives.py.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from parapath.actuators import robot_actuators
from parapath.config import load_config
from parapath.kernels import numba_available
from parapath.kernels.derivatives import band_rows
from parapath.problem import Limits, Task, TrajectoryProblem
from parapath.problem import derivatives as D
from parapath.problem import linearisation as LIN
from parapath.robots.capaman import default_capaman
from parapath.robots.delta.model import default_delta
from parapath.robots.delta.robot import DeltaModel

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
RTOL = 1e-12  # the same arithmetic; sums in another order

pytestmark = pytest.mark.skipif(not numba_available(), reason="needs numba")


def _close(a: np.ndarray, b: np.ndarray, what: str) -> None:
    scale = max(float(np.abs(b).max()), 1e-300)
    err = float(np.abs(a - b).max()) / scale
    assert err <= RTOL, f"{what}: relative difference {err:.3g}"


def _problem(name: str) -> TrajectoryProblem:
    if name == "capaman":
        robot = default_capaman()
        return TrajectoryProblem(
            robot=robot,
            actuators=robot_actuators(robot),
            energy_measure="electrical",
            limits=Limits(torque_max=[0.3], torque_min=[-0.3], velocity_max=3.0, jerk_max=300.0),
            constraint_points=(0.137, 0.52),
            n_ctrl=12,
        )
    if name == "delta":
        robot = DeltaModel(default_delta(), "rigid")
        end, start = robot.check_move
        return TrajectoryProblem(
            robot=robot,
            task=Task(start, end),
            time_guess=0.5,
            limits=Limits(time_min=0.2, time_max=1.0, min_singularity=0.05, velocity_max=8.0),
        )
    p, _ = load_config(EXAMPLES / "delta_pick_place.toml")  # path constraints, numpy
    return p


def _design(p: TrajectoryProblem, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x = p.x_guess
    x[:-1] += 0.003 * (p.upper - p.lower)[:-1] * rng.standard_normal(p.n_var - 1)
    return np.clip(x, p.lower, p.upper)


@pytest.mark.parametrize("name", ["capaman", "delta"])
def test_compiled_stencil_equals_numpy(name):
    # The stencil on the robot's state loop (one thread, states made on the fly) against
    # the stacked stencil through CompiledKernel.inverse_dynamics: the same state function.
    p = _problem(name)
    assert p.compiled_kernel is not None
    x = p.check_x(_design(p, 1))
    a = LIN.linearise(p, x, compiled=True)
    b = LIN.linearise(p, x, compiled=False)
    np.testing.assert_array_equal(a.ok, b.ok)
    for key in ("tau", "dtau", "dpassive", "dsing"):
        va, vb = getattr(a, key), getattr(b, key)
        assert va.shape == vb.shape, key
        if vb.size:
            _close(va, vb, key)


@pytest.mark.parametrize("name", ["capaman", "delta", "pick_place"])
def test_compiled_chain_equals_numpy(name):
    # The gradient and the CSR Jacobian summed by numba against the numpy chain
    # (einsum, np.add.at, COO), with and without smoothing; pick_place adds the path
    # constraints' own blocks (placed by row among the per-state rows).
    p = _problem(name)
    x = _design(p, 2)
    for smoothing in (0.0, 0.05):
        fa, ga = D.objective_gradient(p, x, smoothing, compiled=True)
        fb, gb = D.objective_gradient(p, x, smoothing, compiled=False)
        assert fa == fb
        _close(ga, gb, "gradient")
    g1, ja = D.constraint_jacobian(p, x, compiled=True)
    g2, jb = D.constraint_jacobian(p, x, compiled=False)
    np.testing.assert_array_equal(g1, g2)
    assert ja.shape == jb.shape
    _close(ja.toarray(), jb.toarray(), "jacobian")
    assert ja.nnz == jb.nnz  # the same exact zeros left out


def test_band_rows_factor_and_samples():
    # Rows with a zero factor are empty; rows point at any sample; fixed control points
    # (-1) get no column; z None: no T column. Against the numpy chain.
    rng = np.random.default_rng(3)
    n, m, S, W, R = 2, 9, 11, 5, 17
    partials = rng.standard_normal((R, 4, n))
    values = rng.standard_normal((4, S, W))
    start = rng.integers(0, m - W + 1, S)
    z = rng.standard_normal((4, n, S))
    var = np.arange(n * m).reshape(n, m)
    var[:, :2] = -1
    var[var >= 0] = np.arange((var >= 0).sum())
    factor = rng.standard_normal(R)
    factor[::4] = 0.0
    sample = rng.integers(0, S, R)
    for zz in (z, None):
        a = LIN.band_csr(partials, values, start, zz, 1.7, var, factor, sample, compiled=True)
        b = LIN.band_csr(partials, values, start, zz, 1.7, var, factor, sample, compiled=False)
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[1], b[1])
        _close(a[2], b[2], "entries")
    # defaults: factor 1, row r at sample r
    a = band_rows(partials[:S], values, start, z, 1.7, var, int(var.max()) + 1)
    b = LIN.band_csr(partials[:S], values, start, z, 1.7, var, np.ones(S), np.arange(S), False)
    np.testing.assert_array_equal(a[0], b[0])
    _close(a[2], b[2], "entries")


def test_one_linearisation_per_design(monkeypatch):
    # SLSQP asks for the gradient and the Jacobian at one x: one linearisation and one
    # evaluation serve both; a new x gets its own; the cached results are the fresh ones.
    p = _problem("capaman")
    calls = []
    real = LIN.linearise

    def counting(problem, x, compiled=True):
        calls.append(x.copy())
        return real(problem, x, compiled)

    monkeypatch.setattr(LIN, "linearise", counting)
    x = _design(p, 4)
    f, grad = p.objective_gradient(x, smoothing=0.05)
    g, jac = p.constraint_jacobian(x, smoothing=0.05)
    assert len(calls) == 1
    x2 = x.copy()
    x2[-1] *= 1.001
    p.objective_gradient(x2)
    assert len(calls) == 2
    LIN._CACHE.clear()
    f0, grad0 = p.objective_gradient(x, smoothing=0.05)
    g0, jac0 = p.constraint_jacobian(x, smoothing=0.05)
    assert f == f0
    np.testing.assert_array_equal(grad, grad0)
    np.testing.assert_array_equal(g, g0)
    np.testing.assert_array_equal(jac.toarray(), jac0.toarray())
    # the cache is per problem: another problem at the same x is linearised afresh
    q = dataclasses.replace(p, weights=(0.5, 0.5))
    q.objective_gradient(x)
    assert len(calls) == 4
