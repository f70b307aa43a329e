"""The continuation front's cost and optimality on the Delta pick-and-place and the paper
(issue 24, item 6).

Run: ``python benchmarks/bench_front.py [--quick] [--before-src /work/main/src]
[--configs delta_pick_place.toml paper.toml] [--points 12] [--no-check] [--json PATH]``.

For each config: ``parapath.pareto`` by continuation (the CLI's default, ``--points``
travel times), its process CPU time, evaluations and the first-order optimality of every
point; ``before`` rows run the same front in a subprocess on another source tree
(``--before-src``), ``after`` rows on this one, in the same run. Then (not with
``--no-check``) every point of each front is re-solved at its T by ``hybrid`` from the
guess (seed 1, this tree): a front point must be within 0.05 % of that fixed-T optimum,
or below it. On the Delta that reference is weak: the problem is multimodal (the
keep-out box), and the fixed-T hybrid from the guess ends at a worse local optimum
(11.7 J at T = 1 s against the front's 4.41 J, 2026-12-21), so a negative excess there is
no proof of global optimality (a free-T energy solve with seed 1 reaches 4.27 J at 1 s).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from rich.table import Table

import parapath as pp
from _common import console, load_average, machine, machine_line, parser, run_in_src, write_json

NAME = "bench_front"
ROOT = Path(__file__).resolve().parents[1]
FRONT_TOL = 5e-4  # a front point's energy within 0.05 % of the fixed-T optimum


def front_row(config: str, n_points: int) -> dict:
    """The continuation front of one example (this source tree), as a JSON-ready row."""
    from parapath.config import load_config

    problem, _ = load_config(ROOT / "examples" / config)
    c0, t0 = time.process_time(), time.perf_counter()
    front = pp.pareto(problem, seed=0, n_points=n_points)
    return {
        "config": config,
        "cpu_s": time.process_time() - c0,
        "wall_s": time.perf_counter() - t0,
        "n_evaluations": int(front.n_evaluations),
        "time_s": front.time.tolist(),
        "energy_j": front.energy.tolist(),
        "kkt": [float(k) for k in front.first_order_optimality],
        "x": front.x.tolist(),
    }


def fixed_time_check(row: dict) -> list[float]:
    """Each point's energy over the fixed-T hybrid optimum at its T, minus 1."""
    from parapath.config import load_config
    from parapath.optimizers.front import FixedTime

    problem, _ = load_config(ROOT / "examples" / row["config"])
    e_problem = problem.with_weights((1.0, 0.0))
    out = []
    for t, e in zip(row["time_s"], row["energy_j"], strict=True):
        ref = pp.minimize(FixedTime(e_problem, float(t)), "hybrid", seed=1)
        out.append(float(e / ref.energy - 1.0))
    return out


def table(rows: list[dict]) -> Table:
    t = Table(title="Continuation front (parapath.pareto, default method)")
    for col in ("config", "run", "points", "CPU s", "wall s", "evals", "max KKT", "excess"):
        t.add_column(col, justify="left" if col in ("config", "run") else "right")
    for r in rows:
        if "error" in r:
            t.add_row(r.get("config", "?"), r["run"], *[""] * 5, "error")
            continue
        ex = r.get("excess")
        t.add_row(
            r["config"],
            r["run"],
            str(len(r["time_s"])),
            f"{r['cpu_s']:.1f}",
            f"{r['wall_s']:.1f}",
            str(r["n_evaluations"]),
            f"{max(r['kkt']):.1e}",
            "-" if ex is None else f"{max(ex):.2e}",
        )
    return t


def main() -> None:
    ap = parser(NAME, "The continuation front's cost and optimality (issue 24, item 6).")
    ap.add_argument("--before-src", default=None, help="source tree of the 'before' rows")
    ap.add_argument(
        "--configs", nargs="+", default=["delta_pick_place.toml", "paper.toml"], metavar="TOML"
    )
    ap.add_argument("--points", type=int, default=12)
    ap.add_argument("--no-check", action="store_true")
    args = ap.parse_args()
    n_points = 4 if args.quick else args.points
    con = console()
    load_start = load_average()
    con.print(f"[bold]{NAME}[/]  {machine_line(machine())}")
    rows: list[dict] = []
    for config in args.configs:
        if args.before_src:
            before = run_in_src(args.before_src, NAME, f"front_row({config!r}, {n_points})")
            rows.append({"run": "before", "config": config, **before})
        rows.append({"run": "after", **front_row(config, n_points)})
        con.print(f"  {config}: {[round(r.get('cpu_s', np.nan), 1) for r in rows[-2:]]} CPU-s")
    if not args.no_check:
        for r in rows:
            if "error" not in r:
                r["excess"] = fixed_time_check(r)
    con.print(table(rows))
    ok = all(max(r.get("excess", [0.0])) <= FRONT_TOL for r in rows if r["run"] == "after")
    con.print(f"every 'after' point within {FRONT_TOL:.2%} of its fixed-T optimum: {ok}")
    load_end = load_average()
    con.print(f"load average: start {load_start}, end {load_end}")
    path = write_json(
        args.json, NAME, args, {"rows": rows, "load_average": [load_start, load_end]}
    )
    con.print(f"JSON: {path}")


if __name__ == "__main__":
    main()
