"""What every command shares: exit codes, argument types, the console, tables, the robot option."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from ..core.errors import ParapathInputError

EXIT_OK = 0


EXIT_FAILED_CHECK = 1


EXIT_INPUT = 2


EXIT_INFEASIBLE = 3


EXIT_OS_ERROR = 4


EXIT_RUNS_FAILED = 5


EXIT_INTERNAL = 70


EXIT_INTERRUPTED = 130


EXIT_TERMINATED = 143


class _Infeasible(Exception):
    """The run finished, but its best design violates the constraints (exit 3)."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text} must be >= 0")
    return value


def _three(values: Sequence[float], what: str) -> list[float]:
    if len(values) != 3:
        got = " ".join(f"{v:g}" for v in values)
        raise ParapathInputError(f"expected 3 {what}, got {len(values)}: {got}")
    return list(values)


def _interactive(args: argparse.Namespace) -> bool:
    """Progress bars only for a terminal and without --quiet."""
    return not args.quiet and sys.stderr.isatty()


def _console():
    from rich.console import Console

    return Console(highlight=False, width=max(100, Console().width))


def _table(title: str, columns: Sequence[str], rows: Sequence[Sequence[str]]):
    from rich.table import Table

    t = Table(title=title)
    for c in columns:
        t.add_column(c, justify="right" if c != columns[0] else "left")
    for r in rows:
        t.add_row(*r)
    return t


def _robot(path: str | None):
    """CaPaMan's data for the CaPaMan-only commands (fk, ik)."""
    from ..robots import ROBOT_KINDS
    from ..robots.capaman.model import load_robot

    if path in ROBOT_KINDS and path != "capaman":
        raise ParapathInputError(
            f"--robot {path}: fk and ik are CaPaMan's commands for now; for the {path} use "
            "'parapath torques --robot', 'parapath verify --robot' or a config with "
            f'[robot] kind = "{path}"'
        )
    return load_robot(None if path == "capaman" else path)


def _check_angles_deg(robot, alpha_deg: Sequence[float], name: str):
    import numpy as np

    geo = robot.geometry
    lo, hi = math.degrees(geo.alpha_min), math.degrees(geo.alpha_max)
    for k, a in enumerate(alpha_deg, start=1):
        if not (lo <= a <= hi):
            raise ParapathInputError(
                f"{name} alpha{k} = {a:g} deg is outside the crank range [{lo:g}, {hi:g}] deg"
            )
    return np.radians(alpha_deg)


def _effort_unit(joint: Any) -> str:
    """N m for a revolute actuator, N for a prismatic one."""
    return "N m" if joint.kind.value == "revolute" else "N"


def _peak_table(act: Sequence[Any], peak: Any) -> tuple[tuple[str, ...], list[tuple[str, ...]]]:
    """Columns and rows of peak efforts: the unit in the header (``peak |tau| [N m]``,
    ``peak |force| [N]``) for one kind of actuator, in a column for a mix."""
    units = [_effort_unit(j) for j in act]
    if len(set(units)) == 1:
        head = "peak |tau| [N m]" if units[0] == "N m" else "peak |force| [N]"
        return ("actuator", head), [(j.label, f"{p:.5f}") for j, p in zip(act, peak, strict=True)]
    rows: list[tuple[str, ...]] = [
        (j.label, f"{p:.5f}", u) for j, p, u in zip(act, peak, units, strict=True)
    ]
    return ("actuator", "peak |effort|", "unit"), rows


def _optimizer_budget(args, cfg):
    return args.budget if args.budget is not None else cfg.budget


_OPTIMIZE_FILES = ("trajectory.csv", "result.json")


_PARETO_FILES = ("pareto.csv", "pareto.json", "pareto.png")


def _one_blas_thread(command):
    """The command with one BLAS thread (:func:`parapath.optimizers.api.one_blas_thread`):
    the bits of a sweep's run of the same config."""

    def run(args: argparse.Namespace) -> int:
        from ..optimizers.api import one_blas_thread

        with one_blas_thread():
            return int(command(args))

    return run


def _signal_name(exc: BaseException) -> str:
    import signal

    return signal.Signals(getattr(exc, "signum", signal.SIGINT)).name
