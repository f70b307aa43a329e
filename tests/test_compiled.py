"""The compiled (numba) kernels against the numpy reference (docs/kernels.md).

Every compiled output is held to the numpy kernels to 1e-12 relative (the issue's
requirement; both evaluate the same equations in nearly the same order, so they agree to a
few ulp, about 1e-15): inverse dynamics on random, boundary and unassembled states, and
``TrajectoryProblem.evaluate`` (f, E, violation vector, cv, peak efforts, g, f_exact) for
every energy measure (the electrical ones in every regeneration mode of the drive model,
parapath.actuators), with and without smoothing, with every constraint group active (the
motor torque, current and speed limits too), for CaPaMan (plain and with an off-centre
general-inertia payload) and the Delta (rigid and lumped forearms), through the serial and
the parallel driver.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import types

import numpy as np
import pytest

from parapath import kernels as compiled
from parapath.actuators import RPM, ActuatorSet, Regeneration, robot_actuators
from parapath.core.errors import ParapathInputError
from parapath.kernels import ast_tools, fused, numba_jit
from parapath.kernels.ast_tools import (
    _add,
    _cross,
    _dot,
    _mul,
    _pick,
    _r,
    _rb,
    _sm,
    _solve,
    _solve_t,
    _sub,
    _sum,
)
from parapath.problem import EnergyMeasure, Limits, Task, TrajectoryProblem
from parapath.robots.capaman import CapamanModel, default_capaman
from parapath.robots.capaman.model import robot_from_config
from parapath.robots.delta.model import default_delta
from parapath.robots.delta.robot import DeltaModel

pytestmark = pytest.mark.skipif(not compiled.numba_available(), reason="numba not installed")

RTOL = 1e-12  # the tolerance, relative to the quantity's scale in the batch

# CaPaMan with an off-centre payload of general inertia (as tests/test_dynamics.py), so
# that the general-inertia and centre-of-mass branches of the kernel are exercised.
LOADED = CapamanModel(
    robot_from_config(
        {
            "payload": {
                "mass_kg": 0.35,
                "com_mm": [12.0, -7.0, 25.0],
                "inertia_kg_m2": [3e-4, 2e-5, -1e-5, 2e-5, 2.5e-4, 3e-5, -1e-5, 3e-5, 4e-4],
            }
        }
    )
)
ROBOTS = {
    "capaman": default_capaman(),
    "capaman_loaded": LOADED,
    "delta_rigid": DeltaModel(default_delta(), "rigid"),
    "delta_lumped": DeltaModel(default_delta(), "lumped"),
}


def close(ref, got, what: str, scale: float | None = None, rtol=RTOL) -> None:
    """Same NaN pattern and the same infinities (the g rows of an unlimited drive: -inf);
    elsewhere |got - ref| <= rtol * scale (default max(|ref|) of the batch); ``rtol`` may
    be one value per row (design)."""
    ref, got = np.asarray(ref, dtype=float), np.asarray(got, dtype=float)
    assert ref.shape == got.shape, what
    assert np.array_equal(np.isnan(ref), np.isnan(got)), what
    inf = np.isinf(ref)
    assert np.array_equal(ref[inf], got[inf]), what
    fin = np.isfinite(ref)
    if scale is None:
        scale = max(float(np.abs(ref[fin]).max(initial=0.0)), 1e-300)
    diff = np.abs(np.where(fin, got, 0.0) - np.where(fin, ref, 0.0)) / scale
    if diff.size == 0:
        return
    err = diff.reshape(diff.shape[0], -1).max(axis=1) if diff.ndim else diff
    tol = np.broadcast_to(rtol, np.shape(err))
    bad = np.flatnonzero(np.atleast_1d(err > tol))
    assert bad.size == 0, f"{what}: relative error {np.max(err):.3g} (rows {bad.tolist()})"


def design_rtol(problem: TrajectoryProblem, x: np.ndarray) -> np.ndarray:
    """Per-design tolerance: RTOL, but 1e-14 / mu for a design that passes within mu <
    1e-2 of a singular pose (singularity measure mu over its assembled samples): there
    the Jacobian's condition, about 1 / mu, amplifies the two kernels' last-bit
    differences (measured: 1.1e-15 / mu at mu = 1.3e-4 for the Delta)."""
    d = problem._dynamics(x, problem.n_grid, True)
    mu = np.where(d["ok"], d["singularity"][0], np.inf).min(axis=1)
    return np.maximum(RTOL, 1e-14 / np.maximum(mu, 1e-300))


def states(robot, rng, m: int = 3000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random states in and around the robot's workspace, its joint limits exactly, and
    far outside (unassembled)."""
    lo = np.array([j.lower for j in robot.actuated])
    hi = np.array([j.upper for j in robot.actuated])
    span = hi - lo
    q = rng.uniform(lo - 0.3 * span, hi + 0.3 * span, (m, 3))
    q[:50] = np.where(rng.random((50, 3)) < 0.5, lo, hi)  # boundary
    q[50:80] = rng.uniform(-7.0, 7.0, (30, 3))  # wild angles (the Delta: unassembled)
    if robot.kind == "capaman":  # CaPaMan assembles at any crank angles: no state at all
        q[80:90, 1] = np.nan
    qd = rng.normal(0.0, 2.0, (m, 3))
    qdd = rng.normal(0.0, 20.0, (m, 3))
    return q.T.copy(), qd.T.copy(), qdd.T.copy()


def test_sin_cos_matches_numpy():
    # Taylor truncation < 1e-19 on [-pi/4, pi/4] plus a few roundings: within 2 ulp of 1.
    x = np.concatenate([np.linspace(-100.0, 100.0, 40001), [0.0, np.pi / 4, -np.pi / 2]])
    got = np.array([compiled.sin_cos(v) for v in x])
    assert np.abs(got[:, 0] - np.sin(x)).max() <= 2.3e-16
    assert np.abs(got[:, 1] - np.cos(x)).max() <= 2.3e-16


@pytest.mark.parametrize("name", list(ROBOTS))
def test_inverse_dynamics_matches_numpy(name):
    robot = ROBOTS[name]
    q, qd, qdd = states(robot, np.random.default_rng(3))
    ref = robot.motion(q, qd, qdd, singularity=True)
    got = robot.compiled_kernel().inverse_dynamics(q, qd, qdd)
    assert np.array_equal(got["ok"], ref.ok)
    assert ref.ok.mean() > 0.5 and (~ref.ok).sum() >= 5  # both kinds of state
    ok = ref.ok
    close(ref.tau[:, ok], got["tau"][:, ok], "tau")
    close(ref.passive[:, ok], got["passive"][:, ok], "passive")
    close(ref.singularity[ok], got["singularity"][ok], "singularity")


@pytest.mark.parametrize("coulomb_speed", [RPM, 0.0])
def test_drive_block_matches_actuators(coulomb_speed):
    # compiled.drive_block against ActuatorSet.motor_states (the reference) on random
    # states with exact zeros of speed and effort (the switches of sign(omega) and of the
    # power-flow direction), regularised (1 rpm) and exact (coulomb_speed = 0): exact
    # switches are compared here on exact inputs, since in evaluate a speed of a few ulp at
    # rest takes either sign in either kernel. Unassembled samples count with zero effort.
    rng = np.random.default_rng(17)
    n, n_p, nb = 3, 3, compiled.BL
    act = dataclasses.replace(robot_actuators(default_capaman()), coulomb_speed=coulomb_speed)
    qd = rng.normal(0.0, 1.0, (n, nb))
    qdd = rng.normal(0.0, 10.0, (n, nb))
    tau = rng.normal(0.0, 0.3, (n, nb))
    qd[:, :20] = 0.0
    tau[:, 10:30] = 0.0
    qd[:, 30:40] = rng.normal(0.0, 1e-3, (n, 10))  # within omega_s of standstill
    ok = rng.random(nb) > 0.1
    w = np.zeros(compiled.ROWS * compiled.BL)
    blk = w.reshape(compiled.ROWS, compiled.BL)
    blk[n : 2 * n], blk[2 * n : 3 * n] = qd, qdd
    blk[4 * n : 5 * n] = np.where(ok, tau, np.nan)
    blk[5 * n + n_p] = ok
    fused.drive_block(w, n, n_p, nb, compiled.pack_drive(act))
    ref = act.motor_states(*(a[:, None, :] for a in (np.where(ok, tau, 0.0), qd, qdd)))
    s = compiled.STRIDE
    for k, key in enumerate(("motor_torque", "motor_current", "motor_speed")):
        close(ref[key][:, 0], blk[s + k * n : s + (k + 1) * n], key)


def problem_kwargs(name: str, measure: str = "absolute", mode: str | None = None) -> dict:
    """A problem on robot `name` with every constraint group active for some designs
    (``mode``: the regeneration mode of an electrical measure)."""
    robot = ROBOTS[name]
    if name.startswith("capaman"):
        task = Task.from_degrees((60.0, 50.0, 80.0), (90.0, 120.0, 100.0))
        lim = Limits(
            torque_min=np.array([-0.35, -0.4, -0.35]),
            torque_max=np.array([0.35]),
            velocity_max=1.2,
            acceleration_max=4.0,
            jerk_max=30.0,
            min_singularity=0.69,
        )
    else:
        task = Task(*robot.check_move)
        if measure == "net" or mode == "full":  # the check move drops the platform: E0 < 0
            # (full recovery: the drawn energy too); lift it instead
            task = Task(task.end, task.start)
        lim = Limits(
            torque_max=np.array([40.0]),
            torque_min=np.array([-40.0]),
            velocity_max=1.0,
            acceleration_max=5.0,
            jerk_max=60.0,
            min_singularity=0.2,
        )
    return {"robot": robot, "task": task, "limits": lim, "constraint_points": (0.013, 0.5021)}


# Motor limits (motor side: torque N m, current A, speed rad/s) that some designs of
# test_evaluate_matches_numpy break and others hold: between the quartiles of the designs'
# peaks with the shipped drives (measured with the numpy kernel; medians: CaPaMan 0.029 N m,
# 0.80 A, 12 rad/s; loaded 0.034 N m, 0.94 A; the Delta 0.30 N m, 0.38 A, 14 rad/s), above
# the holding torques of the tasks (CaPaMan 0.019 N m, loaded 0.024 N m, the Delta
# 0.23 N m); the third drive's current is unlimited (an infinite bound in the constraint).
MOTOR_LIMITS = {
    "capaman": (0.03, 0.9, 20.0),
    "capaman_loaded": (0.036, 1.0, 20.0),
    "delta_rigid": (0.35, 0.5, 20.0),
    "delta_lumped": (0.35, 0.5, 20.0),
}


def drives(name: str, mode: str) -> ActuatorSet:
    """The robot's shipped drives in regeneration mode `mode`, with MOTOR_LIMITS."""
    torque, current, speed = MOTOR_LIMITS[name]
    return dataclasses.replace(
        robot_actuators(ROBOTS[name]),
        torque_max=np.full(3, torque),
        current_max=np.array([current, current, np.inf]),
        speed_max=np.full(3, speed),
        regeneration=Regeneration(mode),
    )


def designs(problem: TrajectoryProblem, n_pop: int, rng) -> np.ndarray:
    """Random designs around the guess, some at the design bounds, some far out."""
    x = problem.x_guess + rng.normal(0.0, 0.08, (n_pop, problem.n_var))
    x[:, -1] = rng.uniform(0.7, 3.3, n_pop)
    x[:3] = np.clip(x[:3], problem.lower, problem.upper)
    x[3, :-1] = problem.lower[:-1]
    x[4, :-1] = problem.upper[:-1]
    x[5:8, :-1] += rng.normal(0.0, 3.0, (3, problem.n_var - 1))  # the Delta: unassembled
    return x


FIELDS = ("f", "energy", "time", "violation", "cv", "peak_torque", "g", "f_exact")


ELECTRICAL = {m.value for m in EnergyMeasure if m.electrical}
# Every measure with a compiled form; the electrical ones in each regeneration mode, with
# the drives' motor limits (the mechanical ones without a drive model).
CASES = [
    (measure, mode)
    for measure in compiled.MeasureCode.BY_NAME
    for mode in ([m.value for m in Regeneration] if measure in ELECTRICAL else [None])
]


def test_cases_cover_every_measure():
    assert set(compiled.MeasureCode.BY_NAME) == {m.value for m in EnergyMeasure}
    assert {mode for m, mode in CASES if m == "electrical"} == {"none", "bus", "full"}


@pytest.mark.parametrize("name", list(ROBOTS))
@pytest.mark.parametrize(("measure", "mode"), CASES)
def test_evaluate_matches_numpy(name, measure, mode):
    kw = problem_kwargs(name, measure, mode)
    if mode is not None:
        kw["actuators"] = drives(name, mode)
    ref = TrajectoryProblem(energy_measure=measure, kernel="numpy", **kw)
    cmp = TrajectoryProblem(energy_measure=measure, kernel="compiled", **kw)
    assert cmp._compiled is not None and ref._compiled is None
    if mode is not None:
        assert {"motor_torque", "motor_current", "motor_speed"} < set(ref.constraint_names)
    rng = np.random.default_rng(sum(map(ord, name + measure + (mode or ""))))
    # 12 designs: the serial driver; 60 >= PARALLEL_MIN_CANDIDATES: the parallel one.
    for n_pop in (12, 60):
        x = designs(ref, n_pop, rng)
        # The net energy sums signed powers: its rounding is relative to the integral of
        # |p| (the absolute measure), which scales the tolerance of E and f there.
        absolute = TrajectoryProblem(energy_measure="absolute", kernel="numpy", **kw)
        e_abs = float(np.abs(absolute.evaluate(x).energy).max())
        # The electrical ones with recovery (bus, full) sum signed powers likewise: their
        # scale is the energy without recovery (regeneration none: sum of p_e^+).
        e_pos = e_abs
        if mode in ("bus", "full"):
            act = dataclasses.replace(kw["actuators"], regeneration=Regeneration.NONE)
            drawn = TrajectoryProblem(
                energy_measure=measure, kernel="numpy", **{**kw, "actuators": act}
            )
            e_pos = float(np.abs(drawn.evaluate(x).energy).max())
        rtol = design_rtol(ref, x)
        assert (rtol == RTOL).mean() >= 0.7  # most designs are held to 1e-12
        for smoothing in (0.0, 0.05):
            a = ref.evaluate(x, sample_constraints=True, smoothing=smoothing)
            b = cmp.evaluate(x, sample_constraints=True, smoothing=smoothing)
            scales = {}
            if measure == "net" or mode in ("bus", "full"):
                e_ref = e_abs if measure == "net" else e_pos
                e_scale = max(e_ref, float(np.abs(a.energy).max()))
                f_scale = max(float(np.abs(a.f).max()), e_scale / abs(ref.energy_guess))
                scales = {"energy": e_scale, "f": f_scale, "f_exact": f_scale}
            assert a.names == b.names
            for fld in FIELDS:
                if getattr(a, fld) is None:
                    assert getattr(b, fld) is None, fld
                    continue
                if fld in ("violation", "g"):  # per column: groups have their own units
                    va, vb = getattr(a, fld), getattr(b, fld)
                    for j in range(va.shape[1]):
                        what = f"{fld}[{j}] (P = {n_pop}, eps = {smoothing})"
                        close(va[:, j], vb[:, j], what, rtol=rtol)
                else:
                    what = f"{fld} (P = {n_pop})"
                    close(getattr(a, fld), getattr(b, fld), what, scales.get(fld), rtol)
            # Every group is violated by some design and held by another (the test can
            # fail), but CaPaMan's assembly, which holds at any crank angles.
            if n_pop == 60 and smoothing == 0.0:
                v = a.violation
                broken = (v > 0).any(axis=0)
                broken[0] |= name.startswith("capaman")
                assert np.all(broken), dict(zip(a.names, (v > 0).sum(axis=0), strict=True))
                assert np.all((v == 0).any(axis=0))


def test_drive_model_runs_compiled():
    # The electrical measures and the motor limits (parapath.actuators) have a compiled
    # form: "auto" takes the compiled kernel, "compiled" accepts them.
    kw = problem_kwargs("capaman")
    act = robot_actuators(kw["robot"])
    for measure in sorted(ELECTRICAL):
        p = TrajectoryProblem(energy_measure=measure, actuators=act, **kw)
        assert p._compiled is not None
        TrajectoryProblem(energy_measure=measure, actuators=act, kernel="compiled", **kw)
    # A mechanical measure with the drives' limits as constraints: compiled as well, and
    # the same results as numpy (to RTOL, as above).
    p = TrajectoryProblem(actuators=drives("capaman", "none"), **kw)
    ref = dataclasses.replace(p, kernel="numpy")
    assert p._compiled is not None and ref._compiled is None
    assert "motor_torque" in p.constraint_names
    x = designs(ref, 12, np.random.default_rng(11))
    a, b = ref.evaluate(x, sample_constraints=True), p.evaluate(x, sample_constraints=True)
    close(a.f, b.f, "f")
    for j in range(a.violation.shape[1]):
        close(a.violation[:, j], b.violation[:, j], f"violation[{j}]")
    assert (a.violation[:, -3:] > 0).any() and (a.violation[:, -3:] == 0).any()
    # Without a drive model the kernel refuses the electrical measures (not a silent 0).
    kernel = p._compiled
    basis = p._basis(p.n_grid, True)
    cons = p._constraints
    with pytest.raises(ValueError, match="drive model"):
        kernel.evaluate(
            p.rest_to_rest.control_points(x[:, :-1].reshape(-1, 3, p.n_free)),
            x[:, -1],
            basis,
            p.n_grid,
            np.ones(p.n_grid),
            "electrical",
            0.0,
            compiled.pack_constraints(cons, basis.start.size),
            False,
        )


def test_sample_constraints_and_other_grid():
    kw = problem_kwargs("capaman")
    ref = TrajectoryProblem(kernel="numpy", **kw)
    cmp = TrajectoryProblem(kernel="compiled", **kw)
    x = designs(ref, 10, np.random.default_rng(5))
    close(ref.sample_constraints(x), cmp.sample_constraints(x), "g")
    # A finer grid than the problem's (n_samples override): more than one 128-sample block.
    a, b = ref.evaluate(x, n_samples=301), cmp.evaluate(x, n_samples=301)
    close(a.f, b.f, "f at N = 301")
    close(a.violation, b.violation, "violation at N = 301")


def test_kernel_choice_and_errors(monkeypatch):
    assert TrajectoryProblem(kernel="numpy")._compiled is None
    assert TrajectoryProblem()._compiled is not None  # auto: CaPaMan has a compiled kernel
    monkeypatch.setenv("PARAPATH_KERNEL", "numpy")
    assert TrajectoryProblem()._compiled is None
    assert TrajectoryProblem(kernel="auto")._compiled is not None  # the argument wins
    monkeypatch.setenv("PARAPATH_KERNEL", "fast")
    with pytest.raises(ParapathInputError, match="PARAPATH_KERNEL"):
        TrajectoryProblem()
    monkeypatch.delenv("PARAPATH_KERNEL")
    with pytest.raises(ParapathInputError, match="auto, numpy, compiled"):
        TrajectoryProblem(kernel="gpu")


def test_robot_without_kernel_runs_numpy():
    class Plain:  # the CaPaMan protocol without the optional hook
        def __init__(self, inner):
            self._inner = inner

        def __getattr__(self, name):
            if name == "compiled_kernel":
                raise AttributeError(name)
            return getattr(self._inner, name)

    robot = default_capaman()
    plain = Plain(robot)
    p = TrajectoryProblem(robot=plain)
    assert p._compiled is None
    ref = TrajectoryProblem(robot=robot, kernel="numpy")
    x = ref.x_starts
    np.testing.assert_array_equal(p.evaluate(x).f, ref.evaluate(x).f)  # the same numpy path
    with pytest.raises(ParapathInputError, match="no compiled kernel"):
        TrajectoryProblem(robot=plain, kernel="compiled")


def test_jit_without_cache_location_compiles_anyway(monkeypatch):
    real = numba_jit._nb.njit

    def refusing(*args, **kw):
        if kw.get("cache"):
            raise RuntimeError("cannot cache function 'f': no locator available for file")
        return real(*args, **kw)

    monkeypatch.setattr(numba_jit._nb, "njit", refusing)
    with pytest.warns(UserWarning, match="NUMBA_CACHE_DIR"):
        f = compiled.jit()(lambda a, b: a / b)
    assert f(1.0, 0.0) == np.inf  # error_model = "numpy": no ZeroDivisionError


def test_without_numba_parapath_runs_numpy():
    # numba not importable (e.g. no wheel for the Python version): same results on numpy.
    code = (
        "import sys; sys.modules['numba'] = None\n"
        "from parapath import kernels; assert not kernels.numba_available()\n"
        "from parapath.problem import TrajectoryProblem\n"
        "p = TrajectoryProblem(); assert p._compiled is None\n"
        "print(repr(float(p.evaluate(p.x_starts).f[1])))\n"
    )
    env = {**os.environ, "PARAPATH_KERNEL": "auto"}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    p = TrajectoryProblem(kernel="numpy")
    assert float(out.stdout.strip()) == float(p.evaluate(p.x_starts).f[1])


def _tuple_ops_example(a, b, m, s):
    u = _sub(_add(_mul(a, b), _sm(s, _r(a))), _cross(a, _rb(b)))
    return _solve(m, u), _solve_t(m, u), _dot(a, u), _sum(_pick(s > 0, a, b))


def test_expand_tuple_ops_is_the_helpers():
    # The AST expansion computes exactly what the helpers compute (same operations in the
    # same order: equal to the last bit), checked in plain Python.
    g = compiled.expand_tuple_ops(_tuple_ops_example)
    names = ("_add", "_sub", "_mul", "_sm", "_r", "_rb", "_cross", "_solve", "_solve_t")
    plain = {n: getattr(ast_tools, n).py_func for n in (*names, "_dot", "_sum", "_pick")}
    f = types.FunctionType(_tuple_ops_example.__code__, {**globals(), **plain})
    rng = np.random.default_rng(7)
    for s in (0.3, -0.3):
        args = (tuple(rng.normal(size=3)), tuple(rng.normal(size=3)), tuple(rng.normal(size=9)), s)
        assert g(*args) == f(*args)
    assert "_add" not in g.__code__.co_names  # expanded, not called


def test_kernel_cache_folder_follows_every_kernel_source(monkeypatch, tmp_path):
    # numba checks a cached function against its own file only; the drivers inline this
    # module's blocks, so the cache folder is named by a hash of every kernel source: an
    # edit of any of them gives a fresh folder (docs/kernels.md, "Fallbacks").
    a, b = tmp_path / "compiled.py", tmp_path / "_compiled.py"
    a.write_text("x = 1\n")
    b.write_text("y = 2\n")
    monkeypatch.setattr(numba_jit, "KERNEL_SOURCES", (a, b))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    first = compiled.kernel_cache_dir()
    assert first is not None and first.is_dir()
    assert first.parent == tmp_path / "cache" / "parapath"
    assert compiled.kernel_cache_dir() == first  # same sources, same folder
    b.write_text("y = 3\n")  # a driver edited, compiled.py unchanged
    second = compiled.kernel_cache_dir()
    assert second is not None and second != first
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert compiled.kernel_cache_dir() is None  # the user's choice is left to numba
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    (tmp_path / "file").write_text("")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "file"))  # not a folder
    assert compiled.kernel_cache_dir() is None


_CACHE_SCRIPT = """
import warnings
import numpy as np
from parapath.kernels.fused import finish_candidate
warnings.simplefilter("always")
out = (np.ones(1), np.ones(1), np.zeros((1, 3)), np.zeros(1), np.zeros((1, 2)))
finish_candidate(0, np.full(1, 2.0), 11, 0, out)
print(repr(float(out[0][0])))
"""


def _spoil(folder, how: str) -> dict:
    """Truncate or garble every .nbi / .nbc file under folder; their new bytes by path."""
    spoiled = {}
    for path in sorted([*folder.rglob("*.nbi"), *folder.rglob("*.nbc")]):
        data = path.read_bytes()
        new = data[: len(data) // 2] if how == "truncate" else bytes(b ^ 0x5A for b in data)
        path.write_bytes(new)
        spoiled[path] = new
    assert spoiled, f"no cache files under {folder}"
    return spoiled


@pytest.mark.parametrize("how", ["truncate", "garble"])
@pytest.mark.parametrize("whose", ["parapath", "NUMBA_CACHE_DIR"])
def test_a_corrupted_cache_is_compiled_again(tmp_path, how, whose):
    # A cache entry that cannot be read (issue 22, item 6: "internal error: UnpicklingError"
    # on every run): a warning naming the folder, a compile into a fresh folder, the run
    # goes on; the next run loads cleanly. A NUMBA_CACHE_DIR of the user's is not touched.
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path / "xdg")
    if whose == "NUMBA_CACHE_DIR":
        env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")

    def run():
        res = subprocess.run(
            [sys.executable, "-c", _CACHE_SCRIPT], capture_output=True, text=True, env=env
        )
        assert res.returncode == 0, res.stderr
        assert float(res.stdout.strip()) == 0.2  # energy 1 * dt = 2 / 10: the right code
        return res.stderr

    assert "cannot be read" not in run()  # fills the cache
    own = tmp_path / "xdg" / "parapath"
    (bad,) = [tmp_path / "mine"] if whose == "NUMBA_CACHE_DIR" else list(own.iterdir())
    spoiled = _spoil(bad, how)
    err = run()
    assert "cannot be read" in err and str(bad) in err, err
    assert "Traceback" not in err
    if whose == "NUMBA_CACHE_DIR":  # the user's folder as it was; the code went to ours
        assert all(p.read_bytes() == b for p, b in spoiled.items())
        assert any(own.rglob("*.nbc"))
        assert "cannot be read" in run()  # said again (the folder is still bad), loaded
    else:  # ours moved aside (for the user to look at), a fresh one in its place
        assert any(p.name.startswith(bad.name + ".corrupt-") for p in own.iterdir())
        assert any(bad.rglob("*.nbc"))
        assert "cannot be read" not in run()  # the next run loads cleanly
