"""Sweep files: a base config, fixed settings and axes over dotted config keys.

A sweep file (TOML, ``docs/sweeps.md``)::

    description = "energy map of CaPaMan"   # optional
    base = "../cartesian.toml"              # a config as `parapath optimize` takes (relative
                                            # to this file); optional (the presets alone)
    mode = "product"                        # how the axis groups combine: product or zip

    [set]                                   # fixed settings for every run (dotted keys)
    "optimizer.budget" = 300

    [[axis]]                                # one axis: a config key and its values, as
    key = "task.position_end_mm"            #   values = [...], linspace = [start, stop, num],
    grid = [[-30, 30, 5], [-30, 30, 5], 170] #  grid = per-component linspaces (vector keys)
    columns = ["x_end_mm", "y_end_mm", "z_end_mm"]   # or csv = "goals.csv" + columns
    # group = "task"                        # axes of one group are zipped (same length)
    # labels = ["A", "B"]                   # names of the group's values (a table column)

    [[figure]]                              # figures of the results table (studies.py)
    kind = "heatmap"                        # or "line"
    x = "x_end_mm"
    y = "y_end_mm"
    values = ["energy", "time_s"]

Everything is checked when the file is read (:func:`load_sweep`): unknown keys, wrong
types, empty axes, zipped axes of different lengths, unknown config keys and values of the
wrong type give one :class:`~parapath.core.errors.ParapathInputError` naming them. Checks that
need the robot (reachable task endpoints, b = d, ...) are made per run
(:func:`.expand.resolve_runs`): a run whose config is refused becomes a failed run of the table.

Standard library and numpy only.
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import itertools
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ...core.errors import ParapathInputError
from ...core.validation import read_toml

__all__ = [
    "AxisSpec",
    "FigureSpec",
    "RunSpec",
    "SweepSpec",
    "config_key",
    "load_sweep",
    "parse_sweep",
]

Mode = Literal["product", "zip"]
FigureKind = Literal["heatmap", "line"]

_TOP_KEYS = ("description", "base", "mode", "set", "axis", "figure")
_AXIS_KEYS = ("key", "values", "linspace", "grid", "csv", "columns", "group", "labels")
_SOURCES = ("values", "linspace", "grid", "csv")
_FIGURE_KEYS = ("kind", "x", "y", "values", "by", "file", "title")
#: Most runs one sweep may expand to (a typo in a linspace count should not queue 10^9).
MAX_RUNS = 100_000
#: Most values in one linspace or grid component.
_MAX_NUM = 10_000


@dataclass(frozen=True)
class AxisSpec:
    """One axis: a dotted config key and its values (display units, as in configs).

    Attributes
    ----------
    key : str
        Dotted config key, e.g. ``"task.position_end_mm"``, ``"robot.geometry.crank_mm"``.
    values : tuple
        The values, each a number, string, bool or list of numbers.
    columns : tuple of str
        Results-table column names: one for a scalar axis, one per component of a vector.
    group : str
        Axes of one group are zipped.
    labels : tuple of str or None
        A name for each value (the group's table column), or None.
    """

    key: str
    values: tuple[Any, ...]
    columns: tuple[str, ...]
    group: str
    labels: tuple[str, ...] | None = None


@dataclass(frozen=True)
class FigureSpec:
    """A figure of the results table: a heat map over two columns or lines against one."""

    kind: FigureKind
    x: str
    y: str | None
    values: tuple[str, ...]
    by: str | None
    file: str
    title: str


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep file.

    Attributes
    ----------
    path : Path or None
        The sweep file (None for a sweep given as a mapping).
    base_dir : Path
        Folder relative to which ``base``, ``csv`` and the configs' robot files are read.
    base : dict
        The base config (a mapping of the config layout), ``[set]`` applied.
    base_file : Path or None
    mode : {"product", "zip"}
    axes : tuple of AxisSpec
    figures : tuple of FigureSpec
    description : str
    """

    path: Path | None
    base_dir: Path
    base: dict[str, Any]
    base_file: Path | None
    mode: Mode
    axes: tuple[AxisSpec, ...]
    figures: tuple[FigureSpec, ...] = ()
    description: str = ""

    @property
    def swept_columns(self) -> tuple[str, ...]:
        """The results-table columns of the swept values (labels first, then axes)."""
        labels = tuple(dict.fromkeys(a.group for a in self.axes if a.labels is not None))
        return labels + tuple(c for a in self.axes for c in a.columns)

    @property
    def n_runs(self) -> int:
        """How many runs the axes expand to."""
        return _count_runs(self)


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep.

    Attributes
    ----------
    index : int
        Position in the sweep's expansion (the table's order).
    key : str
        SHA-256 (hex) of the canonical JSON of the run's identity
        (:func:`~parapath.studies.sweeps.inputs.run_identity`): the resolved config, every file
        the run reads by content, the parapath version and the kernel choice.
    config : dict
        The full resolved config (preset, base, ``[set]`` and the swept values merged).
    swept : dict
        Table column -> swept value (vectors split into their components).
    error : str or None
        Why the config was refused (the run is then not started), or None.
    """

    index: int
    key: str
    config: dict[str, Any]
    swept: dict[str, Any] = field(default_factory=dict)
    error: str | None = None

    @property
    def folder_name(self) -> str:
        """The run's folder under ``runs/``: the first 16 hex digits of its key."""
        return self.key[:16]


# ------------------------------------------------------------------------------ parsing


def _err(where: str, msg: str) -> ParapathInputError:
    return ParapathInputError(f"sweep {where}: {msg}")


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _clean(v: float) -> float:
    """12 significant digits (linspace noise off the table and the run key)."""
    return float(f"{float(v):.12g}")


def _linspace(where: str, spec: Any) -> list[float | int]:
    if (
        not isinstance(spec, list)
        or len(spec) != 3
        or not all(_is_number(v) for v in spec)
        or not isinstance(spec[2], int)
    ):
        raise _err(where, f"{spec!r} must be [start, stop, num] with an integer num")
    start, stop, num = spec
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise _err(where, f"{spec!r}: start and stop must be finite")
    if not (1 <= num <= _MAX_NUM):
        raise _err(where, f"num = {num} must be in [1, {_MAX_NUM}]")
    return [_clean(v) for v in np.linspace(start, stop, num)]


def config_key(key: str) -> tuple[str, ...]:
    """Split and check a dotted config key (``"time.max_s"``) against the config layout.

    Raises
    ------
    ParapathInputError
        An unknown section or key (robot keys are checked against the robot's data when a
        run's config is resolved).
    """
    from ...config import CONFIG_SCHEMA

    parts = tuple(key.split("."))
    if not key or any(not p for p in parts):
        raise _err(f"key {key!r}", "is not a dotted config key such as 'time.max_s'")
    top = parts[0]
    if top == "preset":
        if len(parts) != 1:
            raise _err(f"key {key!r}", "'preset' takes a name, it has no sub-keys")
        return parts
    if top == "robot":
        if len(parts) == 1:
            raise _err(f"key {key!r}", "name a robot key, e.g. 'robot.geometry.crank_mm'")
        return parts
    if top not in CONFIG_SCHEMA:
        allowed = ", ".join(sorted({"preset", "robot", *CONFIG_SCHEMA}))
        raise _err(f"key {key!r}", f"unknown config section {top!r}; allowed: {allowed}")
    if len(parts) != 2 or parts[1] not in CONFIG_SCHEMA[top]:
        allowed = ", ".join(f"{top}.{k}" for k in sorted(CONFIG_SCHEMA[top]))
        raise _err(f"key {key!r}", f"unknown config key; allowed in [{top}]: {allowed}")
    return parts


def _check_value(key: str, value: Any, where: str) -> None:
    """The type of one value of a config key (the config's own type check)."""
    from ...config import check_config_types

    parts = config_key(key)
    if parts[0] in ("preset", "robot"):
        ok = (
            isinstance(value, str)
            if parts == ("preset",) or parts in (("robot", "kind"), ("robot", "file"))
            else _is_number(value)
            or isinstance(value, str | bool)
            or (isinstance(value, list) and all(_is_number(v) for v in value))
            # names: an MJCF robot's actuated joints
            or (isinstance(value, list) and all(isinstance(v, str) for v in value))
        )
        if not ok:
            raise _err(where, f"{key} = {value!r} has the wrong type")
        return
    try:
        check_config_types({parts[0]: {parts[1]: value}})
    except ParapathInputError as exc:
        raise _err(where, str(exc)) from None


def _set_key(config: dict[str, Any], parts: Sequence[str], value: Any) -> None:
    node = config
    for p in parts[:-1]:
        nxt = node.setdefault(p, {})
        if not isinstance(nxt, dict):
            raise _err(f"key {'.'.join(parts)!r}", f"'{p}' is not a table in the base config")
        node = nxt
    node[parts[-1]] = copy.deepcopy(value)


def _flatten(table: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    """``[set]`` entries as (dotted key, value); dotted and nested TOML keys alike."""
    out = []
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.extend(_flatten(v, key + "."))
        else:
            out.append((key, v))
    return out


def _read_csv(where: str, path: Path, columns: Sequence[str] | None) -> list[Any]:
    from ...core.validation import check_input_file

    text = check_input_file(path, f"{where} csv file", kind="CSV")
    rows = list(csv.reader(text.splitlines()))
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if len(rows) < 2:
        raise _err(where, f"csv file '{path}' needs a header row and at least one value row")
    header = [h.strip() for h in rows[0]]
    want = list(columns) if columns else header
    missing = [c for c in want if c not in header]
    if missing:
        raise _err(where, f"csv file '{path}' has no column {missing[0]!r}; it has {header}")
    idx = [header.index(c) for c in want]
    values: list[Any] = []
    for n, r in enumerate(rows[1:], start=2):
        vals = []
        for i in idx:
            cell = r[i].strip() if i < len(r) else ""
            try:
                v: float | int = int(cell)
            except ValueError:
                try:
                    v = float(cell)
                except ValueError:
                    raise _err(
                        where, f"csv file '{path}' line {n}: {cell!r} is not a number"
                    ) from None
            if not math.isfinite(v):
                raise _err(where, f"csv file '{path}' line {n}: {cell!r} is not finite")
            vals.append(v)
        values.append(vals[0] if len(vals) == 1 else vals)
    return values


def _check_table(where: str, raw: Any, allowed: Sequence[str], shape: str) -> None:
    """``raw`` is a table whose keys are all ``allowed``; else the one-line error."""
    if not isinstance(raw, Mapping):
        raise _err(where, f"must be a table ({shape})")
    unknown = [k for k in raw if k not in allowed]
    if unknown:
        raise _err(where, f"unknown key {unknown[0]!r}; allowed: {', '.join(allowed)}")


def _parse_axis(i: int, raw: Any, base_dir: Path) -> AxisSpec:
    where = f"axis {i + 1}"
    _check_table(where, raw, _AXIS_KEYS, "[[axis]] with key = ... and values = ...")
    key = raw.get("key")
    if not isinstance(key, str):
        raise _err(where, 'needs key = "section.name" (a dotted config key)')
    where = f"axis {i + 1} ({key})"
    config_key(key)
    given = [s for s in _SOURCES if s in raw]
    if len(given) != 1:
        raise _err(where, f"give exactly one of {', '.join(_SOURCES)} (got {given or 'none'})")
    src = given[0]
    columns_in = raw.get("columns")
    if columns_in is not None and (
        not isinstance(columns_in, list)
        or not columns_in
        or not all(isinstance(c, str) and c for c in columns_in)
    ):
        raise _err(where, f"columns = {columns_in!r} must be a list of names")
    if src == "values":
        values = raw["values"]
        if not isinstance(values, list):
            raise _err(where, f"values = {values!r} must be a list")
    elif src == "linspace":
        values = _linspace(f"{where} linspace", raw["linspace"])
    elif src == "grid":
        comps = raw["grid"]
        if not isinstance(comps, list) or not comps:
            raise _err(where, f"grid = {comps!r} must be a list of [start, stop, num] or numbers")
        axes = [
            [_clean(c)] if _is_number(c) else _linspace(f"{where} grid component {k + 1}", c)
            for k, c in enumerate(comps)
        ]
        n = math.prod(len(a) for a in axes)
        if n > MAX_RUNS:  # counted before the points are made and checked
            raise _err(where, f"the grid has {n} points, over the {MAX_RUNS} runs allowed")
        values = [list(v) for v in itertools.product(*axes)]
    else:
        if not isinstance(raw["csv"], str):
            raise _err(where, f"csv = {raw['csv']!r} must be a file name")
        values = _read_csv(where, base_dir / raw["csv"], columns_in)
    if not values:
        raise _err(where, "the axis is empty: give at least one value")
    for n, v in enumerate(values):
        _check_value(key, v, f"{where} value {n + 1}")
    width = {len(v) if isinstance(v, list) else 0 for v in values}
    if len(width) != 1:
        raise _err(where, "mixes scalars and lists, or lists of different lengths")
    w = width.pop()
    if columns_in is None:
        columns = (key,) if w == 0 else tuple(f"{key}[{k}]" for k in range(w))
    else:
        columns = tuple(columns_in)
        if len(columns) != max(w, 1):
            raise _err(where, f"columns = {columns_in!r} needs {max(w, 1)} names")
    group = raw.get("group", key)
    if not isinstance(group, str) or not group:
        raise _err(where, f"group = {group!r} must be a name")
    labels = raw.get("labels")
    if labels is not None:
        if not isinstance(labels, list) or not all(isinstance(s, str) for s in labels):
            raise _err(where, f"labels = {labels!r} must be a list of names")
        if len(labels) != len(values):
            raise _err(where, f"{len(labels)} labels for {len(values)} values")
        labels = tuple(labels)
    return AxisSpec(key, tuple(values), columns, group, labels)


def _parse_figure(i: int, raw: Any) -> FigureSpec:
    where = f"figure {i + 1}"
    _check_table(where, raw, _FIGURE_KEYS, "[[figure]] with kind = ...")
    kind = raw.get("kind")
    if kind not in ("heatmap", "line"):
        raise _err(where, f"kind = {kind!r} must be 'heatmap' or 'line'")
    for k in ("x", "y", "by", "file", "title"):
        if k in raw and not isinstance(raw[k], str):
            raise _err(where, f"{k} = {raw[k]!r} must be a string")
    if "x" not in raw:
        raise _err(where, "needs x = a column of the results table")
    if kind == "heatmap" and "y" not in raw:
        raise _err(where, "a heat map needs y = a column of the results table")
    if kind == "line" and "y" in raw:
        raise _err(where, "a line figure takes values = [...] (and by = ...), not y")
    values = raw.get("values", ["energy"])
    if (
        not isinstance(values, list)
        or not values
        or not all(isinstance(v, str) and v for v in values)
    ):
        raise _err(where, f"values = {values!r} must be a list of table columns")
    file = raw.get("file", f"figure_{i + 1}.png")
    if Path(file).name != file or not file.endswith(".png"):
        raise _err(where, f"file = {file!r} must be a plain file name ending in .png")
    return FigureSpec(
        kind=kind,
        x=raw["x"],
        y=raw.get("y"),
        values=tuple(values),
        by=raw.get("by"),
        file=file,
        title=raw.get("title", ""),
    )


def _parse_base(data: Mapping[str, Any], base_dir: Path) -> tuple[dict[str, Any], Path | None]:
    """The base config of a sweep (its file, if any, and the ``[set]`` keys applied)."""
    from ...config import CONFIG_SCHEMA

    base: dict[str, Any] = {}
    base_file = None
    if "base" in data:
        if not isinstance(data["base"], str):
            raise _err("base", f"{data['base']!r} must be the path of a config file")
        base_file = (base_dir / data["base"]).resolve()
        base = read_toml(base_file, "sweep base config")
        rob = base.get("robot")
        robot_file = rob.get("file") if isinstance(rob, dict) else None
        if isinstance(robot_file, str) and not Path(robot_file).is_absolute():
            # Keep the base config's robot file where it is, whatever folder the sweep is in.
            base["robot"]["file"] = str((base_file.parent / robot_file).resolve())
    sets = data.get("set", {})
    if not isinstance(sets, Mapping):
        raise _err("set", "must be a table of dotted config keys")
    for key, value in _flatten(sets):
        _check_value(key, value, f"set {key!r}")
        _set_key(base, config_key(key), value)
    for section in base:
        if section not in ("preset", "robot", *CONFIG_SCHEMA):
            raise _err("base", f"unknown config section {section!r}")
    return base, base_file


def parse_sweep(data: Mapping[str, Any], base_dir: str | Path = ".") -> SweepSpec:
    """Check a sweep given as a mapping (the sweep-file layout); see the module docstring.

    Parameters
    ----------
    data : mapping
        The sweep's TOML tables.
    base_dir : path
        The folder relative to which ``base`` and ``csv`` files are read.

    Raises
    ------
    ParapathInputError
        One line naming the key or axis and what is wrong with it.
    """
    from ...core.validation import check_nesting

    check_nesting(data, "sweep")
    base_dir = Path(base_dir)
    unknown = [k for k in data if k not in _TOP_KEYS]
    if unknown:
        raise _err(f"key {unknown[0]!r}", f"is not known; allowed: {', '.join(_TOP_KEYS)}")
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise _err("description", "must be a string")
    mode = data.get("mode", "product")
    if mode not in ("product", "zip"):
        raise _err("mode", f"{mode!r} must be 'product' or 'zip'")
    base, base_file = _parse_base(data, base_dir)
    axes_in = data.get("axis", [])
    if not isinstance(axes_in, list):
        raise _err("axis", "must be an array of tables ([[axis]])")
    axes = tuple(_parse_axis(i, a, base_dir) for i, a in enumerate(axes_in))
    seen: dict[str, int] = {}
    for i, a in enumerate(axes):
        if a.key in seen:
            raise _err(
                f"axis {i + 1} ({a.key})", f"the key is swept by axis {seen[a.key] + 1} too"
            )
        seen[a.key] = i
    cols = [c for a in axes for c in a.columns]
    dup = sorted({c for c in cols if cols.count(c) > 1})
    if dup:
        raise _err("columns", f"the column name {dup[0]!r} is used twice")
    figures_in = data.get("figure", [])
    if not isinstance(figures_in, list):
        raise _err("figure", "must be an array of tables ([[figure]])")
    figures = tuple(_parse_figure(i, f) for i, f in enumerate(figures_in))
    files = [f.file for f in figures]
    if len(set(files)) != len(files):
        raise _err("figure", "two figures write the same file")
    spec = SweepSpec(
        path=None,
        base_dir=base_dir,
        base=base,
        base_file=base_file,
        mode=mode,
        axes=axes,
        figures=figures,
        description=desc,
    )
    n = _count_runs(spec)
    if n > MAX_RUNS:
        raise _err("axes", f"expand to {n} runs, over the {MAX_RUNS} allowed: split the sweep")
    from .table import METRIC_COLUMNS

    known = {*spec.swept_columns, *METRIC_COLUMNS}
    for i, f in enumerate(figures):
        for col in (f.x, f.y, f.by, *f.values):
            if col is not None and col not in known:
                raise _err(
                    f"figure {i + 1}",
                    f"{col!r} is not a column of the results table; columns: "
                    f"{', '.join(sorted(known))}",
                )
    return spec


def load_sweep(path: str | os.PathLike[str]) -> SweepSpec:
    """Read and check a sweep file (TOML); see the module docstring for the layout."""
    p = Path(path)
    data = read_toml(p, "sweep file")
    return dataclasses.replace(parse_sweep(data, base_dir=p.parent), path=p)


def _groups(spec: SweepSpec) -> list[list[AxisSpec]]:
    out: dict[str, list[AxisSpec]] = {}
    for a in spec.axes:
        out.setdefault(a.group, []).append(a)
    for name, axes in out.items():
        lengths = {len(a.values) for a in axes}
        if len(lengths) > 1:
            sizes = ", ".join(f"{a.key} {len(a.values)}" for a in axes)
            raise _err(f"group {name!r}", f"zipped axes need the same length, got {sizes}")
        if sum(a.labels is not None for a in axes) > 1:
            raise _err(f"group {name!r}", "give labels on one axis of the group only")
    return list(out.values())


def _count_runs(spec: SweepSpec) -> int:
    """How many runs the axes expand to, without expanding them."""
    groups = _groups(spec)
    if not groups:
        return 1
    lengths = [len(g[0].values) for g in groups]
    if spec.mode == "zip":
        return len(_combinations(spec))  # checks the lengths; at most one axis long
    return math.prod(lengths)


def _combinations(spec: SweepSpec) -> list[list[tuple[list[AxisSpec], int]]]:
    """Every run as a list of (group, value index) pairs."""
    groups = _groups(spec)
    if not groups:
        return [[]]
    ranges = [range(len(g[0].values)) for g in groups]
    if spec.mode == "zip":
        lengths = {len(r) for r in ranges}
        if len(lengths) > 1:
            sizes = ", ".join(f"{g[0].group} {len(g[0].values)}" for g in groups)
            raise _err("mode = 'zip'", f"every axis group needs the same length, got {sizes}")
        combos: list[tuple[int, ...]] = [(i,) * len(groups) for i in ranges[0]]
    else:
        combos = list(itertools.product(*ranges))
    return [list(zip(groups, c, strict=True)) for c in combos]
