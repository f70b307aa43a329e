"""The banded B-spline basis (parapath.trajectory.banded_basis) against the dense one.

Reference: :func:`parapath.trajectory.basis_matrices` (scipy's de Boor evaluation). Both
evaluate the same polynomials with O(10) floating-point operations per value, so they agree
to a few ulps: the tolerance is 1e-13 of the largest value of each derivative order.
"""

from __future__ import annotations

import numpy as np
import pytest

from parapath.trajectory import DEGREE, banded_basis, basis_matrices, knot_vector

TOL = 1e-13


def _grid(n_ctrl: int, seed: int = 0) -> np.ndarray:
    """Uniform samples, every knot (the span convention) and random points."""
    rng = np.random.default_rng(seed)
    return np.concatenate([np.linspace(0.0, 1.0, 201), knot_vector(n_ctrl), rng.random(64)])


@pytest.mark.parametrize("n_ctrl", [5, 6, 8, 13, 32, 100, 200])
def test_banded_equals_dense(n_ctrl):
    u = _grid(n_ctrl)
    banded = banded_basis(n_ctrl, u, max_derivative=4)
    dense = basis_matrices(n_ctrl, u, max_derivative=4)
    assert banded.values.shape == (5, u.size, DEGREE + 1)
    for j in range(5):
        scale = np.abs(dense[j]).max()
        np.testing.assert_allclose(banded.dense()[j], dense[j], rtol=0, atol=TOL * scale)


@pytest.mark.parametrize("n_ctrl", [5, 9, 50])
def test_partition_of_unity_and_support(n_ctrl):
    u = _grid(n_ctrl, seed=1)
    b = banded_basis(n_ctrl, u, max_derivative=3)
    # The basis sums to 1 and its derivatives to 0 (sum of the control points' weights).
    np.testing.assert_allclose(b.values[0].sum(axis=1), 1.0, rtol=0, atol=1e-14)
    for j in (1, 2, 3):
        scale = np.abs(b.values[j]).max()
        np.testing.assert_allclose(b.values[j].sum(axis=1), 0.0, rtol=0, atol=1e-13 * scale)
    assert b.start.min() == 0 and b.start.max() == n_ctrl - DEGREE - 1
    # The span of u: floor(u * n_spans), the last span at u = 1.
    n_spans = n_ctrl - DEGREE
    expected = np.minimum(np.floor(u * n_spans), n_spans - 1).astype(int)
    on_knot = np.isclose(u * n_spans, np.round(u * n_spans), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(b.start[~on_knot], expected[~on_knot])


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="n_ctrl"):
        banded_basis(4, [0.5])
    with pytest.raises(ValueError):
        banded_basis(8, [1.5])
    with pytest.raises(ValueError):
        banded_basis(8, [0.5], max_derivative=5)
