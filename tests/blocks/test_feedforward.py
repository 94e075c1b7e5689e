"""The constrained-ff blocks (fahv_analysis.system.blocks.feedforward) and their design."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fahv_analysis.params.design_ff import ff_design_from_mapping, load_ff_design
from fahv_analysis.params.loader import read_toml_file
from fahv_analysis.params.schema import ParameterFileError
from fahv_analysis.system.blocks.base import BlockParameterError
from fahv_analysis.system.blocks.feedforward import (
    governor_limits,
    governor_rate,
    integral_guidance_block,
    table_lookup,
    velocity_governor_block,
)
from fahv_analysis.system.closed_loop import LOGGED_SIGNALS as SIGNAL_NAMES
from fahv_analysis.system.closed_loop import build_closed_loop
from fahv_analysis.system.compiled import compile_closed_loop

XG = np.array([0.0, 1.0, 3.0])
YG = np.array([10.0, 20.0])
TAB = np.array([[1.0, 2.0, 4.0], [3.0, 5.0, 9.0]])


@given(x=st.floats(-1.0, 4.0), y=st.floats(5.0, 25.0))
def test_table_lookup_is_bilinear_and_clamped(x, y):
    v = table_lookup(x, y, XG, YG, TAB)
    xc, yc = min(max(x, 0.0), 3.0), min(max(y, 10.0), 20.0)
    # reference: scipy's RegularGridInterpolator (linear) on the clamped point
    from scipy.interpolate import RegularGridInterpolator

    ref = RegularGridInterpolator((YG, XG), TAB)([[yc, xc]])[0]
    assert v == pytest.approx(ref, rel=1e-12, abs=1e-12)


def test_table_lookup_complex_step_derivative():
    h = 1e-30
    d = table_lookup(0.5 + 1j * h, 12.0, XG, YG, TAB).imag / h
    fd = table_lookup(0.5 + 1e-6, 12.0, XG, YG, TAB) - table_lookup(0.5 - 1e-6, 12.0, XG, YG, TAB)
    assert d == pytest.approx(fd / 2e-6, rel=1e-8)


def test_governor_follows_the_reference_inside_the_limits_and_clips_outside():
    assert governor_rate(100.0, 110.0, 2.0, -5.0, 5.0, 0.2, 1.0) == pytest.approx(4.0)
    assert governor_rate(100.0, 200.0, 2.0, -5.0, 5.0, 0.2, 1.0) == 5.0
    assert governor_rate(100.0, 0.0, 2.0, -5.0, 5.0, 0.2, 1.0) == -5.0
    assert governor_rate(100.0, 200.0, 2.0, -5.0, 5.0, 0.2, 0.0) == pytest.approx(22.0)  # off
    # limits: map at (V, h) minus the climb g h'/V and the margin, plus k_z (V - V_g)
    Vg, hg = np.array([0.0, 2e4]), np.array([0.0, 1e5])
    hi_tab, lo_tab = np.full((2, 2), 10.0), np.full((2, 2), -10.0)
    lo, hi = governor_limits(7990.0, 8000.0, 9e4, 80.0, Vg, hg, hi_tab, lo_tab, 0.5, 32.17, 2.0)
    assert hi == pytest.approx(10.0 - 32.17 * 80.0 / 8000.0 - 0.5 + 20.0)
    assert lo == pytest.approx(-10.0 - 32.17 * 80.0 / 8000.0 + 0.5 + 20.0)


def test_integral_guidance_freezes_while_an_input_saturates():
    blk = integral_guidance_block(2.0, 0.3, 1.0, (0.1, 1.2), (-0.26, 0.26))
    x = np.array([5.0])
    # h, h_d, h_d', V, phi_c, delta_e_c, phi, delta_e (applied = command: linear)
    inside = np.array([85010.0, 85000.0, 0.0, 7846.0, 0.5, 0.1, 0.5, 0.1])
    assert blk.dynamics(0.0, x, inside)[0] == pytest.approx(10.0)
    for k, v, limit in ((4, 1.3, 1.2), (5, -0.3, -0.26)):
        sat = inside.copy()
        sat[k], sat[k + 2] = v, limit  # the saturation block's output on its limit branch
        assert blk.dynamics(0.0, x, sat)[0] == 0.0
    # the command alone past the limit does not freeze: the saturation's branch decides
    ahead = inside.copy()
    ahead[4], ahead[6] = 1.2000001, 1.2000001  # saturation still held linear in a step
    assert blk.dynamics(0.0, x, ahead)[0] == pytest.approx(10.0)
    off = integral_guidance_block(2.0, 0.3, 0.0, (0.1, 1.2), (-0.26, 0.26))
    assert off.dynamics(0.0, x, inside)[0] == 0.0  # switched off: xi_h stays put
    g = blk.output(0.0, x, inside)[0]
    assert g == pytest.approx((-2.0 * 10.0 - 0.3 * 5.0 + 0.0) / 7846.0)
    with pytest.raises(BlockParameterError, match="0 or 1"):
        integral_guidance_block(2.0, 0.3, 0.5, (0.1, 1.2), (-0.26, 0.26))
    with pytest.raises(BlockParameterError, match="k_Ih"):
        integral_guidance_block(2.0, -1.0, 1.0, (0.1, 1.2), (-0.26, 0.26))


def test_governor_block_rejects_bad_maps():
    with pytest.raises(BlockParameterError, match="a_hi"):
        velocity_governor_block(XG, YG, TAB[:, :2], TAB, 0.2, 0.5, 32.17, 20.0)
    with pytest.raises(BlockParameterError, match="increasing"):
        velocity_governor_block(XG[::-1], YG, TAB, TAB, 0.2, 0.5, 32.17, 20.0)


def test_design_file_switches_are_zero_or_one(tmp_path):
    from fahv_analysis.params.design_ff import shipped_design_file

    data = read_toml_file(shipped_design_file())
    data["governor"]["governor"]["value"] = 2
    with pytest.raises(ParameterFileError, match="governor.governor"):
        ff_design_from_mapping(data, "x.toml")
    d = load_ff_design()
    assert all(d.provenance[k].kind for k in d.provenance)
    assert set(d.switches()) >= {"feedforward.alpha_ff", "governor.governor"}


@pytest.fixture(scope="module")
def ff_loop(params, gains):
    return build_closed_loop("constrained-ff", params, gains, reference="step")


def test_compiled_matches_the_interconnect_for_constrained_ff(ff_loop, params, nominal_trim):
    cc = compile_closed_loop(ff_loop)
    x0 = ff_loop.initial_state(nominal_trim.state)
    rng = np.random.default_rng(3)
    u = ff_loop.default_input(nominal_trim.state) * np.array([1.02, 1.01])
    labels = list(ff_loop.system.output_labels)
    for scale in (1e-4, 1e-2):
        x = x0 * (1 + scale * rng.standard_normal(len(x0)))
        f_ref = ff_loop.system.dynamics(0.0, x, u)
        y_ref = ff_loop.system.output(0.0, x, u)
        f, sig = cc.evaluate(x, u)
        np.testing.assert_allclose(f, f_ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(cc.outputs(sig), y_ref, rtol=1e-12, atol=1e-12)
        for name in SIGNAL_NAMES:
            assert name in labels, name


def test_alpha_feedforward_removes_the_startup_kick(ff_loop, nominal_trim):
    """With the feed-forward, alpha_d(0) = alpha* (the map has the Table-2 point as a node)
    and S_alpha(0), Q_d(0) vanish to the trim tolerance; the governed V_d starts at V_r."""
    cc = compile_closed_loop(ff_loop)
    x0 = ff_loop.initial_state(nominal_trim.state)
    _, sig = cc.evaluate(x0, ff_loop.default_input(nominal_trim.state))
    s = dict(zip(cc.signal_names, sig, strict=True))
    assert s["alpha_star"] == pytest.approx(nominal_trim.alpha, abs=1e-9)
    assert abs(s["S_alpha"]) < 1e-9 and abs(s["Q_d"]) < 1e-8
    assert s["V_d"] == s["V_r"] == nominal_trim.V and s["xi_h"] == 0.0


def test_anti_windup_has_no_switching_surface_of_its_own(params, gains):
    """The anti-windup follows the saturation blocks' branches: the constrained-ff loop
    has exactly the mode entries and surfaces of the paper's constrained loop (no second
    entry on the surfaces phi_c = limit, delta_e_c = limit)."""
    ff = compile_closed_loop(build_closed_loop("constrained-ff", params, gains))
    paper = compile_closed_loop(build_closed_loop("constrained", params, gains))
    assert ff.n_modes == paper.n_modes
    assert [s.label for s in ff.surfaces] == [s.label for s in paper.surfaces]
