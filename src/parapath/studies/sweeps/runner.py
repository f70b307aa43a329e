"""Running a sweep: one optimisation per run, on Dask or in this process.

The output folder of a sweep (``docs/sweeps.md``)::

    OUT/
      table/results.csv, results.parquet   one row per run (parapath.studies.sweeps.table)
      runs/<key16>/                        one run: what `parapath optimize` writes
        trajectory.csv, result.json          (the same writers), plus
        config.json                          the run's full resolved config
        row.json                             its row of the table (for resume)
      figures/*.png                        the sweep file's [[figure]]s (studies.py)

Every folder is written staged and owns a manifest (:mod:`parapath.reporting.folders`), so
the rules of ``parapath optimize`` hold: a sweep never deletes or replaces a file it did
not write, and with ``force`` keeps foreign files and replaces only its own.

A task computes on its worker and returns its files' contents; this process writes them.
So the workers need no access to the output folder, a run's files are complete or absent,
and the result of a run does not depend on where it ran (its seed is in its config).
Resume: a run whose folder holds a complete, unchanged ``row.json`` with its key is done
and is not run again; failed runs are tried again.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ...core.errors import ParapathInputError
from .expand import resolve_runs
from .scheduler import (
    check_scheduler_address,
    check_scheduler_timeout,
    client_for,
    dashboard_link,
    one_line,
)
from .spec import RunSpec, SweepSpec, load_sweep, parse_sweep
from .table import METRIC_COLUMNS, TABLE_FILES, table_columns, write_table

__all__ = ["RUN_FILES", "SweepResult", "run_task", "sweep"]

#: The files of every run folder.
RUN_FILES = ("trajectory.csv", "result.json", "config.json", "row.json")
#: The entries a sweep writes in its output folder.
_OWN_ENTRIES = ("table", "runs", "figures")
#: Least time between two rewrites of the table while runs finish, s (the run folders are
#: written at once; the table is rebuilt from them on resume).
_TABLE_INTERVAL_S = 1.0


@dataclass(frozen=True)
class SweepResult:
    """What :func:`sweep` did.

    Attributes
    ----------
    out : Path
        The output folder.
    rows : list of dict
        The table, one row per run in sweep order (column -> value).
    columns : tuple of str
    n_run, n_skipped, n_failed : int
        Runs started here, runs found done by an earlier call, failed runs (refused ones
        included).
    n_refused : int
        Runs whose config was refused before they started (an unreachable goal, ...).
    n_os_errors : int
        Runs that failed for an operating-system reason (a full disk, a file-size limit,
        memory); ``os_error`` is the first one's message.
    figures : list of Path
    dashboard : str or None
        The Dask dashboard address, when there was one.
    wall_time : float, s
    """

    out: Path
    rows: list[dict[str, Any]]
    columns: tuple[str, ...]
    n_run: int
    n_skipped: int
    n_failed: int
    figures: list[Path] = field(default_factory=list)
    dashboard: str | None = None
    wall_time: float = 0.0
    n_refused: int = 0
    n_os_errors: int = 0
    os_error: str = ""

    @property
    def table(self) -> Path:
        """``results.csv``."""
        return self.out / "table" / "results.csv"


# ------------------------------------------------------------------------------- a task


def run_task(config: Mapping[str, Any]) -> dict[str, Any]:
    """One optimisation of a resolved config: what ``parapath optimize`` computes.

    Runs on a Dask worker (or in this process); never raises for a bad run.

    Parameters
    ----------
    config : mapping
        A run's resolved config (:attr:`RunSpec.config`).

    Returns
    -------
    dict
        ``row``: the metric columns (``status`` "done" or "failed" with ``error``);
        ``files``: file name -> bytes of ``trajectory.csv`` and ``result.json`` (done only);
        ``os_error``: True when the run failed for an operating-system reason (OSError,
        MemoryError: a full disk, a file-size limit, memory).
    """
    from ...config import problem_from_config
    from ...optimizers import minimize
    from ...optimizers.api import one_blas_thread
    from ...reporting.folders import check_not_interrupted
    from ...reporting.outputs import result_to_dict, write_json, write_trajectory_csv

    worker = f"{socket.gethostname()}:{os.getpid()}"
    row: dict[str, Any] = {"worker": worker}
    try:
        # One BLAS thread, as `parapath optimize`: a multi-threaded BLAS sums in another
        # order (results differing in the 8th digit, and then optimiser paths that part).
        with warnings.catch_warnings(), one_blas_thread():
            warnings.simplefilter("ignore", RuntimeWarning)  # as the CLI: results are checked
            problem, cfg = problem_from_config(config)
            row.update(seed=cfg.seed, method=cfg.method)
            options = cfg.options
            res = minimize(
                problem,
                cfg.method,  # type: ignore[arg-type]
                seed=cfg.seed,
                budget=cfg.budget,
                options=options or None,
            )
            check_not_interrupted()  # the signal received, SIGINT or SIGTERM
            if res.interrupted:
                raise KeyboardInterrupt
            with tempfile.TemporaryDirectory(prefix="parapath-run-") as tmp:
                write_trajectory_csv(Path(tmp) / "trajectory.csv", problem, res.x)
                write_json(Path(tmp) / "result.json", result_to_dict(res))
                files = {
                    n: (Path(tmp) / n).read_bytes() for n in ("trajectory.csv", "result.json")
                }
    except (Exception, MemoryError) as exc:
        row.update(status="failed", error=one_line(exc))
        return {"row": row, "files": {}, "os_error": isinstance(exc, OSError | MemoryError)}
    dense = res.dense_check
    row.update(
        status="done",
        f=float(res.f),
        energy=float(res.energy),
        energy_unit=problem.energy_unit,
        time_s=float(res.time),
        feasible=bool(res.feasible),
        dense_worst_ratio=None if dense is None else float(dense.worst_ratio),
        n_evaluations=int(res.n_evaluations),
        wall_time_s=float(res.wall_time),
        error=None,
    )
    return {"row": row, "files": files}


# ----------------------------------------------------------------------- output folders


def _check_out(out: Path, force: bool) -> None:
    """The sweep's folder: refuse foreign entries where it writes (without ``force``)."""
    from ...reporting.folders import check_output_dir

    check_output_dir(out, force=True)  # the current folder, a file, ...
    if not out.is_dir():
        return
    foreign = []
    for e in sorted(out.iterdir()):
        name = e.name
        staging = name.startswith(tuple(f".{n}." for n in _OWN_ENTRIES))
        if name in _OWN_ENTRIES and e.is_dir() and not e.is_symlink():
            continue
        if not staging:
            foreign.append(name)
    if foreign and not force:
        shown = ", ".join(foreign[:5]) + (
            f" and {len(foreign) - 5} more" if len(foreign) > 5 else ""
        )
        raise ParapathInputError(
            f"output folder '{out}' holds files a sweep did not write: {shown}; give a new "
            "folder with --out, or --force to keep them"
        )
    for name in _OWN_ENTRIES:
        if (out / name).exists() and (not (out / name).is_dir() or (out / name).is_symlink()):
            raise ParapathInputError(
                f"output folder '{out}' holds '{name}', which is not a sweep's folder: give a "
                "new folder with --out"
            )
    check_output_dir(out / "table", force=force, writes=TABLE_FILES)


def _finished(run_dir: Path, key: str, force: bool) -> dict[str, Any] | None:
    """The row of a run folder that a sweep completed, or None (not there, or incomplete)."""
    from ...reporting.folders import check_output_dir, scan_output_dir

    if not run_dir.is_dir():
        return None
    check_output_dir(run_dir, force=force, writes=RUN_FILES)
    scan = scan_output_dir(run_dir)
    if not all(n in scan.ours for n in RUN_FILES):
        return None
    try:
        data = json.loads((run_dir / "row.json").read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(data, dict) or data.get("key") != key or data.get("status") != "done":
        return None
    return {k: data.get(k) for k in METRIC_COLUMNS if k != "run_dir"}


def _write_run(run_dir: Path, run: RunSpec, result: Mapping[str, Any], force: bool) -> None:
    from ...reporting.folders import staged_output_dir
    from ...reporting.outputs import write_json

    row = dict(result["row"])
    with staged_output_dir(run_dir, force=force) as tmp:
        for name, data in result["files"].items():
            (tmp / name).write_bytes(data)
        write_json(tmp / "config.json", run.config)
        write_json(tmp / "row.json", {"key": run.key, **row})


@contextlib.contextmanager
def _progress_bar(enabled: bool, total: int, description: str) -> Iterator[Callable[..., None]]:
    """A rich progress bar (done, failed, ETA), or nothing."""
    if not enabled:
        yield lambda **kw: None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    columns = (
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("failed {task.fields[failed]}"),
        TextColumn("ETA"),
        TimeRemainingColumn(),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=Console(stderr=True)) as bar:
        task = bar.add_task(description, total=total, failed=0)

        def update(**kw: Any) -> None:
            bar.update(task, **kw)

        yield update


def _run_on_dask(
    client: Any,
    todo: list[RunSpec],
    finish: Callable[[RunSpec, Mapping[str, Any]], None],
    bar: Callable[..., None],
    n_failed: list[int],
) -> None:
    """Submit every run as a future; take the results as they finish."""
    from distributed import as_completed

    futures = {
        client.submit(run_task, run.config, key=f"parapath-run-{run.key}"): run for run in todo
    }
    try:
        for fut in as_completed(futures):
            run = futures[fut]
            try:
                result = fut.result()
            except Exception as exc:  # the worker died, ...
                result = {"row": {"status": "failed", "error": one_line(exc)}, "files": {}}
            finish(run, result)
            bar(advance=1, failed=n_failed[0])
    finally:
        client.cancel(list(futures))


def _final_flush(flush: Callable[..., None]) -> None:
    """Write the table of the finished runs, also after Ctrl-C / SIGTERM.

    After a signal, :func:`~parapath.reporting.folders.staged_output_dir` refuses to swap
    (an interrupted optimisation must not replace an output); the table lists only runs
    that finished, so it is written all the same (the swap itself defers signals).
    """
    from ...reporting import folders

    with folders.swap_after_signal():
        flush(now=True)


# -------------------------------------------------------------------------------- sweep


def sweep(
    spec: str | os.PathLike[str] | SweepSpec | Mapping[str, Any],
    out: str | os.PathLike[str] | None = None,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    force: bool = False,
    figures: bool = True,
    progress: bool = False,
    log: Callable[[str], None] | None = None,
    scheduler_timeout: float | None = None,
) -> SweepResult:
    """Run every optimisation of a sweep; resume one that was interrupted.

    Parameters
    ----------
    spec : path, SweepSpec or mapping
        A sweep file (``docs/sweeps.md``), a parsed one, or its tables as a mapping (paths
        then relative to the current folder).
    out : path, optional
        The output folder; default ``results/<sweep file stem>`` (``results/sweep`` for a
        mapping).
    scheduler : str, optional
        None: a local Dask cluster (processes, ``workers`` of them, one thread each);
        ``"sequential"``: every run in this process, one after another (debugging, the
        reference); else the address of a Dask scheduler (``tcp://host:8786``).
    workers : int, optional
        Workers of the local cluster (default: one per core).
    force : bool
        Write into folders holding foreign files (kept; only parapath's replaced).
    figures : bool
        Draw the sweep file's ``[[figure]]``s into ``OUT/figures`` at the end.
    progress : bool
        Show a progress bar (rich, on stderr).
    log : callable, optional
        Called with one-line messages (dashboard address, summary).
    scheduler_timeout : float, optional
        Longest wait, s, for the scheduler at ``scheduler`` to answer (connection and
        handshake); default ``$PARAPATH_SCHEDULER_TIMEOUT``, else
        :data:`.scheduler.SCHEDULER_TIMEOUT_S`.

    Returns
    -------
    SweepResult

    Raises
    ------
    ParapathInputError
        A bad sweep file (before anything runs), an output folder with foreign files, no
        scheduler at ``scheduler``.
    KeyboardInterrupt
        On Ctrl-C / SIGTERM, after the table of the finished runs was written.
    """
    t0 = time.perf_counter()
    say = log or (lambda msg: None)
    sp, scheduler, timeout = _checked_request(spec, scheduler, workers, scheduler_timeout)
    stem = sp.path.stem if sp.path is not None else "sweep"
    out_dir = Path(out) if out is not None else Path("results") / stem
    out_dir = out_dir.resolve()
    _check_out(out_dir, force)
    runs = resolve_runs(sp)
    columns = table_columns(sp.swept_columns)
    tally = _Tally(runs, out_dir, columns, force)
    todo, n_skipped = tally.plan()
    n_refused = sum(1 for r in runs if r.error is not None)
    say(_plan_summary(runs, todo, tally.by_key, n_skipped, n_refused, out_dir / "runs"))
    dashboard = _execute(todo, tally, scheduler, workers, timeout, progress, stem, say)
    table = [tally.rows[i] for i in sorted(tally.rows)]
    n_failed = sum(1 for r in table if r["status"] != "done")
    figs: list[Path] = []
    if figures and sp.figures:
        from .studies import write_figures

        figs = write_figures(sp, table, out_dir / "figures", force=force)
    res = SweepResult(
        out=out_dir,
        rows=table,
        columns=columns,
        n_run=len(todo),
        n_skipped=n_skipped,
        n_failed=n_failed,
        figures=figs,
        dashboard=dashboard,
        wall_time=time.perf_counter() - t0,
        n_refused=n_refused,
        n_os_errors=len(tally.os_errors),
        os_error=tally.os_errors[0] if tally.os_errors else "",
    )
    say(
        f"sweep: {len(table) - n_failed} done ({n_skipped} from before), {n_failed} failed, "
        f"in {res.wall_time:.1f} s; table: {res.table}"
    )
    return res


def _checked_request(
    spec: str | os.PathLike[str] | SweepSpec | Mapping[str, Any],
    scheduler: str | None,
    workers: int | None,
    scheduler_timeout: float | None,
) -> tuple[SweepSpec, str | None, float]:
    """The parsed sweep, the checked scheduler address and its timeout (s; 0 without one)."""
    timeout = 0.0
    if scheduler is not None and scheduler != "sequential":
        # Before anything is read: an address that cannot be valid is refused at once.
        scheduler = check_scheduler_address(scheduler)
        timeout = check_scheduler_timeout(scheduler_timeout)
    if isinstance(spec, SweepSpec):
        sp = spec
    elif isinstance(spec, Mapping):
        sp = parse_sweep(spec)
    else:
        sp = load_sweep(spec)
    if workers is not None and (isinstance(workers, bool) or not 1 <= workers <= 1024):
        raise ParapathInputError(f"workers = {workers!r} must be an integer in [1, 1024]")
    if workers is not None and scheduler is not None:
        raise ParapathInputError(
            "--workers sets the size of the local cluster: leave it out with --scheduler "
            "(the scheduler's workers run the sweep)"
        )
    return sp, scheduler, timeout


class _Tally:
    """The table of a sweep while it runs: one row per run, rewritten as runs finish.

    Runs of one key (the same resolved input) share one optimisation and one folder; each
    keeps its own row. ``n_failed_run`` (a one-item list, shared with the progress bar)
    counts the runs that failed here, ``os_errors`` the messages of those that failed for an
    operating-system reason.
    """

    def __init__(
        self, runs: list[RunSpec], out_dir: Path, columns: tuple[str, ...], force: bool
    ) -> None:
        self.out_dir, self.columns, self.force = out_dir, columns, force
        self.rows: dict[int, dict[str, Any]] = {}
        self.by_key: dict[str, list[RunSpec]] = {}
        for r in runs:
            self.by_key.setdefault(r.key, []).append(r)
        self.last_write = 0.0
        self.n_failed_run = [0]
        self.os_errors: list[str] = []

    def record(self, run_key: str, metrics: Mapping[str, Any]) -> None:
        """The rows of every run of ``run_key`` from its metrics."""
        for r in self.by_key[run_key]:
            self.rows[r.index] = {
                "run": r.index,
                "key": r.folder_name,
                **r.swept,
                **{c: metrics.get(c) for c in METRIC_COLUMNS},
                "run_dir": f"runs/{r.folder_name}" if metrics.get("status") == "done" else None,
            }

    def plan(self) -> tuple[list[RunSpec], int]:
        """Record the refused runs and those done before; the runs to do (one per key) and
        the number of runs reused."""
        todo: list[RunSpec] = []
        n_skipped = 0
        for key, group in self.by_key.items():
            first = group[0]
            if first.error is not None:
                self.record(key, {"status": "failed", "error": first.error})
                continue
            done = _finished(self.out_dir / "runs" / first.folder_name, key, self.force)
            if done is not None:
                self.record(key, done)
                n_skipped += len(group)
            else:
                todo.append(first)
        return todo, n_skipped

    def flush(self, now: bool = False) -> None:
        """Rewrite the table, at most every :data:`_TABLE_INTERVAL_S` unless ``now``."""
        if not now and time.monotonic() - self.last_write < _TABLE_INTERVAL_S:
            return
        write_table(
            self.out_dir / "table", list(self.rows.values()), self.columns, force=self.force
        )
        self.last_write = time.monotonic()

    def finish(self, run: RunSpec, result: Mapping[str, Any]) -> None:
        """Write a finished run's folder (a done one) and its rows."""
        if result["row"].get("status") != "done":
            self.n_failed_run[0] += 1
            if result.get("os_error"):
                self.os_errors.append(str(result["row"].get("error")))
            self.record(run.key, result["row"])
            self.flush()
            return
        run_dir = self.out_dir / "runs" / run.folder_name
        try:
            _write_run(run_dir, run, result, self.force)
        finally:
            # A signal held during the folder's swap is raised when the swap is complete:
            # the run is on disk then, so its row goes into the table all the same.
            if (run_dir / "row.json").is_file():
                self.record(run.key, result["row"])
        self.flush()


def _plan_summary(
    runs: list[RunSpec],
    todo: list[RunSpec],
    by_key: Mapping[str, list[RunSpec]],
    n_skipped: int,
    n_refused: int,
    runs_dir: Path,
) -> str:
    """The line said before the runs start (run folders of other inputs included)."""
    names = {r.folder_name for r in runs}
    stale = (
        [d for d in runs_dir.iterdir() if d.name[:1] != "." and d.name not in names]
        if runs_dir.is_dir()
        else []
    )
    return (
        f"sweep: {len(runs)} runs, {n_skipped} done before (reused), {n_refused} refused, "
        f"{sum(len(by_key[r.key]) for r in todo)} to run"
        + (
            f"; {len(stale)} run folder(s) of other inputs (a changed config, file, "
            "parapath version or kernel) are kept, not reused"
            if stale
            else ""
        )
    )


def _execute(
    todo: list[RunSpec],
    tally: _Tally,
    scheduler: str | None,
    workers: int | None,
    timeout: float,
    progress: bool,
    stem: str,
    say: Callable[[str], None],
) -> str | None:
    """Run ``todo`` (in this process or on Dask), the table flushed at the end whatever
    happens; returns the Dask dashboard address, if any."""
    dashboard = None
    with contextlib.ExitStack() as stack:
        client = None
        if scheduler != "sequential" and todo:
            # Connect (or start the local cluster) before writing anything.
            client = stack.enter_context(client_for(scheduler, workers, timeout))
            dashboard = dashboard_link(client)
            if dashboard:
                say(f"dask dashboard: {dashboard}")
        (tally.out_dir / "runs").mkdir(parents=True, exist_ok=True)
        tally.flush(now=True)
        try:
            with _progress_bar(progress, len(todo), stem) as bar:
                if client is None:
                    for run in todo:
                        tally.finish(run, run_task(run.config))
                        bar(advance=1, failed=tally.n_failed_run[0])
                else:
                    _run_on_dask(client, todo, tally.finish, bar, tally.n_failed_run)
        finally:
            _final_flush(tally.flush)
    return dashboard
