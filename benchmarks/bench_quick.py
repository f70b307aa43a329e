"""The headline speed table in one run (about 2-3 min), as ratios a reader can compare.

Run: ``make bench-quick`` or ``python benchmarks/bench_quick.py [--json PATH] [--seed 0]``.

1. Trajectory evaluations per second (paper problem, N = 101, P = 1000): the numpy kernel
   and the compiled kernel on 1 and on every numba thread (``bench_compiled.py``'s
   measurement, quick repeats).
2. Inverse-dynamics states per second (CaPaMan, 50 000 random states): numpy and compiled.
3. Table 2 solve time: the six weighted cases of ``parapath paper`` (``hybrid``, seed 0,
   compiled kernel, warm), wall and CPU seconds.
4. ``parapath paper`` as a whole process: cold (an empty ``NUMBA_CACHE_DIR``: every kernel
   compiled) and warm (the same cache again, best of two), wall and CPU seconds (user + sys
   of the process and its worker).

The table gives each figure on this machine, the same figure on the reference machine
(:data:`REFERENCE`, named with its date) and their ratio, and the ratios within this run
(compiled / numpy, cold / warm) that do not depend on the machine. The load average is
recorded before and after: on a shared machine compare CPU seconds and the in-run ratios.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from rich.table import Table

from _common import console, load_average, machine, machine_line, parser, si, write_json
from bench_compiled import evals, inverse_dynamics
from parapath.config import PAPER_WEIGHTS, paper_problem
from parapath.optimizers import minimize
from parapath.problem import EnergyMeasure

NAME = "bench_quick"

#: The published headline figures (README, docs/kernels.md) and the machine they came from.
#: Rerun this benchmark on the machine the tests run on before publishing new ones.
REFERENCE: dict[str, Any] = {
    "machine": "AMD EPYC, 2 CPUs at 2.45 GHz, idle (load about 1)",
    "date": "2026-12-16",
    "source": "docs/kernels.md, Numbers (bench_compiled.py, make demo)",
    "values": {
        "evaluations_per_s_numpy": 11.6e3,
        "evaluations_per_s_compiled_1": 79e3,
        "evaluations_per_s_compiled_all": 142e3,
        "inverse_dynamics_states_per_s_numpy": 1.67e6,
        "inverse_dynamics_states_per_s_compiled": 29.9e6,
        "table2_solve_wall_s": None,  # not published before this benchmark
        "paper_warm_wall_s": 7.0,  # before the animation and the interactive figures
        "paper_cold_wall_s": 16.9,
    },
}

PAPER_COMMAND = "from parapath.cli import main; import sys; sys.exit(main(sys.argv[1:]))"


def table2_solve(seed: int) -> dict[str, float]:
    """The six weighted cases of ``parapath paper`` (warm kernels): wall and CPU seconds."""
    problems = [
        paper_problem(w, m)
        for m in (EnergyMeasure.MEAN_ABSOLUTE_POWER, EnergyMeasure.ABSOLUTE)
        for w in PAPER_WEIGHTS
    ]
    problems[0].evaluate(problems[0].x_starts)  # load the compiled kernel
    t0, c0 = time.perf_counter(), time.process_time()
    for p in problems:
        minimize(p, "hybrid", seed=seed)
    return {"wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0}


def paper_process(out: Path, cache: str) -> dict[str, Any]:
    """``parapath paper --quiet`` in a fresh process with ``NUMBA_CACHE_DIR=cache``."""
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    load = load_average()
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-c", PAPER_COMMAND, "paper", "--out", str(out), "--quiet"],
        env=env,
        check=True,
        stdout=subprocess.DEVNULL,
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": wall, "cpu_s": cpu, "load_before": load, "load_after": load_average()}


def main() -> None:
    ap = parser(NAME, "The headline speed table in one run, as ratios.")
    args = ap.parse_args()
    args.quick = True  # the quick repeats of bench_compiled's measurements
    con = console()
    con.print(f"[bold]{NAME}[/]  {machine_line(machine())}")
    rng = np.random.default_rng(args.seed)
    ev = evals(args, rng)
    con.print(f"evaluations/s: {', '.join(f'{k} {si(v)}' for k, v in ev.items())}")
    inv = inverse_dynamics(args, rng)
    con.print(f"inverse dynamics states/s: {', '.join(f'{k} {si(v)}' for k, v in inv.items())}")
    solve = table2_solve(args.seed)
    con.print(f"Table 2 solve: {solve['wall_s']:.2f} s wall, {solve['cpu_s']:.2f} s CPU")
    with tempfile.TemporaryDirectory() as tmp:
        cache = str(Path(tmp) / "numba-cache")
        cold = paper_process(Path(tmp) / "cold", cache)
        con.print(f"parapath paper, cold: {cold['wall_s']:.1f} s wall, {cold['cpu_s']:.1f} s CPU")
        warm_runs = [paper_process(Path(tmp) / f"warm{k}", cache) for k in range(2)]
    warm = min(warm_runs, key=lambda r: r["wall_s"])
    con.print(f"parapath paper, warm: {warm['wall_s']:.1f} s wall, {warm['cpu_s']:.1f} s CPU")
    threads = max(int(k.split("_")[1]) for k in ev if k.startswith("compiled_"))
    values = {
        "evaluations_per_s_numpy": ev["numpy"],
        "evaluations_per_s_compiled_1": ev["compiled_1"],
        "evaluations_per_s_compiled_all": ev[f"compiled_{threads}"],
        "inverse_dynamics_states_per_s_numpy": inv["numpy"],
        "inverse_dynamics_states_per_s_compiled": inv[f"compiled_{threads}"],
        "table2_solve_wall_s": solve["wall_s"],
        "paper_warm_wall_s": warm["wall_s"],
        "paper_cold_wall_s": cold["wall_s"],
    }
    in_run = {
        "compiled_1 / numpy evaluations": ev["compiled_1"] / ev["numpy"],
        f"compiled_{threads} / compiled_1 evaluations": ev[f"compiled_{threads}"]
        / ev["compiled_1"],
        "compiled / numpy inverse dynamics": inv[f"compiled_{threads}"] / inv["numpy"],
        "paper warm / Table 2 solve (wall)": warm["wall_s"] / solve["wall_s"],
        "paper cold / warm (wall)": cold["wall_s"] / warm["wall_s"],
        "paper cold - warm (CPU s)": cold["cpu_s"] - warm["cpu_s"],
    }
    ref = REFERENCE["values"]
    tab = Table(title=f"{NAME}: this machine against {REFERENCE['machine']}, {REFERENCE['date']}")
    for col in ("figure", "this machine", "reference", "ratio (this / reference)"):
        tab.add_column(col, justify="left" if col == "figure" else "right")
    for key, value in values.items():
        r = ref.get(key)
        shown = f"{value:.2f} s" if key.endswith("_s") else si(value)
        ref_shown = "-" if r is None else (f"{r:.2f} s" if key.endswith("_s") else si(r))
        tab.add_row(key, shown, ref_shown, "-" if r is None else f"{value / r:.2f}")
    con.print(tab)
    tab = Table(title="ratios within this run (independent of the machine's speed)")
    tab.add_column("ratio")
    tab.add_column("value", justify="right")
    for key, value in in_run.items():
        tab.add_row(key, f"{value:.2f}")
    con.print(tab)
    path = write_json(
        args.json,
        NAME,
        args,
        {
            "values": values,
            "ratios_in_run": in_run,
            "reference": REFERENCE,
            "ratios_to_reference": {
                k: (v / ref[k] if ref.get(k) else None) for k, v in values.items()
            },
            "evaluations_per_s": ev,
            "inverse_dynamics_states_per_s": inv,
            "table2_solve": solve,
            "paper_cold": cold,
            "paper_warm": warm_runs,
        },
    )
    con.print(f"wrote {path}")


if __name__ == "__main__":
    main()
