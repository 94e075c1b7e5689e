"""``fahv montecarlo``: files, JSON, worst case, and errors with the offending value."""

from __future__ import annotations

import csv
import json

from fahv_analysis.cli import main


def test_montecarlo_command_writes_tables_statistics_and_figures(tmp_path, capsys):
    out = tmp_path / "mc"
    rc = main(["montecarlo", "--runs", "5", "--seed", "3", "--horizon", "1.0", "--case", "II",
               "--workers", "2", "--out", str(out), "--no-progress", "--json"])  # fmt: skip
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    stats = doc["statistics"]
    assert stats["runs"] == 5 and doc["computed_runs"] == 5
    assert "process pool (2 workers" in doc["backend"]
    with (out / "runs.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["run"]) for r in rows] == list(range(5))
    assert all(abs(float(r["s.lift.CL_alpha"])) <= 1 for r in rows)
    assert "wall_time_s" not in rows[0] and "worker" not in rows[0]
    for stem in ("mc_distributions", "mc_sensitivity"):
        assert (out / "figures" / f"{stem}.png").stat().st_size > 1000
    assert json.loads((out / "statistics.json").read_text())["spec"]["case"] == "II"
    assert "Monte Carlo campaign" in (out / "summary.md").read_text()
    # the second call finds everything done
    assert main(["montecarlo", "--runs", "5", "--seed", "3", "--horizon", "1.0", "--case",
                 "II", "--out", str(out), "--no-progress", "--json"]) == 0  # fmt: skip
    assert json.loads(capsys.readouterr().out)["computed_runs"] == 0


def test_montecarlo_worst_case_text_output(tmp_path, capsys):
    rc = main(["montecarlo", "--runs", "3", "--horizon", "0.5", "--out", str(tmp_path),
               "--worst-case", "--worst-case-evals", "2", "--margin-samples", "3",
               "--margin-evals", "4", "--no-progress", "--no-figures"])  # fmt: skip
    assert rc == 0
    text = capsys.readouterr().out
    assert "worst case, tracking: worst found" in text
    assert "worst case, margin: worst found multiloop disk alpha" in text
    doc = json.loads((tmp_path / "result.json").read_text())
    assert doc["worst_case_margin"]["cases"]["II"]["p"] == 0.2
    assert not (tmp_path / "figures").exists()  # --no-figures: no figures/ either


def test_montecarlo_bad_input_is_one_line_error(tmp_path, capsys):
    # more cases in tests/test_cli_bad_input.py
    assert main(["montecarlo", "--runs", "0", "--out", str(tmp_path)]) == 2
    assert "argument --runs: expected a whole number >= 1, got '0'" in capsys.readouterr().err
    assert main(["montecarlo", "--runs", "1", "--dask", "localhost", "--out", str(tmp_path)]) == 2
    assert "tcp://HOST:PORT" in capsys.readouterr().err
    assert main(["montecarlo", "--runs", "1", "--workers", "0", "--out", str(tmp_path)]) == 2
    assert "argument --workers: expected a whole number >= 1, got '0'" in capsys.readouterr().err
    assert (
        main(["montecarlo", "--runs", "1", "--worst-case-evals", "0", "--out", str(tmp_path)]) == 2
    )
    assert "argument --worst-case-evals: expected a whole number >= 1" in capsys.readouterr().err
    assert main(["montecarlo", "--runs", "1", "--horizon", "0.2", "--out", str(tmp_path),
                 "--no-progress"]) == 0  # fmt: skip
    capsys.readouterr()
    assert main(["montecarlo", "--runs", "1", "--horizon", "0.3", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "campaign.json" in err and "different campaign" in err
