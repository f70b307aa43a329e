"""The entry point: run a command, turn every error into one line and an exit code."""

from __future__ import annotations

import atexit
import contextlib
import os
import sys
import warnings
from collections.abc import Sequence
from typing import NoReturn

from ..core.errors import ParapathInputError
from .common import (
    EXIT_INFEASIBLE,
    EXIT_INPUT,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_OS_ERROR,
    EXIT_TERMINATED,
    _Infeasible,
    _signal_name,
)
from .parser import build_parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``parapath`` console script; returns the exit code."""
    try:
        from ..reporting.folders import handle_signals

        with handle_signals():
            return _main(argv)
    except KeyboardInterrupt as exc:  # during start-up, before the handlers are in place
        print(f"parapath: interrupted ({_signal_name(exc)}) during start-up", file=sys.stderr)
        return EXIT_TERMINATED if _signal_name(exc) == "SIGTERM" else EXIT_INTERRUPTED


def run() -> NoReturn:
    """The ``parapath`` console script (and ``python -m parapath``): :func:`main`, then exit.

    The exit handlers run as usual (logging, multiprocessing, dask, ``weakref.finalize``)
    and the standard streams are flushed; the interpreter's teardown of the loaded modules
    after them is skipped (``os._exit``): with numba's compiled kernels loaded it took
    0.3 s after ``parapath paper`` (measured), against 0.02 s without it. Every file
    parapath writes is closed before :func:`main` returns.
    """
    code = main()
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):  # a closed pipe: nothing reaches it
            stream.flush()
    os._exit(code)


def _main(argv: Sequence[str] | None) -> int:
    from ..reporting.folders import interrupt_report

    try:
        with warnings.catch_warnings():
            # numpy's floating-point RuntimeWarnings on absurd input never reach the user:
            # every input is range-checked and every result checked for finiteness.
            warnings.simplefilter("ignore", RuntimeWarning)
            parser = build_parser()
            args = parser.parse_args(argv)
            return int(args.func(args))
    except ParapathInputError as exc:
        print(f"parapath: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except _Infeasible as exc:
        print(f"parapath: infeasible: {exc}", file=sys.stderr)
        return EXIT_INFEASIBLE
    except KeyboardInterrupt as exc:
        print(f"parapath: {interrupt_report(getattr(exc, 'signum', None))}", file=sys.stderr)
        return EXIT_TERMINATED if _signal_name(exc) == "SIGTERM" else EXIT_INTERRUPTED
    except OSError as exc:  # e.g. an unwritable output folder or a full disk
        what = f"{exc.strerror}: '{exc.filename}'" if exc.filename else str(exc)
        print(f"parapath: error: operating system: {what}", file=sys.stderr)
        return EXIT_OS_ERROR
    except MemoryError:
        print("parapath: error: out of memory", file=sys.stderr)
        return EXIT_OS_ERROR
    except Exception as exc:
        if os.environ.get("PARAPATH_TRACEBACK"):
            raise
        msg = " ".join(str(exc).split())[:300]
        print(
            f"parapath: internal error: {type(exc).__name__}: {msg} (please report it; "
            "PARAPATH_TRACEBACK=1 shows the traceback)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL
