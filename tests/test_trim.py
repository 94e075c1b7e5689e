"""Trim, calibration (SPEC 3.4) and the envelope (SPEC 7.1)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fahv_analysis.model import cfm_rhs
from fahv_analysis.trim import (
    calibrate_modal_offsets,
    calibrated_parameters,
    envelope_grid,
    trim_envelope,
    trim_level_flight,
    trim_points,
)


def test_nominal_trim_reproduces_table2_and_spec_values(params, nominal_trim):
    t = nominal_trim
    np.testing.assert_allclose(t.eta, params.nominal.eta, rtol=0, atol=1e-9)
    assert t.alpha == pytest.approx(0.0606, abs=5e-5)
    assert t.phi == pytest.approx(0.334, abs=5e-4)
    assert t.delta_e == pytest.approx(0.138, abs=5e-4)
    assert t.delta_c == pytest.approx(-0.210, abs=5e-4)
    assert t.residual_norm <= 1e-9
    assert t.ok and t.reason == ""
    # the returned state really is an equilibrium of the CFM
    f = cfm_rhs(t.state, t.input, params)
    assert np.max(np.abs(f[[0, 2, 3, 4, 5, 6, 7, 8, 9, 10]])) < 1e-9
    assert t.authority["phi"]["up_percent"] == pytest.approx(100 * (1.2 - t.phi) / 1.1)


def test_calibration_is_recomputed(params):
    cal = calibrate_modal_offsets(params)
    np.testing.assert_allclose(cal.CN_0, params.flexible.CN_0, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(cal.CN_0, (0.0615, -0.0453, -0.0880), atol=5e-4)
    assert cal.residual_norm < 1e-12


def test_calibration_is_independent_of_stored_offsets(params):
    wrong = params.with_values({"flexible.CN_0": (0.0, 0.0, 0.0)})
    fixed = calibrated_parameters(wrong)
    np.testing.assert_allclose(fixed.flexible.CN_0, params.flexible.CN_0, rtol=1e-12)


def test_envelope_trimmable_points_have_tiny_residual_and_respect_limits(params):
    V, h = envelope_grid(params, 12, 12)
    env = trim_envelope(V, h, params)
    assert env.ok.sum() > 20
    lim, box = params.input_limits, params.envelope
    for pt in env.points:
        if pt.ok:
            assert pt.residual_norm <= 1e-9
            assert lim.phi.contains(pt.phi) and lim.delta_e.contains(pt.delta_e)
            assert box.alpha.contains(pt.alpha) and box.qbar.contains(pt.qbar)
            assert box.mach.contains(pt.mach)
        else:
            assert pt.reason, "a failed point must say why"
            assert pt.violation


def test_failure_reasons_name_the_limit(params):
    low_q = trim_level_flight(7500.0, 135000.0, 0.0, params)
    assert not low_q.ok and low_q.violation in ("qbar", "alpha")
    high_q = trim_level_flight(11000.0, 70000.0, 0.0, params)
    assert not high_q.ok and high_q.violation == "qbar"
    assert "exceeds the upper limit 2200" in high_q.reason


def test_no_convergence_is_reported_not_returned_as_trim(params):
    r = trim_level_flight(
        7846.0,
        85000.0,
        0.0,
        params,
        max_iter=0,
        initial_guess=np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0]),
    )
    assert not r.ok and not r.converged
    assert r.reason.startswith("no convergence")


def test_batched_equals_single(params):
    V = np.array([7846.0, 8500.0, 9000.0])
    h = np.array([85000.0, 90000.0, 95000.0])
    batch = trim_points(V, h, 0.0, params)
    for i in range(3):
        single = trim_level_flight(V[i], h[i], 0.0, params)
        assert single.alpha == pytest.approx(batch[i].alpha, rel=1e-10)
        assert single.phi == pytest.approx(batch[i].phi, rel=1e-10)


@given(gamma=st.floats(-0.03, 0.03))
def test_trim_with_flight_path_angle(params, gamma):
    r = trim_level_flight(7846.0, 85000.0, gamma, params)
    assert r.converged
    f = cfm_rhs(r.state, r.input, params)
    assert abs(f[0]) < 1e-7 and abs(f[2]) < 1e-12


def test_bad_condition_is_rejected(params):
    with pytest.raises(ValueError, match="V must be > 0"):
        trim_level_flight(-1.0, 85000.0, 0.0, params)
    with pytest.raises(ValueError, match="finite"):
        trim_level_flight(float("nan"), 85000.0, 0.0, params)


@pytest.mark.filterwarnings("error")  # numpy's divide/invalid warnings are handled, not shown
def test_no_dynamic_pressure_is_a_reason_not_a_warning(params):
    res = trim_level_flight(7846.0, 1e9, 0.0, params)
    assert not res.ok and not res.converged and res.violation == "qbar"
    assert "qbar = 0 psf" in res.reason and "h = 1e+09 ft" in res.reason
    res = trim_level_flight(1e9, 85000.0, 0.0, params)  # a speed where the model overflows
    assert not res.ok and res.reason
