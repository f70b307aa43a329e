"""Closed-form inverse kinematics of CaPaMan: crank angles for a platform plane or centre.

:func:`inverse_kinematics_plane` gives the crank angles that put the platform in a plane
(height and two tilts), leg by leg in a working mode (``"acute"`` or ``"obtuse"``);
:func:`inverse_kinematics_position` every assembly whose platform centre is at a point, with
the orientation that the mechanism imposes. Conventions and derivation:
``docs/kinematics.md``; the forward kinematics: :mod:`.kinematics`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...core.errors import ParapathInputError
from .kinematics import LegMode, _motion_core, check_alpha
from .model import Geometry

__all__ = ["IKSolutions", "inverse_kinematics_plane", "inverse_kinematics_position"]


def _modes_array(modes: str | Sequence[LegMode] | np.ndarray, shape: tuple[int, ...]):
    if isinstance(modes, str):
        modes = (modes,) * 3  # type: ignore[assignment]
    arr = np.asarray(modes)
    if arr.dtype.kind in "US":
        bad = [str(m) for m in np.unique(arr) if m not in ("acute", "obtuse")]
        if bad:
            raise ParapathInputError(
                f"leg mode {bad[0]!r} is not allowed: use 'acute' (alpha <= 90 deg) or "
                "'obtuse' (alpha >= 90 deg)"
            )
        arr = arr == "obtuse"
    arr = np.asarray(arr, dtype=bool)
    if arr.shape[-1:] != (3,):
        raise ParapathInputError(f"modes must give one mode per leg, got shape {arr.shape}")
    return np.broadcast_to(arr, (*shape, 3))


def inverse_kinematics_plane(
    geometry: Geometry,
    height: np.ndarray | float,
    pitch: np.ndarray | float,
    roll: np.ndarray | float,
    modes: str | Sequence[LegMode] | np.ndarray = "acute",
) -> tuple[np.ndarray, np.ndarray]:
    """Crank angles from the platform plane, in closed form.

    The platform's third row of R (Z-Y-X angles) does not depend on yaw, so the height of
    ball joint k is ``z_k = height + (-sin(pitch) u_kx + cos(pitch) sin(roll) u_ky)`` and
    ``sin(alpha_k) = (z_k - h) / b``.

    Parameters
    ----------
    geometry : Geometry
    height : array-like, shape (...), m
        Height of the platform centre H above the base plane.
    pitch, roll : array-like, shape (...), rad
        Z-Y-X tilt angles of the platform.
    modes : str or sequence of 3 str or bool array (..., 3)
        Leg working modes, ``"acute"`` (alpha = asin(.), <= 90 deg) or ``"obtuse"``
        (alpha = pi - asin(.)); a bool array means obtuse where True.

    Returns
    -------
    alpha : ndarray, shape (..., 3), rad
        NaN for a leg whose required height is out of reach (|sin alpha| > 1).
    reachable : ndarray of bool, shape (...)
    """
    zc, pt, rl = np.broadcast_arrays(
        np.asarray(height, float), np.asarray(pitch, float), np.asarray(roll, float)
    )
    u = geometry.platform_points
    dzk = -np.sin(pt)[..., None] * u[:, 0] + (np.cos(pt) * np.sin(rl))[..., None] * u[:, 1]
    sin_a = (zc[..., None] + dzk - geometry.bar) / geometry.crank
    ok = np.abs(sin_a) <= 1.0
    with np.errstate(invalid="ignore"):
        base = np.arcsin(np.where(ok, sin_a, np.nan))
    obtuse = _modes_array(modes, zc.shape)
    alpha = np.where(obtuse, np.pi - base, base)
    return alpha, ok.all(axis=-1)


@dataclass(frozen=True)
class IKSolutions:
    """All inverse-kinematics solutions for one target point.

    Attributes
    ----------
    alpha : ndarray, shape (n, 3), rad
        Solutions inside the crank and stroke limits, nearest to the reference first.
    residual : ndarray, shape (n,), m
        |H(alpha) - target| of each solution.
    modes : list of tuple of str
        Leg working modes of each solution.
    """

    alpha: np.ndarray
    residual: np.ndarray
    modes: list[tuple[str, str, str]]


_ALL_MODES = np.array([[(m >> k) & 1 for k in range(3)] for m in range(8)], dtype=bool)


def _check_target_height(geometry: Geometry, tgt: np.ndarray) -> None:
    """Raise if the target height (m) is out of the cranks' reach or on the top singularity."""
    b, h = geometry.crank, geometry.bar
    s_lo, s_hi = np.sin(geometry.alpha_min), np.sin(geometry.alpha_max)
    through_90 = geometry.alpha_min <= np.pi / 2 <= geometry.alpha_max
    zmin = h + b * min(s_lo, s_hi)
    zmax = h + b * (1.0 if through_90 else max(s_lo, s_hi))
    if not (zmin - 1e-12 <= tgt[2] <= zmax + 1e-12):
        raise ParapathInputError(
            f"target height z = {tgt[2] * 1e3:.3f} mm is out of reach: the platform centre "
            f"can be between {zmin * 1e3:.3f} and {zmax * 1e3:.3f} mm within the crank limits"
        )
    if through_90 and np.isclose(tgt[2], zmax, rtol=0.0, atol=1e-9):
        raise ParapathInputError(
            f"target height z = {tgt[2] * 1e3:.3f} mm is the maximum height (all cranks at "
            "90 deg), a singular surface of the map alpha -> H (dz/dalpha = 0); choose a lower z"
        )


def _newton_all_modes(
    geometry: Geometry, tgt: np.ndarray, tol: float, max_iter: int
) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """Newton on H(alpha) = tgt from the eight leg-mode starts at the target height.

    Returns the angles (8, 3) rad, the kinematics there (:func:`._motion_core`), the
    residuals |H - tgt| (8,) m and the condition numbers of dH/dalpha (8,).
    """
    alpha, _ = inverse_kinematics_plane(geometry, np.full(8, tgt[2]), 0.0, 0.0, _ALL_MODES)
    zeros = np.zeros_like(alpha)

    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        # Newton until the step itself is negligible (not merely the residual), so the
        # angles are accurate even where dH/dalpha is ill-conditioned.
        done = np.zeros(8, dtype=bool)
        for _ in range(max_iter):
            k = _motion_core(geometry, alpha, zeros, zeros)
            res = k["centre"] - tgt
            err = np.linalg.norm(res, axis=-1)
            jac = k["position_jacobian"]
            ok = np.isfinite(jac).all(axis=(-2, -1)) & np.isfinite(err)
            ok &= np.linalg.cond(np.where(ok[..., None, None], jac, np.eye(3))) < 1e14
            step = np.zeros_like(alpha)
            step[ok] = np.linalg.solve(jac[ok], res[ok][..., None])[..., 0]
            step = np.clip(step, -0.2, 0.2)
            alpha = np.where((done | ~ok)[..., None], alpha, alpha - step)
            done |= ~ok | ((err < tol) & (np.abs(step).max(axis=-1) < 1e-13))
            if np.all(done):
                break
        k = _motion_core(geometry, alpha, zeros, zeros)
        err = np.linalg.norm(k["centre"] - tgt, axis=-1)
        cond = np.linalg.cond(np.nan_to_num(k["position_jacobian"]))
    return alpha, k, err, cond


def inverse_kinematics_position(
    geometry: Geometry,
    target: np.ndarray | Sequence[float],
    *,
    reference: np.ndarray | Sequence[float] | None = None,
    tol: float = 1e-12,
    max_iter: int = 50,
    singular_cond: float = 1e8,
) -> IKSolutions:
    """Every crank-angle solution that puts the platform centre at ``target``.

    Each of the 2^3 leg working-mode combinations (alpha or pi - alpha per leg) is solved by
    Newton's method on H(alpha) = target with the analytic Jacobian, vectorised over the
    eight starts (the platform centre is three equations in three unknowns; its tilt
    follows). Up to eight solutions can exist; those within the crank and stroke limits
    are returned, nearest to ``reference`` first (default: the middle of the crank range).

    Parameters
    ----------
    geometry : Geometry
    target : array-like, shape (3,), m
        Platform-centre position (x, y, z).
    reference : array-like, shape (3,), rad, optional
    tol : float, m
        Residual below which a Newton run has converged.

    Raises
    ------
    ParapathInputError
        If no solution exists within the limits: the message says whether the height is out
        of reach, the point lies on the singular surface (alpha_k = 90 deg, dz/dalpha = 0),
        or every solution violates a crank or stroke limit.
    """
    tgt = np.asarray(target, dtype=float)
    if tgt.shape != (3,) or not np.all(np.isfinite(tgt)):
        raise ParapathInputError(f"target = {target!r} must be 3 finite numbers (x, y, z in m)")
    _check_target_height(geometry, tgt)
    alpha, k, err, cond = _newton_all_modes(geometry, tgt, tol, max_iter)
    found = np.isfinite(err) & (err < max(tol * 100, 1e-10))
    if not found.any():
        raise ParapathInputError(
            f"target ({', '.join(f'{v * 1e3:.3f}' for v in tgt)}) mm has no assembly: it is "
            "outside the reachable set of the platform centre; move it towards the axis"
        )
    singular = found & (cond > singular_cond)
    regular = found & ~singular
    if not regular.any():
        raise ParapathInputError(
            f"target ({', '.join(f'{v * 1e3:.3f}' for v in tgt)}) mm is on a singular surface "
            f"(Jacobian condition number {cond[found].min():.2e} > {singular_cond:.0e}); move it"
        )
    lo, hi = geometry.alpha_min, geometry.alpha_max
    smin, smax = geometry.stroke_min, geometry.stroke_max
    in_alpha = np.all((alpha >= lo - 1e-12) & (alpha <= hi + 1e-12), axis=-1)
    in_stroke = np.all((k["stroke"] >= smin - 1e-12) & (k["stroke"] <= smax + 1e-12), axis=-1)
    keep = regular & in_alpha & in_stroke
    if not keep.any():
        limit = "crank-angle" if not (regular & in_alpha).any() else "stroke"
        raise ParapathInputError(
            f"target ({', '.join(f'{v * 1e3:.3f}' for v in tgt)}) mm is reachable only outside "
            f"the {limit} limits (alpha in [{np.degrees(lo):g}, {np.degrees(hi):g}] deg, "
            f"s in [{smin * 1e3:g}, {smax * 1e3:g}] mm)"
        )
    sols = alpha[keep]
    # Different starts may converge to the same solution: keep unique ones.
    uniq: list[int] = []
    for i in range(len(sols)):
        if all(np.max(np.abs(sols[i] - sols[j])) > 1e-7 for j in uniq):
            uniq.append(i)
    sols = sols[uniq]
    errs = err[keep][uniq]
    ref = (
        np.full(3, 0.5 * (lo + hi))
        if reference is None
        else check_alpha(reference, "reference").reshape(3)
    )
    order = np.argsort(np.linalg.norm(sols - ref, axis=-1), kind="stable")
    sols, errs = sols[order], errs[order]
    modes = [tuple("obtuse" if a > np.pi / 2 else "acute" for a in row) for row in sols]
    return IKSolutions(alpha=sols, residual=errs, modes=modes)  # type: ignore[arg-type]


# ---------------------------------------------------------------- limits / singularity
