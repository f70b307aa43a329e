"""Delta robot inverse dynamics throughput (states per second), beside CaPaMan's.

Paths timed in one process, at batch 1e3 and 1e5 with parapath's default thread count:

* ``delta inverse_dynamics (rigid)``: the public API with rigid forearm rods (the kernel);
* ``delta inverse_dynamics (lumped)``: the same with the lumped-mass forearms;
* ``delta vector-form reference``: the readable (..., 3, 3) formulation the kernel is tested
  against (not used on the hot path);
* ``delta inverse_kinematics``, ``delta forward_kinematics``: closed-form position maps;
* ``capaman inverse_dynamics``: :func:`parapath.inverse_dynamics` on CaPaMan, for scale.

Then, through the robot protocol and the same problem layer: trajectory evaluations per
second (``problem.evaluate``, N = 101 samples, population 1000 near the guess) and the
``hybrid`` wall time (median of 3 seeds) of each robot's preset task: CaPaMan's paper move
(mean_absolute_power, (0.8, 0.2)) and the Delta's 305 mm pick-to-place move.

Delta states: platform positions uniform in x, y in [-0.3, 0.3] m, z in [-1.2, -0.95] m
mapped by inverse kinematics, rates N(0, 1) rad/s, accelerations N(0, 10) rad/s^2.
CaPaMan states: as in bench_dynamics.py. Run: ``.venv/bin/python benchmarks/bench_delta.py``
(``--quick`` for a smoke run). Results: rich table and ``benchmarks/results/bench_delta.json``.
"""

from __future__ import annotations

import numpy as np
from rich.table import Table

from _common import console, machine, machine_line, parser, si, time_call, write_json
from parapath.core import chunks as _chunks

NAME = "bench_delta"
BATCHES = (1_000, 100_000)


def _paths(delta, capaman, p, joint, capaman_joint):
    """The timed callables for one batch (bound to its arrays)."""
    from parapath.robots.capaman.dynamics import inverse_dynamics as capaman_inverse_dynamics
    from parapath.robots.delta.dynamics import _reference_core, inverse_dynamics
    from parapath.robots.delta.kinematics import forward_kinematics, inverse_kinematics

    geo = delta.geometry
    th, thd, thdd = joint

    def ref():
        with np.errstate(all="ignore"):
            return _reference_core(delta, th, thd, thdd, "rigid", "below")

    return (
        ("delta inverse_dynamics (rigid)", lambda: inverse_dynamics(delta, th, thd, thdd)),
        (
            "delta inverse_dynamics (lumped)",
            lambda: inverse_dynamics(delta, th, thd, thdd, forearm_model="lumped"),
        ),
        ("delta vector-form reference", ref),
        ("delta inverse_kinematics", lambda: inverse_kinematics(geo, p)),
        ("delta forward_kinematics", lambda: forward_kinematics(geo, th)),
        ("capaman inverse_dynamics", lambda: capaman_inverse_dynamics(capaman, *capaman_joint)),
    )


def main() -> None:
    ap = parser(NAME, "Delta inverse dynamics states/s beside CaPaMan's.")
    args = ap.parse_args()
    from parapath.robots.capaman.model import default_robot
    from parapath.robots.delta.kinematics import inverse_kinematics
    from parapath.robots.delta.model import default_delta

    repeat, min_time = (3, 0.05) if args.quick else (7, 0.3)
    delta = default_delta()
    geo = delta.geometry
    capaman = default_robot()
    cgeo = capaman.geometry
    rng = np.random.default_rng(args.seed)
    rows = []
    for n in BATCHES:
        p = np.column_stack(
            [rng.uniform(-0.3, 0.3, n), rng.uniform(-0.3, 0.3, n), rng.uniform(-1.2, -0.95, n)]
        )
        th = inverse_kinematics(geo, p).theta
        thd, thdd = rng.normal(0.0, 1.0, (n, 3)), rng.normal(0.0, 10.0, (n, 3))
        a = rng.uniform(cgeo.alpha_min, cgeo.alpha_max, (n, 3))
        ad, add = rng.normal(0.0, 1.0, (n, 3)), rng.normal(0.0, 5.0, (n, 3))

        paths = _paths(delta, capaman, p, (th, thd, thdd), (a, ad, add))
        for label, fn in paths:
            t = time_call(fn, repeat=repeat, min_time=min_time)
            rows.append(
                {
                    "path": label,
                    "batch": n,
                    "threads": _chunks._threads(),
                    **t,
                    "rate_best": n / t["best_s"],
                    "rate_median": n / t["median_s"],
                }
            )
    out = console()
    mach = machine()
    out.print(machine_line(mach))
    table = Table(title="Delta inverse dynamics, states per second")
    for col in ("path", "batch", "threads", "states/s best", "states/s median", "loops"):
        table.add_column(col, justify="left" if col == "path" else "right")
    for r in rows:
        table.add_row(
            r["path"],
            f"{r['batch']:.0e}",
            str(r["threads"]),
            si(r["rate_best"]),
            si(r["rate_median"]),
            f"{r['number']} x {r['repeat']}",
        )
    out.print(table)
    by = {(r["path"], r["batch"]): r for r in rows}
    big = BATCHES[-1]
    ratio = (
        by[("delta inverse_dynamics (rigid)", big)]["rate_best"]
        / by[("capaman inverse_dynamics", big)]["rate_best"]
    )
    out.print(f"At batch {big:.0e}: Delta (rigid) / CaPaMan inverse dynamics rate = {ratio:.2f}")
    problem_rows = _problem_rows(args.quick, args.seed)
    t2 = Table(title="Through the robot protocol: evaluations/s (N = 101, P = 1000), hybrid")
    for col in ("robot", "evaluations/s best", "hybrid wall s (median)", "f", "T s", "feasible"):
        t2.add_column(col, justify="left" if col == "robot" else "right")
    for r in problem_rows:
        t2.add_row(
            r["robot"],
            si(r["evals_per_s"]),
            f"{r['hybrid_wall_s']:.2f}",
            f"{r['f']:.6f}",
            f"{r['time_s']:.4f}",
            str(r["feasible"]),
        )
    out.print(t2)
    cycle = _cycle_row(args.quick)
    out.print(
        f"Delta pick-and-place cycle (examples/delta_pick_place.toml, out and back), hybrid: "
        f"{cycle['wall_s']:.2f} s wall, {cycle['summary']}"
    )
    path = write_json(
        args.json,
        NAME,
        args,
        {
            "rows": rows,
            "delta_over_capaman_at_1e5": ratio,
            "problem": problem_rows,
            "cycle": cycle,
        },
    )
    out.print(f"wrote {path}")


def _cycle_row(quick: bool) -> dict:
    """Hybrid wall time of the whole pick-and-place cycle (both moves, default settings)."""
    import time
    from pathlib import Path

    import parapath as pp
    from parapath.config import load_config
    from parapath.problem import cycle_summary, return_problem

    toml = Path(__file__).resolve().parents[1] / "examples" / "delta_pick_place.toml"
    out, cfg = load_config(toml)
    t0 = time.perf_counter()
    results = [
        pp.minimize(p, cfg.method, seed=cfg.seed, budget=1500 if quick else None)
        for p in (out, return_problem(out))
    ]
    wall = time.perf_counter() - t0
    summary = cycle_summary(results)
    return {"wall_s": wall, "summary": summary.line(), **summary.to_dict()}


def _problem_rows(quick: bool, seed: int) -> list[dict]:
    """Evaluations/s and hybrid wall time of each robot's preset, same problem layer."""
    import parapath as pp
    from parapath.config import problem_from_config

    configs = {
        "capaman": {"objective": {"energy_measure": "mean_absolute_power"}},
        "delta": {"robot": {"kind": "delta"}},
    }
    out = []
    for kind, cfg in configs.items():
        problem = problem_from_config(cfg)[0]
        rng = np.random.default_rng(seed)
        x = np.tile(problem.x_guess, (1000, 1))
        x[:, :-1] += rng.normal(0.0, 0.02, (1000, problem.n_var - 1))
        x = np.clip(x, problem.lower, problem.upper)
        t = time_call(
            lambda p=problem, x=x: p.evaluate(x), repeat=3 if quick else 5, min_time=0.05
        )
        walls, res = [], None
        for s in range(1 if quick else 3):
            res = pp.minimize(problem, "hybrid", seed=s)
            walls.append(res.wall_time)
        assert res is not None
        out.append(
            {
                "robot": kind,
                "evals_per_s": 1000 / t["best_s"],
                "hybrid_wall_s": float(np.median(walls)),
                "f": res.f,
                "time_s": res.time,
                "feasible": res.feasible,
            }
        )
    return out


if __name__ == "__main__":
    main()
