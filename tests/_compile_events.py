"""A fresh Python process on an empty numba cache that records what numba compiles: the
tests of the first compile (``test_compile_shared.py``, ``test_compile_ahead.py``)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

SRC = Path(__file__).resolve().parents[1] / "src"

#: Put before a script: ``compiled`` lists the qualified names numba compiles, in order
#: (its compile events).
RECORDER = """
import json, sys
from numba.core import event
compiled = []
class Names(event.Listener):
    def on_start(self, e):
        compiled.append(e.data["dispatcher"].py_func.__qualname__)
    def on_end(self, e):
        pass
event.register("numba:compile", Names())
"""


def run_cold(script: str, cache: Path) -> Any:
    """:data:`RECORDER` and ``script`` in a fresh process with ``NUMBA_CACHE_DIR=cache``;
    the JSON the script writes to stdout."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(SRC)}
    out = subprocess.run(
        [sys.executable, "-c", RECORDER + script],
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)
