"""The CFM right-hand side, its Jacobians and the atmosphere."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from fahv_analysis.model import (
    cfm_jacobians,
    cfm_rhs,
    dynamic_pressure_and_mach,
    forces_and_moments,
)
from fahv_analysis.model import vector as pv

from .strategies import admissible_inputs, admissible_states


def test_packed_offsets_match_layout(params):
    offsets = pv.packed_offsets()
    assert sum(n for _, n in pv.PACKED_KEYS) == pv.N_PACKED
    expected = {
        "mass.m": pv.M,
        "mass.Iyy": pv.IYY,
        "geometry.S": pv.S,
        "geometry.cbar": pv.CBAR,
        "geometry.zT": pv.ZT,
        "atmosphere.rho0": pv.RHO0,
        "atmosphere.h0": pv.H0,
        "atmosphere.hs": pv.HS,
        "atmosphere.g": pv.G,
        "atmosphere.gamma_air": pv.GAMMA_AIR,
        "atmosphere.R_air": pv.R_AIR,
        "atmosphere.layer_base_altitude": pv.LAYER_BASE,
        "atmosphere.layer_base_temperature": pv.LAYER_TEMP,
        "atmosphere.layer_lapse_rate": pv.LAYER_LAPSE,
        "lift.CL_alpha": pv.CL_ALPHA,
        "lift.CL_delta_e": pv.CL_DE,
        "lift.CL_delta_c": pv.CL_DC,
        "lift.CL_tau1": pv.CL_TAU1,
        "lift.CL_tau2": pv.CL_TAU2,
        "lift.CL_0": pv.CL_0,
        "drag.CD_alpha2": pv.CD_ALPHA2,
        "drag.CD_alpha": pv.CD_ALPHA,
        "drag.CD_delta_e2": pv.CD_DE2,
        "drag.CD_delta_e": pv.CD_DE,
        "drag.CD_delta_c2": pv.CD_DC2,
        "drag.CD_delta_c": pv.CD_DC,
        "drag.CD_alpha_delta_e": pv.CD_ALPHA_DE,
        "drag.CD_alpha_delta_c": pv.CD_ALPHA_DC,
        "drag.CD_tau2": pv.CD_TAU2,
        "drag.CD_0": pv.CD_0,
        "moment.CM_alpha2": pv.CM_ALPHA2,
        "moment.CM_alpha": pv.CM_ALPHA,
        "moment.CM_delta_e": pv.CM_DE,
        "moment.CM_delta_c": pv.CM_DC,
        "moment.CM_tau1": pv.CM_TAU1,
        "moment.CM_tau2": pv.CM_TAU2,
        "moment.CM_0": pv.CM_0,
        "thrust.CTphi_alpha": pv.CTPHI_ALPHA,
        "thrust.CTphi_alpha2": pv.CTPHI_ALPHA2,
        "thrust.CTphi_alpha3": pv.CTPHI_ALPHA3,
        "thrust.CTphi_alpha_M": pv.CTPHI_ALPHA_M,
        "thrust.CTphi_alpha_tau1": pv.CTPHI_ALPHA_TAU1,
        "thrust.CTphi_M": pv.CTPHI_M,
        "thrust.CTphi_tau1_2": pv.CTPHI_TAU1_2,
        "thrust.CTphi_tau1": pv.CTPHI_TAU1,
        "thrust.CTphi_0": pv.CTPHI_0,
        "thrust.CT_alpha": pv.CT_ALPHA,
        "thrust.CT_alpha2": pv.CT_ALPHA2,
        "thrust.CT_alpha3": pv.CT_ALPHA3,
        "thrust.CT_M": pv.CT_M,
        "thrust.CT_tau1": pv.CT_TAU1,
        "thrust.CT_0": pv.CT_0,
        "canard.k_ec0": pv.K_EC,
        "flexible.omega": pv.OMEGA,
        "flexible.zeta": pv.ZETA,
        "flexible.E1": pv.E1,
        "flexible.E2": pv.E2,
        "flexible.CN_alpha": pv.CN_ALPHA,
        "flexible.CN_delta_e": pv.CN_DE,
        "flexible.CN_delta_c": pv.CN_DC,
        "flexible.CN_tau1": pv.CN_TAU1,
        "flexible.CN_tau2": pv.CN_TAU2,
        "flexible.CN_0": pv.CN_0,
    }
    assert offsets == expected
    p = pv.pack_parameters(params)
    assert p[pv.M] == params.mass.m
    assert p[pv.CN_0 + 2] == params.flexible.CN_0[2]
    assert p[pv.LAYER_LAPSE + 3] == params.atmosphere.layer_lapse_rate[3]


def test_atmosphere_at_nominal(params, packed):
    qbar, mach = dynamic_pressure_and_mach(7846.0, 85000.0, packed)
    assert qbar == pytest.approx(0.5 * 6.7429e-5 * 7846.0**2, rel=1e-14)
    # 1976 standard atmosphere at 85 kft (25.9 km): T = 222.6 K -> a = 981 ft/s
    assert mach == pytest.approx(7846.0 / 981.2, rel=2e-3)


@given(
    V1=st.floats(7500, 11000),
    dV=st.floats(1.0, 500.0),
    h=st.floats(70000, 135000),
    dh=st.floats(1.0, 5000.0),
)
def test_qbar_increases_with_V_and_decreases_with_h(packed, V1, dV, h, dh):
    q = dynamic_pressure_and_mach(np.array([V1, V1 + dV, V1]), np.array([h, h, h + dh]), packed)[0]
    assert q[1] > q[0]
    assert q[2] < q[0]


@given(x=admissible_states(n=16), u=admissible_inputs(n=16))
def test_dynamics_finite_over_admissible_box(packed, x, u):
    f = cfm_rhs(x, u, packed)
    assert f.shape == (16, 11)
    assert np.all(np.isfinite(f))
    forces = forces_and_moments(x, u, packed)
    assert np.all(np.isfinite(forces.thrust)) and np.all(forces.qbar > 0)


def test_broadcasting_over_leading_dimensions(packed, rng):
    x0 = np.array([7846.0, 85000.0, 0.0, 0.06, 0.0, 0.5, -0.05, -0.03, 0.0, 0.0, 0.0])
    x = x0 + rng.normal(size=(3, 4, 11)) * np.array(
        [10, 100, 1e-3, 1e-3, 1e-3, 0.1, 0.1, 0.1, 1, 1, 1]
    )
    u = np.array([0.3, 0.1])
    f = cfm_rhs(x, u, packed)
    assert f.shape == (3, 4, 11)
    for i in range(3):
        for j in range(4):
            np.testing.assert_array_equal(f[i, j], cfm_rhs(x[i, j], u, packed))
    with pytest.raises(ValueError, match="trailing dimension 11"):
        cfm_rhs(x[..., :10], u, packed)


def test_rhs_matches_equations_of_motion_at_a_point(params, packed):
    # independent evaluation of (1)-(6) from the force function
    x = np.array([8000.0, 90000.0, 0.01, 0.05, 0.02, 0.4, -0.03, -0.02, 0.1, -0.2, 0.3])
    u = np.array([0.5, 0.05])
    F = forces_and_moments(x, u, packed)
    m, g, Iyy = params.mass.m, params.atmosphere.g, params.mass.Iyy
    V, gam, a = x[0], x[2], x[3]
    gd = (F.lift + F.thrust * np.sin(a)) / (m * V) - g * np.cos(gam) / V
    om = np.array(params.flexible.omega)
    ze = np.array(params.flexible.zeta)
    expected = np.concatenate(
        [
            [
                (F.thrust * np.cos(a) - F.drag) / m - g * np.sin(gam),
                V * np.sin(gam),
                gd,
                x[4] - gd,
                F.moment / Iyy,
            ],
            x[8:11],
            -2 * ze * om * x[8:11] - om**2 * x[5:8] + F.modal_forces,
        ]
    )
    np.testing.assert_allclose(cfm_rhs(x, u, packed), expected, rtol=1e-14, atol=1e-14)


def _central_jacobian(x, u, p):
    """Five-point central differences with a relative step per variable (4th order: the
    truncation error is negligible and the rounding error ~ eps / step)."""
    n, m = len(x), len(u)
    z = np.concatenate([x, u])
    J = np.zeros((11, n + m))

    def f(zz):
        return cfm_rhs(zz[:n], zz[n:], p)

    for j in range(n + m):
        hj = 1e-3 * max(abs(z[j]), 1e-3)
        e = np.zeros(n + m)
        e[j] = hj
        J[:, j] = (8 * (f(z + e) - f(z - e)) - (f(z + 2 * e) - f(z - 2 * e))) / (12 * hj)
    return J[:, :n], J[:, n:]


# a corner of the admissible box where d alpha'/d phi (4.8e-6) is tiny next to the terms
# of alpha' = Q - gamma' (~0.17): the central difference with h = 1e-6 carries a rounding
# error of ~1e-16 * 0.17 / 1e-6, about 1e-6 of the row's largest entry
_ROUNDING_CORNER = (
    np.array([7.5e3, 1.35e5, 5.24e-2, -2.1825e-2, 1.746e-1, 2.0, 2.0, 2.0, 20.0, 20.0, 20.0]),
    np.array([0.1, -0.3491]),
)


@example(x=_ROUNDING_CORNER[0], u=_ROUNDING_CORNER[1])
@given(x=admissible_states(), u=admissible_inputs())
def test_jacobians_agree_with_central_differences(packed, x, u):
    A, B = cfm_jacobians(x, u, packed)
    Ac, Bc = _central_jacobian(x, u, packed)
    # relative to the size of each row's entries
    for exact, approx in ((A, Ac), (B, Bc)):
        scale = np.maximum(np.abs(exact).max(axis=1, keepdims=True), 1e-12)
        assert np.max(np.abs(exact - approx) / scale) < 1e-6


def test_jacobians_batched_shape(packed, nominal_trim):
    x = np.stack([nominal_trim.state] * 5)
    A, B = cfm_jacobians(x, nominal_trim.input, packed)
    assert A.shape == (5, 11, 11) and B.shape == (5, 11, 2)
    np.testing.assert_array_equal(A[0], A[4])


def test_open_loop_eigenvalues_at_nominal_trim(packed, nominal_trim, params):
    A, _ = cfm_jacobians(nominal_trim.state, nominal_trim.input, packed)
    ev = np.linalg.eigvals(A)
    unstable = ev[ev.real > 1e-6]
    assert len(unstable) == 1 and abs(unstable[0].imag) < 1e-12
    assert unstable[0].real == pytest.approx(1.9, abs=0.1)  # short period (SPEC 3.4)
    for w, z in zip(params.flexible.omega, params.flexible.zeta, strict=True):
        k = np.argmin(np.abs(np.abs(ev) - w) + 1e3 * (np.abs(ev.imag) < 1))
        wn = abs(ev[k])
        zeta = -ev[k].real / wn
        assert wn == pytest.approx(w, rel=0.01)
        assert zeta == pytest.approx(z, abs=0.005)
