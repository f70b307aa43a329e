"""Cost of the exact derivatives in evaluations (issue 24, item 2: one gradient <= 3).

Run: ``python benchmarks/bench_derivatives.py [--quick] [--n-ctrl 8 16 32 50 100]
[--before-src /path/to/other/src] [--repeat 7] [--json PATH]``.

For each case and n_ctrl (the grid follows: 25 samples per span), CPU time
(``time.process_time``, the median of ``--repeat`` calls) of

* ``evaluate``: one ``problem.evaluate(x, sample_constraints=True)`` of one design (what a
  solver's value request costs: f and the per-sample constraints g);
* ``forward``: the batched forward differences of the local phase, one evaluate of
  n_var + 1 designs (with g);
* ``exact``: one ``objective_gradient`` plus one ``constraint_jacobian`` at a design not
  seen before (each call is at a new x, so no cache between calls helps), every row of
  the Jacobian;
* ``working set``: the same with ``constraint_jacobian(x, rows=...)`` of the rows within
  ``SCREEN_MARGIN`` of their bound at the guess (what SLSQP asks for; a tree whose
  ``constraint_jacobian`` takes no ``rows`` fills every row, as its solver does); both
  include the evaluation of the design that SLSQP has already paid for (its value request
  comes first): ``- 1`` is the gradient's own cost;

and their ratios to ``evaluate`` (the derivative cost in evaluations). ``before`` rows run
the same measurement in a subprocess on another source tree (``--before-src``, e.g. a
``git archive`` of the branch before the change), ``after`` rows on this one, in the
same run.

Cases: ``examples/paper.toml`` and ``examples/torque_limits.toml`` (CaPaMan, compiled
kernel), the Delta move of ``examples/delta_pick_place.toml`` without its keep-out box
(compiled kernel) and with it (numpy: the path constraints have no compiled form).
"""

from __future__ import annotations

import dataclasses
import statistics
import time
from pathlib import Path

from rich.table import Table

from _common import console, load_average, machine, machine_line, parser, run_in_src, write_json

NAME = "bench_derivatives"
ROOT = Path(__file__).resolve().parents[1]
CASES = ("paper", "torque_limits", "delta_move", "delta_pick_place")
TARGET = 3.0  # the issue's: one gradient (and Jacobian) <= 3 evaluations


def _problem(case: str, n_ctrl: int):
    from parapath.config import load_config

    name = {"delta_move": "delta_pick_place"}.get(case, case)
    problem, _ = load_config(ROOT / "examples" / f"{name}.toml")
    if case == "delta_move":
        problem = dataclasses.replace(problem, path=None)
    return dataclasses.replace(problem, n_ctrl=n_ctrl, n_samples=None)


def _median_cpu(fn, repeat: int) -> float:
    fn(0)  # warm-up (compilation, caches)
    times = []
    for i in range(1, repeat + 1):
        c0 = time.process_time()
        fn(i)
        times.append(time.process_time() - c0)
    return statistics.median(times)


def measure(case: str, n_ctrl: int, repeat: int) -> dict:
    """One row (this source tree): evaluate, forward differences and exact derivatives."""
    import numpy as np

    from parapath.optimizers.local import SCREEN_MARGIN

    problem = _problem(case, n_ctrl)
    x0 = problem.x_guess

    def design(i: int) -> np.ndarray:  # a new design per call (no cache hit)
        x = x0.copy()
        x[-1] *= 1.0 + 1e-9 * i
        return x

    def evaluate(i: int) -> None:
        problem.evaluate(design(i)[None], sample_constraints=True)

    stencil = np.eye(problem.n_var) * 1e-6

    def forward(i: int) -> None:
        x = design(i)
        problem.evaluate(np.vstack([x[None], x + stencil]), sample_constraints=True)

    def exact(i: int) -> None:
        x = design(i)
        problem.objective_gradient(x)
        problem.constraint_jacobian(x)

    g = problem.evaluate(x0[None], sample_constraints=True).g[0]
    rows = np.flatnonzero(g > -SCREEN_MARGIN)
    try:
        problem.constraint_jacobian(x0, rows=rows)
        kw: dict = {"rows": rows}
    except TypeError:  # a tree before constraint_jacobian(rows=...)
        kw = {}

    def working_set(i: int) -> None:
        x = design(i)
        problem.objective_gradient(x)
        problem.constraint_jacobian(x, **kw)

    t_eval = _median_cpu(evaluate, repeat)
    t_fwd = _median_cpu(forward, max(3, repeat // 2))
    t_exact = _median_cpu(exact, repeat)
    t_ws = _median_cpu(working_set, repeat)
    return {
        "case": case,
        "n_ctrl": n_ctrl,
        "n_samples": int(problem.n_grid),
        "n_var": int(problem.n_var),
        "compiled": problem.compiled_kernel is not None,
        "evaluate_ms": 1e3 * t_eval,
        "forward_ms": 1e3 * t_fwd,
        "exact_ms": 1e3 * t_exact,
        "forward_evals": t_fwd / t_eval,
        "exact_evals": t_exact / t_eval,
        "n_rows": int(g.size),
        "working_rows": int(rows.size) if kw else int(g.size),
        "working_ms": 1e3 * t_ws,
        "working_evals": t_ws / t_eval,
    }


def before_row(src: str, case: str, n_ctrl: int, repeat: int) -> dict:
    """The same measurement on another source tree, in a subprocess."""
    row = run_in_src(src, NAME, f"measure({case!r}, {n_ctrl}, {repeat})")
    return {"case": case, "n_ctrl": n_ctrl, **row}


def table(rows: list[dict]) -> Table:
    t = Table(title="Derivative cost in evaluations (CPU, median; target: working set <= 3)")
    cols = ("case", "run", "n_ctrl", "N", "vars", "evaluate ms", "forward ms", "forward / eval")
    more = ("exact ms", "exact / eval", "rows", "ws rows", "ws ms", "ws / eval", "target")
    for col in (*cols, *more):
        t.add_column(col, justify="left" if col in ("case", "run") else "right")
    for r in rows:
        if "error" in r:
            t.add_row(r["case"], r["run"], str(r["n_ctrl"]), *[""] * 12, "error")
            continue
        t.add_row(
            r["case"],
            r["run"],
            str(r["n_ctrl"]),
            str(r["n_samples"]),
            str(r["n_var"]),
            f"{r['evaluate_ms']:.2f}",
            f"{r['forward_ms']:.2f}",
            f"{r['forward_evals']:.1f}",
            f"{r['exact_ms']:.2f}",
            f"{r['exact_evals']:.1f}",
            str(r.get("n_rows", "")),
            str(r.get("working_rows", "")),
            f"{r['working_ms']:.2f}" if "working_ms" in r else "",
            f"{r['working_evals']:.1f}" if "working_evals" in r else "",
            "PASS" if r.get("working_evals", r["exact_evals"]) <= TARGET else "MISS",
        )
    return t


def main() -> None:
    ap = parser(NAME, "Cost of the exact derivatives in evaluations (issue 24).")
    ap.add_argument("--n-ctrl", type=int, nargs="+", default=[8, 16, 32, 50, 100])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    ap.add_argument("--before-src", default=None, help="source tree of the 'before' rows")
    ap.add_argument("--repeat", type=int, default=7, help="calls per timing (median)")
    args = ap.parse_args()
    repeat = 3 if args.quick else args.repeat
    con = console()
    con.print(f"machine: {machine_line(machine())}")
    rows = []
    for case in args.cases:
        for n in args.n_ctrl:
            if args.before_src:
                rows.append({"run": "before", **before_row(args.before_src, case, n, repeat)})
            rows.append({"run": "after", **measure(case, n, repeat)})
            con.print(f"{case} n_ctrl {n} done (load {load_average()})")
    con.print(table(rows))
    payload = {"rows": rows, "before_src": args.before_src, "repeat": repeat}
    path = write_json(args.json, NAME, args, payload)
    con.print(f"results: {path}")


if __name__ == "__main__":
    main()
