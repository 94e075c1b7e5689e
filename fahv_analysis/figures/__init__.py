"""Figures (matplotlib, object-oriented API, no global pyplot state)."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine

#: Formats of the report style (PNG; ``--formats`` adds vector ones).
DEFAULT_FORMATS = ("png",)


def save_figure(
    fig: Figure,
    stem: str | Path,
    formats: tuple[str, ...] | None = None,
    dpi: int = 150,
    *,
    style: str | None = None,
    columns: int | None = None,
) -> list[Path]:
    """Save ``fig`` as ``stem.<fmt>`` for every format; returns the paths written.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    stem : str or Path
        Output path without suffix.
    formats : tuple of str, optional
        File formats (default: those of the active
        :func:`~fahv_analysis.figures.style.figure_style`: the command's ``--formats``, else
        PNG for the report style, PDF and PGF for ``paper``).
    dpi : int
        Resolution of raster formats [dots per inch].
    style : {"report", "paper"}, optional
        Default: the active :func:`~fahv_analysis.figures.style.figure_style`.
        ``paper`` resizes the figure to ``columns`` columns of a two-column page
        (:func:`~fahv_analysis.figures.style.paper_size`) and keeps that exact size (no
        tight bounding box) without its title. Build the figure inside
        ``figure_style("paper")`` too, so that its text has the paper's fonts.
    columns : {1, 2}, optional
        Default: the active style's. Paper style: one column (3.5 in) or the text
        width (7.16 in).
    """
    from fahv_analysis.figures.style import (
        PAPER_FORMATS,
        active_formats,
        active_style,
        check_style,
        paper_size,
    )

    active = active_style()[0]
    style = check_style(active if style is None else style)
    columns = active_style()[1] if columns is None else columns
    if formats is None and style == active:
        formats = active_formats()
    elif formats is None:
        formats = PAPER_FORMATS if style == "paper" else DEFAULT_FORMATS
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    # a constrained layout already fits the figure to its contents: no second drawing
    # for a tight bounding box
    constrained = isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine)
    extra: dict = {} if constrained else {"bbox_inches": "tight"}
    if style == "paper":
        fig.set_size_inches(*paper_size(tuple(fig.get_size_inches()), columns))
        title = getattr(fig, "_suptitle", None)  # a paper's caption says what it is
        if title is not None:
            title.set_visible(False)
        extra = {}
    paths = []
    engine = fig.get_layout_engine()
    try:
        for fmt in formats:
            path = stem.with_suffix("." + fmt)
            meta = _metadata(fmt)
            fig.savefig(path, dpi=dpi, **({"metadata": meta} if meta else {}), **extra)
            if fmt == "pgf":  # matplotlib's PGF writes \mathdefault{..}, which papers lack
                text = path.read_text()
                path.write_text("\\providecommand{\\mathdefault}[1]{#1}%\n" + text)
            paths.append(path)
            if constrained:  # laid out once: the other formats reuse the positions
                fig.set_layout_engine("none")
    finally:
        fig.set_layout_engine(engine)
    return paths


def _metadata(fmt: str) -> dict[str, str] | None:
    # reproducible files: no creation dates in SVG/PDF
    if fmt == "svg":
        return {"Date": None}
    if fmt == "pdf":
        return {"CreationDate": None}
    if fmt == "png":
        return {"Software": "fahv-analysis"}
    return None
