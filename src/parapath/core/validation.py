"""Input validation shared by the command line, the config files and the Python API.

Every ``check_*`` function either returns the value in its canonical form (``int``,
``float``, a normalised tuple, a float array) or raises :class:`ParapathInputError` (a
``ValueError``) whose one-line message names the value, the allowed range with its reason,
and what to do. The limits below are documented in ``docs/outputs.md`` ("Limits").

This module imports only numpy and the standard library.
"""

from __future__ import annotations

import itertools
import math
import numbers
import os
import stat
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ParapathInputError

__all__ = [
    "LIMITS",
    "MAX_INPUT_FILE_BYTES",
    "METHOD_OPTIONS",
    "check_budget",
    "check_design_array",
    "check_gravity",
    "check_guess_shape",
    "check_inertia_scale",
    "check_input_file",
    "check_int",
    "check_length",
    "check_mass",
    "check_n_ctrl",
    "check_n_samples",
    "check_nesting",
    "check_options",
    "check_path_length",
    "check_real",
    "check_regular_file",
    "check_seed",
    "check_travel_time",
    "check_weights",
]

#: Largest config or robot file read, bytes (the shipped files are about 2 KB).
MAX_INPUT_FILE_BYTES = 1 << 20

#: Deepest nesting of tables and arrays in a config, robot or sweep file, or a config
#: mapping (the layouts nest at most 4 levels; Python's parsers recurse once per level, so a
#: 1 kB file nested 500 deep would exhaust the interpreter's stack).
MAX_NESTING = 32

#: (lowest, highest, reason) of every bounded setting.
LIMITS: dict[str, tuple[float, float, str]] = {
    "n_ctrl": (
        5,
        200,
        "the design vector has 3 (n_ctrl - 4) + 1 entries and SLSQP's cost grows with its cube",
    ),
    "n_samples": (11, 20001, "20001 samples resolve a 3 s move to 0.15 ms; memory grows with N"),
    "travel_time_s": (
        1e-3,
        1e3,
        "a 1 ms move already needs 2e4 N m on CaPaMan and shorter ones lose the energy to "
        "round-off; over 1000 s trajectory.csv would exceed 1e6 rows at 1 kHz",
    ),
    "guess_shape": (
        -3.0,
        3.0,
        "for |c| <= 3 the guess 3u^2 - 2u^3 + c u^2 (1 - u)^2 is monotone, so it stays "
        "between the start and end angles and inside the crank limits",
    ),
    "pop_size": (4, 10000, "selection and crossover need 4 individuals; 10000 is a week of CPU"),
    "generations": (1, 100000, "100000 generations of 4 individuals are days of CPU"),
    "budget": (1, 10**9, "1e9 evaluations are over a day of CPU"),
    "max_iter": (1, 100000, "SLSQP converges in tens of iterations"),
    "seed": (0, 2**32 - 2, "pymoo seeds numpy's legacy 32-bit generator with seed + 1"),
    "length_m": (1e-3, 10.0, "links under 1 mm or over 10 m are not a CaPaMan-like robot"),
    "mass_kg": (0.0, 1e3, "a body over 1000 kg on a desktop-size robot is a unit error"),
    "inertia_kg_m2": (0.0, 1e3, "an inertia over 1000 kg m^2 is a unit error"),
    "com_m": (-10.0, 10.0, "a centre of mass over 10 m from its body frame is a unit error"),
    "gravity_m_s2": (0.0, 100.0, "100 m/s^2 is ten times Earth's gravity"),
    "position_m": (-10.0, 10.0, "a platform position over 10 m from the base is a unit error"),
    "path_margin_m": (0.0, 1.0, "a clearance over 1 m is a unit error"),
    "via_tolerance_m": (
        1e-6,
        1.0,
        "below 1 um a via point is below the accuracy of a robot; over 1 m it is a unit error",
    ),
    "path_items": (1, 32, "each box or via point is one more constraint block per sample"),
}

#: The ``options`` each method of :func:`parapath.minimize` uses.
METHOD_OPTIONS: dict[str, tuple[str, ...]] = {
    "hybrid": ("global_generations", "global_pop", "refine", "smoothing"),
    "gaot": ("generations", "pop_size"),
    "gaot_plus": ("generations", "pop_size"),
    "ga": ("generations", "pop_size"),
    "de": ("generations", "pop_size"),
    "cmaes": ("generations", "pop_size"),
    "slsqp": ("max_iter", "refine", "smoothing"),
}

_OPTION_LIMITS = {
    "pop_size": "pop_size",
    "global_pop": "pop_size",
    "generations": "generations",
    "global_generations": "generations",
    "max_iter": "max_iter",
}


def _reason(key: str) -> str:
    return LIMITS[key][2]


def check_int(
    name: str, value: Any, lo: int | None = None, hi: int | None = None, reason: str = ""
) -> int:
    """An integer (Python or numpy, not bool, not 11.5) within [lo, hi]; returns ``int``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ParapathInputError(f"{name} = {value!r} must be an integer")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        rng = f"[{lo}, {hi}]" if hi is not None else f">= {lo}"
        if lo is None:
            rng = f"<= {hi}"
        why = f" ({reason})" if reason else ""
        raise ParapathInputError(f"{name} = {v} is outside the allowed range {rng}{why}")
    return v


def check_real(
    name: str,
    value: Any,
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    unit: str = "",
    reason: str = "",
) -> float:
    """A finite real number (not bool, not complex, not a string) within its range."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParapathInputError(f"{name} = {value!r} must be a real number")
    u = f" {unit}" if unit else ""
    try:
        v = float(value)
    except OverflowError:
        raise ParapathInputError(f"{name} = {value!r}{u} is too large to be a float") from None
    if not math.isfinite(v):
        raise ParapathInputError(f"{name} = {v!r}{u} must be finite")
    bad = (lo is not None and (v <= lo if lo_open else v < lo)) or (hi is not None and v > hi)
    if bad:
        left = "(" if lo_open else "["
        rng = f"{left}{lo:g}, {hi:g}]" if lo is not None and hi is not None else ""
        if hi is None:
            rng = f"> {lo:g}" if lo_open else f">= {lo:g}"
        elif lo is None:
            rng = f"<= {hi:g}"
        why = f" ({reason})" if reason else ""
        raise ParapathInputError(f"{name} = {v:g}{u} is outside the allowed range {rng}{u}{why}")
    return v


def _limited_int(name: str, value: Any, key: str, lo: int | None = None) -> int:
    low, high, why = LIMITS[key]
    return check_int(name, value, int(low if lo is None else lo), int(high), why)


def check_seed(seed: Any, name: str = "seed") -> int:
    """A seed: an integer in [0, 2^32 - 2]."""
    return _limited_int(name, seed, "seed")


def check_budget(budget: Any, name: str = "budget") -> int | None:
    """An evaluation budget: ``None`` (the method's default) or an integer in [1, 1e9]."""
    if budget is None:
        return None
    if isinstance(budget, float) and budget.is_integer():
        budget = int(budget)
    return _limited_int(name, budget, "budget")


def check_n_ctrl(n_ctrl: Any, minimum: int = 5, name: str = "n_ctrl") -> int:
    """Control points per crank: an integer in [minimum, 200]."""
    return _limited_int(name, n_ctrl, "n_ctrl", lo=minimum)


def check_n_samples(n_samples: Any, name: str = "n_samples") -> int:
    """Quadrature samples: an odd integer in [11, 20001] (composite Simpson)."""
    n = _limited_int(name, n_samples, "n_samples")
    if n % 2 == 0:
        raise ParapathInputError(f"{name} = {n} must be odd (composite Simpson rule)")
    return n


def check_travel_time(value: Any, name: str = "travel time") -> float:
    """A travel time in [1e-3, 1e3] s."""
    lo, hi, why = LIMITS["travel_time_s"]
    return check_real(name, value, lo, hi, unit="s", reason=why)


def check_guess_shape(value: Any, name: str = "guess_shape") -> float:
    """The guess polynomial's shape parameter c, in [-3, 3]."""
    lo, hi, why = LIMITS["guess_shape"]
    return check_real(name, value, lo, hi, reason=why)


def check_weights(weights: Any, name: str = "weights") -> tuple[float, float]:
    """Two finite weights >= 0, not both zero; returned normalised to sum to one.

    The weights are divided by the larger one before summing, so values near the float
    limit (1e308) do not overflow.
    """
    seq = isinstance(weights, Sequence | np.ndarray)
    if isinstance(weights, str | bytes | Mapping) or not seq:
        raise ParapathInputError(f"{name} = {weights!r} must be two numbers (w1, w2)")
    if len(weights) != 2:
        raise ParapathInputError(
            f"{name} = {list(weights)!r} must be exactly two numbers (w1, w2), e.g. (0.8, 0.2)"
        )
    w = [check_real(f"{name}[{i}]", v, 0.0) for i, v in enumerate(weights)]
    top = max(w)
    if top <= 0.0:
        raise ParapathInputError(f"{name} = {w!r} are both zero: give e.g. (0.8, 0.2)")
    a, b = w[0] / top, w[1] / top
    return (a / (a + b), b / (a + b))


def check_length(name: str, value: Any) -> float:
    """A link length or radius, m, in [1 mm, 10 m]."""
    lo, hi, why = LIMITS["length_m"]
    return check_real(name, value, lo, hi, unit="m", reason=why)


def check_path_length(name: str, value: Any, key: str, unit: str = "m") -> float:
    """A path clearance or tolerance (``LIMITS[key]``, in m), given in ``unit`` (m or mm);
    returns the value in that unit."""
    lo, hi, why = LIMITS[key]
    f = 1e3 if unit == "mm" else 1.0
    return check_real(name, value, lo * f, hi * f, unit=unit, reason=why)


def check_mass(name: str, value: Any) -> float:
    """A body mass, kg, in [0, 1000]."""
    lo, hi, why = LIMITS["mass_kg"]
    return check_real(name, value, lo, hi, unit="kg", reason=why)


def check_inertia_scale(name: str, inertia: np.ndarray) -> None:
    """Every entry of an inertia tensor within 1000 kg m^2 in magnitude."""
    _, hi, why = LIMITS["inertia_kg_m2"]
    big = float(np.max(np.abs(inertia))) if np.size(inertia) else 0.0
    if big > hi:
        raise ParapathInputError(
            f"{name} has an entry of {big:g} kg m^2, outside the allowed [-{hi:g}, {hi:g}] "
            f"kg m^2 ({why})"
        )


def check_com(name: str, com: np.ndarray) -> None:
    """A centre of mass within 10 m of its body frame's origin (each coordinate)."""
    _, hi, why = LIMITS["com_m"]
    big = float(np.max(np.abs(com))) if np.size(com) else 0.0
    if big > hi:
        raise ParapathInputError(
            f"{name} has a coordinate of {big:g} m, outside the allowed [-{hi:g}, {hi:g}] m "
            f"({why})"
        )


def check_gravity(vector: np.ndarray, name: str = "gravity") -> None:
    """A gravity vector of magnitude <= 100 m/s^2 (zero gravity is allowed)."""
    _, hi, why = LIMITS["gravity_m_s2"]
    norm = float(np.linalg.norm(vector))
    if norm > hi:
        raise ParapathInputError(
            f"{name} has magnitude {norm:g} m/s^2, over the allowed {hi:g} m/s^2 ({why})"
        )


def check_options(method: str, options: Mapping[str, Any] | None) -> dict[str, Any]:
    """Validate ``minimize(options=...)`` for a method: known keys, sane values.

    Unknown keys and keys the method does not use are errors naming the allowed keys.
    ``smoothing`` must be a non-empty sequence of (relative smoothing >= 0, iterations >= 1)
    pairs.
    """
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ParapathInputError(f"options = {options!r} must be a dict")
    allowed = METHOD_OPTIONS[method]
    out: dict[str, Any] = {}
    for key, value in options.items():
        if key not in allowed:
            raise ParapathInputError(
                f"option {key!r} is not used by method {method!r}; it takes: {', '.join(allowed)}"
            )
        if key == "smoothing":
            out[key] = _check_schedule(value)
        elif key == "refine":
            out[key] = _check_refine(value)
        else:
            out[key] = _limited_int(f"option {key!r}", value, _OPTION_LIMITS[key])
    return out


def _check_refine(value: Any) -> str | tuple[int, ...]:
    """``refine``: "auto", "off", or increasing control-point counts (5 to 1000)."""
    if isinstance(value, str):
        if value in ("auto", "off"):
            return value
    elif isinstance(value, Sequence) and 0 < len(value) <= 20:
        counts = tuple(_limited_int(f"refine[{i}]", v, "n_ctrl") for i, v in enumerate(value))
        if all(b > a for a, b in itertools.pairwise(counts)):
            return counts
    raise ParapathInputError(
        f"option 'refine' = {value!r} is not allowed: use 'auto', 'off' or an increasing "
        "list of at most 20 control-point counts, e.g. [16, 32]"
    )


def _check_schedule(value: Any) -> tuple[tuple[float, int], ...]:
    what = "option 'smoothing' must be a non-empty list of (relative smoothing, iterations)"
    if isinstance(value, str | bytes) or not isinstance(value, Sequence) or len(value) == 0:
        raise ParapathInputError(f"{what}, got {value!r}")
    if len(value) > 100:
        raise ParapathInputError(f"{what} pairs, at most 100 of them; got {len(value)}")
    stages = []
    for i, stage in enumerate(value):
        if isinstance(stage, str | bytes) or not isinstance(stage, Sequence) or len(stage) != 2:
            raise ParapathInputError(f"{what} pairs; stage {i} is {stage!r}")
        rel = check_real(f"smoothing[{i}][0]", stage[0], 0.0, 1.0)
        iters = _limited_int(f"smoothing[{i}][1]", stage[1], "max_iter")
        stages.append((rel, iters))
    return tuple(stages)


def check_design_array(x: Any, n_var: int, name: str = "design array") -> np.ndarray:
    """A real, finite design array (n_var,) or (P, n_var) with T > 0; returns (P, n_var).

    Complex input is refused (the imaginary part would be dropped silently).
    """
    arr = np.asarray(x)
    if arr.dtype.kind == "c":
        raise ParapathInputError(f"{name} is complex ({arr.dtype}); give real numbers")
    if arr.dtype.kind not in "biuf":
        raise ParapathInputError(f"{name} has dtype {arr.dtype}; give real numbers")
    arr = arr.astype(float, copy=False)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != n_var:
        raise ParapathInputError(f"{name} has shape {np.shape(x)}; expected (P, {n_var})")
    if not np.all(np.isfinite(arr)):
        raise ParapathInputError(f"{name} contains non-finite values")
    if arr.shape[0] and not np.all(arr[:, -1] > 0.0):
        t = float(arr[:, -1].min())
        raise ParapathInputError(
            f"{name} has travel time T = {t:g} s (last column): T must be > 0"
        )
    return arr


def check_nesting(data: Any, what: str, limit: int = MAX_NESTING) -> None:
    """Refuse tables and arrays nested deeper than ``limit`` levels (one line naming
    ``what``); walks the data without recursion."""
    stack: list[tuple[Any, int]] = [(data, 0)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, Mapping):
            children: Any = node.values()
        elif isinstance(node, list | tuple):
            children = node
        else:
            continue
        if depth >= limit:
            raise ParapathInputError(
                f"{what} nests tables or arrays over {limit} levels deep (a config nests 4): "
                "is it the right file?"
            )
        stack.extend((c, depth + 1) for c in children)


def check_regular_file(path: Path, what: str, kind: str) -> os.stat_result:
    """The ``stat`` of a regular file; one line naming a missing file, a directory
    (``not a {kind} file``), a device or pipe, an unreadable path."""
    try:
        st = path.stat()
    except FileNotFoundError:
        raise ParapathInputError(f"{what} '{path}' does not exist") from None
    except OSError as exc:
        raise ParapathInputError(f"{what} '{path}' cannot be read: {exc.strerror}") from None
    if stat.S_ISDIR(st.st_mode):
        raise ParapathInputError(f"{what} '{path}' is a directory, not a {kind} file")
    if not stat.S_ISREG(st.st_mode):
        raise ParapathInputError(f"{what} '{path}' is not a regular file (a device or a pipe?)")
    return st


def check_input_file(path: str | os.PathLike[str], what: str, kind: str = "TOML") -> str:
    """Read a small UTF-8 text file (config, robot, a sweep's CSV axis); returns its text.

    Refuses, with one line naming the file: a missing file, a folder, anything that is not
    a regular file (``/dev/zero``, a FIFO), a file over 1 MiB, an unreadable file, and
    binary or non-UTF-8 content. ``kind`` names the format in the messages ("TOML", "CSV").
    """
    p = Path(path)
    st = check_regular_file(p, what, kind)
    limit = MAX_INPUT_FILE_BYTES
    if st.st_size > limit:
        raise ParapathInputError(
            f"{what} '{p}' has {st.st_size} bytes, over the {limit} bytes allowed for a "
            f"{kind} file (is it the right file?)"
        )
    try:
        with p.open("rb") as fh:
            data = fh.read(limit + 1)
    except PermissionError:
        raise ParapathInputError(
            f"{what} '{p}' cannot be read: permission denied (check its mode)"
        ) from None
    except OSError as exc:
        raise ParapathInputError(f"{what} '{p}' cannot be read: {exc.strerror}") from None
    if len(data) > limit:
        raise ParapathInputError(f"{what} '{p}' is over the {limit} bytes allowed")
    if b"\x00" in data:
        raise ParapathInputError(f"{what} '{p}' is a binary file, not a {kind} text file")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ParapathInputError(
            f"{what} '{p}' is not UTF-8 text (byte {exc.start}): save it as UTF-8"
        ) from None


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """Parse a TOML file; a missing, unreadable, binary, huge, too deeply nested or invalid
    file is a ParapathInputError (see :func:`check_input_file`).

    ``what`` names the file in the message (e.g. ``"robot file"``).
    """
    p = Path(path)
    text = check_input_file(p, what)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParapathInputError(f"{what} '{p}' is not valid TOML: {exc}") from None
    except RecursionError:  # tomllib recurses once per level of nesting
        raise ParapathInputError(
            f"{what} '{p}' nests tables or arrays over {MAX_NESTING} levels deep: is it the "
            "right file?"
        ) from None
    check_nesting(data, f"{what} '{p}'")
    return data
