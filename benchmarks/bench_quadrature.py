"""Convergence of the reported energy: the dense grid and 2x .. 64x finer (issue 28).

Prints, for a design of the CaPaMan and of the Delta electrical example (:func:`design`: the
guess perturbed and sped up, T = 1.2 s and 0.3 s; the Delta's reverses two arms near the start)
under a mechanical (``absolute``) and the electrical measure, the energy on the optimiser's grid,
the dense grid (``DenseCheck``) and grids 2, 4, ..., 32 times finer, relative to the 64x one.

    PYTHONPATH=src python benchmarks/bench_quadrature.py
"""

from __future__ import annotations

import copy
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


def table(config: Path) -> None:
    """The convergence table of one example."""
    base = tomllib.loads(config.read_text("utf-8"))
    print("grid      N        " + "  ".join(f"{m:>22s}" for m in ("absolute", "electrical")))
    rows: dict[str, list[str]] = {}
    for measure in ("absolute", "electrical"):
        data = copy.deepcopy(base)
        data["objective"]["energy_measure"] = measure
        data["objective"]["actuators"] = True
        problem = problem_from_config(data)[0]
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


def main() -> None:
    for name, config in CONFIGS.items():
        print(f"{name} ({config.name}):")
        table(config)


if __name__ == "__main__":
    main()
