"""The eigenvalues of the compiled singularity measure (``robots/mjcf/_compiled_eig.py``)
against LAPACK (``numpy.linalg.eigvalsh``).

Householder tridiagonalisation and implicit QL are backward stable: every eigenvalue within
a few eps * ||A|| of LAPACK's (tolerance here 1e-13 * ||A||, 450 eps, for k <= 24), on
random symmetric matrices, Gram matrices of rank-deficient blocks (the zero eigenvalues of
free internal motions), matrices already diagonal or tridiagonal, clustered and repeated
eigenvalues, the zero matrix and 1 x 1.
"""

from __future__ import annotations

import numpy as np
import pytest

from parapath.robots.mjcf._compiled_eig import symmetric_eigenvalues


def _eig(a: np.ndarray) -> np.ndarray:
    k = a.shape[0]
    d, e = np.zeros(k), np.zeros(k)
    assert symmetric_eigenvalues(np.tril(a).copy(), d, e)  # the lower triangle only
    return d


def _cases():
    rng = np.random.default_rng(3)
    for k in (1, 2, 3, 5, 12, 20, 24):
        b = rng.normal(size=(k, k))
        yield f"random-{k}", b + b.T
        j = rng.normal(size=(k + 3, k))
        yield f"gram-{k}", j.T @ j
        if k > 2:
            j[:, -2:] = j[:, :2] @ rng.normal(size=(2, 2))  # rank k - 2
            yield f"rank-deficient-{k}", j.T @ j
    yield "diagonal", np.diag([3.0, -1.0, 0.0, 2.0, 2.0])
    t = np.diag(np.arange(6.0)) + np.diag(np.full(5, 1e-3), 1) + np.diag(np.full(5, 1e-3), -1)
    yield "tridiagonal", t
    q, _ = np.linalg.qr(rng.normal(size=(8, 8)))
    yield "clustered", q @ np.diag([1.0, 1.0, 1.0 + 1e-12, 2.0, 2.0, 1e-9, 1e-9, 5.0]) @ q.T
    yield "zero", np.zeros((4, 4))
    j = rng.normal(size=(15, 12)) * np.geomspace(1.0, 1e-6, 12)  # condition 1e6
    yield "ill-conditioned-gram", j.T @ j


@pytest.mark.parametrize(("name", "a"), list(_cases()), ids=[c[0] for c in _cases()])
def test_eigenvalues_agree_with_lapack(name, a):
    ref = np.linalg.eigvalsh(a)
    got = _eig(a)
    assert np.all(np.diff(got) >= 0.0)  # ascending
    scale = max(float(np.max(np.abs(ref))), 1e-300)
    assert np.max(np.abs(got - ref)) <= 1e-13 * scale, name
