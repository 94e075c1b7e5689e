"""The ``fahv margins`` command: outputs, resume, exit codes."""

from __future__ import annotations

import csv
import json

from fahv_analysis.cli import main


def test_margins_writes_tables_and_maps_and_resumes(tmp_path, capsys):
    args = ["margins", "--grid", "3x3", "--out", str(tmp_path), "--no-progress", "--json"]
    assert main(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["points"] == 9 and summary["trimmable"] == 2 and summary["computed"] == 9
    rows = list(csv.DictReader((tmp_path / "margins.csv").open()))
    assert len(rows) == 27
    assert {r["loop"] for r in rows} == {"phi", "delta_e", "multiloop"}
    for r in rows:
        if r["status"] != "ok":
            assert r["reason"]
    for name in ("map_disk_alpha.png", "map_delay_margin_s.png"):
        assert (tmp_path / name).stat().st_size > 0
    # the second run reuses every point
    assert main([*args, "--no-maps"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["computed"] == 0 and again["reused"] == 9


def test_margins_text_output(tmp_path, capsys):
    assert main(["margins", "--grid", "3x3", "--out", str(tmp_path), "--no-maps"]) == 0
    out = capsys.readouterr().out
    assert "2 of 9 points trimmable" in out and "worst multiloop: disk_alpha" in out


def test_margins_bad_input_is_a_one_line_error(tmp_path, capsys):
    assert main(["margins", "--grid", "3x3", "--workers", "0", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--workers" in err
    missing = tmp_path / "nope.toml"
    assert main(["margins", "--gains", str(missing), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "nope.toml" in err


def test_margins_without_analysable_points_exits_1(tmp_path, capsys, gains):
    from fahv_analysis.params.gains import dump_gains

    # tau_Q = 20 s: the pitch loop is unstable at every trimmable point of the 3 x 3 grid
    path = dump_gains(gains.with_values({"altitude.tau_Q": 20.0}), tmp_path / "bad.toml")
    args = ["margins", "--grid", "3x3", "--gains", str(path), "--out", str(tmp_path / "o")]
    assert main([*args, "--no-maps", "--no-progress"]) == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "no grid point" in err


def test_margins_help_mentions_units(capsys):
    assert main(["margins", "--help"]) == 0
    out = capsys.readouterr().out
    assert "[ft/s]" in out and "rad/s" in out
