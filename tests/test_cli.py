"""The ``fahv`` command line: conventions, exit codes, outputs."""

from __future__ import annotations

import csv
import json

import pytest

from fahv_analysis.cli import main


def test_trim_json(capsys):
    assert main(["trim", "--V", "7846", "--h", "85000", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ok"] is True
    assert out["alpha"] == pytest.approx(0.0606, abs=1e-4)
    assert set(out["authority"]) == {"phi", "delta_e"}


def test_trim_text(capsys):
    assert main(["trim", "--V", "7846", "--h", "85000"]) == 0
    out = capsys.readouterr().out
    for word in ("alpha", "phi", "delta_e", "delta_c", "eta", "residual", "authority"):
        assert word in out


def test_trim_failure_exit_code_and_one_line_reason(capsys):
    assert main(["trim", "--V", "11000", "--h", "70000"]) == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "qbar" in err


def test_bad_parameter_file_is_one_line_error(tmp_path, capsys):
    bad = tmp_path / "p.toml"
    bad.write_text('name = "x"\ndescription = "y"\n')
    assert main(["trim", "--V", "7846", "--h", "85000", "--params", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and str(bad) in err and "missing section" in err


def test_envelope_writes_table_and_map(tmp_path, capsys):
    args = ["envelope", "--grid", "6x5", "--formats", "png,svg", "--out", str(tmp_path)]
    assert main(args) == 0
    rows = list(csv.DictReader((tmp_path / "envelope.csv").open()))
    assert len(rows) == 30
    for row in rows:
        if row["trimmable"] == "False":
            assert row["reason"]
    for name in ("envelope.png", "envelope.svg", "envelope_summary.json"):
        assert (tmp_path / name).stat().st_size > 0
    assert not (tmp_path / "envelope.pdf").exists()  # only the formats asked for


def test_params_flag_round_trip(tmp_path, params, capsys):
    from fahv_analysis.params import dump_parameters

    path = dump_parameters(params, tmp_path / "mine.toml")
    assert main(["trim", "--V", "7846", "--h", "85000", "--params", str(path), "--json"]) == 0


def test_help_mentions_units(capsys):
    assert main(["trim", "--help"]) == 0
    assert "[ft/s]" in capsys.readouterr().out


def test_bad_grid_argument(capsys):
    assert main(["envelope", "--grid", "40"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--grid" in err and "'40'" in err
