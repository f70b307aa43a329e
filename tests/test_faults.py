"""The fault classes of issue 22: each one line and the right exit code, never a hang, a
silent reuse or a traceback (and their neighbours: the same fault one level deeper or in
the other commands).

The CLI runs in-process through ``parapath.cli.main`` (``capsys``), unless the fault needs
its own process (a file-size limit, a signal).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from _xml_compare import xml_differences
from parapath.cli import main
from parapath.errors import ParapathInputError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
CARTESIAN = EXAMPLES / "cartesian.toml"
_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


def run_cli(argv, capsys) -> tuple[int, str, str]:
    capsys.readouterr()
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    out, err = capsys.readouterr()
    return code, _ANSI.sub("", out), _ANSI.sub("", err)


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
    import parapath as pp
    from parapath.config import problem_from_config

    (tmp_path / "base.toml").write_text(_DEEP["arrays"])
    (tmp_path / "s.toml").write_text('base = "base.toml"\n')
    with pytest.raises(ParapathInputError, match=r"sweep base config .* 32 levels"):
        pp.sweeps.load_sweep(tmp_path / "s.toml")
    deep: dict = {}
    node = deep
    for _ in range(200):
        node["a"] = {}
        node = node["a"]
    with pytest.raises(ParapathInputError, match=r"^config nests .* 32 levels"):
        problem_from_config({"robot": deep})
    with pytest.raises(ParapathInputError, match=r"^sweep nests .* 32 levels"):
        pp.sweeps.parse_sweep({"set": deep})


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
