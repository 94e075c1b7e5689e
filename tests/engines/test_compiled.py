"""The compiled closed-loop RHS, generated from the interconnect, reproduces the
python-control interconnect exactly."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from fahv_analysis.system.closed_loop import DESIGNS
from fahv_analysis.system.compiled import compile_closed_loop


@pytest.mark.parametrize("design", DESIGNS)
@pytest.mark.parametrize("reference", ["step", "constant_qbar", "external"])
@settings(max_examples=10)
@given(noise=hnp.arrays(np.float64, 64, elements=st.floats(-1.0, 1.0)), big=st.floats(0.0, 1.0))
def test_compiled_matches_interconnect(closed_loops, nominal_trim, design, reference, noise, big):
    cl = closed_loops[(design, reference)]
    cc = compile_closed_loop(cl)
    x0 = cl.initial_state(nominal_trim.state, sigma_phi=0.01, sigma_delta_e=-0.02)
    n = len(x0)
    # perturbations large enough to saturate the inputs and leave the dead bands
    x = x0 * (1 + 0.01 * big * noise[:n]) + 0.05 * big * noise[-n:]
    u = cl.default_input(nominal_trim.state) * (1 + 0.05 * big * noise[: cl.system.ninputs])
    f_ref = cl.system.dynamics(0.0, x, u)
    y_ref = cl.system.output(0.0, x, u)
    f, sig = cc.evaluate(x, u)
    # the same kernels on the same numbers: equal to rounding (in practice bit for bit)
    np.testing.assert_allclose(f, f_ref, rtol=1e-14, atol=1e-300)
    np.testing.assert_allclose(cc.outputs(sig), y_ref, rtol=1e-14, atol=1e-300)
    # every named output of the interconnect is the signal of that name
    for k, name in enumerate(cl.system.output_labels):
        assert cc.signal(sig, name) == cc.outputs(sig)[k], name


def test_state_layout_is_the_interconnects(closed_loops):
    cl = closed_loops[("constrained", "step")]
    cc = compile_closed_loop(cl)
    assert cc.state_names == tuple(cl.system.state_labels)
    assert cc.n_inputs == cl.system.ninputs
    assert cc.signal_names[: cl.system.ninputs] == tuple(cl.system.input_labels)
    # block parameters are packed from the interconnect's params, nothing else
    assert cc.p.size == sum(len(s.spec.pack(cl.system.params)) for s in cc.layout.blocks)


PLUG_INS = ("lqr-baseline", "pi_pd")


@pytest.fixture(scope="module")
def plug_in_loops():
    from pathlib import Path

    from fahv_analysis.params import default_parameters
    from fahv_analysis.system.designs import build_design

    pi_pd = f"{Path(__file__).resolve().parents[1] / 'designs' / 'pi_pd_design.py'}:build"
    params = default_parameters()
    return {
        (name, ref): build_design(
            pi_pd if name == "pi_pd" else name, params, None, reference=ref
        ).closed_loop
        for name in PLUG_INS
        for ref in ("step", "constant_qbar", "external")
    }


@pytest.mark.parametrize("design", PLUG_INS)
@pytest.mark.parametrize("reference", ["step", "constant_qbar", "external"])
@settings(max_examples=10)
@given(noise=hnp.arrays(np.float64, 64, elements=st.floats(-1.0, 1.0)), big=st.floats(0.0, 1.0))
def test_plug_in_compiled_matches_interconnect(plug_in_loops, nominal_trim, design, reference,
                                               noise, big):  # fmt: skip
    """The plug-in designs (the LQR baseline, the test file's PI/PD) declare their blocks:
    the generated loop is their interconnect, to rounding."""
    cl = plug_in_loops[(design, reference)]
    assert cl.interface.compiled
    cc = compile_closed_loop(cl)
    x0 = cl.initial_state(nominal_trim.state)
    n = len(x0)
    # up to a fifth of each state's typical magnitude: the commands leave the limits
    x = x0 + 0.2 * big * cl.state_scales * noise[:n]
    u = cl.default_input(nominal_trim.state) * (1 + 0.05 * big * noise[-cl.system.ninputs :])
    f_ref = cl.system.dynamics(0.0, x, u)
    y_ref = cl.system.output(0.0, x, u)
    f, sig = cc.evaluate(x, u)
    np.testing.assert_allclose(f, f_ref, rtol=1e-14, atol=1e-300)
    np.testing.assert_allclose(cc.outputs(sig), y_ref, rtol=1e-14, atol=1e-300)
    for k, name in enumerate(cl.system.output_labels):
        assert cc.signal(sig, name) == cc.outputs(sig)[k], name


def test_lqr_equality_covers_saturated_commands(plug_in_loops, nominal_trim):
    """The states of the equality test reach both limits of both commands (so the
    back-calculation's saturated branch is compared too)."""
    cl = plug_in_loops[("lqr-baseline", "step")]
    cc = compile_closed_loop(cl)
    lim = cl.plant_params.input_limits
    x0 = cl.initial_state(nominal_trim.state)
    rng = np.random.default_rng(1)
    hit = set()
    for _ in range(200):
        x = x0 + 0.2 * cl.state_scales * rng.uniform(-1, 1, len(x0))
        u = cl.default_input(nominal_trim.state)
        f, sig = cc.evaluate(x, u)
        np.testing.assert_allclose(f, cl.system.dynamics(0.0, x, u), rtol=1e-14, atol=1e-300)
        for name, b in (("phi_c", lim.phi), ("delta_e_c", lim.delta_e)):
            c = cc.signal(sig, name)
            hit |= {(name, "low")} if c < b.lower else {(name, "high")} if c > b.upper else set()
    assert len(hit) == 4, hit
