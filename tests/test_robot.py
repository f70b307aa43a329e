"""Tests for robots.capaman.model (the robot model as data, TOML config files, input checks).

Expected values: Table 1 of the paper (geometry), the comments of robots/capaman/data/capaman.toml
(mass estimates), and hand computations written beside each assertion.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from parapath.core.errors import ParapathInputError
from parapath.robots.capaman.model import (
    BODY_NAMES,
    Geometry,
    MassModel,
    RigidBody,
    Robot,
    default_robot,
    load_robot,
    robot_from_config,
    robot_to_config,
)


# ----------------------------------------------------------------------------------------------
# Defaults
# ----------------------------------------------------------------------------------------------
def test_default_geometry_is_table_1_in_si():
    geo = default_robot().geometry
    # Table 1 (mm, deg) converted to SI; 1e-15 absolute covers the mm -> m multiplication.
    expected = {
        "frame_link": 0.200,
        "coupler": 0.200,
        "crank": 0.080,
        "follower": 0.080,
        "bar": 0.100,
        "platform_radius": 0.1095,
        "base_radius": 0.1095,
        "azimuth_offset": 0.0,
        "alpha_min": math.radians(45.0),
        "alpha_max": math.radians(135.0),
        "stroke_min": -0.050,
        "stroke_max": 0.050,
    }
    for name, value in expected.items():
        assert getattr(geo, name) == pytest.approx(value, abs=1e-15), name
    assert geo.alpha_limits == (geo.alpha_min, geo.alpha_max)
    assert geo.stroke_limits == (geo.stroke_min, geo.stroke_max)
    # The shipped file and the dataclass defaults describe the same prototype (exact).
    assert geo == Geometry()


def test_default_frames_and_gravity():
    robot = default_robot()
    geo = robot.geometry
    # Azimuths 0, 120, 240 deg; (r_k, t_k, z) right-handed (1e-15).
    np.testing.assert_allclose(geo.azimuths, np.radians([0.0, 120.0, 240.0]), atol=1e-15)
    ez = np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(
        np.cross(geo.radial, geo.tangential), np.tile(ez, (3, 1)), atol=1e-15
    )
    np.testing.assert_allclose(geo.radial.sum(axis=0), 0.0, atol=1e-15)
    np.testing.assert_allclose(geo.tangential.sum(axis=0), 0.0, atol=1e-15)
    np.testing.assert_allclose(geo.platform_points, 0.1095 * geo.radial, atol=1e-15)
    # Standard gravity along -z (capaman.toml, ISO 80000-3), exact.
    np.testing.assert_array_equal(robot.gravity, [0.0, 0.0, -9.80665])


def test_default_masses_are_the_documented_estimates():
    m = default_robot().masses
    # Values typed from robots/capaman/data/capaman.toml (mm -> m for the centres of mass).
    assert m.platform.mass == 0.4205
    assert m.crank.mass == 0.0432 and m.follower.mass == 0.0432
    assert m.coupler.mass == 0.1728
    assert m.bar.mass == 0.0963
    assert m.payload.mass == 0.0
    np.testing.assert_allclose(m.crank.com, [0.040, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(m.bar.com, [0.0, 0.0, 0.0298], atol=1e-15)
    np.testing.assert_array_equal(np.diag(m.platform.inertia), [6.337e-4, 6.337e-4, 1.2605e-3])
    # Provenance check of the platform estimate: aluminium triangle of side sqrt(3) r_p,
    # 10 mm thick, rho = 2700 kg/m^3 -> 0.4205 kg (to the 4 digits given, 1e-4 kg).
    side = math.sqrt(3.0) * 0.1095
    assert 2700.0 * (math.sqrt(3.0) / 4.0 * side**2) * 0.010 == pytest.approx(0.4205, abs=1e-4)
    # Crank: 80 x 20 x 10 mm aluminium -> 0.0432 kg (exact to the digits given).
    assert math.isclose(2700.0 * 0.080 * 0.020 * 0.010, 0.0432, rel_tol=1e-12)


# ----------------------------------------------------------------------------------------------
# User files
# ----------------------------------------------------------------------------------------------
def test_load_none_is_default():
    assert load_robot(None) == default_robot()


def test_user_toml_overrides_only_given_keys(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text(
        "[geometry]\ncrank_mm = 90.0\nfollower_mm = 90.0\n\n[platform]\nmass_kg = 1.25\n",
        encoding="utf-8",
    )
    robot = load_robot(path)
    ref = default_robot()
    assert robot.geometry.crank == pytest.approx(0.090, abs=1e-15)
    assert robot.geometry.follower == pytest.approx(0.090, abs=1e-15)
    assert robot.masses.platform.mass == 1.25
    got, want = robot_to_config(robot), robot_to_config(ref)
    got["geometry"].pop("crank_mm")
    got["geometry"].pop("follower_mm")
    want["geometry"].pop("crank_mm")
    want["geometry"].pop("follower_mm")
    got["platform"].pop("mass_kg")
    want["platform"].pop("mass_kg")
    assert got == want  # everything else exactly the default


def test_user_toml_under_robot_table(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text(
        "[robot.payload]\nmass_kg = 0.5\ncom_mm = [0.0, 0.0, 20.0]\n\n"
        "[robot.gravity]\nvector_m_s2 = [0.0, 0.0, -9.81]\n",
        encoding="utf-8",
    )
    robot = load_robot(str(path))  # str paths work too
    ref = default_robot()
    assert robot.masses.payload.mass == 0.5
    np.testing.assert_allclose(robot.masses.payload.com, [0.0, 0.0, 0.020], atol=1e-15)
    np.testing.assert_array_equal(robot.gravity, [0.0, 0.0, -9.81])
    assert robot.geometry == ref.geometry
    for name in ("platform", "crank", "follower", "coupler", "bar"):
        assert getattr(robot.masses, name) == getattr(ref.masses, name), name


def test_empty_user_toml_is_default(tmp_path):
    path = tmp_path / "empty.toml"
    path.write_text("# nothing to override\n", encoding="utf-8")
    assert load_robot(path) == default_robot()


def test_robot_to_config_round_trip():
    robot = default_robot()
    config = robot_to_config(robot)
    assert set(config) == {"geometry", "gravity", *BODY_NAMES}
    assert config["geometry"]["crank_mm"] == pytest.approx(80.0, abs=1e-12)
    assert config["geometry"]["alpha_max_deg"] == pytest.approx(135.0, abs=1e-12)
    assert robot_from_config(config) == robot  # exact equality of every number
    # A modified robot round-trips as well.
    custom = robot_from_config(
        {
            "geometry": {"azimuth_offset_deg": 30.0, "stroke_min_mm": -40.0},
            "payload": {
                "mass_kg": 0.3,
                "com_mm": [1.0, 2.0, 3.0],
                "inertia_kg_m2": [2e-4, 1e-5, 0.0, 1e-5, 2e-4, 0.0, 0.0, 0.0, 3e-4],
            },
            "gravity": {"vector_m_s2": [0.5, 0.0, -9.8]},
        }
    )
    back = robot_from_config(robot_to_config(custom))
    # SI -> mm -> SI can move a value by 1 ulp (x * 1e3 * 1e-3 != x for some x): rel 1e-15.
    for name in ("azimuth_offset", "stroke_min"):
        assert getattr(back.geometry, name) == pytest.approx(
            getattr(custom.geometry, name), rel=1e-15, abs=1e-18
        )
    np.testing.assert_allclose(back.masses.payload.com, custom.masses.payload.com, rtol=1e-15)
    np.testing.assert_array_equal(back.masses.payload.inertia, custom.masses.payload.inertia)
    np.testing.assert_array_equal(back.gravity, custom.gravity)


def test_with_masses_and_scaled():
    robot = default_robot()
    doubled = robot.masses.scaled(2.0)
    for name in BODY_NAMES:
        a, b = getattr(robot.masses, name), getattr(doubled, name)
        assert b.mass == 2.0 * a.mass  # exact: multiplication by 2
        np.testing.assert_array_equal(b.inertia, 2.0 * a.inertia)
        np.testing.assert_array_equal(b.com, a.com)
    other = robot.with_masses(doubled)
    assert other.geometry == robot.geometry and other.masses == doubled
    assert other != robot


# ----------------------------------------------------------------------------------------------
# Bad input: each class raises ParapathInputError naming the key or value
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("config", "pattern"),
    [
        # unknown keys
        ({"geometry": {"crank_length_mm": 80.0}}, r"unknown robot config key 'geometry\."),
        ({"motor": {"mass_kg": 1.0}}, r"unknown robot config key 'motor'"),
        ({"platform": {"density": 2700.0}}, r"'platform\.density'"),
        # wrong types
        ({"geometry": {"crank_mm": "80"}}, r"geometry\.crank_mm = '80' must be a number"),
        ({"geometry": {"bar_mm": True}}, r"geometry\.bar_mm = True must be a number"),
        ({"geometry": {"bar_mm": {"value": 1.0}}}, r"geometry\.bar_mm .* must be a number"),
        ({"platform": {"mass_kg": "heavy"}}, r"platform\.mass_kg = 'heavy' must be a number"),
        ({"platform": 3.0}, r"robot config 'platform' must be a table"),
        ({"platform": {"com_mm": [1.0, 2.0]}}, r"platform\.com"),
        ({"crank": {"inertia_kg_m2": [1.0, 2.0, 3.0]}}, r"crank\.inertia"),
        ({"gravity": {"vector_m_s2": [0.0, -9.8]}}, r"gravity"),
        # negative or zero lengths
        ({"geometry": {"bar_mm": -100.0}}, r"bar = -0\.1 is not allowed"),
        ({"geometry": {"platform_radius_mm": 0.0}}, r"platform_radius = 0\.0 is not allowed"),
        ({"geometry": {"crank_mm": -80.0, "follower_mm": -80.0}}, r"crank = -0\.08"),
        ({"geometry": {"base_radius_mm": float("nan")}}, r"base_radius = nan"),
        # parallelogram conditions
        ({"geometry": {"coupler_mm": 190.0}}, r"frame_link = 0\.2 m and coupler = 0\.19 m"),
        ({"geometry": {"follower_mm": 70.0}}, r"crank = 0\.08 m and follower = 0\.07 m"),
        # ranges
        ({"geometry": {"alpha_min_deg": 135.0}}, r"crank-angle range \[135, 135\] deg"),
        ({"geometry": {"alpha_min_deg": 140.0}}, r"crank-angle range \[140, 135\] deg"),
        ({"geometry": {"alpha_max_deg": 190.0}}, r"crank-angle range \[45, 190\] deg"),
        ({"geometry": {"stroke_min_mm": 50.0}}, r"stroke range \[50, 50\] mm"),
        ({"geometry": {"azimuth_offset_deg": float("inf")}}, r"azimuth_offset = inf"),
        # inertia: non-symmetric, non-physical, indefinite
        (
            {"platform": {"inertia_kg_m2": [1e-3, 2e-4, 0, 0, 1e-3, 0, 0, 0, 2e-3]}},
            r"platform\.inertia = .* must be symmetric",
        ),
        (
            {"bar": {"inertia_kg_m2": [1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 3e-4]}},
            r"bar\.inertia principal moments .* violate I1 \+ I2 >= I3",
        ),
        (
            {"coupler": {"inertia_kg_m2": [-1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 1e-4]}},
            r"coupler\.inertia has eigenvalue -0\.0001 < 0",
        ),
        # masses
        ({"platform": {"mass_kg": -0.1}}, r"platform\.mass = -0\.1 kg is not allowed"),
        ({"payload": {"mass_kg": float("inf")}}, r"payload\.mass = inf kg"),
    ],
)
def test_bad_config_raises_with_key(config, pattern):
    with pytest.raises(ParapathInputError, match=pattern):
        robot_from_config(config)


@pytest.mark.parametrize(
    "config",
    [
        {"platform": {"com_mm": "centre"}},
        {"platform": {"inertia_kg_m2": "diag"}},
        {"gravity": {"vector_m_s2": "down"}},
    ],
)
def test_non_numeric_vectors_raise_parapath_error(config):
    with pytest.raises(ParapathInputError):
        robot_from_config(config)


def test_bad_values_in_a_file_name_the_key(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[geometry]\ncoupler_mm = 150.0\n", encoding="utf-8")
    with pytest.raises(ParapathInputError, match=r"coupler = 0\.15 m"):
        load_robot(path)
    path.write_text("[robot.geometry]\nunknown_mm = 1.0\n", encoding="utf-8")
    with pytest.raises(ParapathInputError, match=r"geometry\.unknown_mm"):
        load_robot(path)


def test_missing_file(tmp_path):
    path = tmp_path / "nope.toml"
    with pytest.raises(ParapathInputError, match="does not exist") as info:
        load_robot(path)
    assert "nope.toml" in str(info.value)


def test_bad_toml(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[geometry\ncrank_mm = = 80\n", encoding="utf-8")
    with pytest.raises(ParapathInputError, match="is not valid TOML") as info:
        load_robot(path)
    assert "broken.toml" in str(info.value)


def test_error_is_a_value_error():
    assert issubclass(ParapathInputError, ValueError)


def test_direct_constructors_validate():
    with pytest.raises(ParapathInputError, match=r"frame_link = 0\.2 m and coupler = 0\.3 m"):
        Geometry(coupler=0.3)
    with pytest.raises(ParapathInputError, match="stroke range"):
        Geometry(stroke_min=0.01, stroke_max=-0.01)
    with pytest.raises(ParapathInputError, match=r"link\.mass = -1\.0 kg"):
        RigidBody(-1.0, name="link")
    with pytest.raises(ParapathInputError, match=r"link\.com"):
        RigidBody(1.0, com=[0.0, np.nan, 0.0], name="link")
    with pytest.raises(ParapathInputError, match=r"link\.inertia"):
        RigidBody(1.0, inertia=np.full((2, 2), 1.0), name="link")
    with pytest.raises(ParapathInputError, match="gravity"):
        Robot(Geometry(), default_robot().masses, gravity=[0.0, np.nan, -9.8])
    # A 9-vector inertia is read row-major (exact).
    body = RigidBody(1.0, inertia=[3, 1, 0, 1, 2, 0, 0, 0, 4])
    np.testing.assert_array_equal(body.inertia, [[3, 1, 0], [1, 2, 0], [0, 0, 4]])
    # Stored arrays are read-only (frozen value objects).
    with pytest.raises(ValueError, match="read-only"):
        body.inertia[0, 0] = 1.0


# ----------------------------------------------------------------------------------------------
# Platform + payload
# ----------------------------------------------------------------------------------------------
def test_moving_platform_combines_by_parallel_axis_theorem():
    robot = robot_from_config(
        {
            "platform": {
                "mass_kg": 2.0,
                "com_mm": [0.0, 0.0, 0.0],
                "inertia_kg_m2": [1e-3, 0, 0, 0, 1e-3, 0, 0, 0, 2e-3],
            },
            "payload": {
                "mass_kg": 1.0,
                "com_mm": [30.0, 60.0, 0.0],
                "inertia_kg_m2": [1e-4, 0, 0, 0, 2e-4, 0, 0, 0, 3e-4],
            },
        }
    )
    mp = robot.masses.moving_platform
    # Hand computation: m = 3 kg; com = (2*0 + 1*(30, 60, 0)) / 3 = (10, 20, 0) mm.
    assert mp.mass == 3.0
    np.testing.assert_allclose(mp.com, [0.010, 0.020, 0.0], rtol=0, atol=1e-15)
    # Parallel-axis terms sum m_i (|d_i|^2 I - d_i d_i^T) with d_platform = (-10, -20, 0) mm,
    # d_payload = (20, 40, 0) mm: equal to the reduced mass (2/3 kg) times that of the
    # relative offset (30, 60, 0) mm: (2/3) [[3.6e-3, -1.8e-3, 0], [-1.8e-3, 9e-4, 0],
    # [0, 0, 4.5e-3]] = [[2.4e-3, -1.2e-3, 0], [-1.2e-3, 6e-4, 0], [0, 0, 3e-3]] kg m^2.
    # Plus the two centroidal tensors diag(1.1e-3, 1.2e-3, 2.3e-3):
    expected = np.array([[3.5e-3, -1.2e-3, 0.0], [-1.2e-3, 1.8e-3, 0.0], [0.0, 0.0, 5.3e-3]])
    np.testing.assert_allclose(mp.inertia, expected, rtol=0, atol=1e-16)  # round-off only


def test_moving_platform_without_payload_is_the_platform():
    masses = default_robot().masses
    mp = masses.moving_platform
    assert mp.mass == masses.platform.mass
    np.testing.assert_array_equal(mp.com, masses.platform.com)
    np.testing.assert_array_equal(mp.inertia, masses.platform.inertia)


def test_moving_platform_of_two_massless_bodies_is_massless():
    zero = RigidBody(0.0)
    m = default_robot().masses
    masses = MassModel(zero, m.crank, m.follower, m.coupler, m.bar, zero)
    mp = masses.moving_platform
    assert mp.mass == 0.0
    np.testing.assert_array_equal(mp.inertia, np.zeros((3, 3)))


def test_point_payload_on_offset_platform():
    # Point payload 0.5 kg at (0, 0, 40) mm on the default platform (com at H): combined
    # com = 0.5 * 40 / (0.4205 + 0.5) mm on z; Ixx gains m1 m2 / (m1 + m2) * 0.04^2.
    robot = robot_from_config({"payload": {"mass_kg": 0.5, "com_mm": [0.0, 0.0, 40.0]}})
    mp = robot.masses.moving_platform
    m1, m2 = 0.4205, 0.5
    np.testing.assert_allclose(mp.com, [0.0, 0.0, m2 * 0.040 / (m1 + m2)], atol=1e-15)
    extra = m1 * m2 / (m1 + m2) * 0.040**2
    np.testing.assert_allclose(
        np.diag(mp.inertia), [6.337e-4 + extra, 6.337e-4 + extra, 1.2605e-3], rtol=1e-14
    )
