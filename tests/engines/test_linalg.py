"""The dense LU kernels shared by the implicit engines (engines/linalg.py)."""

from __future__ import annotations

import numpy as np
import pytest

from fahv_analysis.simulation.engines.linalg import lu_factor, lu_solve


@pytest.mark.parametrize("n", [1, 2, 7, 30])
def test_lu_solves_like_numpy(n):
    rng = np.random.default_rng(n)
    A = rng.normal(size=(n, n)) + np.diag(rng.uniform(-3, 3, n))
    b = rng.normal(size=n)
    LU, piv, x = A.copy(), np.empty(n, dtype=np.int64), b.copy()
    assert lu_factor(LU, piv)
    lu_solve(LU, piv, x)
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(A @ x, b, rtol=1e-9, atol=1e-12)


def test_pivoting_on_a_zero_leading_entry():
    A = np.array([[0.0, 1.0], [2.0, 3.0]])
    LU, piv, x = A.copy(), np.empty(2, dtype=np.int64), np.array([1.0, 5.0])
    assert lu_factor(LU, piv)
    assert piv[0] == 1
    lu_solve(LU, piv, x)
    np.testing.assert_allclose(x, [1.0, 1.0])


def test_singular_matrix_reported():
    A = np.array([[1.0, 2.0], [2.0, 4.0]])  # the second pivot is exactly 2 - 0.5 * 4 = 0
    assert not lu_factor(A, np.empty(2, dtype=np.int64))
    Z = np.zeros((3, 3))
    assert not lu_factor(Z, np.empty(3, dtype=np.int64))
