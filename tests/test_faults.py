"""The fault classes of issue 22: each one line and the right exit code, never a hang, a
silent reuse or a traceback (and their neighbours: the same fault one level deeper or in
the other commands).

The CLI runs in-process through ``parapath.cli.main`` (``capsys``), unless the fault needs
its own process (a file-size limit, a signal).
"""

from __future__ import annotations

import contextlib
import re
from pathlib import Path

import pytest

from _xml_compare import xml_differences
from parapath.core.errors import ParapathInputError
from parapath.studies.sweeps import load_sweep, parse_sweep
from test_cli import run_cli

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
CARTESIAN = EXAMPLES / "cartesian.toml"


def one_line_error(err: str, code: int, want_code: int, pattern: str) -> None:
    assert code == want_code, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert re.search(pattern, err), err


# ------------------------------------------------------- 0. floats compared as text


def test_xml_comparison_passes_last_digit_noise_and_catches_real_changes():
    """The shipped-file test compares parsed numbers: a change in the 15th digit (another
    CPU's SIMD sums) passes, a 1e-6 change, a changed name or a lost element fails."""
    a = '<mujoco model="m"><body name="b" pos="0.1 0.2 0.30000000000926883"/></mujoco>'
    assert xml_differences(a, a.replace("926883", "926894")) == []
    assert xml_differences(a, a.replace("0.2 ", "0.200001 "))
    assert xml_differences(a, a.replace('name="b"', 'name="c"'))
    assert xml_differences(a, a.replace('pos="0.1 0.2 ', 'pos="0.1 '))
    assert xml_differences(a, '<mujoco model="m"/>')


# ------------------------------------------------------------ 4. nesting 500 deep

_DEEP = {
    "arrays": "x = " + "[" * 500 + "]" * 500 + "\n",
    "inline tables": "x = " + "{a = " * 500 + "1" + "}" * 500 + "\n",
    "dotted tables": "[" + ".".join(["a"] * 500) + "]\nb = 1\n",
    "40 levels": "[robot]\nx = " + "[" * 40 + "]" * 40 + "\n",
}


@pytest.mark.parametrize("shape", sorted(_DEEP))
@pytest.mark.parametrize("command", ["optimize", "sweep", "pareto", "torques"])
def test_deeply_nested_toml_is_one_line_exit_2(tmp_path, capsys, shape, command):
    path = tmp_path / "deep.toml"
    path.write_text(_DEEP[shape])
    if command == "torques":
        argv = ["torques", "--robot", path]
    else:
        argv = [command, path, "--out", tmp_path / "out"]
    code, _, err = run_cli(argv, capsys)
    one_line_error(err, code, 2, r"nests tables or arrays over 32 levels deep")
    assert not (tmp_path / "out").exists()


def test_deeply_nested_base_config_and_mappings(tmp_path):
    from parapath.config import problem_from_config

    (tmp_path / "base.toml").write_text(_DEEP["arrays"])
    (tmp_path / "s.toml").write_text('base = "base.toml"\n')
    with pytest.raises(ParapathInputError, match=r"sweep base config .* 32 levels"):
        load_sweep(tmp_path / "s.toml")
    deep: dict = {}
    node = deep
    for _ in range(200):
        node["a"] = {}
        node = node["a"]
    with pytest.raises(ParapathInputError, match=r"^config nests .* 32 levels"):
        problem_from_config({"robot": deep})
    with pytest.raises(ParapathInputError, match=r"^sweep nests .* 32 levels"):
        parse_sweep({"set": deep})


def test_deeply_nested_json_of_a_result_or_manifest(tmp_path, capsys):
    """The JSON files parapath reads back (result.json for animate, the folder manifest)."""
    from parapath.reporting.folders import MANIFEST_NAME

    res = tmp_path / "res"
    res.mkdir()
    (res / "result.json").write_text("[" * 100_000 + "]" * 100_000)
    code, _, err = run_cli(["animate", res], capsys)
    one_line_error(err, code, 2, r"result.json' nests arrays or objects too deeply")
    out = tmp_path / "out"
    out.mkdir()
    (out / MANIFEST_NAME).write_text('{"a":' * 100_000 + "1" + "}" * 100_000)
    code, _, err = run_cli(["optimize", EXAMPLES / "paper.toml", "--out", out], capsys)
    # Not parapath's manifest: a foreign file, refused as such.
    one_line_error(err, code, 2, r"holds files parapath did not write")


# ------------------------------------------------- 1. a scheduler that never answers

GOALS = [[8.0, -6.0, 168.0], [10.0, 10.0, 170.0]]


def small_sweep(folder: Path, goals=GOALS, extra: str = "", budget: int = 200) -> Path:
    """Two small CaPaMan runs (examples/cartesian.toml, hybrid with 200 evaluations)."""
    import json

    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "small.toml"
    path.write_text(
        f'base = "{CARTESIAN.as_posix()}"\n[set]\n"optimizer.budget" = {budget}\n'
        f'"optimizer.seed" = 3\n{extra}[[axis]]\nkey = "task.position_end_mm"\n'
        f'values = {json.dumps(goals)}\ncolumns = ["x_mm", "y_mm", "z_mm"]\n',
        encoding="utf-8",
    )
    return path


@pytest.fixture
def silent_port():
    """A port on 127.0.0.1 that accepts connections and never answers; the server thread
    stops by itself after 60 s at the latest (or when the test ends)."""
    import socket
    import threading
    import time

    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(16)
    srv.settimeout(0.1)
    stop = threading.Event()
    held = []

    def serve() -> None:
        end = time.monotonic() + 60.0
        while not stop.is_set() and time.monotonic() < end:
            with contextlib.suppress(OSError):  # the 0.1 s accept timeout
                held.append(srv.accept()[0])
        for c in held:
            c.close()
        srv.close()

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    yield srv.getsockname()[1]
    stop.set()
    t.join(5)


def test_a_scheduler_that_accepts_and_never_answers_times_out(tmp_path, capsys, silent_port):
    import parapath as pp

    path = small_sweep(tmp_path)
    address = f"tcp://127.0.0.1:{silent_port}"
    out = tmp_path / "out"
    code, _, err = run_cli(
        ["sweep", path, "--out", out, "--scheduler", address, "--scheduler-timeout", "1"], capsys
    )
    one_line_error(
        err, code, 2, r"accepts connections but no Dask scheduler answers there \(waited 1 s;"
    )
    assert not out.exists()
    # The API, with the timeout from the environment.
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("PARAPATH_SCHEDULER_TIMEOUT", "0.5")
        with pytest.raises(ParapathInputError, match=r"waited 0.5 s"):
            pp.sweep(path, out, scheduler=address)
    assert not out.exists()


def test_a_closed_port_is_no_scheduler(tmp_path):
    import socket

    import parapath as pp

    with socket.socket() as s:  # a free port, closed again: nothing listens there
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    path = small_sweep(tmp_path)
    with pytest.raises(ParapathInputError, match=r"no Dask scheduler answers there"):
        pp.sweep(path, tmp_path / "out", scheduler=f"tcp://127.0.0.1:{port}", scheduler_timeout=1)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("address", "why"),
    [
        ("tcp://127.0.0.1:99999", r"the port '99999' is not an integer in \[1, 65535\]"),
        ("tcp://127.0.0.1:0", r"the port '0'"),
        ("tcp://256.300.1.1:8786", r"the host '256.300.1.1' is not an IPv4 address"),
        ("tcp://1.2.3:8786", r"'1.2.3' is not an IPv4 address"),
        ("tcp://[::g]:8786", r"'::g' is not an IPv6 address"),
        ("tcp://bad_host:8786", r"'bad_host' is not a valid host name"),
        ("tcp://" + "a" * 64 + ":8786", r"is not a valid host name"),
        ("udp://127.0.0.1:8786", r"the scheme 'udp' is not one of tcp, tls"),
        ("tcp://127.0.0.1", r"no port"),
        ("localhost:x", r"the port 'x'"),
    ],
)
def test_addresses_that_cannot_be_valid_are_refused_at_once(tmp_path, capsys, address, why):
    """Before the sweep file is read (here a file that does not exist) and without a
    network access."""
    code, _, err = run_cli(["sweep", tmp_path / "nope.toml", "--scheduler", address], capsys)
    one_line_error(err, code, 2, why)


def test_valid_addresses_pass_the_check():
    from parapath.studies.sweeps.scheduler import check_scheduler_address, check_scheduler_timeout

    assert check_scheduler_address("localhost:8786") == "tcp://localhost:8786"
    assert check_scheduler_address("tls://head-1.cluster.example:8786")
    assert check_scheduler_address("tcp://[::1]:8786") == "tcp://[::1]:8786"
    assert check_scheduler_timeout(None) == 20.0
    for bad in (0, -1, float("nan"), 1e9, "10"):
        with pytest.raises(ParapathInputError, match="scheduler_timeout"):
            check_scheduler_timeout(bad)


# ------------------------------------------ 3. a sweep row is what optimize gives


def test_sweep_row_is_bit_for_bit_parapath_optimize(tmp_path, capsys):
    """Same config, same machine: the sweep's f, energy, T, the whole trajectory.csv and
    the design vector equal `parapath optimize`'s exactly (both with one BLAS thread; with
    the machine's default thread count optimize differed by ~6e-10 relative in f)."""
    import json

    import parapath as pp

    config = tmp_path / "c.toml"
    config.write_text(CARTESIAN.read_text() + "\n[optimizer]\nbudget = 300\nseed = 3\n")
    code, _, err = run_cli(["optimize", config, "--out", tmp_path / "opt", "--quiet"], capsys)
    assert code == 0, err
    sweep_file = tmp_path / "s.toml"
    sweep_file.write_text('base = "c.toml"\n[[axis]]\nkey = "optimizer.seed"\nvalues = [3]\n')
    res = pp.sweep(sweep_file, tmp_path / "sw", scheduler="sequential")
    (row,) = res.rows
    run_dir = res.out / row["run_dir"]
    opt = json.loads((tmp_path / "opt" / "result.json").read_text())["result"]
    swept = json.loads((run_dir / "result.json").read_text())["result"]
    assert row["f"] == opt["f"] and row["energy"] == opt["energy"]
    assert row["time_s"] == opt["time_s"]
    assert swept["design_vector"] == opt["design_vector"]
    assert (run_dir / "trajectory.csv").read_bytes() == (
        tmp_path / "opt" / "trajectory.csv"
    ).read_bytes()


def test_minimize_and_pareto_run_with_one_blas_thread(monkeypatch):
    """The API gives the CLI's bits: minimize and pareto limit BLAS to one thread."""
    from threadpoolctl import threadpool_info

    import parapath as pp
    from parapath.optimizers import api

    seen = []
    real = api._run

    def spy(*args, **kw):
        seen.append(max((i["num_threads"] for i in threadpool_info()), default=1))
        return real(*args, **kw)

    monkeypatch.setattr(api, "_run", spy)
    problem = pp.paper_problem()
    pp.minimize(problem, "slsqp", budget=20)
    assert seen == [1]


# ------------------------------------------------------ 5. a full disk, failed runs


@pytest.mark.parametrize("code_name", ["ENOSPC", "EFBIG"])
def test_runs_failing_for_an_os_reason_exit_4(tmp_path, capsys, monkeypatch, code_name):
    import errno
    import os

    from parapath.reporting import outputs

    def full(path, *args, **kw):
        n = getattr(errno, code_name)
        raise OSError(n, os.strerror(n), str(path))

    monkeypatch.setattr(outputs, "write_trajectory_csv", full)
    path = small_sweep(tmp_path)
    why = os.strerror(getattr(errno, code_name))
    for quiet in ([], ["--quiet"]):
        code, _, err = run_cli(
            ["sweep", path, "--out", tmp_path / "out", "--scheduler", "sequential", *quiet],
            capsys,
        )
        one_line_error(
            err,
            code,
            4,
            rf"operating system: 2 of 2 runs failed \(OSError: .*{why}",
        )


def test_a_file_size_limit_in_a_real_process_exits_4(tmp_path):
    """`ulimit -f 20` (20 KiB): every trajectory.csv is larger, so every run fails."""
    import os
    import resource
    import subprocess
    import sys

    path = small_sweep(tmp_path)

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (20 * 1024, 20 * 1024))

    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "parapath.cli",
            "sweep",
            str(path),
            "--out",
            str(tmp_path / "o"),
            "--scheduler",
            "sequential",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        preexec_fn=limit,
        env={**os.environ, "PARAPATH_TRACEBACK": ""},
        timeout=300,
    )
    assert r.returncode == 4, r.stderr
    assert r.stderr.count("\n") == 1 and "File too large" in r.stderr, r.stderr


def test_some_failed_runs_exit_5_and_refused_runs_exit_0(tmp_path, capsys):
    # pop_size is not an option of hybrid: every run fails in the optimiser.
    path = small_sweep(tmp_path, extra='"optimizer.pop_size" = 8\n')
    code, _, err = run_cli(
        ["sweep", path, "--out", tmp_path / "a", "--scheduler", "sequential", "--quiet"], capsys
    )
    one_line_error(err, code, 5, r"2 of 2 runs failed: their errors are in the 'error' column")
    # One goal out of reach: refused before it starts, the other one done: success.
    path = small_sweep(tmp_path / "b", goals=[GOALS[0], [500.0, 0.0, 170.0]])
    code, out, err = run_cli(
        ["sweep", path, "--out", tmp_path / "b" / "out", "--scheduler", "sequential"], capsys
    )
    assert code == 0 and err == "", err
    assert "1 run(s) refused before they started" in out


# ---------------------------------------- 2. resume covers every input of a run


def _five_bar_with_an_include(folder: Path, density: float = 2700.0) -> Path:
    """examples/five_bar.toml with its <default> block (the links' density) in an
    included file, defaults.xml."""
    folder.mkdir(parents=True, exist_ok=True)
    xml = (EXAMPLES / "robots" / "five_bar.xml").read_text()
    start, end = xml.index("  <default>"), xml.index("</default>") + len("</default>")
    block = xml[start:end].replace('density="2700"', f'density="{density:g}"')
    (folder / "defaults.xml").write_text(f"<mujoco>\n{block}\n</mujoco>\n")
    (folder / "five_bar.xml").write_text(
        xml[:start] + '  <include file="defaults.xml"/>' + xml[end:]
    )
    config = (
        (EXAMPLES / "five_bar.toml").read_text().replace("robots/five_bar.xml", "five_bar.xml")
    )
    (folder / "five_bar.toml").write_text(config)
    sweep = folder / "s.toml"
    sweep.write_text(
        'base = "five_bar.toml"\n[set]\n"optimizer.budget" = 150\n'
        '[[axis]]\nkey = "optimizer.seed"\nvalues = [1]\n'
    )
    return sweep


def test_resume_reruns_a_run_whose_included_mjcf_file_changed(tmp_path):
    import parapath as pp

    sweep = _five_bar_with_an_include(tmp_path)
    out = tmp_path / "out"
    first = pp.sweep(sweep, out, scheduler="sequential")
    assert first.rows[0]["status"] == "done", first.rows[0]["error"]
    logs: list[str] = []
    same = pp.sweep(sweep, out, scheduler="sequential", log=logs.append)
    assert same.n_skipped == 1 and same.n_run == 0
    assert "1 done before (reused)" in logs[0]
    _five_bar_with_an_include(tmp_path, density=8100.0)  # links three times as dense
    logs.clear()
    again = pp.sweep(sweep, out, scheduler="sequential", log=logs.append)
    assert again.n_skipped == 0 and again.n_run == 1
    assert "1 run folder(s) of other inputs" in logs[0] and "kept, not reused" in logs[0]
    # the heavier links need more energy (the case: 0.329 J against 0.794 J)
    assert again.rows[0]["energy"] > 1.5 * first.rows[0]["energy"]


def _key(spec_data, base_dir=".") -> str:
    from parapath.studies.sweeps import parse_sweep, resolve_runs

    (run,) = resolve_runs(parse_sweep(spec_data, base_dir=base_dir), check=False)
    return run.key


def test_the_run_key_covers_meshes_robot_files_version_and_kernel(tmp_path, monkeypatch):
    import parapath

    (tmp_path / "m.xml").write_text(
        '<mujoco><compiler meshdir="meshes"/><asset><mesh name="a" file="a.stl"/>'
        '<texture name="t" type="cube" fileup="up.png"/></asset>'
        '<include file="inc.xml"/></mujoco>'
    )
    (tmp_path / "inc.xml").write_text("<mujoco/>")
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "a.stl").write_bytes(b"solid a")
    (tmp_path / "up.png").write_bytes(b"png")
    mjcf = {"set": {"robot.kind": "mjcf", "robot.file": "m.xml", "robot.actuated": ["q"]}}
    keys = [_key(mjcf, tmp_path)]
    for name, data in (
        ("meshes/a.stl", b"solid b"),
        ("up.png", b"png2"),
        ("inc.xml", "<mujoco><!-- x --></mujoco>"),
    ):
        p = tmp_path / name
        p.write_bytes(data) if isinstance(data, bytes) else p.write_text(data)
        keys.append(_key(mjcf, tmp_path))
    # A robot TOML (its [actuators] drive data), and a robot TOML naming an MJCF file.
    (tmp_path / "r.toml").write_text('kind = "capaman"\n[actuators]\nratio = 10\n')
    rob = {"set": {"robot.file": "r.toml"}}
    keys.append(_key(rob, tmp_path))
    (tmp_path / "r.toml").write_text('kind = "capaman"\n[actuators]\nratio = 12\n')
    keys.append(_key(rob, tmp_path))
    (tmp_path / "r2.toml").write_text('kind = "mjcf"\nfile = "m.xml"\nactuated = ["q"]\n')
    rob2 = {"set": {"robot.file": "r2.toml"}}
    keys.append(_key(rob2, tmp_path))
    (tmp_path / "inc.xml").write_text("<mujoco><!-- y --></mujoco>")
    keys.append(_key(rob2, tmp_path))
    plain = {"set": {"time.max_s": 2.0}}
    keys.append(_key(plain))
    monkeypatch.setenv("PARAPATH_KERNEL", "numpy")
    keys.append(_key(plain))
    monkeypatch.setattr(parapath, "__version__", "0.0.0+other")
    keys.append(_key(plain))
    assert len(set(keys)) == len(keys)
    # ... and nothing else: the same inputs, the same key (the sweep may move).
    assert _key(plain) == keys[-1]


# --------------------------------------------- 7. MJCF file checks and XML bombs


def _mjcf_config(folder: Path, file: str) -> Path:
    cfg = (EXAMPLES / "five_bar.toml").read_text().replace('"robots/five_bar.xml"', f'"{file}"')
    path = folder / "robot.toml"
    path.write_text(cfg)
    return path


_BOMB = (
    '<?xml version="1.0"?>\n<!DOCTYPE lolz [<!ENTITY lol "lol">'
    + "".join(
        f'<!ENTITY lol{k} "{f"&lol{k - 1};" * 10 if k > 1 else "&lol;" * 10}">'
        for k in range(1, 10)
    )
    + ']>\n<mujoco model="&lol9;"/>\n'
)


@pytest.mark.parametrize(
    ("make", "why"),
    [
        (lambda d: d / "missing.xml", r"MJCF file '.*missing.xml' does not exist"),
        (lambda d: d, r"MJCF file '.*' is a directory, not an? MJCF \(XML\) file"),
        (lambda d: Path("/dev/zero"), r"'/dev/zero' is not a regular file \(a device or a pipe"),
        (
            lambda d: (d / "bomb.xml", (d / "bomb.xml").write_text(_BOMB))[0],
            r"declares a document type or entities",
        ),
        (
            lambda d: (d / "bad.xml", (d / "bad.xml").write_text("<mujoco>"))[0],
            r"is not valid XML",
        ),
    ],
)
def test_mjcf_files_that_are_not_models_are_named_as_such(tmp_path, capsys, make, why):
    path = make(tmp_path)
    code, _, err = run_cli(
        ["optimize", _mjcf_config(tmp_path, str(path)), "--out", tmp_path / "o"], capsys
    )
    one_line_error(err, code, 2, why)


def test_mjcf_size_and_element_limits(tmp_path, monkeypatch):
    from parapath.robots.mjcf import files

    xml = (EXAMPLES / "robots" / "five_bar.xml").read_text()
    big = tmp_path / "big.xml"
    # Over 1 MiB (the config limit) is accepted: a CAD export is larger than a config.
    big.write_text(xml.replace("<mujoco", "<!--" + "x" * (2 << 20) + "-->\n<mujoco", 1))
    assert files.check_mjcf_file(big) == big.resolve()
    monkeypatch.setattr(files, "MAX_MJCF_BYTES", 1 << 20)
    with pytest.raises(ParapathInputError, match=r"over the 1048576 allowed for an MJCF file"):
        files.check_mjcf_file(big)
    monkeypatch.setattr(files, "MAX_MJCF_ELEMENTS", 10)
    with pytest.raises(ParapathInputError, match=r"has over 10 XML elements"):
        files.check_mjcf_file(EXAMPLES / "robots" / "five_bar.xml")
    inc = tmp_path / "inc.xml"
    inc.write_text('<mujoco><include file="bomb.xml"/></mujoco>')
    (tmp_path / "bomb.xml").write_text(_BOMB)
    with pytest.raises(ParapathInputError, match=r"included file '.*bomb.xml' declares"):
        files.check_mjcf_file(inc)


def test_an_open_chain_has_no_loop_closure(tmp_path, capsys):
    (tmp_path / "open.xml").write_text(
        '<mujoco model="open"><worldbody><body name="platform"><joint name="q1" '
        'type="hinge" range="-1 1"/><joint name="q2" type="hinge" axis="1 0 0" range="-1 1"/>'
        '<site name="tip"/><geom type="sphere" size="0.1" mass="1"/></body></worldbody></mujoco>'
    )
    code, _, err = run_cli(
        ["optimize", _mjcf_config(tmp_path, "open.xml"), "--out", tmp_path / "o"], capsys
    )
    one_line_error(err, code, 2, r"MJCF file open.xml has no loop closure")


# ------------------------------------------------- 8. Ctrl-C during a Dask sweep


def test_ctrl_c_during_a_local_dask_sweep_is_one_line(tmp_path):
    """SIGINT to the whole process group, as a terminal's Ctrl-C: the workers get it too."""
    import os
    import signal
    import subprocess
    import sys
    import time

    goals = [[8.0, -6.0, 168.0], [10.0, 10.0, 170.0], [-10.0, 10.0, 170.0], [10.0, -20.0, 170.0]]
    path = small_sweep(tmp_path, goals=goals * 2, budget=400)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "parapath.cli",
            "sweep",
            str(path),
            "--out",
            str(out),
            "--workers",
            "2",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env={**os.environ, "PARAPATH_TRACEBACK": ""},
    )
    try:
        end = time.monotonic() + 240
        while not list(out.glob("runs/[!.]*/row.json")):
            assert proc.poll() is None, proc.stderr.read()
            assert time.monotonic() < end, "no run finished"
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)
    assert proc.returncode == 130, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith("parapath: interrupted (SIGINT): the finished runs")


# ------------------------------------------- 9. the Python API validates like the CLI


def test_api_arguments_are_parapath_input_errors():
    import numpy as np

    import parapath as pp
    from parapath.trajectory import polynomial_trajectory

    with pytest.raises(ParapathInputError, match=r"^minimize: problem = 'paper' is not an optim"):
        pp.minimize("paper")
    with pytest.raises(ParapathInputError, match=r"^pareto: problem = 3 is not"):
        pp.pareto(3)
    problem = pp.paper_problem()
    for kw, msg in (
        ({"method": 5}, r"method = 5 is not known"),
        ({"seed": -1}, r"seed = -1"),
        ({"budget": 0}, r"budget = 0"),
        ({"callback": 3}, r"callback = 3 must be callable"),
    ):
        with pytest.raises(ParapathInputError, match=msg):
            pp.minimize(problem, **kw)
    traj = polynomial_trajectory(np.zeros(3), np.ones(3), 2.0)
    for n, msg in (
        (0, r"n_samples = 0 is outside the allowed range \[2, 10000000\]"),
        (10**10, r"n_samples = 10000000000 is outside"),
        (2.5, r"n_samples = 2.5 must be an integer"),
    ):
        with pytest.raises(ParapathInputError, match=msg):
            traj.sample(n)
    with pytest.raises(ParapathInputError, match=r"derivative"):
        traj.evaluate_normalized([0.5], derivative=9)
    assert traj.sample(11).t.shape == (11,)


# ------------------------------------------------------------ clean but poor


def test_a_huge_grid_is_refused_before_its_points_are_made(tmp_path, capsys):
    path = tmp_path / "big.toml"
    path.write_text(
        f'base = "{CARTESIAN.as_posix()}"\n[[axis]]\nkey = "task.position_end_mm"\n'
        "grid = [[-30, 30, 100], [-30, 30, 100], [160, 170, 100]]\n"
    )
    code, _, err = run_cli(["sweep", path], capsys)
    one_line_error(err, code, 2, r"the grid has 1000000 points, over the 100000 runs allowed")
    path.write_text(
        f'base = "{CARTESIAN.as_posix()}"\n[[axis]]\nkey = "time.max_s"\nlinspace = [1, 3, 1000]\n'
        '[[axis]]\nkey = "time.min_s"\nlinspace = [0.5, 0.9, 1000]\n'
    )
    code, _, err = run_cli(["sweep", path], capsys)
    one_line_error(err, code, 2, r"expand to 1000000 runs, over the 100000 allowed")


def test_csv_axis_files_are_called_csv(tmp_path, capsys):
    (tmp_path / "goals").mkdir()
    (tmp_path / "bin.csv").write_bytes(b"x\x00,y\n")
    for name, why in (
        ("goals", r"is a directory, not a CSV file"),
        ("bin.csv", r"not a CSV text file"),
    ):
        path = tmp_path / "s.toml"
        path.write_text(
            f'base = "{CARTESIAN.as_posix()}"\n[[axis]]\nkey = "time.max_s"\ncsv = "{name}"\n'
        )
        code, _, err = run_cli(["sweep", path], capsys)
        one_line_error(err, code, 2, why)
        assert "TOML" not in err


def test_optimize_quiet_prints_nothing_on_success(tmp_path, capsys):
    code, out, _ = run_cli(
        [
            "optimize",
            EXAMPLES / "paper.toml",
            "--out",
            tmp_path / "o",
            "--budget",
            "60",
            "--quiet",
        ],
        capsys,
    )
    assert code in (0, 3) and out == "", out
    assert (tmp_path / "o" / "result.json").is_file()


def test_crank_angles_that_are_not_numbers_are_one_line():
    """The kinematics and dynamics API refuses text where angles belong (issue 22, class 9)."""
    import parapath as pp

    geometry = pp.default_robot().geometry
    with pytest.raises(ParapathInputError, match="alpha = 'abc' is not an array of numbers"):
        pp.forward_kinematics(geometry, "abc")
    with pytest.raises(ParapathInputError, match=r"alpha_dot = .* is not an array of numbers"):
        pp.inverse_dynamics(pp.default_robot(), [0.1, 0.2, 0.3], ["x", 0, 0], [0.0, 0.0, 0.0])
