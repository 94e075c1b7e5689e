"""Designs compared (issue 14 §3): one bar chart per quantity, one bar per design."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from fahv_analysis.figures import save_figure


def quantity_figure(
    values: dict[str, Any], label: str, unit: str, better: str, notes: dict[str, str]
) -> Figure:
    """Bars of one quantity per design; designs without a value get a labelled gap.

    Parameters
    ----------
    values : dict
        ``design label -> value`` (float, bool or None).
    label, unit : str
        Quantity and unit (axis label).
    better : {"low", "high"}
        Direction stated in the title.
    notes : dict
        ``design label -> text`` written over a missing bar (e.g. "departed").
    """
    fig = Figure(figsize=(1.2 + 1.1 * max(len(values), 2), 3.2), layout="constrained")
    ax = fig.subplots()
    names = list(values)
    finite = []
    for i, name in enumerate(names):
        v = values[name]
        if isinstance(v, bool):
            v = 1.0 if v else 0.0
        if v is None or (isinstance(v, float) and not math.isfinite(v)):
            ax.text(i, 0.0, notes.get(name, "not computed"), rotation=90, ha="center",
                    va="bottom", fontsize=8, color="0.35")  # fmt: skip
            continue
        finite.append(float(v))
        ax.bar(i, float(v), color="C0" if name in ("paper", "retuned") else "C1")
        ax.text(i, float(v), f"{float(v):.3g}", ha="center", va="bottom", fontsize=8)
    ax.set_xticks(range(len(names)), names, rotation=20, ha="right")
    ax.set_ylabel(f"{label} [{unit}]" if unit else label, fontsize=8)
    ax.set_title(f"{label} ({'lower' if better == 'low' else 'higher'} is better)", fontsize=9)
    if finite and max(finite) > 0:
        ax.set_ylim(0, 1.15 * max(finite))
    return fig


def write_comparison_figures(doc: dict[str, Any], out: Path, formats=None):
    """One figure per quantity of :data:`fahv_analysis.studies.design_comparison.QUANTITIES`
    into ``out/<quantity>.<fmt>``; returns ``quantity -> stem``.

    Parameters
    ----------
    doc : dict
        The comparison (:func:`~fahv_analysis.studies.design_comparison.compare_designs`).
    out : Path
        Directory of the figures.
    formats : tuple of str, optional
        Figure file formats (default: those of the active figure style, the command's
        ``--formats``).
    """
    from fahv_analysis.studies.design_comparison import QUANTITIES, quantity_values

    stems = {}
    for key, (label, unit, better, _g) in QUANTITIES.items():
        vals = quantity_values(doc, key)
        notes = {}
        if key.startswith(("max_abs_", "phi_saturation_")):
            alive = quantity_values(doc, f"survived_{key.rsplit('_', 1)[-1]}")
            notes = {k: "departed" for k, v in alive.items() if v is False}
            vals = {k: (None if k in notes else v) for k, v in vals.items()}
        fig = quantity_figure(vals, label, unit, better, notes)
        stem = Path(out) / key
        save_figure(fig, stem, None if formats is None else tuple(formats))
        stems[key] = stem
    return stems
