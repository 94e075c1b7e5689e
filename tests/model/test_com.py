"""The COM decomposition against the CFM (SPEC 3.5)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given

from fahv_analysis.model import cfm_rhs, com_decomposition, control_direction

from .strategies import admissible_inputs, admissible_states


@given(x=admissible_states(n=8), u=admissible_inputs(n=8))
def test_com_identity_with_rigid_states(packed, x, u):
    x = x.copy()
    x[:, 5:] = 0.0  # eta = 0: the COM is the rigid part of the CFM
    f = cfm_rhs(x, u, packed)
    c = com_decomposition(x, u, packed)
    phi, de, alpha, Q = u[:, 0], u[:, 1], x[:, 3], x[:, 4]
    np.testing.assert_allclose(c.f_V + c.g_V * phi, f[:, 0], rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(c.f_gamma + c.g_gamma * alpha, f[:, 2], rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(c.f_alpha + Q, f[:, 3], rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(c.f_Q + c.g_Q * de, f[:, 4], rtol=1e-12, atol=1e-12)
    # the controller's unknown functions (39)-(41) reproduce the same derivatives
    sgn = -1.0
    np.testing.assert_allclose(c.F_V + phi, f[:, 0], rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(c.F_gamma + alpha, f[:, 2], rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(c.F_alpha + Q, f[:, 3], rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(c.F_Q + sgn * de, f[:, 4], rtol=1e-12, atol=1e-12)


def test_com_ignores_flexible_states(packed, nominal_trim):
    x = nominal_trim.state
    rigid = x.copy()
    rigid[5:] = 0
    a = com_decomposition(x, nominal_trim.input, packed)
    b = com_decomposition(rigid, nominal_trim.input, packed)
    assert a == b


def test_input_gains_at_nominal_trim(packed, nominal_trim):
    c = com_decomposition(nominal_trim.state, nominal_trim.input, packed)
    assert float(c.g_V) == pytest.approx(28.4, rel=0.01)
    assert float(c.g_Q) == pytest.approx(-3.376, rel=0.01)
    # SPEC 6: the true FPA input gain is ~0.07 1/s, far from the unit gain assumed in (39)
    assert float(c.g_gamma) == pytest.approx(0.07, rel=0.05)
    assert control_direction(packed, nominal_trim.state, nominal_trim.input) == -1.0


def test_control_direction_rejects_bad_sign(packed, nominal_trim):
    with pytest.raises(ValueError, match="sgn_q"):
        com_decomposition(nominal_trim.state, nominal_trim.input, packed, sgn_q=0.5)
