"""Every output says where it came from; every resumable store is keyed by the code.

The provenance block (:func:`fahv_analysis.provenance.provenance`) against the files'
bytes; and the stores (scenario batches, envelope margins, Monte Carlo campaigns, report
stages) run from a copy of the package: a second run with the same code resumes, a run
after a kernel's source was edited recomputes.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

from fahv_analysis.provenance import code_fingerprint, package_files, provenance

from .helpers import copy_packages, subprocess_env


def _sha(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def test_block_for_the_shipped_sets():
    from fahv_analysis import __version__
    from fahv_analysis.params import parameter_hash, shipped_parameter_file
    from fahv_analysis.params.gains import shipped_gain_file
    from fahv_analysis.simulation.scenarios import scenario_file

    b = provenance(params=None, gains=["paper", "retuned"], scenarios=True)
    assert b["package_version"] == __version__
    assert b["code_fingerprint"] == code_fingerprint() and len(b["code_fingerprint"]) == 64
    p = b["parameters"]
    assert p["source"] == "shipped default parker2007-representative"
    assert p["sha256"] == _sha(shipped_parameter_file())
    from fahv_analysis.params import default_parameters

    assert p["values_sha256"] == parameter_hash(default_parameters())
    assert p["values_match_file"] is True
    for g in ("paper", "retuned"):
        assert b["gains"][g]["source"] == f"shipped {g}"
        assert b["gains"][g]["sha256"] == _sha(shipped_gain_file(g))
    assert b["scenarios"] == {
        "source": "shipped scenarios",
        "path": str(scenario_file().resolve()),
        "sha256": _sha(scenario_file()),
    }
    # the designs beyond the paper read their additions from the shipped design files
    from fahv_analysis.params.design_ff import shipped_design_file

    ff = b["design_files"]["constrained-ff"]
    assert ff["sha256"] == _sha(shipped_design_file("constrained-ff"))
    assert ff["path"] == str(shipped_design_file("constrained-ff").resolve())
    # what a result does not depend on is left out
    assert set(provenance(params=None)) == {
        "package",
        "package_version",
        "code_fingerprint",
        "code_location",
        "parameters",
    }


def test_block_for_user_files_and_changed_values(tmp_path):
    from fahv_analysis.params import default_parameters, dump_parameters, load_parameters
    from fahv_analysis.params.gains import dump_gains, load_gains

    pfile = dump_parameters(default_parameters(), tmp_path / "vehicle.toml")
    gfile = dump_gains(load_gains("retuned"), tmp_path / "my-gains.toml")
    b = provenance(params=str(pfile), gains=gfile)
    assert b["parameters"]["source"] == "file"
    assert b["parameters"]["path"] == str(pfile.resolve())
    assert b["parameters"]["sha256"] == _sha(pfile)
    (rec,) = b["gains"].values()
    assert rec["source"] == "file" and rec["sha256"] == _sha(gfile)
    # values changed after loading keep the file name: the record says they differ
    params = load_parameters(pfile)
    changed = params.with_values({"mass.m": params.mass.m * 1.01}, "test")
    rec = provenance(params=changed)["parameters"]
    assert rec["path"] == str(pfile.resolve())
    assert rec["values_match_file"] is False


def test_fingerprint_covers_code_and_data_not_caches():
    packages = ("fahv_analysis", "fahv_analysis.verification")
    names = [n for pkg in packages for n, _ in package_files(pkg)]
    for name in (
        "fahv_analysis/provenance.py",
        "fahv_analysis/paper/errata.toml",
        "fahv_analysis/report/templates/report.md.j2",
        "fahv_analysis/params/gains/paper.toml",
        "fahv_analysis/verification/certificates.py",
    ):
        assert name in names, name
    assert not [n for n in names if "__pycache__" in n or n.endswith((".pyc", ".nbi", ".nbc"))]


_STUDY = r"""
import json, sys
from pathlib import Path

out = Path(sys.argv[1])
from fahv_analysis.provenance import code_fingerprint, package_directory

res = {"code": code_fingerprint(), "location": str(package_directory("fahv_analysis"))}

# scenario batch: one 1-s run
from fahv_analysis.studies.scenario_batch import run_batch
from fahv_analysis.simulation.scenarios import RunSpec

spec = RunSpec(1, "I", None, "paper", "fast", 1.0)
metrics = out / "batch" / spec.label() / "metrics.json"
before = metrics.stat().st_mtime_ns if metrics.is_file() else None
docs = run_batch([spec], out / "batch")
res["batch_recomputed"] = metrics.stat().st_mtime_ns != before
res["batch_provenance"] = docs[spec.label()]["provenance"]["code_fingerprint"]

# envelope margins: a 2 x 2 grid
from fahv_analysis.studies.envelope_margins import envelope_margins

run = envelope_margins(None, "paper", "constrained", (2, 2), out_dir=out / "margins",
                       progress=False)
res["margins"] = {"computed": run.computed, "reused": run.reused}

# Monte Carlo: a 2-run campaign of 1 s
from fahv_analysis.studies.montecarlo import CampaignSpec, run_campaign

mc = run_campaign(CampaignSpec(1, "I", 2, 7, "paper", horizon=1.0), out / "mc")
res["montecarlo"] = {"computed": len(mc.computed), "rows": len(mc.rows),
                     "lines": len((out / "mc" / "runs.jsonl").read_text().splitlines())}

# a report stage
from fahv_analysis.report.stages import run_stage

st = run_stage("probe", {"x": 1}, out / "stages", lambda d: {"made_by": code_fingerprint()})
res["stage"] = {"reused": st.reused, "made_by": st.summary["made_by"]}

# what the files say about where they came from
def origin(path, *keys):
    doc = json.loads(Path(path).read_text())
    for k in keys:
        doc = doc[k]
    return doc

res["files"] = {
    "metrics.json": origin(metrics, "provenance"),
    "margins.json": origin(out / "margins" / "margins.json", "run", "provenance"),
    "margins_points.json": origin(out / "margins" / "margins_points.json", "run", "provenance"),
    "margins_summary.json": origin(out / "margins" / "margins_summary.json", "provenance"),
    "campaign.json": origin(out / "mc" / "campaign.json", "provenance"),
}
print("RESULT " + json.dumps(res))
"""


def _study(pkg: Path, out: Path) -> dict:
    proc = subprocess.run(
        [sys.executable, "-c", _STUDY, str(out)],
        cwd=out.parent,
        env=subprocess_env(pkg),
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-4000:]
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")][-1]
    return json.loads(line[len("RESULT ") :])


def test_every_store_recomputes_after_a_code_change(tmp_path):
    """The same study run three times from a copy of the package: the second run (same
    code) resumes every store, the third (a block file edited) recomputes every one."""
    pkg = copy_packages(tmp_path / "pkg")
    out = tmp_path / "out"
    out.mkdir()
    first = _study(pkg, out)
    assert first["location"] == str((pkg / "fahv_analysis").resolve())
    assert first["batch_recomputed"] and first["batch_provenance"] == first["code"]
    assert first["margins"] == {"computed": 4, "reused": 0}
    assert first["montecarlo"]["computed"] == 2
    assert first["stage"]["reused"] is False
    for name, block in first["files"].items():
        assert block["code_fingerprint"] == first["code"], name
        assert block["code_location"] == first["location"], name
        assert block["parameters"]["source"] == "shipped default parker2007-representative"
        assert block["gains"]["paper"]["source"] == "shipped paper", name
    for name in ("metrics.json", "campaign.json"):
        assert first["files"][name]["scenarios"]["source"] == "shipped scenarios"

    same = _study(pkg, out)
    assert same["code"] == first["code"]
    assert not same["batch_recomputed"]
    assert same["margins"] == {"computed": 0, "reused": 4}
    assert same["montecarlo"]["computed"] == 0 and same["montecarlo"]["rows"] == 2
    assert same["stage"]["reused"] is True

    # edit a kernel's source: a comment appended to a block file
    block = pkg / "fahv_analysis" / "system" / "blocks" / "saturation.py"
    block.write_text(block.read_text() + "\n# edited by test_provenance\n")
    edited = _study(pkg, out)
    assert edited["code"] != first["code"]
    assert edited["batch_recomputed"] and edited["batch_provenance"] == edited["code"]
    assert edited["margins"] == {"computed": 4, "reused": 0}
    assert edited["montecarlo"]["computed"] == 2 and edited["montecarlo"]["rows"] == 2
    assert edited["montecarlo"]["lines"] == 4  # the old rows are kept in the store, unread
    assert edited["stage"] == {"reused": False, "made_by": edited["code"]}
    assert all(b["code_fingerprint"] == edited["code"] for b in edited["files"].values())


def test_cli_trim_and_envelope_record_provenance(tmp_path, capsys):
    from fahv_analysis.cli import main

    assert main(["trim", "--V", "7846", "--h", "85000", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["provenance"]["code_fingerprint"] == code_fingerprint()
    assert doc["provenance"]["parameters"]["source"].startswith("shipped default")
    assert main(["envelope", "--grid", "3x3", "--out", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "envelope_summary.json").read_text())
    assert (
        summary["provenance"]["parameters"]["sha256"] == doc["provenance"]["parameters"]["sha256"]
    )


@pytest.mark.parametrize("missing", ["paper/errata.toml", "report/templates/report.md.j2"])
def test_report_with_missing_package_data_fails_at_the_start(tmp_path, missing):
    """The bug of issue 12: a package without errata.toml computed the whole report and
    then failed. Now it stops before any stage, naming the file, writing nothing."""
    pkg = copy_packages(tmp_path / "pkg")
    (pkg / "fahv_analysis" / missing).unlink()
    out, cache = tmp_path / "run", tmp_path / "cache"
    cmd = [sys.executable, "-m", "fahv_analysis.cli", "report", "--quick", "--no-progress"]
    proc = subprocess.run(
        [*cmd, "--out", str(out), "--cache", str(cache)],
        cwd=tmp_path,
        env=subprocess_env(pkg),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode != 0
    assert f"fahv_analysis/{missing}" in proc.stderr, proc.stderr
    assert not out.exists() and not cache.exists()
