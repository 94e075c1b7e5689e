"""Designs as plug-ins (issue 14): the registry, bad input, a user's design loaded by path
through every study, and the LQR baseline against the textbook closed loop."""

from __future__ import annotations

import math
import pickle
from pathlib import Path

import control
import numpy as np
import pytest

from fahv_analysis.errors import BadInput
from fahv_analysis.params import default_parameters
from fahv_analysis.system.designs import (
    Design,
    build_design,
    design_label,
    registered_designs,
    resolve_design,
)

HERE = Path(__file__).resolve().parent
PI_PD = f"{HERE.parent / 'designs' / 'pi_pd_design.py'}:build"
PI_PD_PLAIN = f"{HERE.parent / 'designs' / 'pi_pd_design.py'}:build_without_kernels"


@pytest.fixture(scope="module")
def params():
    return default_parameters()


def test_registry_lists_the_paper_designs_and_the_lqr_baseline():
    reg = registered_designs()
    for name in ("constrained", "constrained-linear", "unconstrained", "lqr-baseline"):
        assert name in reg
        assert reg[name].source == "built-in"
        assert reg[name].description()


@pytest.mark.parametrize(
    "spec, words",
    [
        ("no-such-design", ["unknown design", "no-such-design"]),
        ("missing/file.py:build", ["no such file", "missing/file.py"]),
        (f"{HERE.parent / 'designs' / 'pi_pd_design.py'}:nope", ["has no function", "nope"]),
        ("fahv_analysis.no_such_module:build", ["cannot import module"]),
    ],
)
def test_unknown_designs_are_bad_input_naming_them(spec, words):
    with pytest.raises(BadInput) as exc:
        resolve_design(spec)
    text = str(exc.value)
    assert "\n" not in text
    for w in words:
        assert w in text


def test_a_function_returning_the_wrong_thing_is_bad_input(params):
    spec = f"{HERE.parent / 'designs' / 'pi_pd_design.py'}:not_a_design"
    with pytest.raises(BadInput, match="returned int, not a"):
        build_design(spec, params, None)


def test_a_design_file_pickles_by_its_content_hash_module(params):
    entry = resolve_design(PI_PD)
    fn = entry.function()
    assert fn.__module__.startswith("fahv_design_")
    assert pickle.loads(pickle.dumps(fn)) is fn
    assert design_label(PI_PD) == "pi_pd_design"


# ---------------------------------------------------------------------------------------
# the user's design through every study
# ---------------------------------------------------------------------------------------


def test_pi_pd_simulates_on_the_compiled_engine_and_without_kernels_on_python_control():
    from fahv_analysis.simulation.scenarios import RunSpec, run_scenario

    run = run_scenario(RunSpec(1, "II", design=PI_PD, horizon=2.0, dt_out=0.5,
                               engine="adaptive"))  # fmt: skip
    plain = run_scenario(RunSpec(1, "II", design=PI_PD_PLAIN, horizon=2.0, dt_out=0.5,
                                 engine="adaptive"))  # fmt: skip
    assert run.result.engine == "adaptive"  # its blocks declare kernels
    assert plain.result.engine == "control"  # no compiled kernels: said so, not hidden
    # the same closed loop on two engines (tolerances 1e-6 and 1e-10)
    assert plain.metrics["max_abs_z_V"] == pytest.approx(run.metrics["max_abs_z_V"], rel=1e-3)
    res = plain.result
    assert res.t.shape == (5,)
    assert res.x.shape == (5, len(res.state_names))
    assert "pi_pd_int_z_V" in res.state_names
    for name in ("z_V", "z_h", "phi_c", "delta_e"):
        assert name in res.signal_names
    m = run.metrics
    assert m["status"] == "ok" and math.isfinite(m["max_abs_z_V"])
    assert m["sigma"] == {}  # the design has no auxiliary systems


def test_pi_pd_margins_at_the_nominal_trim_and_on_a_2x2_grid(params, tmp_path):
    from fahv_analysis.linear.point_margins import point_margins
    from fahv_analysis.studies.envelope_margins import envelope_margins
    from fahv_analysis.trim import trim_level_flight

    cl = build_design(PI_PD, params, None, reference="external").closed_loop
    nom = params.nominal
    pm = point_margins(cl, trim_level_flight(nom.V, nom.h, nom.gamma, params))
    assert pm.status == "ok", pm.reason
    assert set(pm.loops) == {"phi", "delta_e", "multiloop"}
    assert all(0 < lm.disk.alpha < math.inf for lm in pm.loops.values())
    run = envelope_margins(params, "paper", PI_PD, (2, 2), out_dir=tmp_path, progress=False)
    assert len(run.points) == 4 and len(run.rows) == 4 * 3
    assert run.design == PI_PD
    assert run.origin["design"]["design_file_sha256"]


def test_pi_pd_verify_gives_a_checked_certificate(params):
    from fahv_analysis.verification.pipeline import default_rbf_errors, verify_nominal

    from fahv_analysis.params.gains import load_gains

    gains = load_gains("paper")
    rbf = default_rbf_errors(params, gains, n_validation=2000)
    v = verify_nominal(PI_PD, params, gains, rbf)
    assert v.point.ok, v.point.reason
    assert v.lyapunov is not None and v.paper is None
    assert any("not evaluated" in n for n in v.notes)
    assert "pi_pd_int_z_V" in v.point.model.state_names


def test_pi_pd_monte_carlo_of_four_runs(tmp_path):
    from fahv_analysis.studies.montecarlo.campaign import CampaignSpec, run_campaign

    spec = CampaignSpec(scenario=1, case="II", runs=4, seed=3, design=PI_PD, horizon=1.0,
                        dt_out=0.5)  # fmt: skip
    res = run_campaign(spec, tmp_path / "mc")
    assert [r["run"] for r in res.rows] == [0, 1, 2, 3]
    assert all(r["status"] == "ok" and r["engine"] == "adaptive" for r in res.rows), res.rows
    assert len({r["max_abs_z_V"] for r in res.rows}) == 4  # four different plants


# ---------------------------------------------------------------------------------------
# the LQR baseline against the textbook closed loop A - B K
# ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def lqr_point(params):
    from fahv_analysis.contrib.lqr_baseline import design_schedule, load_weights
    from fahv_analysis.linear.point_margins import point_margins
    from fahv_analysis.model.jacobians import cfm_jacobians
    from fahv_analysis.trim import trim_level_flight

    sched = design_schedule(params, load_weights())
    i, j = 1, 1  # a grid node inside the corridor: V = 8500 ft/s, h = 90 000 ft
    assert sched.designed[i, j]
    trim = trim_level_flight(sched.V_grid[i], sched.h_grid[j], 0.0, params)
    cl = build_design("lqr-baseline", params, None, reference="external").closed_loop
    pm = point_margins(cl, trim)
    A, B = cfm_jacobians(trim.state, trim.input, params)
    K = sched.gains(i, j)
    # interconnect state order: int_z_V, int_z_h, the 11 plant states
    Af = np.zeros((13, 13))
    Af[2:, 2:] = A
    Af[0, 2] = Af[1, 3] = 1.0  # int z_V' = V - V_d, int z_h' = h - h_d
    Bf = np.zeros((13, 2))
    Bf[2:] = B
    Kf = np.zeros((2, 13))
    Kf[:, 2:7] = K[:, :5]
    Kf[:, :2] = K[:, 5:]
    return pm, Af, Bf, Kf


def test_lqr_linearization_is_the_textbook_closed_loop(lqr_point):
    pm, Af, Bf, Kf = lqr_point
    assert pm.status == "ok", pm.reason
    from fahv_analysis.linear.linearize import closed_loop_linearization

    op = pm.operating_point
    assert op.residual < 1e-9
    assert np.allclose(op.x[:2], 0.0, atol=1e-6)  # integrators at rest at a grid node
    cl_model = closed_loop_linearization(_cl(), op)  # nothing frozen: the full state
    A_cl = Af - Bf @ Kf
    assert cl_model.state_names[:2] == ("lqr_int_z_V", "lqr_int_z_h")
    err = np.linalg.norm(cl_model.A - A_cl) / np.linalg.norm(A_cl)
    assert err <= 1e-9


def _cl():
    return build_design("lqr-baseline", default_parameters(), None,
                        reference="external").closed_loop  # fmt: skip


def test_lqr_margins_equal_python_control_on_the_textbook_loop(lqr_point):
    pm, Af, Bf, Kf = lqr_point
    # loop broken at one plant input, the other closed: L = K_i (sI - A + B_o K_o)^-1 B_i
    loops = {
        "phi": control.ss(Af - Bf[:, [1]] @ Kf[[1]], Bf[:, [0]], Kf[[0]], 0),
        "delta_e": control.ss(Af - Bf[:, [0]] @ Kf[[0]], Bf[:, [1]], Kf[[1]], 0),
        "multiloop": control.ss(Af, Bf, Kf, np.zeros((2, 2))),
    }
    w = np.logspace(-4, 3, 4000)
    for name, L in loops.items():
        ours = pm.loops[name]
        if name != "multiloop":
            gm, pm_deg, _sm, _wpc, wgc, _wms = control.stability_margins(L)
            c = ours.classical
            assert c.gain_increase == math.inf
            assert c.gain_reduction == pytest.approx(gm, rel=1e-4)
            assert c.phase_margin == pytest.approx(pm_deg, rel=1e-8)
            assert c.phase_margin_frequency == pytest.approx(wgc, rel=1e-8)
            assert c.delay_margin == pytest.approx(math.radians(pm_deg) / wgc, rel=1e-8)
        alpha_pc, _, _ = control.disk_margins(L, w)
        assert ours.disk.alpha <= alpha_pc + 1e-12  # ours refines the peak between points
        assert ours.disk.alpha == pytest.approx(alpha_pc, rel=1e-6)


def test_lqr_design_returns_a_design_with_its_declarations(params):
    d = build_design("lqr-baseline", params, None, reference="step")
    assert isinstance(d, Design) and not d.is_paper_design
    iface = d.closed_loop.interface
    assert iface.equilibrium_states == ("lqr_int_",)
    assert d.closed_loop.system.input_labels == ["V_cmd", "h_cmd"]


def test_lqr_rejects_a_paper_gain_set(params):
    with pytest.raises(BadInput, match="LQR weight file"):
        build_design("lqr-baseline", params, "retuned")


def test_pi_pd_worst_case_margin_search(params):
    from fahv_analysis.studies.montecarlo.worst_case import worst_case_margin

    wc = worst_case_margin(0.2, 7, params, "paper", design=PI_PD, samples=2, starts=1,
                           max_evals=2)  # fmt: skip
    assert wc.evaluations and all(math.isfinite(e.objective) for e in wc.evaluations)
    assert wc.worst.objective == min(e.objective for e in wc.evaluations)
    assert wc.worst.details["status"] in ("ok", "unstable", "no operating point", "error")
