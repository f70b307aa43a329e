"""The drive energy's quadrature (issue 28): convergence, accuracy and cost.

``table``: for a design of the CaPaMan and of the Delta electrical example (:func:`design`: the
guess perturbed and sped up, T = 1.2 s and 0.3 s; the Delta's reverses two arms near the start)
under a mechanical (``absolute``) and the electrical measure, the energy on the optimiser's grid,
the dense grid (``DenseCheck``) and grids 2, 4, ..., 32 times finer, relative to the 64x one.

``accuracy``: the electrical energy of the guess, that design and the optimum (``--optima``:
the ``result.json`` of ``parapath optimize examples/electrical.toml`` and
``examples/delta_electrical.toml``) on the dense grid and on N = 101 relative to a grid 16x finer
than the dense one, and the dense check's ``f_error`` against the actual error of ``f`` there.

``cost``: ``evaluate()`` of 100 designs near the guess with the compiled kernel (the Delta
example without its keep-out box, which otherwise runs on numpy), CPU ms (min and median of
7), in this tree and in ``--before SRC`` (another source tree, same run).

    PYTHONPATH=src python benchmarks/bench_quadrature.py [--optima CAP.json DELTA.json]
        [--before ../main/src] [--skip-table]
"""

from __future__ import annotations

import argparse
import copy
import json
import time
import tomllib
from pathlib import Path

import numpy as np

from parapath.config import problem_from_config
from parapath.problem.dynamics import dynamics
from parapath.problem.energy import joint_power, sampled_energy

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
CONFIGS = {"CaPaMan": EXAMPLES / "electrical.toml", "Delta": EXAMPLES / "delta_electrical.toml"}


def energy(problem, x: np.ndarray, n: int) -> float:
    """The problem's energy of design x (n_var,) on a uniform grid of n samples."""
    d = dynamics(problem, x[None], n, singularity=False, extra=False, path=False)
    power, tau, _ = joint_power(d)
    motion = (d["q_dot"], d["q_ddot"])
    act, T = problem.actuators, x[None, -1]
    return float(sampled_energy(problem.energy_measure, power, tau, T, 0.0, act, motion)[0])


def design(problem) -> np.ndarray:
    """The guess perturbed and sped up (as tests/test_quadrature.py, seed 3): larger
    end accelerations than the guess's, like an optimum's."""
    rng = np.random.default_rng(3)
    x = problem.x_guess.copy()
    x[:-1] += rng.normal(0.0, 0.02, x.size - 1)
    x[-1] = max(0.6 * x[-1], problem.lower[-1])
    return x


def _problem(config: Path, measure: str):
    data = copy.deepcopy(tomllib.loads(config.read_text("utf-8")))
    data["objective"]["energy_measure"] = measure
    data["objective"]["actuators"] = True
    return problem_from_config(data)[0]


def table(config: Path) -> None:
    """The convergence table of one example."""
    print("grid      N        " + "  ".join(f"{m:>22s}" for m in ("absolute", "electrical")))
    rows: dict[str, list[str]] = {}
    for measure in ("absolute", "electrical"):
        problem = _problem(config, measure)
        x = design(problem)
        nd = problem.dense_samples(float(x[-1]))
        ref = energy(problem, x, (nd - 1) * 64 + 1)
        grids = [("optimiser", problem.n_grid)] + [
            (f"dense x{k}" if k > 1 else "dense", (nd - 1) * k + 1) for k in (1, 2, 4, 8, 16, 32)
        ]
        for name, n in grids:
            rel = energy(problem, x, n) / ref - 1.0
            rows.setdefault(f"{name:10s}{n:6d}", []).append(f"{rel:+22.2e}")
    for key, vals in rows.items():
        print(key + "   " + "  ".join(vals))


def accuracy(config: Path, optimum: Path | None) -> None:
    """Dense and N = 101 errors of the electrical energy, and f_error against f's error."""
    problem = _problem(config, "electrical")
    designs = {"guess": problem.x_guess, "perturbed": design(problem)}
    if optimum is not None:
        result = json.loads(optimum.read_text("utf-8"))["result"]
        designs["optimum"] = np.array(result["design_vector"])
    print("design       T (s)   dense      N = 101    f_error    |f - f16|")
    for name, x in designs.items():
        nd = problem.dense_samples(float(x[-1]))
        ref = energy(problem, x, (nd - 1) * 16 + 1)
        dense, grid = (
            energy(problem, x, nd) / ref - 1.0,
            energy(problem, x, problem.n_grid) / ref - 1.0,
        )
        dc = problem.dense_check(x[None])
        f16 = float(problem.cost(np.array([ref]), x[None, -1])[0])
        print(
            f"{name:10s} {x[-1]:7.3f}  {dense:+.2e}  {grid:+.2e}  {dc.f_error:.2e}"
            f"   {abs(dc.f - f16):.2e}"
        )


def cost() -> dict[str, list[float]]:
    """evaluate() CPU ms (min, median of 7) of 100 designs per example, compiled kernel."""
    out = {}
    for name, config in CONFIGS.items():
        data = tomllib.loads(config.read_text("utf-8"))
        data.pop("path", None)
        problem = problem_from_config(data)[0]
        rng = np.random.default_rng(0)
        x = np.repeat(problem.x_guess[None], 100, axis=0)
        x[:, :-1] += rng.normal(0.0, 0.02, x[:, :-1].shape)
        x = np.clip(x, problem.lower, problem.upper)
        problem.evaluate(x)  # compile and warm
        times = []
        for _ in range(7):
            t0 = time.process_time()
            problem.evaluate(x)
            times.append(1e3 * (time.process_time() - t0))
        out[name] = [min(times), float(np.median(times))]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--optima", nargs=2, type=Path, metavar=("CAPAMAN", "DELTA"))
    ap.add_argument("--before", help="another source tree for the cost's before row")
    ap.add_argument("--skip-table", action="store_true", help="no convergence table")
    args = ap.parse_args()
    for i, (name, config) in enumerate(CONFIGS.items()):
        print(f"{name} ({config.name}):")
        if not args.skip_table:
            table(config)
        accuracy(config, None if args.optima is None else args.optima[i])
    from _common import load_average, run_in_src

    rows = {"this tree": cost()}
    if args.before:
        rows["before"] = run_in_src(args.before, "bench_quadrature", "cost()")
    print(f"evaluate() of 100 designs, CPU ms (min, median of 7); load {load_average()}")
    for label, r in rows.items():
        print(f"  {label:10s} {r}")


if __name__ == "__main__":
    main()
