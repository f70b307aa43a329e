"""Tests of ``parapath delta``: the Delta cycle-study folder, its files and its numbers.

One quick run (``parapath delta --quick --quiet``, in-process) is shared by the module; the
failure tests replay its optimisation results through monkeypatched solvers, so that only
the writing phase runs again.
"""

from __future__ import annotations

import base64
import csv
import itertools
import json
import re
from pathlib import Path

import numpy as np
import pytest

import parapath.reporting.outputs as outputs_mod
import parapath.studies.common as common_mod
import parapath.studies.delta.pipeline as pipeline_mod
import parapath.studies.delta.report as report_mod
from parapath.cli import main
from parapath.config import load_config
from parapath.core.errors import ParapathInputError
from parapath.optimizers.base import FEASIBILITY_TOL
from parapath.problem import DENSE_RTOL, box_signed_distance
from parapath.reporting.browser_check import check_media
from parapath.reporting.folders import MANIFEST_NAME
from parapath.reporting.outputs import problem_to_dict, trajectory_columns
from parapath.studies.delta import (
    CYCLE_COLUMNS,
    QUICK_SETTINGS,
    STUDY_WEIGHTS,
    DeltaStudyRun,
    DeltaStudySettings,
    case_folder,
    reverse_design,
    run_delta_study,
    settings_command,
    study_problem,
)
from parapath.studies.delta.cases import PARETO_COLUMNS
from parapath.studies.delta.report import ANIMATION_FILE, FIGURE_FILES

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "delta_pick_place.toml"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
MOVES = ("out", "back")
# examples/delta_pick_place.toml: pick and place 1.1 m below the base, the keep-out box.
PICK = np.array([-0.1525, 0.0, -1.1])
PLACE = np.array([0.1525, 0.0, -1.1])
BOX = (np.array([-0.1275, -0.2, -1.3]), np.array([0.1275, 0.2, -1.08]))
MARGIN = 0.005


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> tuple[Path, DeltaStudyRun]:
    """``parapath delta --quick --out TMP --quiet`` in-process; the run is captured."""
    out = tmp_path_factory.mktemp("delta") / "delta"
    captured: list[DeltaStudyRun] = []
    original = pipeline_mod.run_delta_study

    def capture(*args, **kwargs):
        run = original(*args, **kwargs)
        captured.append(run)
        return run

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(pipeline_mod, "run_delta_study", capture)
        assert main(["delta", "--quick", "--out", str(out), "--quiet"]) == 0
    assert len(captured) == 1
    return out, captured[0]


@pytest.fixture(scope="module")
def out_dir(study) -> Path:
    return study[0]


@pytest.fixture(scope="module")
def cycles(out_dir) -> list[dict[str, str]]:
    with (out_dir / "cycles.csv").open(newline="") as fh:
        reader = csv.DictReader(fh)
        assert tuple(reader.fieldnames or ()) == CYCLE_COLUMNS
        return list(reader)


def _result(out_dir: Path, w, move: str) -> dict:
    return json.loads((out_dir / case_folder(w) / move / "result.json").read_text())


def _trajectory(out_dir: Path, w, move: str) -> dict[str, np.ndarray]:
    path = out_dir / case_folder(w) / move / "trajectory.csv"
    columns = trajectory_columns(study_problem().robot)
    with path.open(newline="") as fh:
        assert tuple(next(csv.reader(fh))) == columns  # the Delta's own columns
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return {name: data[:, i] for i, name in enumerate(columns)}


# --------------------------------------------------------------------------- the folder


def test_the_task_is_the_example():
    # The command's built-in config is examples/delta_pick_place.toml (same record).
    def record(problem):
        return json.dumps(problem_to_dict(problem), default=lambda a: a.tolist())

    assert record(study_problem((0.2, 0.8))) == record(load_config(EXAMPLE)[0])


def test_every_file_exists_and_the_manifest_lists_them(out_dir, study):
    expected = {
        "cycles.csv",
        "cycles.md",
        "pareto.csv",
        "run.json",
        "report.html",
        "guess/trajectory.csv",
        *FIGURE_FILES,
        ANIMATION_FILE,
    }
    for w in STUDY_WEIGHTS:
        for move in MOVES:
            expected |= {f"{case_folder(w)}/{move}/{f}" for f in ("trajectory.csv", "result.json")}
    present = {p.relative_to(out_dir).as_posix() for p in out_dir.rglob("*") if p.is_file()}
    assert present == expected | {MANIFEST_NAME}
    manifest = json.loads((out_dir / MANIFEST_NAME).read_text())
    assert set(manifest["files"]) == expected
    # Assembled under .delta.partial-* and renamed: nothing else beside it.
    assert [p.name for p in out_dir.parent.iterdir()] == ["delta"]
    assert sorted(study[1].files) == sorted(p for p in out_dir.rglob("*") if p.is_file())
    assert case_folder((0.8, 0.2)) == "w1_0.80_w2_0.20"


# ------------------------------------------------------------------------------- table


def test_cycles_csv_equals_the_result_files(out_dir, cycles):
    assert [(float(r["w1"]), float(r["w2"])) for r in cycles] == list(STUDY_WEIGHTS)
    for r in cycles:
        w = (float(r["w1"]), float(r["w2"]))
        res = {m: _result(out_dir, w, m)["result"] for m in MOVES}
        # repr() round-trips doubles: the travel times are the result files' exactly.
        assert float(r["time_out_s"]) == res["out"]["time_s"]
        assert float(r["time_back_s"]) == res["back"]["time_s"]
        assert float(r["cycle_time_s"]) == pytest.approx(
            res["out"]["time_s"] + res["back"]["time_s"], rel=1e-15
        )
        # cycle_summary's work and result.json's energy (measure absolute) are the same
        # integral on the same dense grid, computed twice (test_path: 1e-12; here 1e-9).
        for m in MOVES:
            assert float(r[f"energy_{m}_j"]) == pytest.approx(res[m]["energy"], rel=1e-9)
        assert float(r["cycle_energy_j"]) == pytest.approx(
            float(r["energy_out_j"]) + float(r["energy_back_j"]), rel=1e-12
        )
        kept = r["kept"]
        assert kept in MOVES and float(r["f"]) == res[kept]["f"]
        # Every case feasible: dense check passed and no violation on the samples.
        assert r["feasible"] == "True"
        for m in MOVES:
            # Feasible within the optimisers' tolerance (FEASIBILITY_TOL = 1e-9 of the
            # scaled limits): a local solve converged onto an active limit ends within it.
            assert res[m]["feasible"] is True
            assert res[m]["constraint_violation"] <= FEASIBILITY_TOL
        # The closest approach to the box is at least the margin (dense-check tolerance).
        assert float(r["clearance_mm"]) >= 5.0 * (1.0 - DENSE_RTOL)


def test_cycles_per_minute(cycles):
    for r in cycles:
        # 60 s / cycle time, to float rounding (1e-12).
        assert float(r["cycles_per_minute"]) == pytest.approx(
            60.0 / float(r["cycle_time_s"]), rel=1e-12
        )


def test_cycles_md(out_dir, cycles):
    text = (out_dir / "cycles.md").read_text()
    assert text.startswith("# The Delta pick-and-place cycle")
    for r in cycles:
        assert f"| {r['case']} | {float(r['time_out_s']):.4f} |" in text
    assert settings_command(DeltaStudySettings(**QUICK_SETTINGS)) in text


def test_weights_order_the_cycle_times(cycles):
    # The energy-optimal end: T at its 1 s upper bound (a bound constraint, 1e-9 s).
    assert float(cycles[0]["time_out_s"]) == pytest.approx(1.0, abs=1e-9)
    # More weight on time, a shorter or equal cycle (each case's own optimum; 1e-9 s).
    times = [float(r["cycle_time_s"]) for r in cycles]
    assert all(b <= a + 1e-9 for a, b in itertools.pairwise(times))


# ------------------------------------------------------------------------ trajectories


@pytest.mark.parametrize("w", STUDY_WEIGHTS, ids=case_folder)
@pytest.mark.parametrize("move", MOVES)
def test_trajectory_holds_the_keep_out_box(out_dir, cycles, w, move):
    col = _trajectory(out_dir, w, move)
    p = np.stack([col["x"], col["y"], col["z"]], axis=-1)
    start, end = (PICK, PLACE) if move == "out" else (PLACE, PICK)
    # Rest to rest between the pick and place points: IK then FK, 1e-9 m.
    np.testing.assert_allclose(p[0], start, rtol=0, atol=1e-9)
    np.testing.assert_allclose(p[-1], end, rtol=0, atol=1e-9)
    # At every 1 kHz sample the centre keeps the margin (the dense check's tolerance).
    assert box_signed_distance(p, *BOX).min() >= MARGIN * (1.0 - DENSE_RTOL)
    # The torques of the file do not exceed the table's peaks (dense grid, >= 1 kHz; the
    # maxima of a smooth curve on two grids of step <= 1 ms agree to 0.2 %).
    (row,) = [r for r in cycles if (float(r["w1"]), float(r["w2"])) == w]
    tau = np.abs(np.stack([col[f"tau{k}"] for k in (1, 2, 3)], axis=-1)).max(axis=0)
    peaks = np.array([float(row[f"peak_tau{k}_nm"]) for k in (1, 2, 3)])
    assert np.all(tau <= peaks * (1.0 + 2e-3))


@pytest.mark.parametrize("w", STUDY_WEIGHTS, ids=case_folder)
def test_the_way_back_is_the_way_out_reversed(out_dir, w):
    out, back = _trajectory(out_dir, w, "out"), _trajectory(out_dir, w, "back")
    n = len(out["t"])
    assert len(back["t"]) == n
    for k in (1, 2, 3):
        # q_back(t) = q_out(T - t) and tau_back(t) = tau_out(T - t): time reversal without
        # friction (docs/robots.md, section 5); float rounding of the two evaluations.
        np.testing.assert_allclose(back[f"theta{k}"], out[f"theta{k}"][::-1], atol=1e-12)
        np.testing.assert_allclose(back[f"theta{k}_dot"], -out[f"theta{k}_dot"][::-1], atol=1e-9)
        np.testing.assert_allclose(back[f"tau{k}"], out[f"tau{k}"][::-1], rtol=1e-9, atol=1e-9)


def test_reverse_design_is_an_involution(study):
    problem = study_problem()
    x = study[1].cases[0].out.x
    np.testing.assert_array_equal(reverse_design(problem, reverse_design(problem, x)), x)
    with pytest.raises(ParapathInputError, match="design of shape"):
        reverse_design(problem, x[:-1])


# -------------------------------------------------------------------------- the front


def test_pareto_front_is_non_dominated(out_dir):
    with (out_dir / "pareto.csv").open(newline="") as fh:
        reader = csv.DictReader(fh)
        assert tuple(reader.fieldnames or ()) == PARETO_COLUMNS
        rows = [{k: float(v) for k, v in r.items()} for r in reader]
    assert len(rows) >= 2
    t = np.array([r["cycle_time_s"] for r in rows])
    e = np.array([r["cycle_energy_j"] for r in rows])
    # No point is at least as good in both objectives and better in one than another.
    dominated = (t[:, None] <= t) & (e[:, None] <= e) & ((t[:, None] < t) | (e[:, None] < e))
    assert not dominated.any()
    for r in rows:  # the cycle is twice the outbound move; cycles/min = 60 / cycle time
        assert r["cycle_time_s"] == 2.0 * r["time_out_s"]
        assert r["cycle_energy_j"] == 2.0 * r["energy_out_j"]
        assert r["cycles_per_minute"] == pytest.approx(60.0 / r["cycle_time_s"], rel=1e-12)
        assert 0.1 - 1e-9 <= r["time_out_s"] <= 1.0 + 1e-9  # the move's time bounds


# ----------------------------------------------------------------------- figures, report


@pytest.mark.parametrize("name", FIGURE_FILES)
def test_figure_is_png(out_dir, name):
    data = (out_dir / name).read_bytes()
    assert data[:8] == PNG_SIGNATURE
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert width > 100 and height > 100  # IHDR: a real plot, not an empty image


def test_report_html(out_dir):
    html = (out_dir / "report.html").read_text()
    assert html.startswith("<!DOCTYPE html>")
    uris = re.findall(r'<img src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)
    assert len(uris) == len(FIGURE_FILES)
    embedded = [base64.b64decode(u) for u in uris]
    assert all(d[:8] == PNG_SIGNATURE for d in embedded)  # the images decode
    assert set(embedded) == {(out_dir / name).read_bytes() for name in FIGURE_FILES}
    markup = re.sub(r"<script\b[^>]*>.*?</script>", "", html, flags=re.DOTALL)
    assert not re.search(r'(src|href)="(https?:)?//', markup)  # self-contained
    assert "parapath delta --seed 0 --method hybrid --quick" in html
    assert "numpy" in html and "cycles per minute" in html
    rep = check_media(html)  # every image (each GIF frame) decodes, every figure's JSON parses
    assert rep.ok, rep.problems
    assert len(rep.gif_frames) == 1 and rep.gif_frames[0] > 2
    assert rep.plots == 4  # angles, torques, front and the 3D view (with its frames)
    assert html.count('"frames":[{') == 1


def test_run_json(out_dir):
    data = json.loads((out_dir / "run.json").read_text())
    assert data["command"] == "parapath delta"
    assert data["settings"] == {
        "seed": 0,
        "method": "hybrid",
        "pareto_method": "continuation",
        **QUICK_SETTINGS,
    }
    assert [c["folder"] for c in data["cases"]] == [case_folder(w) for w in STUDY_WEIGHTS]
    for c in data["cases"]:
        kept = c["kept"]
        assert c["own_f"][kept] <= min(c["own_f"].values())  # the better run is kept
    assert data["pareto"]["move"] == "out"


def test_settings_command():
    assert settings_command(DeltaStudySettings()) == "parapath delta --seed 0 --method hybrid"
    quick = DeltaStudySettings(seed=3, **QUICK_SETTINGS)
    assert settings_command(quick) == "parapath delta --seed 3 --method hybrid --quick"
    assert settings_command(DeltaStudySettings(budget=900)).endswith("--budget 900")
    assert settings_command(DeltaStudySettings(budget=None)).startswith("python -c")


# ------------------------------------------------------------------------------ failures


@pytest.mark.parametrize(
    "kwargs", [{"method": "nope"}, {"seed": -1}, {"budget": 0}, {"pareto_pop": 2}]
)
def test_bad_settings_raise(kwargs):
    with pytest.raises(ParapathInputError):
        DeltaStudySettings(**kwargs)


@pytest.mark.parametrize(
    "argv", [["--method", "nope"], ["--budget", "0"], ["--seed", "-2"]], ids=" ".join
)
def test_cli_bad_settings_write_nothing(tmp_path, capsys, argv):
    try:
        code = main(["delta", "--quick", "--quiet", "--out", str(tmp_path / "d"), *argv])
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.splitlines()) == 1 and err.startswith("parapath")
    assert list(tmp_path.iterdir()) == []


@pytest.fixture
def replay(monkeypatch, study):
    """Replace the solvers by the module run's results: only the writing phase runs."""
    run = study[1]

    def minimize(problem, method, **kwargs):
        for case in run.cases:
            if np.allclose(case.weights, problem.weights):
                for res in (case.out, case.back):
                    if np.array_equal(res.problem.task.start, problem.task.start):
                        return res
        raise AssertionError("unexpected case")

    monkeypatch.setattr(common_mod, "minimize", minimize)
    monkeypatch.setattr(pipeline_mod, "pareto", lambda *a, **k: run.pareto)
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
        (outputs_mod, "write_json", 8),  # run.json, after every case folder
        (report_mod, "save_figure", 2),  # in the middle of the figures
        (report_mod, "render_report", 0),  # the last step
    ],
    ids=["write_trajectory_csv", "write_json", "save_figure", "render_report"],
)
def test_failure_mid_run_leaves_nothing(tmp_path, replay, monkeypatch, module, name, n_ok):
    monkeypatch.setattr(
        module, name, _failing_after(n_ok, OSError("disk full"), getattr(module, name))
    )
    with pytest.raises(OSError, match="disk full"):
        run_delta_study(tmp_path / "delta", DeltaStudySettings(**QUICK_SETTINGS))
    assert list(tmp_path.iterdir()) == []  # no delta/, no .delta.partial-*


def test_refuses_a_foreign_folder_before_any_work(tmp_path, monkeypatch):
    def no_work(*args, **kwargs):
        raise AssertionError("optimisation started")

    monkeypatch.setattr(common_mod, "minimize", no_work)
    out = tmp_path / "mine"
    out.mkdir()
    (out / "important.txt").write_text("keep me")
    with pytest.raises(ParapathInputError, match="holds files parapath did not write"):
        run_delta_study(out)
    assert [p.name for p in out.iterdir()] == ["important.txt"]


def test_interrupt_via_cli(tmp_path, replay, monkeypatch, capsys):
    monkeypatch.setattr(
        outputs_mod,
        "write_trajectory_csv",
        _failing_after(1, KeyboardInterrupt(), outputs_mod.write_trajectory_csv),
    )
    code = main(["delta", "--quick", "--quiet", "--out", str(tmp_path / "delta")])
    err = capsys.readouterr().err
    assert code == 130
    assert err.startswith("parapath") and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []
