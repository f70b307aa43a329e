"""Property-based fuzzing of ``parapath optimize`` with mutated example configs (issue 10).

hypothesis (dev extra) mutates the configs in ``examples/`` (values of every type, deleted
keys, unknown keys and sections, robot overrides), writes each as TOML and runs it through
the command line in-process with a small budget. The properties: exit 0 with finite
outputs, exit 3 (an infeasible result, written) with one line on stderr, or exit 2 with
one line on stderr; never a traceback, never a file outside ``--out``. Seeded
(``derandomize=True``): the same examples every run.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import tomllib
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from parapath.cli import main  # noqa: E402
from parapath.config.presets import CONFIG_SCHEMA  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = {p.name: tomllib.loads(p.read_text()) for p in sorted(ROOT.glob("examples/*.toml"))}
ROBOT = tomllib.loads(
    (ROOT / "src" / "parapath" / "robots" / "capaman" / "data" / "capaman.toml").read_text()
)
ROBOT_KEYS = [
    (section, key)
    for section, table in ROBOT.items()
    if isinstance(table, dict)
    for key in table
    if not isinstance(table[key], dict)
]

# ------------------------------------------------------------------------- TOML output


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() and k.isascii() else json.dumps(k)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # JSON string escapes are valid TOML basic strings
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(data: dict) -> str:
    """A TOML document of scalars, lists, inline tables and one level of (sub)tables."""
    lines = [f"{_key(k)} = {_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for name, table in data.items():
        if not isinstance(table, dict):
            continue
        lines.append(f"[{_key(name)}]")
        subs = {k: v for k, v in table.items() if isinstance(v, dict)}
        lines += [f"{_key(k)} = {_value(v)}" for k, v in table.items() if k not in subs]
        for sub, inner in subs.items():
            lines.append(f"[{_key(name)}.{_key(sub)}]")
            lines += [f"{_key(k)} = {_value(v)}" for k, v in inner.items()]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------- mutations

FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, 0.5, 1.0, 2.0, 3.0, 45.0, 135.0, 170.0, -1.0]),
)
INTS = st.one_of(
    st.integers(-10, 300),
    st.sampled_from([0, 1, 2, 4, 11, 101, 20001, 20003, 2**31, 2**63 - 1, -(2**63)]),
)
SCALARS = st.one_of(FLOATS, INTS, st.booleans(), st.text(max_size=8))
VALUES = st.one_of(
    SCALARS,
    st.lists(st.one_of(FLOATS, INTS), min_size=0, max_size=4),
    st.lists(SCALARS, min_size=1, max_size=3),
    st.dictionaries(st.sampled_from(["a", "file", "mass_kg"]), SCALARS, max_size=2),
)
KNOWN = [(s, k) for s, keys in CONFIG_SCHEMA.items() for k in keys]


def _floats(lo: float, hi: float):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def _triple(lo: float, hi: float):
    return st.lists(_floats(lo, hi), min_size=3, max_size=3)


#: Values near the working range of each key: most such configs run to the end.
PLAUSIBLE = {
    ("task", "alpha_start_deg"): _triple(40.0, 140.0),
    ("task", "alpha_end_deg"): _triple(40.0, 140.0),
    ("task", "position_start_mm"): st.tuples(
        _floats(-30, 30), _floats(-30, 30), _floats(140, 190)
    ),
    ("task", "position_end_mm"): st.tuples(_floats(-30, 30), _floats(-30, 30), _floats(140, 190)),
    ("objective", "weights"): st.lists(_floats(0.0, 10.0), min_size=2, max_size=2),
    ("objective", "energy_measure"): st.sampled_from(
        ["absolute", "mean_absolute_power", "positive", "torque_squared", "net", "bogus"]
    ),
    ("time", "guess_s"): _floats(0.0005, 5.0),
    ("time", "min_s"): _floats(0.0005, 3.0),
    ("time", "max_s"): _floats(0.5, 1500.0),
    ("trajectory", "n_ctrl"): st.integers(4, 14),
    ("trajectory", "n_samples"): st.integers(4, 150).map(lambda n: 2 * n + 1),
    ("trajectory", "zero_acceleration"): st.booleans(),
    ("trajectory", "guess_shape"): _floats(-4.0, 4.0),
    ("limits", "torque_max_nm"): st.one_of(_floats(-0.5, 3.0), _triple(0.0, 3.0)),
    ("limits", "torque_min_nm"): st.one_of(_floats(-3.0, 0.5), _triple(-3.0, 0.0)),
    ("limits", "velocity_max_deg_s"): _floats(1.0, 500.0),
    ("limits", "acceleration_max_deg_s2"): _floats(10.0, 5000.0),
    ("limits", "jerk_max_deg_s3"): _floats(100.0, 1e5),
    ("limits", "min_singularity"): _floats(0.0, 1.1),
    ("optimizer", "method"): st.sampled_from(
        ["hybrid", "gaot", "ga", "de", "cmaes", "slsqp", "x"]
    ),
    ("optimizer", "seed"): st.integers(0, 10),
    ("optimizer", "budget"): st.integers(1, 60),
    ("optimizer", "pop_size"): st.integers(2, 12),
    ("optimizer", "generations"): st.integers(1, 5),
}


def _scaled(value, factor: float):
    if isinstance(value, list):
        return [_scaled(v, factor) for v in value]
    if isinstance(value, bool) or not isinstance(value, int | float):
        return value
    return float(value) * factor


@st.composite
def mutated_config(draw) -> dict:
    name = draw(st.sampled_from(sorted(EXAMPLES)))
    data = json.loads(json.dumps(EXAMPLES[name]))  # deep copy of plain data
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(
            st.sampled_from(
                ["near"] * 4 + ["set"] * 2 + ["robot_near"] * 2 + ["robot", "delete", "unknown"]
            )
        )
        if kind == "near":
            section, key = draw(st.sampled_from(sorted(PLAUSIBLE)))
            if isinstance(data.setdefault(section, {}), dict):
                value = draw(PLAUSIBLE[(section, key)])
                data[section][key] = list(value) if isinstance(value, tuple) else value
        elif kind == "robot_near":
            section, key = draw(st.sampled_from(ROBOT_KEYS))
            robot = data.setdefault("robot", {})
            if isinstance(robot, dict) and isinstance(robot.setdefault(section, {}), dict):
                factor = draw(st.sampled_from([0.0, 0.5, 0.9, 1.1, 2.0, 10.0, -1.0]))
                robot[section][key] = _scaled(ROBOT[section][key], factor)
        elif kind in ("set", "robot"):
            section, key = draw(st.sampled_from(KNOWN if kind == "set" else ROBOT_KEYS))
            table = (
                data.setdefault(section, {})
                if kind == "set"
                else data.setdefault("robot", {}).setdefault(section, {})
            )
            if not isinstance(table, dict):
                continue
            table[key] = draw(VALUES)
        elif kind == "delete" and data:
            section = draw(st.sampled_from(sorted(data)))
            if isinstance(data[section], dict) and data[section]:
                del data[section][draw(st.sampled_from(sorted(data[section])))]
            else:
                del data[section]
        else:
            section = draw(st.sampled_from([*CONFIG_SCHEMA, "preset", "bogus"]))
            value = draw(VALUES)
            if section in data and isinstance(data[section], dict):
                data[section]["no_such_key"] = value
            else:
                data[section] = value
    return data


# --------------------------------------------------------------------------- property


def _check_outputs(out: Path) -> None:
    result = json.loads(
        (out / "result.json").read_text(),
        parse_constant=lambda c: pytest.fail(f"result.json holds {c}"),
    )
    assert isinstance(result["result"]["f"], float) and math.isfinite(result["result"]["f"])
    table = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1, ndmin=2)
    assert table.shape[0] >= 2 and np.all(np.isfinite(table))


@settings(
    max_examples=250,  # about 10 s on the 2-core VM
    derandomize=True,
    deadline=None,
    database=None,
    # capsys is read (and so emptied) before and after every example.
    suppress_health_check=[
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
        HealthCheck.function_scoped_fixture,
    ],
)
@given(config=mutated_config())
def test_mutated_configs_never_traceback(config, capsys):
    text = to_toml(config)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        cfg = work / "c.toml"
        cfg.write_text(text, encoding="utf-8")
        cwd = os.getcwd()
        os.chdir(work)
        try:
            capsys.readouterr()
            try:
                code = main(["optimize", str(cfg), "--out", "out", "--quiet", "--budget", "40"])
            except SystemExit as exc:  # argparse only; never expected here
                code = exc.code
            out, err = capsys.readouterr()
        finally:
            os.chdir(cwd)
        assert "Traceback" not in out + err, text
        assert code in (0, 2, 3), (code, err, text)
        if code == 0:
            assert err == "", (err, text)
        else:
            lines = err.splitlines()
            assert len(lines) == 1 and lines[0].startswith("parapath"), (err, text)
        if code in (0, 3):
            _check_outputs(work / "out")
        allowed = {"c.toml", "out"} if code in (0, 3) else {"c.toml"}
        assert {p.name for p in work.iterdir()} == allowed, text
