"""The report's feasibility stage and section (fahv_analysis.report.sections.feasibility)."""

from __future__ import annotations

import json

import pytest

from fahv_analysis.report.document import Assets
from fahv_analysis.report.sections.feasibility import section_feasibility, stage_feasibility
from fahv_analysis.report.stages import StageResult

SETTINGS = {
    "horizon": 3.0,
    "feas_dt": 2.0,
    "feas_horizon": 10.0,
    "feas_best": True,
    "feas_mc_samples": 2,
    "ff_mc_runs": 1,
}


@pytest.mark.slow  # about 2 min: the eight references, two diagnoses, five design runs
def test_stage_and_section(tmp_path):
    d = tmp_path / "stage"
    d.mkdir()
    out = stage_feasibility(None, SETTINGS)(d)
    assert set(out["verdicts"]) == {f"s{s}_case{c}" for s in (1, 2, 3, 4) for c in ("I", "II")}
    doc = json.loads((d / "feasibility_report.json").read_text())
    assert doc["provenance"]["package"] == "fahv-analysis"
    # the paper's design departs in the diagnosis; the mechanism is complete for both cases
    assert [dg["ok"] for dg in out["diagnosis"]] == [True, True]
    assert len(out["constrained_ff"]) == 4 and out["constrained_ff_mc"]["runs"] == 1
    sec = section_feasibility(StageResult("feasibility", d, out, False, 0.0, "h"), Assets(tmp_path))
    assert len(sec.tables[0]["rows"]) == 8 and len(sec.figures) == 4
    for fig in sec.figures:  # every figure as PNG (the report's default formats)
        assert set(fig["links"]) == {"png"}
    assert any("Wilson 95 % interval" in p for p in sec.paragraphs)
