"""Property-based fuzzing of sweep files and MJCF robot sections (issue 22).

hypothesis mutates a small sweep file (every top-level key, axes of every source, groups,
labels, figures, [set] keys) and a config's ``[robot] kind = "mjcf"`` section (files that
are models, folders, devices, XML bombs, open chains; joint lists of every type). The
property: the sweep file is read and its runs resolved, or one ParapathInputError of one
line; the MJCF config builds a problem, or one ParapathInputError of one line. Never
another exception. Seeded (``derandomize=True``).
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from parapath.config import problem_from_config  # noqa: E402
from parapath.core.errors import ParapathInputError  # noqa: E402
from parapath.studies.sweeps import load_sweep, resolve_runs  # noqa: E402
from test_fuzz import VALUES, to_toml  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CARTESIAN = ROOT / "examples" / "cartesian.toml"
ROBOTS = ROOT / "examples" / "robots"
_SETTINGS = {
    "derandomize": True,
    "deadline": None,
    "database": None,
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large],
}

KEYS = st.sampled_from(
    [
        "time.max_s",
        "time.min_s",
        "task.position_end_mm",
        "objective.weights",
        "optimizer.method",
        "optimizer.budget",
        "robot.geometry.crank_mm",
        "robot.kind",
        "robot.file",
        "preset",
        "bogus.key",
        "time",
        "",
        "robot.actuators.ratio",
    ]
)
NUMS = st.one_of(st.integers(-5, 5), st.floats(-1e3, 1e3, allow_nan=False))
AXIS = st.fixed_dictionaries(
    {"key": st.one_of(KEYS, VALUES)},
    optional={
        "values": st.one_of(VALUES, st.lists(st.lists(NUMS, min_size=3, max_size=3), max_size=3)),
        "linspace": st.one_of(VALUES, st.tuples(NUMS, NUMS, st.integers(-1, 5)).map(list)),
        "grid": st.one_of(
            VALUES,
            st.lists(
                st.one_of(NUMS, st.tuples(NUMS, NUMS, st.integers(0, 3)).map(list)), max_size=3
            ),
        ),
        "csv": st.sampled_from(["goals.csv", "missing.csv", "folder", "bin.csv", 3]),
        "columns": st.one_of(VALUES, st.lists(st.sampled_from(["x", "y", "z", "x"]), max_size=3)),
        "group": st.one_of(st.sampled_from(["g", "h"]), VALUES),
        "labels": st.one_of(VALUES, st.lists(st.sampled_from(["A", "B"]), max_size=3)),
        "nope": VALUES,
    },
)
FIGURE = st.fixed_dictionaries(
    {"kind": st.sampled_from(["heatmap", "line", "pie"])},
    optional={
        k: st.one_of(st.sampled_from(["x", "energy", "time.max_s", "f"]), VALUES)
        for k in ("x", "y", "by", "file", "title", "values")
    },
)
SWEEP = st.fixed_dictionaries(
    {},
    optional={
        "base": st.sampled_from([str(CARTESIAN), "missing.toml", "goals.csv", 3]),
        "description": st.one_of(st.text(max_size=5), VALUES),
        "mode": st.sampled_from(["product", "zip", "other"]),
        "set": st.dictionaries(KEYS, VALUES, max_size=2),
        "axis": st.one_of(st.lists(AXIS, max_size=3), VALUES),
        "figure": st.one_of(st.lists(FIGURE, max_size=2), VALUES),
        "extra": VALUES,
    },
)


def _one_line(exc: ParapathInputError) -> None:
    assert "\n" not in str(exc) and str(exc), repr(exc)


@settings(max_examples=200, **_SETTINGS)
@given(data=SWEEP)
def test_mutated_sweep_files_are_read_or_refused_in_one_line(data):
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        (work / "goals.csv").write_text("x,y,z\n8,-6,168\n10,10,170\n")
        (work / "bin.csv").write_bytes(b"x\x00\n1\n")
        (work / "folder").mkdir()
        path = work / "s.toml"
        path.write_text(to_toml(data), encoding="utf-8")
        try:
            spec = load_sweep(path)
            if spec.n_runs <= 3:
                resolve_runs(spec)
        except ParapathInputError as exc:
            _one_line(exc)


MJCF_FILES = st.sampled_from(
    [
        str(ROBOTS / "five_bar.xml"),
        str(ROBOTS / "stewart.xml"),
        "missing.xml",
        ".",
        "/dev/zero",
        "bomb.xml",
        "open.xml",
        "bad.xml",
        3,
    ]
)
NAMES = st.sampled_from(["q1", "q2", "p1", "tip", "platform", "", "leg0"])
MJCF_ROBOT = st.fixed_dictionaries(
    {"kind": st.just("mjcf")},
    optional={
        "file": st.one_of(MJCF_FILES, VALUES),
        "actuated": st.one_of(st.lists(NAMES, max_size=3), VALUES),
        "platform": st.one_of(NAMES, VALUES),
        "name": st.one_of(st.text(max_size=4), VALUES),
        "mass_kg": VALUES,
    },
)


@settings(max_examples=60, **_SETTINGS)
@given(robot=MJCF_ROBOT, start=st.sampled_from([[-60.0, 0.0, 340.0], [0.0, 0.0, 0.0]]))
def test_mutated_mjcf_robot_sections_build_or_are_refused_in_one_line(robot, start):
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        (work / "bomb.xml").write_text(
            '<!DOCTYPE m [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;">]>'
            '<mujoco model="&b;"/>'
        )
        (work / "open.xml").write_text(
            '<mujoco><worldbody><body name="platform"><joint name="q1" range="-1 1"/>'
            '<geom size="0.1" mass="1"/></body></worldbody></mujoco>'
        )
        (work / "bad.xml").write_text("<mujoco")
        config = {
            "robot": json.loads(json.dumps(robot)),
            "task": {"position_start_mm": start, "position_end_mm": [60.0, 0.0, 390.0]},
        }
        cwd = os.getcwd()
        os.chdir(work)
        try:
            problem_from_config(config, base_dir=work)
        except ParapathInputError as exc:
            _one_line(exc)
        finally:
            os.chdir(cwd)
