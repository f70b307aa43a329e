"""Establish the best-known optima f* of the paper example (6 cases) by multi-start runs.

Run: ``python benchmarks/reference_optima.py [--seeds 10] [--json out.json]``.

For each energy measure (mean_absolute_power, absolute) and weighting of Table 2 it runs
``hybrid`` from seeds 0..S-1, a long ``gaot`` (population 80, 300 generations) from seeds
0..3 each polished by ``slsqp``, and ``de`` (pymoo, budget 20000) polished by ``slsqp``;
f* is the lowest feasible f found. The values are stored in tests/reference_optima.json
together with this command, the seeds, the budgets and the date.
"""

from __future__ import annotations

import argparse
import datetime
import json
import time

import numpy as np

from parapath.config import PAPER_WEIGHTS, paper_problem
from parapath.optimizers import minimize
from parapath.optimizers.base import package_versions


def polish(problem, x, seed):
    """SLSQP from a given design (a problem view whose guess is x)."""

    class View:
        n_var = problem.n_var
        lower = problem.lower
        upper = problem.upper
        x_guess = x

        def evaluate(self, xx, **kw):
            return problem.evaluate(xx, **kw)

    return minimize(View(), "slsqp", seed=seed)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    out = {}
    for measure in ("mean_absolute_power", "absolute"):
        for w in PAPER_WEIGHTS:
            p = paper_problem(w, measure)
            t0 = time.perf_counter()
            found = []
            for s in range(args.seeds):
                r = minimize(p, "hybrid", seed=s)
                found.append(("hybrid", s, r.f, r.cv, r.x))
            for s in range(4):
                g = minimize(p, "gaot", seed=s, options={"generations": 300})
                r = polish(p, g.x, s)
                found.append(("gaot300+slsqp", s, r.f, r.cv, r.x))
            for s in range(2):
                d = minimize(p, "de", seed=s, budget=20000, options={"pop_size": 60})
                r = polish(p, d.x, s)
                found.append(("de20000+slsqp", s, r.f, r.cv, r.x))
            feas = [f for f in found if f[3] <= 0]
            best = min(feas, key=lambda f: f[2])
            ev = p.evaluate(best[4])
            key = f"{measure}/{w[0]:.1f},{w[1]:.1f}"
            out[key] = {
                "f_star": float(best[2]),
                "time_s": float(ev.time[0]),
                "energy": float(ev.energy[0]),
                "found_by": f"{best[0]} seed {best[1]}",
                "all_f": sorted(float(f[2]) for f in feas),
                "x": np.asarray(best[4]).tolist(),
            }
            print(
                f"{key:28s} f* = {best[2]:.8f} (T = {ev.time[0]:.4f}) by {best[0]} seed "
                f"{best[1]}; spread {min(out[key]['all_f']):.8f}..{max(out[key]['all_f']):.8f}"
                f"  [{time.perf_counter() - t0:.1f} s]",
                flush=True,
            )
    record = {
        "command": f"python benchmarks/reference_optima.py --seeds {args.seeds}",
        "date": datetime.date.today().isoformat(),
        "budgets": "hybrid default; gaot 80 x 300 + slsqp; de pop 60, 20000 evals + slsqp",
        "versions": package_versions(),
        "cases": out,
    }
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(record, fh, indent=2)
            fh.write("\n")


if __name__ == "__main__":
    main()
