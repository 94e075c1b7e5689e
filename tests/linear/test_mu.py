"""The D-scaling bound of the structured singular value (multiloop disk margins)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from fahv_analysis.linear.margins import _mu_upper_numeric, mu_upper_bound

_entries = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)


@st.composite
def complex_matrices(draw, n=2):
    re = draw(hnp.arrays(np.float64, (n, n), elements=_entries))
    im = draw(hnp.arrays(np.float64, (n, n), elements=_entries))
    return re + 1j * im


def _scaled_norms(M: np.ndarray, d: np.ndarray) -> np.ndarray:
    N = np.empty((len(d), 2, 2), complex)
    N[:, 0, 0] = M[0, 0]
    N[:, 1, 1] = M[1, 1]
    N[:, 0, 1] = d * M[0, 1]
    N[:, 1, 0] = M[1, 0] / d
    return np.linalg.norm(N, ord=2, axis=(1, 2))


def _dense_search(M: np.ndarray) -> float:
    """min over d of sigma_max(diag(d, 1) M diag(1/d, 1)): a dense log-grid of d in
    [1e-8, 1e8], then a dense grid around its best point (the minimum can be a kink)."""
    x = np.linspace(-8.0, 8.0, 4001)
    s = _scaled_norms(M, 10.0**x)
    k = int(np.argmin(s))
    x2 = np.linspace(x[max(k - 2, 0)], x[min(k + 2, len(x) - 1)], 4001)
    return float(min(s[k], _scaled_norms(M, 10.0**x2).min()))


@given(M=complex_matrices())
def test_closed_form_is_the_optimal_scaling(M):
    mu = float(mu_upper_bound(M))
    assert mu <= _dense_search(M) * (1 + 1e-9) + 1e-12
    # the dense search approaches the infimum from above (an infimum at d -> 0 or inf is
    # reached to within the search range, d in [1e-8, 1e8])
    assert _dense_search(M) <= mu * (1 + 1e-4) + 2e-8 * (1.0 + np.linalg.norm(M, 2))


@given(M=complex_matrices(), d=st.floats(-6.0, 6.0))
def test_bound_is_invariant_under_diagonal_scaling_and_bracketed(M, d):
    mu = float(mu_upper_bound(M))
    D = np.diag([np.exp(d), 1.0])
    assert float(mu_upper_bound(D @ M @ np.linalg.inv(D))) == pytest.approx(mu, rel=1e-9, abs=1e-12)
    # rho(M) <= mu <= sigma_max(M), and mu >= max |m_ii| (diagonal perturbations)
    # (eigenvalues of a nearly defective matrix are computed to ~sqrt(eps) |M| only)
    rho = max(abs(np.linalg.eigvals(M)))
    assert rho <= mu * (1 + 1e-9) + 1e-7 * np.linalg.norm(M, 2)
    assert mu <= np.linalg.norm(M, 2) * (1 + 1e-9) + 1e-12
    assert max(abs(M[0, 0]), abs(M[1, 1])) <= mu * (1 + 1e-9) + 1e-12


@given(M=complex_matrices())
def test_numeric_path_agrees_with_the_closed_form(M):
    assert _mu_upper_numeric(M) == pytest.approx(float(mu_upper_bound(M)), rel=1e-6, abs=1e-9)


def test_batched_and_scalar_blocks():
    rng = np.random.default_rng(3)
    M = rng.normal(size=(5, 2, 2)) + 1j * rng.normal(size=(5, 2, 2))
    np.testing.assert_allclose(mu_upper_bound(M), [mu_upper_bound(m) for m in M])
    assert float(mu_upper_bound(np.array([[3 - 4j]]))) == pytest.approx(5.0)
    M3 = rng.normal(size=(3, 3)) + 1j * rng.normal(size=(3, 3))
    mu3 = float(mu_upper_bound(M3))
    assert max(abs(np.linalg.eigvals(M3))) <= mu3 * (1 + 1e-9) <= np.linalg.norm(M3, 2) * (1 + 1e-6)
    with pytest.raises(ValueError, match="square"):
        mu_upper_bound(np.ones((2, 3)))


def test_against_slycot_ab13md():
    from slycot import ab13md

    rng = np.random.default_rng(7)
    for _ in range(20):
        M = rng.normal(size=(2, 2)) + 1j * rng.normal(size=(2, 2))
        ref = ab13md(M, np.array([1, 1]), np.array([2, 2]))[0]
        assert float(mu_upper_bound(M)) == pytest.approx(ref, rel=1e-6)


def _lmi_bound(M: np.ndarray) -> float:
    """sigma_max(D M D^-1) <= g  <=>  M^H X M <= g^2 X with X = D^2 > 0 diagonal: bisection
    on g, each step the largest t with g^2 X - M^H X M >= t I (trace of X fixed), feasible
    iff t > 0; cvxpy with Clarabel."""
    import cvxpy as cp

    x = cp.Variable(2)
    t = cp.Variable()

    def feasible(g: float) -> bool:
        X = cp.diag(x)
        lhs = g * g * X - M.conj().T @ X @ M
        cons = [0.5 * (lhs + lhs.H) >> t * np.eye(2), x >= 0, cp.sum(x) == 1]
        prob = cp.Problem(cp.Maximize(t), cons)
        prob.solve(solver=cp.CLARABEL)
        assert prob.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE), prob.status
        return t.value > 1e-9

    lo, hi = 0.0, float(np.linalg.norm(M, 2)) * 1.01
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return hi


def test_against_an_lmi_solved_by_clarabel():
    """An independent formulation of the same bound (cvxpy / Clarabel)."""
    pytest.importorskip("cvxpy")
    rng = np.random.default_rng(11)
    for _ in range(3):
        M = rng.normal(size=(2, 2)) + 1j * rng.normal(size=(2, 2))
        assert float(mu_upper_bound(M)) == pytest.approx(_lmi_bound(M), rel=1e-5)
