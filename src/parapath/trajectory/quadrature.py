"""The time integral of drive quantities: Simpson, with the drive model's switches resolved.

The drive model (:mod:`parapath.actuators`) regularises sgn(omega) over the motor speed
omega_s (1 rpm): the gearbox's power-flow direction and the Coulomb friction switch within
t_s = omega_s / (r |q_ddot|) of every instant where a joint's speed q_dot changes sign. A move
starts and ends at rest with q_ddot != 0, so every drive switches at both rest ends, and a
drive that reverses mid-move switches there too. t_s is 0.05 to 3 ms on the shipped robots,
below the 1 kHz dense grid and far below the optimiser's; composite Simpson sees each switch
as a jump and misses its integral (mostly copper loss) by O(h): 5e-4 relative on the dense
grid and 8e-3 on the optimiser's (CaPaMan, docs/actuators.md, "Quadrature"). The model also
has *kinks* (a jump of the slope: max(p, 0) of the regeneration modes, the gearbox factor
where the effort changes sign), which Simpson misses by O(h^2): 1e-5 on the Delta's dense
grid.

The joint states (effort, speed, acceleration) are smooth there; only the drive model is
sharp. So :func:`drive_integral` integrates by composite Simpson and corrects it over
*windows* of whole Simpson panels (:func:`drive_windows`): the first and last zone of
:data:`ZONE_INTERVALS` grid intervals (or :data:`ZONE_FRACTION` of the move, whichever is
more) at the rest ends, as far on each side of every panel where a joint's q_dot changes sign,
and the panel of every kink; windows that touch are merged. A window's sub-grid has its grid
points as edges, the edges :data:`SWITCH_OFFSETS` around every switch (graded geometrically
from both sides, down to 2^-24 of the grid step, or to t_s / :data:`GRADING_MARGIN` where the
drives' switch speeds are given) and one edge at every kink, located by
:func:`parapath.trajectory.roots.sign_changes` (a kink on the kink value at the interpolated
states, :func:`kink_locator`, so that the edge is where the integrand has its kink);
:data:`GAUSS_POINTS` Gauss-Legendre points per sub-interval, :data:`FINE_GAUSS_POINTS` on the
graded ones and on those that end at a kink. The states at the nodes are interpolated from the
nearest grid samples (Lagrange, degree :data:`INTERPOLATION_DEGREE`): no extra dynamics. The
correction is that rule minus Simpson over the window (docs/actuators.md, "Quadrature").

The rule's value depends on the positions of the switches and kinks only through its own
error (the integrand is continuous there), so the exact derivatives hold the windows fixed
(:meth:`DriveWindows.correction_partials`); at a kink that dependence is the Gauss error of
the two sub-intervals ending at it, hence the higher-order rule there.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
from scipy import sparse

from ..core.errors import ParapathInputError
from .roots import lagrange_basis, located_changes, sign_changes

__all__ = [
    "FINE_GAUSS_POINTS",
    "GAUSS_POINTS",
    "GEOMETRIC_LEVELS",
    "GRADING_MARGIN",
    "INTERPOLATION_DEGREE",
    "SWITCH_OFFSETS",
    "ZONE_FRACTION",
    "ZONE_INTERVALS",
    "DriveWindows",
    "KinkValues",
    "drive_integral",
    "drive_windows",
    "kink_locator",
    "simpson_weights",
]

#: ``kinks(tau, q_dot, q_ddot)``: the values whose sign changes are kinks of an integrand.
KinkValues = Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, ...]]

#: Fewest grid intervals at each end integrated on the graded sub-grid (even: whole Simpson
#: panels), and reached on each side of a mid-move switch. Beyond, Simpson integrates the
#: rest of the switch (1 - |sgn| ~ (t_s / t)^2 / 2 away from it).
ZONE_INTERVALS = 16
#: ... and at least this fraction of the move: on fine grids the zone keeps its length in
#: time, so that what Simpson integrates beyond it, and its error, is the same function on
#: a grid and on one twice as fine (the dense check's error estimate holds).
ZONE_FRACTION = 1.0 / 32.0
#: Degree of the interpolation of the states at the sub-grid's nodes (the k + 1 nearest
#: samples).
INTERPOLATION_DEGREE = 8
#: Halvings of the grid step towards a switch (down to 2^-24 of the grid step).
GEOMETRIC_LEVELS = 24
#: With the drives' switch speeds known (``switch_speed``), the grading around a switch
#: stops at its switch time t_s / GRADING_MARGIN (the regularised sign is smooth below that
#: scale: its poles are at +-i t_s).
GRADING_MARGIN = 64.0
#: Gauss-Legendre points per sub-interval ...
GAUSS_POINTS = 3
#: ... and per sub-interval shorter than half a grid step (the geometric grading at a
#: switch, where the regularised sign varies within t_s: with 3 points its error is of the
#: order 1e-8 and does not fall with h, the grading being self-similar) or ending at a kink
#: (the kink's edge moves with the design, and the rule's dependence on it is the Gauss error
#: of these two sub-intervals, which the exact derivatives leave out; module docstring).
FINE_GAUSS_POINTS = 4
_SIDE = np.concatenate([2.0 ** -np.arange(GEOMETRIC_LEVELS, 0, -1), [1.0, 1.5, 2.0]])
#: Sub-grid edges around a switch at c, in grid steps from c: 0, +-2^-l (l = 1 ..
#: GEOMETRIC_LEVELS), +-1, +-1.5, +-2 (the window's grid points are edges as well).
SWITCH_OFFSETS = np.concatenate([-_SIDE[::-1], [0.0], _SIDE])
SWITCH_OFFSETS.setflags(write=False)


def _degree(n_samples: int) -> int:
    """The interpolation degree on a grid of n_samples: INTERPOLATION_DEGREE, or fewer."""
    return min(INTERPOLATION_DEGREE, n_samples - 1)


def _zone_size(n_samples: int) -> int:
    """Intervals per end zone on a grid of n_samples: ZONE_INTERVALS or ZONE_FRACTION of the
    grid, whichever is more, or fewer (even) on a grid too short for two zones."""
    k = max(ZONE_INTERVALS, int(ZONE_FRACTION * (n_samples - 1)))
    k = min(k, (n_samples - 1) // 2)
    return k - (k % 2)


@lru_cache(maxsize=32)
def simpson_weights(n_samples: int) -> np.ndarray:
    """Composite Simpson weights for n (odd) uniform samples with unit spacing, (n,).

    (1, 4, 2, 4, ..., 2, 4, 1) / 3; the same rule as ``scipy.integrate.simpson`` for odd n
    (checked in the tests), as a vector so that the quadrature is one matrix product.
    """
    if n_samples < 3 or n_samples % 2 == 0:
        raise ParapathInputError(f"n_samples = {n_samples} must be odd and >= 3 for Simpson")
    w = np.full(n_samples, 2.0)
    w[1::2] = 4.0
    w[0] = w[-1] = 1.0
    w /= 3.0
    w.setflags(write=False)
    return w


@dataclass(frozen=True, eq=False)
class DriveWindows:
    """The graded windows of the drive quadrature of P sampled moves on one grid
    (:func:`drive_windows`), over every window of every design at once.

    Attributes
    ----------
    n_samples : int
        The grid (N odd).
    n_designs : int
        P.
    design, sample : ndarray (Q,) of int
        Design and grid index of the samples the windows use (their own and those their
        nodes are interpolated from): the states :meth:`correction` takes.
    simpson : ndarray (Q,)
        Composite Simpson weights of those samples within their windows (unit spacing;
        0 outside).
    node_design : ndarray (K,) of int
        The design of every node of the graded sub-grids.
    node_weight : ndarray (K,)
        Its weight (unit spacing: the integral is h sum w f).
    node_samples : ndarray (K, k + 1) of int
        The window samples (indices into the Q) each node is interpolated from ...
    node_basis : ndarray (K, k + 1)
        ... and their Lagrange weights (degree k): the states at the nodes are linear in the
        samples' (:attr:`interpolation`).
    positions : ndarray (C, 2)
        The mid-move switches and kinks found: design and position (grid steps).
    """

    n_samples: int
    n_designs: int
    design: np.ndarray
    sample: np.ndarray
    simpson: np.ndarray
    node_design: np.ndarray
    node_weight: np.ndarray
    node_samples: np.ndarray
    node_basis: np.ndarray
    positions: np.ndarray

    @property
    def interpolation(self) -> sparse.csr_matrix:
        """The states at the nodes from those at the window samples, (K, Q)."""
        return self._interpolation

    @cached_property
    def _interpolation(self) -> sparse.csr_matrix:
        k1 = self.node_basis.shape[1]
        return sparse.csr_matrix(
            (
                self.node_basis.ravel(),
                self.node_samples.ravel(),
                np.arange(0, self.node_basis.size + 1, k1),
            ),
            shape=(self.node_weight.size, self.sample.size),
        )

    def gather(self, a: np.ndarray) -> np.ndarray:
        """The window samples (n, Q) of grid states a (n, P, N)."""
        return a[:, self.design, self.sample]

    def node_states(
        self, tau: np.ndarray, q_dot: np.ndarray, q_ddot: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The states (n, K) at the nodes from those (n, Q) at the window samples."""
        n = tau.shape[0]
        stacked = np.concatenate([tau, q_dot, q_ddot], axis=0)  # (3 n, Q)
        at_nodes = np.asarray(self._interpolation @ stacked.T).T  # (3 n, K)
        return at_nodes[:n], at_nodes[n : 2 * n], at_nodes[2 * n :]

    def correction(
        self,
        integrand: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
        tau: np.ndarray,
        q_dot: np.ndarray,
        q_ddot: np.ndarray,
        duration: np.ndarray,
    ) -> np.ndarray:
        """What the graded windows add to composite Simpson, (..., P).

        Parameters
        ----------
        integrand : callable
            As in :func:`drive_integral` (pointwise in the samples).
        tau, q_dot, q_ddot : ndarray (n, Q)
            The joint states at the window samples (:meth:`gather`).
        duration : ndarray (P,), s

        Returns
        -------
        ndarray (..., P)
            h (graded rule - Simpson) summed over each design's windows, in the integrand's
            unit times s.
        """
        h = np.asarray(duration, dtype=float) / (self.n_samples - 1)
        f_samples = integrand(tau[:, None], q_dot[:, None], q_ddot[:, None])[..., 0, :]
        nodes = self.node_states(tau, q_dot, q_ddot)
        f_nodes = integrand(*(a[:, None] for a in nodes))[..., 0, :]
        graded = _sum_by(self.node_design, f_nodes * self.node_weight, self.n_designs)
        simpson = _sum_by(self.design, f_samples * self.simpson, self.n_designs)
        return (graded - simpson) * h

    def correction_partials(
        self,
        partials: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
        tau: np.ndarray,
        q_dot: np.ndarray,
        q_ddot: np.ndarray,
    ) -> np.ndarray:
        """The derivative of :meth:`correction` / h with respect to the window samples'
        states (the windows held fixed: moving a switch's edges changes the rule's error
        only).

        The nodes' states are linear in the samples' (``interpolation``), so the derivative
        with respect to sample q is sum_m w_m f'(z_m) L_mq - s_q f'(q).

        Parameters
        ----------
        partials : callable
            ``partials(tau, q_dot, q_ddot)`` of joint-first arrays (n, P, M) returns the
            integrand's partial derivatives (3, n, P, M) with respect to each joint's tau,
            q_dot and q_ddot (pointwise in the samples).
        tau, q_dot, q_ddot : ndarray (n, Q)
            The states at the window samples (:meth:`gather`).

        Returns
        -------
        ndarray (3, n, Q)
            Multiply by h = T / (N - 1) of the sample's design for the derivative of the
            correction itself.
        """
        at_samples = partials(tau[:, None], q_dot[:, None], q_ddot[:, None])[:, :, 0]
        nodes = self.node_states(tau, q_dot, q_ddot)
        at_nodes = partials(*(a[:, None] for a in nodes))[:, :, 0]  # (3, n, K)
        weighted = (at_nodes * self.node_weight).reshape(-1, self.node_weight.size)
        graded = np.asarray(self.interpolation.T @ weighted.T).T.reshape(at_samples.shape)
        return graded - at_samples * self.simpson


def _sum_by(ids: np.ndarray, values: np.ndarray, n: int) -> np.ndarray:
    """Sums of values (..., K) over the groups ids (K,) in [0, n): (..., n)."""
    lead = values.shape[:-1]
    flat = values.reshape(int(np.prod(lead, dtype=int)), ids.size)
    out = [np.bincount(ids, weights=row, minlength=n) for row in flat]  # the leading terms
    return np.array(out).reshape(*lead, n)


def _grading_floor(
    q_dot: np.ndarray,
    switch_speed: np.ndarray | None,
    row: np.ndarray,
    design: np.ndarray,
    position: np.ndarray,
) -> np.ndarray:
    """The smallest offset (grid steps) of the grading around each switch of
    :func:`drive_windows`, in its order (both rest ends of every design, then the sign
    changes of q_dot (n, P, N): rows, designs, positions (C,)), as a column (2 P + C, 1): t_s /
    GRADING_MARGIN, with t_s = switch_speed / |slope| and the slope of q_dot per grid step
    from its samples; the sharpest joint at a rest end. 0 (every level) without
    switch_speed."""
    n, n_pop, n_t = q_dot.shape
    if switch_speed is None or n_t < 2:
        return np.zeros((2 * n_pop + row.size, 1))
    speed = np.asarray(switch_speed, dtype=float).reshape(n, 1)

    def t_s(v: np.ndarray, slope: np.ndarray) -> np.ndarray:  # inf where q_dot is flat
        out = np.divide(v, slope, out=np.full(slope.shape, np.inf), where=slope > 0.0)
        return np.where(v == 0.0, 0.0, out)

    start = t_s(speed, np.abs(q_dot[..., 1] - q_dot[..., 0])).min(axis=0)  # (P,)
    end = t_s(speed, np.abs(q_dot[..., -1] - q_dot[..., -2])).min(axis=0)
    i = np.clip(position.astype(int), 0, n_t - 2)
    mid = t_s(speed[row, 0], np.abs(q_dot[row, design, i + 1] - q_dot[row, design, i]))
    return np.concatenate([start, end, mid])[:, None] / GRADING_MARGIN


def _gauss_nodes(
    a: np.ndarray, b: np.ndarray, win: np.ndarray, points: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes, weights and windows (S points,) of sub-intervals [a, b] (S,)
    of the windows win (S,)."""
    x, wx = np.polynomial.legendre.leggauss(points)
    half = 0.5 * (b - a)[:, None]
    z = (0.5 * (a + b)[:, None] + half * x).ravel()
    return z, (half * wx).ravel(), np.repeat(win, points)


def _runs(flag: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The runs of True panels of flag (P, n_panels): design, first and last + 1 panel, in
    design order."""
    step = np.diff(np.pad(flag, ((0, 0), (1, 1))).astype(np.int8), axis=1)
    design, first = np.nonzero(step == 1)
    return design, first, np.nonzero(step == -1)[1]


def drive_windows(
    q_dot: np.ndarray,
    kinks: tuple[np.ndarray, ...] = (),
    at: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None,
    switch_speed: np.ndarray | None = None,
) -> DriveWindows:
    """The graded windows of :func:`drive_integral` for sampled moves.

    Parameters
    ----------
    q_dot : ndarray (n, P, N)
        Joint speeds on the grid: the drive model's switches are at its sign changes (and
        at the rest ends).
    kinks : tuple of ndarray (S, P, N)
        Sampled values whose sign changes are kinks of the integrand
        (:meth:`parapath.actuators.ActuatorSet.kink_values`).
    at : callable, optional
        ``at(row, design, position)``: the kink values between the samples (rows numbered
        through ``kinks``; :func:`kink_locator`), so that each kink is located where the
        integrand has it.
    switch_speed : ndarray (n,), optional
        The joint speed (SI) over which each drive's switch crosses over (omega_s / r): the
        grading around a switch stops at 1/:data:`GRADING_MARGIN` of its switch time
        t_s = switch_speed / |q_ddot| (in grid steps, from the samples' slope), instead of
        2^-GEOMETRIC_LEVELS of the grid step (its default: t_s unknown).

    Returns
    -------
    DriveWindows
        The end zones' panels, as many panels on each side of every switch's panel, and
        the panel of every kink, merged into windows (module docstring).
    """
    _, n_pop, n_t = q_dot.shape
    zone, k = _zone_size(n_t), _degree(n_t)
    reach = max(1, zone // 2)  # panels on each side of a switch's panel
    sw_row, sw_design, sw_pos = located_changes(q_dot, k)
    kn_design, kn_pos = sign_changes(tuple(kinks), k, at=at)
    n_pan = (n_t - 1) // 2
    flag = np.zeros((n_pop, n_pan), dtype=bool)
    if zone >= 2:
        flag[:, : zone // 2] = True
        flag[:, n_pan - zone // 2 :] = True
        for d in range(-reach, reach + 1):
            flag[sw_design, np.clip((sw_pos // 2).astype(int) + d, 0, n_pan - 1)] = True
        flag[kn_design, np.clip((kn_pos // 2).astype(int), 0, n_pan - 1)] = True
    w_design, first, last = _runs(flag)
    lo_w, hi_w = 2 * first, 2 * last  # grid indices of the window ends
    # The samples of each window, and those its nodes are interpolated from (k / 2 beyond).
    lo_s, hi_s = np.maximum(lo_w - k // 2, 0), np.minimum(hi_w + k // 2, n_t - 1)
    count = hi_s - lo_s + 1
    offset = np.concatenate([[0], np.cumsum(count)[:-1]]).astype(int)
    sample_win = np.repeat(np.arange(count.size), count)
    sample = lo_s[sample_win] + np.arange(sample_win.size) - offset[sample_win]
    local = sample - lo_w[sample_win]
    simpson = np.where(local % 2 == 1, 4.0, 2.0) / 3.0
    simpson[(local == 0) | (local == (hi_w - lo_w)[sample_win])] = 1.0 / 3.0
    simpson[(local < 0) | (sample > hi_w[sample_win])] = 0.0
    # Edges: the window's grid points, SWITCH_OFFSETS around every switch (the rest ends and
    # the sign changes of q_dot), the kinks; clipped to the window, sorted, Gauss points.
    designs = np.arange(n_pop) if zone >= 2 else np.zeros(0, dtype=int)
    at_design = np.concatenate([designs, designs, sw_design])
    at_pos = np.concatenate([0.0 * designs, 0.0 * designs + n_t - 1.0, sw_pos])
    key = w_design * (n_t + 1.0) + lo_w
    at_win = np.searchsorted(key, at_design * (n_t + 1.0) + at_pos, side="right") - 1
    kn_win = np.searchsorted(key, kn_design * (n_t + 1.0) + kn_pos, side="right") - 1
    inside = simpson > 0.0
    graded = np.abs(SWITCH_OFFSETS) >= _grading_floor(
        q_dot, switch_speed, sw_row, sw_design, sw_pos
    )
    graded |= SWITCH_OFFSETS == 0.0  # (switches, offsets): the edges kept
    edges = np.concatenate(
        [sample[inside].astype(float), (at_pos[:, None] + SWITCH_OFFSETS)[graded], kn_pos]
    )
    at_win = np.broadcast_to(at_win[:, None], graded.shape)[graded]
    edge_win = np.concatenate([sample_win[inside], at_win, kn_win])
    edges = np.clip(edges, lo_w[edge_win], hi_w[edge_win])
    is_kink = np.zeros(edges.size, dtype=bool)
    is_kink[edges.size - kn_pos.size :] = True
    order = np.lexsort((edges, edge_win))
    edges, edge_win, is_kink = edges[order], edge_win[order], is_kink[order]
    keep = (edge_win[:-1] == edge_win[1:]) & (edges[1:] > edges[:-1])
    at_kink = (is_kink[:-1] | is_kink[1:])[keep]
    a, b, sub_win = edges[:-1][keep], edges[1:][keep], edge_win[:-1][keep]
    # The graded sub-intervals near a switch and those that end at a kink by the
    # higher-order rule (module docstring).
    fine = at_kink | (b - a < 1.0)
    parts = [
        _gauss_nodes(a[sel], b[sel], sub_win[sel], points)
        for sel, points in ((~fine, GAUSS_POINTS), (fine, FINE_GAUSS_POINTS))
    ]
    z, node_weight, node_win = (np.concatenate(t) for t in zip(*parts, strict=True))
    # Each node from the k + 1 samples nearest to it (as sign_changes locates the switches).
    start = np.clip(np.floor(z).astype(int) - k // 2, 0, n_t - 1 - k)
    cols = (offset[node_win] + start - lo_s[node_win])[:, None] + np.arange(k + 1)
    return DriveWindows(
        n_samples=n_t,
        n_designs=n_pop,
        design=w_design[sample_win],
        sample=sample,
        simpson=simpson,
        node_design=w_design[node_win],
        node_weight=node_weight,
        node_samples=cols,
        node_basis=lagrange_basis(z - start, k),
        positions=np.stack(
            [np.concatenate([sw_design, kn_design]), np.concatenate([sw_pos, kn_pos])], axis=-1
        ),
    )


def drive_integral(
    integrand: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    tau: np.ndarray,
    q_dot: np.ndarray,
    q_ddot: np.ndarray,
    duration: np.ndarray,
    kinks: KinkValues | None = None,
    switch_speed: np.ndarray | None = None,
) -> np.ndarray:
    """Integral over [0, T] of a drive quantity of sampled rest-to-rest moves.

    Parameters
    ----------
    integrand : callable
        ``integrand(tau, q_dot, q_ddot)`` of joint-first arrays (n, P, M) returns
        (..., P, M), pointwise in the samples (e.g.
        :meth:`parapath.actuators.ActuatorSet.supply_power`, W).
    tau, q_dot, q_ddot : ndarray (n, P, N)
        Joint effort, speed and acceleration (SI) at N uniform samples over [0, T], N odd,
        at rest at both ends.
    duration : ndarray (P,), s
    kinks : callable, optional
        ``kinks(tau, q_dot, q_ddot)`` returns the values whose sign changes are kinks of the
        integrand, each (S, P, M) (:meth:`parapath.actuators.ActuatorSet.kink_values`),
        found on the grid (:func:`drive_windows`).
    switch_speed : ndarray (n,), optional
        The joint speeds of the integrand's switches (:func:`drive_windows`;
        :attr:`parapath.actuators.ActuatorSet.switch_speed`).

    Returns
    -------
    ndarray (..., P)
        Composite Simpson plus :meth:`DriveWindows.correction` of :func:`drive_windows`
        (the integrand's unit times s).
    """
    n_t = tau.shape[-1]
    h = np.asarray(duration, dtype=float) / (n_t - 1)
    simpson = (integrand(tau, q_dot, q_ddot) @ simpson_weights(n_t)) * h
    if kinks is None:
        win = drive_windows(q_dot, switch_speed=switch_speed)
    else:
        at = kink_locator(tau, q_dot, q_ddot, kinks)
        win = drive_windows(q_dot, kinks(tau, q_dot, q_ddot), at, switch_speed)
    ts, qds, qdds = (win.gather(a) for a in (tau, q_dot, q_ddot))
    return simpson + win.correction(integrand, ts, qds, qdds, duration)


def kink_locator(
    tau: np.ndarray, q_dot: np.ndarray, q_ddot: np.ndarray, kinks: KinkValues
) -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    """``at(row, design, position)`` for :func:`drive_windows`: row ``row`` of the kink values
    ``kinks(...)`` (their rows numbered through the tuple) of the states (n, P, N)
    interpolated at the positions (C,) as the nodes are (the k + 1 nearest samples), so that
    a kink's edge is where the integrand at the nodes has its kink. One call of ``kinks`` on
    every position at once."""
    n_t = tau.shape[-1]
    k = _degree(n_t)

    n = tau.shape[0]
    flat = np.concatenate([tau, q_dot, q_ddot], axis=0).reshape(3 * n, -1)  # (3 n, P N)

    def at(row: np.ndarray, design: np.ndarray, position: np.ndarray) -> np.ndarray:
        start = np.clip(np.floor(position).astype(int) - k // 2, 0, n_t - 1 - k)
        lag = lagrange_basis(position - start, k)  # (C, k + 1)
        cols = (design * n_t + start)[:, None] + np.arange(k + 1)
        states = np.einsum("scj,cj->sc", np.take(flat, cols, axis=1), lag, optimize=False)
        values = kinks(*(states[i * n : (i + 1) * n, None] for i in range(3)))  # (S_j, 1, C)
        return np.concatenate(values, axis=0)[row, 0, np.arange(position.size)]

    return at
