"""The two example mechanisms without a hand-written model (examples/five_bar.toml,
examples/stewart.toml) through parapath's generic MJCF robot: configs, inverse kinematics
against the closed forms of tests/_mjcf_refs.py, holding efforts against MuJoCo's potential
energy on the closed loop, and `parapath optimize` end to end with the units of prismatic
actuators.

Runs once the MJCF robot (parapath.robots.mjcf) is on the branch.
"""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from _mjcf_refs import (
    EXAMPLES,
    FIVE_BAR_XML,
    STEWART_XML,
    five_bar_ik,
    stewart_leg_lengths,
)
from parapath.config import load_config, problem_from_config
from parapath.core.errors import ParapathInputError
from parapath.robots import JointKind, robot_model
from parapath.robots.mjcf import MjcfModel
from test_cli import run_cli, table_rows

FIVE_BAR = EXAMPLES / "five_bar.toml"
STEWART = EXAMPLES / "stewart.toml"
LEGS = [f"leg{i}" for i in range(1, 7)]


def _potential_gradient(path, names, q, h=1e-6):
    """dV/dq of the actuated joints with the loop closed, by central differences of
    MuJoCo's potential energy; the passive joints are solved by scipy's least squares on
    the connected sites (test_mjcf_files), independent of parapath. At rest the actuator
    efforts equal this gradient (virtual work)."""
    from test_mjcf_files import _closure, _load

    def potential(qq):
        model, data = _load(path)
        model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
        _closure(model, data, dict(zip(names, qq, strict=True)))
        mujoco.mj_energyPos(model, data)
        return float(data.energy[0])

    q = np.asarray(q, dtype=float)
    return np.array(
        [(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(q.size)]
    )


def test_five_bar_config_and_ik():
    problem, _ = load_config(FIVE_BAR)
    robot = problem.robot
    assert robot.kind == "mjcf"
    assert [j.name for j in robot.actuated] == ["q1", "q2"]
    assert all(j.kind is JointKind.REVOLUTE for j in robot.actuated)
    # Limits from the file's ranges (deg -> rad), exact up to rounding.
    np.testing.assert_allclose(
        [(j.lower, j.upper) for j in robot.actuated],
        np.radians([[70, 200], [-20, 110]]),
        atol=1e-12,
    )
    # Closed-form IK (circle intersection) of the task's tips, 1e-9 rad.
    np.testing.assert_allclose(problem.task.start, five_bar_ik([-0.060, 0.340]), atol=1e-9)
    np.testing.assert_allclose(problem.task.end, five_bar_ik([0.060, 0.390]), atol=1e-9)
    pos, _ = robot.platform_pose(problem.task.end)
    np.testing.assert_allclose(pos, [0.060, 0.0, 0.390], atol=1e-9)


def test_stewart_config_and_pose_ik():
    problem, _ = load_config(STEWART)
    robot = problem.robot
    assert [j.name for j in robot.actuated] == LEGS
    assert all(j.kind is JointKind.PRISMATIC for j in robot.actuated)
    np.testing.assert_allclose([(j.lower, j.upper) for j in robot.actuated], [[0.36, 0.51]] * 6)
    # Leg lengths |p + R b_i - a_i| of the start and end poses, 1e-9 m.
    start = stewart_leg_lengths(np.array([0.0, 0.0, 0.4]), np.zeros(3))
    end = stewart_leg_lengths(np.array([0.03, -0.02, 0.41]), np.radians([10.0, 5.0, -5.0]))
    np.testing.assert_allclose(problem.task.start, start, rtol=0, atol=1e-9)
    np.testing.assert_allclose(problem.task.end, end, rtol=0, atol=1e-9)
    pos, ang = robot.platform_pose(problem.task.end)
    np.testing.assert_allclose(pos, [0.03, -0.02, 0.41], atol=1e-9)
    np.testing.assert_allclose(ang, np.radians([10.0, 5.0, -5.0]), atol=1e-9)
    # Forces in N from force_max_n, leg speed mm/s -> m/s.
    np.testing.assert_allclose(problem.limits.torque_max, np.full(6, 500.0))
    assert problem.limits.velocity_max == pytest.approx(0.25, rel=1e-15)


def test_registry_and_from_file_agree():
    a = MjcfModel.from_file(STEWART_XML, LEGS, platform="platform")
    b = robot_model("mjcf", {"file": str(STEWART_XML), "actuated": LEGS, "platform": "platform"})
    q = stewart_leg_lengths(np.array([0.01, 0.02, 0.41]), np.radians([3.0, -2.0, 1.0]))
    np.testing.assert_allclose(a.platform_pose(q)[0], b.platform_pose(q)[0], atol=1e-12)


@pytest.mark.parametrize(
    ("path", "names", "site", "q"),
    [
        (FIVE_BAR_XML, ["q1", "q2"], "tip", five_bar_ik([-0.060, 0.340])),
        (
            STEWART_XML,
            LEGS,
            "platform",
            stewart_leg_lengths(np.array([0.03, -0.02, 0.41]), np.radians([10, 5, -5])),
        ),
    ],
    ids=("five_bar", "stewart"),
)
def test_holding_efforts_are_the_potential_gradient(path, names, site, q):
    """At rest tau = dV/dq on the closed loop (virtual work): parapath's inverse dynamics
    against central differences of MuJoCo's potential energy (h = 1e-6: error ~1e-9 of
    the effort; tolerance 1e-6 relative to the largest effort)."""
    robot = MjcfModel.from_file(path, names, platform=site)
    zero = np.zeros((len(names), 1))
    tau = robot.motion(np.asarray(q)[:, None], zero, zero).tau[:, 0]
    ref = _potential_gradient(path, names, q)
    np.testing.assert_allclose(tau, ref, atol=1e-6 * np.abs(ref).max())


def test_five_bar_refuses_an_orientation():
    cfg = {
        "robot": {
            "kind": "mjcf",
            "file": str(FIVE_BAR_XML),
            "actuated": ["q1", "q2"],
            "platform": "tip",
        },
        "task": {
            "position_start_mm": [-60.0, 0.0, 340.0],
            "position_end_mm": [60.0, 0.0, 390.0],
            "orientation_start_deg": [0.0, 0.0, 0.0],
            "orientation_end_deg": [0.0, 40.0, 0.0],
        },
    }
    with pytest.raises(ParapathInputError) as info:
        problem_from_config(cfg)
    assert "\n" not in str(info.value) and "orientation" in str(info.value)


@pytest.mark.parametrize("config", [FIVE_BAR, STEWART], ids=("five_bar", "stewart"))
def test_optimize_example_end_to_end(config, tmp_path, capsys):
    out = tmp_path / "out"
    code, text, err = run_cli(["optimize", config, "--out", out, "--budget", "150"], capsys)
    assert code == 0, text + err
    prismatic = config == STEWART
    n = 6 if prismatic else 2
    peaks = [r[1] for r in table_rows(text) if r and r[0].startswith("peak effort, ")]
    assert len(peaks) == n and all(p.endswith(" N" if prismatic else " N m") for p in peaks)
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    data = json.loads((out / "result.json").read_text())
    units = data["trajectory_csv"]["units"]
    assert list(units) == header and len(set(header)) == len(header)
    assert [units[f"tau{k}"] for k in range(1, n + 1)] == ["N" if prismatic else "N m"] * n
    names = LEGS if prismatic else ["q1", "q2"]
    assert header[1 : n + 1] == names
    assert [units[c] for c in names] == ["m" if prismatic else "rad"] * n
    bounds = data["problem"]["bounds"]
    if prismatic:
        assert bounds["force_max_n"] == [500.0] * 6 and bounds["velocity_max_m_s"] == 0.25
        assert bounds["acceleration_max_m_s2"] == 5.0
        starts = [v for k, v in data["problem"]["task"].items() if k.endswith("_start_mm")]
        assert len(starts) == 1
        np.testing.assert_allclose(
            starts[0], 1e3 * stewart_leg_lengths(np.array([0, 0, 0.4]), np.zeros(3)), atol=1e-6
        )
    else:
        assert bounds["torque_max_nm"] == [3.0, 3.0]
    assert data["result"]["energy_unit"] == "J"
