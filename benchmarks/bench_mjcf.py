"""The generic MJCF robot against the closed-form CaPaMan: states/s and one hybrid solve.

Paths, all through the robot protocol (``RobotModel.motion``) on the same states:

* ``closed form``: :class:`parapath.robots.capaman.CapamanModel` (the batched kernel);
* ``mjcf, 1 thread`` and ``mjcf, N threads``: :class:`parapath.robots.mjcf.MjcfModel` on the
  shipped ``capaman.xml`` (closure by Newton warm-started along the batch, MuJoCo per state,
  the linear algebra batched; chunks on a thread pool with one MjData per thread).

State sets: ``trajectory``: 20 paper-move trajectories of 101 samples (the problem's P x N
order, each sample warm-started from the previous one), the design vectors near the guess;
``random``: crank angles uniform in [55, 125] deg, rates N(0, 1) rad/s, accelerations
N(0, 5) rad/s^2 (each state reached by continuation from the previous one).

Then one ``hybrid`` solve of the paper case (mean_absolute_power, weights (0.8, 0.2)) on
each robot with the singularity bound off (``min_singularity = 0``: the two measures are
scaled differently), and the ratio of the wall times. ``--quick``: fewer states, the hybrid
solve with a budget of 300 evaluations.

Run: ``.venv/bin/python benchmarks/bench_mjcf.py`` (results: rich table and
``benchmarks/results/bench_mjcf.json``).
"""

from __future__ import annotations

import dataclasses
import os
import time

import numpy as np
from rich.table import Table

from _common import console, machine, machine_line, parser, si, time_call, write_json
from parapath.config import paper_problem
from parapath.optimizers import minimize
from parapath.robots import robot_model
from parapath.robots.mjcf import CAPAMAN_ACTUATED, MjcfModel, shipped_file

NAME = "bench_mjcf"


def _trajectory_states(problem, n_traj: int, seed: int):
    """Joint-first (3, n_traj * N) states of trajectories near the guess, in the P x N
    order the problem evaluates them (its own sampling, ``problem._samples``)."""
    rng = np.random.default_rng(seed)
    x = problem.x_guess[None, :] + rng.normal(0.0, 0.01, (n_traj, problem.x_guess.size))
    x = np.clip(x, problem.lower, problem.upper)
    q, qd, qdd, _ = problem._samples(x, problem.n_grid)
    return tuple(np.ascontiguousarray(a.reshape(a.shape[0], -1)) for a in (q, qd, qdd))


def main() -> None:
    ap = parser(NAME, __doc__.splitlines()[0])
    args = ap.parse_args()
    n_traj = 4 if args.quick else 20
    n_random = 200 if args.quick else 1000
    repeat = 2 if args.quick else 5
    budget = 300 if args.quick else None
    threads = min(4, os.cpu_count() or 1)

    base = paper_problem((0.8, 0.2), "mean_absolute_power")
    lim = dataclasses.replace(base.limits, min_singularity=0.0)
    closed = robot_model("capaman")
    path = shipped_file("capaman.xml")
    models = {
        "closed form": closed,
        "mjcf, 1 thread": MjcfModel(path, CAPAMAN_ACTUATED, threads=1),
        f"mjcf, {threads} threads": MjcfModel(path, CAPAMAN_ACTUATED, threads=threads),
    }
    problem = dataclasses.replace(base, limits=lim)
    traj = _trajectory_states(problem, n_traj, args.seed)
    rng = np.random.default_rng(args.seed)
    q = np.radians(rng.uniform(55.0, 125.0, (3, n_random)))
    sets = {
        "trajectory": traj,
        "random": (q, rng.normal(0, 1, q.shape), rng.normal(0, 5, q.shape)),
    }

    rows = []
    for set_name, (q, qd, qdd) in sets.items():
        ref = closed.motion(q, qd, qdd).tau
        for label, model in models.items():
            t = time_call(
                lambda m=model, a=q, b=qd, c=qdd: m.motion(a, b, c), repeat=repeat, min_time=0.2
            )
            err = float(np.max(np.abs(model.motion(q, qd, qdd).tau - ref)) / np.max(np.abs(ref)))
            rows.append(
                {
                    "states": set_name,
                    "path": label,
                    "n_states": int(q.shape[1]),
                    "states_per_s": q.shape[1] / t["best_s"],
                    "median_s": t["median_s"],
                    "rel_error_vs_closed": err,
                }
            )
    for r in rows:
        first = next(x for x in rows if x["states"] == r["states"] and x["path"] == "closed form")
        r["slowdown"] = first["states_per_s"] / r["states_per_s"]

    solves = []
    for label in ("closed form", "mjcf, 1 thread"):
        prob = dataclasses.replace(problem, robot=models[label])
        t0 = time.perf_counter()
        res = minimize(prob, "hybrid", seed=args.seed, budget=budget)
        wall = time.perf_counter() - t0
        solves.append(
            {
                "robot": label,
                "wall_s": wall,
                "f": float(res.f),
                "feasible": bool(res.feasible),
                "n_evaluations": int(res.n_evaluations),
                "T_s": float(res.x[-1]) if res.x is not None else float("nan"),
            }
        )
    ratio = solves[1]["wall_s"] / solves[0]["wall_s"]

    con = console()
    mach = machine()
    tab = Table(title=f"{NAME}: RobotModel.motion, CaPaMan closed form vs MJCF")
    for col in ("states", "path", "M", "states/s", "slowdown", "max |dtau| / peak"):
        tab.add_column(col, justify="right" if col not in ("states", "path") else "left")
    for r in rows:
        tab.add_row(
            r["states"],
            r["path"],
            str(r["n_states"]),
            si(r["states_per_s"]),
            f"{r['slowdown']:.0f}x",
            f"{r['rel_error_vs_closed']:.1e}",
        )
    con.print(machine_line(mach))
    con.print(tab)
    tab2 = Table(title="one hybrid solve, paper case (0.8, 0.2), min_singularity = 0")
    for col in ("robot", "wall s", "f", "evaluations", "feasible"):
        tab2.add_column(col)
    for s in solves:
        tab2.add_row(
            s["robot"],
            f"{s['wall_s']:.2f}",
            f"{s['f']:.6f}",
            str(s["n_evaluations"]),
            str(s["feasible"]),
        )
    con.print(tab2)
    con.print(f"hybrid wall-time ratio mjcf / closed form: {ratio:.1f}x")
    out = write_json(
        args.json,
        NAME,
        args,
        {"motion": rows, "hybrid": solves, "hybrid_ratio": ratio},
    )
    con.print(f"results: {out}")


if __name__ == "__main__":
    main()
