"""The argument parser of ``parapath`` and its subcommands."""

from __future__ import annotations

import argparse
from typing import Any

from .common import _count, _number, _Parser
from .robot_commands import _cmd_animate, _cmd_fk, _cmd_ik, _cmd_info, _cmd_torques, _cmd_verify
from .run_commands import _cmd_delta, _cmd_optimize, _cmd_paper, _cmd_pareto, _cmd_sweep


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests)."""
    from ..core.version import __version__

    p = _Parser(
        prog="parapath",
        description="Energy- and time-optimal trajectories for parallel robots (CaPaMan, Delta).",
    )
    p.add_argument("--version", action="version", version=f"parapath {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add in (
        _add_fk,
        _add_ik,
        _add_torques,
        _add_info,
        _add_verify,
        _add_optimize,
        _add_pareto,
        _add_paper,
        _add_delta,
        _add_animate,
        _add_sweep,
    ):
        add(sub)
    return p


def _robot_opt(sp: argparse.ArgumentParser) -> None:
    sp.add_argument("--robot", metavar="FILE", help="robot TOML overriding the prototype")


def _force_opt(sp: argparse.ArgumentParser) -> None:
    sp.add_argument(
        "--force",
        action="store_true",
        help="write into a folder holding files parapath did not write: they are kept, "
        "only parapath's own files are replaced",
    )


# Method names are checked by minimize()/PaperSettings (one-line errors), so that
# building the parser does not import the optimizers (pymoo, scipy.optimize).
_METHODS = "hybrid, gaot, gaot_plus, ga, de, cmaes or slsqp"


def _add_fk(sub: Any) -> None:
    """The ``fk`` subcommand."""
    sp = sub.add_parser("fk", help="forward kinematics of crank angles (deg)")
    sp.add_argument("alpha_deg", nargs="+", type=_number, metavar="ALPHA_DEG")
    _robot_opt(sp)
    sp.set_defaults(func=_cmd_fk)


def _add_ik(sub: Any) -> None:
    """The ``ik`` subcommand."""
    sp = sub.add_parser("ik", help="every crank-angle solution for a platform centre (mm)")
    sp.add_argument("position_mm", nargs="+", type=_number, metavar="MM", help="X Y Z in mm")
    sp.add_argument("--near", nargs=3, type=_number, metavar="DEG", help="order by nearness")
    _robot_opt(sp)
    sp.set_defaults(func=_cmd_ik)


def _add_torques(sub: Any) -> None:
    """The ``torques`` subcommand."""
    sp = sub.add_parser("torques", help="peak torques and energies of a rest-to-rest move")
    sp.add_argument(
        "--start",
        nargs="+",
        type=_number,
        metavar="Q",
        help="one value per actuated joint, deg (revolute) or mm (prismatic); default: the "
        "robot's test move",
    )
    sp.add_argument("--end", nargs="+", type=_number, metavar="Q")
    sp.add_argument("--time", type=_number, default=2.0, metavar="S", help="travel time, s")
    sp.add_argument(
        "--min-singularity",
        type=_number,
        default=0.1,
        metavar="R",
        help="smallest singularity measure allowed along the move, in [0, 1) (default 0.1; "
        "an MJCF robot's measure is scaled differently: 0 turns the check off)",
    )
    sp.add_argument(
        "--robot", metavar="KIND|FILE", help="capaman (default), delta, or a robot TOML"
    )
    sp.add_argument(
        "--regeneration",
        choices=("none", "bus", "full"),
        help="regeneration mode of the drives (default: the robot TOML's [actuators])",
    )
    sp.set_defaults(func=_cmd_torques)


def _add_info(sub: Any) -> None:
    """The ``info`` subcommand."""
    sp = sub.add_parser(
        "info", help="audit of an MJCF/URDF robot: mobility, internal motions, task keys"
    )
    sp.add_argument("robot", metavar="CONFIG|ROBOTFILE")
    sp.set_defaults(func=_cmd_info)


def _add_verify(sub: Any) -> None:
    """The ``verify`` subcommand."""
    sp = sub.add_parser("verify", help="physics checks and MuJoCo agreement (PASS/FAIL)")
    sp.add_argument("--seed", type=_count, default=0)
    sp.add_argument("--no-simulation", action="store_true", help="skip the tracking demo")
    sp.add_argument(
        "--robot",
        metavar="KIND|FILE",
        help="capaman (default), delta, or a robot TOML (top-level kind = ..., overrides)",
    )
    sp.set_defaults(func=_cmd_verify)


def _add_optimize(sub: Any) -> None:
    """The ``optimize`` subcommand."""
    sp = sub.add_parser("optimize", help="optimise a task given by a TOML config")
    sp.add_argument("config", metavar="CONFIG.toml")
    sp.add_argument(
        "--report",
        action="store_true",
        help="also write report.html with joint and effort figures (deg/mm, N m/N)",
    )
    sp.add_argument("--out", metavar="DIR")
    sp.add_argument("--method", metavar="METHOD", help=_METHODS)
    sp.add_argument("--seed", type=_count)
    sp.add_argument("--budget", type=_count, metavar="N", help="evaluation budget")
    sp.add_argument("--quiet", action="store_true")
    _force_opt(sp)
    sp.set_defaults(func=_cmd_optimize)


def _add_pareto(sub: Any) -> None:
    """The ``pareto`` subcommand."""
    sp = sub.add_parser("pareto", help="energy-time front of a TOML config")
    sp.add_argument("config", metavar="CONFIG.toml")
    sp.add_argument("--out", metavar="DIR")
    sp.add_argument("--seed", type=_count)
    sp.add_argument(
        "--method",
        choices=("continuation", "nsga2"),
        default="continuation",
        help="epsilon-constraint continuation in T (default) or NSGA-II",
    )
    sp.add_argument("--points", type=_count, default=12, help="travel times (continuation)")
    sp.add_argument(
        "--starts",
        type=_count,
        default=3,
        help="hybrid solves for each end of the continuation, the best kept (default 3)",
    )
    sp.add_argument("--pop", type=_count, default=60)
    sp.add_argument("--generations", type=_count, default=80)
    sp.add_argument("--quiet", action="store_true")
    _force_opt(sp)
    sp.set_defaults(func=_cmd_pareto)


def _add_paper(sub: Any) -> None:
    """The ``paper`` subcommand."""
    sp = sub.add_parser("paper", help="reproduce Table 2 and Figures 5-10 of the paper")
    sp.add_argument("--out", default="results/paper", metavar="DIR")
    sp.add_argument("--seed", type=_count, default=0)
    sp.add_argument("--method", default="hybrid", metavar="METHOD", help=_METHODS)
    sp.add_argument("--budget", type=_count, metavar="N", help="evaluation budget per case")
    sp.add_argument("--quick", action="store_true", help="small Pareto/GAOT budgets, no MuJoCo")
    sp.add_argument("--quiet", action="store_true")
    _force_opt(sp)
    sp.set_defaults(func=_cmd_paper)


def _add_delta(sub: Any) -> None:
    """The ``delta`` subcommand."""
    sp = sub.add_parser(
        "delta", help="the Delta pick-and-place cycle for a range of weightings, with the front"
    )
    sp.add_argument("--out", default="results/delta", metavar="DIR")
    sp.add_argument("--seed", type=_count, default=0)
    sp.add_argument("--method", default="hybrid", metavar="METHOD", help=_METHODS)
    sp.add_argument(
        "--budget", type=_count, metavar="N", help="evaluation budget per move (default 2000)"
    )
    sp.add_argument("--quick", action="store_true", help="budget 300 per move, front 16 x 6")
    sp.add_argument("--quiet", action="store_true")
    _force_opt(sp)
    sp.set_defaults(func=_cmd_delta)


def _add_animate(sub: Any) -> None:
    """The ``animate`` subcommand."""
    sp = sub.add_parser(
        "animate", help="3D animation (GIF, or MP4 with ffmpeg) of a result folder's motion"
    )
    sp.add_argument("result_dir", metavar="RESULT_DIR", help="a folder holding result.json")
    sp.add_argument(
        "--out", metavar="FILE", help="a .gif or .mp4 (default RESULT_DIR/animation.gif)"
    )
    sp.add_argument("--fps", type=_count, default=20, metavar="N", help="frames per second")
    sp.add_argument(
        "--duration", type=_number, metavar="S", help="playback length, s (default: real time)"
    )
    sp.add_argument(
        "--layout",
        choices=("side", "overlay"),
        default="side",
        help="guess and optimum side by side (default) or overlaid",
    )
    sp.set_defaults(func=_cmd_animate)


def _add_sweep(sub: Any) -> None:
    """The ``sweep`` subcommand."""
    sp = sub.add_parser(
        "sweep", help="many optimisations over axes of config values, on Dask (resumable)"
    )
    sp.add_argument("sweep", metavar="SWEEP.toml")
    sp.add_argument("--out", metavar="DIR", help="default: results/<SWEEP stem>")
    sp.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="a Dask scheduler (tcp://HOST:PORT), or 'sequential' (in this process); "
        "default: a local cluster",
    )
    sp.add_argument(
        "--scheduler-timeout",
        type=_number,
        metavar="S",
        help="longest wait for the --scheduler to answer (connection and handshake), s "
        "(default $PARAPATH_SCHEDULER_TIMEOUT, else 20)",
    )
    sp.add_argument(
        "--workers", type=_count, metavar="N", help="local cluster size (default: one per core)"
    )
    sp.add_argument("--quiet", action="store_true")
    _force_opt(sp)
    sp.set_defaults(func=_cmd_sweep)
