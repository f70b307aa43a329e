"""Sweeps: many optimisations of one base config over axes of config values, on Dask.

``parapath.sweep(path)`` (or ``parapath sweep SWEEP.toml``) expands a sweep file
(:mod:`~parapath.studies.sweeps.spec`) into runs, runs each as one optimisation on a local Dask
cluster, an existing Dask scheduler or in this process (:mod:`~parapath.studies.sweeps.runner`),
and writes one folder per run, a results table (:mod:`~parapath.studies.sweeps.table`) and the
sweep file's figures (:mod:`~parapath.studies.sweeps.studies`). See ``docs/sweeps.md``.

``parapath.sweep`` is :func:`sweep` of this package, ``parapath.studies.sweeps``.
"""

from __future__ import annotations

from .expand import resolve_runs
from .runner import RUN_FILES, SweepResult, run_task, sweep
from .spec import AxisSpec, FigureSpec, RunSpec, SweepSpec, load_sweep, parse_sweep
from .table import METRIC_COLUMNS, TABLE_FILES

__all__ = [
    "METRIC_COLUMNS",
    "RUN_FILES",
    "TABLE_FILES",
    "AxisSpec",
    "FigureSpec",
    "RunSpec",
    "SweepResult",
    "SweepSpec",
    "load_sweep",
    "parse_sweep",
    "resolve_runs",
    "run_task",
    "sweep",
]
