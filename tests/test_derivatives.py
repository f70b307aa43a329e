"""Exact derivatives of the cost and the per-sample constraints (docs/optimizers.md).

Reference: central differences of the whole evaluation (``whole_differences``: step 1e-7
in design units, truncation ~1e-14 and rounding ~1e-9 relative), which know nothing of
the structure (banded basis, T scaling, per-state partials). The tolerance is the issue's,
1e-6 relative to the largest entry of the gradient and of each constraint's block of the
Jacobian. Every robot kind (CaPaMan numpy and compiled, the Delta rigid and lumped, an MJCF
robot), every energy measure smoothed and exact (the exact |x| and max(x, 0) almost
everywhere: the random designs put no power sample within the step of a kink), torque,
rate and jerk limits, the drive model's motor limits, and the Cartesian path constraints
(keep-out box, via point) of examples/delta_pick_place.toml.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from parapath.actuators import robot_actuators
from parapath.config import load_config
from parapath.optimizers.base import has_exact_derivatives
from parapath.problem import EnergyMeasure, Limits, PathLimits, Task, TrajectoryProblem
from parapath.problem.derivatives import whole_differences
from parapath.robots.capaman import default_capaman
from parapath.robots.delta.model import default_delta
from parapath.robots.delta.robot import DeltaModel
from parapath.trajectory import DEGREE

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
RTOL = 1e-6  # the tolerance


def _delta(forearm: str) -> dict:
    robot = DeltaModel(default_delta(), forearm)
    end, start = robot.check_move  # upwards: positive net work (the measure "net")
    return {
        "robot": robot,
        "task": Task(start, end),
        "time_guess": 0.5,
        "limits": Limits(time_min=0.2, time_max=1.0, min_singularity=0.05),
    }


def _kwargs(name: str) -> dict:
    if name.startswith("capaman"):
        kw: dict = {"robot": default_capaman()}
        kw["kernel"] = "numpy" if name == "capaman_numpy" else "auto"
        return kw
    return _delta(name.removeprefix("delta_"))


def _limited(p: TrajectoryProblem, x: np.ndarray) -> TrajectoryProblem:
    """The problem with torque, velocity, acceleration and jerk limits at 80 % of the
    design's peaks (so that some samples are active, some not; the efforts' at least 1.2
    times the holding efforts, which the problem requires)."""
    st = p.states(x, p.n_grid)
    hold = np.abs(p.holding_torque()).max(axis=0)
    peak = np.maximum(np.abs(st["tau"]).max(axis=0), 1.5 * hold)
    lim = dataclasses.replace(
        p.limits,
        torque_max=0.8 * peak,
        torque_min=-0.8 * peak,
        velocity_max=0.8 * float(np.abs(st["q_dot"]).max()),
        acceleration_max=0.8 * float(np.abs(st["q_ddot"]).max()),
        jerk_max=0.8 * float(np.abs(st["q_dddot"]).max()),
    )
    return dataclasses.replace(p, limits=lim)


def _design(p: TrajectoryProblem, seed: int, scale: float = 0.01) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x = p.x_guess
    span = p.upper - p.lower
    x[:-1] += scale * span[:-1] * rng.standard_normal(p.n_var - 1)
    x[-1] *= 1.0 + 0.1 * rng.standard_normal()
    return np.clip(x, p.lower, p.upper)


def check(p: TrajectoryProblem, x: np.ndarray, smoothing: float) -> dict[str, float]:
    """Hold the exact derivatives to the whole-evaluation differences; returns the errors."""
    f, grad = p.objective_gradient(x, smoothing=smoothing)
    g, jac = p.constraint_jacobian(x, smoothing=smoothing)
    f0, grad0, g0, jac0 = whole_differences(p, x, smoothing)
    assert f == pytest.approx(f0, rel=1e-14, abs=0.0)
    np.testing.assert_array_equal(g, g0)
    assert isinstance(jac, sp.csr_matrix) and jac.shape == (g.size, p.n_var)
    err_f = float(np.abs(grad - grad0).max() / np.abs(grad0).max())
    assert err_f <= RTOL, f"gradient: relative error {err_f:.3g}"
    dense = jac.toarray()
    err_g = 0.0
    start = 0
    for c in p.constraints:  # block by block: each relative to its own largest entry
        if not c.gradient:
            continue
        rows = c.bound.size * (1 if c.over == "some" else len(g_samples(p)))
        block = slice(start, start + rows)
        start += rows
        scale = np.abs(jac0[block]).max()
        if scale == 0.0:
            assert np.abs(dense[block]).max() == 0.0, c.name
            continue
        e = float(np.abs(dense[block] - jac0[block]).max() / scale)
        assert e <= RTOL, f"{c.name}: relative error {e:.3g}"
        err_g = max(err_g, e)
    assert start == g.size
    # Sparsity: a row has at most the 5 control points of its span per joint and T.
    assert np.diff(jac.indptr).max() <= (DEGREE + 1) * p.n_joints + 1
    return {"gradient": err_f, "jacobian": err_g}


def g_samples(p: TrajectoryProblem) -> np.ndarray:
    """The samples of the per-sample constraints: the grid and the constraint points."""
    return p.sampling.normalised_times(p.n_grid, True)


MEASURES = [m.value for m in EnergyMeasure]


@pytest.mark.parametrize("robot", ["capaman_numpy", "capaman", "delta_rigid", "delta_lumped"])
@pytest.mark.parametrize("measure", MEASURES)
def test_derivatives_every_measure(robot, measure):
    kw = _kwargs(robot)
    act = robot_actuators(kw["robot"]) if EnergyMeasure(measure).electrical else None
    base = TrajectoryProblem(
        energy_measure=measure, actuators=act, constraint_points=(0.137, 0.52), **kw
    )
    assert has_exact_derivatives(base)
    x = _design(base, 1)
    p = _limited(base, x)
    assert {"torque", "velocity", "acceleration", "jerk"} <= set(p.constraint_names)
    ev = p.evaluate(x, sample_constraints=True)
    assert (ev.g > 0).any() and (ev.g < 0).any()  # active and inactive samples
    for smoothing in (0.0, 0.05):
        check(p, x, smoothing)


def test_derivatives_motor_limits():
    # The drive model's motor torque, current and speed limits (constraint groups from the
    # drives), with the electrical measure, on CaPaMan numpy and compiled.
    robot = default_capaman()
    act0 = robot_actuators(robot)
    for kernel in ("numpy", "auto"):
        p0 = TrajectoryProblem(
            robot=robot, actuators=act0, kernel=kernel, energy_measure="electrical"
        )
        x = _design(p0, 2)
        d = p0._dynamics(x[None], p0.n_grid, True)
        peaks = {
            k: np.abs(d[f"motor_{k}"]).max(axis=(1, 2)) for k in ("torque", "current", "speed")
        }
        act = dataclasses.replace(
            act0,
            torque_max=0.8 * peaks["torque"],
            current_max=0.8 * peaks["current"],
            speed_max=0.8 * peaks["speed"],
        )
        p = dataclasses.replace(p0, actuators=act)
        assert {"motor_torque", "motor_current", "motor_speed"} <= set(p.constraint_names)
        for smoothing in (0.0, 0.05):
            check(p, x, smoothing)


def test_derivatives_path_constraints():
    # examples/delta_pick_place.toml: a keep-out box (continuous minima between samples),
    # plus a via point (the minimum over the move).
    p, _ = load_config(EXAMPLES / "delta_pick_place.toml")
    path = PathLimits(
        keep_out=p.path.keep_out,
        margin=p.path.margin,
        via=[[0.0, 0.0, -1.075]],
        via_tolerance=2e-3,
    )
    p = dataclasses.replace(p, path=path)
    x = _design(p, 3, 0.002)
    names = set(p.constraint_names)
    assert {"path", "via"} <= names
    check(p, x, 0.0)


def test_derivatives_mjcf_robot():
    # An MJCF robot with no hand-written model (the five-bar): per-state differences of
    # MuJoCo's inverse dynamics; its torque and velocity limits from the example.
    p, _ = load_config(EXAMPLES / "five_bar.toml")
    x = _design(p, 4)
    for smoothing in (0.0, 0.05):
        check(p, x, smoothing)


def test_compiled_and_numpy_derivatives_agree():
    # The per-state partials come from the compiled kernel's inverse dynamics when the
    # problem has one: the same derivatives as from the numpy robot, to the rounding of
    # the per-state differences (last-bit differences of the kernels / the step 1e-6).
    ref = TrajectoryProblem(kernel="numpy", limits=Limits(torque_max=[4.0]))
    cmp = dataclasses.replace(ref, kernel="auto")
    assert cmp.compiled_kernel is not None
    x = _design(ref, 5)
    _, ga = ref.objective_gradient(x)
    _, gb = cmp.objective_gradient(x)
    np.testing.assert_allclose(gb, ga, rtol=0, atol=1e-9 * np.abs(ga).max())
    _, ja = ref.constraint_jacobian(x)
    _, jb = cmp.constraint_jacobian(x)
    np.testing.assert_allclose(jb.toarray(), ja.toarray(), rtol=0, atol=1e-9 * abs(ja).max())


def test_jacobian_is_local():
    # A free control point moves only the samples of the 5 spans it supports: its column
    # is zero outside u in [(i - 4) / n_spans, (i + 1) / n_spans] (control point i).
    p = TrajectoryProblem(n_ctrl=16, limits=Limits(torque_max=[5.0]))
    x = _design(p, 6)
    _, jac = p.constraint_jacobian(x)
    u = np.tile(g_samples(p), jac.shape[0] // g_samples(p).size)
    dense = jac.toarray()
    rest = p.rest_to_rest
    for var in (0, p.n_free // 2, p.n_free - 1):
        i = rest.free_slice.start + var
        lo, hi = (i - DEGREE) / p.n_spans, (i + 1) / p.n_spans
        touched = u[dense[:, var] != 0.0]
        assert touched.size and touched.min() >= lo - 1e-12 and touched.max() <= hi + 1e-12
