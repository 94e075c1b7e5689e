"""The pieces a report is made of: sections, tables, figures, and the assets copied into
the report directory (SVG inlined). Used by the builder and every section module."""

from __future__ import annotations

import base64
import csv
import html
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fahv_analysis.io import ensure_dir
from fahv_analysis.report.stages import StageResult

#: What the stages pass to the figure writers: None, the formats of the active figure
#: style, which :func:`fahv_analysis.report.builder.build_report` sets from the report's
#: ``--formats`` (default PNG; ``--paper`` adds SVG and PDF).
FIGURE_FORMATS = None
#: Every format a report figure may have, in the order of its links.
REPORT_FORMATS = ("svg", "pdf", "png")


@dataclass
class Section:
    """One report section: paragraphs, figures and tables (rendered by the templates)."""

    key: str
    title: str
    paragraphs: list[str] = field(default_factory=list)
    figures: list[dict[str, Any]] = field(default_factory=list)
    tables: list[dict[str, Any]] = field(default_factory=list)
    bullets: list[str] = field(default_factory=list)


def read_csv_rows(path: Path) -> list[dict[str, str]]:
    """The rows of the CSV file ``path`` as dicts (text values)."""
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


MISSING = ("", "nan", "NaN", "None", "none", "null")


def cell_text(v: Any) -> str:
    """Table cell text: numbers to 6 significant digits, missing or not applicable
    values (None, NaN, empty) as an en dash, infinities as 'inf'."""
    if v is None:
        return "\u2013"
    if isinstance(v, str):
        if v in MISSING:
            return "\u2013"
        try:
            f = float(v)
        except ValueError:
            return v
        if v.strip().lower() in ("inf", "-inf", "+inf"):
            return v.strip().lower()
        return cell_text(f) if ("." in v or "e" in v.lower()) else v
    if isinstance(v, float):
        if v != v:
            return "\u2013"
        if v in (float("inf"), float("-inf")):
            return "inf" if v > 0 else "-inf"
        return f"{v:.6g}"
    return str(v)


def stage_figure(stage: StageResult, stem: str, title: str, caption: str = "") -> dict[str, Any]:
    """A figure of a stage's directory (the formats that exist) for a section.

    Parameters
    ----------
    stage : StageResult
        The stage whose directory holds ``<stem>.<fmt>``.
    stem : str
        File stem.
    title, caption : str
        Figure title and caption.
    """
    files = {fmt: stage.directory / f"{stem}.{fmt}" for fmt in REPORT_FORMATS}
    return {
        "title": title,
        "caption": caption,
        "files": {k: v for k, v in files.items() if v.is_file()},
    }


def table_block(
    title: str,
    rows: list[dict[str, Any]],
    columns: list[str] | None = None,
    csv_name: str = "",
    max_rows: int | None = None,
) -> dict[str, Any]:
    """A table for a section: cells as text (:func:`cell_text`).

    Parameters
    ----------
    title : str
        Table title.
    rows : list of dict
        The rows.
    columns : list of str, optional
        Columns shown (default: those of the first row).
    csv_name : str
        Link to the full table (CSV).
    max_rows : int, optional
        Rows shown at most (the rest counted as truncated).
    """
    cols = columns or (list(rows[0]) if rows else [])
    shown = rows if max_rows is None else rows[:max_rows]
    return {
        "title": title,
        "columns": cols,
        "rows": [[cell_text(r.get(c)) for c in cols] for r in shown],
        "csv": csv_name,
        "truncated": len(rows) - len(shown),
    }


class Assets:
    """Copies figures and tables into the report directory; the page shows a figure's SVG
    file, else its PNG (``<img>``), or embeds it inline when ``self_contained`` (the SVG,
    else the PNG as a data URI)."""

    def __init__(self, run_dir: Path, *, self_contained: bool = False):
        self.run_dir = run_dir
        self.self_contained = self_contained
        self.fig_dir = ensure_dir(run_dir / "figures")
        self.tab_dir = ensure_dir(run_dir / "tables")

    def figure(self, src_stem: Path, name: str, title: str, caption: str = "") -> dict | None:
        """Copy the figure ``src_stem.<fmt>`` into the report as ``figures/<name>.<fmt>``
        (SVG inlined); None when no format exists.

        Parameters
        ----------
        src_stem : Path
            Source file stem.
        name : str
            Name in the report.
        title, caption : str
            Figure title and caption.
        """
        links = {}
        inline = ""
        for fmt in REPORT_FORMATS:
            src = src_stem.with_suffix(f".{fmt}")
            if src.is_file() and src.stat().st_size > 0:
                dst = self.fig_dir / f"{name}.{fmt}"
                shutil.copyfile(src, dst)
                links[fmt] = f"figures/{name}.{fmt}"
                if fmt == "svg" and self.self_contained:
                    text = dst.read_text(encoding="utf-8")
                    start = text.find("<svg")
                    inline = text[start:] if start >= 0 else ""
        if not links:
            return None
        if self.self_contained and not inline and "png" in links:
            data = base64.b64encode((self.fig_dir / f"{name}.png").read_bytes()).decode()
            inline = f'<img src="data:image/png;base64,{data}" alt="{html.escape(title)}">'
        src = links.get("svg") or links.get("png") or ""
        return {"title": title, "caption": caption, "links": links, "inline": inline, "src": src}

    def table(self, src: Path, name: str) -> str:
        """Copy a CSV table; cells meaning "not applicable" (NaN, None) become empty.

        Parameters
        ----------
        src : Path
            The CSV file.
        name : str
            Name in the report (``tables/<name>.csv``, the link returned).
        """
        with src.open(newline="") as fh:
            rows = list(csv.reader(fh))
        dst = self.tab_dir / f"{name}.csv"
        with dst.open("w", newline="") as fh:
            w = csv.writer(fh, lineterminator="\n")
            for row in rows:
                w.writerow(["" if c in MISSING else c for c in row])
        return f"tables/{name}.csv"
