"""Tests of ``parapath paper``: the reproduction folder, its files and its numbers.

One quick run (``parapath paper --quick --quiet``, in-process) is shared by the module; the
failure tests replay its optimisation results through monkeypatched solvers, so that only
the writing phase runs again.
"""

from __future__ import annotations

import base64
import csv
import json
import math
import os
import re
from pathlib import Path

import numpy as np
import pytest

import parapath.reporting.outputs as outputs_mod
import parapath.studies.common as common_mod
import parapath.studies.paper.pipeline as paper_mod
import parapath.studies.paper.report as report_mod
from parapath.cli import main
from parapath.config import PAPER_WEIGHTS
from parapath.core.errors import ParapathInputError
from parapath.reporting.browser_check import check_media
from parapath.reporting.folders import MANIFEST_NAME, staged_output_dir, write_manifest
from parapath.reporting.outputs import TRAJECTORY_COLUMNS, sample_count
from parapath.studies.paper import (
    TABLE2_COLUMNS,
    PaperRun,
    PaperSettings,
    case_folder,
    reproduce_paper,
)
from parapath.studies.paper.report import ANIMATION_FILE, ANIMATION_FPS, FIGURE_FILES

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
MEASURES = ("mean_absolute_power", "absolute")
DEG = math.pi / 180.0
# The paper's Section 5 task and Table 1 limits.
ALPHA_START = np.array([60.0, 50.0, 80.0]) * DEG
ALPHA_END = np.array([90.0, 120.0, 100.0]) * DEG
ALPHA_LIMITS = (45.0 * DEG, 135.0 * DEG)
STROKE_LIMITS = (-0.050, 0.050)
CASES = [(m, w) for m in MEASURES for w in PAPER_WEIGHTS]


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory) -> tuple[Path, PaperRun]:
    """``parapath paper --quick --out TMP --quiet`` in-process; the PaperRun is captured."""
    parent = tmp_path_factory.mktemp("paper")
    out = parent / "paper"
    captured: list[PaperRun] = []
    original = paper_mod.reproduce_paper

    def capture(*args, **kwargs):
        run = original(*args, **kwargs)
        captured.append(run)
        return run

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(paper_mod, "reproduce_paper", capture)
        assert main(["paper", "--quick", "--out", str(out), "--quiet"]) == 0
    assert len(captured) == 1
    return out, captured[0]


@pytest.fixture(scope="module")
def out_dir(paper_run) -> Path:
    return paper_run[0]


@pytest.fixture(scope="module")
def table2(out_dir) -> list[dict[str, str]]:
    with (out_dir / "table2.csv").open(newline="") as fh:
        reader = csv.DictReader(fh)
        assert tuple(reader.fieldnames or ()) == TABLE2_COLUMNS
        return list(reader)


def _row(table2, measure: str, w: tuple[float, float]) -> dict[str, str]:
    (row,) = [
        r
        for r in table2
        if r["energy_measure"] == measure and (float(r["w1"]), float(r["w2"])) == w
    ]
    return row


def _trajectory_files(out_dir: Path) -> list[Path]:
    return [out_dir / case_folder(m, w) / "trajectory.csv" for m, w in CASES] + [
        out_dir / "guess" / "trajectory.csv"
    ]


# --------------------------------------------------------------------------- the folder


def test_every_file_exists(out_dir):
    expected = {
        "table2.csv",
        "table2.md",
        "report.html",
        "run.json",
        *FIGURE_FILES,
        ANIMATION_FILE,  # make demo leaves an animation in results/paper (issue 16)
        "guess/trajectory.csv",
        ".parapath-manifest.json",  # the ownership manifest (docs/outputs.md)
    }
    for m, w in CASES:
        expected |= {f"{case_folder(m, w)}/trajectory.csv", f"{case_folder(m, w)}/result.json"}
    present = {p.relative_to(out_dir).as_posix() for p in out_dir.rglob("*") if p.is_file()}
    assert present == expected
    assert len(FIGURE_FILES) == 8
    assert len({case_folder(m, w) for m, w in CASES}) == 6
    assert case_folder("mean_absolute_power", (0.8, 0.2)) == "mean_absolute_power_w1_0.80_w2_0.20"


def test_staging_folder_is_gone(out_dir, paper_run):
    # The run was assembled under .paper.partial-* and renamed: nothing else in the parent.
    assert [p.name for p in out_dir.parent.iterdir()] == ["paper"]
    run = paper_run[1]
    assert sorted(run.files) == sorted(p for p in out_dir.rglob("*") if p.is_file())


def test_table2_csv(table2, paper_run):
    assert len(table2) == 6
    assert {(r["energy_measure"], float(r["w1"]), float(r["w2"])) for r in table2} == {
        (m, *w) for m, w in CASES
    }
    run = paper_run[1]
    for r in table2:
        f, e, t = float(r["f_optimum"]), float(r["energy_optimum"]), float(r["time_optimum_s"])
        e0, t0 = float(r["energy_initial"]), float(r["time_initial_s"])
        res = run.results[(r["energy_measure"], (float(r["w1"]), float(r["w2"])))]
        # repr() round-trips doubles: the CSV holds the run's values exactly.
        assert (f, e, t) == (res.f, res.energy, res.time)
        assert float(r["f_initial"]) == 1.0
        assert t0 == 2.0  # T0 of the paper (Section 5)
        assert (
            r["energy_unit"] == {"mean_absolute_power": "W", "absolute": "J"}[r["energy_measure"]]
        )
        # The indices are 100 (initial - optimum) / initial (paper.py _index), to 1e-9 %.
        assert float(r["f_index_pct"]) == pytest.approx(100.0 * (1.0 - f), abs=1e-9)
        assert float(r["energy_index_pct"]) == pytest.approx(100.0 * (e0 - e) / e0, abs=1e-9)
        assert float(r["time_index_pct"]) == pytest.approx(100.0 * (t0 - t) / t0, abs=1e-9)
        # f = w1 E/E0 + w2 T/T0 (docs/problem.md), to float rounding (1e-12).
        w1, w2 = float(r["w1"]), float(r["w2"])
        assert f == pytest.approx(w1 * e / e0 + w2 * t / t0, abs=1e-12)


def test_table2_paper_pattern(table2):
    """The structure of the paper's Table 2 with the paper preset (README, docs/problem.md)."""
    row = _row(table2, "mean_absolute_power", (0.8, 0.2))
    # Energy-heavy weighting: T at its 3 s upper bound (bound constraint, 1e-9 s).
    assert float(row["time_optimum_s"]) == pytest.approx(3.0, abs=1e-9)
    assert float(row["energy_optimum"]) < float(row["energy_initial"])
    for measure in MEASURES:
        # Time-heavy weighting: T at (or within 0.1 s of) its 1 s lower bound.
        assert float(_row(table2, measure, (0.2, 0.8))["time_optimum_s"]) <= 1.1
    for r in table2:
        # Every optimum improves on the guess (f = 1 there by definition).
        assert float(r["f_optimum"]) < 1.0


def test_table2_md(out_dir, table2):
    text = (out_dir / "table2.md").read_text()
    assert text.startswith("# Table 2")
    for w in PAPER_WEIGHTS:
        assert f"| ({w[0]}, {w[1]}) | paper (printed) |" in text
        for m in MEASURES:
            assert f"| ({w[0]}, {w[1]}) | parapath, {m} |" in text
    # f printed with 4 decimals in the markdown; the CSV holds the full value.
    row = _row(table2, "mean_absolute_power", (0.8, 0.2))
    assert f"| {float(row['f_optimum']):.4f} |" in text


# -------------------------------------------------------------------------- trajectories


@pytest.mark.parametrize("index", range(len(CASES) + 1))
def test_trajectory_csv(out_dir, index):
    path = _trajectory_files(out_dir)[index]
    with path.open(newline="") as fh:
        assert tuple(next(csv.reader(fh))) == TRAJECTORY_COLUMNS
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    col = {name: data[:, i] for i, name in enumerate(TRAJECTORY_COLUMNS)}
    alpha = np.stack([col[f"alpha{k}"] for k in (1, 2, 3)], axis=-1)
    alpha_dot = np.stack([col[f"alpha{k}_dot"] for k in (1, 2, 3)], axis=-1)
    stroke = np.stack([col[f"s{k}"] for k in (1, 2, 3)], axis=-1)
    t = col["t"]

    if path.parent.name == "guess":
        duration = 2.0  # the guess runs for T0 = 2 s
    else:
        duration = json.loads((path.parent / "result.json").read_text())["result"]["time_s"]
    # Rest to rest between the task's endpoints: exact by construction (fixed control
    # points), asserted to 1e-9 rad and 1e-9 rad/s.
    np.testing.assert_allclose(alpha[0], ALPHA_START, rtol=0, atol=1e-9)
    np.testing.assert_allclose(alpha[-1], ALPHA_END, rtol=0, atol=1e-9)
    np.testing.assert_allclose(alpha_dot[[0, -1]], 0.0, rtol=0, atol=1e-9)
    # Within the crank and stroke limits of Table 1 at every 1 kHz sample (slack 1e-9 rad,
    # 1e-9 m for rounding).
    assert alpha.min() >= ALPHA_LIMITS[0] - 1e-9 and alpha.max() <= ALPHA_LIMITS[1] + 1e-9
    assert stroke.min() >= STROKE_LIMITS[0] - 1e-9 and stroke.max() <= STROKE_LIMITS[1] + 1e-9
    assert np.all(np.isfinite(data))
    # 1 kHz: N = sample_count(T) uniform samples from 0 to T, spacing T/(N-1) <= 1 ms
    # (float slack 1e-12 s).
    assert len(t) == sample_count(duration) == math.ceil(round(1000 * duration, 9)) + 1
    assert t[0] == 0.0
    assert t[-1] == pytest.approx(duration, abs=1e-12)
    step = duration / (len(t) - 1)
    assert step <= 1e-3 + 1e-15
    np.testing.assert_allclose(np.diff(t), step, rtol=0, atol=1e-12)


# ----------------------------------------------------------------------- figures, report


@pytest.mark.parametrize("name", FIGURE_FILES)
def test_figure_is_png(out_dir, name):
    data = (out_dir / name).read_bytes()
    assert data[:8] == PNG_SIGNATURE
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert width > 100 and height > 100  # IHDR: a real plot, not an empty image
    assert len(data) > 5000


def test_report_html(out_dir):
    html = (out_dir / "report.html").read_text()
    assert html.startswith("<!DOCTYPE html>")
    for name in FIGURE_FILES:
        assert name in html
    uris = re.findall(r'<img src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)
    assert len(uris) == len(FIGURE_FILES)
    embedded = {base64.b64decode(u) for u in uris}
    assert embedded == {(out_dir / name).read_bytes() for name in FIGURE_FILES}
    # Self-contained: no external images, scripts or stylesheets (outside the inlined
    # scripts: plotly.js holds attribution links as strings).
    markup = re.sub(r"<script\b[^>]*>.*?</script>", "", html, flags=re.DOTALL)
    assert not re.search(r'(src|href)="(https?:)?//', markup)
    assert "Table 2" in html
    gif = re.findall(r'<img src="data:image/gif;base64,([A-Za-z0-9+/=]+)"', html)
    assert [base64.b64decode(u) for u in gif] == [(out_dir / ANIMATION_FILE).read_bytes()]


def test_report_media_decode(out_dir):
    # Every embedded image decodes (each GIF frame), every interactive figure's JSON parses.
    page = (out_dir / "report.html").read_text()
    rep = check_media(page)
    assert rep.ok, rep.problems
    assert rep.images == len(FIGURE_FILES) + 1
    assert rep.plots == 4  # angles, torques, front and the 3D view (with its frames)
    assert page.count('"frames":[{') == 1
    # The animation plays in real time: the longer of T0 = 2 s and the optimum's T.
    main_case = case_folder("mean_absolute_power", (0.8, 0.2))
    t_opt = json.loads((out_dir / main_case / "result.json").read_text())["result"]["time_s"]
    assert rep.gif_frames == [math.ceil(round(max(2.0, t_opt) * ANIMATION_FPS, 9)) + 1]


# ---------------------------------------------------------------------------- result.json


RESULT_KEYS = {
    ("format",),
    ("problem", "task", "alpha_start_rad"),
    ("problem", "task", "alpha_end_rad"),
    ("problem", "task", "alpha_start_deg"),
    ("problem", "task", "alpha_end_deg"),
    ("problem", "objective", "weights"),
    ("problem", "objective", "energy_measure"),
    ("problem", "objective", "energy_unit"),
    ("problem", "objective", "E0"),
    ("problem", "objective", "T0_s"),
    ("problem", "bounds", "time_s"),
    ("problem", "bounds", "alpha_rad"),
    ("problem", "bounds", "stroke_m"),
    ("problem", "spline", "n_ctrl"),
    ("problem", "robot", "geometry"),
    ("result", "f"),
    ("result", "energy"),
    ("result", "time_s"),
    ("result", "violations"),
    ("result", "constraint_violation"),
    ("result", "design_vector"),
    ("result", "control_points_rad"),
    ("result", "knots_s"),
    ("run", "method"),
    ("run", "settings"),
    ("run", "seed"),
    ("run", "n_evaluations"),
    ("run", "wall_time_s"),
    ("versions", "parapath"),
    ("versions", "numpy"),
}


@pytest.mark.parametrize(("measure", "w"), CASES, ids=[case_folder(m, w) for m, w in CASES])
def test_result_json(out_dir, table2, measure, w):
    data = json.loads((out_dir / case_folder(measure, w) / "result.json").read_text())
    for path in RESULT_KEYS:
        node = data
        for key in path:
            assert key in node, path
            node = node[key]
    assert data["format"] == "parapath-result/1"
    prob, res, run = data["problem"], data["result"], data["run"]
    assert prob["objective"]["weights"] == list(w)
    assert prob["objective"]["energy_measure"] == measure
    # Degrees -> radians of the task: rounding only (1e-12).
    np.testing.assert_allclose(prob["task"]["alpha_start_rad"], ALPHA_START, atol=1e-12)
    np.testing.assert_allclose(prob["task"]["alpha_end_rad"], ALPHA_END, atol=1e-12)
    assert prob["bounds"]["time_s"] == [1.0, 3.0]
    np.testing.assert_allclose(prob["bounds"]["alpha_rad"], ALPHA_LIMITS, atol=1e-15)
    np.testing.assert_allclose(prob["bounds"]["stroke_m"], STROKE_LIMITS, atol=1e-15)
    assert run["method"] == "hybrid" and run["seed"] == 0
    assert run["n_evaluations"] > 0 and run["wall_time_s"] > 0
    assert res["feasible"] is True and res["constraint_violation"] == 0.0
    assert all(v == 0.0 for v in res["violations"].values())
    row = _row(table2, measure, w)
    assert (res["f"], res["energy"], res["time_s"]) == (
        float(row["f_optimum"]),
        float(row["energy_optimum"]),
        float(row["time_optimum_s"]),
    )
    assert prob["objective"]["E0"] == float(row["energy_initial"])
    x = np.asarray(res["design_vector"])
    cp = np.asarray(res["control_points_rad"])
    knots = np.asarray(res["knots_s"])
    n_ctrl = prob["spline"]["n_ctrl"]
    assert cp.shape == (3, n_ctrl)
    assert x.shape == (3 * (n_ctrl - 4) + 1,)  # docs/problem.md section 2
    assert x[-1] == res["time_s"]
    # Crank-major free points p_2..p_{m-3}; fixed p_0 = p_1 = start, p_{m-2} = p_{m-1} = end.
    np.testing.assert_array_equal(cp[:, 2:-2].ravel(), x[:-1])
    np.testing.assert_allclose(cp[:, :2], np.repeat(ALPHA_START[:, None], 2, 1), atol=1e-15)
    np.testing.assert_allclose(cp[:, -2:], np.repeat(ALPHA_END[:, None], 2, 1), atol=1e-15)
    # Clamped uniform degree-4 knots on [0, T]: m + 5 of them (exact arithmetic, 1e-12 s).
    assert knots.shape == (n_ctrl + 5,)
    np.testing.assert_allclose(knots[:5], 0.0, atol=0)
    np.testing.assert_allclose(knots[-5:], res["time_s"], atol=1e-12)
    np.testing.assert_allclose(
        knots[4:-4], np.linspace(0.0, res["time_s"], n_ctrl - 3), atol=1e-12
    )


def test_run_json(out_dir):
    data = json.loads((out_dir / "run.json").read_text())
    assert data["command"] == "parapath paper"
    assert (
        data["settings"]
        | {
            "seed": 0,
            "method": "hybrid",
            "budget": None,
            "pareto_pop": 16,
            "pareto_generations": 5,
            "gaot_generations": 5,
            "mujoco": False,
        }
        == data["settings"]
    )  # the --quick settings (cli._cmd_paper)
    assert {"parapath", "numpy", "scipy", "pymoo", "python"} <= set(data["versions"])
    assert data["gaot"]["n_evaluations"] > 0 and math.isfinite(data["gaot"]["f"])
    assert len(data["pareto"]["energy"]) == len(data["pareto"]["time_s"]) >= 1
    assert data["pareto"]["settings"]["pop_size"] == 16
    names = [c["name"] for c in data["checks"]]
    assert names == ["power balance", "path independence", "statics"]  # --quick: no MuJoCo
    assert all(c["value"] <= c["tolerance"] for c in data["checks"])


# ------------------------------------------------------------------------------ failures


@pytest.mark.parametrize(
    "kwargs",
    [
        {"method": "nope"},
        {"seed": -1},
        {"budget": 0},
        {"pareto_pop": 2},
        {"pareto_generations": 0},
        {"gaot_generations": 0},
    ],
)
def test_bad_settings_raise(kwargs):
    with pytest.raises(ParapathInputError):
        PaperSettings(**kwargs)


@pytest.mark.parametrize(
    "argv",
    [["--method", "nope"], ["--budget", "0"], ["--seed", "-2"], ["--budget", "many"]],
    ids=" ".join,
)
def test_cli_bad_settings_write_nothing(tmp_path, capsys, argv):
    try:
        code = main(["paper", "--quick", "--quiet", "--out", str(tmp_path / "p"), *argv])
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.splitlines()) == 1 and err.startswith("parapath")
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_bad_settings_raise_before_any_work(tmp_path, monkeypatch):
    def no_work(*args, **kwargs):
        raise AssertionError("optimisation started")

    monkeypatch.setattr(paper_mod, "minimize", no_work)
    monkeypatch.setattr(common_mod, "minimize", no_work)
    with pytest.raises(ParapathInputError):
        reproduce_paper(tmp_path / "p", PaperSettings(method="nope"))
    assert list(tmp_path.iterdir()) == []


@pytest.fixture
def replay(monkeypatch, paper_run):
    """Replace the solvers by the module run's results: only the writing phase runs."""
    run = paper_run[1]

    def minimize(problem, method, **kwargs):
        if method == "gaot":
            return run.gaot
        for (m, w), res in run.results.items():
            if m == problem.energy_measure.value and np.allclose(w, problem.weights):
                return res
        raise AssertionError("unexpected case")

    monkeypatch.setattr(paper_mod, "minimize", minimize)
    monkeypatch.setattr(common_mod, "minimize", minimize)
    monkeypatch.setattr(paper_mod, "pareto", lambda *a, **k: run.pareto)
    monkeypatch.setattr(paper_mod, "run_checks", lambda *a, **k: run.checks)
    return run


def _failing_after(n_ok: int, exc: BaseException, original):
    calls = []

    def writer(*args, **kwargs):
        calls.append(1)
        if len(calls) > n_ok:
            raise exc
        return original(*args, **kwargs)

    return writer


@pytest.mark.parametrize(
    ("module", "name", "n_ok"),
    [
        (outputs_mod, "write_trajectory_csv", 3),  # in the middle of the case folders
        (outputs_mod, "write_json", 6),  # run.json, after every case folder
        (report_mod, "save_figure", 4),  # in the middle of the figures
        (report_mod, "write_figures_and_report", 0),  # last step
    ],
    ids=["write_trajectory_csv", "write_json", "save_figure", "write_figures_and_report"],
)
def test_failure_mid_run_leaves_nothing(tmp_path, replay, monkeypatch, module, name, n_ok):
    monkeypatch.setattr(
        module, name, _failing_after(n_ok, OSError("disk full"), getattr(module, name))
    )
    with pytest.raises(OSError, match="disk full"):
        reproduce_paper(tmp_path / "paper", PaperSettings(mujoco=False))
    assert list(tmp_path.iterdir()) == []  # no paper/, no .paper.partial-*


def test_failure_keeps_previous_output(tmp_path, replay, monkeypatch):
    out = tmp_path / "paper"
    out.mkdir()
    (out / "run.json").write_text("{}")  # a previous parapath output (replaceable)
    (out / "keep.txt").write_text("previous run")
    write_manifest(out)
    monkeypatch.setattr(
        outputs_mod,
        "write_json",
        _failing_after(2, RuntimeError("boom"), outputs_mod.write_json),
    )
    with pytest.raises(RuntimeError, match="boom"):
        reproduce_paper(out, PaperSettings(mujoco=False))
    assert [p.name for p in tmp_path.iterdir()] == ["paper"]
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST_NAME, "keep.txt", "run.json"]


def test_refuses_to_replace_a_foreign_folder(tmp_path):
    # A non-empty folder without parapath output would be replaced as a whole: refused
    # before any work, and nothing in it is touched.
    out = tmp_path / "mine"
    out.mkdir()
    (out / "important.txt").write_text("keep me")
    with pytest.raises(ParapathInputError, match="holds files parapath did not write"):
        reproduce_paper(out, PaperSettings(mujoco=False))
    assert [p.name for p in out.iterdir()] == ["important.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["mine"]


def test_refuses_the_current_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ParapathInputError, match="current folder"):
        reproduce_paper(".", PaperSettings(mujoco=False))
    assert list(tmp_path.iterdir()) == []


def test_interrupt_via_cli(tmp_path, replay, monkeypatch, capsys):
    monkeypatch.setattr(
        outputs_mod,
        "write_trajectory_csv",
        _failing_after(1, KeyboardInterrupt(), outputs_mod.write_trajectory_csv),
    )
    code = main(["paper", "--quick", "--quiet", "--out", str(tmp_path / "paper")])
    err = capsys.readouterr().err
    assert code == 130
    assert err.startswith("parapath") and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_output_folder_mode_follows_umask(tmp_path):
    old = os.umask(0o022)
    try:
        with staged_output_dir(tmp_path / "out") as tmp:
            (tmp / "file.txt").write_text("x")
    finally:
        os.umask(old)
    assert (tmp_path / "out").stat().st_mode & 0o777 == 0o755
