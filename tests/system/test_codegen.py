"""The compiled loop is generated from the interconnect: parameters, added blocks, blocks
without kernels, loop breaks and algebraic loops."""

from __future__ import annotations

import control
import numpy as np
import pytest

from fahv_analysis.kernel import kernel
from fahv_analysis.system.block import BlockSpec, make_system
from fahv_analysis.system.blocks.filters import command_filter_block
from fahv_analysis.system.closed_loop import build_closed_loop, extend_closed_loop
from fahv_analysis.system.codegen import AlgebraicLoopError, generate_source, loop_layout
from fahv_analysis.system.compiled import FastPathUnavailable, compile_closed_loop


@pytest.fixture(scope="module")
def loop(params, gains, closed_loops):
    """A private constrained step loop (its params are mutated by the tests)."""
    cfg = closed_loops[("constrained", "step")].config
    return build_closed_loop("constrained", params, gains, config=cfg)


def _state(cl, trim):
    x = cl.initial_state(trim.state, sigma_phi=0.01, sigma_delta_e=-0.02)
    k = np.arange(len(x))
    x = x * (1.0 + 1e-3 * np.cos(k)) + 1e-4 * cl.state_scales * np.sin(k + 1.0)
    return x, cl.default_input(trim.state)


@pytest.mark.parametrize(
    "key, factor",
    [
        ("velocity_controller.k_V", 2.0),
        ("guidance.k_h", 2.0),
        ("ref_V.omega", 1.5),
        ("filter_alpha.tau", 3.0),
    ],
)
def test_block_parameter_changed_through_the_interconnect(loop, nominal_trim, key, factor):
    x, u = _state(loop, nominal_trim)
    f0 = loop.system.dynamics(0.0, x, u)
    y0 = loop.system.output(0.0, x, u)
    old = loop.system.params[key]
    loop.system.params[key] = old * factor
    try:
        f1 = loop.system.dynamics(0.0, x, u)
        y1 = loop.system.output(0.0, x, u)
        cc = compile_closed_loop(loop)
        g1, sig = cc.evaluate(x, u)
    finally:
        loop.system.params[key] = old
    assert np.max(np.abs(f1 - f0)) > 0.0 or np.max(np.abs(y1 - y0)) > 0.0  # it matters
    np.testing.assert_array_equal(g1, f1)  # both paths changed identically
    np.testing.assert_array_equal(cc.outputs(sig), y1)
    # and back
    g0, sig0 = compile_closed_loop(loop).evaluate(x, u)
    np.testing.assert_array_equal(g0, f0)
    # the generated source does not depend on parameter values: one module per structure
    assert compile_closed_loop(loop).module is cc.module


def test_parameter_override_argument(loop, nominal_trim):
    x, u = _state(loop, nominal_trim)
    cc = compile_closed_loop(loop, params={"guidance.k_h": 0.7})
    f_ref = loop.system.dynamics(0.0, x, u, params={"guidance.k_h": 0.7})
    np.testing.assert_array_equal(cc.evaluate(x, u)[0], f_ref)
    with pytest.raises(KeyError, match="guidance.k_zz"):
        compile_closed_loop(loop, params={"guidance.k_zz": 1.0})


def test_added_block_is_in_the_compiled_loop(loop, nominal_trim):
    extra = command_filter_block("filter_zV", "z_V", "z_V_filtered", "z_V_filtered_dot", 0.5)
    cl2 = extend_closed_loop(
        loop, [("velocity controller", extra)], ("z_V_filtered", "z_V_filtered_dot")
    )
    cc = compile_closed_loop(cl2)
    assert cc.n_states == compile_closed_loop(loop).n_states + 1
    assert "filter_zV_y" in cc.state_names and "z_V_filtered" in cc.signal_names
    # the new filter starts at its command, as it declares
    x0, u = cl2.initial_state(nominal_trim.state), cl2.default_input(nominal_trim.state)
    j = cc.state_names.index("filter_zV_y")
    assert x0[j] == cl2.signals(0.0, x0, u)["z_V"]
    x, u = _state(cl2, nominal_trim)
    x[cc.state_names.index("filter_zV_y")] += 0.3
    f, sig = cc.evaluate(x, u)
    np.testing.assert_array_equal(f, cl2.system.dynamics(0.0, x, u))
    np.testing.assert_array_equal(cc.outputs(sig), cl2.system.output(0.0, x, u))
    assert f[j] == pytest.approx((cc.signal(sig, "z_V") - x[j]) / 0.5, rel=1e-12)


def _python_filter(name: str):
    """A block without a compiled kernel: a plain python-control system."""
    return control.nlsys(
        lambda t, x, u, params: np.array([(u[0] - x[0]) / 2.0]),
        lambda t, x, u, params: np.array([x[0]]),
        inputs=["S_gamma"],
        outputs=["S_gamma_slow"],
        states=["y"],
        name=name,
    )


def test_block_without_kernel_runs_on_python_control_only(loop, nominal_trim):
    from fahv_analysis.simulation.engines.control_engine import simulate_control
    from fahv_analysis.simulation.engines.fast import simulate_fast

    cl2 = extend_closed_loop(
        loop, [("altitude controller", _python_filter("slow"))], ("S_gamma_slow",)
    )
    with pytest.raises(FastPathUnavailable, match="block 'slow' has no compiled kernel"):
        compile_closed_loop(cl2)
    x0 = cl2.initial_state(nominal_trim.state)
    u = cl2.default_input(nominal_trim.state)
    with pytest.raises(FastPathUnavailable, match="'slow'"):
        simulate_fast(cl2, x0, u, 0.02)
    res = simulate_control(cl2, x0, u, 0.02, rtol=1e-6)
    assert res.status == "ok" and res.t[-1] == pytest.approx(0.02)
    assert np.all(np.isfinite(res.x))


def test_loop_breaks_match_the_broken_interconnect(closed_loops, nominal_trim):
    from fahv_analysis.linear.crosscheck import broken_loop_interconnect

    cl = closed_loops[("constrained", "external")]
    x, u = _state(cl, nominal_trim)
    for breaks in (("phi",), ("delta_e",), ("delta_e", "phi")):
        cc = compile_closed_loop(cl, breaks)
        twin = broken_loop_interconnect(cl, breaks)
        assert cc.breaks == tuple(b for b in ("phi", "delta_e") if b in breaks)
        extra = {"phi": nominal_trim.phi + 0.01, "delta_e": nominal_trim.delta_e - 0.002}
        uu = np.concatenate([u, [extra[b] for b in cc.breaks]])
        f, sig = cc.evaluate(x, uu)
        np.testing.assert_array_equal(f, twin.dynamics(0.0, x, uu))
    with pytest.raises(ValueError, match="unknown loop break 'V'"):
        compile_closed_loop(cl, ("V",))


@kernel
def _pass_output(t, x, u, p, modes, y):
    y[0] = u[0]


def _static(name, inp, out):
    return make_system(BlockSpec("pass", name, (inp,), (out,), output=_pass_output))


def test_algebraic_loop_is_reported():
    sys = control.interconnect(
        [_static("a", "s2", "s1"), _static("b", "s1", "s2")], inplist=[], outlist=["s1"]
    )
    with pytest.raises(AlgebraicLoopError, match=r"\['a', 'b'\]"):
        loop_layout(sys)


@kernel
def _first_output(t, x, u, p, modes, y):
    y[0] = u[0]


def test_inputs_read_only_by_the_update_close_no_algebraic_loop():
    """A block whose output ignores its second input (declared by ``direct_inputs``) may
    take it from a block it feeds."""
    a = make_system(
        BlockSpec("pass", "a", ("s0", "s2"), ("s1",), output=_first_output, direct_inputs=("s0",))
    )
    sys = control.interconnect(
        [a, _static("b", "s1", "s2")], inplist=["s0"], outlist=["s2"], inputs=["s0"]
    )
    layout = loop_layout(sys)
    assert [layout.blocks[i].name for i in layout.order] == ["a", "b"]


def test_generated_source_is_one_call_per_kernel(closed_loops):
    cl = closed_loops[("unconstrained", "step")]
    layout = loop_layout(cl.system)
    src = generate_source(layout)
    for s in layout.blocks:
        assert f"# {s.name} (" in src
    # outputs in dependency order: the saturation after the law that feeds it
    names = [layout.blocks[i].name for i in layout.order]
    assert names.index("sat_delta_e") > names.index("pitch_step") > names.index("filter_Q")
    assert "sigma" not in " ".join(s.name for s in layout.blocks)


def test_layout_remembered_per_structure(loop, params, gains, nominal_trim):
    """The same interconnect compiled again (as at every operating point of a study)
    reuses its layout; a rebuilt loop (new block declarations) is laid out again but gets
    the same generated module; other breaks or parameters never alias a remembered one."""
    a, b = compile_closed_loop(loop), compile_closed_loop(loop)
    assert a.layout is b.layout and a.module is b.module
    again = build_closed_loop("constrained", params, gains, config=loop.config)
    c = compile_closed_loop(again)
    assert c.module is a.module
    broken = compile_closed_loop(loop, breaks=("phi",))
    assert broken.layout is not a.layout and broken.layout.breaks == ("phi",)
    changed = compile_closed_loop(loop, params={"guidance.k_h": 0.7})
    x, u = _state(loop, nominal_trim)
    f_ref = loop.system.dynamics(0.0, x, u, params={"guidance.k_h": 0.7})
    np.testing.assert_array_equal(changed.evaluate(x, u)[0], f_ref)
    assert not np.array_equal(changed.p, b.p)
