"""Tests for sweeps (parapath.studies.sweeps): the sweep file, the Dask and in-process paths,
resume after a kill, failed runs, a scheduler with separately started workers, the CLI.

Runs are small (CaPaMan, hybrid with a budget of 200 evaluations, about 0.1-0.3 s each);
the results of the Dask paths are compared with the in-process path, which runs the same
function (parapath.studies.sweeps.run_task) with one BLAS thread: equal to the last bit.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

import parapath
from parapath.cli import main
from parapath.core.errors import ParapathInputError
from parapath.reporting.folders import MANIFEST_NAME, scan_output_dir
from parapath.studies.sweeps import (
    METRIC_COLUMNS,
    RUN_FILES,
    load_sweep,
    parse_sweep,
    resolve_runs,
)
from parapath.studies.sweeps.table import read_table_csv

ROOT = Path(__file__).resolve().parents[1]
CARTESIAN = ROOT / "examples" / "cartesian.toml"
BIN = Path(sys.executable).parent

#: Two reachable goals (examples/cartesian.toml's start and end are reachable; so is
#: (10, 10, 170) mm: parapath ik 10 10 170 finds crank angles inside the limits).
GOALS = [[8.0, -6.0, 168.0], [10.0, 10.0, 170.0]]
#: Four reachable goals (the energy map's grid: examples/sweeps/energy_map.toml).
FOUR_GOALS = [[8.0, -6.0, 168.0], [10.0, 10.0, 170.0], [-10.0, 10.0, 170.0], [10.0, -20.0, 170.0]]
#: Columns that depend on where and when a run ran, not on its config.
_WHERE = ("wall_time_s", "worker")


def _sweep_file(folder: Path, *, goals=GOALS, methods=("hybrid",), options: bool = False) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "small.toml"
    path.write_text(
        f'base = "{CARTESIAN.as_posix()}"\n'
        "[set]\n"
        '"optimizer.budget" = 200\n'
        '"optimizer.seed" = 3\n'
        + ('"optimizer.pop_size" = 8\n"optimizer.generations" = 3\n' if options else "")
        + "[[axis]]\n"
        'key = "task.position_end_mm"\n'
        f"values = {json.dumps(goals)}\n"
        'columns = ["x_mm", "y_mm", "z_mm"]\n'
        "[[axis]]\n"
        'key = "optimizer.method"\n'
        f"values = {json.dumps(list(methods))}\n",
        encoding="utf-8",
    )
    return path


def _metrics(rows):
    return [{k: v for k, v in r.items() if k not in _WHERE} for r in rows]


# --------------------------------------------------------------------------- sweep file


def test_expansion_product_zip_groups_and_keys(tmp_path):
    spec = parse_sweep(
        {
            "base": str(CARTESIAN),
            "axis": [
                {"key": "time.max_s", "linspace": [2.0, 3.0, 3]},
                {"key": "task.position_end_mm", "values": GOALS, "group": "g"},
                {"key": "objective.weights", "values": [[1, 1], [3, 1]], "group": "g"},
            ],
        }
    )
    runs = resolve_runs(spec)
    # product of (3 times) x (2 zipped pairs) = 6 runs, the first axis slowest
    assert len(runs) == 6
    assert [r.swept["time.max_s"] for r in runs] == [2.0, 2.0, 2.5, 2.5, 3.0, 3.0]
    assert runs[1].config["objective"]["weights"] == [3, 1]
    assert runs[1].config["task"]["position_end_mm"] == GOALS[1]
    assert len({r.key for r in runs}) == 6
    # the key is the hash of the resolved config: the same sweep resolves to the same keys,
    # a config that differs in one value has another key
    assert [r.key for r in resolve_runs(spec)] == [r.key for r in runs]
    zipped = parse_sweep({**spec_dict(), "mode": "zip"})
    assert [r.swept["time.max_s"] for r in resolve_runs(zipped)] == [2.0, 3.0]


def spec_dict():
    return {
        "base": str(CARTESIAN),
        "axis": [
            {"key": "time.max_s", "values": [2.0, 3.0]},
            {"key": "time.min_s", "values": [0.5, 0.6]},
        ],
    }


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"axes": 1}, "sweep key 'axes': is not known"),
        ({"mode": "cross"}, "sweep mode: 'cross' must be 'product' or 'zip'"),
        ({"axis": [{"key": "time.max", "values": [1]}]}, "unknown config key; allowed in [time]"),
        ({"axis": [{"key": "tasks.x", "values": [1]}]}, "unknown config section 'tasks'"),
        (
            {"axis": [{"key": "time.max_s", "values": []}]},
            "axis 1 (time.max_s): the axis is empty",
        ),
        ({"axis": [{"key": "time.max_s", "values": ["2"]}]}, "has the wrong type: expected"),
        ({"axis": [{"key": "time.max_s", "linspace": [1, 2, 0]}]}, "num = 0 must be in"),
        ({"axis": [{"key": "time.max_s"}]}, "give exactly one of values"),
        ({"axis": [{"key": "time.max_s", "values": [1], "step": 1}]}, "unknown key 'step'"),
        (
            {
                "axis": [
                    {"key": "time.max_s", "values": [2, 3], "group": "t"},
                    {"key": "time.min_s", "values": [1], "group": "t"},
                ]
            },
            "group 't': zipped axes need the same length, got time.max_s 2, time.min_s 1",
        ),
        ({"set": {"optimizer": {"budgets": 3}}}, "unknown config key; allowed in [optimizer]"),
        (
            {"axis": [{"key": "robot.geometry.crank_length_mm", "values": [80]}]},
            "'robot.geometry.crank_length_mm': unknown capaman robot key",
        ),
        ({"figure": [{"kind": "heatmap", "x": "energy"}]}, "a heat map needs y"),
        ({"figure": [{"kind": "line", "x": "nope"}]}, "'nope' is not a column"),
    ],
)
def test_bad_sweep_is_one_line_naming_it(change, message):
    data = {"base": str(CARTESIAN), "axis": [{"key": "time.max_s", "values": [2.0]}], **change}
    with pytest.raises(ParapathInputError) as err:
        resolve_runs(parse_sweep(data))
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_csv_axis_and_refused_runs(tmp_path):
    (tmp_path / "goals.csv").write_text("x_mm,y_mm,z_mm,note\n8,-6,168,a\n500,0,170,b\n")
    spec = parse_sweep(
        {
            "base": str(CARTESIAN),
            "axis": [
                {
                    "key": "task.position_end_mm",
                    "csv": "goals.csv",
                    "columns": ["x_mm", "y_mm", "z_mm"],
                }
            ],
        },
        base_dir=tmp_path,
    )
    runs = resolve_runs(spec)
    assert [r.config["task"]["position_end_mm"] for r in runs] == [[8, -6, 168], [500, 0, 170]]
    assert runs[0].error is None
    assert "position_end_mm" in runs[1].error  # unreachable: refused, named, not started
    with pytest.raises(ParapathInputError, match="every run of the sweep is refused"):
        resolve_runs(parse_sweep({"axis": [{"key": "time.min_s", "values": [5.0]}]}))


def test_example_sweeps_parse():
    for name, n in (("energy_map", 81), ("design_study", 27)):
        spec = load_sweep(ROOT / "examples" / "sweeps" / f"{name}.toml")
        assert spec.n_runs == n  # 9 x 9 grid; 9 crank lengths x 3 moves


def _small_study(name: str, axis_edit) -> parapath.studies.sweeps.SweepSpec:
    """An example study at a test's size: fewer axis values, budget 100."""
    import tomllib

    folder = ROOT / "examples" / "sweeps"
    data = tomllib.loads((folder / f"{name}.toml").read_text())
    axis_edit(data["axis"])
    data["set"]["optimizer.budget"] = 100
    return parse_sweep(data, base_dir=folder)


def test_example_studies_write_tables_and_figures(tmp_path):
    def grid3(axes):
        axes[0]["grid"] = [[-10.0, 10.0, 3], [-10.0, 10.0, 3], 170.0]

    em = parapath.sweep(_small_study("energy_map", grid3), tmp_path / "em", scheduler="sequential")
    assert len(em.rows) == 9
    # the centre of the grid is the start: no move, refused; the 8 neighbours are reachable
    assert [r["status"] for r in em.rows].count("done") == 8
    assert "no move" in em.rows[4]["error"]

    def two_lengths(axes):
        for a in axes[:2]:
            a["linspace"] = [70.0, 90.0, 2]

    ds = parapath.sweep(
        _small_study("design_study", two_lengths), tmp_path / "ds", scheduler="sequential"
    )
    assert [r["move"] for r in ds.rows] == ["paper", "lift", "twist"] * 2
    assert all(r["status"] == "done" for r in ds.rows)
    for res, name in ((em, "energy_map.png"), (ds, "design_study.png")):
        assert res.figures == [res.out / "figures" / name]
        assert res.figures[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert scan_output_dir(res.out / "figures").foreign == []


# ------------------------------------------------------------------------------ running


def test_local_cluster_equals_sequential_and_failures_are_recorded(tmp_path):
    # slsqp refuses the pop_size/generations that de uses: those runs fail on their worker
    path = _sweep_file(tmp_path, methods=("de", "slsqp"), options=True)
    dist = parapath.sweep(path, tmp_path / "dist", workers=2)
    seq = parapath.sweep(path, tmp_path / "seq", scheduler="sequential")
    assert len(dist.rows) == 4 and dist.n_run == 4
    assert [r["status"] for r in dist.rows] == ["done", "failed", "done", "failed"]
    assert all("'pop_size'" in r["error"] for r in dist.rows if r["status"] == "failed")
    assert _metrics(dist.rows) == _metrics(seq.rows)  # same seeds, same bits
    done = [r for r in dist.rows if r["status"] == "done"]
    assert all(r["seed"] == 3 and r["method"] == "de" and r["n_evaluations"] > 0 for r in done)
    # the table on disk: CSV and Parquet, one row per run in sweep order, every column
    csv_rows = read_table_csv(dist.table)
    assert [int(r["run"]) for r in csv_rows] == [0, 1, 2, 3]
    assert list(csv_rows[0]) == list(dist.columns)
    assert set(METRIC_COLUMNS) <= set(dist.columns)
    parquet = pq.read_table(dist.out / "table" / "results.parquet").to_pylist()
    assert _metrics(parquet) == _metrics(dist.rows)
    # each done run has the files `parapath optimize` writes, owned by a manifest
    for r in done:
        folder = dist.out / r["run_dir"]
        assert sorted(p.name for p in folder.iterdir()) == sorted([*RUN_FILES, MANIFEST_NAME])
        result = json.loads((folder / "result.json").read_text())
        assert result["result"]["f"] == r["f"]
        assert scan_output_dir(folder).foreign == []
    assert dist.figures == []


def _wait_for(predicate, timeout: float, proc=None) -> None:
    end = time.monotonic() + timeout
    while not predicate():
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the process ended early: {proc.stderr.read()}")
        if time.monotonic() > end:
            raise AssertionError("timed out")
        time.sleep(0.02)


def test_resume_after_a_killed_sweep(tmp_path):
    path = _sweep_file(tmp_path, goals=FOUR_GOALS, methods=("hybrid", "de"))
    out = tmp_path / "out"
    cmd = [str(BIN / "parapath"), "sweep", str(path), "--out", str(out), "--quiet"]
    proc = subprocess.Popen([*cmd, "--scheduler", "sequential"], stderr=subprocess.PIPE, text=True)
    runs = out / "runs"

    def finished() -> list[Path]:
        if not runs.is_dir():
            return []
        # a run folder is complete once swapped in (not the hidden .KEY.partial-* staging)
        return [p for p in runs.iterdir() if p.name[0] != "." and (p / MANIFEST_NAME).is_file()]

    try:
        _wait_for(lambda: len(finished()) >= 2, 60, proc)
        proc.send_signal(signal.SIGKILL)  # no clean-up at all
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    before = {p.name: (p / "row.json").stat().st_mtime_ns for p in finished()}
    assert 2 <= len(before) < 8, "killed mid-sweep"
    res = parapath.sweep(path, out, scheduler="sequential")
    assert res.n_skipped == len(before) and res.n_run == 8 - len(before)
    assert [r["status"] for r in res.rows] == ["done"] * 8
    assert [int(r["run"]) for r in read_table_csv(res.table)] == list(range(8))
    # the finished runs were not run again: their files are the same files
    assert {n: (runs / n / "row.json").stat().st_mtime_ns for n in before} == before
    # and a third call runs nothing
    again = parapath.sweep(path, out, scheduler="sequential")
    assert again.n_run == 0 and again.n_skipped == 8
    assert _metrics(again.rows) == _metrics(res.rows)


def test_interrupt_keeps_the_table_of_the_finished_runs(tmp_path):
    # SIGTERM: the same path as Ctrl-C (SIGINT), which a non-interactive shell may ignore
    # in background jobs (and so in their children)
    path = _sweep_file(tmp_path, goals=FOUR_GOALS, methods=("hybrid", "de"))
    out = tmp_path / "out"
    cmd = [str(BIN / "parapath"), "sweep", str(path), "--out", str(out), "--quiet"]
    proc = subprocess.Popen([*cmd, "--scheduler", "sequential"], stderr=subprocess.PIPE, text=True)
    runs = out / "runs"

    def n_finished() -> int:
        return len(list(runs.glob("[!.]*/row.json"))) if runs.is_dir() else 0

    try:
        _wait_for(lambda: n_finished() >= 2, 60, proc)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143
    assert (
        err.startswith("parapath: interrupted (SIGTERM): the finished runs")
        and err.count("\n") == 1
    )
    rows = read_table_csv(out / "table" / "results.csv")
    assert 2 <= len(rows) == n_finished() < 8  # every finished run, and only those
    assert all(r["status"] == "done" for r in rows)
    assert not list(out.glob(".*")) and not list(runs.glob(".*"))  # no staging left


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_scheduler_with_separately_started_workers(tmp_path):
    """A cluster as on several machines: `dask scheduler` and two `dask worker` processes
    started on their own, the sweep pointed at the scheduler's address."""
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = tmp_path / "logs"
    logs.mkdir()
    procs = []

    def start(args, name):
        fh = (logs / f"{name}.log").open("w")
        procs.append(subprocess.Popen([str(BIN / "dask"), *args], stdout=fh, stderr=fh))

    try:
        start(
            ["scheduler", "--host", "127.0.0.1", "--port", str(port), "--dashboard-address", ":0"],
            "scheduler",
        )
        for k in range(2):
            start(
                [
                    "worker",
                    address,
                    "--nworkers",
                    "1",
                    "--nthreads",
                    "1",
                    "--no-dashboard",
                    "--no-nanny",
                    "--death-timeout",
                    "30",
                ],
                f"w{k}",
            )
        _wait_for(lambda: _answers(port), 30)
        with Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=60)
        path = _sweep_file(tmp_path, goals=[*FOUR_GOALS, FOUR_GOALS[0]], methods=("hybrid",))
        out = tmp_path / "out"
        code = main(["sweep", str(path), "--out", str(out), "--scheduler", address, "--quiet"])
        assert code == 0
    finally:
        # the workers first (a worker whose scheduler is gone first waits to reconnect)
        for p in procs[:0:-1] + procs[:1]:
            p.terminate()
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(10)
    rows = read_table_csv(out / "table" / "results.csv")
    assert [r["status"] for r in rows] == ["done"] * 5
    assert len({r["worker"] for r in rows}) == 2  # both workers ran runs
    # a duplicate config (the first goal again) is the same run key: same row, same folder
    assert rows[0]["key"] == rows[4]["key"] and rows[0]["f"] == rows[4]["f"]
    seq = parapath.sweep(path, tmp_path / "seq", scheduler="sequential")
    assert [float(r["f"]) for r in rows] == [r["f"] for r in seq.rows]


def _answers(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


# ----------------------------------------------------------------------- folders and CLI


def test_foreign_files_are_never_replaced(tmp_path, capsys):
    path = _sweep_file(tmp_path, goals=GOALS[:1])
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    code = main(["sweep", str(path), "--out", str(out), "--scheduler", "sequential", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "notes.txt" in err and err.count("\n") == 1
    res = parapath.sweep(path, out, scheduler="sequential", force=True)
    assert res.rows[0]["status"] == "done"
    assert (out / "notes.txt").read_text() == "mine"
    (out / "notes.txt").unlink()
    # a file of the user's inside a run folder: refused without --force, kept with it
    run_dir = out / res.rows[0]["run_dir"]
    (run_dir / "mine.txt").write_text("keep")
    (run_dir / "row.json").write_text("{}")  # changed since: not parapath's any more
    with pytest.raises(ParapathInputError, match="did not write"):
        parapath.sweep(path, out, scheduler="sequential")
    (run_dir / "row.json").unlink()
    res = parapath.sweep(path, out, scheduler="sequential", force=True)
    assert res.n_run == 1 and (run_dir / "mine.txt").read_text() == "keep"


def test_cli_bad_sweep_file_one_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[[axis]]\nkey = "time.max_s"\nvalues = []\n')
    r = subprocess.run(
        [str(BIN / "parapath"), "sweep", str(bad), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        env={**os.environ, "PARAPATH_TRACEBACK": ""},
    )
    assert r.returncode == 2
    assert r.stderr.strip() == (
        "parapath: error: sweep axis 1 (time.max_s): the axis is empty: give at least one value"
    )
    assert not (tmp_path / "o").exists()


def test_a_run_stopped_by_sigterm_reports_sigterm(tmp_path, monkeypatch):
    # A signal that arrives while an optimisation runs stops it early (res.interrupted);
    # the run must then raise the signal received, so the CLI exits 143 for SIGTERM, not
    # 130 (the race test_interrupt_keeps_the_table_of_the_finished_runs hit now and then).
    import types

    import parapath.optimizers as optimizers
    from parapath.reporting import folders
    from parapath.studies.sweeps import run_task

    run = resolve_runs(load_sweep(_sweep_file(tmp_path)))[0]
    monkeypatch.setattr(folders._STATE, "received", None)

    def stopped_by_sigterm(*args, **kwargs):
        folders._STATE.received = signal.SIGTERM  # as the handler does
        return types.SimpleNamespace(interrupted=True)

    monkeypatch.setattr(optimizers, "minimize", stopped_by_sigterm)
    with pytest.raises(KeyboardInterrupt) as info:  # a bare one would mean "SIGINT"
        run_task(run.config)
    assert isinstance(info.value, folders.Interrupted)
    assert info.value.signum == signal.SIGTERM
