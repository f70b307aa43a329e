"""The scripts and configs in examples/ run as part of the test suite (README)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import parapath as pp
from parapath.config import load_config

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
CONFIGS = sorted(EXAMPLES.glob("*.toml"))
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def test_examples_present():
    assert {p.name for p in CONFIGS} >= {"paper.toml", "cartesian.toml", "torque_limits.toml"}
    assert (EXAMPLES / "quickstart.py").is_file()


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.name)
def test_config_example_optimizes(path):
    problem, cfg = load_config(path)
    res = pp.minimize(problem, "hybrid", budget=600)
    assert np.isfinite([res.f, res.energy, res.time, res.cv]).all()
    assert np.all(np.isfinite(res.x)) and res.x.shape == (problem.n_var,)
    assert res.feasible, res.violations
    # The travel time respects the config's bounds (bound-constrained variable, 1e-12 s).
    assert problem.limits.time_min - 1e-12 <= res.time <= problem.limits.time_max + 1e-12
    # The guess is in the initial population, so the best point is no worse than it (f = 1)
    # when it is feasible (the Delta examples' guesses cross the keep-out box: f may be > 1).
    if problem.evaluate(problem.x_guess).cv[0] == 0.0:
        assert res.f <= 1.0 + 1e-12
    assert cfg.method == "hybrid"


def test_budget_is_a_maximum():
    problem, _ = load_config(EXAMPLES / "torque_limits.toml")
    assert pp.minimize(problem, "hybrid", budget=600).n_evaluations <= 600


def test_quickstart_runs_headless(tmp_path):
    out = tmp_path / "quickstart_out"
    env = {**os.environ, "MPLBACKEND": "Agg"}
    env.pop("DISPLAY", None)
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / "quickstart.py"), str(out)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    png = out / "torques.png"
    assert png.read_bytes()[:8] == PNG_SIGNATURE
    assert [p.name for p in out.iterdir()] == ["torques.png"]
    # Writes only into the given folder (cwd untouched apart from it).
    assert [p.name for p in tmp_path.iterdir()] == ["quickstart_out"]
    assert "f = " in proc.stdout and "feasible True" in proc.stdout


def test_delta_cycle_script_prints_the_cycle(tmp_path):
    """examples/delta_cycle.py with a budget of 1500 evaluations per move (about 2 s):
    both moves feasible, one cycle line with the four figures."""
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / "delta_cycle.py"), "1500"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert lines[0].startswith("out: ") and lines[1].startswith("back: ")
    assert "feasible True" in lines[0] and "feasible True" in lines[1]
    assert lines[-1].startswith("cycle ") and "cycles/min" in lines[-1]
    assert "peak |tau|" in lines[-1] and "feasible True" in lines[-1]
    assert list(tmp_path.iterdir()) == []  # prints only


def test_actuator_fronts_quick(tmp_path):
    """examples/actuator_fronts.py --quick on CaPaMan (small populations, about 10 s): a strict
    JSON record whose electrical fronts lie in the time bounds and are non-dominated, and
    whose own-mode re-evaluation is the front's energy (the same dense grid)."""
    import importlib.util
    import json

    spec = importlib.util.spec_from_file_location("fronts", EXAMPLES / "actuator_fronts.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path / "fronts.json"
    assert mod.main(["--quick", "--robot", "capaman", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    moves = data["results"]["capaman"]["moves"]
    assert set(moves) == {"paper move", "paper move, T >= 0.2 s"}
    for move in moves.values():
        for name, front in move["fronts"].items():
            t, e = np.array(front["time_s"]), np.array(front["energy"])
            assert t.size >= 1 and np.all(np.diff(t) >= 0.0) and np.all(np.diff(e) <= 0.0)
            assert np.all((t >= 0.2 - 1e-12) & (t <= 3.0 + 1e-12))
            if name.startswith("electrical/"):
                own = front[f"electrical_{name.split('/')[1]}_j"]
                # The same dense check on the same designs: equal up to rounding.
                np.testing.assert_allclose(own, e, rtol=1e-12)
    # A second run never replaces the file (exit code 2, file unchanged).
    before = out.read_bytes()
    assert mod.main(["--quick", "--robot", "capaman", "--json", str(out)]) == 2
    assert out.read_bytes() == before
