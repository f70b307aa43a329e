"""Solve time and optimality against resolution (issue 24, items 3, 4 and 6).

Run: ``python benchmarks/bench_resolution_solve.py [--quick] [--n-ctrl 8 16 32 50 100]
[--before-src /work/main/src] [--cap-s 300] [--no-pareto] [--json PATH]``.

Tables, all in one run on one machine (its line and the load average are printed):

* **resolution**: the default ``hybrid`` on ``examples/paper.toml`` and
  ``examples/torque_limits.toml`` at each n_ctrl (the grid follows: 25 samples per span):
  wall and CPU time, evaluations, f, first-order optimality (``Result.first_order_optimality``)
  and how the run ended. ``before`` rows run the same solve in a subprocess on another source
  tree (``--before-src``, e.g. main's), ``after`` rows on this one; ``ladder`` rows are one
  ``minimize(..., options={"refine": [...]})`` from n_ctrl 8, each level started from the
  coarser optimum carried over (knot insertion, or the least-squares projection where the
  spaces are not nested), with f per level (must not rise).
* **Table 2**: the paper's three cases (mean_absolute_power, the three weightings), total wall.
* **front** (not with ``--no-pareto``): ``parapath.pareto`` by continuation and by NSGA-II
  (60 x 80) on ``examples/paper.toml``, CPU time of each, and every continuation point
  re-solved at its fixed T by ``hybrid`` from the guess (seed 1): the front's energy must be
  within 0.05 % of that fixed-T optimum, or below it.

A solve is stopped after ``--cap-s`` seconds of wall time (a callback): its row says
"capped".
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from rich.table import Table

import parapath as pp
from _common import console, load_average, machine, machine_line, parser, write_json

NAME = "bench_resolution_solve"
ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ("paper.toml", "torque_limits.toml")
FRONT_TOL = 5e-4  # a front point's energy within 0.05 % of the fixed-T optimum


def solve_row(config: str, n_ctrl: int, cap_s: float, refine: list[int] | None = None) -> dict:
    """One default hybrid solve (this source tree), as a JSON-ready row."""
    from parapath.config import load_config

    problem, _ = load_config(ROOT / "examples" / config)
    problem = dataclasses.replace(problem, n_ctrl=n_ctrl, n_samples=None)
    t0, c0 = time.perf_counter(), time.process_time()
    opts = {"refine": refine} if refine else None
    r = pp.minimize(
        problem,
        "hybrid",
        seed=0,
        callback=lambda info: time.perf_counter() - t0 > cap_s,
        options=opts,
    )
    row = {
        "config": config,
        "n_ctrl": n_ctrl,
        "n_samples": int(problem.n_grid),
        "n_var": int(problem.n_var),
        "wall_s": time.perf_counter() - t0,
        "cpu_s": time.process_time() - c0,
        "n_evaluations": int(r.n_evaluations),
        "f": float(r.f),
        "kkt": r.first_order_optimality,
        "capped": bool(r.stopped_early),
        "message": r.message,
    }
    if refine:
        row["levels"] = r.settings.get("refinement", {}).get("levels", [])
    return row


def before_row(src: str, config: str, n_ctrl: int, cap_s: float) -> dict:
    """The same solve on another source tree, in a subprocess (same machine, same run)."""
    code = (
        f"import json, sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
        "import bench_resolution_solve as b; "
        f"print(json.dumps(b.solve_row({config!r}, {n_ctrl}, {cap_s})))"
    )
    env = dict(os.environ, PYTHONPATH=src)
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=False
    )
    if out.returncode != 0:
        return {"config": config, "n_ctrl": n_ctrl, "error": out.stderr.strip()[-400:]}
    return json.loads(out.stdout.strip().splitlines()[-1])


def _end(row: dict) -> str:
    if "error" in row:
        return "error"
    if row["capped"]:
        return f"capped at {row['wall_s']:.0f} s"
    msg = row["message"]
    return msg.split("(SLSQP")[0].strip("; ")[:70]


def resolution_table(rows: list[dict]) -> Table:
    t = Table(title="Default hybrid against resolution (n_ctrl; N = 25 samples per span)")
    for col in ("config", "run", "n_ctrl", "N", "vars", "wall s", "CPU s", "evals", "f", "KKT"):
        t.add_column(col, justify="left" if col in ("config", "run") else "right")
    t.add_column("end", justify="left")
    for r in rows:
        if "error" in r:
            t.add_row(r["config"], r["run"], str(r["n_ctrl"]), *[""] * 7, "error")
            continue
        kkt = "-" if r["kkt"] is None else f"{r['kkt']:.1e}"
        t.add_row(
            r["config"],
            r["run"],
            str(r["n_ctrl"]),
            str(r["n_samples"]),
            str(r["n_var"]),
            f"{r['wall_s']:.2f}",
            f"{r['cpu_s']:.2f}",
            str(r["n_evaluations"]),
            f"{r['f']:.7f}",
            kkt,
            _end(r),
        )
    return t


def table2(cap_s: float) -> dict:
    from parapath.config import PAPER_WEIGHTS, paper_problem

    out = []
    t0, c0 = time.perf_counter(), time.process_time()
    for w in PAPER_WEIGHTS:
        r = pp.minimize(paper_problem(w), "hybrid", seed=0)
        out.append(
            {
                "weights": w,
                "f": r.f,
                "T": r.time,
                "kkt": r.first_order_optimality,
                "wall_s": r.wall_time,
                "message": r.message,
            }
        )
    return {"cases": out, "wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0}


def front_check() -> dict:
    """Continuation against NSGA-II (CPU), and each continuation point re-solved at its T."""
    from parapath.config import load_config
    from parapath.optimizers.front import FixedTime

    problem, _ = load_config(ROOT / "examples" / "paper.toml")
    c0 = time.process_time()
    cont = pp.pareto(problem, seed=0)
    cpu_cont = time.process_time() - c0
    c0 = time.process_time()
    nsga = pp.pareto(problem, method="nsga2", seed=0)
    cpu_nsga = time.process_time() - c0
    e_problem = problem.with_weights((1.0, 0.0))
    points = []
    for t, e, k in zip(cont.time, cont.energy, cont.first_order_optimality, strict=True):
        ref = pp.minimize(FixedTime(e_problem, float(t)), "hybrid", seed=1)
        points.append(
            {
                "T": float(t),
                "E": float(e),
                "kkt": float(k),
                "E_fixed_T": float(ref.energy),
                "excess": float(e / ref.energy - 1.0),
            }
        )
    nsga_excess = []
    for t, e in zip(nsga.time, nsga.energy, strict=True):
        # NSGA-II points against the continuation front's piecewise-linear interpolation
        if cont.time[0] <= t <= cont.time[-1]:
            nsga_excess.append(float(e / np.interp(t, cont.time, cont.energy) - 1.0))
    return {
        "continuation": {"cpu_s": cpu_cont, "n_evaluations": cont.n_evaluations, "points": points},
        "nsga2": {
            "cpu_s": cpu_nsga,
            "n_evaluations": nsga.n_evaluations,
            "n_points": len(nsga.energy),
            "excess_over_continuation": nsga_excess,
        },
        "pass": all(p["excess"] <= FRONT_TOL for p in points) and cpu_cont < cpu_nsga,
    }


def main() -> None:
    ap = parser(NAME, "Solve time and optimality against resolution (issue 24).")
    ap.add_argument("--n-ctrl", type=int, nargs="+", default=[8, 16, 32, 50, 100])
    ap.add_argument("--before-src", default=None, help="source tree of the 'before' rows")
    ap.add_argument("--cap-s", type=float, default=300.0, help="wall-time cap per solve")
    ap.add_argument("--no-pareto", action="store_true")
    ap.add_argument("--no-ladder", action="store_true")
    args = ap.parse_args()
    ns = [8, 16] if args.quick else args.n_ctrl
    con = console()
    load_start = load_average()
    con.print(f"[bold]{NAME}[/]  {machine_line(machine())}")
    rows: list[dict] = []
    for config in CONFIGS:
        for n in ns:
            if args.before_src:
                rows.append(
                    {"run": "before", **before_row(args.before_src, config, n, args.cap_s)}
                )
            rows.append({"run": "after", **solve_row(config, n, args.cap_s)})
            con.print(f"  {config} n_ctrl {n}: {[_end(r) for r in rows[-2:]]}", markup=False)
        if not args.no_ladder and len(ns) > 1:
            lad = solve_row(config, ns[0], args.cap_s * len(ns), refine=ns[1:])
            for lv in lad["levels"]:
                con.print(
                    f"  ladder {config} n_ctrl {lv['n_ctrl']}: f {lv['f']:.7f}, KKT "
                    f"{lv['first_order_optimality']}, evaluations so far {lv['n_evaluations']}",
                    markup=False,
                )
            rows.append({"run": f"ladder {ns[0]}->{ns[-1]}", **lad})
    con.print(resolution_table(rows))
    t2 = table2(args.cap_s)
    con.print(f"Table 2 (three cases): {t2['wall_s']:.2f} s wall, {t2['cpu_s']:.2f} s CPU")
    front = None
    if not args.no_pareto:
        front = front_check()
        c, n = front["continuation"], front["nsga2"]
        worst = max(p["excess"] for p in c["points"])
        con.print(
            f"front: continuation {c['cpu_s']:.1f} CPU-s ({c['n_evaluations']} evaluations, "
            f"{len(c['points'])} points, worst excess over the fixed-T optimum {worst:.2e}); "
            f"NSGA-II {n['cpu_s']:.1f} CPU-s ({n['n_evaluations']} evaluations); "
            f"NSGA-II points above the continuation front by up to "
            f"{max(n['excess_over_continuation'], default=float('nan')):.2%}; "
            f"[bold]{'PASS' if front['pass'] else 'MISS'}[/]"
        )
    load_end = load_average()
    con.print(f"load average: start {load_start}, end {load_end}")
    path = write_json(
        args.json,
        NAME,
        args,
        {"rows": rows, "table2": t2, "front": front, "load_average": [load_start, load_end]},
    )
    con.print(f"JSON: {path}")


if __name__ == "__main__":
    main()
