"""Tests for the command line (parapath.cli): output values, exit codes, output folders.

Most commands run in-process through ``parapath.cli.main`` with ``capsys``; a few run the
installed console script in a subprocess to prove that bad input never shows a traceback.
"""

from __future__ import annotations

import csv
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import simpson

from parapath.actuators import robot_actuators
from parapath.cli import main
from parapath.problem import EnergyMeasure, Limits, Task, TrajectoryProblem
from parapath.reporting.folders import MANIFEST_NAME, write_manifest
from parapath.reporting.outputs import TRAJECTORY_COLUMNS, sample_count
from parapath.robots.capaman.inverse_kinematics import inverse_kinematics_position
from parapath.robots.capaman.kinematics import forward_kinematics
from parapath.robots.capaman.model import default_robot

ROOT = Path(__file__).resolve().parents[1]
PAPER_TOML = ROOT / "examples" / "paper.toml"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")
_CELL_SPLIT = re.compile(r"\s*[│┃|]\s*")


def run_cli(argv: list[str], capsys) -> tuple[int, str, str]:
    """Run ``parapath ARGV`` in-process; argparse errors arrive as SystemExit."""
    capsys.readouterr()
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    out, err = capsys.readouterr()
    return code, _ANSI.sub("", out), _ANSI.sub("", err)


def table_rows(text: str) -> list[list[str]]:
    """The cells of every body row of the rich tables in ``text``."""
    rows = []
    for line in text.splitlines():
        line = line.strip()
        if line[:1] not in ("│", "|"):
            continue
        rows.append([c for c in _CELL_SPLIT.split(line.strip("│┃| ")) if c != ""])
    return rows


def quantity_values(text: str) -> dict[str, tuple[float, str]]:
    """``quantity -> (number, unit)`` of a two-column rich table such as ``fk``'s."""
    out = {}
    for cells in table_rows(text):
        if len(cells) == 2:
            m = re.fullmatch(r"(-?[0-9.]+(?:e[-+]?\d+)?) (mm|deg)", cells[1])
            if m:
                out[cells[0]] = (float(m.group(1)), m.group(2))
    return out


def assert_input_error(code: int, out: str, err: str) -> None:
    """Exit code 2 and exactly one stderr line starting ``parapath``, without traceback."""
    assert code == 2, (code, out, err)
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("parapath"), err
    assert "Traceback" not in out + err


def assert_no_partial(parent: Path) -> None:
    left = [p.name for p in parent.iterdir() if ".partial-" in p.name or ".old-" in p.name]
    assert left == []


# ------------------------------------------------------------------------------ fk / ik


def test_fk_prints_strokes_centre_and_orientation(capsys):
    code, out, err = run_cli(["fk", "60", "50", "80"], capsys)
    assert code == 0, err
    assert err == ""
    vals = quantity_values(out)
    pose = forward_kinematics(default_robot().geometry, np.radians([60.0, 50.0, 80.0]))
    yaw, pitch, roll = np.degrees(pose.euler_zyx)
    expected = {
        "s1": (pose.stroke[0] * 1e3, "mm"),
        "s2": (pose.stroke[1] * 1e3, "mm"),
        "s3": (pose.stroke[2] * 1e3, "mm"),
        "x": (pose.position[0] * 1e3, "mm"),
        "y": (pose.position[1] * 1e3, "mm"),
        "z": (pose.position[2] * 1e3, "mm"),
        "yaw": (yaw, "deg"),
        "pitch": (pitch, "deg"),
        "roll": (roll, "deg"),
    }
    assert set(expected) <= set(vals), vals
    for key, (value, unit) in expected.items():
        # Printed with "%.4f": rounding error <= 5e-5 (+ float slack); source forward_kinematics.
        assert vals[key][1] == unit
        assert vals[key][0] == pytest.approx(value, abs=5.1e-5), key
    # The strokes of the start pose are within the +-50 mm limits (Table 1).
    assert "strokes in limits" in out
    assert re.search(r"strokes in limits\s*[│|]\s*yes", out)


@pytest.mark.parametrize("target_mm", [(0.0, 0.0, 170.0), (50.0, 0.0, 170.0)])
def test_ik_prints_every_solution(capsys, target_mm):
    code, out, err = run_cli(["ik", *(f"{v:g}" for v in target_mm)], capsys)
    assert code == 0, err
    geo = default_robot().geometry
    sols = inverse_kinematics_position(geo, np.asarray(target_mm) * 1e-3)
    rows = [r for r in table_rows(out) if r and r[0].isdigit()]
    assert len(rows) == len(sols.alpha) >= 2
    for i, (row, alpha) in enumerate(zip(rows, sols.alpha, strict=True)):
        assert row[0] == str(i + 1)
        # Angles printed with "%.6f" deg: rounding <= 5e-7 deg; source inverse_kinematics.
        np.testing.assert_allclose([float(v) for v in row[1:4]], np.degrees(alpha), atol=5.1e-7)
        # Strokes printed with "%.3f" mm: rounding <= 5e-4 mm; source forward_kinematics.
        strokes = forward_kinematics(geo, alpha).stroke * 1e3
        np.testing.assert_allclose([float(v) for v in row[4:7]], strokes, atol=5.1e-4)
        # Every printed solution really puts the centre on the target (closed-form FK,
        # Newton tolerance 1e-12 m -> 1e-9 mm is far below the 1e-6 mm asserted).
        np.testing.assert_allclose(
            forward_kinematics(geo, np.radians([float(v) for v in row[1:4]])).position * 1e3,
            target_mm,
            atol=1e-3,  # printed angles have 6 decimals: |dH| <= |J| 1e-8 rad ~ 1e-3 mm
        )


# ------------------------------------------------------------------------------ torques


def test_torques_prints_peak_torques_and_energies(capsys):
    code, out, err = run_cli(["torques", "--time", "2"], capsys)
    assert code == 0, err
    robot = default_robot()
    task = Task.from_degrees([60.0, 50.0, 80.0], [90.0, 120.0, 100.0])
    p = TrajectoryProblem(
        robot=robot,
        task=task,
        energy_measure=EnergyMeasure.ABSOLUTE,
        limits=Limits(time_min=2.0, time_max=2.0),
        time_guess=2.0,
        n_samples=1001,
    )
    st = p.states(p.x_guess, 1001)
    power = st["tau"] * st["q_dot"]
    t = st["t"]
    # Independent reference: composite Simpson (scipy) on the same 1001 samples.
    absolute = simpson(np.abs(power).sum(axis=1), x=t)
    expected = {
        "absolute": (absolute, "J"),
        "mean_absolute_power": (absolute / 2.0, "W"),
        "positive": (simpson(np.maximum(power, 0.0).sum(axis=1), x=t), "J"),
        "torque_squared": (simpson((st["tau"] ** 2).sum(axis=1), x=t), "N^2 m^2 s"),
        "net": (simpson(power.sum(axis=1), x=t), "J"),
    }
    # The drive energy of the shipped [actuators] (regeneration "none"): the breakdown's
    # scipy Simpson on the same samples (docs/actuators.md).
    drives = robot_actuators(p.robot)
    jf = [st[k].T[:, None, :] for k in ("tau", "q_dot", "q_ddot")]
    electrical = drives.breakdown(*jf, np.array([2.0]))["electrical"][0]
    expected["electrical"] = (electrical, "J")
    expected["mean_electrical_power"] = (electrical / 2.0, "W")
    assert "electrical energy breakdown" in out and "motor peaks" in out
    rows = table_rows(out)
    cranks = ("crank 1", "crank 2", "crank 3")
    peaks = {r[0]: float(r[1]) for r in rows if len(r) == 2 and r[0] in cranks}
    # Printed with "%.5f" N m: rounding <= 5e-6; source max |tau| over the 1001 samples.
    np.testing.assert_allclose(
        [peaks[c] for c in cranks], np.abs(st["tau"]).max(axis=0), atol=5.1e-6
    )
    energies = {r[0]: (float(r[1]), " ".join(r[2:])) for r in rows if r and r[0] in expected}
    assert set(energies) == {m.value for m in EnergyMeasure}
    for name, (value, unit) in expected.items():
        # Printed with "%.6g": relative rounding <= 5e-6 (quadrature rules agree to 1e-15).
        assert energies[name][0] == pytest.approx(value, rel=5e-6), name
        assert energies[name][1] == unit


def test_torques_descending_move(capsys):
    # The paper's move backwards: a valid rest-to-rest move inside every limit.
    code, out, err = run_cli(
        ["torques", "--start", "90", "120", "100", "--end", "60", "50", "80"], capsys
    )
    assert code == 0, err
    assert "absolute" in out


# ------------------------------------------------------------------------------- verify


def test_verify_no_simulation_passes(capsys):
    code, out, err = run_cli(["verify", "--no-simulation"], capsys)
    assert code == 0, out + err
    names = ("power balance", "path independence", "statics", "MuJoCo agreement")
    rows = {r[0]: r for r in table_rows(out) if r and r[0] in names}
    assert set(rows) == set(names)
    for name, row in rows.items():
        assert "PASS" in row, (name, row)
    assert "FAIL" not in out
    assert "MuJoCo forward simulation" not in out  # --no-simulation skips the demo


# ---------------------------------------------------------------------------- bad input


BAD_CONFIGS = {
    "inverted_time.toml": "[time]\nmin_s = 3.0\nmax_s = 1.0\n",
    "weights.toml": "[objective]\nweights = [0.8]\n",
    "type.toml": '[trajectory]\nn_ctrl = "eight"\n',
    "unknown_key.toml": "[objective]\nweight = [0.5, 0.5]\n",
    "measure.toml": '[objective]\nenergy_measure = "bogus"\n',
    "angles.toml": "[task]\nalpha_start_deg = [10.0, 50.0, 80.0]\n",
    "unreachable.toml": "[task]\nposition_start_mm = [0, 0, 300]\nposition_end_mm = [0, 0, 170]\n",
    "budget.toml": "[optimizer]\nbudget = 0\n",
    "method.toml": '[optimizer]\nmethod = "nope"\n',
    "syntax.toml": "x = [\n",
}


@pytest.fixture(scope="module")
def bad_config_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("bad_configs")
    for name, text in BAD_CONFIGS.items():
        (d / name).write_text(text)
    return d


@pytest.mark.parametrize(
    "argv",
    [
        # fk: non-numbers, non-finite, wrong count, out-of-range angles, no angles
        ["fk", "60", "abc", "80"],
        ["fk", "60", "nan", "80"],
        ["fk", "60", "50"],
        ["fk", "60", "50", "80", "1"],
        ["fk", "10", "50", "80"],
        ["fk", "60", "50", "136"],
        ["fk"],
        ["fk", "60", "50", "80", "--robot", "missing_robot.toml"],
        # ik: non-numbers, wrong count, unreachable, singular (all cranks at 90 deg)
        ["ik", "0", "0", "x"],
        ["ik", "1", "2"],
        ["ik", "0", "0", "1000"],
        ["ik", "0", "0", "150"],
        ["ik", "200", "0", "170"],
        ["ik", "0", "0", "180"],
        ["ik", "0", "0", "170", "--near", "1", "2"],
        # torques: out-of-range angles, wrong count, bad times
        ["torques", "--start", "10", "50", "80"],
        ["torques", "--end", "90", "120", "200"],
        ["torques", "--start", "60", "50"],
        ["torques", "--time", "0"],
        ["torques", "--time", "-1"],
        ["torques", "--time", "inf"],
        ["torques", "--time", "two"],
        # verify
        ["verify", "--seed", "-1"],
        ["verify", "--no-simulation", "--robot", "missing_robot.toml"],
        # unknown command / method, bad counts
        [],
        ["launch"],
        ["optimize", str(PAPER_TOML), "--method", "nope"],
        ["optimize", str(PAPER_TOML), "--budget", "-3"],
        ["optimize", str(PAPER_TOML), "--budget", "0", "--quiet"],
        ["pareto", str(PAPER_TOML), "--pop", "2", "--generations", "1", "--quiet"],
        ["pareto", str(PAPER_TOML), "--generations", "0", "--quiet"],
        ["paper", "--method", "nope"],
        ["paper", "--budget", "0", "--quick", "--quiet"],
        ["paper", "--seed", "x"],
    ],
    ids=lambda a: " ".join(a) or "(none)",
)
def test_bad_input_one_line_exit_2(capsys, tmp_path, monkeypatch, argv):
    monkeypatch.chdir(tmp_path)  # any default output folder would land here
    extra = ["--out", "o"] if argv[:1] == ["paper"] else []
    code, out, err = run_cli([*argv, *extra], capsys)
    assert_input_error(code, out, err)
    assert list(tmp_path.iterdir()) == []  # nothing written, not even results/


@pytest.mark.parametrize("command", ["optimize", "pareto"])
@pytest.mark.parametrize("config", [*sorted(BAD_CONFIGS), "missing.toml", "."])
def test_bad_config_writes_nothing(capsys, tmp_path, bad_config_dir, command, config):
    out_dir = tmp_path / "out"
    argv = [command, bad_config_dir / config, "--out", out_dir, "--quiet"]
    if command == "pareto":
        argv += ["--pop", "8", "--generations", "1"]
    else:
        argv += ["--budget", "20"]
    code, out, err = run_cli(argv, capsys)
    assert_input_error(code, out, err)
    assert not out_dir.exists()
    assert list(tmp_path.iterdir()) == []


def _console_script() -> list[str]:
    script = Path(sys.executable).with_name("parapath")
    return [str(script)] if script.exists() else [sys.executable, "-m", "parapath.cli"]


def test_console_script_bad_input_no_traceback(tmp_path):
    """The installed script, in subprocesses (run concurrently to save time)."""
    cases = [
        ["fk", "60", "50"],  # ParapathInputError path
        ["ik", "0", "0", "abc"],  # argparse path
        ["optimize", "does_not_exist.toml", "--quiet"],  # missing config file
    ]
    env = {**os.environ, "NO_COLOR": "1"}
    procs = [
        subprocess.Popen(
            [*_console_script(), *argv],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            cwd=tmp_path,
            env=env,
        )
        for argv in cases
    ]
    for argv, proc in zip(cases, procs, strict=True):
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 2, (argv, err)
        assert "Traceback" not in out + err, argv
        lines = err.splitlines()
        assert len(lines) == 1 and lines[0].startswith("parapath"), (argv, err)
    assert list(tmp_path.iterdir()) == []


def test_module_entry_flushes_a_pipe_and_runs_the_exit_handlers(tmp_path):
    """``python -m parapath`` ends by os._exit after the exit handlers (cli.main.run): the
    whole table reaches a pipe, the exit code is main()'s, and an atexit handler still
    runs (here one that a sitecustomize-like -c prelude registers)."""
    marker = tmp_path / "atexit.txt"
    prelude = (
        "import atexit, pathlib, runpy, sys; "
        f"atexit.register(pathlib.Path({str(marker)!r}).write_text, 'ran'); "
        "sys.argv = ['parapath', 'fk', '60', '70', '80']; "
        "runpy.run_module('parapath', run_name='__main__')"
    )
    env = {**os.environ, "NO_COLOR": "1", "COLUMNS": "100"}
    proc = subprocess.run(
        [sys.executable, "-c", prelude], capture_output=True, text=True, env=env, timeout=60
    )
    assert proc.returncode == 0, proc.stderr
    # The table's last rows (rich prints it whole, so the pipe got every line).
    assert "closure condition number" in proc.stdout and proc.stdout.rstrip().endswith("┘")
    assert marker.read_text() == "ran"


# ---------------------------------------------------------------------- optimize / pareto


def test_optimize_writes_trajectory_and_result(capsys, tmp_path):
    out_dir = tmp_path / "opt"
    out_dir.mkdir()
    # An earlier parapath output (every file listed, unchanged, in its manifest) is
    # replaced as a whole.
    (out_dir / "result.json").write_text("{}")
    (out_dir / "stale.txt").write_text("from an earlier run")
    write_manifest(out_dir)
    code, out, err = run_cli(
        ["optimize", PAPER_TOML, "--out", out_dir, "--budget", "400"], capsys
    )  # not --quiet: the summary table is read below
    assert code == 0, err
    assert sorted(p.name for p in out_dir.iterdir()) == [
        MANIFEST_NAME,
        "result.json",
        "trajectory.csv",
    ]
    assert_no_partial(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["opt"]

    result = json.loads((out_dir / "result.json").read_text())
    assert result["format"] == "parapath-result/1"
    assert result["run"]["method"] == "hybrid"  # from [optimizer] of paper.toml
    assert result["run"]["seed"] == 0
    assert result["problem"]["objective"]["weights"] == [0.8, 0.2]
    assert result["problem"]["objective"]["energy_measure"] == "mean_absolute_power"
    res = result["result"]
    assert res["feasible"] is True
    # The printed f ("%.6f") is the stored f: rounding <= 5e-7.
    m = re.search(r"\bf\s*[│|]\s*([0-9.]+)", out)
    assert m and float(m.group(1)) == pytest.approx(res["f"], abs=5.1e-7)
    assert res["f"] < 1.0  # better than the guess, whose f is 1 by definition
    assert "wrote" in out

    with (out_dir / "trajectory.csv").open(newline="") as fh:
        header = next(csv.reader(fh))
    assert tuple(header) == TRAJECTORY_COLUMNS
    data = np.loadtxt(out_dir / "trajectory.csv", delimiter=",", skiprows=1)
    assert data.shape == (sample_count(res["time_s"]), len(TRAJECTORY_COLUMNS))
    # Last sample at T (linspace endpoint, exact up to float rounding 1e-12 s).
    assert data[-1, 0] == pytest.approx(res["time_s"], abs=1e-12)


def test_pareto_writes_csv_json_png(capsys, tmp_path):
    out_dir = tmp_path / "front"
    code, out, err = run_cli(
        ["pareto", PAPER_TOML, "--method", "nsga2", "--pop", "12", "--generations", "3",
         "--quiet", "--out", out_dir],
        capsys,
    )  # fmt: skip
    assert code == 0, err
    assert sorted(p.name for p in out_dir.iterdir()) == [
        MANIFEST_NAME,
        "pareto.csv",
        "pareto.json",
        "pareto.png",
    ]
    assert_no_partial(tmp_path)
    assert (out_dir / "pareto.png").read_bytes()[:8] == PNG_SIGNATURE

    front = json.loads((out_dir / "pareto.json").read_text())
    assert {"energy", "time_s", "x", "seed", "settings", "versions"} <= set(front)
    n = len(front["energy"])
    assert n >= 1 and len(front["time_s"]) == n and len(front["x"]) == n
    assert front["settings"]["pop_size"] == 12
    assert front["settings"]["generations"] == 3

    with (out_dir / "pareto.csv").open(newline="") as fh:
        rows = list(csv.reader(fh))
    n_var = len(front["x"][0])
    assert rows[0] == ["time_s", "energy_W", *(f"x{i}" for i in range(n_var))]
    table = np.array(rows[1:], dtype=float)
    assert table.shape == (n, 2 + n_var)
    # repr() in the CSV, JSON floats: the same doubles (exact).
    np.testing.assert_array_equal(table[:, 0], front["time_s"])
    np.testing.assert_array_equal(table[:, 1], front["energy"])
    # T is the last design variable and lies in the paper's bounds [1, 3] s (Table 2),
    # and the front is sorted by increasing time (ParetoResult docstring).
    np.testing.assert_array_equal(table[:, -1], table[:, 0])
    assert np.all((table[:, 0] >= 1.0 - 1e-12) & (table[:, 0] <= 3.0 + 1e-12))
    assert np.all(np.diff(table[:, 0]) >= 0.0)
    assert np.all(np.isfinite(table)) and np.all(table[:, 1] > 0.0)
    assert f"{n} non-dominated points" in out


def test_interrupt_exit_130_and_no_output(capsys, tmp_path, monkeypatch):
    import parapath.optimizers as optimizers

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(optimizers, "minimize", interrupted)
    out_dir = tmp_path / "opt"
    code, out, err = run_cli(["optimize", PAPER_TOML, "--out", out_dir, "--quiet"], capsys)
    assert code == 130
    assert err.startswith("parapath") and len(err.splitlines()) == 1
    assert "Traceback" not in out + err
    assert list(tmp_path.iterdir()) == []


def test_version(capsys):
    code, out, _ = run_cli(["--version"], capsys)
    assert code == 0
    assert re.fullmatch(r"parapath \d+\.\d+\.\d+\S*\n", out)


def test_torques_and_verify_take_any_robot(capsys):
    """Issue 11: --robot KIND on the robot-generic commands; fk/ik say they are CaPaMan's."""
    code, out, err = run_cli(["torques", "--robot", "delta", "--time", "0.5"], capsys)
    assert code == 0, err
    labels = {r[0] for r in table_rows(out)}
    assert {"arm 1", "arm 2", "arm 3"} <= labels
    code, out, err = run_cli(["fk", "10", "10", "10", "--robot", "delta"], capsys)
    assert code == 2 and "fk and ik are CaPaMan's commands" in err
    assert len(err.strip().splitlines()) == 1
