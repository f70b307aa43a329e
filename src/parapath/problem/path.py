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

:func:`path_samples` evaluates them on a problem's samples, with the continuous minima
between the samples (:func:`window_minima`); the rest of the module works on arrays of
positions.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.errors import ParapathInputError
from ..core.validation import LIMITS, check_path_length
from ..robots.base import RobotModel
from .sampling import Sampling

__all__ = [
    "PATH_ARC_FACTOR",
    "PATH_SCALE",
    "PATH_ZOOM_POINTS",
    "PATH_ZOOM_ROUNDS",
    "PathLimits",
    "box_signed_distance",
    "path_samples",
    "via_distance",
    "window_minima",
]

#: Normalisation of path violations and of the per-sample path constraints, m (10 cm: the
#: size of a pick-and-place move; with it SLSQP and the KKT check resolve contacts to 1e-7 m).
PATH_SCALE = 0.1
#: Path constraints in continuous time (docs/problem.md, section 9): points per window of
#: the local minimisation between samples, its zoom rounds (each (Z - 1) / 2 = 4 times
#: finer: a window is resolved to 1 / (8 * 4^3) = 1 / 512 of its width), and the bound on
#: arc length over chord length within one sample interval that decides which intervals
#: need it.
PATH_ZOOM_POINTS = 9
PATH_ZOOM_ROUNDS = 3
PATH_ARC_FACTOR = 2.0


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


#: Distances of positions (W, Z, 3), m -> (W, Z), m.
Distance = Callable[[np.ndarray], np.ndarray]


def path_samples(
    robot: RobotModel,
    sampling: Sampling,
    path: PathLimits,
    x: np.ndarray,
    q: np.ndarray,
    ok: np.ndarray,
    u: np.ndarray,
) -> dict[str, np.ndarray]:
    """Platform-centre samples and the path constraints in continuous time.

    One ``platform_pose`` call on all P x L samples (q joint-first (n, P, L), at the
    normalised times u (L,), in any order), then the continuous minima between the
    samples (:func:`window_minima`, batched over every window of every individual).

    Keys: ``position`` (3, P, L), m (NaN where unassembled); ``keep_out<i>`` (1, P, L),
    m: at each sample, the smallest signed distance to box i over the interval to the
    next sample in time (continuous: minimised where both ends are outside the box and
    the middle may come within the margin; else the sample's own distance, which is
    then either >= the margin with the whole interval, or below 0) and ``keep_out<i>_u`` the
    normalised time where each value is attained; ``via<i>`` (1, P, L), m:
    the distance to via point i, replaced at every local minimum over the samples by
    the continuous minimum around it (+inf where unassembled), and ``via<i>_u`` the
    normalised time where each value is attained.
    """
    n_t = ok.shape[1]
    with np.errstate(all="ignore"):
        pos = robot.platform_pose(np.moveaxis(q, 0, -1))[0]  # (P, L, 3)
    good = ok & np.all(np.isfinite(pos), axis=-1)
    pos = np.where(good[..., None], pos, np.nan)
    out = {"position": np.moveaxis(pos, -1, 0)}
    order = np.argsort(u, kind="stable")
    nxt = np.empty(n_t, dtype=int)  # the next sample in time (the last: itself)
    nxt[order[:-1]] = order[1:]
    nxt[order[-1]] = order[-1]
    prv = np.empty(n_t, dtype=int)
    prv[order[1:]] = order[:-1]
    prv[order[0]] = order[0]

    def minima(rows, u0, u1, distance):
        return window_minima(robot, sampling, x, rows, u0, u1, distance)

    with np.errstate(all="ignore"):
        chord = np.linalg.norm(pos[:, nxt] - pos, axis=-1)  # (P, L), m
    for i, (lo, hi) in enumerate(path.boxes):
        with np.errstate(all="ignore"):
            dist = box_signed_distance(pos, lo, hi)  # (P, L)
            # d is 1-Lipschitz in p: over the interval, d >= (d_s + d_next - arc) / 2.
            bound = 0.5 * (dist + dist[:, nxt] - PATH_ARC_FACTOR * chord)
        # Minimised: intervals whose ends are outside the box but whose middle may come
        # within the margin. Ends anywhere in the margin count: an optimum puts ends on
        # it (d = margin - 1e-13, within the feasibility tolerance), and testing ends
        # against the margin itself let such a design dip 2.7 mm into a 5 mm margin
        # between two samples unseen (examples/delta_electrical.toml). An end inside the
        # box proper breaks the constraint by more than the margin: its own value stands.
        ends_out = np.minimum(dist, dist[:, nxt]) >= 0.0
        near = (bound < path.margin) & ends_out & (u[nxt] > u)[None, :] & good & good[:, nxt]
        ps, ss = np.nonzero(near)
        at = np.broadcast_to(u, dist.shape).copy()
        if ps.size:
            vmin, umin = minima(
                ps, u[ss], u[nxt[ss]], lambda P3, lo=lo, hi=hi: box_signed_distance(P3, lo, hi)
            )
            better = vmin < dist[ps, ss]
            dist[ps[better], ss[better]] = vmin[better]
            at[ps[better], ss[better]] = umin[better]
        out[f"keep_out{i + 1}"] = dist[None]
        out[f"keep_out{i + 1}_u"] = at[None]
    for i, v in enumerate(path.points):
        with np.errstate(all="ignore"):
            dist = np.where(good, via_distance(pos, v), np.inf)  # (P, L)
        at = np.broadcast_to(u, dist.shape).copy()
        local = (dist <= dist[:, prv]) & (dist <= dist[:, nxt]) & np.isfinite(dist)
        ps, ss = np.nonzero(local)
        if ps.size:
            vmin, umin = minima(ps, u[prv[ss]], u[nxt[ss]], lambda P3, v=v: via_distance(P3, v))
            better = vmin < dist[ps, ss]
            dist[ps[better], ss[better]] = vmin[better]
            at[ps[better], ss[better]] = umin[better]
        out[f"via{i + 1}"] = dist[None]
        out[f"via{i + 1}_u"] = at[None]
    return out


def window_minima(
    robot: RobotModel,
    sampling: Sampling,
    x: np.ndarray,
    rows: np.ndarray,
    u0: np.ndarray,
    u1: np.ndarray,
    distance: Distance,
) -> tuple[np.ndarray, np.ndarray]:
    """Continuous minima of a distance along the path over windows [u0, u1].

    Parameters
    ----------
    robot : RobotModel
    sampling : Sampling
        The problem's design-vector sampling.
    x : ndarray (P, n_var)
    rows : ndarray (W,) of int
        The individual of each window.
    u0, u1 : ndarray (W,)
        Window ends (normalised times, u0 <= u1).
    distance : callable
        Positions (W, Z, 3), m -> distances (W, Z), m.

    Returns
    -------
    (minimum, u_at) : ndarrays (W,)
        The smallest distance found (a sampled value: never below the true minimum,
        above it by at most the zoom's resolution) and where.

    ``PATH_ZOOM_POINTS`` samples over each window, then ``PATH_ZOOM_ROUNDS`` rounds over
    the two steps around the best sample, each (Z - 1) / 2 times finer, and a last
    sample at the vertex of the parabola through the best one and its neighbours
    (:func:`_vertex_step`): one batched ``platform_pose`` call per round for every window
    of every individual.
    """
    cp = sampling.control_points(x)[rows]  # (W, n, m)
    z = PATH_ZOOM_POINTS
    grid = np.linspace(0.0, 1.0, z)
    uu = u0[:, None] + (u1 - u0)[:, None] * grid[None, :]  # (W, Z)
    step = (u1 - u0) / (z - 1)  # the spacing of the last round
    c = u0
    for r in range(PATH_ZOOM_ROUNDS + 1):
        if r:  # the two steps around the best sample, (Z - 1) / 2 times finer
            uu = np.clip(c[:, None] + step[:, None] * (2.0 * grid - 1.0), u0[:, None], u1[:, None])
            step = step * 2.0 / (z - 1)
        qw = sampling.positions_at(cp, uu)
        with np.errstate(all="ignore"):
            val = distance(robot.platform_pose(qw)[0])  # (W, Z)
        val = np.where(np.isfinite(val), val, np.inf)
        k = np.argmin(val, axis=1)
        idx = np.arange(uu.shape[0])
        best, c = val[idx, k], uu[idx, k]
    return _vertex_step(robot, sampling, cp, uu, val, k, best, c, distance)


def _vertex_step(
    robot: RobotModel,
    sampling: Sampling,
    cp: np.ndarray,
    uu: np.ndarray,
    val: np.ndarray,
    k: np.ndarray,
    best: np.ndarray,
    c: np.ndarray,
    distance: Distance,
) -> tuple[np.ndarray, np.ndarray]:
    """The last zoom round's best sample moved to the vertex of the parabola through it and
    its two neighbours, where the distance there is lower (one more batched call).

    The zoom alone leaves the time of a smooth minimum off by up to half its last spacing,
    and the minimum found then jumps between neighbouring samples as the design moves: its
    derivative (held at that time, :func:`parapath.problem.derivatives.constraint_jacobian`)
    jumps by ~1e-3 relative on the Delta's keep-out, enough to stall SLSQP at a first-order
    optimality of ~5e-4 (issue 24). At the vertex the time is off by O(h^2) instead, the
    value is still a sample of the path (never below the true minimum) and its derivative
    is continuous to that order.
    """
    z = uu.shape[1]
    idx = np.arange(uu.shape[0])
    inner = (k > 0) & (k < z - 1)
    km, kp = np.clip(k - 1, 0, z - 1), np.clip(k + 1, 0, z - 1)
    a, b, e = uu[idx, km], c, uu[idx, kp]
    fa, fb, fe = val[idx, km], best, val[idx, kp]
    with np.errstate(all="ignore"):
        num = (b - a) ** 2 * (fb - fe) - (b - e) ** 2 * (fb - fa)
        den = (b - a) * (fb - fe) - (b - e) * (fb - fa)
        uv = b - 0.5 * num / den
    ok = inner & np.isfinite(uv) & (den != 0.0) & np.isfinite(fa + fe)
    if not ok.any():
        return best, c
    uv = np.where(ok, np.clip(uv, a, e), c)
    with np.errstate(all="ignore"):
        vv = distance(robot.platform_pose(sampling.positions_at(cp, uv[:, None]))[0])[:, 0]
    use = ok & np.isfinite(vv) & (vv < best)
    return np.where(use, vv, best), np.where(use, uv, c)
