"""The drive model (parapath.actuators): limits of the ideal drive, the energy breakdown, a
hand-computed joint, the motor limits as constraints, configs and bad input."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest

from parapath.actuators import (
    BREAKDOWN_TERMS,
    ActuatorSet,
    Regeneration,
    actuators_from_config,
    robot_actuators,
    shipped_actuator_config,
)
from parapath.cli import main
from parapath.config import paper_problem, problem_from_config
from parapath.core.errors import ParapathInputError
from parapath.problem import EnergyMeasure, TrajectoryProblem
from parapath.problem.dynamics import dynamics
from parapath.problem.energy import joint_power, sampled_energy
from parapath.robots.base import Joint, JointKind
from parapath.trajectory.quadrature import drive_integral

MODES = tuple(Regeneration)


def capaman(measure: str = "electrical", **robot_actuators_over) -> TrajectoryProblem:
    """The paper's move with the shipped CaPaMan drives (config route)."""
    cfg: dict = {"objective": {"energy_measure": measure, "actuators": True}}
    if robot_actuators_over:
        cfg["robot"] = {"actuators": robot_actuators_over}
    return problem_from_config(cfg)[0]


def designs(prob: TrajectoryProblem, n: int, seed: int) -> np.ndarray:
    """Designs near the guess (free points + N(0, 0.05) rad), T ~ U[1, 3] s, clipped."""
    rng = np.random.default_rng(seed)
    x = np.tile(prob.x_guess, (n, 1))
    x[:, :-1] += rng.normal(0.0, 0.05, (n, prob.n_var - 1))
    x[:, -1] = rng.uniform(1.0, 3.0, n)
    return np.clip(x, prob.lower, prob.upper)


def with_drives(prob: TrajectoryProblem, drives: ActuatorSet, measure="electrical"):
    return dataclasses.replace(prob, actuators=drives, energy_measure=EnergyMeasure(measure))


# ------------------------------------------------------------------- ideal drive limit


@pytest.mark.parametrize(
    ("mode", "mechanical"), [("none", "positive"), ("full", "net")], ids=["none", "full"]
)
def test_ideal_drive_is_mechanical_work(mode, mechanical):
    """R = 0, no friction, J_m = 0, ratio 1, efficiency 1 (and regeneration efficiency 1):
    the drawn energy is the positive (none) or net (full) crank work (issue 13)."""
    mech = paper_problem((0.8, 0.2), mechanical)
    elec = with_drives(mech, ActuatorSet.ideal(3, mode))
    x = designs(mech, 12, seed=13)
    e_e = elec.evaluate(x).energy
    # The identity itself: the drive rule (Simpson, graded windows) applied to the crank
    # power gives the drawn energy to rounding, 1e-9 relative (issue 13's tolerance).
    d = dynamics(mech, x, mech.n_samples, singularity=False, extra=False, path=False)
    tau = d["tau"]

    def crank(t, qd, _qdd):
        p = t * qd
        return (np.maximum(p, 0.0) if mode == "none" else p).sum(axis=0)

    kinks = elec.actuators.kink_values  # the same windows as the drive energy
    e_rule = drive_integral(crank, tau, d["q_dot"], d["q_ddot"], x[:, -1], kinks)
    np.testing.assert_allclose(e_e, e_rule, rtol=1e-9, atol=1e-12)
    # Against the converged mechanical measure: plain Simpson on a grid 64x finer, whose own
    # error is O(h^2) at the kinks of max(p, 0) (1.1e-4 at N = 101, so ~3e-8 there; the 256x
    # grid moves it by < 2e-8). The drive rule on N = 101 resolves those kinks (issue 28):
    # measured <= 2.5e-7 (none) and 3.9e-7 (full: Simpson's h^4); 1e-6 allowed, the issue's
    # dense target. (The mechanical measure's own N = 101 value is 1.1e-4 off for none.)
    fine = (mech.n_samples - 1) * 64 + 1
    d = dynamics(mech, x, fine, singularity=False, extra=False, path=False)
    power, tau_f, _ = joint_power(d)
    e_ref = sampled_energy(mech.energy_measure, power, tau_f, x[:, -1])
    np.testing.assert_allclose(e_e, e_ref, rtol=1e-6, atol=1e-12)


def test_ideal_bus_lies_between_full_and_none():
    # max(sum p, 0) is between sum p and sum max(p, 0) at every instant (and sum p < 0
    # happens on this move: the net and positive works differ).
    base = paper_problem((0.8, 0.2), "positive")
    x = designs(base, 8, seed=5)
    e = {m: with_drives(base, ActuatorSet.ideal(3, m)).evaluate(x).energy for m in MODES}
    assert np.all(e["full"] <= e["bus"] + 1e-12) and np.all(e["bus"] <= e["none"] + 1e-12)
    assert np.any(e["full"] < e["none"] - 1e-6)


# ------------------------------------------------------------------- breakdown


@pytest.mark.parametrize("kind", ["capaman", "delta"])
@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.value)
def test_breakdown_sums_to_total(kind, mode):
    prob = problem_from_config(
        {
            "robot": {"kind": kind, "actuators": {"regeneration": mode.value}},
            "objective": {"energy_measure": "electrical"},
        }
    )[0]
    b = prob.energy_breakdown(prob.x_guess)
    total = sum(b[k] for k in BREAKDOWN_TERMS)
    # The terms are integrals of an exact split of the drawn power: rounding only (1e-12).
    assert total == pytest.approx(b["electrical"], rel=1e-12, abs=1e-14)
    # The same energy as the objective (scipy's Simpson against the problem's weights).
    assert b["electrical"] == pytest.approx(prob.energy_guess, rel=1e-12)
    # Rest to rest: the rotors end as they start (Simpson on the guess: < 1e-9 J measured
    # ~1e-16); losses are >= 0 and the mechanical work is the net crank work.
    assert abs(b["rotor_kinetic"]) < 1e-9
    for k in ("gearbox_loss", "friction", "copper_loss", "braking_loss", "regenerated"):
        assert b[k] >= -1e-15, k
    # The crank work and the drive terms by the same rule: equal to rounding (1e-12).
    assert b["mechanical_work"] == pytest.approx(b["mechanical_net"], rel=1e-12, abs=1e-14)
    assert b["recovered"] == pytest.approx(b["regenerated"] - b["braking_loss"], abs=1e-15)
    if mode is Regeneration.NONE:
        assert b["recovered"] == pytest.approx(0.0, abs=1e-15)


def test_regeneration_modes_order():
    # Recovering braking power can only lower the drawn energy: full <= bus <= none.
    e = {m: capaman(regeneration=m.value).energy_guess for m in MODES}
    assert e[Regeneration.FULL] <= e[Regeneration.BUS] <= e[Regeneration.NONE]


# ------------------------------------------------------------------- hand-computed joint


def one_joint(**kw) -> ActuatorSet:
    base = {
        "ratio": 10.0,
        "efficiency": 0.8,
        "rotor_inertia": 0.0,
        "torque_constant": 0.1,
        "resistance": 2.0,
        "viscous": 0.001,
        "coulomb": 0.01,
        "torque_max": math.inf,
        "current_max": math.inf,
        "speed_max": math.inf,
        "coulomb_speed": 0.0,  # exact sign(omega) and power-flow switch
    }
    base.update(kw)
    return ActuatorSet(**base)


def constant(value: float, n: int = 5) -> np.ndarray:
    return np.full((1, 1, n), value)


def test_hand_computed_driving_joint():
    """tau = 2 N m at q_dot = 1 rad/s for 1 s, ratio 10, eta 0.8, k_t 0.1 N m/A, R 2 ohm,
    b 1e-3 N m s/rad, tau_c 0.01 N m. By hand: omega = 10 rad/s, tau_g = 2 / (10 x 0.8)
    = 0.25 N m, tau_m = 0.25 + 0.01 + 0.01 = 0.27 N m, i = 2.7 A, p_e = 0.27 x 10 + 2 x 2.7^2
    = 2.7 + 14.58 = 17.28 W; over 1 s: 17.28 J (copper 14.58, friction 0.2, gearbox 0.5)."""
    drives = one_joint()
    tau, qd, qdd = constant(2.0), constant(1.0), constant(0.0)
    m = drives.motor_states(tau, qd, qdd)
    assert m["motor_speed"][0, 0, 0] == pytest.approx(10.0, rel=1e-15)
    assert m["motor_torque"][0, 0, 0] == pytest.approx(0.27, rel=1e-14)
    assert m["motor_current"][0, 0, 0] == pytest.approx(2.7, rel=1e-14)
    b = drives.breakdown(tau, qd, qdd, np.array([1.0]))
    # Constant integrands: Simpson is exact, rounding only (1e-13 relative).
    expected = {
        "electrical": 17.28,
        "copper_loss": 14.58,
        "friction": 0.2,
        "gearbox_loss": 0.5,
        "mechanical_work": 2.0,
    }
    for key, value in expected.items():
        assert b[key][0] == pytest.approx(value, rel=1e-13), key


@pytest.mark.parametrize(("mode", "expected"), [("none", 0.0), ("bus", 0.0), ("full", -1.0836)])
def test_hand_computed_braking_joint(mode, expected):
    """Back-driven: tau = -2 N m at q_dot = 1 rad/s, R = 0.1 ohm. tau_g = -2 x 0.8 / 10 =
    -0.16 N m, tau_m = -0.16 + 0.01 + 0.01 = -0.14 N m, i = -1.4 A, p_e = -1.4 + 0.1 x 1.96
    = -1.204 W: none and bus (one drive: a negative total) draw 0, full gets back
    0.9 x 1.204 = 1.0836 W; over 1 s."""
    drives = dataclasses.replace(
        one_joint(resistance=0.1), regeneration=mode, regeneration_efficiency=0.9
    )
    b = drives.breakdown(constant(-2.0), constant(1.0), constant(0.0), np.array([1.0]))
    assert b["electrical"][0] == pytest.approx(expected, rel=1e-13, abs=1e-15)
    assert b["regenerated"][0] == pytest.approx(1.204, rel=1e-13)


def test_rotor_inertia_reflects_with_ratio_squared():
    """q_dot = t, q_ddot = 1 over 1 s, no load, no losses: the drive supplies the rotor's
    kinetic energy 1/2 J_m (r q_dot)^2 = 1/2 x 1e-3 x 10^2 = 0.05 J, and the motor torque
    J_m r q_ddot = 0.01 N m is the joint torque r^2 J_m q_ddot = 0.1 N m divided by r."""
    drives = one_joint(efficiency=1.0, resistance=0.0, viscous=0.0, coulomb=0.0)
    drives = dataclasses.replace(drives, rotor_inertia=np.array([1e-3]))
    t = np.linspace(0.0, 1.0, 5)[None, None, :]
    b = drives.breakdown(np.zeros_like(t), t, np.ones_like(t), np.array([1.0]))
    # Linear integrand: Simpson exact up to rounding.
    assert b["electrical"][0] == pytest.approx(0.05, rel=1e-13)
    assert b["rotor_kinetic"][0] == pytest.approx(0.05, rel=1e-13)
    tau_m = drives.motor_states(np.zeros_like(t), t, np.ones_like(t))["motor_torque"]
    np.testing.assert_allclose(tau_m * 10.0, 0.1, rtol=1e-14)


# ------------------------------------------------------------------- smoothing


def test_smoothed_energy_converges_and_is_smooth():
    """The smoothed drawn energy (gradient methods) tends to the exact one, and central
    differences in T at two steps agree (no kink: the switch functions are smoothed)."""
    prob = capaman(regeneration="bus")
    x = designs(prob, 4, seed=7)
    exact = prob.evaluate(x).energy
    for s, tol in ((1e-3, 2e-3), (1e-6, 1e-6)):
        smooth = prob.evaluate(x, smoothing=s).energy
        # Bias of the order of the smoothing (measured 5.0e-4 / 5.5e-8 relative).
        np.testing.assert_allclose(smooth, exact, rtol=tol)

    def energy(T: float) -> float:
        z = x[:1].copy()
        z[0, -1] = T
        return float(prob.evaluate(z, smoothing=1e-2).energy[0])

    T0 = float(x[0, -1])
    d1 = (energy(T0 + 1e-3) - energy(T0 - 1e-3)) / 2e-3
    d2 = (energy(T0 + 1e-4) - energy(T0 - 1e-4)) / 2e-4
    # O(h^2) truncation of a smooth function: the two agree to well within 1e-3 relative.
    assert d1 == pytest.approx(d2, rel=1e-3)


# ------------------------------------------------------------------- motor limits


def test_motor_limits_are_constraint_groups():
    prob = capaman()
    assert prob.constraint_names[-3:] == ("motor_torque", "motor_current", "motor_speed")
    ev = prob.evaluate(prob.x_guess)
    assert ev.cv[0] == 0.0
    b = prob.energy_breakdown(prob.x_guess)
    peak = max(b["peak_motor_torque_nm"])
    # A limit between the holding torques (0.0194 N m at most, crank 2 at the start) and the
    # guess's peak motor torque (0.0285 N m) is broken, by peak - limit (grid values).
    limit = 0.024
    tight = with_drives(prob, dataclasses.replace(prob.actuators, torque_max=np.full(3, limit)))
    v = tight.evaluate(tight.x_guess).violations(0)
    assert v["motor_torque"] == pytest.approx(peak - limit, rel=1e-9)
    # ... and the continuous-time check holds it like the other limits (its peak is the grid
    # peak or above it: ratio >= peak / limit = 1.19).
    dense = tight.dense_check(tight.x_guess)
    assert dense.limits["motor_torque_max"].ratio >= peak / limit - 1e-12
    assert prob.dense_check(prob.x_guess).limits["motor_speed_max"].ratio < 1.0


def test_speed_limit_in_rpm():
    prob = capaman(speed_max_rpm=60.0)  # 1 rev/s = 2 pi rad/s at the motor
    assert prob.actuators.speed_max == pytest.approx(np.full(3, 2 * np.pi), rel=1e-15)
    assert prob.evaluate(prob.x_guess).violations()["motor_speed"] > 0.0


# ------------------------------------------------------------------- configs


def test_shipped_sections_have_provenance():
    for kind in ("capaman", "delta"):
        sec = shipped_actuator_config(kind)
        assert {"motor", "gearbox", "source", "ratio", "torque_constant_nm_a"} <= set(sec)


def test_config_overrides_and_default_activation():
    # Mechanical measures leave the drive model off (earlier results unchanged) ...
    assert paper_problem((0.8, 0.2), "absolute").actuators is None
    # ... the electrical ones switch it on, and [robot.actuators] overrides key by key.
    prob = capaman(regeneration="full", ratio=[10, 12, 14])
    assert prob.actuators.regeneration is Regeneration.FULL
    np.testing.assert_array_equal(prob.actuators.ratio, [10.0, 12.0, 14.0])
    assert prob.actuators.torque_constant[0] == pytest.approx(0.036, rel=1e-15)


def test_robot_file_section(tmp_path):
    robot = tmp_path / "robot.toml"
    robot.write_text("[actuators]\nratio = 20.0\nresistance_ohm = 1.5\n")
    cfg = {
        "objective": {"energy_measure": "electrical"},
        "robot": {"file": str(robot)},
    }
    prob = problem_from_config(cfg)[0]
    np.testing.assert_array_equal(prob.actuators.ratio, 20.0)
    np.testing.assert_array_equal(prob.actuators.resistance, 1.5)


def test_ball_screw_lead():
    joints = [Joint(f"s{i}", JointKind.PRISMATIC, -0.1, 0.1) for i in range(2)]
    drives = actuators_from_config({"lead_mm": 5.0, "torque_constant_nm_a": 0.1}, joints)
    # 2 pi rad per 5 mm of travel.
    np.testing.assert_allclose(drives.ratio, 2 * np.pi / 5e-3, rtol=1e-15)
    with pytest.raises(ParapathInputError, match=r"prismatic.*lead_mm"):
        actuators_from_config({"ratio": 10.0, "torque_constant_nm_a": 0.1}, joints)


# ------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("over", "pattern"),
    [
        ({"resistance_ohm": -1.0}, r"resistance_ohm = -1\.0 ohm .*>= 0"),
        ({"regeneration": "battery"}, r"regeneration = 'battery' .*none, bus, full"),
        ({"gear_efficiency": 1.2}, r"gear_efficiency .*\(0, 1\]"),
        ({"torque_constant_nm_a": 0.0}, r"torque_constant_nm_a = 0\.0 .*> 0"),
        ({"ratio": [1.0, 2.0]}, r"ratio .*list of 3 numbers"),
        ({"regeneration_efficiency": 2}, r"regeneration_efficiency = 2 .*\[0, 1\]"),
        ({"inertia": 1.0}, r"unknown actuators key 'inertia'"),
    ],
)
def test_bad_actuator_values(over, pattern):
    with pytest.raises(ParapathInputError, match=pattern):
        capaman(**over)


def test_electrical_measure_needs_drives():
    with pytest.raises(ParapathInputError, match="needs the drive model"):
        TrajectoryProblem(energy_measure="electrical")
    with pytest.raises(ParapathInputError, match="3 actuated joints"):
        TrajectoryProblem(actuators=ActuatorSet.ideal(2))


def test_overrides_without_drive_model_refused():
    with pytest.raises(ParapathInputError, match="drive model is off"):
        problem_from_config({"robot": {"actuators": {"regeneration": "bus"}}})


def test_cli_bad_mode_is_one_line(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(
        '[objective]\nenergy_measure = "electrical"\n[robot.actuators]\nregeneration = "grid"\n'
    )
    code = main(["optimize", str(cfg), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert re.search(r"regeneration = 'grid' is not known; use one of: none, bus, full", err)
    assert not (tmp_path / "out").exists()  # no partial output


def test_robot_actuators_of_a_model():
    from parapath.robots import robot_model

    drives = robot_actuators(robot_model("delta"))
    assert drives.n_joints == 3 and drives.description["motor"].startswith("Beckhoff")


def test_holding_beyond_motor_limit_refused():
    # CaPaMan's cranks hold the start pose with up to 0.228 N m (0.0194 N m at the motors
    # through 12:1): a 1 mN m motor cannot hold it, and the refusal names the limit.
    with pytest.raises(ParapathInputError, match=r"to hold the pose at the start.*limit 0\.001"):
        capaman(torque_max_nm=0.001)
