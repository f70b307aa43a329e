"""parapath for 2 and 6 actuated joints and for prismatic actuators, end to end: configs,
the problem, the optimizer, trajectory.csv / result.json, figures and the CLI, with the honest
test doubles of tests/_fake_robots.py (a 2R arm and six point masses on slides)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from scipy.integrate import simpson

import parapath as pp
import parapath.config.loader
import parapath.robots
from _fake_robots import G, SixSliders, TwoLinkArm
from parapath.config import problem_from_config
from parapath.core.errors import ParapathInputError
from parapath.problem import EnergyMeasure, Limits, Task, TrajectoryProblem, energy_unit
from parapath.reporting.figures import time_series_figure
from parapath.reporting.outputs import result_to_dict, trajectory_columns, trajectory_units
from parapath.robots.base import Joint, JointKind, RobotModel
from parapath.verification.physics import run_checks
from test_cli import run_cli, table_rows

FAKES = {"fake2r": TwoLinkArm, "fake6p": SixSliders}


@pytest.fixture
def fakes(monkeypatch):
    """Configs and the CLI build the fakes by kind ("fake2r", "fake6p")."""
    real_model, real_load = parapath.config.loader.robot_model, parapath.robots.load_robot_model

    def model(kind="capaman", overrides=None):
        return FAKES[kind]() if kind in FAKES else real_model(kind, overrides)

    def load(spec=None):
        return FAKES[spec]() if spec in FAKES else real_load(spec)

    monkeypatch.setattr(parapath.config.loader, "robot_model", model)
    monkeypatch.setattr(parapath.robots, "load_robot_model", load)


TWO_R = {
    "robot": {"kind": "fake2r"},
    "task": {"q_start_deg": [30.0, 60.0], "q_end_deg": [80.0, 100.0]},
    "objective": {"weights": [0.5, 0.5], "energy_measure": "absolute"},
    "time": {"guess_s": 1.5, "min_s": 0.5, "max_s": 3.0},
    "limits": {"torque_max_nm": [12.0, 4.0], "torque_min_nm": -12.0, "velocity_max_deg_s": 300},
}
SIX = {
    "robot": {"kind": "fake6p"},
    "task": {
        "position_start_mm": [0.0, 0.0, 400.0],
        "position_end_mm": [10.0, -5.0, 420.0],
        "orientation_start_deg": [0.0, 0.0, 0.0],
        "orientation_end_deg": [5.0, -3.0, 2.0],
    },
    "objective": {"weights": [0.5, 0.5], "energy_measure": "absolute"},
    "time": {"guess_s": 1.0, "min_s": 0.3, "max_s": 2.0},
    "limits": {"force_max_n": 40.0, "force_min_n": -40.0, "velocity_max_mm_s": 400},
}


def _toml(data) -> str:
    lines = []
    for section, values in data.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {json.dumps(v)}" for k, v in values.items()]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("robot", [TwoLinkArm(), SixSliders()], ids=("2R", "6P"))
def test_fakes_are_honest_robots(robot):
    """The doubles pass the physics checks parapath runs on real robots (checks.py
    tolerances) and agree with a MuJoCo model of themselves."""
    assert isinstance(robot, RobotModel)
    for check in run_checks(robot, seed=0):
        assert check.passed, check.row()


def test_two_joint_config_and_limits(fakes):
    problem, _ = problem_from_config(TWO_R)
    assert problem.n_joints == 2 and problem.n_var == 2 * problem.n_free + 1
    np.testing.assert_allclose(problem.task.start, np.radians([30.0, 60.0]), rtol=1e-15)
    np.testing.assert_allclose(problem.limits.torque_max, [12.0, 4.0])
    np.testing.assert_allclose(problem.limits.torque_min, [-12.0, -12.0])
    assert problem.limits.velocity_max == pytest.approx(np.radians(300.0), rel=1e-15)
    assert problem.energy_unit == "J"


def test_prismatic_config_pose_task_and_limits(fakes):
    problem, _ = problem_from_config(SIX)
    robot = problem.robot
    # The pose task went through inverse kinematics with the orientation (Z-Y-X, rad):
    # the platform pose of the end joints is the asked pose (exact affine map: 1e-12).
    pos, ang = robot.platform_pose(problem.task.end)
    np.testing.assert_allclose(pos, [0.010, -0.005, 0.420], atol=1e-12)
    np.testing.assert_allclose(ang, np.radians([5.0, -3.0, 2.0]), atol=1e-12)
    # Forces in N, rates mm/s -> m/s.
    np.testing.assert_allclose(problem.limits.torque_max, np.full(6, 40.0))
    assert problem.limits.velocity_max == pytest.approx(0.4, rel=1e-15)
    assert energy_unit("torque_squared", robot) == "N^2 s"
    assert energy_unit("torque_squared", TwoLinkArm()) == "N^2 m^2 s"


def test_prismatic_joint_task_in_mm(fakes):
    cfg = {**SIX, "task": {"s_start_mm": [420.0] * 6, "s_end_mm": [480.0] * 6}}
    problem, _ = problem_from_config(cfg)
    np.testing.assert_allclose(problem.task.end, np.full(6, 0.48), rtol=1e-15)


BAD = {
    "torque key on prismatic": (
        SIX,
        {"limits": {"torque_max_nm": 5.0}},
        ["limits.torque_max_nm", "prismatic", "limits.force_max_n"],
    ),
    "deg rate on prismatic": (
        SIX,
        {"limits": {"velocity_max_deg_s": 5.0}},
        ["velocity_max_deg_s", "limits.velocity_max_mm_s"],
    ),
    "force key on revolute": (
        TWO_R,
        {"limits": {"force_max_n": 5.0}},
        ["limits.force_max_n", "revolute", "limits.torque_max_nm"],
    ),
    "three torques for two joints": (
        TWO_R,
        {"limits": {"torque_max_nm": [1.0, 2.0, 3.0]}},
        ["torque_max_nm", "a list of 2"],
    ),
    "deg joint keys on prismatic": (
        SIX,
        {"task": {"s_start_deg": [1.0] * 6, "s_end_deg": [1.0] * 6}},
        ["task.s_start_deg", "s_start_mm"],
    ),
    "orientation on a positioning robot": (
        TWO_R,
        {
            "task": {
                "position_start_mm": [300.0, 0.0, 200.0],
                "position_end_mm": [250.0, 0.0, 250.0],
                "orientation_start_deg": [0.0, 0.0, 0.0],
                "orientation_end_deg": [0.0, 10.0, 0.0],
            }
        },
        ["two-link arm", "cannot take an orientation"],
    ),
    "orientation without positions": (
        SIX,
        {
            "task": {
                "s_start_mm": [420.0] * 6,
                "s_end_mm": [480.0] * 6,
                **{"orientation_start_deg": [0.0] * 3, "orientation_end_deg": [0.0] * 3},
            }
        },
        ["orientation", "position_start_mm"],
    ),
    "one orientation": (
        SIX,
        {"task": {**{k: v for k, v in SIX["task"].items() if k != "orientation_end_deg"}}},
        ["orientation_start_deg and orientation_end_deg"],
    ),
    "unreachable pose": (
        SIX,
        {"task": {**SIX["task"], "orientation_end_deg": [40.0, 0.0, 0.0]}},
        ["task.position_end_mm / task.orientation_end_deg", "outside [350, 550] mm"],
    ),
    "end outside the prismatic limits": (
        SIX,
        {"task": {"s_start_mm": [420.0] * 6, "s_end_mm": [420.0] * 5 + [600.0]}},
        ["s6 = 600 mm", "[350, 550] mm"],
    ),
    "holding force above the limit": (
        SIX,
        {"limits": {"force_max_n": 5.0}},
        ["leg 2 needs 8.31053 N to hold the pose", "force_max = 5 N", "holding force"],
    ),
}


@pytest.mark.parametrize(("base", "change", "expected"), BAD.values(), ids=BAD.keys())
def test_bad_generic_configs(fakes, base, change, expected):
    cfg = {**base, **{k: v for k, v in change.items() if k != "limits"}}
    if "limits" in change:
        cfg["limits"] = change["limits"]
    with pytest.raises(ParapathInputError) as info:
        problem_from_config(cfg)
    msg = str(info.value)
    assert "\n" not in msg
    for part in expected:
        assert part in msg, (part, msg)


def _read_csv(path):
    with path.open() as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


@pytest.mark.parametrize(("cfg", "kind"), [(TWO_R, "fake2r"), (SIX, "fake6p")], ids=("2R", "6P"))
def test_optimize_end_to_end(fakes, tmp_path, capsys, cfg, kind):
    """`parapath optimize` on the doubles: feasible, files with the right columns and units,
    and the written efforts do the work the physics says (net work = Delta V)."""
    path = tmp_path / "task.toml"
    path.write_text(_toml(cfg), encoding="utf-8")
    out = tmp_path / "out"
    code, text, err = run_cli(["optimize", path, "--out", out, "--budget", "300"], capsys)
    assert code == 0, text + err
    robot = FAKES[kind]()
    n = len(robot.actuated)
    prismatic = kind == "fake6p"
    # The table names every actuator's peak effort in its unit.
    peaks = {r[0]: r[1] for r in table_rows(text) if r and r[0].startswith("peak effort, ")}
    assert len(peaks) == n
    assert all(v.endswith(" N" if prismatic else " N m") for v in peaks.values())

    header, table = _read_csv(out / "trajectory.csv")
    assert tuple(header) == trajectory_columns(robot) and len(set(header)) == len(header)
    assert len(header) == 1 + 5 * n + len(robot.passive) + 6
    data = json.loads((out / "result.json").read_text())
    units = data["trajectory_csv"]["units"]
    assert list(units) == header
    j = robot.actuated[0].name
    if prismatic:
        assert (units[j], units[f"{j}_dot"], units["tau1"]) == ("m", "m/s", "N")
        assert units["tilt_yaw"] == "rad"  # a passive joint renamed off the pose column
        bounds = data["problem"]["bounds"]
        assert bounds["force_max_n"] == [40.0] * 6 and bounds["velocity_max_m_s"] == 0.4
        assert "torque_max_nm" not in bounds
        task = data["problem"]["task"]
        np.testing.assert_allclose(task["s_start_mm"], np.asarray(task["s_start_m"]) * 1e3)
        assert "control_points_m" in data["result"]
    else:
        assert (units[j], units[f"{j}_ddot"], units["tau2"]) == ("rad", "rad/s^2", "N m")
        assert data["problem"]["bounds"]["torque_max_nm"] == [12.0, 4.0]
        assert "control_points_rad" in data["result"]

    col = {c: i for i, c in enumerate(header)}
    q = table[:, [col[jn.name] for jn in robot.actuated]]
    qd = table[:, [col[f"{jn.name}_dot"] for jn in robot.actuated]]
    tau = table[:, [col[f"tau{k}"] for k in range(1, n + 1)]]
    t = table[:, 0]
    # The efforts are the robot's inverse dynamics of the written states (17 digits: 1e-9
    # relative covers the re-evaluation's rounding).
    qdd = table[:, [col[f"{jn.name}_ddot"] for jn in robot.actuated]]
    ref = robot.motion(q.T, qd.T, qdd.T).tau.T
    np.testing.assert_allclose(tau, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())
    # Rest to rest: net work = Delta V (Simpson on the 1 kHz samples: error ~ h^4, below
    # 1e-6 of the absolute work for these smooth quartic splines).
    work = simpson((tau * qd).sum(axis=1), x=t)
    dv = robot.mechanical_energy(q[-1], 0 * qd[-1]) - robot.mechanical_energy(q[0], 0 * qd[0])
    scale = simpson(np.abs(tau * qd).sum(axis=1), x=t)
    assert abs(work - dv) < 1e-6 * scale
    if prismatic:  # tau_i = m_i (q_ddot_i + g u_iz): the closed form of the double, 1e-9 N
        np.testing.assert_allclose(
            tau, robot.masses * (qdd + G * robot.directions[:, 2]), atol=1e-9
        )


def test_torques_and_verify_cli_for_prismatic(fakes, capsys):
    robot = SixSliders()
    code, out, err = run_cli(
        [
            "torques",
            "--robot",
            "fake6p",
            "--time",
            "1",
            "--start",
            *["420"] * 6,
            "--end",
            *["480"] * 6,
        ],
        capsys,
    )
    assert code == 0, out + err
    assert "peak |force| [N]" in out and "N m" not in out
    rows = table_rows(out)
    energies = {
        r[0]: " ".join(r[2:]) for r in rows if r and r[0] in {m.value for m in EnergyMeasure}
    }
    assert energies["torque_squared"] == "N^2 s" and energies["absolute"] == "J"
    # No drive data for this robot: the electrical rows are left out, and the output says so.
    assert "electrical" not in energies and "no drive data" in out
    # Peak force of leg 1 against the closed form: guess polynomial 3u^2 - 2u^3 over 60 mm
    # in 1 s has peak |q_ddot| = 6 * 0.06 m/s^2 at the ends, where the gravity term adds.
    peaks = {r[0]: float(r[1]) for r in rows if r and r[0].startswith("leg ")}
    m, uz = robot.masses, robot.directions[:, 2]
    expected = np.maximum(np.abs(m * (0.36 + G * uz)), np.abs(m * (-0.36 + G * uz)))
    np.testing.assert_allclose([peaks[f"leg {k}"] for k in range(1, 7)], expected, atol=6e-6)

    code, out, err = run_cli(["torques", "--robot", "fake6p", "--start", "420"], capsys)
    assert code == 2 and "takes 6 values" in err and "s1 [mm]" in err

    code, out, err = run_cli(["verify", "--robot", "fake6p"], capsys)
    assert code == 0, out + err
    assert "FAIL" not in out and out.count("PASS") == 4


def test_time_series_figure_units_per_joint_kind():
    t = np.linspace(0.0, 1.0, 11)
    six = SixSliders().actuated
    y = np.tile(np.linspace(0.4, 0.5, 11)[:, None], (1, 6))
    fig = time_series_figure(t, y, t, y, quantity="angle", title="legs", joints=six)
    (ax,) = fig.axes
    assert ax.get_ylabel() == "joint position [mm]"
    assert len(ax.lines) == 12  # guess and optimum per leg
    np.testing.assert_allclose(ax.lines[1].get_ydata(), y[:, 0] * 1e3)  # m -> mm, exact
    assert ax.get_legend().get_texts()[0].get_text() == "leg 1 guess"
    fig = time_series_figure(t, y, t, y, quantity="torque", title="legs", joints=six)
    assert fig.axes[0].get_ylabel() == "actuator force [N]"
    mixed = (*TwoLinkArm().actuated, Joint("s", JointKind.PRISMATIC, 0.0, 1.0, "slide"))
    fig = time_series_figure(
        t, y[:, :3], t, y[:, :3], quantity="velocity", title="m", joints=mixed
    )
    assert [a.get_ylabel() for a in fig.axes] == [
        "crank angular velocity [deg/s]",
        "joint velocity [mm/s]",
    ]
    with pytest.raises(ValueError, match=r"\(11, 6\)"):
        time_series_figure(t, y[:, :3], t, y, quantity="angle", title="x", joints=six)


def test_problem_and_result_for_two_joints():
    """The Python API without configs: a 2-joint problem, its result record."""
    robot = TwoLinkArm()
    problem = TrajectoryProblem(
        robot=robot,
        task=Task(np.radians([30.0, 60.0]), np.radians([80.0, 100.0])),
        energy_measure="torque_squared",
        limits=Limits(time_min=0.5, time_max=3.0, torque_max=np.array([12.0, 4.0])),
        time_guess=1.5,
    )
    res = pp.minimize(problem, "slsqp", budget=40)
    assert res.x.shape == (problem.n_var,) and np.isfinite(res.f)
    data = result_to_dict(res)
    assert data["result"]["energy_unit"] == "N^2 m^2 s"
    assert data["problem"]["task"]["q_start_deg"] == pytest.approx([30.0, 60.0], rel=1e-14)
    assert trajectory_units(robot)["tau1"] == "N m"
    assert problem.evaluate(res.x).peak_torque.shape == (1, 2)


def test_optimize_report_for_prismatic(fakes, tmp_path, capsys):
    """`--report`: report.html and its figures, in mm, mm/s and N for the six sliders."""
    path = tmp_path / "task.toml"
    path.write_text(_toml(SIX), encoding="utf-8")
    out = tmp_path / "out"
    code, text, err = run_cli(
        ["optimize", path, "--out", out, "--budget", "60", "--report"], capsys
    )
    assert code == 0, text + err
    names = {p.name for p in out.iterdir()}
    assert {"report.html", "joints.png", "velocities.png", "efforts.png"} <= names
    for png in ("joints.png", "velocities.png", "efforts.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    html = (out / "report.html").read_text()
    # Leg 1's start in mm (inverse kinematics of the start pose) and forces in N.
    start_mm = SixSliders().inverse_kinematics(np.array([0.0, 0.0, 0.4]))[0] * 1e3
    assert f"{start_mm:.4g} mm" in html and " mm/s<" in html
    assert "six sliders" in html and " N<" in html and "N m" not in html
    assert "report.html" in text
