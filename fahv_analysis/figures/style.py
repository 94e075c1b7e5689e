"""Figure styles: the report's default and a style for papers.

``paper``: serif Times-like STIX text and math (the fonts of IEEE/AIAA papers set with
``newtx``/``times``; matplotlib ships them, with every glyph that labels use: Computer
Modern's ``cmr10`` has no underscore), 8-pt labels and 7-pt ticks, thin lines, TrueType
fonts embedded in PDF (``pdf.fonttype = 42``: no Type-3 fonts, which some publishers
refuse), no figure title (the caption says it), and figures sized to one column (3.5 in,
IEEE/AIAA two-column journals) or to the text width (7.16 in). Vector output: PDF, and
PGF, whose text is typeset by the paper's own LaTeX in the paper's own fonts
(``\\input{figure.pgf}`` after ``\\usepackage{pgf}``).

Text takes its font when it is created, so the style must be active while a figure is
built *and* saved::

    with figure_style("paper"):
        fig = envelope_figure(result)
        save_figure(fig, "envelope", style="paper", columns=1)
"""

from __future__ import annotations

import contextlib
import contextvars
from collections.abc import Iterator

import matplotlib as mpl

#: Style names accepted by ``--style``.
STYLES = ("report", "paper")
#: Width of one column / of the text of a two-column journal page [in].
COLUMN_WIDTHS_IN = {1: 3.5, 2: 7.16}
#: Vector formats written for papers.
PAPER_FORMATS = ("pdf", "pgf")
#: Formats written for the report style (PNG: what the HTML report and a screen show;
#: vector formats on request, ``--formats png,svg,pdf``).
REPORT_FORMATS = ("png",)
#: Every file format ``--formats`` accepts (matplotlib names).
FIGURE_FORMATS = ("png", "svg", "pdf", "pgf")
#: Largest height of a paper figure [in] (a page's text height, 9 in, less a caption).
MAX_HEIGHT_IN = 8.0

PAPER_RC: dict[str, object] = {
    "font.family": "serif",
    "font.serif": ["STIXGeneral", "DejaVu Serif"],
    "mathtext.fontset": "stix",
    "axes.unicode_minus": True,
    "font.size": 8,
    "axes.titlesize": 8,
    "axes.labelsize": 8,
    "legend.fontsize": 7,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "lines.linewidth": 1.0,
    "lines.markersize": 3,
    "axes.linewidth": 0.6,
    "grid.linewidth": 0.4,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "legend.frameon": False,
    "pdf.fonttype": 42,
    "ps.fonttype": 42,
    "svg.fonttype": "none",
    "pgf.texsystem": "pdflatex",
    "pgf.rcfonts": False,
}


def check_style(style: str) -> str:
    """``style`` if it is one of :data:`STYLES`, else ``ValueError`` naming them."""
    if style not in STYLES:
        raise ValueError(f"unknown figure style {style!r}; choose one of {', '.join(STYLES)}")
    return style


def check_formats(formats: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """``formats`` as a tuple when each is one of :data:`FIGURE_FORMATS` (duplicates
    dropped, order kept), else ``ValueError`` naming them.

    Parameters
    ----------
    formats : sequence of str
        File formats (matplotlib names).
    """
    out: list[str] = []
    for fmt in formats:
        if fmt not in FIGURE_FORMATS:
            raise ValueError(
                f"unknown figure format {fmt!r}; choose from {', '.join(FIGURE_FORMATS)}"
            )
        if fmt not in out:
            out.append(fmt)
    return tuple(out)


_ACTIVE: contextvars.ContextVar[tuple[str, int, tuple[str, ...] | None]] = contextvars.ContextVar(
    "fahv_figure_style", default=("report", 1, None)
)


def active_style() -> tuple[str, int]:
    """The ``(style, columns)`` of the innermost :func:`figure_style` (default report)."""
    return _ACTIVE.get()[:2]


def active_formats() -> tuple[str, ...]:
    """The file formats of the innermost :func:`figure_style`: its ``formats``, else
    :data:`PAPER_FORMATS` in the paper style and :data:`REPORT_FORMATS` otherwise."""
    style, _, formats = _ACTIVE.get()
    if formats is not None:
        return formats
    return PAPER_FORMATS if style == "paper" else REPORT_FORMATS


@contextlib.contextmanager
def figure_style(
    style: str = "report", columns: int = 1, formats: tuple[str, ...] | None = None
) -> Iterator[None]:
    """Context in which figures are built and saved in ``style`` (matplotlib rcParams,
    restored on exit); :func:`~fahv_analysis.figures.save_figure` inside it uses
    ``style``, ``columns`` and ``formats`` unless told otherwise.

    Parameters
    ----------
    style : {"report", "paper"}
        The style (:data:`STYLES`).
    columns : {1, 2}
        Paper style: one column (3.5 in) or the text width (7.16 in).
    formats : tuple of str, optional
        File formats written by ``save_figure`` (:data:`FIGURE_FORMATS`; default
        :data:`PAPER_FORMATS` for ``paper``, :data:`REPORT_FORMATS` otherwise).
    """
    check_style(style)
    if formats is not None:
        formats = check_formats(formats)
    if columns not in COLUMN_WIDTHS_IN:
        raise ValueError(f"columns must be 1 or 2, got {columns!r}")
    rc = PAPER_RC if style == "paper" else {}
    if style == "paper":  # fontTools' notes on the STIX files' dates are not for users
        import logging

        logging.getLogger("fontTools").setLevel(logging.ERROR)
    token = _ACTIVE.set((style, columns, formats))
    try:
        with mpl.rc_context(rc):
            yield
    finally:
        _ACTIVE.reset(token)


def paper_size(figsize: tuple[float, float], columns: int = 1) -> tuple[float, float]:
    """Size [in] of a figure for ``columns`` (1 or 2) columns: the column or text width,
    the height from the figure's own aspect ratio (at most :data:`MAX_HEIGHT_IN`).

    Parameters
    ----------
    figsize : tuple of float
        The figure's own (width, height) [in], as drawn for the report.
    columns : {1, 2}
        One column or the text width (:data:`COLUMN_WIDTHS_IN`). A wide figure put into
        one column gets relatively more height (up to 1.2 x its width), so that its
        panels stay readable.
    """
    if columns not in COLUMN_WIDTHS_IN:
        raise ValueError(f"columns must be 1 or 2, got {columns!r}")
    width = COLUMN_WIDTHS_IN[columns]
    w, h = figsize
    # a wide multi-panel figure squeezed into one column gets more height per panel
    aspect = h / w if columns == 2 else min(1.2, 1.6 * h / w)
    return width, min(MAX_HEIGHT_IN, width * aspect)
