"""Whole solves of MJCF and URDF robots from the command line (issue 26, item 3).

Run: ``python benchmarks/bench_mjcf_solves.py [--quick] [--before-src /path/to/src]
[--json PATH]``.

Each config is solved by ``python -m parapath optimize CONFIG --quiet`` in a fresh process
(imports, numba's cache load and the solve: what a user waits for), with the process's
wall and CPU time (user + sys of the child), and ``result.json``'s f, first-order
optimality, evaluations and message. With ``--before-src`` each solve also runs on another
source tree (``PYTHONPATH``), alternated with this one, in the same run. ``--quick`` leaves
out the 36-joint Cassie-like legs (minutes on the reference path).

Targets (issue 26): ``five_bar.toml`` <= 2 s, ``stewart.toml`` <= 5 s, every shipped
MJCF/URDF example <= 5 s, a mechanism of 30+ joints (``tests/fixtures/cassie_like/
cassie.toml``: 36 joints, 20 actuated) <= 30 s. Warm numba cache: each config is solved
once before it is timed (not with ``--no-warm``).
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rich.table import Table

from _common import console, load_average, machine, machine_line, parser, verdict, write_json

NAME = "bench_mjcf_solves"
ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"

#: (config, target wall seconds)
CASES: tuple[tuple[str, float], ...] = (
    ("examples/five_bar.toml", 2.0),
    ("examples/five_bar_urdf.toml", 5.0),
    ("examples/robotiq_2f85.toml", 5.0),
    ("examples/stewart.toml", 5.0),
    ("tests/fixtures/cassie_like/cassie.toml", 30.0),
)
SLOW = ("tests/fixtures/cassie_like/cassie.toml",)


def solve(config: str, src: Path) -> dict:
    """One ``parapath optimize`` of ``config`` in a fresh process on source tree ``src``."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        env = dict(os.environ, PYTHONPATH=str(src))
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-m", "parapath", "optimize", str(ROOT / config), "--out",
             str(out), "--quiet"],
            env=env, capture_output=True, text=True, check=False,
        )  # fmt: skip
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        row: dict = {"config": config, "src": str(src), "wall_s": wall, "cpu_s": cpu}
        row["exit_code"] = proc.returncode
        if not (out / "result.json").is_file():
            row["error"] = (proc.stderr or proc.stdout).strip()[-300:]
            return row
        record = json.loads((out / "result.json").read_text())
        res, run = record["result"], record["run"]
        row |= {
            "f": res.get("f"),
            "first_order_optimality": res.get("first_order_optimality"),
            "n_evaluations": run.get("n_evaluations"),
            "message": str(run.get("message", ""))[:200],
        }
        return row


def main() -> None:
    ap = parser(NAME, __doc__.splitlines()[0])
    ap.add_argument("--before-src", help="another source tree, alternated with this one")
    ap.add_argument("--no-warm", action="store_true", help="time the first solve of each")
    args = ap.parse_args()
    con = console()
    m = machine()
    con.print(f"{NAME}: {machine_line(m)}")
    trees = [("after", SRC)]
    if args.before_src:
        trees.insert(0, ("before", Path(args.before_src)))
    rows = []
    for config, target in CASES:
        if args.quick and config in SLOW:
            continue
        for label, src in trees:
            if not args.no_warm:
                solve(config, src)  # the numba cache for this tree
            row = solve(config, src) | {"tree": label, "target_s": target}
            row["load"] = load_average()
            rows.append(row)
            con.print(
                f"{label:6s} {config}: {row['wall_s']:.2f} s wall, {row['cpu_s']:.2f} CPU-s, "
                f"f {row.get('f')}, load {row['load'][0]:.2f}"
            )
    table = Table(title=f"{NAME}: parapath optimize, fresh process, warm numba cache")
    for col in ("config", "tree", "wall s", "CPU s", "f", "first-order opt.", "evals",
                "target", "load"):  # fmt: skip
        table.add_column(col)
    for r in rows:
        opt = r.get("first_order_optimality")
        ok = verdict(r["wall_s"], r["target_s"], higher_is_better=False)
        table.add_row(
            r["config"],
            r["tree"],
            f"{r['wall_s']:.2f}",
            f"{r['cpu_s']:.2f}",
            "-" if r.get("f") is None else f"{r['f']:.6f}",
            "-" if opt is None else f"{opt:.1e}",
            str(r.get("n_evaluations", "-")),
            f"<= {r['target_s']:g} s: {ok}",
            f"{r['load'][0]:.2f}",
        )
    con.print(table)
    write_json(args.json, NAME, args, {"rows": rows})


if __name__ == "__main__":
    main()
