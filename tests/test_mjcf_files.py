"""The example MJCF mechanisms (examples/robots/*.xml) load in MuJoCo, close their loops and
agree with their closed-form inverse kinematics (tests/_mjcf_refs.py).

Runs with the mujoco package only (no parapath MJCF robot): the loops are closed here by
scipy's least squares on the sites that the `connect` equalities join.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.optimize import least_squares

from _mjcf_refs import (
    FB_HOME_TIP,
    FIVE_BAR_XML,
    ST_A,
    ST_HOME_HEIGHT,
    ST_LEG_RANGE,
    STEWART_XML,
    five_bar_elbows,
    five_bar_ik,
    rotation_zyx,
    stewart_jacobian,
    stewart_leg_lengths,
)

#: The example tasks (examples/five_bar.toml, examples/stewart.toml), SI.
FIVE_BAR_TASK = (np.array([-0.060, 0.340]), np.array([0.060, 0.390]))  # tip (x, z), m
STEWART_TASK = (
    (np.array([0.0, 0.0, 0.400]), np.radians([0.0, 0.0, 0.0])),
    (np.array([0.030, -0.020, 0.410]), np.radians([10.0, 5.0, -5.0])),
)


def _load(path):
    model = mujoco.MjModel.from_xml_path(str(path))
    return model, mujoco.MjData(model)


def _qadr(model, name: str) -> int:
    return int(model.joint(name).qposadr[0])


def _connect_sites(model) -> list[tuple[int, int]]:
    """Site ids joined by each connect equality (the files use site-based connects)."""
    assert np.all(model.eq_type == mujoco.mjtEq.mjEQ_CONNECT)
    assert np.all(model.eq_objtype == mujoco.mjtObj.mjOBJ_SITE)
    return [(int(a), int(b)) for a, b in zip(model.eq_obj1id, model.eq_obj2id, strict=True)]


def _closure(model, data, actuated: dict[str, float]) -> np.ndarray:
    """Assemble: actuated joints fixed, passive ones solved so the connected sites meet."""
    act = [_qadr(model, n) for n in actuated]
    passive = [i for i in range(model.nq) if i not in act]
    pairs = _connect_sites(model)

    def residual(qp):
        data.qpos[act] = list(actuated.values())
        data.qpos[passive] = qp
        mujoco.mj_kinematics(model, data)
        return np.concatenate([data.site_xpos[a] - data.site_xpos[b] for a, b in pairs])

    sol = least_squares(residual, model.qpos0[passive], xtol=1e-15, ftol=1e-15, gtol=1e-15)
    residual(sol.x)
    return residual(sol.x)


@pytest.mark.parametrize("path", [FIVE_BAR_XML, STEWART_XML], ids=lambda p: p.name)
def test_file_loads_and_is_assembled_at_home(path):
    model, data = _load(path)
    mujoco.mj_forward(model, data)
    # qpos0 is the home pose written in the file: the equality residual is rounding only
    # (positions written with 15 significant digits: 1e-12 m).
    assert model.neq >= 1 and data.nefc >= 3 * model.neq
    pairs = _connect_sites(model)
    gap = max(np.linalg.norm(data.site_xpos[a] - data.site_xpos[b]) for a, b in pairs)
    assert gap < 1e-12
    # No contacts, damping or armature: rigid-body dynamics only (the files' header).
    assert model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert not model.dof_damping.any() and not model.dof_armature.any()
    # Every joint of the files is limited (actuated ones must be: docs/mjcf.md).
    assert model.jnt_limited.all()


def test_five_bar_home_and_masses():
    model, data = _load(FIVE_BAR_XML)
    mujoco.mj_forward(model, data)
    assert (model.nq, model.nv, model.neq) == (4, 4, 1)
    # Home tip (0, 0, 0.2 sin 60 deg + 0.2) m: the file's header, to 1e-12 m (rounding).
    np.testing.assert_allclose(data.site("tip").xpos, [0, 0, FB_HOME_TIP[1]], atol=1e-12)
    # Crank angles are qpos itself (ref = home angle): 120 and 60 deg, exactly.
    np.testing.assert_allclose(np.degrees(data.qpos[[0, 2]]), [120.0, 60.0], atol=1e-12)
    # Masses from aluminium capsules, r = 8 mm, 2700 kg/m^3 (header): crank
    # rho pi r^2 (L + 4 r / 3) = 0.1144 kg; distal 0.1415 kg + 0.1 kg effector. 1e-4 kg.
    cap = 2700 * np.pi * 0.008**2 * (np.array([0.20, 0.25]) + 4 * 0.008 / 3)
    np.testing.assert_allclose(model.body("crank_l").mass, cap[0], atol=1e-4)
    np.testing.assert_allclose(model.body("distal_r").mass, cap[1], atol=1e-4)
    np.testing.assert_allclose(model.body("distal_l").mass, cap[1] + 0.1, atol=1e-4)


@pytest.mark.parametrize("tip", FIVE_BAR_TASK, ids=("start", "end"))
def test_five_bar_closes_at_the_task_poses(tip):
    """Closed-form IK cranks -> MuJoCo closure puts the tip where asked (1e-9 m)."""
    model, data = _load(FIVE_BAR_XML)
    q = five_bar_ik(tip)
    res = _closure(model, data, {"q1": q[0], "q2": q[1]})
    assert np.abs(res).max() < 1e-12
    np.testing.assert_allclose(data.site("tip").xpos[[0, 2]], tip, atol=1e-9)
    assert abs(data.site("tip").xpos[1]) < 1e-12  # planar: y stays 0
    # Elbows where the closed form puts them (same working mode), 1e-9 m.
    np.testing.assert_allclose(
        data.body("distal_l").xpos[[0, 2]], five_bar_elbows(q)[0], atol=1e-9
    )
    np.testing.assert_allclose(
        data.body("distal_r").xpos[[0, 2]], five_bar_elbows(q)[1], atol=1e-9
    )
    # Inside every joint range of the file.
    lo, hi = model.jnt_range.T
    assert np.all((lo < data.qpos) & (data.qpos < hi))


def test_stewart_home_leg_lengths():
    model, data = _load(STEWART_XML)
    mujoco.mj_forward(model, data)
    assert (model.nq, model.nv, model.neq) == (21, 21, 5)
    legs = [_qadr(model, f"leg{i}") for i in range(1, 7)]
    home = stewart_leg_lengths(np.array([0.0, 0.0, ST_HOME_HEIGHT]), np.zeros(3))
    # Slide qpos is the leg length (ref = home length): |p + b_i - a_i| to 1e-12 m.
    np.testing.assert_allclose(data.qpos[legs], home, atol=1e-12)
    np.testing.assert_allclose(home, 0.4330666, atol=1e-7)  # the header's value
    np.testing.assert_allclose(data.site("platform").xpos, [0, 0, ST_HOME_HEIGHT], atol=1e-12)
    np.testing.assert_allclose(data.site("platform").xmat.reshape(3, 3), np.eye(3), atol=1e-12)
    # Base joints where the header says (radius 0.25 m), 1e-12 m.
    for i in range(6):
        np.testing.assert_allclose(data.body(f"housing{i + 1}").xpos, ST_A[i], atol=1e-12)
    lo, hi = ST_LEG_RANGE
    np.testing.assert_allclose(
        model.jnt_range[model.jnt_type == mujoco.mjtJoint.mjJNT_SLIDE],
        np.tile([lo, hi], (6, 1)),
        atol=0.0,
    )
    # Masses from densities (header): platform 5.50 kg, housing 1.06 kg, rod 0.65 kg (0.01).
    np.testing.assert_allclose(
        model.body("platform").mass, 2700 * np.pi * 0.18**2 * 0.02, rtol=1e-9
    )
    np.testing.assert_allclose(model.body("housing1").mass, 1.06, atol=0.01)
    np.testing.assert_allclose(model.body("rod1").mass, 0.65, atol=0.01)


@pytest.mark.parametrize("pose", STEWART_TASK, ids=("start", "end"))
def test_stewart_closed_form_leg_lengths_assemble_the_pose(pose):
    """Leg lengths |p + R b_i - a_i| -> MuJoCo closure gives the pose back (1e-9 m, rad)."""
    position, angles = pose
    model, data = _load(STEWART_XML)
    lengths = stewart_leg_lengths(position, angles)
    lo, hi = ST_LEG_RANGE
    assert np.all((lo < lengths) & (lengths < hi))
    res = _closure(model, data, {f"leg{i + 1}": lengths[i] for i in range(6)})
    assert np.abs(res).max() < 1e-12
    np.testing.assert_allclose(data.site("platform").xpos, position, atol=1e-9)
    rot = data.site("platform").xmat.reshape(3, 3)
    np.testing.assert_allclose(rot, rotation_zyx(angles), atol=1e-9)
    # Far from a singularity: condition number of the closed-form Jacobian below 30
    # (about 17-19 over the task: computed here, not a tuned threshold).
    assert np.linalg.cond(stewart_jacobian(position, angles)) < 30.0
    lo_j, hi_j = model.jnt_range.T
    assert np.all((lo_j < data.qpos) & (data.qpos < hi_j))
