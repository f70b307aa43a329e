"""The results table of a sweep: one row per run, as CSV and Parquet.

Columns, in order: ``run`` (position in the sweep), ``key`` (the first 16 hex digits of the
run key, also the run's folder name), the swept values (:attr:`SweepSpec.swept_columns`),
then :data:`METRIC_COLUMNS`. Energies are in the unit of the run's energy measure
(``energy_unit``), times in s. A value that does not exist (the energy of a failed run) is
empty in the CSV and null in the Parquet file.

Both files are written into the folder ``OUT/table/`` as one staged, manifest-owned folder
(:func:`parapath.reporting.folders.staged_output_dir`): the pair is replaced atomically, so
a reader never sees a half-written table, nor a CSV that disagrees with the Parquet file.

Parquet is written with pyarrow directly (no pandas: the table is a list of rows).
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = [
    "METRIC_COLUMNS",
    "TABLE_FILES",
    "read_table_csv",
    "table_columns",
    "write_table",
]

#: The result columns of every row, after the swept values.
METRIC_COLUMNS = (
    "status",  # "done" (the optimiser returned) or "failed" (see error)
    "f",  # cost of the best design (dense-grid value when there is a dense check)
    "energy",  # energy of the best design, in energy_unit
    "energy_unit",
    "time_s",  # travel time of the best design, s
    "feasible",  # every limit holds (on the dense grid)
    "dense_worst_ratio",  # worst limit ratio on the dense grid (<= 1 within the limits)
    "n_evaluations",
    "wall_time_s",  # of the optimisation, on its worker
    "seed",
    "method",
    "worker",  # host:pid of the process that ran it (informational)
    "run_dir",  # the run's folder, relative to the sweep's output folder
    "error",  # one line, for a failed run
)
#: The files of ``OUT/table/``.
TABLE_FILES = ("results.csv", "results.parquet")

_FLOAT = ("f", "energy", "time_s", "dense_worst_ratio", "wall_time_s")
_INT = ("n_evaluations", "seed", "run")
_BOOL = ("feasible",)


def table_columns(swept: Sequence[str]) -> tuple[str, ...]:
    """Every column of the table of a sweep with these swept-value columns."""
    return ("run", "key", *swept, *METRIC_COLUMNS)


def _csv_text(rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        out = []
        for c in columns:
            v = r.get(c)
            out.append("" if v is None else repr(v) if isinstance(v, float) else str(v))
        w.writerow(out)
    return buf.getvalue()


def _parquet_bytes(rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> bytes:
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrays = []
    for c in columns:
        vals = [r.get(c) for r in rows]
        if c in _FLOAT:
            typ: Any = pa.float64()
        elif c in _INT:
            typ = pa.int64()
        elif c in _BOOL:
            typ = pa.bool_()
        elif c in METRIC_COLUMNS or c == "key":
            typ = pa.string()
        else:  # a swept value: numbers (double unless all integers), strings or bools
            present = [v for v in vals if v is not None]
            if present and all(isinstance(v, bool) for v in present):
                typ = pa.bool_()
            elif present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
                typ = pa.int64()
            elif present and all(isinstance(v, int | float) for v in present):
                typ = pa.float64()
                vals = [None if v is None else float(v) for v in vals]
            else:
                typ = pa.string()
                vals = [None if v is None else str(v) for v in vals]
        arrays.append(pa.array(vals, type=typ))
    table = pa.table(arrays, names=list(columns))
    sink = io.BytesIO()
    pq.write_table(table, sink)
    return sink.getvalue()


def write_table(
    folder: str | os.PathLike[str],
    rows: Sequence[Mapping[str, Any]],
    columns: Sequence[str],
    *,
    force: bool = False,
) -> Path:
    """Write ``results.csv`` and ``results.parquet`` into ``folder`` as one staged swap.

    Parameters
    ----------
    folder : path
        ``OUT/table``; a previous table there (parapath's, per its manifest) is replaced.
    rows : sequence of mapping
        One mapping per run, column -> value (missing columns are empty).
    columns : sequence of str
        The columns, in order (:func:`table_columns`).
    force : bool
        Keep foreign files in the folder (``docs/outputs.md``).

    Returns
    -------
    Path
        The folder.
    """
    from ...reporting.folders import staged_output_dir

    ordered = sorted(rows, key=lambda r: r["run"])
    csv_text = _csv_text(ordered, columns)
    parquet = _parquet_bytes(ordered, columns)
    with staged_output_dir(folder, force=force) as tmp:
        (tmp / "results.csv").write_text(csv_text, encoding="utf-8")
        (tmp / "results.parquet").write_bytes(parquet)
    return Path(folder)


def read_table_csv(path: str | os.PathLike[str]) -> list[dict[str, str]]:
    """The rows of a ``results.csv`` as mappings of column -> text (for tests and studies)."""
    with Path(path).open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))
