"""The MJCF files of CaPaMan and the Delta shipped with parapath, and how they are made.

``data/capaman.xml`` and ``data/delta.xml`` are the closed-chain MJCF models that the
robots' own MuJoCo cross-checks generate (:func:`parapath.robots.capaman.mujoco_model.
build_mjcf`, :func:`parapath.robots.delta.mujoco_model.build_delta_mjcf`) from the shipped
robot data, with what a generic :class:`~parapath.robots.mjcf.MjcfModel` needs added:

* ``range`` on the actuated joints (CaPaMan's cranks, the Delta's arms) and on CaPaMan's
  passive slides (the stroke limits), from the robots' TOML data;
* a keyframe ``home``: an assembled state (the start of each robot's ``check_move``), which
  fixes the assembly mode;
* ``<custom>`` numerics ``parapath_check_region`` (lo then hi, n each) and
  ``parapath_check_move`` (start then end) for the physics checks.

``tests/test_mjcf.py`` checks that the shipped files equal :func:`capaman_xml` and
:func:`delta_xml`, so they cannot drift from the generators. Regenerate with
``python -m parapath.robots.mjcf.shipped``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path

import numpy as np

from .._mjcf import vec

__all__ = ["CAPAMAN_ACTUATED", "DELTA_ACTUATED", "capaman_xml", "delta_xml", "shipped_file"]

#: Actuated joints of the shipped files.
CAPAMAN_ACTUATED: tuple[str, ...] = ("crank0", "crank1", "crank2")
DELTA_ACTUATED: tuple[str, ...] = ("arm0", "arm1", "arm2")


def shipped_file(name: str) -> Path:
    """Path of a shipped MJCF file, ``"capaman.xml"`` or ``"delta.xml"``."""
    return Path(str(resources.files("parapath.robots.mjcf") / "data" / name))


def _decorate(
    xml: str,
    ranges: Mapping[str, tuple[float, float]],
    home: np.ndarray,
    region: tuple[np.ndarray, np.ndarray],
    move: tuple[np.ndarray, np.ndarray],
    comment: str,
) -> str:
    root = ET.fromstring(xml)
    for joint in root.iter("joint"):
        name = joint.get("name", "")
        if name in ranges:
            joint.set("range", vec(ranges[name]))
    key = ET.SubElement(root, "keyframe")
    ET.SubElement(key, "key", name="home", qpos=vec(home))
    custom = ET.SubElement(root, "custom")
    ET.SubElement(custom, "numeric", name="parapath_check_region", data=vec(np.r_[region]))
    ET.SubElement(custom, "numeric", name="parapath_check_move", data=vec(np.r_[move]))
    root.insert(0, ET.Comment(comment))
    ET.indent(root, "  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def capaman_xml(tree_leg: int = 0) -> str:
    """MJCF text of the shipped CaPaMan (``data/capaman.xml`` for ``tree_leg = 0``).

    Parameters
    ----------
    tree_leg : {0, 1, 2}
        The leg whose connecting bar carries the platform in the spanning tree (the other
        two are closed by ``connect`` constraints): another spanning tree of the same
        mechanism, for the tree-independence test.
    """
    from ..capaman import default_capaman, mjcf_builder
    from ..capaman.mujoco_model import MujocoModel

    robot = default_capaman()
    g = robot.data.geometry
    old = mjcf_builder._TREE_LEG
    mjcf_builder._TREE_LEG = tree_leg
    try:
        model = MujocoModel(robot.data)
        start, end = robot.check_move
        state = model.tree_state(start, np.zeros(3), np.zeros(3))
        xml = model.xml
    finally:
        mjcf_builder._TREE_LEG = old
    assert state is not None  # the paper's start pose assembles (tested in test_mujoco)
    ranges = {f"crank{k}": (g.alpha_min, g.alpha_max) for k in range(3)}
    ranges |= {f"bar{k}": (g.stroke_min, g.stroke_max) for k in range(3)}
    return _decorate(
        xml,
        ranges,
        state[0],
        robot.check_region,
        (start, end),
        " CaPaMan (parapath.robots.mjcf.shipped.capaman_xml, from the shipped capaman.toml):"
        " actuated crank0..2, platform body 'platform' ",
    )


def delta_xml() -> str:
    """MJCF text of the shipped Delta robot (``data/delta.xml``), rigid forearms."""
    from ..delta.mujoco_model import DeltaMujocoModel
    from ..delta.robot import default_delta_model

    robot = default_delta_model()
    g = robot.data.geometry
    model = DeltaMujocoModel(robot.data)
    start, end = robot.check_move
    state = model.tree_state(start, np.zeros(3), np.zeros(3))
    assert state is not None  # check_move comes from the Delta's inverse kinematics
    ranges = {f"arm{k}": (g.theta_min, g.theta_max) for k in range(3)}
    return _decorate(
        model.xml,
        ranges,
        state[0],
        robot.check_region,
        (start, end),
        " Delta robot (parapath.robots.mjcf.shipped.delta_xml, from the shipped delta.toml):"
        " actuated arm0..2, platform body 'platform' ",
    )


def _write(names: Sequence[str] = ("capaman.xml", "delta.xml")) -> None:
    texts = {"capaman.xml": capaman_xml, "delta.xml": delta_xml}
    for name in names:
        shipped_file(name).write_text(texts[name]())


if __name__ == "__main__":
    _write()
