"""What a robot draws: points, links and polygons of its mechanism at a batch of states.

A robot that can be animated (``parapath animate``, the reports) implements
``skeleton(q) -> Skeleton`` with q joint-first (n, M), like ``RobotModel.motion``. The
drawing code (:mod:`parapath.reporting`) uses nothing else, so it never imports a robot.

Every link carries its modelled length, so a test can check that the drawn mechanism is
assembled: a rigid link has a fixed ``length``; a link whose length is a joint coordinate
(a prismatic actuator, a Stewart leg) has ``length=None`` and its modelled lengths at the
M states in :attr:`Skeleton.variable_lengths`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Link", "Skeleton"]


@dataclass(frozen=True)
class Link:
    """A straight segment between two named points of a :class:`Skeleton`.

    Attributes
    ----------
    name : str
        E.g. ``"crank1"``.
    a, b : str
        Names of its end points in :attr:`Skeleton.points`.
    length : float or None
        Modelled length, m; None if it varies (see :attr:`Skeleton.variable_lengths`).
    group : str
        Drawing group for colour and legend, e.g. ``"crank"``, ``"leg"``, ``"forearm"``.
    """

    name: str
    a: str
    b: str
    length: float | None
    group: str = "link"


@dataclass(frozen=True, eq=False)
class Skeleton:
    """The drawable mechanism at M states (world frame, m).

    Attributes
    ----------
    points : mapping of str to ndarray, shape (M, 3), m
        Named points; NaN where the mechanism does not assemble.
    links : tuple of Link
    base : tuple of str
        Point names of the fixed base polygon (closed when drawn); may be empty.
    platform : tuple of str
        Point names of the moving platform polygon (closed when drawn).
    centre : str
        Point name of the platform centre (its trace is drawn).
    variable_lengths : mapping of str to ndarray, shape (M,), m
        Modelled lengths of the links with ``length=None``, by link name.
    """

    points: Mapping[str, np.ndarray]
    links: tuple[Link, ...]
    base: tuple[str, ...]
    platform: tuple[str, ...]
    centre: str
    variable_lengths: Mapping[str, np.ndarray] = field(default_factory=dict)

    @property
    def n_states(self) -> int:
        """M, the number of states drawn."""
        return int(np.asarray(self.points[self.centre]).shape[0])

    def link_lengths(self) -> dict[str, np.ndarray]:
        """Drawn length (M,), m, of every link, by name."""
        return {
            k.name: np.linalg.norm(
                np.asarray(self.points[k.b]) - np.asarray(self.points[k.a]), axis=-1
            )
            for k in self.links
        }

    def length_errors(self) -> dict[str, np.ndarray]:
        """|drawn - modelled| length (M,), m, of every link, by name."""
        drawn = self.link_lengths()
        out = {}
        for k in self.links:
            model = self.variable_lengths[k.name] if k.length is None else k.length
            out[k.name] = np.abs(drawn[k.name] - model)
        return out
