"""Figures of the feasibility study (SPEC 7.7): the deficit history of one reference x
plant (demand vs best achievable) and the trimmable envelopes of the perturbed plants with
the references' paths."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

if TYPE_CHECKING:  # pragma: no cover
    from fahv_analysis.studies.feasibility_study import FeasibilityStudy, RunFeasibility

_PATH_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd")


def _shade(ax, result, mask, colour, label) -> None:
    first = True
    for a, b in result.intervals(mask):
        ax.axvspan(a, b, color=colour, alpha=0.15, lw=0, label=label if first else None)
        first = False


def deficit_figure(run: RunFeasibility, title: str = "") -> Figure:
    """Three panels over time: demanded V_d' with the largest / smallest achievable V'
    (a_max, a_min) and the deficit intervals shaded; the best controller's velocity error
    (lag) with the tolerance; the attitude and inputs of the best admissible point (alpha,
    the elevator's pitch authority on alpha, phi).

    Parameters
    ----------
    run : RunFeasibility
        The feasibility of one run's reference for its plant.
    title : str
        Figure title.
    """
    res = run.result
    t = res.t
    fig = Figure(figsize=(9, 8), layout="constrained")
    ax0, ax1, ax2 = fig.subplots(3, 1, sharex=True)
    ax0.plot(t, res.V_dot_demanded, "k", lw=1.2, label="demanded V_d'")
    ax0.plot(t, res.a_max, "C0", lw=1.0, label="largest achievable V' (a_max)")
    ax0.plot(t, res.a_min, "C2", lw=0.8, ls="--", label="smallest achievable V' (a_min)")
    _shade(ax0, res, res.status == "acceleration_deficit", "C3", "acceleration deficit")
    _shade(ax0, res, res.status == "deceleration_deficit", "C4", "deceleration deficit")
    _shade(ax0, res, np.isin(res.status, ("no_balance", "outside_table1")), "k", "no balance")
    _shade(ax0, res, res.status == "not_solved", "C1", "not solved")
    ax0.set_ylabel("V' [ft/s^2]")
    ax0.legend(fontsize=7, loc="upper right")
    ax1.plot(t, res.velocity_lag, "C3", label="best controller's lag")
    ax1.plot(t, res.velocity_lead, "C4", ls="--", label="best controller's lead")
    ax1.axhline(res.velocity_tolerance, color="k", ls=":", lw=0.8, label="tolerance")
    ax1.set_ylabel("velocity error [ft/s]")
    ax1.legend(fontsize=7, loc="upper right")
    ax2.plot(t, res.alpha, "C0", label="alpha [rad]")
    ax2.plot(t, res.alpha_hold_upper, "C0", ls=":", label="alpha the elevator holds (upper)")
    ax2.plot(t, res.delta_e, "C1", label="delta_e [rad]")
    ax2.set_ylabel("rad")
    ax2b = ax2.twinx()
    ax2b.plot(t, res.phi, "C2", lw=1.0, label="phi [-]")
    ax2b.set_ylabel("phi [-]")
    lines = ax2.get_legend_handles_labels()
    lines2 = ax2b.get_legend_handles_labels()
    ax2.legend(lines[0] + lines2[0], lines[1] + lines2[1], fontsize=7, loc="upper right")
    ax2.set_xlabel("t [s]")
    fig.suptitle(title or res.label)
    return fig


def envelope_overlay_figure(study: FeasibilityStudy, title: str = "") -> Figure:
    """One panel per perturbed plant: the level-flight trimmable region (green) over the
    Table-1 grid, each reference's (V_d, h_d) path (solid) and the best controller's path
    (dashed; marked where it stops being steady-trimmable).

    Parameters
    ----------
    study : FeasibilityStudy
        The study (its perturbed plants, references and best controllers).
    title : str
        Figure title.
    """
    n = len(study.envelopes)
    cols = min(n, 2)
    rows = int(np.ceil(n / cols))
    fig = Figure(figsize=(5.2 * cols, 4.2 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, sharex=True, sharey=True, squeeze=False)).ravel()
    refs = {}
    for (_s, c), run in sorted(study.runs.items()):
        refs.setdefault(run.result.demand.label, {})[c] = run
    for ax, ep in zip(axes, study.envelopes, strict=False):
        env = ep.envelope
        ax.contourf(
            env.V,
            env.h / 1000.0,
            env.ok.astype(float),
            levels=[-0.5, 0.5, 1.5],
            colors=["#f2f2f2", "#a1d99b"],
        )
        ax.contour(env.V, env.h / 1000.0, env.ok.astype(float), levels=[0.5], colors="g")
        case = ep.label.replace("case ", "") if ep.label.startswith("case ") else None
        for i, (label, by_case) in enumerate(sorted(refs.items())):
            col = _PATH_COLOURS[i % len(_PATH_COLOURS)]
            run = next(iter(by_case.values()))
            d = run.result.demand
            ax.plot(d.V_d, d.h_d / 1000.0, color=col, lw=1.3, label=f"{label} reference")
            if case in by_case:
                bp = by_case[case].best_path
                ax.plot(bp.V, bp.h / 1000.0, color=col, ls="--", lw=1.0,
                        label=f"{label} best controller")  # fmt: skip
                bad = ~bp.ok
                if np.any(bad):
                    ax.plot(bp.V[bad], bp.h[bad] / 1000.0, "x", color=col, ms=4)
        ax.set_title(
            f"{ep.label}: {int(env.ok.sum())}/{env.ok.size} trimmable; "
            f"a_max(Table 2) = {ep.a_max_table2:.2f} ft/s^2",
            fontsize=8,
        )
        ax.set_xlabel("V [ft/s]")
        ax.set_ylabel("h [kft]")
    for ax in axes[n:]:
        ax.set_visible(False)
    axes[0].legend(fontsize=6, loc="lower right")
    fig.suptitle(
        title
        or "Level-flight trimmable envelope (green) of the perturbed plants; x: best "
        "controller's path not steady-trimmable"
    )
    return fig


def write_feasibility_figures(
    study: FeasibilityStudy, out: Path, formats: tuple[str, ...] | None = None
) -> list[Path]:
    """Draw and save the study's figures: ``feasibility_s<N>_case<C>.<fmt>`` (deficit
    history) per run and ``feasibility_envelope.<fmt>``. Returns the paths.

    Parameters
    ----------
    study : FeasibilityStudy
        The study.
    out : Path
        Output directory.
    formats : tuple of str, optional
        Figure file formats (default: those of the active figure style, the command's
        ``--formats``).
    """
    from fahv_analysis.figures import save_figure

    out = Path(out)
    paths: list[Path] = []
    for (s, c), run in sorted(study.runs.items()):
        fig = deficit_figure(run, f"Scenario {s}, case {c}: demand vs best achievable")
        paths += save_figure(fig, out / f"feasibility_s{s}_case{c}", formats)
    if study.envelopes:
        paths += save_figure(envelope_overlay_figure(study), out / "feasibility_envelope", formats)
    return paths
