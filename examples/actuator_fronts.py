"""Energy-time Pareto fronts with the drives' electrical energy beside the crank work.

Run as ``python examples/actuator_fronts.py [--quick] [--json PATH] [--robot capaman|delta]``.
For CaPaMan (the paper's move) and the Delta pick-and-place cycle (out and back over the
keep-out box of ``examples/delta_pick_place.toml``) it computes, with the shipped drives
(``[actuators]`` of the robot TOMLs, docs/actuators.md) and their motor limits in every
problem:

* the NSGA-II front (``parapath.pareto``) of the mechanical measure ``absolute`` and of the
  ``electrical`` measure in each regeneration mode (``none``, ``bus``, ``full``), seeded
  with the weighted optima of every measure;
* the electrical energy (each mode) of the designs on the mechanical front;
* the energy-optimal travel time (the slow end of each front) and the weighted optimum's T.

The numbers of docs/actuators.md come from ``python examples/actuator_fronts.py`` (seed 0;
about 10 min on 2 cores). ``--quick`` is a smoke run (small populations). ``--json`` writes
the fronts to a new file (an existing file is never replaced).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import parapath as pp
from parapath.actuators import Regeneration
from parapath.config import load_config, problem_from_config
from parapath.optimizers import non_dominated
from parapath.problem import EnergyMeasure, TrajectoryProblem, return_problem

EXAMPLES = Path(__file__).resolve().parent
MODES = tuple(m.value for m in Regeneration)
MEASURES = ("absolute", *(f"electrical/{m}" for m in MODES))


def variant(base: TrajectoryProblem, measure: str) -> TrajectoryProblem:
    """The problem with another measure (and regeneration mode); drives and limits kept."""
    if measure == "absolute":
        return dataclasses.replace(base, energy_measure=EnergyMeasure.ABSOLUTE)
    mode = measure.split("/")[1]
    drives = dataclasses.replace(base.actuators, regeneration=Regeneration(mode))
    return dataclasses.replace(base, energy_measure=EnergyMeasure.ELECTRICAL, actuators=drives)


def moves(robot: str) -> tuple[dict[str, TrajectoryProblem], tuple[float, float]]:
    """The moves of a case with the drive model on (electrical measure, mode none)."""
    if robot == "capaman":
        cfg: dict[str, Any] = {
            "objective": {"weights": [0.8, 0.2], "energy_measure": "electrical"}
        }
        paper = problem_from_config(cfg)[0]
        # The same move with the lower time bound at 0.2 s instead of the paper's 1 s: the
        # electrical energy has its minimum inside (docs/actuators.md).
        cfg["time"] = {"min_s": 0.2, "max_s": 3.0}
        wide = problem_from_config(cfg)[0]
        return {"paper move": paper, "paper move, T >= 0.2 s": wide}, (0.8, 0.2)
    out, _ = load_config(EXAMPLES / "delta_electrical.toml")
    out = variant(out, "electrical/none")
    return {"out": out, "back": return_problem(out)}, tuple(out.weights)


def time_scan(problem: TrajectoryProblem) -> dict[str, Any]:
    """Energies of the guess's shape (3u^2 - 2u^3) at travel times over the bounds."""
    lo, hi = problem.limits.time_min, problem.limits.time_max
    T = np.geomspace(lo, hi, 25)
    x = np.tile(problem.x_guess, (T.size, 1))
    x[:, -1] = T
    out: dict[str, Any] = {"time_s": T.tolist()}
    for m in MEASURES:
        ev = variant(problem, m).evaluate(x)
        out[m] = np.where(ev.cv <= 0.0, ev.energy, np.nan).tolist()
    return out


def fixed_time_optima(
    base: TrajectoryProblem, times: np.ndarray, seed: int, budget: int
) -> dict[str, Any]:
    """E*(T): the least energy of each measure at fixed travel times (hybrid, weights (1, 0),
    time_min = time_max = T), and the electrical energy (each mode) of those designs."""
    out: dict[str, Any] = {"time_s": times.tolist()}
    for m in MEASURES:
        rows: dict[str, list[float]] = {"energy": [], **{f"electrical_{k}_j": [] for k in MODES}}
        for T in times:
            lim = dataclasses.replace(base.limits, time_min=float(T), time_max=float(T))
            p = dataclasses.replace(
                variant(base, m), limits=lim, time_guess=float(T), weights=(1.0, 0.0)
            )
            r = pp.minimize(p, "hybrid", seed=seed, budget=budget)
            ok = bool(r.feasible)
            rows["energy"].append(r.energy if ok else math.nan)
            for k in MODES:
                e = float(electrical_of(base, r.x[None], k)[0]) if ok else math.nan
                rows[f"electrical_{k}_j"].append(e)
            print(f"    fixed T = {T:.3f} s, {m}: E = {rows['energy'][-1]:.5g}", flush=True)
        out[m] = rows
    return out


def electrical_of(problem: TrajectoryProblem, x: np.ndarray, mode: str) -> np.ndarray:
    """Dense-grid electrical energy (J) of designs in a regeneration mode."""
    p = variant(problem, f"electrical/{mode}")
    return np.array([c.energy for c in p.dense_checks(x)]) if len(x) else np.zeros(0)


def front_record(problem, res, seeds) -> dict[str, Any]:
    rec: dict[str, Any] = {
        "time_s": res.time.tolist(),
        "energy": res.energy.tolist(),
        "unit": problem.energy_unit,
        "n_evaluations": res.n_evaluations,
    }
    for mode in MODES:
        rec[f"electrical_{mode}_j"] = electrical_of(problem, res.x, mode).tolist()
    if len(res.time):
        rec["energy_optimal_time_s"] = float(res.time[np.argmin(res.energy)])
        rec["min_energy"] = float(res.energy.min())
    rec["x"] = res.x.tolist()
    return rec


def run_case(
    robot: str,
    quick: bool,
    seed: int,
    pop: int = 60,
    gens: int = 80,
    times: np.ndarray | None = None,
) -> dict[str, Any]:
    probs, weights = moves(robot)
    pop, gens = (16, 8) if quick else (pop, gens)
    if times is not None:  # E*(T) at fixed travel times instead of the fronts
        fixed = {}
        for name, base in probs.items():
            if name == "paper move":  # the same problem as the next one at a fixed T
                continue
            print(f"  {robot}, {name}", flush=True)
            fixed[name] = fixed_time_optima(base, times, seed, 400 if quick else 1500)
        return {"weights": list(weights), "fixed_time": fixed}
    budget = 400 if quick else None
    case: dict[str, Any] = {"weights": list(weights), "moves": {}}
    for name, base in probs.items():
        t0 = time.perf_counter()
        variants = {m: variant(base, m) for m in MEASURES}
        optima = {
            m: pp.minimize(p, "hybrid", seed=seed, budget=budget) for m, p in variants.items()
        }
        seeds_x = np.vstack([r.x for r in optima.values()])
        move: dict[str, Any] = {"weighted_optimum": {}, "fronts": {}, "scan": time_scan(base)}
        for m, r in optima.items():
            move["weighted_optimum"][m] = {
                "time_s": r.time,
                "energy": r.energy,
                "feasible": bool(r.feasible),
                **{
                    f"electrical_{mode}_j": float(electrical_of(base, r.x[None], mode)[0])
                    for mode in MODES
                },
            }
        for m, p in variants.items():
            res = pp.pareto(
                p, seed=seed, method="nsga2", pop_size=pop, generations=gens, seeds_x=seeds_x
            )
            move["fronts"][m] = front_record(p, res, seeds_x)
        move["wall_time_s"] = time.perf_counter() - t0
        case["moves"][name] = move
    if robot == "delta":
        case["cycle"] = cycle_fronts(case["moves"])
    return case


def cycle_fronts(moves_rec: dict[str, Any]) -> dict[str, Any]:
    """The cycle's front of each measure: out and back are independent, so the cycle front
    is the non-dominated set of the sums of one point of each move's front."""
    out: dict[str, Any] = {}
    for m in MEASURES:
        a, b = moves_rec["out"]["fronts"][m], moves_rec["back"]["fronts"][m]
        if not a["time_s"] or not b["time_s"]:
            out[m] = {"time_s": [], "energy": []}
            continue
        t = np.add.outer(a["time_s"], b["time_s"]).ravel()
        e = np.add.outer(a["energy"], b["energy"]).ravel()
        rec: dict[str, Any] = {}
        keep = non_dominated(e, t)
        order = np.argsort(t[keep])
        rec["time_s"] = t[keep][order].tolist()
        rec["energy"] = e[keep][order].tolist()
        for mode in MODES:
            k = f"electrical_{mode}_j"
            ee = np.add.outer(a[k], b[k]).ravel()
            rec[k] = ee[keep][order].tolist()
        rec["energy_optimal_time_s"] = float(t[keep][np.argmin(e[keep])])
        rec["min_energy"] = float(e[keep].min())
        out[m] = rec
    return out


def envelope(rec: dict[str, Any], measure: str) -> np.ndarray:
    """Best known E*(T) of a measure: for the electrical modes the least, at each T, over the
    designs that every measure's optimisation found (each is evaluated in every mode)."""
    if measure == "absolute":
        return np.array(rec["absolute"]["energy"], dtype=float)
    key = f"electrical_{measure.split('/')[1]}_j"
    rows = np.array([rec[m][key] for m in MEASURES], dtype=float)
    return np.nanmin(rows, axis=0)


def fixed_summary(results: dict[str, Any]) -> str:
    lines = []
    for robot, case in results.items():
        best_t: dict[str, list[float]] = {m: [] for m in MEASURES}
        best_e: dict[str, list[float]] = {m: [] for m in MEASURES}
        for name, rec in case.get("fixed_time", {}).items():
            t = np.array(rec["time_s"])
            lines.append(f"== {robot}, {name}: least energy E*(T), J, at T = {t.tolist()} s")
            for m in MEASURES:
                e = envelope(rec, m)
                k = int(np.nanargmin(e))
                best_t[m].append(float(t[k]))
                best_e[m].append(float(e[k]))
                cells = " ".join(f"{v:.4g}" for v in e)
                lines.append(f"  {m:16s} {cells}   min {e[k]:.4g} J at T = {t[k]:.3g} s")
        if len(case.get("fixed_time", {})) > 1:
            for m in MEASURES:
                lines.append(
                    f"  cycle {m:16s} least energy {sum(best_e[m]):.4g} J at T = "
                    f"{' + '.join(f'{v:.3g}' for v in best_t[m])} = {sum(best_t[m]):.3g} s"
                )
    return "\n".join(lines)


def summary(results: dict[str, Any]) -> str:
    lines = []
    for robot, case in results.items():
        if "moves" not in case:
            continue
        parts = dict(case["moves"])
        if "cycle" in case:
            parts["cycle"] = {"fronts": case["cycle"]}
        for name, move in parts.items():
            lines.append(f"== {robot}, {name}")
            if "scan" in move:
                sc = move["scan"]
                t = np.array(sc["time_s"])
                best = ", ".join(
                    f"{m} T = {t[np.nanargmin(sc[m])]:.3f} s ({np.nanmin(sc[m]):.4g} J)"
                    for m in MEASURES
                    if np.isfinite(sc[m]).any()
                )
                best = best or "none (the guess breaks a limit at every T)"
                lines.append(f"  guess shape, least energy over the time bounds: {best}")
            for m, fr in move["fronts"].items():
                if not fr["time_s"]:
                    lines.append(f"  {m:16s} empty front")
                    continue
                t, e = np.array(fr["time_s"]), np.array(fr["energy"])
                lines.append(
                    f"  {m:16s} {len(t):3d} points, T {t.min():.3f}..{t.max():.3f} s, "
                    f"E {e.max():.4g}..{e.min():.4g} J; energy-optimal T = "
                    f"{fr['energy_optimal_time_s']:.3f} s"
                )
                el = ", ".join(
                    f"{mode} {ends[0]:.4g}..{ends[-1]:.4g}"
                    for mode in MODES
                    for ends in [fr[f"electrical_{mode}_j"]]
                )
                lines.append(f"  {'':16s} electrical along it (fast..slow end), J: {el}")
            for m, r in move.get("weighted_optimum", {}).items():
                lines.append(
                    f"  weighted optimum {m:16s} T = {r['time_s']:.4f} s, E = {r['energy']:.4g}, "
                    f"electrical none/bus/full = {r['electrical_none_j']:.4g} / "
                    f"{r['electrical_bus_j']:.4g} / {r['electrical_full_j']:.4g} J"
                )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smoke run: small populations")
    ap.add_argument("--json", metavar="PATH", help="write the fronts to this new file")
    ap.add_argument("--summary", metavar="PATH", help="only print the summary of a --json file")
    ap.add_argument("--robot", choices=("capaman", "delta"), action="append")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--fixed-times",
        metavar="S",
        type=float,
        nargs="+",
        help="instead of the fronts: least energy of every measure at these travel times",
    )
    ap.add_argument("--pop", type=int, default=60, help="NSGA-II population (default 60)")
    ap.add_argument("--generations", type=int, default=80, help="NSGA-II generations (80)")
    args = ap.parse_args(argv)
    if args.summary:
        data = json.loads(Path(args.summary).read_text())
        fixed = any("fixed_time" in c for c in data["results"].values())
        print(fixed_summary(data["results"]) if fixed else summary(data["results"]))
        return 0
    if args.json and Path(args.json).exists():
        print(f"actuator_fronts: {args.json} exists; give a new file", file=sys.stderr)
        return 2
    robots = args.robot or ["capaman", "delta"]
    times = None if args.fixed_times is None else np.array(args.fixed_times)
    results = {
        r: run_case(r, args.quick, args.seed, args.pop, args.generations, times=times)
        for r in robots
    }
    print(summary(results) if times is None else fixed_summary(results))
    if args.json:
        from parapath.reporting.outputs import write_json

        settings = {"seed": args.seed, "quick": args.quick, "pop": args.pop}
        settings["generations"] = args.generations
        write_json(args.json, {**settings, "results": results})
        json.loads(Path(args.json).read_text())  # strict JSON written
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
