"""The scenario and claims sections: the paper's scenarios (with the step-convergence
runs and figures) and the claims table of SPEC 6."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fahv_analysis.io import write_csv
from fahv_analysis.params import load_parameters
from fahv_analysis.report.document import (
    FIGURE_FORMATS,
    Assets,
    Section,
    read_csv_rows,
    table_block,
)
from fahv_analysis.report.stages import StageResult


def stage_scenarios(
    params_file: str | None,
    gain_sets: list[str],
    horizon: float,
    workers: int,
    progress,
    dask: str | None = None,
    designs: Sequence[str] = (),
):
    """The stage function (``fn(directory) -> summary``) of this section.

    Parameters
    ----------
    params_file : str or None
        Vehicle parameter file (``None``: the shipped set).
    gain_sets : list of str
        Gain sets of the report (``paper``, ``retuned`` or files).
    horizon : float
        Simulated time of the scenario runs [s].
    workers : int
        Processes of the stage's study (or Dask workers).
    progress : callable
        ``progress(label, document)`` after every scenario run.
    dask : str, optional
        ``local`` or ``tcp://HOST:PORT``: run the study on ``dask.distributed``.
    designs : sequence of str
        Designs beyond the paper's (plug-ins, ``constrained-ff``) run through every
        scenario and case with their own gains: a claims-table column each.
    """

    def fn(d: Path) -> dict[str, Any]:
        from fahv_analysis.figures.scenario import write_scenario_figures
        from fahv_analysis.paper.claims_files import write_claims
        from fahv_analysis.studies.scenario_batch import default_specs, run_scenarios

        params = load_parameters(params_file)
        study = run_scenarios(
            default_specs(gain_sets, extra=True, horizon=horizon, designs=list(designs)),
            d,
            params=params,
            params_file=params_file,
            runs_dir=d / "runs",
            convergence=True,
            claims=True,
            gain_sets=gain_sets,
            claims_extra=((1, "nominal"), (3, "nominal")),
            workers=workers,
            dask=dask,
            progress=progress,
        )
        main, conv = study.docs, study.convergence
        feasibility = study.claims_inputs["feasibility"]
        figs = write_scenario_figures(
            main, study.runs_dir, params, figure_root=d, formats=FIGURE_FORMATS
        )
        write_claims(main, d, gain_sets, designs=list(designs), **study.claims_inputs)
        rows = []
        for label, doc in sorted(main.items()):
            m = doc["metrics"]
            fz = feasibility.get((doc["spec"]["scenario"], doc["spec"]["case"])) or {}
            rows.append(
                {
                    "run": label,
                    "status": m["status"],
                    "t_end_s": m["t_end_s"],
                    "max_abs_z_V": m["max_abs_z_V"],
                    "max_abs_z_V_after_10s": m["max_abs_z_V_after_10s"],
                    "max_abs_z_h": m["max_abs_z_h"],
                    "max_abs_z_h_after_10s": m["max_abs_z_h_after_10s"],
                    "max_abs_S_gamma": m["max_abs_S_gamma"],
                    "phi_saturation_s": m["saturation"]["phi"]["total_time_s"],
                    "phi_back_in_linear_range_s": m["saturation"]["phi"]["returns_to_linear_at_s"],
                    "delta_e_saturation_s": m["saturation"]["delta_e"]["total_time_s"],
                    "left_table1": (m["divergence"]["left_admissible_box"] or {}).get(
                        "variable", ""
                    ),
                    "left_table1_at_s": (m["divergence"]["left_admissible_box"] or {}).get(
                        "time_s", ""
                    ),
                    "final_V": m["final"]["V"],
                    "final_h": m["final"]["h"],
                    "max_abs_eta1": max(
                        abs(m["flexible"]["eta1"]["min"]), abs(m["flexible"]["eta1"]["max"])
                    ),
                    "reference_flyable": fz.get("flyable", ""),
                    "reference_first_infeasible_s": fz.get("first_infeasible_time_s", ""),
                    "reference_max_deficit_ftps2": (fz.get("peak_deficit") or {}).get(
                        "deficit_ftps2", ""
                    ),
                    "best_controller_velocity_error_ftps": fz.get("max_velocity_error_ftps", ""),
                    "wall_time_s": m["wall_time_s"],
                    "step_difference_z_V": conv.get(label, {}).get("max_abs_difference_z_V", ""),
                    "step_difference_z_h": conv.get(label, {}).get("max_abs_difference_z_h", ""),
                    "step_difference_states": conv.get(label, {}).get(
                        "max_state_difference_relative_to_range", ""
                    ),
                }
            )
        write_csv(rows, d / "scenario_metrics.csv")
        return {
            "runs": len(main),
            "half_step_runs": len(conv),
            "figures": len(figs),
            "diverged": sorted(k for k, v in main.items() if v["metrics"]["status"] != "ok"),
            "wall_time_runs_s": sum(v["metrics"]["wall_time_s"] for v in study.all_docs.values()),
        }

    return fn


def section_scenarios(stage: StageResult, assets: Assets, gain_sets: list[str]) -> Section:
    """The report section (section_scenarios).

    Parameters
    ----------
    stage : StageResult
        The finished stage the section reads (its directory and summary).
    assets : Assets
        Copies the stage's figures and tables into the report directory.
    gain_sets : list of str
        Gain sets of the report (``paper``, ``retuned`` or files).
    """
    s = Section("scenarios", "Scenarios 1-4 (paper section 5)")
    rows = read_csv_rows(stage.directory / "scenario_metrics.csv")
    s.paragraphs.append(
        "Every run starts from the Table-2 trim of the nominal model with the controller's "
        "initial states; cases I and II perturb the plant (SPEC 3.6). Figures follow the "
        "layout of the paper's Figs. 2-13 (cases overlaid; a cross marks a diverged run). "
        "The adaptive engine integrates with local error control (rtol 1e-6, atol 1e-6 times "
        "each state's typical magnitude); the step-difference columns give the largest "
        "difference to a run at a tenth of both tolerances (the convergence check)."
    )
    if stage.summary["diverged"]:
        s.bullets.append("Diverged runs: " + ", ".join(stage.summary["diverged"]))
    for g in gain_sets:
        for number, design in (
            (1, "constrained"),
            (2, "unconstrained"),
            (3, "constrained"),
            (4, "unconstrained"),
            (1, "constrained-linear"),
            (3, "constrained-linear"),
        ):
            for kind, label in (
                ("tracking", "V, h and their errors"),
                ("attitude", "gamma, S_gamma, alpha, Q"),
                ("inputs", "phi, delta_e, flexible states"),
            ):
                stem = stage.directory / "figures" / f"s{number}_{design}_{g}_{kind}"
                fig = assets.figure(
                    stem,
                    f"s{number}_{design}_{g}_{kind}",
                    f"Scenario {number}, {design}, gains {g}: {label}",
                )
                if fig:
                    s.figures.append(fig)
    link = assets.table(stage.directory / "scenario_metrics.csv", "scenario_metrics")
    cols = [
        "run",
        "status",
        "max_abs_z_V",
        "max_abs_z_h",
        "max_abs_S_gamma",
        "phi_saturation_s",
        "phi_back_in_linear_range_s",
        "delta_e_saturation_s",
        "left_table1",
        "left_table1_at_s",
        "final_V",
        "final_h",
        "ref_peak_accel",
        "accel_at_phi_max_at_peak",
        "step_difference_z_V",
        "step_difference_z_h",
    ]
    s.tables.append(table_block("Run metrics", rows, cols, link))
    return s


def section_claims(stage: StageResult, assets: Assets, gain_sets: list[str]) -> Section:
    """The report section (section_claims).

    Parameters
    ----------
    stage : StageResult
        The finished stage the section reads (its directory and summary).
    assets : Assets
        Copies the stage's figures and tables into the report directory.
    gain_sets : list of str
        Gain sets of the report (``paper``, ``retuned`` or files).
    """
    s = Section("claims", "Claims of the paper (SPEC 6)")
    rows = json.loads((stage.directory / "claims.json").read_text())
    link = assets.table(stage.directory / "claims.csv", "claims")
    table_rows = []
    for r in rows:
        row = {"claim": r["claim"], "statement": r["statement"], "paper": r["paper"]}
        for g in gain_sets:
            row[f"ours ({g})"] = r["ours"].get(g, "")
            row[f"verdict ({g})"] = r["verdict"].get(g, "")
        table_rows.append(row)
    cols = ["claim", "statement", "paper"] + [
        c for g in gain_sets for c in (f"ours ({g})", f"verdict ({g})")
    ]
    s.tables.append(table_block("Claims table", table_rows, cols, link))
    off = json.loads((stage.directory / "equilibrium_offsets.json").read_text())
    for g, o in off.items():
        s.bullets.append(
            f"Gains {g}: the closed-loop equilibrium at the Table-2 trim has "
            f"z_h = {o['z_h']:.2f} ft, S_gamma = {o['S_gamma']:.3e} rad, "
            f"z_V = {o['z_V']:.2e} ft/s (no integral action in the FPA step)."
        )
    for r in rows:
        for g in gain_sets:
            if r["reason"].get(g):
                s.bullets.append(f"{r['claim']} ({g}): {r['reason'][g]}")
    return s
