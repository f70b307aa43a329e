"""The drive energy's quadrature: the graded windows at the drive model's switches and kinks
(parapath.trajectory.quadrature) and the dense check's error estimate (issue 28)."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from parapath.config import problem_from_config
from parapath.core.errors import ParapathInputError
from parapath.problem.dynamics import dynamics
from parapath.problem.energy import EnergyMeasure, joint_power, sampled_energy
from parapath.trajectory.quadrature import drive_integral
from parapath.trajectory.roots import lagrange_basis, sign_changes

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
CONFIGS = {"capaman": "electrical.toml", "delta": "delta_electrical.toml"}


def _config(kind: str, measure: str) -> dict:
    data = tomllib.loads((EXAMPLES / CONFIGS[kind]).read_text("utf-8"))
    data = copy.deepcopy(data)
    data["objective"]["energy_measure"] = measure
    data["objective"]["actuators"] = True  # the same constraints for every measure
    return data


def _energy(problem, x: np.ndarray, n: int) -> float:
    d = dynamics(problem, x[None], n, singularity=False, extra=False, path=False)
    power, tau, _ = joint_power(d)
    motion = (d["q_dot"], d["q_ddot"])
    T = x[None, -1]
    return float(
        sampled_energy(problem.energy_measure, power, tau, T, 0.0, problem.actuators, motion)[0]
    )


#: The optima of ``parapath optimize examples/electrical.toml`` and
#: ``examples/delta_electrical.toml`` (the files' method and seed; f = 0.49663, 1.04744),
#: issue 28's branch, 2026-12-21: the designs whose end accelerations, reversals and kinks
#: the optimiser finds.
OPTIMA = {
    "capaman": [
        1.4930272450621027, 1.58032286821023, 1.54892985125038, 1.5731272396406166,
        1.4351255152109403, 1.581531180427669, 1.8081846879260157, 1.984742311178172,
        1.6276375575639854, 1.649626574107674, 1.659651461692617, 1.6415876070293232, 1.0,
    ],
    "delta": [
        0.17948787822872847, 0.05843952215118818, -0.028296691748305063,
        -0.1612038252533574, -0.0681086786982774, -0.03262983422158672,
        0.07742269265367661, 0.06969072659440494, -0.06810841248927445,
        -0.032630536930150694, 0.07742004918768348, 0.0696909547888583,
        0.35262419976280923,
    ],
}  # fmt: skip


def _designs(problem, kind: str) -> list[np.ndarray]:
    """The guess, a faster perturbed design (larger end accelerations; seed 3; the Delta's
    reverses two arms in the first 7 grid intervals) and the electrical optimum."""
    rng = np.random.default_rng(3)
    x = problem.x_guess.copy()
    x[:-1] += rng.normal(0.0, 0.02, x.size - 1)
    x[-1] = max(0.6 * x[-1], problem.lower[-1])
    return [problem.x_guess, x, np.array(OPTIMA[kind])]


def test_lagrange_basis_reproduces_polynomials():
    """The basis is 1 and 0 at the nodes and reproduces degree-k polynomials over [0, k]
    (the speed is a cubic in a knot span): rounding only (1e-9 of values up to k^k)."""
    for k in (2, 4, 8):
        m = np.arange(k + 1.0)
        np.testing.assert_allclose(lagrange_basis(m, k), np.eye(k + 1), atol=1e-12)
        u = np.linspace(0.0, k, 37)
        np.testing.assert_allclose(
            lagrange_basis(u, k) @ (m**k - 3 * m), u**k - 3 * u, rtol=1e-12, atol=1e-9
        )


def test_sign_changes_located():
    """Sign changes between samples found and located to 1e-12 of the grid step (smooth
    values, degree-8 interpolant: exact for the cubic and the parabola), two changes inside
    one interval (a dip between two positive samples) found as two, and rounding at rest,
    or a value that stays on one side, are no sign change."""
    t = np.linspace(0.0, 1.0, 101)
    moving = np.stack(  # the first row of designs 0 .. 3
        [
            np.sin(7.0 * t) * t * (1.0 - t),  # roots pi / 7 and 2 pi / 7
            (t - 0.3337) ** 3 + 0.01 * (t - 0.3337),
            (t - 0.61234) ** 2 - 1e-6,  # roots 0.61134 and 0.61334, one interval
            (t - 0.61234) ** 2 + 1e-6,  # the same dip, not through 0
        ]
    )
    at_rest = 1e-18 * np.cos(40.0 * t) + 0.0 * moving  # the second row: rounding at rest
    design, pos = sign_changes(np.stack([moving, at_rest]), 8)
    order = np.lexsort((pos, design))
    np.testing.assert_array_equal(design[order], [0, 0, 1, 2, 2])
    expected = [np.pi / 7, 2 * np.pi / 7, 0.3337, 0.61134, 0.61334]
    np.testing.assert_allclose(pos[order] / 100.0, expected, atol=1e-12)


@pytest.mark.parametrize("known", [False, True], ids=["graded_fully", "switch_speed"])
@pytest.mark.parametrize("t_s", [1e-7, 1e-4, 3e-3, 3e-2])
def test_switch_at_rest_end_integrated(t_s, known):
    """A regularised sign of a speed a t (T - t) / T that starts and ends at rest,
    sgn ~ v / sqrt(v^2 + v_s^2), switch time t_s = v_s / a, integrated on 101 samples over
    T = 1 s: against adaptive quadrature (scipy quad, breakpoints graded at the switches),
    within 5e-7 T for every t_s from 1e-5 to 3 grid steps (measured <= 2.2e-7, at 3 steps:
    the tail beyond the zone), graded fully or down to t_s / 64 (``switch_speed`` v_s
    given). Plain Simpson misses it by about h / 3 = 3e-3."""
    a, T, n = 2.0, 1.0, 101
    v_s = a * t_s
    t = np.linspace(0.0, T, n)

    def f(tau, q_dot, q_ddot):
        return (q_dot / np.sqrt(q_dot * q_dot + v_s * v_s))[0]

    v = (a * t * (T - t) / T)[None, None, :]
    z = np.zeros_like(v)
    speed = np.array([v_s]) if known else None
    got = drive_integral(f, z, v, z, np.array([T]), switch_speed=speed)[0]
    ref = quad(
        lambda s: float(f(0, np.array([[a * s * (T - s) / T]]), 0)[0]),
        0.0,
        T,
        points=np.concatenate([t_s * np.logspace(-1, 3, 9), T - t_s * np.logspace(-1, 3, 9)]),
        limit=2000,
        epsabs=1e-14,
    )[0]
    assert got == pytest.approx(ref, abs=5e-7 * T)


@pytest.mark.parametrize("known", [False, True], ids=["graded_fully", "switch_speed"])
@pytest.mark.parametrize("t0", [0.037, 0.4567, 0.9071])
@pytest.mark.parametrize("t_s", [1e-7, 1e-4, 3e-3])
def test_switch_mid_move_integrated(t0, t_s, known):
    """A speed that reverses at t0 (inside an end zone, mid-move, near the end) and a second
    joint reversing 1e-5 T later (a window shared by two switches), sgn regularised as above
    with switch time t_s at t0, on 101 samples over T = 1 s: against adaptive quadrature
    within 5e-7 T (measured <= 1.2e-7), graded fully or down to t_s / 64 (``switch_speed``
    v_s given); plain Simpson misses each switch by up to h / 3."""
    T, n = 1.0, 101
    t = np.linspace(0.0, T, n)

    def speed(s, c):
        return s * (T - s) * (s - c) / T**3

    slope = abs(t0 * (T - t0)) / T**3  # |d speed / dt| at t0
    v_s = slope * t_s
    t1 = t0 + 1e-5 * T

    def f(tau, q_dot, q_ddot):
        return (q_dot / np.sqrt(q_dot * q_dot + v_s * v_s)).sum(axis=0)

    v = np.stack([speed(t, t0), speed(t, t1)])[:, None, :]
    z, known_speed = np.zeros_like(v), np.array([v_s, v_s]) if known else None
    got = drive_integral(f, z, v, z, np.array([T]), switch_speed=known_speed)[0]
    grade = t_s * np.logspace(-1, 3, 9)
    pts = np.concatenate([grade, T - grade, *(c + s * grade for c in (t0, t1) for s in (-1, 1))])
    ref = quad(
        lambda s: float(f(0, np.array([[speed(s, t0)], [speed(s, t1)]]), 0)[0]),
        0.0,
        T,
        points=np.sort(np.clip(pts, 1e-9, T - 1e-9)),
        limit=4000,
        epsabs=1e-14,
    )[0]
    assert got == pytest.approx(ref, abs=5e-7 * T)


def test_kinks_integrated():
    """max(p, 0) of a power p that changes sign four times, on 101 samples with the kinks
    given (the sign changes of p): against adaptive quadrature within 5e-8 (measured 1.7e-8:
    Simpson's h^4 error of the smooth parts); plain Simpson misses the kinks by O(h^2)
    (measured 8.2e-6)."""
    T, n = 1.0, 101
    t = np.linspace(0.0, T, n)

    def power(s):
        return np.sin(2.0 * np.pi * 1.13 * s) * s * (T - s) + 0.01 * s

    def f(tau, q_dot, q_ddot):
        return np.maximum(tau, 0.0).sum(axis=0)

    p = power(t)[None, None, :]
    v = np.zeros_like(p)
    got = drive_integral(f, p, v, v, np.array([T]), kinks=lambda a, b, c: (a,))[0]
    plain = drive_integral(f, p, v, v, np.array([T]))[0]
    ref = quad(lambda s: max(power(s), 0.0), 0.0, T, limit=400, epsabs=1e-14)[0]
    assert got == pytest.approx(ref, abs=5e-8)
    assert abs(plain - ref) > 20.0 * abs(got - ref)  # without the kinks: O(h^2)


@pytest.mark.parametrize("kind", ["capaman", "delta"])
def test_electrical_energy_converged(kind):
    """The electrical energy on the dense grid within 1e-6 of a 16x finer grid, and on the
    optimiser's grid within 1e-4 (issue 28; plain Simpson: 4.8e-4 and 7.7e-3 at the CaPaMan
    optimum, 1.8e-5 and 3e-4 at the Delta's). Measured here: <= 8.9e-8 (dense, the
    perturbed Delta) and 8.5e-7 (grid, the Delta optimum)."""
    problem = problem_from_config(_config(kind, "electrical"))[0]
    for x in _designs(problem, kind):
        nd = problem.dense_samples(float(x[-1]))
        ref = _energy(problem, x, (nd - 1) * 16 + 1)
        assert _energy(problem, x, nd) == pytest.approx(ref, rel=1e-6)
        assert _energy(problem, x, problem.n_grid) == pytest.approx(ref, rel=1e-4)
        # The compiled kernel (CaPaMan) and numpy agree on the optimiser's grid.
        e = problem.evaluate(x[None]).energy[0]
        assert e == pytest.approx(_energy(problem, x, problem.n_grid), rel=1e-10)


@pytest.mark.parametrize("kind", ["capaman", "delta"])
@pytest.mark.parametrize("measure", [m.value for m in EnergyMeasure])
def test_f_error_estimate_bounds_actual_error(kind, measure):
    """dense_check.f_error >= |f - f(16x finer grid)| for every energy measure on both
    robots (guess, a perturbed faster design and the electrical optimum). Measured: 1.15x
    (the perturbed Delta, electrical) to 1000x above."""
    try:
        problem = problem_from_config(_config(kind, measure))[0]
    except ParapathInputError:
        pytest.skip(f"{measure} is refused for the {kind} guess (E0 <= 0)")
    for x in _designs(problem, kind):
        dc = problem.dense_check(x[None])
        e16 = _energy(problem, x, (dc.n_samples - 1) * 16 + 1)
        f16 = float(problem.cost(np.array([e16]), x[None, -1])[0])
        assert dc.f_error >= abs(dc.f - f16), (dc.f_error, abs(dc.f - f16))
