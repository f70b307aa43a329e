"""3D view cost: seconds to build the reports' plotly 3D view, and the bytes it adds.

Run: ``python benchmarks/bench_view3d.py [--quick] [--json PATH]``.

Rows: CaPaMan's paper move (guess T0 = 2 s beside a 3 s motion, the shape of the paper
report's main case) and the Delta's Adept cycle (2 s), both at the reports' 41 frames, and
the five-bar MJCF example (its own IK and skeleton through MuJoCo). Each row: the best build
time of :func:`parapath.reporting.view3d.skeleton_view` (the skeleton at every frame, the
JSON) and the size of its JSON, which is what the view adds to a report that already
inlines plotly.js.

Target: under 0.5 s for the paper report's view, so that ``parapath paper`` is not
noticeably slower (it takes 15-50 s).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from rich.table import Table

from _common import console, machine, machine_line, parser, verdict, write_json
from bench_animation import cases as animation_cases
from parapath.config import load_config
from parapath.reporting.animation import Motion
from parapath.reporting.view3d import skeleton_view

NAME = "bench_view3d"
TARGET_S = 0.5  # the paper report's view
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def cases():
    """The animation benchmark's CaPaMan and Delta motions, and the five-bar's guess."""
    capaman, _, delta = animation_cases()  # (label, robot, motions, fps, size, targeted)
    five_bar, _ = load_config(EXAMPLES / "five_bar.toml")
    fb = five_bar.states(five_bar.x_guess, 401)
    return [
        ("CaPaMan, paper report", capaman[1], capaman[2], True),
        ("Delta, delta report", delta[1], delta[2], False),
        (
            "five-bar (MJCF), optimize --report",
            five_bar.robot,
            [Motion("guess", fb["t"], fb["q"].T)],
            False,
        ),
    ]


def main() -> None:
    ap = parser(NAME, "3D view cost (build time and JSON size).")
    args = ap.parse_args()
    repeat = 1 if args.quick else 5
    con = console()
    con.print(f"[bold]{NAME}[/]  {machine_line(machine())}")
    rows = []
    for label, robot, motions, targeted in cases():
        skeleton_view(robot, motions, n_frames=3)  # imports and first-call caches out
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            fig = skeleton_view(robot, motions)
            times.append(time.perf_counter() - t0)
        row = {
            "case": label,
            "frames": 41,
            "best_s": min(times),
            "median_s": float(np.median(times)),
            "json_bytes": len(fig.spec.encode()),
        }
        if targeted:
            row["target_s"] = TARGET_S
            row["verdict"] = verdict(row["best_s"], TARGET_S, higher_is_better=False)
        rows.append(row)
    table = Table(title="3D views: skeleton_view (best of repeats)")
    for col in ("case", "frames", "best", "median", "JSON", "target"):
        table.add_column(col, justify="left" if col == "case" else "right")
    for r in rows:
        table.add_row(
            r["case"],
            str(r["frames"]),
            f"{r['best_s']:.3f} s",
            f"{r['median_s']:.3f} s",
            f"{r['json_bytes'] / 1e3:.0f} kB",
            f"<= {r['target_s']:g} s {r['verdict']}" if "target_s" in r else "",
        )
    con.print(table)
    path = write_json(args.json, NAME, args, {"rows": rows})
    con.print(f"wrote {path}")


if __name__ == "__main__":
    main()
