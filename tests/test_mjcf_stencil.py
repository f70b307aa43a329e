"""The analytic parts of the compiled MJCF stencil (``robots/mjcf/_compiled_stencil.py``).

``tests/test_mjcf_compiled.py`` holds the whole stencil to the stacked central differences
of ``motion``; here the pieces that are no longer differences are checked on their own:
the q_ddot partials are the projected mass matrix ``G^T M G`` (against MuJoCo's kinetic
energy of the closure velocities), and the singularity measure of the Rayleigh quotients
at the base's eigenvectors is the measure there.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from parapath.problem.linearisation import STEP_Q, STEP_RATES
from parapath.robots.mjcf import CAPAMAN_ACTUATED, DELTA_ACTUATED, MjcfModel, shipped_file
from parapath.robots.mjcf._compiled import constraints, kinematics, work
from parapath.robots.mjcf._compiled_stencil import rayleigh_singularity, singularity_vectors
from parapath.robots.mjcf.agreement import check_states

ROBOTS = Path(__file__).resolve().parents[1] / "examples" / "robots"
MODELS = {
    "capaman.xml": lambda: MjcfModel(shipped_file("capaman.xml"), CAPAMAN_ACTUATED),
    "delta.xml": lambda: MjcfModel(shipped_file("delta.xml"), DELTA_ACTUATED),
    "five_bar.xml": lambda: MjcfModel(ROBOTS / "five_bar.xml", ["q1", "q2"], "tip"),
    "stewart.xml": lambda: MjcfModel(
        ROBOTS / "stewart.xml", [f"leg{i}" for i in range(1, 7)], "platform"
    ),
}


def _move(robot):
    """The check move of ``mujoco_agreement`` (21 samples, in order), joint-first (n, 21)."""
    return [a.T[:, :21].copy() for a in check_states(robot, 0)]


@pytest.mark.parametrize("name", sorted(MODELS))
def test_qddot_partials_are_the_projected_mass_matrix(name):
    """d tau / d q_ddot = G^T M G: symmetric, positive definite, and qd^T (G^T M G) qd / 2
    is the kinetic energy of the closure velocities, which ``mechanical_energy`` takes from
    MuJoCo's mass matrix (E(q, qd) - E(q, 0): gravity and springs cancel). Tolerances:
    asymmetry 1e-10 of the largest entry (rounding of the sums; measured <= 4.2e-16), the
    energy 1e-10 of the largest kinetic energy of the move (the rounding of two energies
    that carry the potential; measured <= 4.9e-12, stewart.xml)."""
    robot = MODELS[name]()
    q, qd, qdd = _move(robot)
    span = np.array([j.upper - j.lower for j in robot.actuated])
    steps = np.stack([STEP_Q * span, STEP_RATES * span, STEP_RATES * span])
    r = robot.motion_partials(q, qd, qdd, steps)
    assert r is not None and r["ok"].all()
    mass = np.moveaxis(r["dtau"][:, 2], -1, 0)  # (L, effort j, joint k)
    scale = np.abs(mass).max(axis=(1, 2))
    asym = np.abs(mass - np.swapaxes(mass, 1, 2)).max(axis=(1, 2))
    assert (asym <= 1e-10 * scale).all()
    assert (np.linalg.eigvalsh(0.5 * (mass + np.swapaxes(mass, 1, 2)))[:, 0] > 0.0).all()
    kinetic = 0.5 * np.einsum("lj,ljk,lk->l", qd.T, mass, qd.T)
    energy = robot.mechanical_energy(q.T, qd.T) - robot.mechanical_energy(q.T, 0.0 * qd.T)
    assert np.abs(energy).max() > 0.0
    np.testing.assert_allclose(kinetic, energy, rtol=0.0, atol=1e-10 * np.abs(energy).max())


@pytest.mark.parametrize("name", ["capaman.xml", "stewart.xml"])
def test_rayleigh_measure_is_the_measure_at_the_base(name):
    """At a closed state the eigenvectors of :func:`singularity_vectors` are those of the
    scaled passive Gram matrix (residual <= 1e-10 of its largest eigenvalue; measured
    6.3e-16) and the Rayleigh quotients there give the measure itself (to 1e-12,
    against the eigenvalue ratio: rounding; measured 8.0e-16). On models whose two
    eigenvalues are not repeated (the symmetric Delta falls back to the eigenvalues)."""
    robot = MODELS[name]()
    tree = robot.tree_path.tree
    q, qd, qdd = _move(robot)
    _, ok, qpos, _ = tree.motion(q.T.copy(), qd.T.copy(), qdd.T.copy(), True)
    assert ok.all()
    t = tree.arrays
    w = work(t)
    k = w.gram.shape[0]
    scratch = np.empty((k, k)), np.empty((k, k)), np.empty((k, 1))
    pdof = np.asarray(t.pdof)
    for i in (0, 10, 20):
        kinematics(t, qpos[i], w)
        constraints(t, qpos[i], w)
        vecs = np.zeros((2, k))
        value, known = singularity_vectors(t, w.jac, w, *scratch, vecs)
        assert known
        js = np.asarray(w.jac)[:, pdof] * np.asarray(t.col_scale)[pdof]
        gram = js.T @ js if js.shape[0] >= js.shape[1] else js @ js.T
        lam = np.linalg.eigvalsh(gram)
        for v in vecs:
            assert abs(np.linalg.norm(v) - 1.0) <= 1e-12
            rq = v @ gram @ v
            assert np.linalg.norm(gram @ v - rq * v) <= 1e-10 * lam[-1]
        assert rayleigh_singularity(t, w.jac, vecs) == pytest.approx(value, abs=1e-12)
        assert value == pytest.approx(np.sqrt(lam[k - t.rank] / lam[-1]), abs=1e-12)
