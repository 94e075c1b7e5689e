"""Figures of the errata in action (E1, E13) from an
:class:`~fahv_analysis.paper.errata.ErrataResult`: the same files for ``fahv errata`` and
the report."""

from __future__ import annotations

from pathlib import Path

from fahv_analysis.figures import save_figure
from fahv_analysis.paper.errata import ErrataResult, e13_figure, sigma_figure

#: the scenario pairs (constrained / unconstrained) and the cases drawn for E1
E1_SCENARIOS = (1, 3)
E1_CASES = ("I", "II")


def e1_stem(scenario: int, case: str, gains: str) -> str:
    """File stem of the E1 figure of a scenario pair, case and gain set.

    Parameters
    ----------
    scenario : int
        The constrained scenario of the pair (1 or 3).
    case : str
        Uncertainty case (``I``, ``II``).
    gains : str
        Gain-set name.
    """
    return f"e1_sigma_s{scenario}_case{case}_{gains}"


def write_errata_figures(
    result: ErrataResult, out: str | Path, formats: tuple[str, ...] | None = None
) -> list[Path]:
    """E1: sigma, phi_c and z_V of the three designs for scenarios 1/2 and 3/4, cases I
    and II, every gain set (:func:`e1_stem`); E13: ``e13_sigma``.

    Parameters
    ----------
    result : ErrataResult
        From :func:`fahv_analysis.paper.errata.run_errata`.
    out : str or Path
        Directory of the figures.
    formats : tuple of str, optional
        Figure file formats (default: those of the active figure style, the command's
        ``--formats``).

    Returns
    -------
    list of Path
        The files written.
    """
    out = Path(out)
    paths: list[Path] = []
    for g in result.gain_sets:
        for sc in E1_SCENARIOS:
            for case in E1_CASES:
                fig = sigma_figure(result.docs, result.runs_dir, sc, case, g)
                paths += save_figure(fig, out / e1_stem(sc, case, g), formats)
    paths += save_figure(e13_figure(result.e13), out / "e13_sigma", formats)
    return paths
