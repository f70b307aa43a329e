"""Sweep scaling: runs per second with 1 and 2 local Dask workers, and the overhead per run.

Run: ``python benchmarks/bench_sweep.py [--quick] [--json PATH]``.

Workload: CaPaMan moves from (0, 0, 170) mm to reachable goals of the energy map's grid
(examples/sweeps/energy_map.toml), hybrid with a budget of 300 evaluations, seed 0:
N = 24 runs (8 with --quick). Measured, each on a fresh output folder:

* ``plain loop``: ``run_task`` on every config in this process (the optimisation and the
  files' contents, no table, no folders): the reference;
* ``sequential``: ``parapath.sweep(..., scheduler="sequential")``: the same plus the run
  folders (staged, manifest) and the table rewrites;
* ``dask, W workers (warm)``: ``parapath.sweep`` against an already running LocalCluster
  (processes, one thread each) whose workers have each done one run: steady-state rate;
* ``dask, W workers (cold)``: ``parapath.sweep(..., workers=W)``, which starts and stops its
  own cluster: what one command costs end to end;
* ``dask no-op``: 200 empty tasks on the warm cluster: the scheduler's own cost per task.

Overhead per run = (wall time - plain loop) / N; the speed-up of 2 workers is bounded by
the two cores this project's machines have (other processes share them: see the load).
"""

from __future__ import annotations

import logging
import tempfile
import time
from pathlib import Path

from rich.table import Table

from _common import console, load_average, machine, machine_line, parser, write_json

NAME = "bench_sweep"
ROOT = Path(__file__).resolve().parents[1]
GOALS = [
    [x, y, 170.0]
    for x in (-30.0, -10.0, 0.0, 10.0, 30.0)
    for y in (-20.0, -10.0, 10.0, 20.0)
    if (x, y) != (0.0, 0.0)
] + [[-10.0, 0.0, 170.0], [10.0, 0.0, 170.0], [-20.0, 10.0, 170.0], [20.0, -10.0, 170.0]]


def sweep_spec(n: int) -> dict:
    return {
        "base": str(ROOT / "examples" / "cartesian.toml"),
        "set": {
            "task.position_start_mm": [0.0, 0.0, 170.0],
            "optimizer.method": "hybrid",
            "optimizer.budget": 300,
            "optimizer.seed": 0,
        },
        "axis": [{"key": "task.position_end_mm", "values": GOALS[:n]}],
    }


def _warm(config: dict) -> str:
    """One run on a worker: imports (scipy, pymoo) and first-call caches, as in the loop."""
    from parapath.studies.sweeps import run_task

    return run_task(config)["row"]["status"]


def _noop(i: int) -> int:
    return i


def main() -> None:
    ap = parser(NAME, __doc__.splitlines()[0])
    args = ap.parse_args()
    n = 8 if args.quick else 24
    import parapath
    from parapath.studies.sweeps import parse_sweep, resolve_runs, run_task

    spec = parse_sweep(sweep_spec(n))
    runs = resolve_runs(spec)
    refused = [r for r in runs if r.error]
    if refused:
        raise SystemExit(f"benchmark goals refused: {refused[0].error}")
    rows: dict[str, dict] = {}

    def record(label: str, seconds: float, workers: int | None) -> None:
        rows[label] = {"wall_s": seconds, "runs_per_s": n / seconds, "workers": workers}

    run_task(runs[0].config)  # warm-up: imports and caches of this process
    t0 = time.perf_counter()
    for r in runs:
        run_task(r.config)
    record("plain loop", time.perf_counter() - t0, None)

    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        t0 = time.perf_counter()
        parapath.sweep(spec, Path(tmp) / "seq", scheduler="sequential", figures=False)
        record("sequential", time.perf_counter() - t0, None)

        from distributed import Client, LocalCluster

        noop_per_task = {}
        for w in (1, 2):
            with (
                LocalCluster(
                    n_workers=w,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=":0",
                    silence_logs=logging.CRITICAL,  # heartbeats cut at shutdown
                ) as cluster,
                Client(cluster) as client,
            ):
                client.run(_warm, runs[0].config)
                t0 = time.perf_counter()
                parapath.sweep(spec, Path(tmp) / f"warm{w}", scheduler=cluster.scheduler_address)
                record(f"dask, {w} worker(s) (warm)", time.perf_counter() - t0, w)
                t0 = time.perf_counter()
                client.gather(client.map(_noop, range(200), pure=False))
                noop_per_task[w] = (time.perf_counter() - t0) / 200
        for w in (1, 2):
            t0 = time.perf_counter()
            parapath.sweep(spec, Path(tmp) / f"cold{w}", workers=w, figures=False)
            record(f"dask, {w} worker(s) (cold)", time.perf_counter() - t0, w)

    loop = rows["plain loop"]["wall_s"]
    for r in rows.values():
        r["overhead_per_run_ms"] = (r["wall_s"] - loop) / n * 1e3
    con = console()
    con.print(machine_line(machine()))
    t = Table(title=f"sweep of {n} CaPaMan optimisations (hybrid, budget 300)")
    for c in ("path", "wall [s]", "runs/s", "overhead per run [ms]"):
        t.add_column(c, justify="left" if c == "path" else "right")
    for label, r in rows.items():
        t.add_row(
            label,
            f"{r['wall_s']:.2f}",
            f"{r['runs_per_s']:.2f}",
            f"{r['overhead_per_run_ms']:.0f}",
        )
    con.print(t)
    for w, s in noop_per_task.items():
        con.print(f"dask no-op task, {w} worker(s): {s * 1e3:.2f} ms per task")
    path = write_json(
        args.json,
        NAME,
        args,
        {
            "n_runs": n,
            "paths": rows,
            "noop_ms_per_task": {str(w): s * 1e3 for w, s in noop_per_task.items()},
            "load_average_after": load_average(),
        },
    )
    con.print(f"wrote {path}")


if __name__ == "__main__":
    main()
