"""Shared helpers of the benchmark scripts: timing, machine description, JSON and tables.

Not part of the package and never run by the test suite. Every script writes its results
as JSON (``--json``, default ``benchmarks/results/<name>.json``) and prints rich tables.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console

RESULTS_DIR = Path(__file__).resolve().parent / "results"


def console() -> Console:
    """A console wide enough for the tables when the output is not a terminal."""
    c = Console()
    if not c.is_terminal:
        c = Console(width=180)
    return c


def parser(name: str, description: str) -> argparse.ArgumentParser:
    """Argument parser with the flags every benchmark has: --quick, --json, --seed."""
    ap = argparse.ArgumentParser(prog=f"{name}.py", description=description)
    ap.add_argument("--quick", action="store_true", help="fast smoke run (fewer repeats)")
    ap.add_argument(
        "--json",
        default=str(RESULTS_DIR / f"{name}.json"),
        help=f"where to write the results (default: benchmarks/results/{name}.json)",
    )
    ap.add_argument("--seed", type=int, default=0, help="seed of all random inputs")
    return ap


def machine() -> dict[str, Any]:
    """The machine and software the numbers were measured on.

    CPU model, cores, clock, the load average now and when the benchmark started (other
    processes share the CPUs: the numbers are noisier when it is high), Python and package
    versions, and numba's threads (the compiled kernels' parallel driver uses them).
    """
    from parapath.optimizers.base import package_versions

    return {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": _cpu_model() or platform.processor(),
        "cpu_count": os.cpu_count(),
        "cpus_usable": _cpus_usable(),
        "cpu_mhz": _cpu_mhz(),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "versions": package_versions(),
        "numba_threads": _numba_threads(),
        "NUMBA_NUM_THREADS": os.environ.get("NUMBA_NUM_THREADS"),
        "numpy_kernel_threads": _numpy_kernel_threads(),
        "PARAPATH_THREADS": os.environ.get("PARAPATH_THREADS"),
        "load_average_1_5_15min": load_average(),
        "load_average_at_start": LOAD_AT_START,
    }


#: The load average when this module was imported (a benchmark's start).
LOAD_AT_START: list[float] | None = None


def load_average() -> list[float] | None:
    """System load (other processes share the CPUs: the numbers are noisier when high)."""
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:  # pragma: no cover - not on every platform
        return None


LOAD_AT_START = load_average()


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return ""


def _cpus_usable() -> int | None:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not on every platform
        return os.cpu_count()


def _cpu_mhz() -> dict[str, float | None]:
    """Current clock (mean over the cores, /proc/cpuinfo) and the maximum (cpufreq), MHz."""
    now: list[float] = []
    try:
        with open("/proc/cpuinfo") as fh:
            now = [float(line.split(":", 1)[1]) for line in fh if line.startswith("cpu MHz")]
    except (OSError, ValueError):
        pass
    top = None
    with contextlib.suppress(OSError, ValueError):
        top = int(Path("/sys/devices/system/cpu/cpu0/cpufreq/cpuinfo_max_freq").read_text()) / 1e3
    return {"current": round(sum(now) / len(now), 1) if now else None, "max": top}


def _numpy_kernel_threads() -> int | None:
    """Threads of the numpy kernels' chunk pool (``PARAPATH_THREADS``)."""
    try:
        from parapath.core.chunks import _threads

        return _threads()
    except Exception:  # pragma: no cover - informative only
        return None


def _numba_threads() -> dict[str, Any] | None:
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is a dependency
        return None
    return {
        "version": numba.__version__,
        "threads": numba.get_num_threads(),
        "max": numba.config.NUMBA_NUM_THREADS,
        "layer": numba.config.THREADING_LAYER,
    }


def time_call(
    fn: Callable[[], Any], *, repeat: int = 5, min_time: float = 0.2
) -> dict[str, float]:
    """timeit-style timing: calibrate a loop count, then ``repeat`` timed loops.

    The loop count is the smallest power of ten (times 1, 2 or 5) for which one loop takes
    at least ``min_time`` seconds, like ``timeit.Timer.autorange``. Returns the best and
    median seconds per call over the repeats, the loop count and the repeat count.
    """
    fn()  # warm-up (caches, lazy imports, thread pool)
    number, base = 1, 1
    while number < 10**7:
        if _loop(fn, number) >= min_time:
            break
        for k in (2, 5, 10):  # 1, 2, 5, 10, 20, 50, ... like timeit.Timer.autorange
            if base * k > number:
                number = base * k
                break
        if number == base * 10:
            base = number
    per_call = [_loop(fn, number) / number for _ in range(repeat)]
    return {
        "best_s": min(per_call),
        "median_s": statistics.median(per_call),
        "number": number,
        "repeat": repeat,
    }


def _loop(fn: Callable[[], Any], number: int) -> float:
    t0 = time.perf_counter()
    for _ in range(number):
        fn()
    return time.perf_counter() - t0


def run_in_src(src: str, module: str, call: str) -> dict:
    """``module.call`` (a benchmark function returning a JSON-ready dict) run in a
    subprocess on another source tree (``PYTHONPATH=src``: the "before" rows of a
    before/after benchmark, same machine, same run); ``{"error": ...}`` if it fails."""
    import subprocess

    code = (
        f"import json, sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
        f"import {module} as b; print(json.dumps(b.{call}))"
    )
    env = dict(os.environ, PYTHONPATH=src)
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=False
    )
    if out.returncode != 0:
        return {"error": out.stderr.strip()[-400:]}
    return json.loads(out.stdout.strip().splitlines()[-1])


def verdict(value: float, target: float, higher_is_better: bool = True) -> str:
    """PASS or MISS against a target."""
    ok = value >= target if higher_is_better else value <= target
    return "PASS" if ok else "MISS"


def write_json(path: str | Path, name: str, args: argparse.Namespace, payload: dict) -> Path:
    """Write the results with the command line, date and machine; returns the path."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    record = {
        "benchmark": name,
        "command": " ".join([Path(sys.executable).name, *sys.argv]),
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
        "quick": bool(getattr(args, "quick", False)),
        "seed": getattr(args, "seed", None),
        "machine": machine(),
        **payload,
    }
    with p.open("w") as fh:
        json.dump(record, fh, indent=2, default=_json_default)
        fh.write("\n")
    console().print(f"measured on: {machine_line(record['machine'])}; {record['date']}")
    return p


def _json_default(o: Any) -> Any:
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def si(x: float) -> str:
    """A rate such as 2.31e6 as '2.31 M'."""
    for scale, unit in ((1e9, " G"), (1e6, " M"), (1e3, " k")):
        if abs(x) >= scale:
            return f"{x / scale:.3g}{unit}"
    return f"{x:.3g}"


def machine_line(m: dict[str, Any]) -> str:
    """One-line description of the machine for the console (what every table names)."""
    mhz = m.get("cpu_mhz") or {}
    nb = m.get("numba_threads") or {}
    return (
        f"{m['processor']} | {m['cpu_count']} CPUs ({m.get('cpus_usable')} usable)"
        f" | {mhz.get('current')} MHz (max {mhz.get('max')}) | {m['platform']}"
        f" | python {m['python']} | numpy {m['numpy']} | numba {nb.get('version')}"
        f" {nb.get('threads')} threads | numpy kernels {m.get('numpy_kernel_threads')} threads"
        f" | load avg {m['load_average_1_5_15min']}"
        f" (at start {m.get('load_average_at_start')})"
    )
