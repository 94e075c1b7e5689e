"""Plug-in designs with kernels are linearized through the compiled loop (complex step);
the interconnect linearization (:mod:`fahv_analysis.linear.generic`) is the fallback.

The compiled Jacobians are exact to rounding; the interconnect ones are Richardson
central differences (error O(h^4) in the step plus the rounding floor eps |f| / h of a
difference quotient, h = 1e-5 of the state's typical magnitude). At the nominal trim they
agree to about 2e-10 of each matrix's largest entry; the tolerance 1e-8 leaves room for
that rounding floor and nothing more (a wrong sign, gain or missing path is O(1)).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fahv_analysis.linear.generic import generic_full_linearization, generic_linearization
from fahv_analysis.linear.linearize import (
    closed_loop_linearization,
    full_linearization,
    plugin_compiled_loop,
)
from fahv_analysis.linear.operating_point import closed_loop_operating_point
from fahv_analysis.params import default_parameters
from fahv_analysis.system.designs import build_design
from fahv_analysis.trim import trim_level_flight

DESIGNS = Path(__file__).resolve().parent.parent / "designs" / "pi_pd_design.py"
PI_PD = f"{DESIGNS}:build"
PI_PD_PLAIN = f"{DESIGNS}:build_without_kernels"
#: finite differences against complex step, relative to each matrix's largest entry
TOL = 1e-8
BREAKS = [(), ("phi",), ("delta_e",), ("phi", "delta_e")]


@pytest.fixture(scope="module")
def nominal():
    params = default_parameters()
    nom = params.nominal
    return params, trim_level_flight(nom.V, nom.h, nom.gamma, params)


def _point(spec, nominal):
    params, trim = nominal
    cl = build_design(spec, params, None, reference="external").closed_loop
    op = closed_loop_operating_point(cl, trim)
    assert op.ok, op.reason
    return cl, op


def _abcd(m):
    return m.A, m.B, m.C, m.D


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    """Largest difference relative to the largest entry of ``b`` (absolute if ``b`` = 0)."""
    if a.size == 0:
        return 0.0
    scale = float(np.max(np.abs(b)))
    return float(np.max(np.abs(a - b))) / (scale if scale > 0.0 else 1.0)


@pytest.mark.parametrize("spec", ["lqr-baseline", PI_PD], ids=["lqr-baseline", "pi-pd"])
@pytest.mark.parametrize("breaks", BREAKS, ids=lambda b: "+".join(b) or "closed")
def test_compiled_linearization_equals_the_interconnect_one(spec, breaks, nominal):
    cl, op = _point(spec, nominal)
    assert plugin_compiled_loop(cl, breaks) is not None  # the compiled path is taken
    ours = closed_loop_linearization(cl, op, breaks=breaks)
    ref = generic_linearization(cl, op, breaks=breaks)
    assert ours.state_names == ref.state_names
    assert ours.input_names == ref.input_names
    assert ours.output_names == ref.output_names
    assert ours.removed == ref.removed
    for a, b in zip(_abcd(ours), _abcd(ref), strict=True):
        assert a.shape == b.shape
        assert _rel(a, b) <= TOL
    assert np.any(ours.A != 0.0) and np.any(ours.B != 0.0)


@pytest.mark.parametrize("spec", ["lqr-baseline", PI_PD], ids=["lqr-baseline", "pi-pd"])
def test_compiled_full_linearization_equals_the_interconnect_one(spec, nominal):
    cl, op = _point(spec, nominal)
    outputs = ("z_V", "S_gamma", "phi", "delta_e")
    ours = full_linearization(cl, op, outputs)
    ref = generic_full_linearization(cl, op, outputs)
    assert ours.state_names == ref.state_names
    for a, b in zip(_abcd(ours), _abcd(ref), strict=True):
        assert _rel(a, b) <= TOL


def test_a_design_without_kernels_falls_back_to_the_interconnect(nominal):
    cl, op = _point(PI_PD_PLAIN, nominal)
    assert plugin_compiled_loop(cl) is None
    ours = closed_loop_linearization(cl, op, breaks=("phi", "delta_e"))
    ref = generic_linearization(cl, op, breaks=("phi", "delta_e"))
    for a, b in zip(_abcd(ours), _abcd(ref), strict=True):
        assert np.array_equal(a, b)
    # and the same design with kernels gives the same operating point, bit for bit
    cl_k, op_k = _point(PI_PD, nominal)
    assert np.array_equal(op.x, op_k.x) and np.array_equal(op.u, op_k.u)


def test_near_a_saturation_corner_the_compiled_linearization_stays_linear():
    # lqr-baseline at V = 8900 ft/s, h = 109 000 ft (a point of the 6 x 6 envelope grid):
    # delta_e_c is 2.8e-3 rad inside its limit and moves 2.9e-3 rad per ft of h, so a
    # central difference in h (step 1 ft) crosses the saturation corner; the complex step
    # stays on the operating point's branch (the saturation linear, so the applied input
    # equals the command and the back-calculation term of int z_h' vanishes to first order)
    params = default_parameters()
    trim = trim_level_flight(8900.0, 109000.0, 0.0, params)
    cl = build_design("lqr-baseline", params, None, reference="external").closed_loop
    op = closed_loop_operating_point(cl, trim)
    assert op.ok, op.reason
    cc = plugin_compiled_loop(cl)
    _, sig = cc.evaluate(op.x, op.u)
    margin = params.input_limits.delta_e.upper - cc.signal(sig, "delta_e_c")
    assert 0.0 < margin < 5e-3
    lin = closed_loop_linearization(cl, op)
    i, j = lin.state_names.index("lqr_int_z_h"), lin.state_names.index("plant_h")
    assert lin.A[i, j] == pytest.approx(1.0, abs=1e-12)  # int z_h' = h - h_d exactly
    assert lin.A[lin.state_names.index("lqr_int_z_V"), j] == pytest.approx(0.0, abs=1e-12)
