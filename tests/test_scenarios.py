"""Scenarios as data, the runner, metrics, batch resume and the claims table."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fahv_analysis.paper.claims import CLAIMS, claims_table
from fahv_analysis.params.schema import ParameterFileError
from fahv_analysis.simulation.scenarios import RunSpec, load_scenarios, run_scenario
from fahv_analysis.studies.scenario_batch import default_specs, run_batch, runs_by_key


def test_scenarios_match_spec_5():
    sc = load_scenarios()
    assert sorted(sc) == [1, 2, 3, 4]
    assert sc[1].V_cmd == 10600.0 and sc[1].h_cmd == 98500.0 and sc[1].design == "constrained"
    assert sc[2].design == "unconstrained" and sc[4].design == "unconstrained"
    assert sc[3].reference == "constant_qbar" and sc[3].V_cmd is None
    assert sc[1].extra_designs == ("constrained-linear",)
    assert all(s.horizon == 300.0 for s in sc.values())
    assert sc[1].omega_f == 0.03 and sc[1].zeta_f == 0.95 and sc[3].qbar_c == 2075.44
    assert len(default_specs(("paper",))) == 12 and len(default_specs(("paper",), extra=False)) == 8


def test_bad_scenario_file(tmp_path):
    bad = tmp_path / "s.toml"
    bad.write_text(
        "[reference]\nomega_f = {value = 0.03}\nzeta_f = {value = 0.95}\n"
        'qbar_c = {value = 2075.44}\n[scenario.1]\nreference = "ramp"\n'
    )
    with pytest.raises(ParameterFileError, match=r"scenario\.1\.reference"):
        load_scenarios(bad)


def test_run_spec_validation():
    sc = load_scenarios()
    with pytest.raises(ValueError, match="unknown scenario"):
        RunSpec(7, "I").validate(sc)
    with pytest.raises(ValueError, match="unknown case"):
        RunSpec(1, "III").validate(sc)
    with pytest.raises(ValueError, match="engine"):
        RunSpec(1, "I", engine="euler").validate(sc)


@pytest.fixture(scope="module")
def short_run(params, gains):
    return run_scenario(RunSpec(1, "nominal", horizon=15.0, dt_out=0.05), params, gains)


def test_metrics_structure_and_values(short_run):
    m = short_run.metrics
    res = short_run.result
    assert m["status"] == "ok" and m["t_end_s"] == pytest.approx(15.0)
    z_v = res.signal("z_V")
    assert m["max_abs_z_V"] == pytest.approx(np.max(np.abs(z_v)))
    assert m["max_abs_z_V_after_10s"] == pytest.approx(np.max(np.abs(z_v[res.t >= 10.0])))
    sat = m["saturation"]["phi"]
    # phi starts saturated low (the cold controller commands phi_c = 0) and saturates high
    # after ~12 s when the reference asks more acceleration than phi_max gives
    assert sat["saturates"] and sat["intervals"][0][0] == 0.0
    assert any(a > 10.0 for a, _ in sat["intervals"])
    assert sat["source"] == "located events"
    phi_c = res.signal("phi_c")
    in_sat = np.zeros_like(res.t, dtype=bool)
    for a, b in sat["intervals"]:
        in_sat |= (res.t > a + 1e-9) & (res.t < b - 1e-9)
    lim = (0.1, 1.2)
    assert np.all((phi_c[in_sat] >= lim[1] - 1e-9) | (phi_c[in_sat] <= lim[0] + 1e-9))
    assert m["divergence"]["engine_stopped"] is False
    for name in ("eta1", "eta2", "eta3"):
        assert m["flexible"][name]["min"] <= m["flexible"][name]["max"]


def test_feasibility_check_reports_the_acceleration_deficit(short_run):
    f = short_run.metrics["feasibility"]
    # SPEC 6: the reference asks ~30 ft/s^2 at its peak; over 15 s it has reached ~22
    assert f["reference_peak_acceleration_ftps2"] > 15.0
    assert 15.0 < f["available_acceleration_at_peak_ftps2"] < 30.0
    assert f["max_deficit_ftps2"] > 0.0 and not f["feasible"]


def test_E1_constrained_equals_unconstrained(params, gains):
    # the printed sigma systems stay at 0: scenarios 1 and 2 give the same run
    a = run_scenario(RunSpec(1, "nominal", horizon=20.0), params, gains)
    b = run_scenario(RunSpec(2, "nominal", horizon=20.0), params, gains)
    np.testing.assert_allclose(a.result.plant("V"), b.result.plant("V"), rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.result.plant("h"), b.result.plant("h"), rtol=0, atol=1e-9)
    assert np.all(a.result.signal("sigma_phi") == 0.0)
    assert np.all(a.result.signal("sigma_delta_e") == 0.0)


def test_batch_writes_and_resumes(tmp_path, monkeypatch):
    specs = [RunSpec(1, "II", horizon=3.0), RunSpec(3, "II", horizon=3.0)]
    seen = []
    docs = run_batch(specs, tmp_path, progress=lambda label, doc: seen.append(label))
    assert len(docs) == 2 and len(seen) == 2
    for spec in specs:
        d = tmp_path / spec.label()
        assert (d / "history.npz").stat().st_size > 0
        assert (d / "history.csv").read_text().startswith("t,ref_")
        doc = json.loads((d / "metrics.json").read_text())
        assert doc["input_hash"] and doc["metrics"]["t_end_s"] == pytest.approx(3.0)
    # a second batch finds them finished and does not simulate again
    import fahv_analysis.studies.scenario_batch as runs_mod

    def boom(*a, **k):
        raise AssertionError("recomputed a finished run")

    monkeypatch.setattr(runs_mod, "_worker", boom)
    again = run_batch(specs, tmp_path)
    assert set(again) == set(docs)
    # a changed input (horizon) is recomputed
    with pytest.raises(AssertionError, match="recomputed"):
        run_batch([RunSpec(1, "II", horizon=4.0)], tmp_path)


def _fake_metrics(
    status="ok",
    zv=5.0,
    zh=1.0,
    sg=1e-4,
    phi_sat=True,
    de_sat=False,
    t_back=50.0,
    t_reach=190.0,
    dh=13500.0,
    dv=2916.0,
):
    interval = [[10.0, t_back]] if phi_sat else []
    return {
        "status": status,
        "message": "" if status == "ok" else "diverged at t = 3 s",
        "t_end_s": 300.0,
        "max_abs_z_V": zv,
        "max_abs_z_V_after_10s": zv,
        "max_abs_z_h": zh,
        "max_abs_z_h_after_10s": zh,
        "max_abs_S_gamma": sg,
        "max_abs_S_gamma_after_10s": sg,
        "final": {
            "V": 10600.0,
            "h": 98500.0,
            "V_d": 10762.1,
            "z_V": 0,
            "z_h": 0,
            "S_gamma": 0,
            "h_d": 98500.0,
        },
        "saturation": {
            "phi": {
                "saturates": phi_sat,
                "intervals": interval,
                "total_time_s": t_back - 10.0 if phi_sat else 0.0,
                "returns_to_linear_at_s": t_back if phi_sat else None,
            },
            "delta_e": {
                "saturates": de_sat,
                "intervals": [[0.0, 0.4]] if de_sat else [],
                "total_time_s": 0.4 if de_sat else 0.0,
            },
        },
        "divergence": {"left_admissible_box": None},
        "flexible": {
            n: {"min": -0.1, "max": 0.6, "final": 0.5}
            for n in ("eta1", "eta2", "eta3", "eta1_dot", "eta2_dot", "eta3_dot")
        },
        "feasibility": {
            "feasible": True,
            "reference_peak_acceleration_ftps2": 30.0,
            "reference_peak_time_s": 33.0,
            "available_acceleration_at_peak_ftps2": 31,
            "max_deficit_ftps2": -1.0,
            "time_with_deficit_s": 0.0,
        },
        "time_to_reach_V_s": t_reach,
        "time_to_reach_h_s": t_reach,
        "h_gain_ft": dh,
        "V_gain_ftps": dv,
    }


_OFFSETS = {
    "g": {
        "z_h": -37.84,
        "S_gamma": -0.009645,
        "S_alpha": 0.002223,
        "z_V": 1e-4,
        "alpha": 0.0606,
        "V": 7846.0,
        "k_h": 2.0,
        "varphi_hat": 0.054,
        "xi_gamma_sq": 0.99,
        "K_gamma": 6.0537,
        "K_gamma_plain": 6.0,
        "K_gamma_k_h": 12.107,
        "K_gamma_plain_k_h": 12.0,
    }
}


def _good_runs():
    good = {
        (s, c, d, "g"): _fake_metrics(
            zv=(3.0 if c == "I" else 2.0), t_back=(53 if c == "I" else 63)
        )
        for s, d in ((1, "constrained"), (3, "constrained"))
        for c in ("I", "II")
    }
    good.update(
        {(s, c, "unconstrained", "g"): _departed_metrics(4.0) for s in (2, 4) for c in ("I", "II")}
    )
    # C11 needs case I worse than case II
    for s in (1, 3):
        good[(s, "I", "constrained", "g")]["saturation"]["phi"]["total_time_s"] = 50.0
        good[(s, "II", "constrained", "g")]["saturation"]["phi"]["total_time_s"] = 40.0
    return good


def _departed_metrics(t_dep, after=5432.1):
    """A run that leaves Table 1 at t_dep (alpha) and whose whole-run maxima (after the
    departure) are ``after``."""
    m = _fake_metrics(status="diverged", zv=after, zh=after, sg=after)
    m["divergence"]["left_admissible_box"] = {
        "time_s": t_dep,
        "variable": "alpha",
        "value": 0.1751,
        "range": [-0.0873, 0.1746],
    }
    m["before_departure"] = {
        "until_s": t_dep,
        "max_abs_z_V": 0.25,
        "max_abs_z_h": 3.5,
        "max_abs_S_gamma": 0.01,
        "max_abs_eta": 0.6,
    }
    m["flexible"]["eta1"]["max"] = after
    return m


_FEAS = {
    (1, "I"): {
        "flyable": False,
        "pitch_balance_everywhere": True,
        "verdict": "not flyable: ...",
        "first_infeasible_time_s": 2.1,
        "peak_deficit": {
            "time_s": 31.9,
            "deficit_ftps2": 21.8,
            "demanded_ftps2": 31.38,
            "achievable_ftps2": 9.58,
        },
        "max_velocity_error_ftps": 1356.9,
        "max_velocity_lag_time_s": 110.4,
        "lag_recovered_at_s": 295.4,
        "t_end_s": 300.0,
    }
}


def test_claims_table_verdicts_follow_the_metrics():
    good = _good_runs()
    rows = {r.claim: r for r in claims_table(good, ("g",))}
    assert len(rows) == len(CLAIMS) == 12
    assert all(r.verdict["g"] == "reproduced" for r in rows.values()), {
        k: (r.verdict["g"], r.ours["g"]) for k, r in rows.items()
    }
    bad = dict(good)
    bad[(1, "I", "constrained", "g")] = _fake_metrics(zv=400.0, zh=60.0, de_sat=True)
    rows = {r.claim: r for r in claims_table(bad, ("g",), _OFFSETS, _FEAS)}
    assert rows["C1"].verdict["g"] == "not reproduced"
    # the C1 reason comes from the feasibility along the reference
    assert "deficit up to 21.80 ft/s^2 at t = 31.9 s" in rows["C1"].reason["g"]
    assert "no controller keeps it below 11 ft/s" in rows["C1"].reason["g"]
    for claim in ("C3", "C5"):  # case II still satisfies them
        assert rows[claim].verdict["g"] == "partly reproduced (case II)"
    c3 = rows["C3"].reason["g"]
    assert "no integral action" in c3 and "S_gamma = -(alpha* - S_alpha)/K_gamma" in c3
    assert "K_gamma k_h = 12.107, 12 without the MLP term" in c3
    missing = claims_table({}, ("g",))
    assert all(r.verdict["g"] == "not evaluated" for r in missing)


def test_governed_velocity_claim_is_judged_against_the_scenario_reference():
    """A design with a reference governor (constrained-ff) tracks a governed V_d: C1/C2
    read max |V - V_r| against the scenario's reference, never the small max |z_V|."""
    runs = _good_runs()
    lagging = _fake_metrics(zv=0.7)
    lagging["max_abs_V_minus_V_r"] = 1237.2
    runs[(1, "II", "constrained", "g")] = lagging
    close = _fake_metrics(zv=0.5)
    close["max_abs_V_minus_V_r"] = 8.0
    runs[(1, "I", "constrained", "g")] = close
    rows = {r.claim: r for r in claims_table(runs, ("g",))}
    assert rows["C2"].verdict["g"] == "not reproduced"
    assert rows["C2"].ours["g"].startswith("1.24e+03") and "against V_r" in rows["C2"].ours["g"]
    assert "max |z_V| = 0.7 ft/s against the governed V_d" in rows["C2"].reason["g"]
    assert rows["C1"].verdict["g"] == "reproduced"  # 8 < 11 ft/s against V_r


def test_c8_needs_the_contrast():
    runs = _good_runs()
    for s in (1, 3):
        for c in ("I", "II"):
            runs[(s, c, "constrained", "g")] = _departed_metrics(4.0)
    r = {x.claim: x for x in claims_table(runs, ("g",))}["C8"]
    assert r.verdict["g"] == "not reproduced"
    assert "the constrained design departs as well" in r.reason["g"]
    assert "contrast" in r.reason["g"] and "E1" in r.reason["g"]
    # one pair with the contrast: partly reproduced
    runs[(1, "II", "constrained", "g")] = _fake_metrics()
    r = {x.claim: x for x in claims_table(runs, ("g",))}["C8"]
    assert r.verdict["g"] == "partly reproduced (S2 vs S1, case II)"


def test_c8_of_a_plug_in_design_names_the_design_not_erratum_e1():
    """A plug-in column reads the design's own runs of S2/S4 (no unconstrained variant):
    bounded there is 'not reproduced', explained without the paper's auxiliary systems."""
    runs = {(s, c, "lqr", "paper"): _fake_metrics() for s in (1, 2, 3, 4) for c in ("I", "II")}
    r = {x.claim: x for x in claims_table(runs, (), designs=("lqr",))}["C8"]
    assert r.verdict["lqr"] == "not reproduced"
    assert "the design stays bounded in S2/I" in r.reason["lqr"]
    assert "no unconstrained variant" in r.reason["lqr"]
    assert "E1" not in r.reason["lqr"] and "sigma" not in r.reason["lqr"]


def test_departed_runs_are_explained_by_the_departure_only():
    """No value or reason of the table uses a number computed after a departure."""
    runs = _good_runs()
    for s in (1, 3):
        for c in ("I", "II"):
            runs[(s, c, "constrained", "g")] = _departed_metrics(4.13)
    rows = claims_table(runs, ("g",), _OFFSETS, _FEAS)
    for r in rows:
        text = r.ours["g"] + " " + r.reason["g"]
        assert "5432" not in text and "5.43e+03" not in text, (r.claim, text)
        if r.claim in ("C1", "C2", "C3", "C5", "C6", "C7", "C9", "C10", "C11", "C12"):
            assert "departed at t = 4.13 s (alpha = 0.1751 left Table 1" in r.reason["g"], r.claim
    by = {r.claim: r for r in rows}
    assert by["C1"].ours["g"] == "departed at 4.13 s (before: 0.25 ft/s)"
    # the feasibility along the reference is stated as such (not from the run)
    assert "independent of the run" in by["C1"].reason["g"]
    assert "recovered at t = 295.4 s" in by["C6"].reason["g"]


def test_claims_file_is_data(tmp_path):
    from fahv_analysis.paper.claims import claims_file, load_claims

    claims = load_claims()
    assert list(claims) == [f"C{i}" for i in range(1, 13)]
    assert claims["C1"].number("limit") == 11.0 and claims["C6"].number("time_II") == 63.0
    text = claims_file().read_text()
    bad = tmp_path / "c.toml"
    bad.write_text(text.replace("limit = 11.0", "limit = 'eleven'"))
    with pytest.raises(ValueError, match=r"claim\.C1\.limit: expected a number"):
        load_claims(bad)
    bad.write_text(text.replace("relative_tolerance = 0.25", "tolerance = 0.25"))
    with pytest.raises(ValueError, match=r"claim\.C6\.tolerance: unknown key"):
        load_claims(bad)


def test_runs_by_key_skips_demonstration_runs(tmp_path):
    docs = {
        "a": {
            "spec": {
                "scenario": 1,
                "case": "I",
                "design": None,
                "gains": "paper",
                "sigma0": 0.01,
                "engine": "fast",
            },
            "scenario": {"design": "constrained"},
            "metrics": {},
        }
    }
    assert runs_by_key(docs) == {}


def test_cli_simulate_short(tmp_path, capsys):
    from fahv_analysis.cli import main

    assert (
        main(
            [
                "simulate",
                "--scenario",
                "3",
                "--case",
                "II",
                "--horizon",
                "2",
                "--out",
                str(tmp_path),
                "--json",
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    (label,) = out
    assert label == "s3_caseII_constrained_paper" and out[label]["status"] == "ok"
    assert (tmp_path / "figures" / "s3_constrained_paper_tracking.png").stat().st_size > 0


def test_run_spec_bounds_are_bad_input_with_the_reason():
    from fahv_analysis.errors import BadInput
    from fahv_analysis.simulation.scenarios import (
        MAX_OUTPUT_SAMPLES,
        MAX_STEPS,
        RunSpec,
        load_scenarios,
    )

    scenarios = load_scenarios()
    for spec, match in (
        # the step bound is the fixed-step engine's (the default engine ignores --step)
        (RunSpec(1, "I", engine="fixed-step", step=1e-9), "steps is too many"),
        (RunSpec(1, "I", engine="fixed-step", horizon=1e9), "steps is too many"),
        (RunSpec(1, "I", horizon=1e9), "output samples is too many"),
        (RunSpec(1, "I", dt_out=1e-6), "output samples is too many"),
        (RunSpec(1, "I", sigma0=float("nan")), "sigma0 must be a finite number"),
        (RunSpec(1, "I", horizon=-1.0), "horizon must be > 0"),
    ):
        with pytest.raises(BadInput, match=match):
            spec.validate(scenarios)
    # the largest allowed run is accepted
    RunSpec(
        1, "I", engine="fixed-step", step=300.0 / MAX_STEPS, dt_out=300.0 / MAX_OUTPUT_SAMPLES
    ).validate(scenarios)
    RunSpec(1, "I", step=1e-9).validate(scenarios)  # the adaptive engine (default) takes no step


def test_an_untrimmable_nominal_point_is_an_analysis_answer(params):
    from fahv_analysis.errors import AnalysisFailed
    from fahv_analysis.simulation.scenarios import RunSpec, run_scenario

    bad = params.with_values({"input_limits.phi": {"lower": 0.1, "upper": 0.2}})
    with pytest.raises(AnalysisFailed, match="nominal Table-2 trim failed"):
        run_scenario(RunSpec(1, "I", horizon=0.1), bad)


def _batch_files(out, specs):
    files = {}
    for spec in specs:
        d = out / spec.label()
        files[spec.label()] = (d / "history.csv").read_bytes()
        doc = json.loads((d / "metrics.json").read_text())
        doc["metrics"].pop("wall_time_s")
        doc["metrics"].get("engine_stats", {}).pop("wall_time_s", None)
        files[spec.label() + "/metrics"] = json.dumps(doc, sort_keys=True)
    return files


def test_serial_pool_and_dask_batches_are_identical(tmp_path):
    specs = [RunSpec(1, "I", horizon=1.0), RunSpec(3, "II", horizon=1.0)]
    run_batch(specs, tmp_path / "serial")
    reference = _batch_files(tmp_path / "serial", specs)
    run_batch(specs, tmp_path / "pool", workers=2)
    assert _batch_files(tmp_path / "pool", specs) == reference
    pytest.importorskip("distributed")
    run_batch(specs, tmp_path / "dask", workers=2, dask="local")
    assert _batch_files(tmp_path / "dask", specs) == reference


def test_changed_code_recomputes_the_batch(tmp_path, monkeypatch):
    import fahv_analysis.provenance as provenance
    import fahv_analysis.studies.scenario_batch as runs_mod

    specs = [RunSpec(1, "I", horizon=1.0)]
    first = run_batch(specs, tmp_path)
    real = runs_mod._worker
    calls = []
    monkeypatch.setattr(runs_mod, "_worker", lambda task: calls.append(task) or real(task))
    assert run_batch(specs, tmp_path) == first and calls == []
    monkeypatch.setattr(provenance, "code_fingerprint", lambda: "e" * 64)
    again = run_batch(specs, tmp_path)
    assert (
        len(calls) == 1
        and again[specs[0].label()]["input_hash"] != first[specs[0].label()]["input_hash"]
    )


def test_c1_reason_names_the_best_controller_that_tracks_h_d():
    good = _good_runs()
    bad = dict(good)
    bad[(1, "I", "constrained", "g")] = _fake_metrics(zv=400.0, zh=60.0, de_sat=True)
    stuck = {"time_s": 255.5, "V_ftps": 7912.0, "h_ft": 98488.0, "status": "no_balance"}
    feas = {(1, "I"): _FEAS[(1, "I")] | {
        "best_controller_tracking_h": {"max_lag_ftps": 2685.4, "max_lag_time_s": 255.5,
                                       "stuck": stuck},
    }}  # fmt: skip
    reason = {r.claim: r for r in claims_table(bad, ("g",), _OFFSETS, feas)}["C1"].reason["g"]
    assert "the best controller lags up to 2685 ft/s and is stuck at t = 255.5 s" in reason
    assert "no controller keeps it below 11 ft/s" in reason
