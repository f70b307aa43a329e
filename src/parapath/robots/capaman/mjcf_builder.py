"""The MJCF text of CaPaMan for MuJoCo: the independent model of ``docs/verification.md``.

:func:`build_mjcf` turns a :class:`~.model.Robot` (geometry, mass properties, gravity) into
an MJCF model: per leg a spanning tree crank -> coupler -> connecting bar plus a follower,
and the platform hung on leg 0's bar by a ball joint; the loops are closed by ``connect``
equality constraints. :mod:`.mujoco_model` runs it.
"""

from __future__ import annotations

import numpy as np

from ...core.errors import ParapathInputError
from .._mjcf import inertial, num, vec
from .model import RigidBody, Robot

__all__ = ["build_mjcf"]

#: Platform ball joint carried by the tree (the other two are ``connect`` closures).
_TREE_LEG = 0
#: Closure softness used in forward simulation: time constant (s) and impedance.
_EQ_TIMECONST = 1e-3
_EQ_SOLIMP = (0.999, 0.9999, 0.001, 0.5, 2.0)
#: Smallest mass (kg) and principal inertia (kg m^2) written into the MJCF.


# ----------------------------------------------------------------------------- MJCF text


def _inertial(body: RigidBody) -> str:
    """``<inertial>`` element of a body (mass, centre of mass, full inertia; floored)."""
    return inertial(body.com, body.mass, body.inertia)


def _header(robot: Robot, timestep: float) -> list[str]:
    """The MJCF lines up to the opening ``<worldbody>``: compiler, options, defaults."""
    return [
        '<mujoco model="capaman">',
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        f'  <option timestep="{num(timestep)}" gravity="{vec(robot.gravity)}" '
        'jacobian="dense" integrator="Euler">',
        '    <flag contact="disable"/>',
        "  </option>",
        "  <default>",
        '    <geom contype="0" conaffinity="0" group="1"/>',
        # Stiff closures for forward simulation (inverse dynamics does not use them);
        # MuJoCo raises the time constant to 2 timesteps if it is smaller.
        f'    <equality solref="{num(_EQ_TIMECONST)} 1" solimp="{vec(_EQ_SOLIMP)}"/>',
        "  </default>",
        "  <worldbody>",
    ]


def _leg_bodies(robot: Robot, k: int) -> list[str]:
    """The bodies of leg k: crank -> coupler -> bar (-> platform on the tree leg), follower."""
    geo = robot.geometry
    ms = robot.masses
    a, b, h = geo.frame_link, geo.crank, geo.bar
    rad, tan = geo.radial, geo.tangential
    ez = np.array([0.0, 0.0, 1.0])
    base = geo.base_radius * rad[k]
    crank_pivot = base - 0.5 * a * tan[k]
    follower_pivot = base + 0.5 * a * tan[k]
    # Crank and follower frames at alpha = 0: x = u = t_k, y = w = z, z = r_k.
    link_axes = f"{vec(tan[k])} {vec(ez)}"
    lines = [
        f'    <body name="crank{k}" pos="{vec(crank_pivot)}" xyaxes="{link_axes}">',
        f'      <joint name="crank{k}" type="hinge" axis="0 0 1"/>',
        f"      {_inertial(ms.crank)}",
        f'      <geom type="capsule" size="0.005" fromto="0 0 0 {num(b)} 0 0"/>',
        # Coupler frame (r_k, t_k, z) = crank (z, x, y) at alpha = 0; origin at the
        # coupler midpoint, hinge at the crank tip (coupler frame y = -a/2).
        f'      <body name="coupler{k}" pos="{num(b + 0.5 * a)} 0 0" xyaxes="0 0 1 1 0 0">',
        f'        <joint name="coupler{k}" type="hinge" axis="1 0 0" pos="0 {num(-0.5 * a)} 0"/>',
        f"        {_inertial(ms.coupler)}",
        f'        <geom type="capsule" size="0.005" '
        f'fromto="0 {num(-0.5 * a)} 0 0 {num(0.5 * a)} 0"/>',
        f'        <site name="coupler{k}_end" pos="0 {num(0.5 * a)} 0"/>',
        f'        <body name="bar{k}">',
        f'          <joint name="bar{k}" type="slide" axis="1 0 0"/>',
        f"          {_inertial(ms.bar)}",
        f'          <geom type="capsule" size="0.004" fromto="0 0 0 0 0 {num(h)}"/>',
        f'          <site name="bar{k}_top" pos="0 0 {num(h)}"/>',
    ]
    if k == _TREE_LEG:
        lines += _platform_body(robot, k)
    lines += [
        "        </body>",
        "      </body>",
        "    </body>",
        f'    <body name="follower{k}" pos="{vec(follower_pivot)}" xyaxes="{link_axes}">',
        f'      <joint name="follower{k}" type="hinge" axis="0 0 1"/>',
        f"      {_inertial(ms.follower)}",
        f'      <geom type="capsule" size="0.005" fromto="0 0 0 {num(b)} 0 0"/>',
        f'      <site name="follower{k}_tip" pos="{num(b)} 0 0"/>',
        "    </body>",
    ]
    return lines


def _platform_body(robot: Robot, k: int) -> list[str]:
    """The platform body, child of leg k's bar by the ball joint ``platform``."""
    geo = robot.geometry
    rad, tan = geo.radial, geo.tangential
    h = geo.bar
    pts = geo.platform_points
    platform = robot.masses.moving_platform
    # Platform frame = world axes at the identity ball quaternion: its orientation
    # relative to the bar frame (r_k, t_k, z) is the transpose of that frame.
    px = np.array([rad[k, 0], tan[k, 0], 0.0])
    py = np.array([rad[k, 1], tan[k, 1], 0.0])
    origin = np.array([0.0, 0.0, h]) - np.array([geo.platform_radius, 0.0, 0.0])
    lines = [
        f'          <body name="platform" pos="{vec(origin)}" xyaxes="{vec(px)} {vec(py)}">',
        f'            <joint name="platform" type="ball" pos="{vec(pts[k])}"/>',
        f"            {_inertial(platform)}",
        '            <geom type="cylinder" size="0.1 0.005"/>',
    ]
    lines += [f'            <site name="platform_ball{j}" pos="{vec(pts[j])}"/>' for j in range(3)]
    lines.append("          </body>")
    return lines


def build_mjcf(robot: Robot, *, timestep: float = 1e-4) -> str:
    """MJCF model of CaPaMan generated from a parapath robot.

    Parameters
    ----------
    robot : Robot
        Geometry, mass properties and gravity (SI).
    timestep : float, s
        Simulation time step written into ``<option>`` (only forward simulation uses it).

    Returns
    -------
    str
        MJCF XML. Bodies (k = 0, 1, 2): ``crank{k}`` (hinge ``crank{k}`` about r_k at A_k),
        its child ``coupler{k}`` (hinge ``coupler{k}`` about r_k at the crank tip, angle
        -alpha_k in an assembled state), its child ``bar{k}`` (slide ``bar{k}`` along r_k,
        the stroke s_k), ``follower{k}`` (hinge ``follower{k}`` about r_k at D_k) and
        ``platform``, child of ``bar0`` through the ball joint ``platform``. Equality
        constraints ``parallelogram{k}`` (follower tip to coupler end) and ``ball{k}``,
        k = 1, 2 (bar top to the platform's ball-joint centre) close the loops. Motors
        ``motor{k}`` (gear 1, N m) drive the crank hinges. No contacts, armature, damping,
        springs or joint limits. The closures are stiff for forward simulation (solref
        time constant 1e-3 s, solimp 0.999-0.9999); inverse dynamics does not use them.
        Zero masses and singular inertias are floored at 1e-9 kg and 1e-12 kg m^2.

    Raises
    ------
    ParapathInputError
        If ``timestep`` is not finite and positive.
    """
    if not (np.isfinite(timestep) and timestep > 0.0):
        raise ParapathInputError(f"timestep = {timestep!r} s must be finite and > 0")
    lines = _header(robot, timestep)
    for k in range(3):
        lines += _leg_bodies(robot, k)
    lines += ["  </worldbody>", "  <equality>"]
    lines += [
        f'    <connect name="parallelogram{k}" site1="follower{k}_tip" site2="coupler{k}_end"/>'
        for k in range(3)
    ]
    lines += [
        f'    <connect name="ball{k}" site1="bar{k}_top" site2="platform_ball{k}"/>'
        for k in range(3)
        if k != _TREE_LEG
    ]
    lines += ["  </equality>", "  <actuator>"]
    lines += [f'    <motor name="motor{k}" joint="crank{k}" gear="1"/>' for k in range(3)]
    lines += ["  </actuator>", "</mujoco>", ""]
    return "\n".join(lines)


# ------------------------------------------------------------------------ state mapping
