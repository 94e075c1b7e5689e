"""Frequency responses, exact crossover candidates and the automatic grid."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fahv_analysis.linear.frequency_grid import (
    StateSpaceData,
    automatic_frequency_grid,
    frequency_response,
    invariant_zeros,
    real_axis_candidates,
    unit_gain_candidates,
)
from fahv_analysis.linear.margins import classical_margins


def _ss(tf) -> StateSpaceData:
    s = control.ss(tf)
    return StateSpaceData(s.A, s.B, s.C, s.D)


@settings(max_examples=25)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 8))
def test_modal_and_solve_responses_agree(seed, n):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n)) - 3.0 * np.eye(n)
    sys = StateSpaceData(
        A, rng.normal(size=(n, 2)), rng.normal(size=(2, n)), rng.normal(size=(2, 2))
    )
    w = np.concatenate([[0.0], np.logspace(-2, 3, 50)])
    ref = frequency_response(sys, w, method="solve")
    auto = frequency_response(sys, w)
    scale = np.max(np.abs(ref))
    np.testing.assert_allclose(auto, ref, rtol=1e-8, atol=1e-10 * scale)
    s = sys.response_at(1j * w[7])
    np.testing.assert_allclose(s, ref[7], rtol=1e-10, atol=1e-12 * scale)


def test_defective_system_falls_back_to_solves():
    # a Jordan block: the eigenvector matrix is singular
    A = np.array([[-1.0, 1.0], [0.0, -1.0]])
    sys = StateSpaceData(A, np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]), np.zeros((1, 1)))
    w = np.array([0.0, 0.5, 2.0])
    expected = 1.0 / (1j * w + 1.0) ** 2
    np.testing.assert_allclose(frequency_response(sys, w)[:, 0, 0], expected, rtol=1e-12)


@pytest.mark.parametrize("K", [2.0, 5.0])
def test_crossover_candidates_of_a_third_order_lag(K):
    L = _ss(control.tf([K], [1, 3, 3, 1]))
    assert unit_gain_candidates(L) == pytest.approx([math.sqrt(K ** (2 / 3) - 1)], rel=1e-9)
    assert real_axis_candidates(L) == pytest.approx([math.sqrt(3.0)], rel=1e-9)
    z = invariant_zeros(_ss(control.tf([1, 2], [1, 3, 3, 1])))
    assert z == pytest.approx([-2.0])


def test_grid_shape_and_local_density():
    # two lightly damped modes and a fast pole
    tf = (
        control.tf([1], [1, 0.04, 400])
        * control.tf([1e4], [1, 1e3])
        * control.tf([1, 0.2, 2500], [1])
    )
    tf = tf * control.tf([1], [1, 1, 1])
    L = _ss(tf)
    g = automatic_frequency_grid({"L": L})
    w = g.omega
    assert w[0] == 0.0 and np.all(np.diff(w) > 0)
    assert w[1] <= 0.01 * 1.0 and w[-1] >= 10 * 1e3
    for wn, zeta in ((20.0, 0.001), (50.0, 0.002)):
        near = np.sum(np.abs(w - wn) <= 3 * zeta * wn)
        assert near >= 10, (wn, near)


def test_grid_finds_crossovers_even_when_coarse():
    # with one point per decade the exact candidates alone bracket the crossovers
    K = 4.0
    L = _ss(control.tf([K], [1, 3, 3, 1]))
    coarse = automatic_frequency_grid({"L": L}, points_per_decade=1, local_points=3)
    cm = classical_margins(L, coarse)
    assert cm.gain_increase == pytest.approx(8.0 / K, rel=1e-10)
    assert cm.phase_margin_frequency == pytest.approx(math.sqrt(K ** (2 / 3) - 1), rel=1e-10)


def test_bad_arguments():
    sys = _ss(control.tf([1], [1, 1]))
    with pytest.raises(ValueError, match="finite"):
        frequency_response(sys, [np.inf])
    with pytest.raises(ValueError, match="method"):
        frequency_response(sys, [1.0], method="fast")
    with pytest.raises(ValueError, match="shape"):
        StateSpaceData(np.eye(2), np.ones((3, 1)), np.ones((1, 2)), np.zeros((1, 1)))
    with pytest.raises(ValueError, match="points_per_decade"):
        automatic_frequency_grid({"L": sys}, points_per_decade=0)
    with pytest.raises(ValueError, match="SISO"):
        unit_gain_candidates(
            StateSpaceData(np.eye(1), np.ones((1, 2)), np.ones((1, 1)), np.zeros((1, 2)))
        )
