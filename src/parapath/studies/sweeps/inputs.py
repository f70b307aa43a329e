"""A sweep run's identity: its resolved config, every file it reads by content, the
parapath version and the kernel choice (``docs/sweeps.md``, "Resume").

A run is done on resume only if its key is unchanged, so the key must change whenever the
run's result could: a robot file (a robot TOML, its ``[actuators]`` drive data, the MJCF file
it names), every file an MJCF model ``<include>``s and the meshes, textures and height fields
it names, the parapath version (its models and optimisers), and which evaluation kernel runs
(numba's compiled kernel agrees with numpy's to 1e-12, not to the bit).

Standard library only (the robot and kernel modules are imported when needed).
"""

from __future__ import annotations

import copy
import hashlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ...core.errors import ParapathInputError

__all__ = ["run_identity"]


def _digest(path: Path, cache: dict[Path, str]) -> str:
    """SHA-256 of a file's content ("missing" when it cannot be read), once per call."""
    if path not in cache:
        h = hashlib.sha256()
        try:
            with path.open("rb") as fh:
                for block in iter(lambda: fh.read(1 << 20), b""):
                    h.update(block)
            cache[path] = h.hexdigest()
        except OSError:
            cache[path] = "missing"
    return cache[path]


def _robot_files(robot: Mapping[str, Any]) -> list[Path]:
    """The files a config's robot section makes a run read, its ``file`` first."""
    from ...core.validation import read_toml
    from ...robots.mjcf.files import mjcf_input_files

    path = Path(robot["file"])
    try:
        if robot.get("kind") == "mjcf":
            return mjcf_input_files(path)
        raw = read_toml(path, "robot file")
        data = raw.get("robot", raw)
        if isinstance(data, Mapping) and data.get("kind") == "mjcf":
            xml = data.get("file")
            if isinstance(xml, str):
                return [path, *mjcf_input_files(path.parent / xml)]
    except ParapathInputError:
        pass  # the run is refused, naming the file (problem_from_config)
    return [path]


def _kernel() -> str:
    from ...kernels import kernel_choice, numba_available

    try:
        choice = kernel_choice()
    except ValueError:
        return "invalid"  # refused by the run, naming it
    return f"{choice}, numba {'available' if numba_available() else 'missing'}"


def run_identity(
    resolved: Mapping[str, Any], cache: dict[Path, str] | None = None
) -> dict[str, Any]:
    """What a run's key hashes: the resolved config with its robot file replaced by the
    content digests of every file the run reads, plus the parapath version and kernel.

    Parameters
    ----------
    resolved : mapping
        A run's resolved config (the robot file an absolute path).
    cache : dict, optional
        Path -> digest, shared by the runs of one sweep (each file read once).
    """
    from ... import __version__

    cache = {} if cache is None else cache
    identity = copy.deepcopy(dict(resolved))
    rob = identity.get("robot", {})
    if isinstance(rob, dict) and isinstance(rob.get("file"), str):
        files = _robot_files(rob)
        # By content, not by path: the sweep may move, the key stays.
        rob["file"] = {
            "sha256": _digest(files[0], cache),
            "reads": sorted(_digest(p, cache) for p in files[1:]),
        }
    return {"config": identity, "parapath": __version__, "kernel": _kernel()}
