"""Verdicts of the designs comparison are written from the numbers (issue 14 §3)."""

from __future__ import annotations

from fahv_analysis.studies.design_comparison import QUANTITIES, comparison_verdicts


def _rec(survived_I, zv_I, alpha, eps=None, mc=None):
    return {
        "tracking": {
            "I": {"survived": survived_I, "max_abs_z_V": zv_I, "max_abs_z_h": 1.0,
                  "phi_saturation_s": 0.0},
            "II": {"survived": True, "max_abs_z_V": 1.0, "max_abs_z_h": 1.0,
                   "phi_saturation_s": 0.0},
        },
        "margins": {"loops": {"phi": {"disk_alpha": alpha}}},
        "certificate": {"eps": eps},
        "montecarlo": {"departed_fraction": mc},
        "worst_case": {"error": "RuntimeError: boom"},
    }  # fmt: skip


def test_verdicts_name_best_worst_ties_departed_and_missing():
    doc = {
        "designs": {
            "a": _rec(True, 5.0, 1.2, eps=0.3, mc=0.0),
            "b": _rec(True, 9.0, 0.8, eps=None, mc=0.5),
            "c": _rec(False, 0.1, 1.2, eps=0.1, mc=0.5),
        }
    }
    v = comparison_verdicts(doc)
    assert set(v) == set(QUANTITIES)
    # c departed: its small pre-departure maximum is not ranked
    assert v["max_abs_z_V_I"].startswith("max |z_V|, case I: best a (5 ft/s), worst b (9 ft/s)")
    assert "c departed" in v["max_abs_z_V_I"]
    assert v["survived_I"].endswith("yes for a, b; no for c")
    # higher is better, a tie is named together
    assert "best a, c (1.2)" in v["disk_alpha_phi"] and "worst b (0.8)" in v["disk_alpha_phi"]
    assert "not computed for b" in v["certified_eps"]
    assert (
        "best a (0)" in v["mc_departed_fraction"]
        and "worst b, c (0.5)" in v["mc_departed_fraction"]
    )
    assert v["worst_case_disk_alpha"] == (
        "worst-case multiloop disk margin found (case I size): not computed for any design"
    )
    # one design left to compare: said so, not "best"
    doc["designs"]["b"]["tracking"]["I"]["survived"] = False
    assert comparison_verdicts(doc)["max_abs_z_V_I"].startswith(
        "max |z_V|, case I: only a to compare (5 ft/s)"
    )
    # the same numbers for everyone
    doc["designs"]["b"]["tracking"]["II"]["max_abs_z_h"] = 1.0
    assert "for every design" in comparison_verdicts(doc)["max_abs_z_h_II"]


def test_every_study_of_the_comparison_runs_for_a_design(tmp_path):
    """The orchestration end to end on tiny settings: no study records an error."""
    from fahv_analysis.params import default_parameters
    from fahv_analysis.studies.design_comparison import (
        ComparedDesign,
        ComparisonSettings,
        compare_designs,
    )

    st = ComparisonSettings(horizon=1.0, margins_grid=(2, 2), mc_runs=1, margin_samples=1,
                            margin_evals=1)  # fmt: skip
    doc = compare_designs([ComparedDesign("retuned", "constrained", "retuned")],
                          default_parameters(), st, tmp_path)  # fmt: skip
    rec = doc["designs"]["retuned"]
    for study in ("tracking", "margins", "certificate", "montecarlo", "worst_case"):
        assert "error" not in rec[study], (study, rec[study])
        assert rec["wall_time_s"][study] >= 0.0
    assert rec["montecarlo"]["runs"] == 1
    assert (tmp_path / "comparison.json").is_file()


def test_speed_error_is_against_the_scenario_reference_for_a_governed_design():
    """A reference governor's V_d lags the scenario's reference V_r: its small |z_V| is
    not a tracking error, so the speed-error quantity takes |V - V_r| for it (and |z_V|,
    which is V - V_r there, for a design without a governor)."""
    from fahv_analysis.studies.design_comparison import quantity_values

    governed = _rec(True, 0.7, 1.0)
    governed["tracking"]["I"]["max_abs_V_minus_V_r"] = 1237.0
    plain = _rec(True, 9.0, 1.0)
    plain["tracking"]["I"]["max_abs_V_minus_V_r"] = None
    doc = {"designs": {"ff": governed, "paper": plain}}
    assert quantity_values(doc, "max_abs_V_minus_V_r_I") == {"ff": 1237.0, "paper": 9.0}
    assert quantity_values(doc, "max_abs_z_V_I") == {"ff": 0.7, "paper": 9.0}
    v = comparison_verdicts(doc)["max_abs_V_minus_V_r_I"]
    assert "best paper (9 ft/s)" in v and "worst ff (1237 ft/s)" in v


def test_unstable_envelope_points_are_a_quantity():
    """The envelope-minimum margins are over the stable points; how many trimmable points
    are unstable is compared too, so a design unstable somewhere is not hidden by them."""
    from fahv_analysis.studies.design_comparison import quantity_values

    a, b, c = _rec(True, 1.0, 1.0), _rec(True, 1.0, 1.0), _rec(True, 1.0, 1.0)
    a["margins"]["status_counts"] = {"ok": 98, "unstable": 20, "not trimmable": 282}
    b["margins"]["status_counts"] = {"ok": 118, "not trimmable": 282}
    doc = {"designs": {"a": a, "b": b, "c": c}}
    assert quantity_values(doc, "unstable_points") == {"a": 20, "b": 0, "c": None}
    v = comparison_verdicts(doc)["unstable_points"]
    assert "best b (0)" in v and "worst a (20)" in v and "not computed for c" in v
