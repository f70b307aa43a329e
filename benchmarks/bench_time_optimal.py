"""Minimum time under per-crank torque limits: parapath against TOPP-RA (issue 9, item 5).

Run: ``python benchmarks/bench_time_optimal.py [--quick] [--grid 4001] [--json PATH]``.
Needs the ``bench`` extra (``pip install -e '.[bench]'``, i.e. ``toppra``); without it the
script prints one line and exits 0. Docs: ``docs/time_optimal.md``.

Cases: the endpoint pairs of PAIRS_DEG (the paper's move and two more inside the workspace)
times the limit levels of LEVELS. Per case the torque limit of crank k is symmetric,
``|tau_k| <= L_k`` with ``L_k = level * max_t |tau_k|`` of the guess polynomial at T = 1 s
(sampled at 20 kHz); the holding torques at both endpoints are printed and must lie below L.

Rows per case, all on the same robot (shipped CaPaMan masses) and the same limits:

* TOPP-RA on the guess path (the straight line in joint space), seidel solver, torques in
  mN m, ``ParametrizeConstAccel`` output; the same with toppra's default spline output;
* parapath's minimum-time solution, weights (0, 1), T in [0.1, 3] s, T0 = 1 s: ``hybrid`` at
  n_ctrl not given (parapath's default settings: the optimiser refines the spline) and 8,
  ``gaot``, ``ga``, ``de``, ``cmaes`` at n_ctrl 8 (defaults otherwise);
* TOPP-RA's retiming of each parapath solution's geometric path (its spline with unit
  duration); that path's tangent vanishes at both ends, so the path velocity there is free.

Every T is checked on a dense 20 kHz grid that does not use parapath's optimiser: the
trajectory (``Result.trajectory.sample`` or the toppra output) is sampled, torques come from
``parapath.inverse_dynamics``, and the table shows max_t |tau_k| / L_k per crank. Targets per
parapath run: T <= TOPP-RA's T on the guess path, T <= 1.001 x TOPP-RA's retiming of the
run's own path, and max |tau| / L <= 1 + 1e-6 on the dense grid. Besides the fixed cases the
script draws ``--random`` cases of its own (seeded by ``--seed``): endpoints within the
crank limits, a limit level in RANDOM_LEVELS, limits above the holding torques. The
``hybrid, n_ctrl default`` row is parapath at its default settings: no n_ctrl given, so the
optimiser refines the spline itself (docs/optimizers.md).
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import statistics
import sys
import time

import numpy as np
from rich.table import Table

import parapath as pp
from _common import console, load_average, machine, machine_line, parser, write_json

NAME = "bench_time_optimal"
PAIRS_DEG: tuple[tuple[tuple[float, float, float], tuple[float, float, float]], ...] = (
    ((60.0, 50.0, 80.0), (90.0, 120.0, 100.0)),  # the paper's move
    ((90.0, 90.0, 90.0), (60.0, 110.0, 75.0)),  # from the home pose (no holding torque)
    ((100.0, 70.0, 60.0), (70.0, 100.0, 110.0)),  # every crank passes 90 deg (gravity flips)
)
LEVELS = (1.2, 1.5)  # limit = level x peak |tau| of the T = 1 s guess, per crank
TIME_BOUNDS_S = (0.1, 3.0)
TIME_GUESS_S = 1.0
DENSE_HZ = 20_000.0
TORQUE_TOL = 1e-6  # relative excess allowed on the dense grid
OWN_PATH_RATIO = 1.001  # parapath T <= 1.001 x TOPP-RA's retiming of the same path
RANDOM_LEVELS = (1.1, 2.0)  # limit levels of the drawn cases (uniform)
RANDOM_MARGIN_DEG = 10.0  # drawn endpoints stay this far inside the crank limits
TORQUE_SCALE = 1e3  # torques handed to TOPP-RA in mN m (seidel fails in N m, see docs)
STOCK_GRID = 1001  # grid of the check of the batched callback against toppra's per-point one
METHODS = ("hybrid", "gaot", "ga", "de", "cmaes")
SLOW = ("gaot", "ga", "de", "cmaes")


def dense_n(duration: float) -> int:
    """Samples of a uniform grid over [0, T] with a spacing of at most 1 / DENSE_HZ."""
    return math.ceil(duration * DENSE_HZ) + 1


def torque_ratio(robot, q, qd, qdd, limit: np.ndarray) -> np.ndarray:
    """max_t |tau_k| / L_k per crank (3,) from parapath's inverse dynamics; inf if unassembled."""
    tau = pp.inverse_dynamics(robot, q, qd, qdd).tau
    if not np.all(np.isfinite(tau)):
        return np.full(3, math.inf)
    return np.abs(tau).max(axis=0) / limit


def spline_ratio(robot, trajectory, limit: np.ndarray) -> np.ndarray:
    """Dense torque ratio of a parapath SplineTrajectory (its own sampling, no optimiser code)."""
    s = trajectory.sample(dense_n(float(trajectory.duration)))
    return torque_ratio(robot, s.alpha, s.alpha_dot, s.alpha_ddot, limit)


def _plain(obj):
    """A JSON-ready copy of an object of unknown type (parapath's future dense_check)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return _plain(dataclasses.asdict(obj))
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if obj is None or isinstance(obj, bool | int | float | str):
        return obj
    return str(obj)


def _fmt3(v) -> str:
    return " ".join("inf" if not math.isfinite(x) else f"{x:.6f}" for x in v)


def _verdict(ok: bool | None) -> str:
    return "" if ok is None else ("PASS" if ok else "[bold red]MISS[/]")


class Case:
    """One endpoint pair and limit level: the limits, the holding torques, the guess line."""

    def __init__(self, robot, index: int, pair, level: float, tag: str = "") -> None:
        self.robot, self.tag = robot, tag
        self.index, self.start_deg, self.end_deg, self.level = index, pair[0], pair[1], level
        self.task = pp.Task.from_degrees(*pair)  # refuses endpoints outside the limits
        guess = self.problem(n_ctrl=8, limit=None)
        zero = np.zeros(3)
        self.hold_start = pp.inverse_dynamics(robot, self.task.start, zero, zero).tau
        self.hold_end = pp.inverse_dynamics(robot, self.task.end, zero, zero).tau
        line = guess.trajectory(guess.x_guess)[0]  # the guess at T0 = 1 s: the straight line
        s = line.sample(dense_n(TIME_GUESS_S))
        d = pp.inverse_dynamics(robot, s.alpha, s.alpha_dot, s.alpha_ddot)
        self.peak_guess = np.abs(d.tau).max(axis=0)
        self.limit = level * self.peak_guess
        self.stroke_range_mm = (float(d.stroke.min() * 1e3), float(d.stroke.max() * 1e3))
        ev = guess.evaluate(guess.x_guess, n_samples=2001)
        self.line_violations = {k: v for k, v in ev.violations().items() if v > 0.0}
        self.hold_max = np.maximum(np.abs(self.hold_start), np.abs(self.hold_end))

    @property
    def label(self) -> str:
        return f"{self.tag}{self.index + 1}/{self.level:.3g}x"

    @property
    def move(self) -> str:
        fmt = lambda v: "(" + ", ".join(f"{x:g}" for x in v) + ")"  # noqa: E731
        return f"{fmt(self.start_deg)} -> {fmt(self.end_deg)}"

    def problem(self, n_ctrl: int | None, limit: np.ndarray | None, n_samples: int | None = None):
        """The minimum-time problem of this case (no torque limits with ``limit=None``).

        ``n_ctrl=None``: parapath's default (8, refined by the optimiser: the problem's
        ``auto_refine``); ``n_samples=None`` keeps parapath's default sample count.
        """
        extra: dict = {} if n_samples is None else {"n_samples": n_samples}
        if n_ctrl is not None:
            extra["n_ctrl"] = n_ctrl
        lim = pp.Limits(
            time_min=TIME_BOUNDS_S[0],
            time_max=TIME_BOUNDS_S[1],
            torque_min=None if limit is None else -limit,
            torque_max=limit,
        )
        return pp.TrajectoryProblem(
            robot=self.robot,
            task=self.task,
            weights=(0.0, 1.0),
            limits=lim,
            time_guess=TIME_GUESS_S,
            **extra,
        )


def random_cases(robot, n: int, seed: int, con) -> list[Case]:
    """n cases drawn with a fixed seed: endpoints uniform within the crank limits (a margin
    inside), a level uniform in RANDOM_LEVELS; a draw whose guess line leaves the workspace
    or whose limit is not above the holding torque is redrawn (at most 50 n draws)."""
    rng = np.random.default_rng(seed)
    joints = pp.TrajectoryProblem(robot=robot).robot.actuated
    lo = np.degrees([j.lower for j in joints]) + RANDOM_MARGIN_DEG
    hi = np.degrees([j.upper for j in joints]) - RANDOM_MARGIN_DEG
    out: list[Case] = []
    for _ in range(50 * n):
        if len(out) == n:
            break
        pair = (tuple(rng.uniform(lo, hi).round(1)), tuple(rng.uniform(lo, hi).round(1)))
        level = float(rng.uniform(*RANDOM_LEVELS))
        try:
            c = Case(robot, len(out), pair, round(level, 3), tag="r")
        except pp.ParapathInputError:
            continue
        if c.line_violations or not np.all(np.isfinite(c.peak_guess)):
            continue
        if np.any(c.limit <= c.hold_max):
            continue
        out.append(c)
    if len(out) < n:
        con.print(f"only {len(out)} of {n} random cases were admissible")
    return out


def toppra_row(tp, robot, retiming, limit: np.ndarray) -> dict:
    """T, dense torque ratio and end speeds of one TOPP-RA solve."""
    row = {
        "T": retiming.duration,
        "return_code": retiming.return_code,
        "grid": retiming.grid,
        "free_start": retiming.free_start,
        "free_end": retiming.free_end,
        "wall_time_s": retiming.wall_time,
        "params_time_s": retiming.params_time,
        "ratio": [math.inf] * 3,
        "end_speed": math.nan,
    }
    if retiming.output is not None:
        q, qd, qdd = tp.sample_output(retiming.output, dense_n(retiming.duration))
        row["ratio"] = torque_ratio(robot, q, qd, qdd, limit).tolist()
        row["end_speed"] = float(max(np.abs(qd[0]).max(), np.abs(qd[-1]).max()))
    return row


def grid_convergence(tp, path, constraint, n_grid: int) -> dict:
    """T on the grids N/4, N/2, N, 2N (intervals) and the estimated relative error of T(N).

    TOPP-RA's T falls monotonically with refinement; with the observed ratio q of successive
    differences (2 for first order) the remaining error of T(N) is (T(N) - T(2N)) q / (q - 1).
    """
    m = n_grid - 1
    grids = [m // 4 + 1, m // 2 + 1, n_grid, 2 * m + 1]
    T = {n: tp.retime(path, constraint, n).duration for n in grids}
    d_coarse, d_fine = T[grids[1]] - T[n_grid], T[n_grid] - T[grids[3]]
    q = d_coarse / d_fine if d_fine > 0.0 else math.inf
    rel_error = d_fine * q / (q - 1.0) / T[n_grid] if q > 1.0 and math.isfinite(q) else math.nan
    return {"T_by_grid": {str(n): v for n, v in T.items()}, "ratio_q": q, "rel_error": rel_error}


def run_case(tp, case: Case, runs, args, con, first: bool) -> dict:
    robot, L = case.robot, case.limit
    inv = tp.torque_callback(robot, TORQUE_SCALE)
    lim = TORQUE_SCALE * np.stack([-L, L], axis=1)
    interp = tp.toppra.constraint.DiscretizationType.Interpolation
    constraint = tp.BatchedTorqueConstraint(inv, lim, np.zeros(3), discretization_scheme=interp)
    line = tp.LinePath(case.task.start, case.task.end)
    out: dict = {"toppra": {}, "parapath": [], "checks": {}, "errors": []}

    line_ca = toppra_row(tp, robot, tp.retime(line, constraint, args.grid), L)
    line_sp = toppra_row(
        tp, robot, tp.retime(line, constraint, args.grid, parametrizer="ParametrizeSpline"), L
    )
    out["toppra"]["line_const_accel"] = line_ca
    out["toppra"]["line_spline_output"] = line_sp
    checks = out["checks"]
    # Torques in N m (no scaling) and other scales: does seidel solve, and is T the same?
    scales = {}
    for scale in (1.0, 1e2, 1e4):
        c = tp.BatchedTorqueConstraint(
            tp.torque_callback(robot, scale),
            scale * np.stack([-L, L], axis=1),
            np.zeros(3),
            discretization_scheme=interp,
        )
        r = tp.retime(line, c, args.grid)
        scales[f"{scale:g}"] = {"T": r.duration, "return_code": r.return_code}
    scales[f"{TORQUE_SCALE:g}"] = {"T": line_ca["T"], "return_code": line_ca["return_code"]}
    checks["torque_scale"] = scales
    if not args.quick:
        checks["grid_convergence_line"] = grid_convergence(tp, line, constraint, args.grid)
    if first:  # toppra's own per-point callback gives the same parameters as the batched one
        grid = np.linspace(0.0, 1.0, STOCK_GRID)
        t0 = time.perf_counter()
        batched = constraint.compute_constraint_params(line, grid)
        t_batched = time.perf_counter() - t0
        stock, t_stock = tp.stock_constraint_params(constraint, line, grid)
        diff = max(
            float(np.max(np.abs(np.asarray(x) - np.asarray(y))))
            for x, y in zip(batched, stock, strict=True)
            if x is not None
        )
        checks["stock_vs_batched"] = {
            "grid": STOCK_GRID,
            "max_abs_diff_mNm": diff,
            "batched_s": t_batched,
            "stock_s": t_stock,
        }

    for method, n_ctrl in runs:
        try:
            problem = case.problem(n_ctrl, L, args.n_samples)
            cpu0 = time.process_time()
            r = pp.minimize(
                problem,
                method,
                seed=args.seed,
                callback=lambda info: info.n_evaluations >= args.cap,
            )
            cpu = time.process_time() - cpu0
        except pp.ParapathInputError as exc:  # e.g. a check parapath adds up front
            out["errors"].append({"method": method, "n_ctrl": n_ctrl, "error": str(exc)})
            con.print(
                f"  case {case.label} {method} n_ctrl {n_ctrl}: refused: {exc}", markup=False
            )
            continue
        traj = r.trajectory
        ratio = spline_ratio(robot, traj, L)
        own_path = tp.SplinePath(traj)
        own = toppra_row(tp, robot, tp.retime(own_path, constraint, args.grid), L)
        if not args.quick and "grid_convergence_own" not in checks:
            checks["grid_convergence_own"] = {
                "run": f"{method} {n_ctrl}",
                **grid_convergence(tp, own_path, constraint, args.grid),
            }
            fixed = tp.retime(own_path, constraint, args.grid, free_ends=False)
            checks["own_path_fixed_ends"] = {"run": f"{method} {n_ctrl}", "T": fixed.duration}
        dense = getattr(r, "dense_check", None)
        row = {
            "method": method,
            "n_ctrl": n_ctrl,
            "T": r.time,
            "ratio": ratio.tolist(),
            "n_evaluations": r.n_evaluations,
            "wall_time_s": r.wall_time,
            "cpu_time_s": cpu,
            "feasible_reported": bool(r.feasible),
            "cv": r.cv,
            "message": r.message,
            "capped": bool(r.stopped_early and r.n_evaluations >= args.cap),
            "n_ctrl_final": int(r.problem.n_ctrl),
            "first_order_optimality": r.first_order_optimality,
            "toppra_own_path": own,
            "T_over_line": r.time / line_ca["T"],
            "T_over_own_retiming": r.time / own["T"],
            "target_line": bool(r.time <= line_ca["T"]),
            "target_own": bool(r.time <= OWN_PATH_RATIO * own["T"]),
            "target_torque": bool(ratio.max() <= 1.0 + TORQUE_TOL),
            "dense_check": _plain(dense),
        }
        if dense is not None:
            con.print(
                f"    parapath's dense check ({method}, n_ctrl {n_ctrl}): {dense}", markup=False
            )
        out["parapath"].append(row)
        con.print(
            f"  case {case.label} {method:>6} n_ctrl {n_ctrl or 'default'} -> "
            f"{r.problem.n_ctrl}: T = {r.time:.6f} s, "
            f"max |tau|/L {ratio.max():.6f}, {r.n_evaluations} evals, {r.wall_time:.2f} s "
            f"({cpu:.2f} CPU-s)"
        )
    return out


def case_table(cases: list[Case]) -> Table:
    t = Table(title="Cases: holding torques, the T = 1 s guess, the limits (N m; per crank)")
    for col in (
        "case",
        "move (deg)",
        "hold at start",
        "hold at end",
        "peak |tau|, guess T=1 s",
        "level",
        "limit L",
        "max hold / L",
        "line strokes mm",
        "line violations",
    ):
        t.add_column(col, justify="left" if col in ("case", "move (deg)") else "right")
    for c in cases:
        t.add_row(
            c.label,
            c.move,
            _fmt3(c.hold_start),
            _fmt3(c.hold_end),
            _fmt3(c.peak_guess),
            f"{c.level:g}",
            _fmt3(c.limit),
            f"{(c.hold_max / c.limit).max():.3f}",
            f"{c.stroke_range_mm[0]:.1f} .. {c.stroke_range_mm[1]:.1f}",
            ", ".join(c.line_violations) or "none",
        )
    return t


def result_table(cases: list[Case], results: dict, grid: int) -> Table:
    t = Table(
        title=(
            f"Minimum time under torque limits: T and max_t |tau|/L per crank on a "
            f"{DENSE_HZ / 1e3:g} kHz grid (TOPP-RA grid {grid} points, seidel, mN m)"
        )
    )
    for col in (
        "case",
        "run",
        "T, s",
        "T / line",
        "T / own",
        "max |tau|/L, cranks 1 2 3",
        "evals",
        "wall (CPU), s",
        "T <= line",
        f"T <= {OWN_PATH_RATIO:g} own",
        "torque",
    ):
        t.add_column(col, justify="left" if col in ("case", "run") else "right")

    def torque_ok(ratio) -> bool:
        return max(ratio) <= 1.0 + TORQUE_TOL

    for c in cases:
        res = results[c.label]
        for name, key in (
            ("TOPP-RA, line", "line_const_accel"),
            ("TOPP-RA, line, spline output", "line_spline_output"),
        ):
            row = res["toppra"][key]
            t.add_row(
                c.label,
                name,
                f"{row['T']:.6f}",
                "",
                "",
                _fmt3(row["ratio"]),
                "",
                f"{row['wall_time_s']:.3f}",
                "",
                "",
                _verdict(torque_ok(row["ratio"])),
            )
        for row in res["parapath"]:
            own = row["toppra_own_path"]
            t.add_row(
                c.label,
                f"{row['method']}, n_ctrl {row['n_ctrl'] or 'default'} -> {row['n_ctrl_final']}",
                f"{row['T']:.6f}",
                f"{row['T_over_line']:.5f}",
                f"{row['T_over_own_retiming']:.5f}",
                _fmt3(row["ratio"]),
                f"{row['n_evaluations']}",
                f"{row['wall_time_s']:.2f} ({row['cpu_time_s']:.2f})",
                _verdict(row["target_line"]),
                _verdict(row["target_own"]),
                _verdict(row["target_torque"]),
            )
            t.add_row(
                c.label,
                "  TOPP-RA, same path",
                f"{own['T']:.6f}",
                "",
                "",
                _fmt3(own["ratio"]),
                "",
                f"{own['wall_time_s']:.3f}",
                "",
                "",
                _verdict(torque_ok(own["ratio"])),
            )
        t.add_section()
    return t


def check_table(cases: list[Case], results: dict, grid: int) -> Table:
    t = Table(
        title=(
            f"TOPP-RA checks (line = guess path; own = path of the first parapath run): T (s) by "
            f"torque unit; T at grid 2N = {2 * grid - 1} and the estimated error of T at N = "
            f"{grid}; own path with both path velocities fixed to 0"
        )
    )
    cols = ["case", "N m", "x100", "mN m", "x1e4", "line, 2N", "line, err N", "own, 2N"]
    cols += ["own, err N", "own, N", "own, ends fixed"]
    for col in cols:
        t.add_column(col, justify="left" if col == "case" else "right")
    skipped = "(quick)"
    for c in cases:
        ch = results[c.label]["checks"]
        cells = []
        for key in ("1", "100", "1000", "10000"):
            v = ch["torque_scale"][key]
            cells.append(f"{v['T']:.6f}" if math.isfinite(v["T"] or math.nan) else "FAIL")
        for key in ("grid_convergence_line", "grid_convergence_own"):
            conv = ch.get(key)
            if conv:
                cells += [
                    f"{conv['T_by_grid'][str(2 * grid - 1)]:.6f}",
                    f"{conv['rel_error']:.1e}",
                ]
            else:
                cells += [skipped, ""]
        conv, fixed = ch.get("grid_convergence_own"), ch.get("own_path_fixed_ends")
        cells.append(f"{conv['T_by_grid'][str(grid)]:.6f}" if conv else "")
        cells.append(f"{fixed['T']:.6f}" if fixed else "")
        t.add_row(c.label, *cells)
    return t


def main() -> None:
    ap = parser(NAME, "Minimum time under torque limits: parapath against TOPP-RA.")
    ap.add_argument("--grid", type=int, default=8001, help="TOPP-RA grid points (default 8001)")
    ap.add_argument("--cap", type=int, default=30_000, help="safety cap on evaluations per run")
    ap.add_argument("--methods", nargs="+", choices=METHODS, default=None)
    ap.add_argument(
        "--hybrid-n-ctrl",
        type=int,
        nargs="*",
        default=[8],
        help="control points per crank of extra hybrid runs (default 8); every case also "
        "runs hybrid at parapath's default settings (n_ctrl not given: refined by itself)",
    )
    ap.add_argument("--random", type=int, default=6, help="cases drawn with --seed (default 6)")
    ap.add_argument(
        "--n-samples",
        type=int,
        default=None,
        help="parapath's sample count N of every run (default: parapath's own default)",
    )
    args = ap.parse_args()
    if args.grid < 101:
        ap.error(f"--grid {args.grid} is too coarse for TOPP-RA here: use at least 101 points")
    con = console()
    if importlib.util.find_spec("toppra") is None:
        con.print(
            f"{NAME}: toppra is not installed (pip install -e '.[bench]'); skipped.",
            markup=False,
        )
        sys.exit(0)
    import _toppra as tp

    methods = list(args.methods or [m for m in METHODS if not (args.quick and m in SLOW)])
    runs = [("hybrid", None)] if "hybrid" in methods else []
    runs += [("hybrid", n) for n in args.hybrid_n_ctrl if "hybrid" in methods]
    runs += [(m, 8) for m in methods if m != "hybrid"]
    levels = LEVELS[:1] if args.quick else LEVELS
    load_start = load_average()
    con.print(f"[bold]{NAME}[/]  {machine_line(machine())}")
    con.print(
        f"runs {runs}, levels {list(levels)}, TOPP-RA grid {args.grid} points, dense check "
        f"{DENSE_HZ / 1e3:g} kHz, seed {args.seed}, cap {args.cap} evaluations, parapath "
        f"n_samples {args.n_samples or 'default'}"
    )
    robot = pp.default_robot()
    cases = []
    for i, pair in enumerate(PAIRS_DEG):
        for level in levels:
            c = Case(robot, i, pair, level)
            if np.any(c.limit <= c.hold_max):
                con.print(f"case {c.label} skipped: a limit is below the holding torque")
                continue
            cases.append(c)
    cases += random_cases(robot, args.random, args.seed, con)
    con.print(case_table(cases))

    t_start = time.perf_counter()
    results = {}
    for j, c in enumerate(cases):
        results[c.label] = run_case(tp, c, runs, args, con, first=j == 0)
    total = time.perf_counter() - t_start
    con.print(result_table(cases, results, args.grid))
    con.print(check_table(cases, results, args.grid))
    sb = next(iter(results.values()))["checks"].get("stock_vs_batched")
    if sb:
        con.print(
            f"torque callback, grid {sb['grid']}: toppra's per-point JointTorqueConstraint "
            f"{sb['stock_s']:.2f} s, batched {sb['batched_s']:.3f} s, parameters equal to "
            f"{sb['max_abs_diff_mNm']:.1e} mN m"
        )

    headline = {}
    for method, n_ctrl in runs:
        rows = [r for res in results.values() for r in res["parapath"]]
        rows = [r for r in rows if r["method"] == method and r["n_ctrl"] == n_ctrl]
        if not rows:
            con.print(f"{method} n_ctrl {n_ctrl}: no completed run (see the errors in the JSON)")
            continue
        summary = {
            "cases": len(results),  # a refused run counts as a miss
            "completed": len(rows),
            "pass_line": sum(r["target_line"] for r in rows),
            "pass_own": sum(r["target_own"] for r in rows),
            "pass_torque": sum(r["target_torque"] for r in rows),
            "pass_all": sum(
                r["target_line"] and r["target_own"] and r["target_torque"] for r in rows
            ),
            "median_wall_time_s": statistics.median(r["wall_time_s"] for r in rows),
            "median_cpu_time_s": statistics.median(r["cpu_time_s"] for r in rows),
            "worst_ratio": max(max(r["ratio"]) for r in rows),
        }
        headline[f"{method}/{n_ctrl or 'default'}"] = summary
        if method == "hybrid":
            n = summary["cases"]
            con.print(
                f"hybrid n_ctrl {n_ctrl or 'default'}: "
                f"T <= TOPP-RA line {summary['pass_line']}/{n}, "
                f"T <= {OWN_PATH_RATIO:g} x own retiming {summary['pass_own']}/{n}, "
                f"torque within {TORQUE_TOL:g} {summary['pass_torque']}/{n} (worst "
                f"{summary['worst_ratio']:.6f}); all three "
                f"[bold]{'PASS' if summary['pass_all'] == n else 'MISS'}[/] "
                f"({summary['pass_all']}/{n}); median wall time "
                f"{summary['median_wall_time_s']:.2f} s "
                f"({summary['median_cpu_time_s']:.2f} CPU-s, process time)"
            )
    con.print(f"benchmark wall time (cases): {total:.0f} s; load average {load_average()}")
    path = write_json(
        args.json,
        NAME,
        args,
        _plain(
            {
                "pairs_deg": PAIRS_DEG,
                "levels": list(levels),
                "time_bounds_s": TIME_BOUNDS_S,
                "time_guess_s": TIME_GUESS_S,
                "dense_hz": DENSE_HZ,
                "torque_tol": TORQUE_TOL,
                "own_path_ratio": OWN_PATH_RATIO,
                "toppra_torque_scale": TORQUE_SCALE,
                "toppra_grid": args.grid,
                "runs": runs,
                "n_samples": args.n_samples,
                "load_average_at_start": load_start,
                "benchmark_wall_time_s": total,
                "cases": [
                    {
                        "case": c.label,
                        "start_deg": c.start_deg,
                        "end_deg": c.end_deg,
                        "level": c.level,
                        "hold_start_Nm": c.hold_start,
                        "hold_end_Nm": c.hold_end,
                        "peak_guess_Nm": c.peak_guess,
                        "limit_Nm": c.limit,
                        "line_stroke_range_mm": c.stroke_range_mm,
                        "line_violations": c.line_violations,
                        **results[c.label],
                    }
                    for c in cases
                ],
                "headline": headline,
            }
        ),
    )
    con.print(f"JSON: {path}")


if __name__ == "__main__":
    main()
