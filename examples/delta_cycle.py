"""The Adept pick-and-place cycle on the Delta robot: out and back, figures per cycle.

Run as ``python examples/delta_cycle.py [BUDGET]`` (evaluations per move; default: the
method's own). It solves ``examples/delta_pick_place.toml`` (pick to place over a keep-out
box) and the way back (start and end swapped), and prints one line per move and the cycle:
time, actuator work, peak torques and cycles per minute. The test suite runs it with a
budget.
"""

import sys
from pathlib import Path

import parapath as pp
from parapath.config import load_config
from parapath.problem import cycle_summary, return_problem

budget = int(sys.argv[1]) if len(sys.argv) > 1 else None
out, cfg = load_config(Path(__file__).with_name("delta_pick_place.toml"))
moves = {"out": out, "back": return_problem(out)}
results = []
for name, problem in moves.items():
    r = pp.minimize(problem, cfg.method, seed=cfg.seed, budget=budget)
    keep_out = r.dense_check.limits["keep_out1"]
    print(
        f"{name}: T = {r.time:.4f} s, E = {r.energy:.4g} {problem.energy_unit}, "
        f"closest to the box {keep_out.worst * 1e3:.4f} mm (margin "
        f"{problem.path.margin * 1e3:g} mm), feasible {r.feasible}"
    )
    results.append(r)
print(cycle_summary(results).line())
