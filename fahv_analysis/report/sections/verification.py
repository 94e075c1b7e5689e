"""The verification section: certificates, bounds and the paper's bound at the nominal
trim, certificates and CQLF regions over a grid (as ``fahv verify``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from fahv_analysis.io import write_csv
from fahv_analysis.params import load_parameters
from fahv_analysis.params.gains import load_gains
from fahv_analysis.provenance import provenance
from fahv_analysis.report.document import (
    FIGURE_FORMATS,
    Assets,
    Section,
    read_csv_rows,
    table_block,
)
from fahv_analysis.report.stages import StageResult


def _scenario_inputs(scenarios_dir: Path, gains: str) -> dict[str, Any]:
    """Peaks, c_alpha, c_Q and flexible deviation bounds from the S1 case II run."""
    from fahv_analysis.simulation.scenarios import RunSpec
    from fahv_analysis.studies.scenario_batch import load_history
    from fahv_analysis.verification.paper_bound import rate_bounds_from_result

    label = RunSpec(1, "II", "constrained", gains).label()
    d = scenarios_dir / "runs" / label
    if not (d / "history.npz").is_file():
        return {"source": None}
    doc = json.loads((d / "metrics.json").read_text())
    m = doc["metrics"]
    res = load_history(d)
    rates = rate_bounds_from_result(res, t_min=1.0)
    eta_dev = [
        float(
            max(
                abs(m["flexible"][n]["max"] - res.plant(n)[0]),
                abs(m["flexible"][n]["min"] - res.plant(n)[0]),
            )
        )
        for n in ("eta1", "eta2", "eta3")
    ]
    return {
        "source": label,
        "status": m["status"],
        "t_end_s": m["t_end_s"],
        "peaks": {
            "z_V": m["max_abs_z_V"],
            "z_h": m["max_abs_z_h"],
            "S_gamma": m["max_abs_S_gamma"],
        },
        "c_alpha": rates.c_alpha,
        "c_Q": rates.c_Q,
        "eta_deviation": eta_dev,
        "dt_out_s": float(res.t[1] - res.t[0]),
    }


def stage_verification(
    params_file: str | None,
    gain_sets: list[str],
    grid: tuple[int, int],
    scenarios_dir: Path,
    workers: int = 1,
    dask: str | None = None,
    rbf_samples: int | None = None,
    designs: list[str] | None = None,
):
    """The stage function (``fn(directory) -> summary``) of this section.

    The study is :func:`fahv_analysis.studies.verification_study.run_verification` (as
    ``fahv verify --design all``, the grid for the constrained design), one directory
    per gain set; the rows of the section's tables are read from its result.

    Parameters
    ----------
    params_file : str or None
        Vehicle parameter file (``None``: the shipped set).
    gain_sets : list of str
        Gain sets of the report (``paper``, ``retuned`` or files).
    grid : (int, int)
        Grid size, V points x h points over Table 1.
    scenarios_dir : Path
        Directory of the scenario stage (its ``runs/`` batch).
    workers : int
        Processes of the stage's study (or Dask workers).
    dask : str, optional
        ``local`` or ``tcp://HOST:PORT``: run the study on ``dask.distributed``.
    rbf_samples : int, optional
        Validation samples of the RBF error estimate (default 50000 for grids of at
        most 5 V points, else 200000).
    designs : list of str, optional
        Designs verified at the nominal trim (default: the paper's three).
    """

    def fn(d: Path) -> dict[str, Any]:
        from fahv_analysis.figures import save_figure
        from fahv_analysis.studies.verification_study import run_verification
        from fahv_analysis.system.closed_loop import DESIGNS

        params = load_parameters(params_file)
        samples = rbf_samples or (50_000 if grid[0] <= 5 else 200_000)
        summary: dict[str, Any] = {"gains": {}}
        cert_rows, bound_rows, paper_rows, recheck_rows = [], [], [], []
        for g in gain_sets:
            gains = load_gains(g)
            gdir = d / g
            sin = _scenario_inputs(scenarios_dir, g)
            study = run_verification(
                gdir,
                params,
                gains,
                list(DESIGNS) if designs is None else designs,
                origin=provenance(params=params, gains=gains, scenarios=True),
                rbf_samples=samples,
                flexible_deviation=sin.get("eta_deviation"),
                c_alpha=sin.get("c_alpha"),
                c_Q=sin.get("c_Q"),
                peaks=sin.get("peaks"),
                grid=grid,
                grid_designs=["constrained"],
                workers=workers,
                dask=dask,
                save_figure=lambda fig, stem: save_figure(fig, stem, FIGURE_FORMATS),
                recheck=True,
            )
            for rc in study.rechecks:
                recheck_rows.append(
                    {
                        "gains": g,
                        "file": Path(rc.path).relative_to(gdir).as_posix(),
                        "status": rc.status,
                        "reason": rc.reason,
                    }
                )
            entry: dict[str, Any] = {
                "scenario_inputs": sin,
                "rbf": study.summary["rbf_error"],
                "designs": {},
            }
            for design, nv in study.nominal.items():
                sm = study.summary["designs"][design]
                entry["designs"][design] = sm
                lyap = sm["lyapunov"] or {}
                cert_rows.append(
                    {
                        "gains": g,
                        "design": design,
                        "certified": nv.lyapunov.ok if nv.lyapunov else False,
                        "eps_1ps": lyap.get("eps"),
                        "minus_max_re_lambda": lyap.get("spectral_decay_rate"),
                        "relative_check_margin": lyap.get("relative_margin"),
                        "candidate": lyap.get("solver"),
                        "reason": nv.reason,
                    }
                )
                ell = sm["ellipsoid"] or {}
                for out_name, b in (ell.get("bounds") or {}).items():
                    cmp = [c for c in sm["ellipsoid_vs_peaks"] if c.get("output") == out_name]
                    bound_rows.append(
                        {
                            "gains": g,
                            "design": design,
                            "output": out_name,
                            "bound_on_deviation": b,
                            "bound_absolute": cmp[0]["absolute_bound"] if cmp else "",
                            "linear_worst_case": (ell.get("worst_case_peaks") or {}).get(out_name),
                            "simulated_peak": (sin.get("peaks") or {}).get(out_name),
                            "verdict": cmp[0]["verdict"] if cmp else "",
                        }
                    )
                pb = sm["paper_bound"] or {}
                paper_rows.append(
                    {
                        "gains": g,
                        "design": design,
                        "eps": pb.get("eps"),
                        "C": pb.get("C"),
                        "sqrt_C_over_eps": pb.get("sqrt_C_over_eps"),
                        "eps_limited_by": pb.get("eps_limiting"),
                        "conditions_failing": ", ".join(
                            c["name"] for c in pb.get("conditions", []) if not c.get("holds")
                        )
                        if pb
                        else "",
                        "peak_z_V": (sin.get("peaks") or {}).get("z_V"),
                        "peak_z_h": (sin.get("peaks") or {}).get("z_h"),
                    }
                )
            gv = study.grids["constrained"]
            entry["grid"] = {
                "points_with_model": len(gv.certificates),
                "points_certified": sum(1 for c in gv.certificates.values() if c.ok),
                "regions": gv.regions.summary(),
                "directory": study.grid_dirs["constrained"].relative_to(d).as_posix(),
            }
            summary["gains"][g] = entry
        write_csv(cert_rows, d / "certificates.csv")
        write_csv(bound_rows, d / "ellipsoid_bounds.csv")
        write_csv(paper_rows, d / "paper_bound.csv")
        write_csv(recheck_rows, d / "rechecks.csv")
        summary["rechecks"] = {
            "files": len(recheck_rows),
            "hold": sum(1 for r in recheck_rows if r["status"] == "holds"),
        }
        return summary

    return fn


def section_verification(stage: StageResult, assets: Assets, gain_sets: list[str]) -> Section:
    """The report section (section_verification).

    Parameters
    ----------
    stage : StageResult
        The finished stage the section reads (its directory and summary).
    assets : Assets
        Copies the stage's figures and tables into the report directory.
    gain_sets : list of str
        Gain sets of the report (``paper``, ``retuned`` or files).
    """
    s = Section("verification", "Certificates, ultimate bounds and the paper's bound")
    s.paragraphs.append(
        "Decay certificates P > 0, A'P + PA <= -2 eps P for the reduced closed loop at the "
        "Table-2 trim (Clarabel, SCS as fallback, each step accepted only after an "
        "independent eigenvalue check in the original coordinates); invariant ellipsoids for "
        "x' = A x + B w with |w_i| <= wbar_i, w the RBF approximation errors (SPEC 7.4) as "
        "unknown rates on V', gamma', alpha', Q' and the flexible modes as a bounded "
        "perturbation; the paper's eps, C and sqrt(C/eps) of (88), (91) with the constants of "
        "SPEC 7.4 and c_alpha, c_Q, peaks and flexible bounds from the scenario-1 case-II "
        "run. Every stored certificate was re-checked from its file without a solver."
    )
    for name, title in (
        ("certificates", "Decay certificates at the Table-2 trim"),
        ("ellipsoid_bounds", "Invariant-ellipsoid bounds against simulation"),
        ("paper_bound", "The paper's bound (88), (91)"),
        ("rechecks", "Stored certificates re-checked without a solver"),
    ):
        rows = read_csv_rows(stage.directory / f"{name}.csv")
        link = assets.table(stage.directory / f"{name}.csv", f"verification_{name}")
        s.tables.append(table_block(title, rows, None, link))
    for g in gain_sets:
        e = stage.summary["gains"][g]
        rbf = e["rbf"]
        s.bullets.append(
            f"Gains {g}: RBF approximation errors over the admissible box (delta_m, ||w*||): "
            + "; ".join(
                f"{k}: {v['delta_m']:.4g} {v['unit']}, {v['w_norm']:.3g}" for k, v in rbf.items()
            )
        )
        sin = e["scenario_inputs"]
        if sin.get("source"):
            s.bullets.append(
                f"Gains {g}: inputs from run {sin['source']} ({sin['status']}, ends at "
                f"{sin['t_end_s']:.0f} s, logged every {sin['dt_out_s']:.3g} s): c_alpha = "
                f"{sin['c_alpha']:.4g} rad/s^2, c_Q = {sin['c_Q']:.4g} rad/s^3 (finite "
                "differences of the logged virtual controls: lower bounds)"
            )
        gr = e["grid"]
        s.bullets.append(
            f"Gains {g}: over the verification grid, {gr['points_certified']} of "
            f"{gr['points_with_model']} points with a closed-loop model are certified; "
            f"common quadratic Lyapunov regions: {gr['regions']}"
        )
        fig = assets.figure(
            stage.directory / gr.get("directory", g) / "cqlf_regions",
            f"cqlf_regions_{g}",
            f"Regions with a common quadratic Lyapunov function, gains {g}",
        )
        if fig:
            s.figures.append(fig)
    return s
