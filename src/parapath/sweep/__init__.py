"""Sweeps: many optimisations of one base config over axes of config values, on Dask.

``parapath.sweep(path)`` (or ``parapath sweep SWEEP.toml``) expands a sweep file
(:mod:`~parapath.sweep.spec`) into runs, runs each as one optimisation on a local Dask
cluster, an existing Dask scheduler or in this process (:mod:`~parapath.sweep.runner`),
and writes one folder per run, a results table (:mod:`~parapath.sweep.table`) and the
sweep file's figures (:mod:`~parapath.sweep.studies`). See ``docs/sweeps.md``.

The package is callable: ``parapath.sweep(...)`` is :func:`sweep` whether ``parapath.sweep``
names this package (after ``import parapath.sweep``) or the function.
"""

from __future__ import annotations

import sys
import types
from typing import Any

from .runner import RUN_FILES, SweepResult, run_task, sweep
from .spec import AxisSpec, FigureSpec, RunSpec, SweepSpec, load_sweep, parse_sweep, resolve_runs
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


class _CallableModule(types.ModuleType):
    """This package, callable as :func:`sweep` (``parapath.sweep(...)``)."""

    def __call__(self, *args: Any, **kwargs: Any) -> SweepResult:
        return sweep(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
