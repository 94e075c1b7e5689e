"""The report's Monte Carlo stage and section (issue: Monte Carlo campaigns).

The stage runs, per gain set, a campaign of scenario 1 at the case-I size (p = 0.3,
directions s_k uniform in [-1, 1], seed 7; the issue's campaign, smaller), its
statistics and figures, and the two worst-case searches (max|z_V| and the multiloop disk
margin at the nominal trim). The full-size campaign is ``fahv montecarlo`` (1000 runs).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fahv_analysis.io import write_json
from fahv_analysis.report.stages import StageResult


def _plain(text: str) -> str:
    """Table-safe text (no '|' of max|z_V|, which Markdown tables would split)."""
    return text.replace("max |", "max abs ").replace("max|", "max abs ").replace("|", "")


def stage_montecarlo(
    params_file: str | None,
    gain_sets: list[str],
    settings: dict,
    workers: int,
    dask: str | None = None,
):
    """The stage function (``fn(directory) -> summary``) of the Monte Carlo section.

    Parameters
    ----------
    params_file : str or None
        Vehicle parameter file (None: the shipped set).
    gain_sets : list of str
        Gain sets, one campaign each.
    settings : dict
        ``mc_runs``, ``horizon`` [s], ``mc_worst_evals``, ``mc_margin_samples``,
        ``mc_margin_evals``.
    workers : int
        Worker processes of the campaigns (or Dask workers).
    dask : str, optional
        ``"local"`` or ``tcp://HOST:PORT``: run the campaigns on ``dask.distributed``.
    """

    def fn(d: Path) -> dict[str, Any]:
        from fahv_analysis.figures.montecarlo import write_campaign_figures
        from fahv_analysis.params import load_parameters
        from fahv_analysis.params.gains import load_gains
        from fahv_analysis.studies.montecarlo import CampaignSpec, make_executor, run_campaign
        from fahv_analysis.studies.montecarlo.summary import summarize_campaign, summary_lines
        from fahv_analysis.studies.montecarlo.worst_case import (
            worst_case_margin,
            worst_case_tracking,
        )

        params = load_parameters(params_file)
        out: dict[str, Any] = {"settings": settings, "gains": {}}
        for g in gain_sets:
            gains = load_gains(g)
            horizon = settings["horizon"] if settings["horizon"] != 300.0 else None
            spec = CampaignSpec(1, "I", settings["mc_runs"], 7, g, horizon=horizon)
            res = run_campaign(spec, d / g, params=params, gains=gains,
                               backend=make_executor(workers, dask))  # fmt: skip
            doc = summarize_campaign(res)
            write_campaign_figures(res.directory, res.rows, doc, None)
            wt = worst_case_tracking(
                spec, res.rows, params, gains, max_evals=settings["mc_worst_evals"], out=d / g
            )
            wm = worst_case_margin(
                spec.size, spec.seed, params, gains, samples=settings["mc_margin_samples"],
                max_evals=settings["mc_margin_evals"], out=d / g,
            )  # fmt: skip
            out["gains"][g] = {
                "statistics": doc["statistics"],
                "spec": doc["spec"],
                "lines": summary_lines(doc["statistics"], doc["spec"]),
                "wall_time_s": res.wall_time_s,
                "backend": res.backend,
                "worst_tracking": wt.as_dict() | {"text": wt.text()},
                "worst_margin": wm.as_dict() | {"text": wm.text()},
            }
        write_json(out, d / "montecarlo.json")
        return out

    return fn


def section_montecarlo(stage: StageResult, assets, gain_sets: list[str]):
    """The report section of :func:`stage_montecarlo`.

    Parameters
    ----------
    stage : StageResult
        The finished stage.
    assets : _Assets
        The report's figure and table copier.
    gain_sets : list of str
        Gain sets shown.
    """
    from fahv_analysis.report.document import Section, table_block
    from fahv_analysis.studies.montecarlo.worst_case import describe_objective

    s = Section("montecarlo", "Monte Carlo robustness and worst-case uncertainty")
    sm = stage.summary
    rspec = sm["gains"][gain_sets[0]]["spec"]
    if rspec.get("engine", "fast") in ("fast", "fixed-step"):
        engine_text = f"the fixed-step engine, {1e3 * rspec['step']:g}-ms step"
    else:
        engine_text = f"the adaptive engine, rtol {rspec.get('rtol', 1e-6):g}"
    st0 = sm["settings"]
    s.paragraphs.append(
        f"Scenario 1 with the plant perturbed by c_k (1 + p s_k), p = 0.3 (the size of case I), "
        f"s_k uniform in [-1, 1] for the 14 uncertain coefficients of SPEC 3.6, seed 7, "
        f"{st0['mc_runs']} runs per gain set of {st0['horizon']:g} s ({engine_text})."
        " Run k depends only on (seed, k): the table is identical whatever the backend "
        "or number of workers. A run departs when the engine stops it (a state leaves its "
        "admissible range). This is a sample of the full campaign of `fahv montecarlo` "
        "(1000 runs by default); the departure fraction carries its Wilson 95 % interval."
    )
    rows, sens, worst = [], [], []
    for g in gain_sets:
        e = sm["gains"][g]
        st = e["statistics"]
        zv = st["outcomes"]["max_abs_z_V"]["survivors"]
        zh = st["outcomes"]["max_abs_z_h"]["survivors"]
        ph = st["outcomes"]["saturation.phi.total_time_s"]["survivors"]
        ci = st["departed_fraction_ci95"] or [None, None]
        rows.append(
            {
                "gains": g,
                "runs": st["runs"],
                "departed": st["departed"],
                "fraction departed": st["departed_fraction"],
                "95% interval": f"{ci[0]:.3f}-{ci[1]:.3f}" if ci[0] is not None else None,
                "median departure [s]": st["departure_time_s"]["median"],
                "max abs z_V median [ft/s]": zv["median"],
                "max abs z_V p95 [ft/s]": zv["p95"],
                "max abs z_h median [ft]": zh["median"],
                "max abs z_h p95 [ft]": zh["p95"],
                "phi saturated median [s]": ph["median"],
                "errors": st["status_counts"]["error"],
            }
        )
        for c in st["sensitivity"][:6]:
            sens.append(
                {
                    "gains": g,
                    "coefficient": c["coefficient"],
                    "outcome": c["outcome"],
                    "rho": c["rho"],
                    "p-value": c["p_value"],
                    "n": c["n"],
                }
            )
        for name, key in (("max abs z_V (departure worst)", "worst_tracking"),
                          ("multiloop disk alpha", "worst_margin")):  # fmt: skip
            w = e[key]

            def txt(v, w=w):
                text = describe_objective(w["objective"], v, w.get("horizon_s"))
                return _plain(text.replace("multiloop disk alpha = ", "alpha = "))

            worst.append(
                {
                    "gains": g,
                    "objective": name,
                    "worst found": txt(w["worst"]["objective"]),
                    "evaluations": w["evaluations"],
                    "case direction at p=0.3": txt(w["cases"]["case_direction"]["objective"]),
                    "cosine (worst, case direction)": w["cases"]["case_direction"][
                        "cosine_with_worst"
                    ],
                    "case I": txt(w["cases"]["I"]["objective"]),
                    "case II": txt(w["cases"]["II"]["objective"]),
                }
            )
        s.bullets.extend(f"Gains {g}: {_plain(line)}" for line in e["lines"][1:])
    s.tables.append(table_block("Campaign outcomes (survivors' distributions)", rows))
    s.tables.append(
        table_block(
            "Strongest rank correlations of s_k with the outcomes (Spearman; point-biserial "
            "for departure)",
            sens,
        )
    )
    s.tables.append(table_block("Worst-case searches against the deterministic cases", worst))
    s.paragraphs.append(
        "Worst case: Powell's method with bounds on s in [-1, 1]^14 from the sampled worst "
        "runs, the vertex sign(rho) of the rank correlations and the case I/II direction; "
        "a departure counts as worse than any surviving run, an earlier one as worse than a "
        "later one. The "
        "disk-margin search perturbs the plant, trims it at the Table-2 flight condition "
        "and linearizes the closed loop there (alpha = 0 when that fails). The searches are "
        "local and budgeted: they bound the worst case from one side only."
    )
    for g in gain_sets:
        for stem, title in (
            ("mc_distributions", "Outcome distributions"),
            ("mc_sensitivity", "Rank correlations with the uncertain coefficients"),
        ):
            fig = assets.figure(
                stage.directory / g / "figures" / stem, f"{stem}_{g}", f"{title}, gains {g}"
            )
            if fig:
                s.figures.append(fig)
        table = stage.directory / g / "runs.csv"
        if table.is_file():
            s.paragraphs.append(
                f"All runs of gains {g} (sample and metrics): {assets.table(table, f'mc_runs_{g}')}"
            )
    return s


def summary_bullet(stage: StageResult, g: str) -> str:
    """One line for the report's summary section.

    Parameters
    ----------
    stage : StageResult
        The finished Monte Carlo stage.
    g : str
        Gain set.
    """
    e = stage.summary["gains"][g]
    st = e["statistics"]
    ci = st["departed_fraction_ci95"]
    if ci is None:
        return f"Monte Carlo with gains {g}: no run produced metrics ({st['status_counts']})."
    return (
        f"Monte Carlo with gains {g} (scenario 1, p = 0.3, {st['runs']} runs): "
        f"{st['departed']} departed ({100 * st['departed_fraction']:.0f} %, 95 % interval "
        f"{100 * ci[0]:.0f}-{100 * ci[1]:.0f} %); worst case found: "
        f"{_plain(e['worst_tracking']['text'].split(';')[0].replace('worst found ', ''))}; lowest "
        f"multiloop disk margin found {e['worst_margin']['worst']['objective']:.3g} "
        f"(case I direction {e['worst_margin']['cases']['I']['objective']:.3g})."
    )
