"""Report stages on every executor (issue 13 §3): a stage run in this process, on a
process pool and on a Dask local cluster writes byte-identical result files.

Each backend runs the stage in the same directory (moved aside afterwards), so that
files recording paths compare byte for byte too. Not compared: the figures (their
metadata carry creation dates), the study stores (rows record when and where they were
computed) and the entries that say how a run was computed (wall time, backend).
A change of code recomputing a stage is tested in ``test_stages.py``.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

#: files that are not results (figures carry dates, stores carry timing)
SKIP_SUFFIXES = {".png", ".svg", ".pdf", ".pgf", ".jsonl", ".tmp"}
#: entries that record how a result was computed, not what it is
RUN_KEYS = {"wall_time_s", "wall_time", "backend", "elapsed_s", "timing", "workers"}


def _strip(doc):
    if isinstance(doc, dict):
        return {k: _strip(v) for k, v in doc.items() if k not in RUN_KEYS}
    if isinstance(doc, list):
        return [_strip(v) for v in doc]
    return doc


def _results(d: Path) -> dict[str, bytes]:
    out = {}
    for f in sorted(d.rglob("*")):
        if f.is_file() and f.suffix not in SKIP_SUFFIXES:
            data = f.read_bytes()
            if f.suffix == ".json":
                doc = json.loads(data)
                stripped = _strip(doc)
                if stripped != doc:  # a run record: its results, without the timing
                    data = json.dumps(stripped, sort_keys=True).encode()
            out[f.relative_to(d).as_posix()] = data
    return out


def _on_every_backend(tmp_path: Path, make_stage) -> dict[str, tuple[dict, dict]]:
    """``backend -> (summary, result files)`` of the stage ``make_stage(workers, dask)``."""
    pytest.importorskip("distributed")
    work = tmp_path / "stage"
    out = {}
    for backend, workers, dask in (("serial", 1, None), ("pool", 2, None), ("dask", 2, "local")):
        work.mkdir()
        summary = make_stage(workers, dask)(work)
        out[backend] = (_strip(json.loads(json.dumps(summary, default=str))), _results(work))
        shutil.move(work, tmp_path / backend)
    return out


def _assert_identical(runs: dict[str, tuple[dict, dict]]) -> None:
    summary, files = runs["serial"]
    assert files, "the stage wrote no result files"
    for backend in ("pool", "dask"):
        other_summary, other = runs[backend]
        assert sorted(other) == sorted(files), backend
        for name, data in files.items():
            assert other[name] == data, f"{backend}: {name} differs from the serial run"
        assert other_summary == summary, backend


def test_the_margins_stage_is_identical_on_every_backend(tmp_path):
    from fahv_analysis.report.sections.margins import stage_margins

    runs = _on_every_backend(
        tmp_path, lambda workers, dask: stage_margins(None, ["paper"], (3, 3), workers, dask)
    )
    _assert_identical(runs)
    assert "paper/margins.csv" in runs["serial"][1]


def test_the_verification_stage_is_identical_on_every_backend(tmp_path):
    from fahv_analysis.report.sections.verification import stage_verification

    def make(workers, dask):
        return stage_verification(
            None,
            ["paper"],
            (3, 3),
            tmp_path / "no-scenarios",
            workers,
            dask,
            rbf_samples=5000,
            designs=["constrained"],
        )

    runs = _on_every_backend(tmp_path, make)
    _assert_identical(runs)
    files = runs["serial"][1]
    assert "certificates.csv" in files and "paper/grid_constrained/grid_summary.json" in files


def test_the_montecarlo_stage_is_identical_on_every_backend(tmp_path):
    from fahv_analysis.report.sections.montecarlo import stage_montecarlo

    settings = {
        "mc_runs": 3,
        "horizon": 2.0,
        "mc_worst_evals": 2,
        "mc_margin_samples": 3,
        "mc_margin_evals": 4,
    }
    runs = _on_every_backend(
        tmp_path, lambda workers, dask: stage_montecarlo(None, ["paper"], settings, workers, dask)
    )
    _assert_identical(runs)
    assert "montecarlo.json" in runs["serial"][1]
