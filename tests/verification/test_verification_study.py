"""One verification study (issue 13 §4): ``fahv verify`` and the report's verification
stage run :func:`~fahv_analysis.studies.verification_study.run_verification` and write
the same certificate files for the same inputs."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import pytest

from fahv_analysis.cli import main

SAMPLES = 5000
#: the report verifies the paper's three designs; one is enough to compare (and quick)
DESIGNS = ["constrained"]


def _certificates(root: Path, label: str) -> dict[str, dict]:
    """``relative name -> document`` of the certificate files of one design, without the
    provenance block (the report's names the scenario file) and the digest over it."""
    names = [
        *root.glob(f"lyapunov_{label}_nominal.json"),
        *root.glob(f"ellipsoid_{label}_nominal_*.json"),
        *(root / f"grid_{label}").glob("*.json"),
    ]
    out = {}
    for f in names:
        if f.name == "grid_summary.json":
            continue
        doc = json.loads(f.read_text())
        assert doc["integrity"]["digest"], f
        doc.pop("integrity")
        doc["metadata"].pop("provenance")
        out[f.relative_to(root).as_posix()] = doc
    return out


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    from fahv_analysis.report.sections.verification import stage_verification

    cli = tmp_path_factory.mktemp("cli")
    with contextlib.redirect_stdout(io.StringIO()):
        rc = main(
            [
                "verify",
                "--design",
                "constrained",
                "--grid",
                "3x3",
                "--rbf-samples",
                str(SAMPLES),
                "--out",
                str(cli),
            ]
        )
    stage = tmp_path_factory.mktemp("stage")
    summary = stage_verification(
        None, ["paper"], (3, 3), stage / "no-scenarios", rbf_samples=SAMPLES, designs=DESIGNS
    )(stage)
    return rc, cli, stage, summary


def test_the_command_and_the_report_stage_write_the_same_certificates(both):
    rc, cli, stage, summary = both
    assert rc == 0
    a = _certificates(cli, "constrained")
    b = _certificates(stage / "paper", "constrained")
    assert "lyapunov_constrained_nominal.json" in a
    assert len([n for n in a if n.startswith("ellipsoid_")]) == 3
    assert any(n.startswith("grid_constrained/lyapunov_V") for n in a)
    assert any(n.startswith("grid_constrained/cqlf_region_") for n in a)
    assert sorted(a) == sorted(b)
    for name in a:
        assert a[name] == b[name], name
    # the same grid and the same RBF errors
    ga = json.loads((cli / "grid_constrained" / "grid_summary.json").read_text())
    gb = json.loads((stage / "paper" / "grid_constrained" / "grid_summary.json").read_text())
    assert ga == gb
    ra = json.loads((cli / "rbf_error.json").read_text())
    rb = json.loads((stage / "paper" / "rbf_error.json").read_text())
    ra.pop("provenance"), rb.pop("provenance")
    assert ra == rb


def test_the_report_stage_rechecks_every_certificate_it_wrote(both):
    _, _, stage, summary = both
    written = list((stage / "paper").glob("*_nominal*.json")) + [
        f
        for f in (stage / "paper" / "grid_constrained").glob("*.json")
        if f.name != "grid_summary.json"
    ]
    assert summary["rechecks"] == {"files": len(written), "hold": len(written)}
    grid = summary["gains"]["paper"]["grid"]
    assert grid["directory"] == "paper/grid_constrained"
    assert list((stage / "paper" / "grid_constrained").glob("cqlf_regions.*"))


def test_the_report_section_reads_the_study_files(both, tmp_path):
    from fahv_analysis.report.document import Assets
    from fahv_analysis.report.sections.verification import section_verification
    from fahv_analysis.report.stages import StageResult

    _, _, stage, summary = both
    result = StageResult("verification", stage, summary, False, 0.0, "")
    section = section_verification(result, Assets(tmp_path / "report"), ["paper"])
    assert len(section.tables) == 4
    # the region map of the grid directory of the study
    assert len(section.figures) == 1
    assert list((tmp_path / "report" / "figures").glob("cqlf_regions_paper.*"))
    assert any("2 of 2 points" in b for b in section.bullets), section.bullets
