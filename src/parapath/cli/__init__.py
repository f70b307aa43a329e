"""Command-line interface: ``parapath fk | ik | torques | verify | optimize | pareto | paper |
delta | animate | sweep``.

Angles and lengths are in degrees and millimetres here; bad input gives a one-line error
(exit code 2) naming the value and the allowed range, never a traceback. Exit codes
(README, "Command line"): 0 success, 1 a verification check failed, 2 bad input, 3 the
result is infeasible, 4 an operating-system error (reading or writing files, memory), 5 a
sweep finished but some of its runs failed, 70 an internal error, 130 interrupted
(SIGINT, Ctrl-C), 143 terminated (SIGTERM).

Only the standard library is imported at start-up, so that Ctrl-C while numpy loads is
one line too."""

from .common import (
    EXIT_FAILED_CHECK,
    EXIT_INFEASIBLE,
    EXIT_INPUT,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_OS_ERROR,
    EXIT_RUNS_FAILED,
    EXIT_TERMINATED,
)
from .main import main
from .parser import build_parser

__all__ = [
    "EXIT_FAILED_CHECK",
    "EXIT_INFEASIBLE",
    "EXIT_INPUT",
    "EXIT_INTERNAL",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_OS_ERROR",
    "EXIT_RUNS_FAILED",
    "EXIT_TERMINATED",
    "build_parser",
    "main",
]
