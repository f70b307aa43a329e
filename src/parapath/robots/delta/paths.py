"""Standard pick-and-place paths of the Delta robot: the "Adept cycle".

The industry's benchmark cycle for pick-and-place robots is 25 mm up, 305 mm across, 25 mm
down, and back (12 in across, 1 in up and down). :func:`adept_cycle` gives it as platform
positions at its via points; :func:`via_point_motion` turns via points into a simple
rest-to-rest motion along straight segments (a quintic time law per segment), used by the
checks and the MuJoCo cross-check as a realistic move. The optimised pick-and-place task
(issue 11, item 3) will choose its own timing through the same via points.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from parapath.core.errors import ParapathInputError

__all__ = [
    "ADEPT_ACROSS",
    "ADEPT_HEIGHT",
    "DEFAULT_CYCLE_CENTRE",
    "adept_cycle",
    "segment_durations",
    "via_point_motion",
]

#: Horizontal travel of the Adept cycle, m (305 mm).
ADEPT_ACROSS = 0.305
#: Vertical lift at each end of the Adept cycle, m (25 mm).
ADEPT_HEIGHT = 0.025
#: Centre of the cycle's lower (pick and place) level for the shipped IRB 360 geometry, m:
#: on the axis, 1.1 m below the base plane, where the workspace is well conditioned
#: (singularity measure 0.53 there; on the axis it peaks at 0.55 near z = -1.2 m).
DEFAULT_CYCLE_CENTRE = (0.0, 0.0, -1.1)


def adept_cycle(
    centre: Sequence[float] | np.ndarray = DEFAULT_CYCLE_CENTRE,
    *,
    across: float = ADEPT_ACROSS,
    height: float = ADEPT_HEIGHT,
    direction_deg: float = 0.0,
    closed: bool = True,
) -> np.ndarray:
    """Via points of the Adept cycle (platform centre positions).

    Parameters
    ----------
    centre : array-like, shape (3,), m
        Midpoint between the pick and the place point (both on the lower level).
    across : float, m
        Horizontal distance from pick to place (305 mm).
    height : float, m
        Lift above the pick and place points (25 mm).
    direction_deg : float, deg
        Direction of the horizontal travel, measured from +x about +z.
    closed : bool
        True: the whole cycle there and back, 7 points (pick, up, across, down, up, back,
        down); False: the outbound half, 4 points.

    Returns
    -------
    ndarray, shape (7, 3) or (4, 3), m
    """
    c = np.asarray(centre, dtype=float)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise ParapathInputError(f"centre = {centre!r} must be 3 finite numbers (m)")
    for name, value in (("across", across), ("height", height)):
        if not (np.isfinite(value) and value > 0.0):
            raise ParapathInputError(f"{name} = {value!r} m must be finite and > 0")
    if not np.isfinite(direction_deg):
        raise ParapathInputError(f"direction_deg = {direction_deg!r} must be finite")
    ang = np.radians(direction_deg)
    e = np.array([np.cos(ang), np.sin(ang), 0.0])
    up = np.array([0.0, 0.0, height])
    pick, place = c - 0.5 * across * e, c + 0.5 * across * e
    out = [pick, pick + up, place + up, place]
    if closed:
        out += [place + up, pick + up, pick]
    return np.array(out)


def segment_durations(via: np.ndarray | Sequence[Sequence[float]], total: float) -> np.ndarray:
    """Split a total time over straight segments in proportion to sqrt(length).

    A rest-to-rest segment of length d at a given peak acceleration takes a time
    proportional to sqrt(d); this spreads ``total`` accordingly.

    Parameters
    ----------
    via : array-like, shape (n, 3), m
    total : float, s

    Returns
    -------
    ndarray, shape (n - 1,), s
    """
    v = np.asarray(via, dtype=float)
    if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] < 2:
        raise ParapathInputError(f"via points have shape {v.shape}; need (n >= 2, 3)")
    if not (np.isfinite(total) and total > 0.0):
        raise ParapathInputError(f"total = {total!r} s must be finite and > 0")
    w = np.sqrt(np.linalg.norm(np.diff(v, axis=0), axis=1))
    if not np.all(w > 0.0):
        raise ParapathInputError("two consecutive via points coincide; remove one")
    return total * w / w.sum()


def via_point_motion(
    via: np.ndarray | Sequence[Sequence[float]],
    durations: np.ndarray | Sequence[float],
    t: np.ndarray | Sequence[float],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rest-to-rest motion along straight segments through the via points.

    On segment i, ``p = v_i + (v_{i+1} - v_i) s(u)``, ``u = (t - t_i) / T_i``, with the
    quintic ``s(u) = 10 u^3 - 15 u^4 + 6 u^5`` (zero velocity and acceleration at every via
    point, so the motion is twice continuously differentiable).

    Parameters
    ----------
    via : array-like, shape (n, 3), m
    durations : array-like, shape (n - 1,), s
    t : array-like, shape (m,), s
        Sample times, clipped to [0, sum(durations)].

    Returns
    -------
    (p, p_dot, p_ddot) : ndarrays of shape (m, 3)
        m, m/s, m/s^2.
    """
    v = np.asarray(via, dtype=float)
    dur = np.asarray(durations, dtype=float)
    if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] < 2:
        raise ParapathInputError(f"via points have shape {v.shape}; need (n >= 2, 3)")
    if dur.shape != (v.shape[0] - 1,) or not np.all(np.isfinite(dur) & (dur > 0.0)):
        raise ParapathInputError(
            f"durations = {durations!r} must be {v.shape[0] - 1} finite positive times (s)"
        )
    edges = np.concatenate([[0.0], np.cumsum(dur)])
    tt = np.clip(np.asarray(t, dtype=float).ravel(), 0.0, edges[-1])
    seg = np.clip(np.searchsorted(edges, tt, side="right") - 1, 0, len(dur) - 1)
    big_t = dur[seg]
    u = (tt - edges[seg]) / big_t
    s = u**3 * (10.0 - 15.0 * u + 6.0 * u * u)
    ds = 30.0 * u * u * (1.0 - u) ** 2 / big_t
    dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / big_t**2
    delta = v[seg + 1] - v[seg]
    return v[seg] + s[:, None] * delta, ds[:, None] * delta, dds[:, None] * delta
