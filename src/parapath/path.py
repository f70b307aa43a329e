"""Cartesian path constraints on the platform centre: keep-out boxes and via points.

A pick-and-place move must clear the obstacles between the pick and the place point and
may have to pass given points (a camera, a gate). :class:`PathLimits` holds both, in SI;
:class:`parapath.problem.TrajectoryProblem` turns them into constraint objects evaluated on
the platform-centre positions of its samples (the robot's ``platform_pose``), with the
continuous-time guarantee of the other limits (``docs/problem.md``, sections 9 and 13):

* **keep-out box** ``[x0, x1] x [y0, y1] x [z0, z1]``: at every instant the signed
  Euclidean distance of the platform centre to the box is at least ``margin``, i.e. the
  centre stays outside the box grown by the margin (violation group ``path``);
* **via point** ``v``: at some instant, chosen by the optimiser, the centre is within
  ``via_tolerance`` of ``v``: ``min_t |p(t) - v| <= tol`` (violation group ``via``).

This module is robot-free: it works on arrays of positions.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .core.errors import ParapathInputError
from .core.validation import LIMITS, check_path_length

__all__ = [
    "PATH_SCALE",
    "PathLimits",
    "box_signed_distance",
    "via_distance",
]

#: Normalisation of path violations and of the per-sample path constraints, m (10 cm: the
#: size of a pick-and-place move; with it SLSQP and the KKT check resolve contacts to 1e-7 m).
PATH_SCALE = 0.1


def box_signed_distance(position: np.ndarray, lower: ArrayLike, upper: ArrayLike) -> np.ndarray:
    """Signed Euclidean distance of points to an axis-aligned box, m.

    Positive outside (the distance to the nearest point of the box), negative inside
    (minus the distance to the nearest face), zero on the surface. Outside the box it is
    continuously differentiable (its gradient is the unit vector from the nearest box point).

    Parameters
    ----------
    position : ndarray, shape (..., 3), m
    lower, upper : array-like, shape (3,), m
        Opposite corners, ``lower < upper`` on every axis.

    Returns
    -------
    ndarray, shape (...,), m
        NaN where ``position`` is NaN.
    """
    lo = np.asarray(lower, dtype=float)
    hi = np.asarray(upper, dtype=float)
    q = np.abs(np.asarray(position, dtype=float) - 0.5 * (lo + hi)) - 0.5 * (hi - lo)
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    inside = np.minimum(q.max(axis=-1), 0.0)
    return outside + inside


def via_distance(position: np.ndarray, point: ArrayLike) -> np.ndarray:
    """Euclidean distance of points (..., 3) to a via point (3,), m; shape (...,)."""
    return np.linalg.norm(np.asarray(position, dtype=float) - np.asarray(point, float), axis=-1)


def _points(value: Any, name: str, shape_tail: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(value, dtype=float) if np.size(value) else np.zeros((0, *shape_tail))
    if arr.ndim == len(shape_tail):
        arr = arr[None]
    if arr.ndim != len(shape_tail) + 1 or arr.shape[1:] != shape_tail:
        want = " x ".join(str(s) for s in shape_tail)
        raise ParapathInputError(f"{name} has shape {arr.shape}; give a list of {want} (m)")
    if not np.all(np.isfinite(arr)):
        raise ParapathInputError(f"{name} = {arr.tolist()!r} m must be finite")
    lo, hi, why = LIMITS["position_m"]
    if arr.size and (arr.min() < lo or arr.max() > hi):
        raise ParapathInputError(
            f"{name} has a coordinate of {float(np.abs(arr).max()):g} m, outside the allowed "
            f"[{lo:g}, {hi:g}] m ({why})"
        )
    _, n_hi, n_why = LIMITS["path_items"]
    if arr.shape[0] > n_hi:
        raise ParapathInputError(
            f"{name} has {arr.shape[0]} entries, over the {int(n_hi)} allowed ({n_why})"
        )
    arr = arr.copy()
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class PathLimits:
    """Cartesian limits on the platform centre, SI.

    Attributes
    ----------
    keep_out : ndarray, shape (k, 2, 3), m
        Keep-out boxes as (lower corner, upper corner); one box (2, 3) is accepted.
    margin : float, m
        Clearance from every box (>= 0): the signed distance must be >= margin.
    via : ndarray, shape (m, 3), m
        Via points; one point (3,) is accepted. Their order is not imposed.
    via_tolerance : float, m
        How close the centre must come to each via point (> 0).
    """

    keep_out: np.ndarray | Sequence[Any] = ()
    margin: float = 0.0
    via: np.ndarray | Sequence[Any] = ()
    via_tolerance: float = 1e-3

    def __post_init__(self) -> None:
        boxes = _points(self.keep_out, "path keep_out", (2, 3))
        for i, (lo, hi) in enumerate(boxes):
            if not np.all(lo < hi):
                raise ParapathInputError(
                    f"path keep_out box {i + 1}: lower corner {(lo * 1e3).tolist()} mm must be "
                    f"below the upper corner {(hi * 1e3).tolist()} mm on every axis; give "
                    "[[x0, y0, z0], [x1, y1, z1]] with x0 < x1, y0 < y1, z0 < z1"
                )
        object.__setattr__(self, "keep_out", boxes)
        object.__setattr__(self, "via", _points(self.via, "path via", (3,)))
        object.__setattr__(
            self, "margin", check_path_length("path margin", self.margin, "path_margin_m")
        )
        object.__setattr__(
            self,
            "via_tolerance",
            check_path_length("path via_tolerance", self.via_tolerance, "via_tolerance_m"),
        )

    @property
    def boxes(self) -> np.ndarray:
        """The keep-out boxes, (k, 2, 3), m."""
        return np.asarray(self.keep_out)

    @property
    def points(self) -> np.ndarray:
        """The via points, (m, 3), m."""
        return np.asarray(self.via)

    @property
    def active(self) -> bool:
        """Any box or via point given."""
        return bool(self.boxes.shape[0] or self.points.shape[0])

    def box_distances(self, position: np.ndarray) -> np.ndarray:
        """Signed distance to every box, (k, ...), m, of positions (..., 3)."""
        p = np.asarray(position, dtype=float)
        return np.stack(
            [box_signed_distance(p, lo, hi) for lo, hi in self.boxes]
            or [np.zeros((0, *p.shape[:-1]))]
        ).reshape(-1, *p.shape[:-1])

    def via_distances(self, position: np.ndarray) -> np.ndarray:
        """Distance to every via point, (m, ...), m, of positions (..., 3)."""
        p = np.asarray(position, dtype=float)
        return np.stack(
            [via_distance(p, v) for v in self.points] or [np.zeros((0, *p.shape[:-1]))]
        ).reshape(-1, *p.shape[:-1])

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record in mm (``result.json``, ``problem.path``)."""
        return {
            "keep_out_mm": (self.boxes * 1e3).tolist(),
            "keep_out_margin_mm": self.margin * 1e3,
            "via_mm": (self.points * 1e3).tolist(),
            "via_tolerance_mm": self.via_tolerance * 1e3,
            "rule": (
                "signed distance to every box >= margin at every instant; "
                "min over t of |p(t) - v| <= tolerance for every via point"
            ),
        }
