"""The paper style for figures: exact column sizes, LaTeX fonts, vector PDF and PGF that
LaTeX compiles."""

from __future__ import annotations

import subprocess

import matplotlib as mpl
import numpy as np
import pytest
from matplotlib.figure import Figure

from fahv_analysis.figures import save_figure
from fahv_analysis.figures.style import COLUMN_WIDTHS_IN, figure_style, paper_size

from .helpers import require_tools


def _figure() -> Figure:
    fig = Figure(figsize=(11, 4.5), layout="constrained")
    ax0, ax1 = fig.subplots(1, 2)
    t = np.linspace(0, 10, 200)
    ax0.plot(t, np.sin(t), label=r"$\sigma_\phi$")
    ax0.set_xlabel("time [s]")
    ax0.set_ylabel(r"$\xi_{\delta_e}$ [rad]")
    ax0.legend()
    ax1.plot(t, -np.cos(t))
    return fig


def _pdfinfo(path) -> dict[str, str]:
    out = subprocess.run(["pdfinfo", str(path)], capture_output=True, text=True, check=True)
    return dict(
        (k.strip(), v.strip()) for k, v in (ln.split(":", 1) for ln in out.stdout.splitlines())
    )


@pytest.mark.parametrize("columns", [1, 2])
def test_paper_pdf_has_the_column_width_and_embedded_latex_fonts(tmp_path, columns):
    require_tools("pdfinfo", "pdffonts")
    with figure_style("paper", columns=columns):
        fig = _figure()
        paths = save_figure(fig, tmp_path / "f")
        assert mpl.rcParams["font.family"] == ["serif"]
    assert mpl.rcParams["font.family"] != ["serif"]  # restored on exit
    assert sorted(p.suffix for p in paths) == [".pdf", ".pgf"]
    w, _, h = _pdfinfo(tmp_path / "f.pdf")["Page size"].split()[:3]
    assert float(w) == pytest.approx(72 * COLUMN_WIDTHS_IN[columns], abs=0.5)
    assert 72 * 1.0 < float(h) < 72 * 8.0
    fonts = subprocess.run(
        ["pdffonts", str(tmp_path / "f.pdf")], capture_output=True, text=True, check=True
    ).stdout.splitlines()[2:]
    assert fonts
    for line in fonts:
        assert "Type 3" not in line, line  # TrueType (pdf.fonttype 42), as publishers ask
        assert " yes " in line, line  # embedded
    names = " ".join(ln.split()[0] for ln in fonts)
    assert "stix" in names.lower(), names  # the paper's serif fonts, not DejaVu Sans


def test_pgf_compiles_in_latex(tmp_path):
    require_tools("pdflatex", "pdfinfo")
    with figure_style("paper", columns=1):
        save_figure(_figure(), tmp_path / "f", ("pgf",))
    (tmp_path / "doc.tex").write_text(
        "\\documentclass[twocolumn]{article}\n\\usepackage{pgf}\n\\begin{document}\n"
        "\\begin{figure}\\centering\\resizebox{\\columnwidth}{!}{\\input{f.pgf}}"
        "\\caption{x}\\end{figure}\ntext\n\\end{document}\n"
    )
    proc = subprocess.run(
        ["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "doc.tex"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert _pdfinfo(tmp_path / "doc.pdf")["Pages"] == "1"


def test_report_style_writes_png_by_default(tmp_path):
    paths = save_figure(_figure(), tmp_path / "r")
    assert [p.suffix for p in paths] == [".png"]
    with figure_style("report", 1, ("svg", "png", "svg")):
        paths = save_figure(_figure(), tmp_path / "v")
    assert [p.suffix for p in paths] == [".svg", ".png"]
    with figure_style("paper", 1, ("png",)):
        paths = save_figure(_figure(), tmp_path / "p")
    assert [p.suffix for p in paths] == [".png"]
    with pytest.raises(ValueError, match="figure format 'jpg'"), figure_style(formats=("jpg",)):
        pass


def test_cli_formats(tmp_path, capsys):
    """``--formats``: the files written; a bad name is bad input (exit 2, nothing run)."""
    from fahv_analysis.cli import main

    out = tmp_path / "env"
    assert main(["envelope", "--grid", "3x3", "--formats", "pdf,png", "--out", str(out)]) == 0
    assert sorted(p.suffix for p in out.glob("envelope.*")) == [".csv", ".pdf", ".png"]
    capsys.readouterr()
    bad = tmp_path / "bad"
    assert main(["envelope", "--grid", "3x3", "--formats", "png,jpg", "--out", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "--formats" in err and "'jpg'" in err and len(err.strip().splitlines()) == 1
    assert not bad.exists()


def test_bad_style_and_columns():
    with pytest.raises(ValueError, match="figure style"), figure_style("poster"):
        pass
    with pytest.raises(ValueError, match="columns"):
        paper_size((4, 3), columns=3)


def test_cli_style_paper(tmp_path, capsys):
    """``--style paper`` on a figure-writing command: PDF + PGF at the text width."""
    from fahv_analysis.cli import main

    require_tools("pdfinfo")
    out = tmp_path / "env"
    args = ["envelope", "--grid", "3x3", "--style", "paper", "--columns", "2", "--out", str(out)]
    assert main(args) == 0
    assert capsys.readouterr().err == ""  # no font-tool chatter
    assert (out / "envelope.pgf").stat().st_size > 1000
    assert not (out / "envelope.png").exists() and not (out / "envelope.svg").exists()
    w = float(_pdfinfo(out / "envelope.pdf")["Page size"].split()[0])
    assert w == pytest.approx(72 * COLUMN_WIDTHS_IN[2], abs=0.5)
    assert mpl.rcParams["font.family"] != ["serif"]  # the style ended with the command


def test_cli_diagram_style_paper(tmp_path, capsys):
    from fahv_analysis.cli import main

    out = tmp_path / "d"
    assert main(["diagram", "--format", "tikz", "--style", "paper", "--out", str(out)]) == 0
    doc = (out / "closed_loop_constrained_step.tex").read_text()
    pic = (out / "closed_loop_constrained_step_picture.tex").read_text()
    assert r"\documentclass" in doc and r"\documentclass" not in pic
    assert r"$\sigma_{\phi}" in pic and "layout compact" in pic
