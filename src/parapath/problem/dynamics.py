"""Sampled states through the robot: the numpy per-state dynamics of a problem.

:func:`dynamics` samples a population of design vectors (:class:`.sampling.Sampling`) and
sends every state through the robot protocol's batched ``motion`` (efforts, passive
joints, assembly, singularity measure), the drive model's motor states, and the Cartesian
path constraints (:func:`.path.path_samples`). The result is the state dict that the
energy quadrature (:mod:`.energy`) and the constraint objects (:mod:`.limits`) read. The
compiled kernel fuses the same steps (:mod:`.compiled_eval`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .path import path_samples

if TYPE_CHECKING:
    from .trajectory_problem import TrajectoryProblem

__all__ = ["dynamics", "sampled_states"]


def dynamics(
    problem: TrajectoryProblem,
    x: np.ndarray,
    n_samples: int,
    singularity: bool,
    extra: bool = True,
    u: np.ndarray | None = None,
    path: bool = True,
) -> dict[str, np.ndarray]:
    """Sampled states and the robot's inverse dynamics, joint-first (k, P, N [+ K]).

    Parameters
    ----------
    problem : TrajectoryProblem
    x : ndarray (P, n_var)
        Checked design vectors.
    n_samples : int
        N, the uniform grid (ignored when ``u`` is given).
    singularity : bool
        Also compute the robot's singularity measure.
    extra : bool
        Append the problem's constraint points (K of them) to the grid.
    u : ndarray (L,), optional
        Sample at these normalised times instead of the grid.
    path : bool
        Evaluate the Cartesian path constraints (when the problem has any).

    Returns
    -------
    dict
        ``q``, ``q_dot``, ``q_ddot``, ``q_dddot``, ``tau`` (n, P, N), ``passive``
        (n_p, P, N), ``ok`` (P, N), the robot's extras, the motor states with a drive
        model, the path keys (:func:`.path.path_samples`), and ``singularity`` (1, P, N)
        when asked.
    """
    sampling = problem.sampling
    q, qd, qdd, qddd = sampling.states(x, n_samples, extra, u)
    n, n_pop, n_t = q.shape
    with np.errstate(all="ignore"):
        mo = problem.robot.motion(
            q.reshape(n, -1), qd.reshape(n, -1), qdd.reshape(n, -1), singularity=singularity
        )
    out = {
        "q": q,
        "q_dot": qd,
        "q_ddot": qdd,
        "q_dddot": qddd,
        "tau": mo.tau.reshape(n, n_pop, n_t),
        "passive": mo.passive.reshape(-1, n_pop, n_t),
        "ok": np.asarray(mo.ok).reshape(n_pop, n_t),
    }
    out.update({k: v.reshape(-1, n_pop, n_t) for k, v in mo.extra.items()})
    if problem.actuators is not None:  # motor torque, current and speed (n, P, N)
        out.update(problem.actuators.motor_states(out["tau"], qd, qdd))
    if path and problem.path is not None:
        times = sampling.normalised_times(n_samples, extra) if u is None else u
        out.update(
            path_samples(
                problem.robot,
                sampling,
                problem.path,
                x,
                q,
                out["ok"],
                np.asarray(times, dtype=float),
            )
        )
    if singularity:  # a robot without a singularity measure counts as far from one
        sing = np.ones(n_pop * n_t) if mo.singularity is None else mo.singularity
        out["singularity"] = np.asarray(sing).reshape(1, n_pop, n_t)
    return out


def sampled_states(
    problem: TrajectoryProblem, x: np.ndarray, n_samples: int
) -> dict[str, np.ndarray]:
    """Sampled states of one checked design (1, n_var) on a uniform grid, time-first:
    arrays (N, k), ``ok`` and ``t`` (N,) (:meth:`TrajectoryProblem.states`)."""
    d = dynamics(problem, x, n_samples, singularity=False, extra=False, path=False)
    out = {k: np.moveaxis(v[:, 0], 0, -1) for k, v in d.items() if v.ndim == 3}
    out["ok"] = d["ok"][0]
    out["t"] = np.linspace(0.0, float(x[0, -1]), n_samples)
    return out
