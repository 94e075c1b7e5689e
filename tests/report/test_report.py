"""End-to-end: the quick report's structure, and the stage cache."""

from __future__ import annotations

import json
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest

from fahv_analysis.paper.claims import CLAIMS
from fahv_analysis.report.builder import build_report

# one pytest-xdist worker runs every test of the quick report (built once per worker)
pytestmark = pytest.mark.xdist_group("quick_report")

SECTIONS = (
    "Summary",
    "Parameter provenance",
    "Interconnect diagram",
    "Trim envelope",
    "Scenarios",
    "Claims of the paper",
    "Linearization and stability margins",
    "Certificates, ultimate bounds",
    "Monte Carlo robustness",
    "Errata of the paper",
    "Run manifest",
)


class _Collect(HTMLParser):
    def __init__(self):
        super().__init__()
        self.links, self.h2, self.cells, self._h2, self._td = [], [], [], False, False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "a" and "href" in a:
            self.links.append(a["href"])
        self._h2 = tag == "h2"
        self._td = tag == "td"

    def handle_endtag(self, tag):
        if tag == "h2":
            self._h2 = False
        if tag == "td":
            self._td = False

    def handle_data(self, data):
        if self._h2:
            self.h2.append(data.strip())
        if self._td:
            self.cells.append(data.strip())


def test_quick_report_through_the_installed_fahv(quick_report):
    """The README's main job from the installed package: ``fahv report --quick`` through
    the console script, in a temporary directory, exits 0 and writes the report (the
    fixture fails with the script's stderr otherwise), made by the code under test."""
    import fahv_analysis

    if quick_report.script is None:
        pytest.skip(
            "no `fahv` console script installed (pip install . installs it): the report "
            "tests ran on a report built in this process"
        )
    run = quick_report.run
    assert (run / "index.html").stat().st_size > 0
    assert (run / "report.md").stat().st_size > 0
    man = json.loads((run / "manifest.json").read_text())
    # the script ran the package this suite tests (the same files, so the same code)
    assert man["provenance"]["code_location"] == str(Path(fahv_analysis.__file__).resolve().parent)
    from fahv_analysis.provenance import code_fingerprint

    assert man["provenance"]["code_fingerprint"] == code_fingerprint()


def test_quick_report_structure(quick_report):
    run = quick_report.run
    html = (run / "index.html").read_text()
    md = (run / "report.md").read_text()
    p = _Collect()
    p.feed(html)
    headings = " | ".join(p.h2)
    for title in SECTIONS:
        assert title in headings, title
    # in this order
    positions = [headings.index(t) for t in SECTIONS]
    assert positions == sorted(positions)
    for title in SECTIONS:
        assert title in md
    # every referenced file exists and is not empty
    local = [h for h in p.links if not h.startswith(("#", "http"))]
    assert len(local) > 50
    for href in local:
        f = run / href
        assert f.is_file() and f.stat().st_size > 0, href
    for ref in re.findall(r"\]\(((?:figures|tables)/[^)]+)\)", md):
        assert (run / ref).stat().st_size > 0, ref
    # every figure once, as PNG (the default formats; --paper adds SVG and PDF)
    pngs = sorted(f.stem for f in (run / "figures").glob("*.png"))
    assert len(pngs) > 20
    # (the interconnect diagram is Graphviz's own vector drawing, SVG for the page and PDF
    # for papers, where Graphviz is installed)
    for ext in ("svg", "pdf"):
        assert {f.stem for f in (run / "figures").glob(f"*.{ext}")} <= {"interconnect"}, ext
    # by default the page shows the figure files beside it (opens fast): no inline SVG
    imgs = re.findall(r'<img src="([^"]+)"', html)
    assert len(imgs) > 20 and all(src.startswith("figures/") for src in imgs)
    for src in imgs:
        assert (run / src).stat().st_size > 0, src
    assert "<svg" not in html
    assert (run / "index.html").stat().st_size < 1_000_000
    # no nan / None in the tables
    for cell in p.cells:
        assert cell.lower() not in ("nan", "none", "null"), cell
    for table in (run / "tables").glob("*.csv"):
        text = table.read_text()
        assert not re.search(r"(^|,)(nan|None)(,|$)", text, re.M), table.name


def csv_rows(path):
    import csv

    with open(path, newline="") as fh:
        return [[r["claim"], r["statement"], r["paper"], r["gains"]] for r in csv.DictReader(fh)]


def test_claims_table_has_one_row_per_claim(quick_report):
    run = quick_report.run
    rows = (run / "tables" / "claims.csv").read_text().splitlines()[1:]
    claims = sorted({r.split(",")[0] for r in rows})
    assert claims == sorted(c for c, _, _ in CLAIMS)
    # one row per claim and column: the two gain sets, then every compared design beyond
    # the paper's (the LQR baseline, constrained-ff), run through the same scenarios
    columns = [r[3] for r in csv_rows(run / "tables" / "claims.csv")]
    assert {"lqr-baseline", "constrained-ff"} <= set(columns)
    assert len(rows) == (2 + len(set(columns) - {"paper", "retuned"})) * len(CLAIMS)


def test_montecarlo_section_matches_its_runs(quick_report):
    import csv

    run = quick_report.run
    md = (run / "report.md").read_text()
    part = md[md.index("Monte Carlo robustness") : md.index("Errata of the paper")]
    for g in ("paper", "retuned"):
        with (run / "tables" / f"mc_runs_{g}.csv").open() as fh:
            rows = list(csv.DictReader(fh))
        assert [int(r["run"]) for r in rows] == list(range(8))
        departed = sum(r["status"] != "ok" for r in rows)
        assert f"| {g} | 8 | {departed} |" in part
        assert f"figures/mc_distributions_{g}.png" in part
    assert "Worst-case searches against the deterministic cases" in part


def test_manifest(quick_report):
    run = quick_report.run
    man = json.loads((run / "manifest.json").read_text())
    assert man["parameter_values_sha256"] and man["gain_sets"].keys() == {"paper", "retuned"}
    prov = man["provenance"]
    assert prov["parameters"]["source"] == "shipped default parker2007-representative"
    assert prov["parameters"]["sha256"] == man["parameter_file_sha256"]
    assert {g: r["source"] for g, r in prov["gains"].items()} == {
        "paper": "shipped paper",
        "retuned": "shipped retuned",
    }
    assert prov["scenarios"]["source"] == "shipped scenarios"
    assert len(prov["code_fingerprint"]) == 64
    assert {s["name"] for s in man["stages"]} >= {"scenarios", "margins", "verification"}
    assert man["dependencies"]["control"] != "not installed"


def test_second_run_reuses_the_cache(quick_report):
    """A second report (in this process) with nothing changed reuses every stage that the
    first one (possibly through the console script) computed: the stage keys are the same
    in both (same inputs, same code fingerprint). It is written self-contained: every
    figure the first one shows as a file is inlined."""
    root, cache = quick_report.root, quick_report.cache
    second = build_report(
        root / "run2", quick=True, cache_root=cache, progress=False, self_contained=True
    )
    man = json.loads((second / "manifest.json").read_text())
    assert all(s["reused"] for s in man["stages"])
    assert man["wall_time_s"] < 30.0
    html = (second / "index.html").read_text()
    first = (quick_report.run / "index.html").read_text()
    # no figure read from a file; each is inlined (SVG, or the PNG as a data URI when
    # PNG is the only format written, the default)
    assert '<img src="figures/' not in html
    inlined = html.count("<svg") + html.count('<img src="data:image/png;base64,')
    assert inlined >= first.count('<img src="figures/') > 20


def test_phi_loop_headline_states_what_the_delay_margin_means():
    from fahv_analysis.report.sections.summary import _phi_loop_headline

    rows = [
        {"xi_phi": 0.0, "status": "ok", "reason": "", "delay_margin_s": 2.5e-4,
         "delay_margin_freq_radps": 6269.0, "phase_margin_deg": 90.3, "actuator_lag_s": "inf"},
        {"xi_phi": 1.0, "status": "ok", "reason": "", "delay_margin_s": 2.9e-3,
         "delay_margin_freq_radps": 558.0, "phase_margin_deg": 92.6, "actuator_lag_s": 1.85},
    ]  # fmt: skip
    text = _phi_loop_headline(rows, "paper")
    assert "delay margin 0.25 ms with xi_phi at its long-run value 0" in text
    assert "2.9 ms with xi_phi = 1" in text
    assert "any transport delay above 0.25 ms in the fuel-flow path" in text
    assert "does not destabilise it" in text
    assert "not computed" in _phi_loop_headline(None, "paper")
