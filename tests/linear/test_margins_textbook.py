"""Classical, delay and disk margins of textbook loops against their analytic values."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from fahv_analysis.linear.frequency_grid import StateSpaceData, automatic_frequency_grid
from fahv_analysis.linear.margins import (
    classical_margins,
    disk_equivalents,
    disk_margin,
    pole_summary,
)


def _ss(tf) -> StateSpaceData:
    s = control.ss(tf)
    return StateSpaceData(s.A, s.B, s.C, s.D)


def _integrator_pade(K: float, T: float) -> StateSpaceData:
    """L = K/s * (1 - sT/2)/(1 + sT/2): an integrator with a first-order Pade delay."""
    return _ss(control.tf([K], [1, 0]) * control.tf([-T / 2, 1], [T / 2, 1]))


def _analyse(L: StateSpaceData):
    grid = automatic_frequency_grid({"L": L})
    return classical_margins(L, grid), disk_margin(L, grid)


def _disk_alpha_brute(K: float, T: float) -> float:
    """alpha = min_w 2|1 + L|/|1 - L| for the integrator-Pade loop, from the closed form of
    L(jw) = (K/w) e^{-j(pi/2 + 2 atan(wT/2))} on a very dense grid (independent path)."""
    w = np.logspace(-4, 5, 400_001)
    r = K / w
    s = np.sin(2.0 * np.arctan(w * T / 2.0))  # -cos(arg L)
    ratio = (1.0 + r * r - 2.0 * r * s) / (1.0 + r * r + 2.0 * r * s)
    return float(2.0 * np.sqrt(ratio.min()))


@pytest.mark.parametrize(("K", "T"), [(2.0, 0.3), (0.5, 1.0), (10.0, 0.01)])
def test_integrator_with_pade_delay(K, T):
    cm, dm = _analyse(_integrator_pade(K, T))
    assert cm.ok and cm.winding_consistent is True
    # |L| = K/w: the gain crossover is at w = K, PM = 90 - 2 atan(KT/2) deg
    pm = 90.0 - 2.0 * math.degrees(math.atan(K * T / 2.0))
    assert cm.phase_margin_frequency == pytest.approx(K, rel=1e-10)
    assert cm.phase_margin == pytest.approx(pm, rel=1e-10)
    # phase -180 deg at w = 2/T where |L| = KT/2: gain increase margin 2/(KT)
    assert cm.gain_increase_frequency == pytest.approx(2.0 / T, rel=1e-10)
    assert cm.gain_increase == pytest.approx(2.0 / (K * T), rel=1e-10)
    assert cm.gain_reduction == 0.0  # an integrator tolerates any gain loss
    assert cm.delay_margin == pytest.approx(math.radians(pm) / K, rel=1e-10)
    assert dm.ok
    assert dm.alpha == pytest.approx(_disk_alpha_brute(K, T), rel=1e-6)


@pytest.mark.parametrize("K", [2.0, 4.0, 7.0])
def test_third_order_lag(K):
    # L = K/(s+1)^3: phase -180 deg at w = sqrt(3) where |L| = K/8; |L| = 1 at
    # w = sqrt(K^(2/3) - 1) with PM = 180 - 3 atan(w)
    cm, dm = _analyse(_ss(control.tf([K], [1, 3, 3, 1])))
    wc = math.sqrt(K ** (2.0 / 3.0) - 1.0)
    pm = 180.0 - 3.0 * math.degrees(math.atan(wc))
    assert cm.gain_increase == pytest.approx(8.0 / K, rel=1e-10)
    assert cm.gain_increase_frequency == pytest.approx(math.sqrt(3.0), rel=1e-10)
    assert cm.phase_margin == pytest.approx(pm, rel=1e-9)
    assert cm.phase_margin_frequency == pytest.approx(wc, rel=1e-9)
    assert cm.delay_margin == pytest.approx(math.radians(pm) / wc, rel=1e-9)
    # L(0) = K > 0: no gain reduction margin
    assert cm.gain_reduction == 0.0
    # python-control's polynomial method finds the same numbers
    gm_pc, pm_pc, _, wpc_pc, wgc_pc, _ = control.stability_margins(control.tf([K], [1, 3, 3, 1]))
    assert cm.gain_increase == pytest.approx(gm_pc, rel=1e-8)
    assert cm.phase_margin == pytest.approx(pm_pc, rel=1e-8)
    assert dm.ok and dm.alpha < 2.0


def test_open_loop_unstable_first_order_has_a_gain_reduction_margin():
    # L = K/(s - a), a > 0: stable iff K > a. L(0) = -K/a, so reducing the gain by a/K
    # destabilises (at w = 0); no gain increase does. |L| = 1 at w = sqrt(K^2 - a^2),
    # PM = atan(w/a)
    K, a = 5.0, 2.0
    cm, dm = _analyse(_ss(control.tf([K], [1, -a])))
    assert cm.ok and cm.open_loop_unstable_poles == 1 and cm.winding_consistent is True
    assert cm.gain_reduction == pytest.approx(a / K, rel=1e-12)
    assert cm.gain_reduction_frequency == 0.0
    assert math.isinf(cm.gain_increase)
    wc = math.sqrt(K * K - a * a)
    assert cm.phase_margin_frequency == pytest.approx(wc, rel=1e-10)
    assert cm.phase_margin == pytest.approx(math.degrees(math.atan(wc / a)), rel=1e-10)
    assert cm.delay_margin == pytest.approx(math.atan(wc / a) / wc, rel=1e-10)
    # S - 1/2 = (s - a - K)/(2 (s - a + K)): peak at w = 0, alpha = 2 (K - a)/(K + a)
    assert dm.alpha == pytest.approx(2.0 * (K - a) / (K + a), rel=1e-10)
    assert dm.frequency == 0.0


def test_integrator_disk_margin_is_the_largest_symmetric_disk():
    # L = K/s: S - 1/2 = (s - K)/(2 (s + K)) is all-pass with gain 1/2, alpha = 2:
    # every gain in (0, inf) and every phase up to 90 deg
    cm, dm = _analyse(_ss(control.tf([3.0], [1, 0])))
    assert dm.alpha == pytest.approx(2.0, rel=1e-12)
    assert dm.gain_low == pytest.approx(0.0, abs=1e-12) and dm.gain_high > 1e12
    assert dm.phase == pytest.approx(90.0, rel=1e-12)
    assert cm.phase_margin == pytest.approx(90.0, rel=1e-12)
    assert math.isinf(cm.gain_increase) and cm.gain_reduction == 0.0


@pytest.mark.parametrize("k", [0.25, 3.0])
def test_static_loop(k):
    L = StateSpaceData(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[k]]))
    dm = disk_margin(L, np.array([0.0, 1.0]))
    assert dm.alpha == pytest.approx(2.0 * (1.0 + k) / abs(1.0 - k), rel=1e-12)


def test_unstable_closed_loop_is_reported_not_measured():
    L = _ss(control.tf([10.0], [1, 3, 3, 1]))  # K = 10 > 8
    cm, dm = _analyse(L)
    assert not cm.ok and "unstable" in cm.reason
    assert math.isnan(cm.phase_margin) and math.isnan(cm.gain_increase)
    assert not dm.ok and math.isnan(dm.alpha) and "unstable" in dm.reason
    # the crossovers are still there for inspection
    assert len(cm.gain_crossovers) == 1


def test_high_frequency_gain_above_one_leaves_no_delay_margin():
    # L = 2 (s + 1)/(s + 4): |L(j inf)| = 2 > 1
    cm, _ = _analyse(_ss(control.tf([2.0, 2.0], [1.0, 4.0])))
    assert cm.ok and cm.delay_margin == 0.0


def test_python_control_disk_margins_agree_on_the_same_grid():
    L = _integrator_pade(2.0, 0.3)
    grid = automatic_frequency_grid({"L": L}).omega
    dm = disk_margin(L, grid)
    alpha_pc, _, _ = control.disk_margins(control.ss(*L.matrices), grid)
    # ours refines the peak between grid points: never larger, and close
    assert dm.alpha <= alpha_pc + 1e-12
    assert dm.alpha == pytest.approx(alpha_pc, rel=1e-3)
    alpha_w, _, _ = control.disk_margins(control.ss(*L.matrices), grid, returnall=True)
    np.testing.assert_allclose(dm.per_frequency, alpha_w, rtol=1e-8)


@given(alpha=st.floats(0.0, 10.0), skew=st.floats(-1.0, 1.0))
def test_disk_equivalents_match_the_perturbation_set(alpha, skew):
    low, high, phase = disk_equivalents(alpha, skew)
    a, b = 0.5 * (1 - skew), 0.5 * (1 + skew)

    def size(f: complex) -> float:  # |d| for which f = (1 + a d)/(1 - b d)
        return abs((f - 1.0) / (a + b * f))

    if 0.0 < low < 1.0:
        assert size(low) == pytest.approx(alpha, rel=1e-9, abs=1e-12)
    if 1.0 < high < math.inf:
        assert size(high) == pytest.approx(alpha, rel=1e-9, abs=1e-12)
    if 0.0 < phase < 180.0:
        assert size(np.exp(1j * math.radians(phase))) == pytest.approx(alpha, rel=1e-7, abs=1e-9)
    if skew == 0.0 and alpha < 2.0:
        assert high == pytest.approx((2 + alpha) / (2 - alpha))
        assert phase == pytest.approx(math.degrees(2 * math.atan(alpha / 2)))


@given(K=st.floats(0.05, 20.0), T=st.floats(0.001, 2.0))
def test_disk_margins_are_never_more_optimistic_than_classical(K, T):
    assume(K * T < 1.99)  # closed loop stable (gain margin 2/(KT) > 1)
    cm, dm = _analyse(_integrator_pade(K, T))
    assert cm.ok and dm.ok
    assert dm.gain_high <= cm.gain_increase * (1 + 1e-9)
    assert dm.gain_low >= cm.gain_reduction * (1 - 1e-9)
    assert dm.phase <= abs(cm.phase_margin) + 1e-9


def test_pole_summary():
    ps = pole_summary(np.array([-1.0 + 10j, -1.0 - 10j, -5.0, -0.1]))
    assert ps.stable and ps.slowest == -0.1
    assert ps.min_damping == pytest.approx(1.0 / math.hypot(1.0, 10.0))
    assert ps.min_damping_frequency == pytest.approx(math.hypot(1.0, 10.0))
    assert not pole_summary(np.array([0.0, -1.0])).stable


def test_bad_arguments_raise():
    L = _integrator_pade(1.0, 0.1)
    with pytest.raises(ValueError, match="increasing"):
        classical_margins(L, np.array([1.0, 0.5]))
    with pytest.raises(ValueError, match="skew"):
        disk_margin(L, np.array([0.0, 1.0]), skew=2.0)
    with pytest.raises(ValueError, match="SISO"):
        mimo = StateSpaceData(np.eye(1), np.ones((1, 2)), np.ones((2, 1)), np.zeros((2, 2)))
        classical_margins(mimo, np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match="non-finite"):
        StateSpaceData(np.array([[np.nan]]), np.ones((1, 1)), np.ones((1, 1)), np.zeros((1, 1)))
