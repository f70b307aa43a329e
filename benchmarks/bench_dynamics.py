"""Inverse-dynamics throughput: states per second (kinematics included), 1 vs 2 threads.

Run: ``python benchmarks/bench_dynamics.py [--quick] [--json PATH] [--seed 0]``.

Each thread count runs in its own subprocess with ``PARAPATH_THREADS`` set before parapath
is imported (the kernel's pool size is fixed at first use). Rows:

* ``inverse_dynamics``: the public API (input checks, (..., 3) layout, NaN masking);
* ``kernel``: ``robots.capaman._kernel.motion_chunk(..., mass=...)`` through ``run_chunked`` on
  leg-first (3, M) inputs, the path ``TrajectoryProblem.evaluate`` uses.

Target: >= 2e6 states/s for ``inverse_dynamics`` at 1e5 (default thread count). The thread
counts alternate over two rounds (one with --quick) and each row keeps its best. Batches
below the kernel's chunk size (8192) run in one chunk, so threads only matter at 1e5.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np
from rich.table import Table

from _common import (
    console,
    load_average,
    machine,
    machine_line,
    parser,
    si,
    time_call,
    verdict,
    write_json,
)

NAME = "bench_dynamics"
TARGET = 2e6  # states/s at 1e5
TARGET_BATCH = 100_000
BATCHES = (1_000, 100_000)
THREADS = (1, 2)


def worker(seed: int, repeat: int, min_time: float) -> list[dict]:
    """Time both paths at every batch size in this process (threads set by the env)."""
    from parapath.core import chunks
    from parapath.robots.capaman import _kernel
    from parapath.robots.capaman.dynamics import inverse_dynamics
    from parapath.robots.capaman.model import default_robot

    robot = default_robot()
    geo = robot.geometry
    c = _kernel.geometry_constants(geo)
    mc = _kernel.mass_constants(robot)
    rng = np.random.default_rng(seed)
    rows = []
    for n in BATCHES:
        a = rng.uniform(geo.alpha_min, geo.alpha_max, (n, 3))
        ad = rng.normal(0.0, 1.0, (n, 3))
        add = rng.normal(0.0, 5.0, (n, 3))
        lf = [chunks.to_leg_first(x) for x in (a, ad, add)]
        valid = float(inverse_dynamics(robot, a, ad, add).valid.mean())
        paths = (
            ("inverse_dynamics", lambda a=a, ad=ad, add=add: inverse_dynamics(robot, a, ad, add)),
            (
                "kernel (motion_chunk + mass)",
                lambda lf=lf: chunks.run_chunked(
                    lambda u, v, w: _kernel.motion_chunk(c, u, v, w, mass=mc), *lf
                ),
            ),
        )
        for label, fn in paths:
            t = time_call(fn, repeat=repeat, min_time=min_time)
            rows.append(
                {
                    "path": label,
                    "batch": n,
                    "threads": chunks._threads(),
                    "valid_fraction": valid,
                    **t,
                    "rate_best": n / t["best_s"],
                    "rate_median": n / t["median_s"],
                }
            )
    return rows


def run_subprocess(threads: int, args) -> list[dict]:
    env = dict(os.environ, PARAPATH_THREADS=str(threads))
    cmd = [sys.executable, __file__, "--worker", "--seed", str(args.seed)]
    if args.quick:
        cmd.append("--quick")
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = parser(NAME, "Inverse-dynamics throughput (states per second), 1 vs 2 threads.")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    repeat, min_time = (3, 0.05) if args.quick else (5, 0.2)
    if args.worker:
        print(json.dumps(worker(args.seed, repeat, min_time)))
        return

    con = console()
    load_start = load_average()
    con.print(f"[bold]{NAME}[/]  {machine_line(machine())}")
    from parapath.core import chunks

    default_threads = chunks._threads()
    # Alternate the thread counts over rounds (1, 2, 1, 2, ...) so that a change in the load
    # of a shared machine does not favour one of them; keep each row's best round.
    rounds = 1 if args.quick else 2
    all_rows = []
    for k in range(rounds):
        for th in THREADS:
            all_rows.extend(dict(r, round=k) for r in run_subprocess(th, args))
    by: dict[tuple, dict] = {}
    for r in all_rows:
        key = (r["path"], r["batch"], r["threads"])
        if key not in by or r["rate_best"] > by[key]["rate_best"]:
            by[key] = r
    rows = list(by.values())
    for r in rows:
        one = by.get((r["path"], r["batch"], 1))
        r["speedup_vs_1_thread"] = r["rate_best"] / one["rate_best"] if one else None
        if r["path"] == "inverse_dynamics" and r["batch"] == TARGET_BATCH:
            r["target"] = TARGET
            r["verdict"] = verdict(r["rate_best"], TARGET)

    table = Table(title="Inverse dynamics (kinematics included): states per second")
    for col in (
        "path",
        "batch",
        "threads",
        "time/call best",
        "time/call median",
        "states/s best",
        "states/s median",
        "vs 1 thread",
        "target",
    ):
        table.add_column(col, justify="left" if col == "path" else "right")
    for r in sorted(
        rows, key=lambda r: (r["path"] != "inverse_dynamics", r["batch"], r["threads"])
    ):
        tgt = f">= {si(r['target'])}/s {r['verdict']}" if "target" in r else ""
        table.add_row(
            r["path"],
            f"{r['batch']:g}",
            str(r["threads"]),
            f"{r['best_s'] * 1e3:.3f} ms",
            f"{r['median_s'] * 1e3:.3f} ms",
            si(r["rate_best"]),
            si(r["rate_median"]),
            f"{r['speedup_vs_1_thread']:.2f}x",
            tgt,
        )
    con.print(table)
    head = by[("inverse_dynamics", TARGET_BATCH, default_threads)]
    con.print(
        f"Target: inverse_dynamics at 1e5 with the default {default_threads} thread(s) >= "
        f"{si(TARGET)} states/s: {si(head['rate_best'])}/s -> [bold]{head['verdict']}[/]"
    )
    path = write_json(
        args.json,
        NAME,
        args,
        {
            "unit": "states per second (one state = alpha, alpha_dot, alpha_ddot of 3 cranks)",
            "inputs": "alpha ~ U(alpha_min, alpha_max), alpha_dot ~ N(0, 1), alpha_ddot ~ N(0, 5)",
            "timing": f"timeit-style: autoranged loops >= {min_time} s, {repeat} repeats",
            "threads": "PARAPATH_THREADS set in a subprocess before import",
            "rounds": f"{rounds} alternating round(s) of subprocesses; results = best round",
            "load_average_at_start": load_start,
            "target": {
                "what": "inverse_dynamics at batch 1e5, default thread count",
                "default_threads": default_threads,
                "states_per_s": TARGET,
                "measured_best": head["rate_best"],
                "verdict": head["verdict"],
            },
            "results": rows,
            "all_rounds": all_rows,
        },
    )
    con.print(f"JSON: {path}")


if __name__ == "__main__":
    main()
