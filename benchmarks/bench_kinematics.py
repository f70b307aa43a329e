"""Kinematics throughput: configurations per second at batch sizes 1, 1e3 and 1e5.

Run: ``python benchmarks/bench_kinematics.py [--quick] [--json PATH] [--seed 0]``.

Rows:

* ``forward_kinematics``: strokes, ball joints, platform centre and rotation;
* ``motion_kinematics``: the same plus velocities, accelerations and the velocity
  Jacobians (the public API always computes the Jacobians);
* ``kernel (no Jacobians)``: ``robots.capaman._kernel.motion_chunk(..., full=True)`` through
  ``run_chunked`` on inputs already in the kernel's leg-first (3, M) layout: every kinematic
  quantity, no Jacobians, no input checks, no (..., 3) re-layout, no NaN masking;
* ``kernel (with Jacobians)``: the same with the stroke Jacobian (for comparison).

Target: >= 2e6 configurations/s for FK with derivatives (``motion_kinematics``) at 1e5; the
kernel rows are judged against the same number for information. Inputs: crank angles
uniform over the crank range (all assemble), rates N(0, 1) rad/s, N(0, 5) rad/s^2.
"""

from __future__ import annotations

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
from parapath.core import chunks as _chunks
from parapath.robots.capaman import _kernel
from parapath.robots.capaman.kinematics import forward_kinematics, motion_kinematics
from parapath.robots.capaman.model import default_robot

NAME = "bench_kinematics"
TARGET = 2e6  # configurations/s, FK with derivatives at 1e5
TARGET_BATCH = 100_000
BATCHES = (1, 1_000, 100_000)


def inputs(rng: np.random.Generator, geometry, n: int):
    a = rng.uniform(geometry.alpha_min, geometry.alpha_max, (n, 3))
    ad = rng.normal(0.0, 1.0, (n, 3))
    add = rng.normal(0.0, 5.0, (n, 3))
    return a, ad, add


def cases(geometry, a, ad, add):
    """(label, derivatives?, callable) for one batch."""
    c = _kernel.geometry_constants(geometry)
    lf = [_chunks.to_leg_first(x) for x in (a, ad, add)]

    def kernel(jac: bool):
        return lambda: _chunks.run_chunked(
            lambda u, v, w: _kernel.motion_chunk(c, u, v, w, full=True, jacobians=jac), *lf
        )

    return [
        ("forward_kinematics", False, lambda: forward_kinematics(geometry, a)),
        (
            "motion_kinematics (FK + vel/acc + Jacobians)",
            True,
            lambda: motion_kinematics(geometry, a, ad, add),
        ),
        ("kernel (no Jacobians)", True, kernel(False)),
        ("kernel (with Jacobians)", True, kernel(True)),
    ]


def main() -> None:
    ap = parser(NAME, "Kinematics throughput (configurations per second).")
    args = ap.parse_args()
    repeat, min_time = (3, 0.05) if args.quick else (5, 0.2)
    rng = np.random.default_rng(args.seed)
    geometry = default_robot().geometry
    con = console()
    load_start = load_average()
    con.print(f"[bold]{NAME}[/]  {machine_line(machine())}")

    rows = []
    for n in BATCHES:
        a, ad, add = inputs(rng, geometry, n)
        for label, deriv, fn in cases(geometry, a, ad, add):
            t = time_call(fn, repeat=repeat, min_time=min_time)
            row = {
                "path": label,
                "derivatives": deriv,
                "batch": n,
                **t,
                "rate_best": n / t["best_s"],
                "rate_median": n / t["median_s"],
            }
            if deriv and n == TARGET_BATCH:
                row["target"] = TARGET
                row["verdict"] = verdict(row["rate_best"], TARGET)
            rows.append(row)

    table = Table(title="Kinematics: configurations per second (best / median of repeats)")
    for col, just in (
        ("path", "left"),
        ("batch", "right"),
        ("time/call best", "right"),
        ("time/call median", "right"),
        ("configs/s best", "right"),
        ("configs/s median", "right"),
        ("loops x repeats", "right"),
        ("target", "right"),
    ):
        table.add_column(col, justify=just)
    labels = list(dict.fromkeys(r["path"] for r in rows))
    order = sorted(rows, key=lambda r: (labels.index(r["path"]), r["batch"]))
    for r in order:
        tgt = f">= {si(r['target'])}/s {r['verdict']}" if "target" in r else ""
        table.add_row(
            r["path"],
            f"{r['batch']:g}",
            f"{r['best_s'] * 1e6:.1f} us",
            f"{r['median_s'] * 1e6:.1f} us",
            si(r["rate_best"]),
            si(r["rate_median"]),
            f"{r['number']} x {r['repeat']}",
            tgt,
        )
    con.print(table)
    headline = next(
        r for r in rows if r["path"].startswith("motion_kinematics") and r["batch"] == TARGET_BATCH
    )
    con.print(
        f"Target: FK with derivatives (motion_kinematics) at 1e5 >= {si(TARGET)} configs/s: "
        f"{si(headline['rate_best'])}/s -> [bold]{headline['verdict']}[/]"
    )
    path = write_json(
        args.json,
        NAME,
        args,
        {
            "unit": "configurations per second",
            "inputs": "alpha ~ U(alpha_min, alpha_max), alpha_dot ~ N(0, 1), alpha_ddot ~ N(0, 5)",
            "timing": f"timeit-style: autoranged loops >= {min_time} s, {repeat} repeats",
            "load_average_at_start": load_start,
            "target": {
                "what": "motion_kinematics (FK + velocity/acceleration) at batch 1e5",
                "configs_per_s": TARGET,
                "measured_best": headline["rate_best"],
                "verdict": headline["verdict"],
            },
            "results": rows,
        },
    )
    con.print(f"JSON: {path}")


if __name__ == "__main__":
    main()
