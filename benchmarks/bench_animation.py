"""Animation cost: seconds per GIF and per frame, at the reports' settings and the CLI's.

Run: ``python benchmarks/bench_animation.py [--quick] [--json PATH]``.

Rows: CaPaMan's paper move (guess T0 = 2 s beside a 3 s motion, the report's main case
shape) at the paper report's settings (8 frames/s, 560 x 300 px) and at ``parapath
animate``'s defaults (20 frames/s, 800 x 420 px); the Delta's Adept cycle (2 s) at the Delta
report's settings (10 frames/s, 560 x 320 px). Each GIF is written to a temporary folder.

Target: the paper report's animation in <= 3 s, so that ``make demo`` stays under 15 s
(it was 7 s without the animation; issue 16).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
from rich.table import Table

from _common import console, machine, machine_line, parser, verdict, write_json
from parapath.config import paper_problem
from parapath.reporting.animation import Motion, frame_times, write_animation
from parapath.robots import robot_model
from parapath.robots.delta.mujoco_model import cycle_states

NAME = "bench_animation"
TARGET_S = 3.0  # the paper report's animation


def cases():
    problem = paper_problem((0.8, 0.2))
    st = problem.states(problem.x_guess, 401)
    capaman = [Motion("guess", st["t"], st["q"].T), Motion("slower", 1.5 * st["t"], st["q"].T)]
    delta = robot_model("delta")
    q = cycle_states(delta.data, 201)[0].T
    t = np.linspace(0.0, 2.0, 201)
    cyc = [Motion("guess", t, q), Motion("optimum", t, q[:, ::-1].copy())]
    return [
        ("CaPaMan, paper report", problem.robot, capaman, 8, (560, 300), True),
        ("CaPaMan, parapath animate defaults", problem.robot, capaman, 20, (800, 420), False),
        ("Delta, delta report", delta, cyc, 10, (560, 320), False),
    ]


def main() -> None:
    ap = parser(NAME, "Animation cost (seconds per GIF and per frame).")
    args = ap.parse_args()
    repeat = 1 if args.quick else 3
    con = console()
    con.print(f"[bold]{NAME}[/]  {machine_line(machine())}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        warm = cases()[0]  # imports (mplot3d, Pillow) and first-draw caches out of the timing
        write_animation(Path(tmp) / "warm.gif", warm[1], warm[2], fps=1, width_px=64, height_px=64)
        for label, robot, motions, fps, (w, h), targeted in cases():
            n_frames = frame_times(motions, fps)[0].size
            times = []
            for k in range(repeat):
                path = Path(tmp) / f"{len(rows)}_{k}.gif"
                t0 = time.perf_counter()
                write_animation(path, robot, motions, fps=fps, width_px=w, height_px=h)
                times.append(time.perf_counter() - t0)
            row = {
                "case": label,
                "fps": fps,
                "size_px": [w, h],
                "frames": int(n_frames),
                "best_s": min(times),
                "median_s": float(np.median(times)),
                "per_frame_ms": 1e3 * min(times) / n_frames,
                "file_bytes": path.stat().st_size,
            }
            if targeted:
                row["target_s"] = TARGET_S
                row["verdict"] = verdict(row["best_s"], TARGET_S, higher_is_better=False)
            rows.append(row)
    table = Table(title="Animations: GIF written by write_animation (best of repeats)")
    for col in ("case", "fps", "size", "frames", "best", "per frame", "file", "target"):
        table.add_column(col, justify="left" if col == "case" else "right")
    for r in rows:
        table.add_row(
            r["case"],
            str(r["fps"]),
            "x".join(map(str, r["size_px"])),
            str(r["frames"]),
            f"{r['best_s']:.2f} s",
            f"{r['per_frame_ms']:.0f} ms",
            f"{r['file_bytes'] / 1e6:.2f} MB",
            f"<= {r['target_s']:g} s {r['verdict']}" if "target_s" in r else "",
        )
    con.print(table)
    path = write_json(args.json, NAME, args, {"rows": rows})
    con.print(f"wrote {path}")


if __name__ == "__main__":
    main()
