"""Every robot rebuilds from its record (issue 21, item 5; docs/robots.md).

For every robot kind of the registry, ``robot_model(kind, robot.to_config())`` must give
the same robot: the same efforts, passive coordinates, assembly mask and singularity
measure on random states (to 1e-12 of the batch's peak: the record's mm/deg conversions
cost a few ulp), the same joints and limits, platform pose and skeleton. Tested with each
option and override of the robot set away from its default on its own (an option the
record drops then rebuilds the default robot, which differs), and with all of them at
once; and through a ``result.json`` written by ``parapath optimize``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from parapath.actuators import actuators_from_config
from parapath.cli import main
from parapath.config import load_config
from parapath.robots import MODEL_KINDS, robot_model
from parapath.robots.mjcf import CAPAMAN_ACTUATED, shipped_file

RTOL = 1e-12  # of the batch's peak |effort|: mm/deg round trips differ by a few ulp


def _leaves(cfg: dict, prefix: tuple = ()) -> list[tuple[tuple, Any]]:
    """(path, value) of every leaf of a nested config."""
    out = []
    for k, v in cfg.items():
        if isinstance(v, dict):
            out += _leaves(v, (*prefix, k))
        else:
            out.append(((*prefix, k), v))
    return out


def _nest(path: tuple, value: Any) -> dict:
    out: dict = {path[-1]: value}
    for k in reversed(path[:-1]):
        out = {k: out}
    return out


def _away(path: tuple, value: Any) -> Any:
    """A valid value away from the default ``value`` of the config key ``path``."""
    key = path[-1]
    if key == "forearm_model":
        return "lumped" if value == "rigid" else "rigid"
    if key == "vector_m_s2":
        return [0.4, -0.3, -9.6]
    if key == "inertia_kg_m2":
        inertia = np.asarray(value, dtype=float).reshape(3, 3)
        if not inertia.any():  # the empty payload: a valid full inertia
            inertia = np.array([[3e-4, 2e-5, -1e-5], [2e-5, 2.5e-4, 3e-5], [-1e-5, 3e-5, 4e-4]])
        return (1.1 * inertia).ravel().tolist()
    if key == "com_mm":
        return (np.asarray(value, dtype=float) + np.array([3.0, -2.0, 5.0])).tolist()
    if key == "mass_kg":
        return 1.1 * value + 0.05
    if key.endswith("_kg_m2"):  # the forearm's inertias (axial <= 2 transverse)
        return 1.1 * value
    if key == "lumped_elbow_fraction":
        return 0.6
    if "_min_" in key or key.endswith("_min_deg") or key.endswith("_min_mm"):
        return value + 0.02 * abs(value) + 1.0  # a lower limit moves in
    if "_max_" in key or key.endswith("_max_deg") or key.endswith("_max_mm"):
        return value - 0.02 * abs(value) - 1.0
    if key.endswith("_deg"):
        return value + 7.0
    return 1.03 * value + 0.5  # lengths (mm), inertias, ...


#: Keys that must move together (CaPaMan's parallelograms: a = c, b = d).
_TIED = {
    ("geometry", "frame_link_mm"): ("geometry", "coupler_mm"),
    ("geometry", "crank_mm"): ("geometry", "follower_mm"),
}
_TIED.update({v: k for k, v in _TIED.items()})


def _options(kind: str) -> dict[str, dict]:
    """Each key of a shipped robot's layout (its to_config) set away from its default,
    one override mapping per key (with its tied key, if any)."""
    out = {}
    for p, v in _leaves(robot_model(kind).to_config()):
        new = _away(p, v)
        parts = [_nest(p, new)] + ([_nest(_TIED[p], new)] if p in _TIED else [])
        out[".".join(p)] = _merge(parts)
    return out


def _merge(parts: list[dict]) -> dict:
    out: dict = {}
    for part in parts:
        for p, v in _leaves(part):
            node = out
            for k in p[:-1]:
                node = node.setdefault(k, {})
            node[p[-1]] = v
    return out


_MJCF_BASE = {"file": str(shipped_file("capaman.xml")), "actuated": list(CAPAMAN_ACTUATED)}
_EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
_GRIPPER = Path(__file__).resolve().parent / "fixtures" / "robotiq_2f85" / "2f85.xml"
#: The URDF five-bar of examples/five_bar_urdf.toml (tree + the tip's closure).
_URDF_BASE = {
    "file": str(_EXAMPLES / "robots" / "five_bar.urdf"),
    "actuated": ["q1", "q2"],
    "platform": "tip",
    "closures": [{"frames": ["tip", "tip_r"], "type": "revolute"}],
}
_FILE_BASE = {"mjcf": _MJCF_BASE, "urdf": _URDF_BASE}
#: The MJCF robot's options (file and actuated are required: the actuated joints are
#: reordered; the platform a site instead of the body named platform).
_MJCF_OPTIONS = {
    "actuated": {"actuated": [CAPAMAN_ACTUATED[i] for i in (1, 2, 0)]},
    "platform": {"platform": "platform_ball0"},
    "name": {"name": "my CaPaMan"},
    "threads": {"threads": 2},
    # The file's <motor> elements name the cranks (issue 23: actuators from the file).
    "from-file": {"actuated": "from-file"},
}
#: Options that need another file: the Menagerie gripper, locked where its audit says.
_MJCF_OTHER = {
    "lock": {
        "file": str(_GRIPPER),
        "platform": "right_pad",
        "lock": ["right_follower_joint", "left_follower_joint"],
    },
    # No platform and no body named platform: the default (the deepest closure body).
    "default-platform": {
        "file": str(_EXAMPLES / "robots" / "five_bar.xml"),
        "actuated": ["q1", "q2"],
    },
}
#: Closures of other types (tests/fixtures/urdf/: a welded effector, a gimbal elbow).
_URDF_OTHER = {
    "weld": {
        **_URDF_BASE,
        "file": str(
            Path(__file__).resolve().parent / "fixtures" / "urdf" / "five_bar_welded.urdf"
        ),
        "closures": [{"frames": ["tip", "effector"], "type": "weld"}],
    },
    "gimbal-revolute": {
        **_URDF_BASE,
        "file": str(
            Path(__file__).resolve().parent / "fixtures" / "urdf" / "five_bar_gimbal.urdf"
        ),
    },
}
_URDF_OPTIONS = {
    "actuated": {"actuated": ["q2", "q1"]},
    "name": {"name": "my five-bar"},
    "threads": {"threads": 2},
}

#: Options of the robot's constructor, listed here too so that one the record drops is
#: still tested (the options above come from the record's own layout).
_CONSTRUCTOR = {"delta": {"forearm_model": {"forearm_model": "lumped"}}}

CASES: dict[str, list[tuple[str, dict]]] = {
    "capaman": list(_options("capaman").items()),
    "delta": list({**_options("delta"), **_CONSTRUCTOR["delta"]}.items()),
    "mjcf": [(k, {**_MJCF_BASE, **v}) for k, v in _MJCF_OPTIONS.items()],
    "urdf": [(k, {**_URDF_BASE, **v}) for k, v in _URDF_OPTIONS.items()],
}
for _kind, _cases in CASES.items():
    _cases.append(("all", _merge([v for _, v in _cases if v.get("actuated") != "from-file"])))
CASES["mjcf"] += list(_MJCF_OTHER.items())
CASES["urdf"] += list(_URDF_OTHER.items())
PARAMS = [
    pytest.param(kind, cfg, id=f"{kind}-{name}") for kind in CASES for name, cfg in CASES[kind]
]


def _states(robot, rng: np.random.Generator, m: int) -> tuple[np.ndarray, ...]:
    lo, hi = robot.check_region
    q = rng.uniform(lo, hi, (m, lo.size)).T.copy()
    return q, rng.normal(0.0, 1.5, q.shape), rng.normal(0.0, 15.0, q.shape)


def _close(ref, got, what: str, scale: float | None = None) -> None:
    ref, got = np.asarray(ref, dtype=float), np.asarray(got, dtype=float)
    assert ref.shape == got.shape, what
    assert np.array_equal(np.isnan(ref), np.isnan(got)), what
    fin = np.isfinite(ref)
    scale = scale or max(float(np.abs(ref[fin]).max(initial=0.0)), 1e-300)
    err = float(np.abs(np.where(fin, got - ref, 0.0)).max(initial=0.0)) / scale
    assert err <= RTOL, f"{what}: {err:.3g} of the peak"


def same_robot(robot, back, m: int = 200, seed: int = 0) -> None:
    """back is robot: joints, efforts and the rest of motion, pose, skeleton."""
    assert back.kind == robot.kind and back.name == robot.name
    for group in ("actuated", "passive"):
        a, b = getattr(robot, group), getattr(back, group)
        assert [j.name for j in a] == [j.name for j in b], group
        assert [j.kind for j in a] == [j.kind for j in b], group
        _close([[j.lower, j.upper] for j in a], [[j.lower, j.upper] for j in b], group, 1.0)
    q, qd, qdd = _states(robot, np.random.default_rng(seed), m)
    ref, got = (
        robot.motion(q, qd, qdd, singularity=True),
        back.motion(q, qd, qdd, singularity=True),
    )
    assert np.array_equal(ref.ok, got.ok)
    _close(ref.tau, got.tau, "tau")
    _close(ref.passive, got.passive, "passive")
    if ref.singularity is not None or got.singularity is not None:
        _close(ref.singularity, got.singularity, "singularity")
    pose_a, pose_b = robot.platform_pose(q.T), back.platform_pose(q.T)
    for a, b, what in zip(pose_a, pose_b, ("position", "angles"), strict=True):
        _close(a, b, what, 1.0)
    sa, sb = robot.skeleton(q[:, :5]), back.skeleton(q[:, :5])
    assert sa.points.keys() == sb.points.keys()
    for k in sa.points:
        _close(sa.points[k], sb.points[k], f"skeleton {k}", 1.0)


def test_every_registry_kind_is_covered():
    assert set(CASES) == set(MODEL_KINDS)


@pytest.mark.parametrize(("kind", "overrides"), PARAMS)
def test_robot_rebuilds_from_its_record(kind, overrides):
    robot = robot_model(kind, overrides)
    record = robot.to_config()
    json.loads(json.dumps(record))  # a JSON record (result.json)
    default = robot_model(kind, _FILE_BASE.get(kind))
    assert record != default.to_config()  # the option shows in the record
    back = robot_model(kind, record)
    assert back == robot
    same_robot(robot, back, m=160 if kind == "mjcf" else 400)


def test_delta_record_keeps_the_lumped_forearms():
    # The bug of issue 21: the record dropped forearm_model = "lumped", and the rebuilt
    # robot gave rigid-forearm torques (6.4e-2 of the peak away).
    robot = robot_model("delta", {"forearm_model": "lumped"})
    assert robot.to_config()["forearm_model"] == "lumped"
    assert robot_model("delta", robot.to_config()).forearm_model == "lumped"


@pytest.mark.parametrize("threads", [0, 1.5, "2", True])
def test_mjcf_threads_are_checked(threads):
    from parapath.core.errors import ParapathInputError

    with pytest.raises(ParapathInputError, match="threads"):
        robot_model("mjcf", {**_MJCF_BASE, "threads": threads})


_RUN = """
[robot]
kind = "delta"
forearm_model = "lumped"

[robot.geometry]
upper_arm_mm = 530.0

[robot.forearm]
mass_kg = 0.40
lumped_elbow_fraction = 0.6

[robot.payload]
mass_kg = 0.5

[robot.actuators]
regeneration = "bus"
ratio = 20.0

[task]
position_start_mm = [-152.5, 0.0, -1100.0]
position_end_mm = [152.5, 0.0, -1100.0]

[objective]
weights = [0.2, 0.8]
energy_measure = "electrical"

[optimizer]
method = "slsqp"
seed = 0
"""


def test_result_json_rebuilds_the_robot(tmp_path, capsys, monkeypatch):
    # parapath optimize writes the robot's record into result.json: the robot rebuilt from
    # it is the run's (efforts to 1e-12), and so are its drives (the actuators record).
    monkeypatch.setenv("PARAPATH_KERNEL", "numpy")
    cfg = tmp_path / "run.toml"
    cfg.write_text(_RUN)
    out = tmp_path / "out"
    code = main(["optimize", str(cfg), "--out", str(out), "--quiet", "--budget", "60"])
    capsys.readouterr()
    assert code in (0, 3), code  # 3: infeasible within the tiny budget; written either way
    rec = json.loads((out / "result.json").read_text())["problem"]
    problem = load_config(cfg)[0]
    back = robot_model(rec["robot_kind"], rec["robot"])
    assert back == problem.robot and back.forearm_model == "lumped"
    same_robot(problem.robot, back)
    drives = {k: v for k, v in rec["actuators"].items() if k not in _DERIVED}
    rebuilt, ref = (
        actuators_from_config(drives, back.actuated).to_dict(),
        problem.actuators.to_dict(),
    )
    assert rebuilt.keys() == ref.keys()
    for key, value in ref.items():  # rpm <-> rad/s: a few ulp
        if isinstance(value, str):
            assert rebuilt[key] == value, key
        else:
            np.testing.assert_allclose(rebuilt[key], value, rtol=1e-14, err_msg=key)


#: Keys of the actuators record that are derived from others (not config keys).
_DERIVED = ("reflected_inertia_kg_m2", "speed_max_rad_s")
