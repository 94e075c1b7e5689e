"""Operating point, linearization and margins of the constrained-ff design (SPEC 4.1,
7.2, 7.3): the altitude integrator is solved for, the point is an equilibrium of the whole
closed loop, and the margins agree with python-control on the linearized loop."""

from __future__ import annotations

import control
import numpy as np
import pytest

from fahv_analysis.linear.frequency_grid import automatic_frequency_grid
from fahv_analysis.linear.linearize import closed_loop_linearization
from fahv_analysis.linear.loops import loop_transfers
from fahv_analysis.linear.operating_point import closed_loop_operating_point
from fahv_analysis.linear.point_margins import point_margins
from fahv_analysis.params.design_ff import ff_design_from_mapping, shipped_design_file
from fahv_analysis.params.loader import read_toml_file
from fahv_analysis.system.closed_loop import build_closed_loop, controller_config
from fahv_analysis.system.compiled import compile_closed_loop

#: scaled stationarity of every state (xdot_i / scale_i) at the operating point
EQUILIBRIUM_TOL = 1e-8


@pytest.fixture(scope="module")
def ff_config(params, gains):
    return controller_config("constrained-ff", gains, params)


@pytest.fixture(scope="module")
def ff_loops(params, gains, ff_config):
    return {
        ref: build_closed_loop("constrained-ff", params, gains, reference=ref, config=ff_config)
        for ref in ("external", "step")
    }


def _scaled_rates(cl, op):
    cc = compile_closed_loop(cl)
    xdot, sig = cc.evaluate(op.x, op.u)
    return np.abs(xdot) / cc.state_scales, cc, sig


@pytest.mark.parametrize("reference", ["external", "step"])
def test_operating_point_is_an_equilibrium_of_the_whole_loop(ff_loops, nominal_trim, reference):
    cl = ff_loops[reference]
    op = closed_loop_operating_point(cl, nominal_trim)
    assert op.ok, op.reason
    rates, cc, sig = _scaled_rates(cl, op)
    # every state, the plant, the altitude integrator and (step) the governor included
    assert np.max(rates) < EQUILIBRIUM_TOL, cc.state_names[int(np.argmax(rates))]
    # integral action: no steady altitude error; k_Ih xi_h takes the place of the k_h z_h
    # that the paper's design needs at its equilibrium (SPEC 6)
    assert abs(op.offsets["z_h"]) < 1e-6
    assert "guidance_xi_h" in op.offsets
    assert op.x[cl.state_index("guidance_xi_h")] == pytest.approx(op.offsets["guidance_xi_h"])
    assert op.offsets["guidance_xi_h"] != 0.0
    # the alpha feed-forward holds the trim alpha: alpha_d_bar (the FPA step's part) is small
    assert abs(cc.signal(sig, "alpha_d_cmd") - nominal_trim.alpha) < 1e-3
    if reference == "step":  # the governor sits at the speed reference, inside its limits
        assert cc.signal(sig, "V_d") == pytest.approx(cc.signal(sig, "V_r"), abs=1e-9)
        assert abs(cc.signal(sig, "V_d_dot")) < 1e-9


def test_without_the_integral_the_state_is_held_and_removed(params, gains, nominal_trim):
    doc = read_toml_file(shipped_design_file())
    doc["integral"]["altitude_integral"]["value"] = 0
    cfg = controller_config("constrained-ff", gains, params, ff_design_from_mapping(doc))
    cl = build_closed_loop("constrained-ff", params, gains, reference="external", config=cfg)
    op = closed_loop_operating_point(cl, nominal_trim)
    assert op.ok, op.reason
    assert op.frozen["guidance_xi_h"] == 0.0 and op.frozen_rates["guidance_xi_h"] == 0.0
    assert "guidance_xi_h" not in op.offsets
    assert abs(op.offsets["z_h"]) > 0.01  # the offset is back (smaller: alpha feed-forward)
    lin = closed_loop_linearization(cl, op, breaks=("phi", "delta_e"))
    assert lin.removed["guidance_xi_h"].startswith("vanishing")


@pytest.fixture(scope="module")
def ff_margins(ff_loops, nominal_trim):
    cl = ff_loops["external"]
    return cl, point_margins(cl, nominal_trim)


def test_integrator_is_a_state_of_the_reduced_loop(ff_margins):
    cl, pm = ff_margins
    assert pm.ok, pm.reason
    lin = closed_loop_linearization(cl, pm.operating_point, breaks=("phi", "delta_e"))
    assert "guidance_xi_h" in lin.state_names
    assert pm.poles.stable


def test_margins_agree_with_python_control(ff_margins):
    cl, pm = ff_margins
    ls = loop_transfers(cl, pm.operating_point)
    grid = automatic_frequency_grid(
        {k: v.loop for k, v in ls.loops.items()}, ls.closed_loop.poles()
    )
    for name in ("phi", "delta_e", "multiloop"):
        L = ls[name].to_statespace()
        alpha_pc, _, _ = control.disk_margins(L, grid.omega)
        ours = pm.loops[name].disk
        assert ours.alpha <= alpha_pc * (1 + 1e-9)
        assert ours.alpha == pytest.approx(alpha_pc, rel=1e-4)
    for name in ("phi", "delta_e"):
        gm, pm_deg, _, wpc, wgc, _ = control.stability_margins(ls[name].to_statespace())
        cm = pm.loops[name].classical
        assert cm.phase_margin == pytest.approx(pm_deg, rel=1e-6)
        assert cm.phase_margin_frequency == pytest.approx(wgc, rel=1e-8)
        # python-control reports the smallest gain margin; ours splits increase/reduction
        ours_gm = cm.gain_reduction if gm < 1 else cm.gain_increase
        assert ours_gm == pytest.approx(gm, rel=1e-6)
        assert (cm.gain_reduction_frequency if gm < 1 else cm.gain_increase_frequency) == (
            pytest.approx(wpc, abs=1e-6)
        )
