"""The compiled MJCF path (issue 26) against the MuJoCo reference: states/s and solve times.

Before/after in one run, on the same machine (the load average is recorded beside each
figure: the machine is shared):

* ``states/s``: CaPaMan paper-move trajectories (20 x 101 samples in the problem's P x N
  order, ``bench_mjcf._trajectory_states``) through the closed form (numpy), the MJCF
  CaPaMan on the MuJoCo reference (``MjcfModel.reference_motion``, 1 thread) and on the
  compiled path (``MjcfModel.motion``) with 1 and 2 numba threads; the 36-joint Cassie-like
  fixture (4 legs, locked springs) on its check move, reference and compiled;
* ``solves``: ``parapath optimize`` of examples/stewart.toml, five_bar.toml and
  five_bar_urdf.toml in a fresh process (what a user waits, imports and the numba cache
  load included), ``PARAPATH_KERNEL=numpy`` (the reference) then the default (compiled);
  and one hybrid solve of the MJCF CaPaMan paper case (mean_absolute_power, (0.8, 0.2),
  min_singularity = 0) in this process, both paths;
* ``CPU ms per linearisation``: the optimiser's per-state partials of one design of
  examples/five_bar.toml and stewart.toml (``linearisation.linearise``) by the compiled
  stencil (``MjcfModel.motion_partials``) and by the stacked 1 + 6 n states through
  ``motion`` (the path before it, ``compiled=False``), best of the repeats, one thread;
* ``CPU us per state``: the compiled CaPaMan on one numba thread by the process's CPU time
  (``time.process_time``, best of the repeats: less sensitive to the load than wall time),
  without and with the singularity measure. ``--before SRC`` measures the same in a
  subprocess with ``PYTHONPATH=SRC`` (another checkout's ``src``, e.g. the branch before a
  kernel change) just before, so a change is compared in one run.

``--quick``: 4 trajectories, budget 300 for the in-process solve, the CLI solves of the
five-bar only. ``--cpu-only``: the CPU-per-state figures alone. Run:
``.venv/bin/python benchmarks/bench_mjcf_compiled.py`` (results: rich
table and ``benchmarks/results/bench_mjcf_compiled.json``).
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

import parapath
from _common import console, load_average, machine, machine_line, parser, si, time_call, write_json
from bench_mjcf import _trajectory_states
from parapath.config import paper_problem
from parapath.optimizers import minimize
from parapath.robots import robot_model
from parapath.robots.mjcf import CAPAMAN_ACTUATED, MjcfModel, shipped_file
from parapath.trajectory import polynomial_trajectory

NAME = "bench_mjcf_compiled"
ROOT = Path(__file__).resolve().parents[1]
CASSIE = ROOT / "tests" / "fixtures" / "cassie_like" / "cassie_like.xml"
CASSIE_LOCK = [f"{leg}-{j}" for leg in ("fl", "fr", "rl", "rr") for j in ("shin", "heel-spring")]


def _rate(fn, count: int, repeat: int) -> dict:
    load = load_average()
    t = time_call(fn, repeat=repeat, min_time=0.2)
    return {"states_per_s": count / t["best_s"], "median_s": t["median_s"], "load": load}


def _cli(config: str, kernel: str) -> dict:
    env = dict(os.environ, PARAPATH_KERNEL=kernel, PYTHONPATH=str(ROOT / "src"))
    load = load_average()
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        run = subprocess.run(
            [sys.executable, "-m", "parapath", "optimize", config, "--out", out, "--quiet"],
            env=env,
            capture_output=True,
            text=True,
            cwd=ROOT,
        )
        wall = time.perf_counter() - t0
    return {"wall_s": wall, "ok": run.returncode == 0, "load": load, "stderr": run.stderr[-400:]}


def _cpu_per_state(mj: MjcfModel, q, qd, qdd, repeat: int) -> dict:
    """Process CPU microseconds per state of the compiled path on one numba thread, best
    of ``repeat``, without and with the singularity measure."""
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    out: dict = {"load": load_average()}
    for sing in (False, True):
        best = np.inf
        for _ in range(max(repeat, 3)):
            t0 = time.process_time()
            mj.motion(q, qd, qdd, singularity=sing)
            best = min(best, time.process_time() - t0)
        out["us_singularity" if sing else "us"] = 1e6 * best / q.shape[1]
    numba.set_num_threads(threads)
    return out


def _linearisation_cpu(repeat: int) -> list[dict]:
    """CPU ms per linearisation of the guess design (perturbed by N(0, 0.01)), stencil
    against stacked, one numba thread (see the module)."""
    from parapath.config import load_config
    from parapath.problem.linearisation import linearise

    saved = numba.get_num_threads()
    numba.set_num_threads(1)
    rows = []
    for cfg in ("examples/five_bar.toml", "examples/stewart.toml"):
        p = load_config(cfg)[0]
        x = p.x_guess[None, :].copy()
        x[:, :-1] += np.random.default_rng(0).normal(0.0, 0.01, x.shape[1] - 1)
        x = np.clip(x, p.lower, p.upper)
        row: dict = {"case": cfg}
        for label, compiled in (("stencil", True), ("stacked", False)):
            linearise(p, x, compiled=compiled)
            best = np.inf
            for _ in range(repeat):
                t0 = time.process_time()
                linearise(p, x, compiled=compiled)
                best = min(best, time.process_time() - t0)
            row[f"{label}_ms"] = 1e3 * best
        rows.append(row)
    numba.set_num_threads(saved)
    return rows


def _cpu_before(src: str, args) -> dict:
    """:func:`_cpu_per_state` of another source tree (``PYTHONPATH=src``), in a subprocess."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "before.json"
        cmd = [
            sys.executable,
            __file__,
            "--cpu-only",
            "--json",
            str(out),
            "--seed",
            str(args.seed),
        ]
        if args.quick:
            cmd.append("--quick")
        env = dict(os.environ, PYTHONPATH=str(Path(src).resolve()))
        subprocess.run(cmd, env=env, check=True, capture_output=True, text=True)
        return json.loads(out.read_text())["cpu"]


def _cpu_table(before: dict | None, cpu: dict) -> Table:
    tab = Table(title="compiled CaPaMan, 1 thread, CPU us per trajectory state")
    for col in ("source", "no singularity", "with singularity", "load (1 min)"):
        tab.add_column(col)
    for label, c in (("before", before), ("this tree", cpu)):
        if c is not None:
            load = f"{c['load'][0]:.1f}" if c["load"] else ""
            tab.add_row(
                f"{label} ({c['src']})", f"{c['us']:.2f}", f"{c['us_singularity']:.2f}", load
            )
    return tab


def main() -> None:
    ap = parser(NAME, __doc__.splitlines()[0])
    ap.add_argument("--before", help="source tree (a src folder) to measure CPU/state before")
    ap.add_argument("--cpu-only", action="store_true", help="the CPU-per-state figures only")
    args = ap.parse_args()
    n_traj = 4 if args.quick else 20
    repeat = 2 if args.quick else 5
    threads = numba.get_num_threads()

    base = paper_problem((0.8, 0.2), "mean_absolute_power")
    problem = dataclasses.replace(
        base, limits=dataclasses.replace(base.limits, min_singularity=0.0)
    )
    q, qd, qdd = _trajectory_states(problem, n_traj, args.seed)
    count = q.shape[1]
    closed = robot_model("capaman")
    mj = MjcfModel(shipped_file("capaman.xml"), CAPAMAN_ACTUATED)
    before = _cpu_before(args.before, args) if args.before else None
    mj.motion(q[:, :8], qd[:, :8], qdd[:, :8])  # compile or load the kernels
    cpu = _cpu_per_state(mj, q, qd, qdd, repeat)
    cpu["src"] = str(Path(parapath.__file__).parents[1])
    cpu["linearisation"] = _linearisation_cpu(max(repeat, 3))
    lin_tab = Table(title="CPU ms per linearisation (one design, 1 thread)")
    for col in ("case", "compiled stencil", "stacked states", "ratio"):
        lin_tab.add_column(col)
    for r in cpu["linearisation"]:
        ratio = r["stacked_ms"] / r["stencil_ms"]
        lin_tab.add_row(
            r["case"], f"{r['stencil_ms']:.1f}", f"{r['stacked_ms']:.1f}", f"{ratio:.2f}x"
        )
    console().print(lin_tab)
    if args.cpu_only:
        console().print(_cpu_table(before, cpu))
        write_json(args.json, NAME, args, {"machine": machine(), "cpu": cpu, "before": before})
        return
    ref_tau = mj.reference_motion(q, qd, qdd).tau
    peak = float(np.max(np.abs(ref_tau)))
    rows = [
        {"model": "capaman", "path": "closed form (numpy)"}
        | _rate(lambda: closed.motion(q, qd, qdd), count, repeat),
        {"model": "capaman", "path": "mjcf reference, 1 thread"}
        | _rate(lambda: mj.reference_motion(q, qd, qdd), count, repeat),
    ]
    for th in sorted({1, threads}):
        numba.set_num_threads(th)
        row = {"model": "capaman", "path": f"mjcf compiled, {th} thread(s)"}
        row |= _rate(lambda: mj.motion(q, qd, qdd, singularity=True), count, repeat)
        row["err_vs_reference"] = float(np.max(np.abs(mj.motion(q, qd, qdd).tau - ref_tau))) / peak
        rows.append(row)
    numba.set_num_threads(threads)

    cassie = MjcfModel(CASSIE, lock=CASSIE_LOCK, platform="fl-foot")
    start, end = cassie.check_move
    t = np.linspace(0.0, 1.0, 101)
    traj = polynomial_trajectory(start, end, 1.0)
    cq, cqd, cqdd = (traj.evaluate(t, k).T.copy() for k in range(3))
    cassie.motion(cq[:, :4], cqd[:, :4], cqdd[:, :4])
    cref = cassie.reference_motion(cq, cqd, cqdd).tau
    for label, fn in (
        ("mjcf reference, 1 thread", lambda: cassie.reference_motion(cq, cqd, cqdd)),
        (
            f"mjcf compiled, {threads} thread(s)",
            lambda: cassie.motion(cq, cqd, cqdd, singularity=True),
        ),
    ):
        row = {"model": "cassie_like (36 joints)", "path": label} | _rate(fn, 101, repeat)
        rows.append(row)
    rows[-1]["err_vs_reference"] = float(
        np.max(np.abs(cassie.motion(cq, cqd, cqdd).tau - cref)) / np.max(np.abs(cref))
    )

    configs = ["examples/five_bar.toml"]
    if not args.quick:
        configs += ["examples/stewart.toml", "examples/five_bar_urdf.toml"]
    solves = []
    for cfg in configs:
        for kernel, label in (("numpy", "reference"), ("auto", "compiled")):
            solves.append({"case": f"parapath optimize {cfg}", "path": label} | _cli(cfg, kernel))
    budget = 300 if args.quick else None
    for kernel, label in (("numpy", "reference"), ("auto", "compiled")):
        os.environ["PARAPATH_KERNEL"] = kernel
        prob = dataclasses.replace(problem, robot=mj)
        load = load_average()
        t0 = time.perf_counter()
        res = minimize(prob, "hybrid", seed=args.seed, budget=budget)
        solves.append(
            {
                "case": "MJCF CaPaMan paper case (hybrid)",
                "path": label,
                "wall_s": time.perf_counter() - t0,
                "ok": bool(res.feasible),
                "load": load,
                "f": float(res.f),
                "n_evaluations": int(res.n_evaluations),
            }
        )
    os.environ.pop("PARAPATH_KERNEL", None)

    con = console()
    mach = machine()
    con.print(machine_line(mach))
    tab = Table(title=f"{NAME}: RobotModel.motion, states/s")
    for col in ("model", "path", "states/s", "max |dtau| / peak vs reference", "load (1 min)"):
        tab.add_column(col)
    for r in rows:
        err = r.get("err_vs_reference")
        tab.add_row(
            r["model"],
            r["path"],
            si(r["states_per_s"]),
            "" if err is None else f"{err:.1e}",
            f"{r['load'][0]:.1f}" if r["load"] else "",
        )
    con.print(tab)
    tab2 = Table(title="solves, wall s")
    for col in ("case", "path", "wall s", "ok", "load (1 min)"):
        tab2.add_column(col)
    for s in solves:
        tab2.add_row(
            s["case"],
            s["path"],
            f"{s['wall_s']:.2f}",
            str(s["ok"]),
            f"{s['load'][0]:.1f}" if s["load"] else "",
        )
    con.print(tab2)
    con.print(_cpu_table(before, cpu))
    payload = {"machine": mach, "states": rows, "solves": solves, "cpu": cpu, "before": before}
    path = write_json(args.json, NAME, args, payload)
    con.print(f"wrote {path}")


if __name__ == "__main__":
    main()
