"""Trajectory evaluations per second of ``TrajectoryProblem.evaluate``, and where the time goes.

Run: ``python benchmarks/bench_problem.py [--quick] [--json PATH] [--seed 0]``.

One evaluation = one design vector: spline sampling at N instants, kinematics, inverse
dynamics, the energy quadrature and every constraint group (``evaluate`` with its defaults).
Grid: N in {51, 101, 201} samples (``paper_problem(n_samples=N)``, mean absolute power,
weights (0.8, 0.2)) and populations 1, 100 and 1000. Target: >= 20000 evaluations/s at
N = 101, population 1000. Then a cProfile of ``evaluate`` at N = 101, population 1000: the
top 15 functions by cumulative time (single-threaded: cProfile sees one thread only).

Population: the guess design perturbed by N(0, 0.05 rad) on the control points and a travel
time uniform in [T_min, T_max], clipped to the bounds (like an optimizer's population).
"""

from __future__ import annotations

import cProfile
import io
import pstats
from pathlib import Path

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
from parapath.config import paper_problem
from parapath.core import chunks as _chunks

NAME = "bench_problem"
TARGET = 20_000.0  # evaluations/s at N = 101, pop 1000
SAMPLES = (51, 101, 201)
POPS = (1, 100, 1000)
TOP = 15


def population(problem, rng: np.random.Generator, size: int) -> np.ndarray:
    x = np.repeat(problem.x_guess[None, :], size, axis=0)
    x[:, :-1] += rng.normal(0.0, 0.05, (size, problem.n_var - 1))
    x[:, -1] = rng.uniform(problem.limits.time_min, problem.limits.time_max, size)
    return np.clip(x, problem.lower, problem.upper)


def _where(func: tuple[str, int, str]) -> str:
    file, line, name = func
    if file == "~":  # built-in
        return name
    parts = Path(file).parts
    for anchor in ("parapath", "numpy", "scipy"):
        if anchor in parts:
            i = len(parts) - 1 - parts[::-1].index(anchor)
            return f"{'/'.join(parts[i:])}:{line}({name})"
    return f"{Path(file).name}:{line}({name})"


def profile(problem, x: np.ndarray, calls: int) -> tuple[list[dict], float, str]:
    """cProfile of ``calls`` evaluations; top functions by cumulative time (per call).

    cProfile sees only the calling thread, so the kernel's chunks run in this thread here
    (``_chunks._threads`` patched to 1 for the profile only); otherwise the kernel would
    show up as lock waits of the thread pool.
    """

    saved = _chunks._threads
    _chunks._threads = lambda: 1
    try:
        problem.evaluate(x)  # warm-up
        prof = cProfile.Profile()
        prof.enable()
        for _ in range(calls):
            problem.evaluate(x)
        prof.disable()
    finally:
        _chunks._threads = saved
    st = pstats.Stats(prof)
    total = st.total_tt / calls
    top = []
    for func, (cc, nc, tt, ct, _callers) in sorted(
        st.stats.items(), key=lambda kv: kv[1][3], reverse=True
    )[:TOP]:
        top.append(
            {
                "function": _where(func),
                "ncalls_per_evaluate": nc / calls,
                "primitive_calls_per_evaluate": cc / calls,
                "tottime_ms": tt / calls * 1e3,
                "cumtime_ms": ct / calls * 1e3,
                "cumtime_fraction": ct / st.total_tt if st.total_tt else None,
            }
        )
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("cumulative").print_stats(TOP)
    return top, total, buf.getvalue()


def main() -> None:
    ap = parser(NAME, "TrajectoryProblem.evaluate throughput and profile.")
    args = ap.parse_args()
    repeat, min_time = (3, 0.05) if args.quick else (5, 0.2)
    rng = np.random.default_rng(args.seed)
    con = console()
    load_start = load_average()
    con.print(f"[bold]{NAME}[/]  {machine_line(machine())}")

    rows = []
    problems = {}
    for n in SAMPLES:
        problem = paper_problem((0.8, 0.2), n_samples=n)
        problems[n] = problem
        for pop in POPS:
            x = population(problem, rng, pop)
            feasible = float(problem.evaluate(x).feasible.mean())
            t = time_call(lambda p=problem, x=x: p.evaluate(x), repeat=repeat, min_time=min_time)
            row = {
                "n_samples": n,
                "population": pop,
                "feasible_fraction": feasible,
                **t,
                "rate_best": pop / t["best_s"],
                "rate_median": pop / t["median_s"],
                "states_per_s_best": pop * n / t["best_s"],
            }
            if n == 101 and pop == 1000:
                row["target"] = TARGET
                row["verdict"] = verdict(row["rate_best"], TARGET)
            rows.append(row)

    table = Table(title="problem.evaluate: trajectory evaluations per second (best / median)")
    for col in (
        "N samples",
        "population",
        "time/call best",
        "time/call median",
        "evals/s best",
        "evals/s median",
        "states/s best",
        "feasible",
        "target",
    ):
        table.add_column(col, justify="right")
    for r in rows:
        tgt = f">= {si(r['target'])}/s {r['verdict']}" if "target" in r else ""
        table.add_row(
            str(r["n_samples"]),
            str(r["population"]),
            f"{r['best_s'] * 1e3:.3f} ms",
            f"{r['median_s'] * 1e3:.3f} ms",
            si(r["rate_best"]),
            si(r["rate_median"]),
            si(r["states_per_s_best"]),
            f"{r['feasible_fraction']:.0%}",
            tgt,
        )
    con.print(table)
    head = next(r for r in rows if "target" in r)
    con.print(
        f"Target: N = 101, population 1000 >= {si(TARGET)} evaluations/s: "
        f"{si(head['rate_best'])}/s -> [bold]{head['verdict']}[/]"
    )

    calls = 3 if args.quick else 10
    x = population(problems[101], np.random.default_rng(args.seed), 1000)
    top, total, text = profile(problems[101], x, calls)
    ptable = Table(
        title=(
            f"Where the time goes: cProfile of evaluate, N = 101, population 1000 "
            f"({calls} calls, single-threaded so that cProfile sees the kernel; "
            f"{total * 1e3:.1f} ms per call under the profiler)"
        )
    )
    for col in ("#", "function", "calls/eval", "tottime ms", "cumtime ms", "cum %"):
        ptable.add_column(col, justify="left" if col == "function" else "right")
    for i, r in enumerate(top, 1):
        ptable.add_row(
            str(i),
            r["function"],
            f"{r['ncalls_per_evaluate']:g}",
            f"{r['tottime_ms']:.2f}",
            f"{r['cumtime_ms']:.2f}",
            f"{100 * r['cumtime_fraction']:.1f}",
        )
    con.print(ptable)

    path = write_json(
        args.json,
        NAME,
        args,
        {
            "unit": "trajectory evaluations per second (one design vector = one evaluation)",
            "problem": "paper_problem((0.8, 0.2), 'mean_absolute_power', n_samples=N)",
            "population": "x_guess + N(0, 0.05 rad) on control points, T ~ U(T_min, T_max)",
            "timing": f"timeit-style: autoranged loops >= {min_time} s, {repeat} repeats",
            "load_average_at_start": load_start,
            "target": {
                "what": "N = 101, population 1000",
                "evaluations_per_s": TARGET,
                "measured_best": head["rate_best"],
                "verdict": head["verdict"],
            },
            "results": rows,
            "profile": {
                "what": f"cProfile of {calls} x evaluate at N = 101, population 1000",
                "threads": "1 (cProfile sees only the calling thread; _chunks._threads patched)",
                "seconds_per_call_under_profiler": total,
                "top_by_cumulative_time": top,
                "pstats_text": text,
            },
        },
    )
    con.print(f"JSON: {path}")


if __name__ == "__main__":
    main()
