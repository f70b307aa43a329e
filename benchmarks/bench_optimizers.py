"""Every optimizer on the three paper cases over several seeds, in one process and one table.

Run: ``python benchmarks/bench_optimizers.py [--seeds 10] [--quick] [--json PATH]``.

Methods: ``hybrid`` (default settings), ``gaot`` at its paper preset (population 80,
100 generations), and pymoo's ``ga``, ``de`` and ``cmaes`` at their defaults (no budget:
pymoo's default termination). A safety cap of ``--cap`` evaluations (default 30000) stops a
run through the callback, so pymoo's own termination is kept below it; runs that hit the
cap are counted in the ``capped`` column. ``--quick`` uses 2 seeds and skips the slow
methods (ga, de, cmaes).

Cases: energy measure ``mean_absolute_power`` with the three weightings of PAPER_WEIGHTS;
f* from ``tests/reference_optima.json``. Per method and case: median and worst
(f - f*) / f* in %, success rate (feasible and within 0.1 % of f*), median evaluations and
wall time of the whole run, median evaluations and wall time to reach 0.1 % of f* (first
history record whose best feasible f <= f* (1 + 1e-3); unreached runs count as infinite,
"not reached" when the median is), and pymoo GA's median evaluations over this method's.
Wall time is ``Result.wall_time``; the time of each history record is taken by the
callback. Imports and caches are warmed up by one throwaway run per method first.
"""

from __future__ import annotations

import json
import math
import statistics
import time
from pathlib import Path

import numpy as np
from rich.table import Table

from _common import console, load_average, machine, machine_line, parser, si, write_json
from parapath.config import PAPER_WEIGHTS, paper_problem
from parapath.optimizers import minimize

NAME = "bench_optimizers"
METHODS = ("hybrid", "gaot", "ga", "de", "cmaes")
SLOW = ("ga", "de", "cmaes")
MEASURE = "mean_absolute_power"
TOL = 1e-3  # success: f <= f* (1 + TOL)
HYBRID_TIME_TARGET = 1.0  # s, three cases together (median over seeds)
GA_RATIO_TARGET = 10.0  # hybrid needs >= 10x fewer evaluations than GA
REFERENCE = Path(__file__).resolve().parents[1] / "tests" / "reference_optima.json"


def case_key(w: tuple[float, float]) -> str:
    return f"{MEASURE}/{w[0]:.1f},{w[1]:.1f}"


def run_one(problem, method: str, seed: int, f_star: float, cap: int) -> dict:
    """One run; the callback timestamps every history record and applies the cap."""
    stamps: list[float] = []

    def callback(info) -> bool:
        stamps.append(time.perf_counter())
        return info.n_evaluations >= cap

    t0 = time.perf_counter()
    r = minimize(problem, method, seed=seed, callback=callback)
    outer = time.perf_counter() - t0
    h = r.history
    threshold = f_star * (1.0 + TOL)
    reached = np.flatnonzero((h.best_f <= threshold) & (h.best_violation <= 0.0))
    feasible = r.cv <= 0.0
    ok = bool(feasible and r.f <= threshold)
    evals_to, time_to, how = math.inf, math.inf, "not reached"
    if reached.size and len(stamps) == len(h.best_f):
        i = int(reached[0])
        evals_to, time_to, how = int(h.n_evaluations[i]), stamps[i] - t0, "history"
    elif ok:  # the final design (e.g. SLSQP's last step) is the first within tolerance
        evals_to, time_to, how = r.n_evaluations, r.wall_time, "final result"
    return {
        "method": method,
        "seed": seed,
        "f": r.f,
        "cv": r.cv,
        "feasible": bool(feasible),
        "rel_error_pct": 100.0 * (r.f - f_star) / f_star,
        "success": ok,
        "n_evaluations": r.n_evaluations,
        "wall_time_s": r.wall_time,
        "outer_time_s": outer,
        "evals_to_tol": evals_to,
        "time_to_tol_s": time_to,
        "reached_by": how,
        "capped": bool(r.stopped_early and r.n_evaluations >= cap),
        "message": r.message,
        "n_records": len(h.best_f),
    }


def _median(values: list[float]) -> float:
    return statistics.median(values) if values else math.nan


def summarise(runs: list[dict], ga_evals: float | None) -> dict:
    rel = [r["rel_error_pct"] for r in runs]
    evals = [r["n_evaluations"] for r in runs]
    med_evals = _median(evals)
    return {
        "n_runs": len(runs),
        "median_rel_error_pct": _median(rel),
        "worst_rel_error_pct": max(rel),
        "success_rate": sum(r["success"] for r in runs) / len(runs),
        "n_infeasible": sum(not r["feasible"] for r in runs),
        "median_evaluations": med_evals,
        "median_wall_time_s": _median([r["wall_time_s"] for r in runs]),
        "median_evals_to_tol": _median([r["evals_to_tol"] for r in runs]),
        "median_time_to_tol_s": _median([r["time_to_tol_s"] for r in runs]),
        "n_reached": sum(math.isfinite(r["evals_to_tol"]) for r in runs),
        "ga_evals_over_evals": (ga_evals / med_evals) if ga_evals else None,
        "n_capped": sum(r["capped"] for r in runs),
    }


def _fmt_inf(x: float, fmt: str) -> str:
    return "not reached" if not math.isfinite(x) else format(x, fmt)


def _json_ready(obj):
    """inf -> None (JSON has no infinity); 'not reached' is explicit in the tables."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _json_ready(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_json_ready(v) for v in obj]
    return obj


def main() -> None:
    ap = parser(NAME, "Optimizers on the three paper cases over several seeds.")
    ap.add_argument("--seeds", type=int, default=None, help="seeds 0..N-1 (default 10; quick 2)")
    ap.add_argument("--cap", type=int, default=30_000, help="safety cap on evaluations per run")
    ap.add_argument("--methods", nargs="+", choices=METHODS, default=None)
    args = ap.parse_args()
    n_seeds = args.seeds if args.seeds is not None else (2 if args.quick else 10)
    methods = list(args.methods or [m for m in METHODS if not (args.quick and m in SLOW)])
    seeds = list(range(args.seed, args.seed + n_seeds))
    con = console()
    load_start = load_average()
    con.print(f"[bold]{NAME}[/]  {machine_line(machine())}")
    con.print(f"methods {methods}, seeds {seeds}, cap {args.cap} evaluations per run")

    ref = json.loads(REFERENCE.read_text())["cases"]
    cases = {case_key(w): paper_problem(w, MEASURE) for w in PAPER_WEIGHTS}
    f_star = {k: float(ref[k]["f_star"]) for k in cases}

    # Warm-up: imports (pymoo algorithms, cma), kernel caches, thread pool.
    t = time.perf_counter()
    first = next(iter(cases.values()))
    for m in methods:
        minimize(first, m, seed=12345, budget=300)
    con.print(
        f"warm-up (one throwaway run per method, budget 300): {time.perf_counter() - t:.1f} s"
    )

    runs: dict[tuple[str, str], list[dict]] = {(m, k): [] for m in methods for k in cases}
    t_start = time.perf_counter()
    for key, problem in cases.items():
        for s in seeds:  # methods interleaved per seed: load changes hit every method alike
            for m in methods:
                runs[(m, key)].append(run_one(problem, m, s, f_star[key], args.cap))
            done = [r for v in runs.values() for r in v]
            con.print(
                f"  {key} seed {s}: "
                + ", ".join(f"{m} {runs[(m, key)][-1]['wall_time_s']:.2f}s" for m in methods)
                + f"  (total {time.perf_counter() - t_start:.0f} s, {len(done)} runs)"
            )
    total_time = time.perf_counter() - t_start

    summary: dict[tuple[str, str], dict] = {}
    for key in cases:
        ga = _median([r["n_evaluations"] for r in runs[("ga", key)]]) if "ga" in methods else None
        for m in methods:
            summary[(m, key)] = summarise(runs[(m, key)], ga)

    table = Table(
        title=(
            f"Optimizers on the paper cases ({MEASURE}), {n_seeds} seeds each: "
            f"f relative to f*, success within {100 * TOL:g} %"
        )
    )
    for col in (
        "method",
        "case w1,w2",
        "median Δf %",
        "worst Δf %",
        "success",
        "median evals",
        "median wall s",
        "evals to 0.1%",
        "time to 0.1% s",
        "GA evals / evals",
        "capped",
    ):
        table.add_column(col, justify="left" if col in ("method", "case w1,w2") else "right")
    for m in methods:
        for key in cases:
            s = summary[(m, key)]
            ratio = s["ga_evals_over_evals"]
            infeas = f" ({s['n_infeasible']} infeas.)" if s["n_infeasible"] else ""
            table.add_row(
                m,
                key.split("/")[1],
                f"{s['median_rel_error_pct']:.4f}",
                f"{s['worst_rel_error_pct']:.4f}",
                f"{s['success_rate']:.0%}{infeas}",
                f"{s['median_evaluations']:.0f}",
                f"{s['median_wall_time_s']:.2f}",
                _fmt_inf(s["median_evals_to_tol"], ".0f"),
                _fmt_inf(s["median_time_to_tol_s"], ".2f"),
                "n/a (GA not run)" if ratio is None else f"{ratio:.1f}x",
                f"{s['n_capped']}/{s['n_runs']}",
            )
        table.add_section()
    con.print(table)

    # Summary: hybrid over the three cases, per seed, then the median over seeds.
    headline: dict = {}
    if "hybrid" in methods:
        per_seed_time = [
            sum(runs[("hybrid", k)][i]["wall_time_s"] for k in cases) for i in range(n_seeds)
        ]
        per_seed_evals = [
            sum(runs[("hybrid", k)][i]["n_evaluations"] for k in cases) for i in range(n_seeds)
        ]
        t_med = statistics.median(per_seed_time)
        headline = {
            "hybrid_total_wall_time_three_cases_median_s": t_med,
            "hybrid_total_wall_time_per_seed_s": per_seed_time,
            "wall_time_target_s": HYBRID_TIME_TARGET,
            "wall_time_verdict": "PASS" if t_med <= HYBRID_TIME_TARGET else "MISS",
            "hybrid_total_evaluations_three_cases_median": statistics.median(per_seed_evals),
            "hybrid_success_rate_all_cases": statistics.mean(
                r["success"] for k in cases for r in runs[("hybrid", k)]
            ),
        }
        line = (
            f"hybrid, three cases together (median over {n_seeds} seeds): wall time "
            f"{t_med:.2f} s vs target <= {HYBRID_TIME_TARGET:g} s -> "
            f"[bold]{headline['wall_time_verdict']}[/]"
        )
        if "ga" in methods:
            ga_evals = [
                sum(runs[("ga", k)][i]["n_evaluations"] for k in cases) for i in range(n_seeds)
            ]
            ratio = statistics.median(ga_evals) / statistics.median(per_seed_evals)
            headline.update(
                ga_total_evaluations_three_cases_median=statistics.median(ga_evals),
                ga_evals_over_hybrid_evals=ratio,
                evals_ratio_target=GA_RATIO_TARGET,
                evals_ratio_verdict="PASS" if ratio >= GA_RATIO_TARGET else "MISS",
            )
            line += (
                f"; evaluations {si(headline['hybrid_total_evaluations_three_cases_median'])}"
                f" vs GA {si(statistics.median(ga_evals))}: {ratio:.1f}x fewer (target >= "
                f"{GA_RATIO_TARGET:g}x) -> [bold]{headline['evals_ratio_verdict']}[/]"
            )
        else:
            line += "; evaluations ratio vs GA: n/a (GA not run)"
        con.print(line)
    con.print(f"benchmark wall time (after warm-up): {total_time:.0f} s")

    path = write_json(
        args.json,
        NAME,
        args,
        _json_ready(
            {
                "cases": {k: {"f_star": f_star[k]} for k in cases},
                "reference": "tests/reference_optima.json",
                "methods": methods,
                "skipped_methods": [m for m in METHODS if m not in methods],
                "seeds": seeds,
                "cap_evaluations": args.cap,
                "cap_note": "a run stops through the callback once it has >= cap evaluations "
                "(checked after each generation); pymoo's default termination otherwise",
                "tolerance": TOL,
                "load_average_at_start": load_start,
                "benchmark_wall_time_s": total_time,
                "summary": [{"method": m, "case": k, **summary[(m, k)]} for m, k in summary],
                "headline": headline,
                "runs": [{"case": k, **r} for (_, k), v in runs.items() for r in v],
            }
        ),
    )
    con.print(f"JSON: {path}")


if __name__ == "__main__":
    main()
