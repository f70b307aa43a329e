"""The compiled (numba) kernels against the numpy reference, measured in one run.

Run: ``python benchmarks/bench_compiled.py [--quick] [--json PATH] [--seed 0]``.

1. Trajectory evaluations per second of ``TrajectoryProblem.evaluate`` at N = 101 samples,
   population P = 1000 (the paper problem, mean absolute power, weights (0.8, 0.2)): the
   numpy kernel, and the compiled kernel on 1 and 2 numba threads. Target >= 150k/s. The
   same for the electrical CaPaMan problem of ``examples/electrical.toml`` (the drive model:
   electrical energy on a shared DC bus, motor torque, current and speed limits).
2. Inverse-dynamics states per second (CaPaMan, M = 200000 random states in the workspace):
   ``CapamanModel.motion`` (numpy) and ``CompiledKernel.inverse_dynamics``. Target >= 8M/s.
3. The three paper cases (mean absolute power, the weightings of PAPER_WEIGHTS) by
   ``hybrid`` (seed 0) on each kernel: total wall time (target <= 0.3 s) and f against the
   best-known f* of tests/reference_optima.json (same to 0.1 %).
4. Compile times: a fresh process with an empty ``NUMBA_CACHE_DIR`` (first compile: the
   serial and the parallel driver of CaPaMan) and a second one with that cache (cached
   load), each timed from start to the first evaluations done.

With ``--threshold`` it also times the serial and the parallel driver at small
populations (the choice of ``parapath.kernels.kernel.PARALLEL_MIN_CANDIDATES``).

Other processes share the CPUs on a busy machine: the load average is recorded, and the
numpy / compiled ratios (measured in the same run) are the figures to compare.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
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
from parapath.config import PAPER_WEIGHTS, load_config, paper_problem
from parapath.kernels import kernel as compiled
from parapath.optimizers import minimize
from parapath.robots.capaman import default_capaman

NAME = "bench_compiled"
EVAL_TARGET = 150_000.0  # evaluations/s, N = 101, P = 1000, 2 cores
ID_TARGET = 8e6  # inverse-dynamics states/s
PAPER_TARGET = 0.3  # s, hybrid on the three paper cases together
F_TOL = 1e-3  # the same f* to 0.1 %
REFERENCE = Path(__file__).resolve().parents[1] / "tests" / "reference_optima.json"
ELECTRICAL = Path(__file__).resolve().parents[1] / "examples" / "electrical.toml"

COMPILE_SCRIPT = """
import dataclasses, time
t0 = time.perf_counter()
import numpy as np
from parapath.config import paper_problem
p = dataclasses.replace(paper_problem(), kernel="compiled")
p.evaluate(p.x_starts)                        # serial driver
p.evaluate(np.repeat(p.x_starts, 40, axis=0)) # parallel driver
print(time.perf_counter() - t0)
"""


def problem_on(kernel: str, weights=(0.8, 0.2)):
    """The paper problem on the given kernel ("numpy" or "compiled")."""
    return dataclasses.replace(paper_problem(weights=weights), kernel=kernel)


def electrical_on(kernel: str):
    """The CaPaMan problem of examples/electrical.toml on the given kernel."""
    return dataclasses.replace(load_config(ELECTRICAL)[0], kernel=kernel)


def population(problem, rng: np.random.Generator, size: int) -> np.ndarray:
    x = np.repeat(problem.x_guess[None, :], size, axis=0)
    x[:, :-1] += rng.normal(0.0, 0.05, (size, problem.n_var - 1))
    x[:, -1] = rng.uniform(problem.limits.time_min, problem.limits.time_max, size)
    return np.clip(x, problem.lower, problem.upper)


def evals(args, rng, make=problem_on) -> dict:
    ref = make("numpy")
    fast = make("compiled")
    x = population(ref, rng, 1000)
    rep = 3 if args.quick else 5
    out = {"numpy": 1000.0 / time_call(lambda: ref.evaluate(x), repeat=rep)["best_s"]}
    for threads in (1, 2):
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        t = time_call(lambda: fast.evaluate(x), repeat=rep)["best_s"]
        out[f"compiled_{threads}"] = 1000.0 / t
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return out


def inverse_dynamics(args, rng) -> dict:
    robot = default_capaman()
    kernel = robot.compiled_kernel()
    m = 50_000 if args.quick else 200_000
    q = rng.uniform(np.radians(55.0), np.radians(125.0), (3, m))
    qd = rng.normal(0.0, 1.0, (3, m))
    qdd = rng.normal(0.0, 5.0, (3, m))
    rep = 3 if args.quick else 5
    out = {"numpy": m / time_call(lambda: robot.motion(q, qd, qdd), repeat=rep)["best_s"]}
    for threads in (1, 2):
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        t = time_call(lambda: kernel.inverse_dynamics(q, qd, qdd), repeat=rep)["best_s"]
        out[f"compiled_{threads}"] = m / t
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return out


def paper_cases(args) -> dict:
    ref = json.loads(REFERENCE.read_text())["cases"]
    out: dict = {}
    for kernel in ("numpy", "compiled"):
        rows = []
        total = 0.0
        for w in PAPER_WEIGHTS:
            problem = problem_on(kernel, w)
            problem.evaluate(problem.x_starts)  # warm (compiled: loaded from the cache)
            t0 = time.perf_counter()
            r = minimize(problem, "hybrid", seed=args.seed)
            dt = time.perf_counter() - t0
            total += dt
            f_star = ref[f"mean_absolute_power/{w[0]:g},{w[1]:g}"]["f_star"]
            rows.append(
                {
                    "weights": list(w),
                    "wall_s": dt,
                    "f": float(r.f),
                    "f_star": f_star,
                    "rel_error": (float(r.f) - f_star) / f_star,
                    "evaluations": int(r.n_evaluations),
                }
            )
        out[kernel] = {"cases": rows, "total_wall_s": total}
    return out


def compile_times() -> dict:
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        runs = []
        for _ in range(2):
            res = subprocess.run(
                [sys.executable, "-c", COMPILE_SCRIPT],
                env=env,
                capture_output=True,
                text=True,
                check=True,
            )
            runs.append(float(res.stdout.strip().splitlines()[-1]))
    return {"first_s": runs[0], "cached_s": runs[1]}


def threshold(rng) -> list[dict]:
    p = problem_on("compiled")
    rows = []
    for n_pop in (8, 16, 24, 32, 48, 64, 128):
        x = population(p, rng, n_pop)
        saved = compiled.PARALLEL_MIN_CANDIDATES
        try:
            compiled.PARALLEL_MIN_CANDIDATES = 10**9
            t_ser = time_call(lambda x=x: p.evaluate(x), repeat=5)["best_s"]
            compiled.PARALLEL_MIN_CANDIDATES = 1
            t_par = time_call(lambda x=x: p.evaluate(x), repeat=5)["best_s"]
        finally:
            compiled.PARALLEL_MIN_CANDIDATES = saved
        rows.append({"population": n_pop, "serial_s": t_ser, "parallel_s": t_par})
    return rows


def main() -> None:
    ap = parser(NAME, "Compiled (numba) kernels against the numpy reference.")
    ap.add_argument("--threshold", action="store_true", help="also time serial vs parallel")
    args = ap.parse_args()
    con = console()
    rng = np.random.default_rng(args.seed)
    m = machine()
    con.print(machine_line(m), f"| numba {numba.__version__} | load {load_average()}")
    comp = compile_times()
    ev = evals(args, rng)
    ev_el = evals(args, rng, electrical_on)
    idy = inverse_dynamics(args, rng)
    pc = paper_cases(args)

    t = Table(title="Compiled kernels vs numpy (same run)")
    for col in ("quantity", "numpy", "compiled 1 thread", "compiled 2 threads", "x numpy (2)"):
        t.add_column(col, justify="right")
    t.add_column("target")
    for label, d, target in (
        ("evaluations/s, N = 101, P = 1000", ev, EVAL_TARGET),
        ("the same, electrical (examples/electrical.toml)", ev_el, None),
        ("inverse-dynamics states/s", idy, ID_TARGET),
    ):
        t.add_row(
            label,
            si(d["numpy"]),
            si(d["compiled_1"]),
            si(d["compiled_2"]),
            f"{d['compiled_2'] / d['numpy']:.1f}",
            "" if target is None else f">= {si(target)}: {verdict(d['compiled_2'], target)}",
        )
    tn, tc = pc["numpy"]["total_wall_s"], pc["compiled"]["total_wall_s"]
    f_ok = all(abs(r["rel_error"]) <= F_TOL for r in pc["compiled"]["cases"])
    t.add_row(
        "hybrid, 3 paper cases, total s",
        f"{tn:.3f}",
        "",
        f"{tc:.3f}",
        f"{tn / tc:.1f}",
        f"<= {PAPER_TARGET} s: {verdict(tc, PAPER_TARGET, higher_is_better=False)}",
    )
    con.print(t)
    t2 = Table(title=f"hybrid on the paper cases (seed {args.seed}): f vs f*")
    for col in ("weights", "kernel", "wall s", "evaluations", "f", "f*", "rel. error"):
        t2.add_column(col, justify="right")
    for kernel in ("numpy", "compiled"):
        for r in pc[kernel]["cases"]:
            t2.add_row(
                str(tuple(r["weights"])),
                kernel,
                f"{r['wall_s']:.3f}",
                str(r["evaluations"]),
                f"{r['f']:.6f}",
                f"{r['f_star']:.6f}",
                f"{100 * r['rel_error']:+.3f} %",
            )
    con.print(t2)
    con.print(
        f"compile: first {comp['first_s']:.1f} s, cached {comp['cached_s']:.2f} s (fresh "
        "process, import to the first serial and parallel evaluations); f* within 0.1 %: "
        f"{'PASS' if f_ok else 'MISS'}"
    )
    payload = {
        "evaluations_per_s": ev,
        "electrical_evaluations_per_s": ev_el,
        "inverse_dynamics_states_per_s": idy,
        "paper_cases_hybrid": pc,
        "compile_s": comp,
        "targets": {
            "evaluations_per_s": EVAL_TARGET,
            "inverse_dynamics_states_per_s": ID_TARGET,
            "paper_cases_total_s": PAPER_TARGET,
            "f_rel_tol": F_TOL,
        },
        "parallel_min_candidates": compiled.PARALLEL_MIN_CANDIDATES,
    }
    if args.threshold:
        rows = threshold(rng)
        t3 = Table(title="serial vs parallel driver (N = 101)")
        for col in ("population", "serial ms", "parallel ms"):
            t3.add_column(col, justify="right")
        for r in rows:
            t3.add_row(
                str(r["population"]), f"{1e3 * r['serial_s']:.3f}", f"{1e3 * r['parallel_s']:.3f}"
            )
        con.print(t3)
        payload["threshold"] = rows
    path = write_json(args.json, NAME, args, payload)
    con.print(f"results: {path}")


if __name__ == "__main__":
    main()
