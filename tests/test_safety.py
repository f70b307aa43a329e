"""Issue 10: never lose a user's file, never leave a traceback.

Each test reproduces one case of the issue through the command line (in-process through
``parapath.cli.main``, signals sent to this very process) and checks the documented
behaviour: output ownership by manifest (docs/outputs.md, "Output folders"), interrupts
(SIGINT, SIGTERM) during the run, the staging and the swap, one-line errors with exit
code 2 for bad input, and one exit code per outcome class (README, "Command line").
"""

from __future__ import annotations

import builtins
import hashlib
import json
import os
import signal
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import parapath.reporting.folders as folders
import parapath.reporting.outputs as outputs_mod
from parapath.cli import (
    EXIT_INFEASIBLE,
    EXIT_INPUT,
    EXIT_INTERRUPTED,
    EXIT_OS_ERROR,
    EXIT_TERMINATED,
    main,
)
from parapath.optimizers.base import EvaluationCounter
from parapath.reporting.folders import (
    MANIFEST_NAME,
    STAGING_MARKER,
    check_output_dir,
    clean_stale_staging,
    scan_output_dir,
    write_manifest,
)

ROOT = Path(__file__).resolve().parents[1]
PAPER_TOML = ROOT / "examples" / "paper.toml"
QUICK = ["--quiet", "--budget", "150"]


def run(argv, capsys) -> tuple[int, str, str]:
    capsys.readouterr()
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("parapath"), err
    assert "Traceback" not in err
    return lines[0]


def digest(folder: Path) -> dict[str, str]:
    return {
        p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def staging_left(parent: Path) -> list[str]:
    return [p.name for p in parent.iterdir() if ".partial-" in p.name or ".old-" in p.name]


@pytest.fixture(scope="module")
def previous_output(tmp_path_factory) -> Path:
    """A complete parapath output of the paper example (copied by the tests that need it)."""
    d = tmp_path_factory.mktemp("prev") / "out"
    assert main(["optimize", str(PAPER_TOML), "--out", str(d), *QUICK]) == 0
    return d


def copy_output(src: Path, dst: Path) -> Path:
    dst.mkdir()
    for p in src.iterdir():
        (dst / p.name).write_bytes(p.read_bytes())
    return dst


# ------------------------------------------------------------------ 1. output ownership


def test_foreign_file_beside_a_fake_result_is_never_deleted(capsys, tmp_path):
    # Issue 10, item 1, first case: a file *named* result.json no longer makes a folder
    # parapath's.
    f = tmp_path / "f"
    f.mkdir()
    (f / "thesis.tex").write_text("thesis")
    (f / "result.json").write_text("{}")
    code, _, err = run(["optimize", PAPER_TOML, "--out", f, *QUICK], capsys)
    assert code == EXIT_INPUT
    line = one_line(err)
    assert "thesis.tex" in line and "result.json" in line and "--force" in line
    assert digest(f) == {
        "thesis.tex": hashlib.sha256(b"thesis").hexdigest(),
        "result.json": hashlib.sha256(b"{}").hexdigest(),
    }
    # --force keeps foreign files, but the foreign result.json is in the way: refused too.
    code, _, err = run(["optimize", PAPER_TOML, "--out", f, *QUICK, "--force"], capsys)
    assert code == EXIT_INPUT and "result.json" in one_line(err)
    assert sorted(p.name for p in f.iterdir()) == ["result.json", "thesis.tex"]
    assert staging_left(tmp_path) == []


def test_config_and_notes_inside_the_output_survive(capsys, tmp_path, previous_output):
    # Issue 10, item 1, second case: the config being run and the user's notes.
    proj = copy_output(previous_output, tmp_path / "proj")
    (proj / "my.toml").write_text(PAPER_TOML.read_text())
    (proj / "notes.md").write_text("notes")
    code, _, err = run(["optimize", proj / "my.toml", "--out", proj, *QUICK], capsys)
    assert code == EXIT_INPUT
    assert "my.toml" in one_line(err) and "notes.md" in err
    assert (proj / "my.toml").read_text() == PAPER_TOML.read_text()
    # With --force the foreign files stay, parapath's own are replaced and listed anew.
    code, _, err = run(["optimize", proj / "my.toml", "--out", proj, *QUICK, "--force"], capsys)
    assert code == 0, err
    names = sorted(p.name for p in proj.iterdir())
    assert names == [MANIFEST_NAME, "my.toml", "notes.md", "result.json", "trajectory.csv"]
    assert (proj / "notes.md").read_text() == "notes"
    assert (proj / "my.toml").read_text() == PAPER_TOML.read_text()
    manifest = json.loads((proj / MANIFEST_NAME).read_text())
    assert sorted(manifest["files"]) == ["result.json", "trajectory.csv"]
    assert staging_left(tmp_path) == []


def test_manifest_lists_every_file_with_size_and_sha256(previous_output):
    manifest = json.loads((previous_output / MANIFEST_NAME).read_text())
    assert manifest["format"] == "parapath-manifest/1"
    assert manifest["parapath"] == __import__("parapath").__version__
    files = {p.name for p in previous_output.iterdir()} - {MANIFEST_NAME}
    assert set(manifest["files"]) == files == {"result.json", "trajectory.csv"}
    for name, rec in manifest["files"].items():
        data = (previous_output / name).read_bytes()
        assert rec == {"size": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def test_own_unchanged_output_is_replaced_whole(capsys, tmp_path, previous_output):
    out = copy_output(previous_output, tmp_path / "out")
    code, _, err = run(["optimize", PAPER_TOML, "--out", out, *QUICK, "--seed", "3"], capsys)
    assert code == 0, err
    assert json.loads((out / "result.json").read_text())["run"]["seed"] == 3
    assert staging_left(tmp_path) == []


def test_a_changed_listed_file_is_foreign(tmp_path, previous_output):
    out = copy_output(previous_output, tmp_path / "out")
    with (out / "result.json").open("a") as fh:
        fh.write(" ")  # the user edited parapath's file: it is theirs now
    scan = scan_output_dir(out)
    assert scan.foreign == ["result.json"]
    with pytest.raises(folders.ParapathInputError, match="did not write"):
        check_output_dir(out)


@pytest.mark.parametrize("entry", ["empty_dir", "link", "bad_manifest"])
def test_unlisted_entries_are_foreign(tmp_path, previous_output, entry):
    out = copy_output(previous_output, tmp_path / "out")
    if entry == "empty_dir":
        (out / "sub").mkdir()
        expected = ["sub/"]
    elif entry == "link":
        (out / "link").symlink_to(tmp_path)
        expected = ["link"]
    else:
        (out / MANIFEST_NAME).write_text("{not json")
        expected = [MANIFEST_NAME, "result.json", "trajectory.csv"]
    assert sorted(scan_output_dir(out).foreign) == expected


def test_config_listed_in_the_manifest_is_not_replaced(tmp_path):
    # A file parapath wrote but that is the config being run is protected too.
    out = tmp_path / "out"
    out.mkdir()
    (out / "run.toml").write_text(PAPER_TOML.read_text())
    write_manifest(out)
    with pytest.raises(folders.ParapathInputError, match="inside the output folder"):
        check_output_dir(out, keep=[out / "run.toml"])


# ---------------------------------------------------------------------- 2. interrupts


def _signal_on_record(monkeypatch, signum: int, after: int = 2) -> None:
    """Send ``signum`` to this process at the ``after``-th generation record."""
    original = EvaluationCounter.record
    calls = {"n": 0}

    def record(self):
        calls["n"] += 1
        if calls["n"] == after:
            os.kill(os.getpid(), signum)
        return original(self)

    monkeypatch.setattr(EvaluationCounter, "record", record)


@pytest.mark.parametrize(
    ("signum", "code"), [(signal.SIGINT, EXIT_INTERRUPTED), (signal.SIGTERM, EXIT_TERMINATED)]
)
def test_signal_during_gaot_keeps_the_better_output(
    capsys, tmp_path, monkeypatch, previous_output, signum, code
):
    # Issue 10, item 2: GAOT catches the interrupt and returns its best-so-far; that must
    # never be written over an existing output.
    out = copy_output(previous_output, tmp_path / "out")
    before = digest(out)
    _signal_on_record(monkeypatch, signum)
    got, _, err = run(
        ["optimize", PAPER_TOML, "--out", out, "--quiet", "--method", "gaot"], capsys
    )
    assert got == code
    line = one_line(err)
    assert signal.Signals(signum).name in line and "no output was written or changed" in line
    assert digest(out) == before
    assert staging_left(tmp_path) == []


def test_signal_during_pareto_writes_nothing(capsys, tmp_path, monkeypatch):
    _signal_on_record(monkeypatch, signal.SIGINT)
    out = tmp_path / "front"
    argv = ["pareto", PAPER_TOML, "--out", out, "--quiet", "--pop", "8", "--generations", "4"]
    code, _, err = run(argv, capsys)
    assert code == EXIT_INTERRUPTED and "no output was written" in one_line(err)
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_during_staging_leaves_destination_and_no_partial(
    capsys, tmp_path, monkeypatch, previous_output
):
    out = copy_output(previous_output, tmp_path / "out")
    before = digest(out)
    real = outputs_mod.write_json

    def write_json(path, data):
        os.kill(os.getpid(), signal.SIGINT)
        return real(path, data)

    monkeypatch.setattr(outputs_mod, "write_json", write_json)
    code, _, err = run(["optimize", PAPER_TOML, "--out", out, *QUICK], capsys)
    assert code == EXIT_INTERRUPTED and "no output was written or changed" in one_line(err)
    assert digest(out) == before
    assert staging_left(tmp_path) == []


def test_second_ctrl_c_during_cleanup_still_cleans_up(capsys, tmp_path, monkeypatch):
    def write_json(path, data):
        raise KeyboardInterrupt  # the first Ctrl-C, while staging

    real_rmtree = folders.shutil.rmtree

    def rmtree(path, *args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)  # the second one, during the clean-up
        return real_rmtree(path, *args, **kwargs)

    monkeypatch.setattr(outputs_mod, "write_json", write_json)
    monkeypatch.setattr(folders.shutil, "rmtree", rmtree)
    code, _, err = run(["optimize", PAPER_TOML, "--out", tmp_path / "out", *QUICK], capsys)
    assert code == EXIT_INTERRUPTED and "no output was written or changed" in one_line(err)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_signal_during_the_swap_completes_it_and_says_so(
    capsys, tmp_path, monkeypatch, previous_output, signum
):
    out = copy_output(previous_output, tmp_path / "out")
    real_swap = folders._swap

    def swap(*args, **kwargs):
        os.kill(os.getpid(), signum)  # deferred until the swap and clean-up are done
        return real_swap(*args, **kwargs)

    monkeypatch.setattr(folders, "_swap", swap)
    code, _, err = run(["optimize", PAPER_TOML, "--out", out, *QUICK, "--seed", "5"], capsys)
    assert code == (EXIT_INTERRUPTED if signum == signal.SIGINT else EXIT_TERMINATED)
    line = one_line(err)
    assert "after the output was complete" in line and str(out) in line
    assert json.loads((out / "result.json").read_text())["run"]["seed"] == 5
    assert scan_output_dir(out).foreign == []  # complete and listed
    assert staging_left(tmp_path) == []


def _staging(parent: Path, name: str, pid: int | None) -> Path:
    d = parent / name
    d.mkdir()
    (d / "junk.bin").write_bytes(b"x" * 1000)
    if pid is not None:
        (d / STAGING_MARKER).write_text(
            json.dumps(
                {
                    "format": "parapath-staging/1",
                    "kind": "partial",
                    "pid": pid,
                    "host": folders.socket.gethostname(),
                    "created": 0.0 if pid == -1 else __import__("time").time(),
                }
            )
        )
    return d


def test_next_run_removes_only_its_own_stale_staging(capsys, tmp_path, previous_output):
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    dead_pid = int(dead.stdout)
    out = copy_output(previous_output, tmp_path / "out")
    stale = _staging(tmp_path, ".out.partial-dead", dead_pid)
    old = _staging(tmp_path, ".out.old-ancient", -1)  # older than a day
    alive = _staging(tmp_path, ".out.partial-alive", os.getppid())  # a running process
    foreign = _staging(tmp_path, ".out.partial-user", None)  # no marker: not ours
    code, _, err = run(["optimize", PAPER_TOML, "--out", out, *QUICK], capsys)
    assert code == 0, err
    assert not stale.exists() and not old.exists()
    assert alive.exists() and foreign.exists()
    assert (foreign / "junk.bin").read_bytes() == b"x" * 1000


def test_cut_short_swap_is_put_back(tmp_path, previous_output):
    # SIGKILL between "move the old output aside" and "rename the new one in": the next
    # run finds .out.old-*/previous without out/ and restores it.
    old = _staging(tmp_path, ".out.old-killed", -1)
    copy_output(previous_output, old / "previous")
    before = digest(old / "previous")
    done = clean_stale_staging(tmp_path / "out")
    assert done == [old] and not old.exists()
    assert digest(tmp_path / "out") == before


def test_ctrl_c_during_start_up_is_one_line(capsys, monkeypatch):
    real_import = builtins.__import__

    def interrupted_import(name, *args, **kwargs):
        if name in ("reporting.folders", "kinematics"):
            raise KeyboardInterrupt
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", interrupted_import)
    code, _, err = run(["fk", "60", "50", "80"], capsys)
    assert code == EXIT_INTERRUPTED and "interrupted (SIGINT)" in one_line(err)


def test_cli_module_imports_only_the_standard_library():
    # The console script imports parapath.cli before main() can catch anything: that
    # window must not load numpy (which is where a Ctrl-C at start-up used to land).
    code = "import sys, parapath.cli; print(sorted({'numpy', 'rich'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


# --------------------------------------------------------------- 3. bad input, exit codes

BAD_CONFIGS = {
    "guess_nan": "[trajectory]\nguess_shape = nan\n",
    "guess_inf": "[trajectory]\nguess_shape = inf\n",
    "guess_absurd": "[trajectory]\nguess_shape = 1e6\n",
    "n_ctrl_huge": "[trajectory]\nn_ctrl = 100000\n",
    "n_ctrl_int64": "[trajectory]\nn_ctrl = 9223372036854775807\n",
    "n_samples_huge": "[trajectory]\nn_samples = 100000001\n",
    "pop1_gaot": '[optimizer]\nmethod = "gaot"\npop_size = 1\n',
    "pop1_cmaes": '[optimizer]\nmethod = "cmaes"\npop_size = 1\n',
    "pop_with_hybrid": '[optimizer]\nmethod = "hybrid"\npop_size = 40\n',
    "both_task_kinds": "[task]\nalpha_start_deg = [60, 50, 80]\nalpha_end_deg = [90, 120, 100]"
    "\nposition_start_mm = [0, 0, 170]\nposition_end_mm = [8, -6, 168]\n",
    "payload_1e200": "[robot.payload]\nmass_kg = 1e200\n",
    "time_max_huge": "[time]\nmax_s = 1e300\n",
    "int_beyond_float": "[time]\nmax_s = 99999999999999999999999999999\n",
    "seed_huge": "[optimizer]\nseed = 99999999999\n",
    "budget_huge": "[optimizer]\nbudget = 9223372036854775807\n",
}
BAD_FILES = {
    "binary": b"\xff\xfe\x00b = 1\n",
    "latin1": b'x = "\xe9"\n',
    "huge": b"# " + b"x" * (1 << 20) + b"\n",
}


@pytest.mark.parametrize("name", [*BAD_CONFIGS, *BAD_FILES, "robot_binary", "dev_zero"])
def test_bad_config_one_line_exit_2_before_any_work(capsys, tmp_path, name):
    if name in BAD_CONFIGS:
        (tmp_path / "c.toml").write_text(BAD_CONFIGS[name])
    elif name in BAD_FILES:
        (tmp_path / "c.toml").write_bytes(BAD_FILES[name])
    elif name == "robot_binary":
        (tmp_path / "c.toml").write_text('[robot]\nfile = "r.toml"\n')
        (tmp_path / "r.toml").write_bytes(b"\xff\xff\x00")
    before = sorted(p.name for p in tmp_path.iterdir())
    config = "/dev/zero" if name == "dev_zero" else tmp_path / "c.toml"
    code, _, err = run(["optimize", config, "--out", tmp_path / "out", *QUICK], capsys)
    assert code == EXIT_INPUT, err
    line = one_line(err)
    assert "cannot write" not in line
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written


def test_weights_near_the_float_limit_are_normalised(capsys, tmp_path):
    # [1e308, 1e308] used to overflow to (0, 0) and give f = 0.
    (tmp_path / "c.toml").write_text("[objective]\nweights = [1e308, 1e308]\n")
    code, _, err = run(["optimize", tmp_path / "c.toml", "--out", tmp_path / "o", *QUICK], capsys)
    assert code == 0, err
    res = json.loads((tmp_path / "o" / "result.json").read_text())
    assert res["problem"]["objective"]["weights"] == [0.5, 0.5]
    assert 0.5 < res["result"]["f"] <= 1.0  # the guess has f = 1; half of f is T/T0 >= 0.5


def test_unreadable_config_is_input_error(capsys, tmp_path, monkeypatch):
    cfg = tmp_path / "c.toml"
    cfg.write_text("")
    real_open = Path.open

    def deny(self, *args, **kwargs):
        if self.name == "c.toml":
            raise PermissionError(13, "Permission denied", str(self))
        return real_open(self, *args, **kwargs)

    monkeypatch.setattr(Path, "open", deny)
    code, _, err = run(["optimize", cfg, "--out", tmp_path / "o", *QUICK], capsys)
    assert code == EXIT_INPUT and "cannot be read: permission denied" in one_line(err)


@pytest.mark.parametrize(
    ("robot", "expected"),
    [
        ("[gravity]\nvector_m_s2 = [0.0, 0.0, 0.0]\n", 0),  # the checks handle g = 0
        ("[geometry]\ncrank_mm = 1e-300\nfollower_mm = 1e-300\n", EXIT_INPUT),
        ("[payload]\nmass_kg = 1e20\n", EXIT_INPUT),
        ("[gravity]\nvector_m_s2 = [0.0, 0.0, -1e6]\n", EXIT_INPUT),
        (
            "".join(
                f"[{b}]\nmass_kg = 0.0\ninertia_kg_m2 = [0, 0, 0, 0, 0, 0, 0, 0, 0]\n"
                for b in ("platform", "crank", "follower", "coupler", "bar", "payload")
            ),
            EXIT_INPUT,
        ),
    ],
    ids=["zero_gravity", "tiny_crank", "heavy_payload", "huge_gravity", "massless"],
)
def test_verify_robot_edge_cases(capsys, tmp_path, robot, expected):
    (tmp_path / "r.toml").write_text(robot)
    code, out, err = run(["verify", "--no-simulation", "--robot", tmp_path / "r.toml"], capsys)
    assert code == expected, out + err
    if expected:
        one_line(err)
    else:
        assert err == "" and "FAIL" not in out and out.count("PASS") == 4


@pytest.mark.parametrize("time_s", ["1e-10", "1e-150", "1e-4", "1e4"])
def test_torques_travel_time_is_bounded(capsys, time_s):
    # 1e-10 s used to print a net energy of 63,322 J (true 0.083 J) with exit 0.
    code, _, err = run(["torques", "--time", time_s], capsys)
    assert code == EXIT_INPUT and "[0.001, 1000] s" in one_line(err)


def test_torques_at_the_shortest_time_is_accurate(capsys):
    # Net work of a rest-to-rest move = potential-energy change, 0.0830 J for the paper's
    # move on the prototype (the 2 s case of test_cli gives the same to 6 digits); at the
    # 1 ms limit round-off must still leave it within 1e-4 J.
    code, out, err = run(["torques", "--time", "1e-3"], capsys)
    assert code == 0, err
    net = next(line for line in out.splitlines() if " net " in line)
    assert float(net.split("│")[2]) == pytest.approx(0.0830483, abs=1e-4)


def test_no_runtime_warning_reaches_stderr(capsys, monkeypatch):
    import parapath.robots.capaman.inverse_kinematics as kin

    real = kin.inverse_kinematics_position

    def noisy(*args, **kwargs):
        np.float64(1e308) * np.float64(10.0)  # overflow: a numpy RuntimeWarning
        return real(*args, **kwargs)

    monkeypatch.setattr(kin, "inverse_kinematics_position", noisy)
    with warnings.catch_warnings():
        warnings.simplefilter("default")
        code, _, err = run(["ik", "0", "0", "170", "--near", "359", "359", "359"], capsys)
    assert code == 0 and err == ""
    code, _, err = run(["ik", "0", "0", "170", "--near", "1e308", "1e308", "1e308"], capsys)
    assert code == EXIT_INPUT and "--near" in one_line(err)


def test_infeasible_result_exit_3_and_written(capsys, tmp_path):
    # Torque limits above the holding torques (0.23 N m at most), but no move in 50 ms
    # stays within them.
    (tmp_path / "c.toml").write_text(
        "[time]\nguess_s = 0.05\nmin_s = 0.02\nmax_s = 0.05\n"
        "[limits]\ntorque_max_nm = 0.3\ntorque_min_nm = -0.3\n"
    )
    code, out, err = run(
        ["optimize", tmp_path / "c.toml", "--out", tmp_path / "o", "--budget", "150"], capsys
    )  # not --quiet: the summary table (stdout) says INFEASIBLE too
    assert code == EXIT_INFEASIBLE
    assert "torque" in one_line(err) and "INFEASIBLE" in out
    res = json.loads((tmp_path / "o" / "result.json").read_text())
    assert res["result"]["feasible"] is False


def test_limit_below_holding_torque_is_bad_input(capsys, tmp_path):
    """Issue 9: an impossible task is refused before the search, as one line, exit 2."""
    (tmp_path / "c.toml").write_text("[limits]\ntorque_max_nm = 0.01\ntorque_min_nm = -0.01\n")
    code, _, err = run(["optimize", tmp_path / "c.toml", "--out", tmp_path / "o", *QUICK], capsys)
    assert code == EXIT_INPUT
    assert "crank 1 needs 0.177487 N m to hold the pose at the start" in one_line(err)
    assert not (tmp_path / "o").exists()


def test_os_error_has_its_own_exit_code(capsys, tmp_path, monkeypatch):
    def full(path, data):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(outputs_mod, "write_json", full)
    code, _, err = run(["optimize", PAPER_TOML, "--out", tmp_path / "o", *QUICK], capsys)
    assert code == EXIT_OS_ERROR and "No space left on device" in one_line(err)
    assert list(tmp_path.iterdir()) == []


def test_exit_codes_are_distinct():
    import parapath.cli as cli

    codes = [getattr(cli, n) for n in cli.__all__ if n.startswith("EXIT_")]
    assert len(codes) == len(set(codes)) == 9


# ----------------------------------------------------------------- 5. finite outputs


def test_result_json_has_no_nan_strings(capsys, tmp_path):
    # examples/cartesian.toml used to write "nan" in run.history.mean_f: a record closed
    # without evaluations has mean f NaN. Such values are written as null (docs/outputs.md).
    from dataclasses import replace

    from parapath.config import load_config
    from parapath.optimizers import minimize
    from parapath.optimizers.base import History

    problem = load_config(ROOT / "examples" / "cartesian.toml")[0]
    res = minimize(problem, "slsqp", budget=40)
    h = res.history
    mean_f = h.mean_f.copy()
    mean_f[-1] = np.nan
    res = replace(
        res, history=History(h.n_evaluations, h.best_f, mean_f, h.best_violation, h.phase)
    )
    path = outputs_mod.write_json(tmp_path / "result.json", outputs_mod.result_to_dict(res))
    text = path.read_text()
    assert '"nan"' not in text and "NaN" not in text
    data = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-standard JSON {c}"))
    assert data["run"]["history"]["mean_f"][-1] is None
    # Every other value round-trips; NaN ones (records with no feasible design: this budget
    # may find none) are null too.
    expected = [None if np.isnan(v) else v for v in mean_f[:-1].tolist()]
    assert data["run"]["history"]["mean_f"][:-1] == expected
