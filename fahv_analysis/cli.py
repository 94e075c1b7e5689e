"""The ``fahv`` command.

Conventions shared by every sub-command:

- ``--params FILE``: a parameter set (TOML, see ``fahv_analysis/params``); default the
  shipped ``parker2007-representative``.
- ``--out DIR``: where results are written; default ``reports/out/<command>``.
- ``--json``: print the result as JSON instead of text (commands that print results).
- Exit code 0 on success; on failure a one-line reason on stderr and a non-zero code
  (1: the analysis ran but its answer is negative, e.g. a point does not trim;
  2: bad input or an error).

Units: ft, slug, s, lbf, rad (SPEC 2).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import __version__
from .io import default_out_dir, ensure_dir, to_jsonable, write_csv, write_json
from .params import ParameterFileError, ParameterSet, load_parameters
from .provenance import provenance


class CommandFailed(Exception):
    """The command ran but its result is a failure (exit code 1)."""


def _common(parser: argparse.ArgumentParser, *, out: bool = True, json_flag: bool = False) -> None:
    parser.add_argument(
        "--params",
        metavar="FILE",
        type=Path,
        default=None,
        help="parameter set (TOML with per-value provenance); default: the shipped "
        "parker2007-representative set",
    )
    if out:
        parser.add_argument(
            "--out",
            metavar="DIR",
            type=Path,
            default=None,
            help="output directory (default: reports/out/<command>)",
        )
    if json_flag:
        parser.add_argument("--json", action="store_true", help="print the result as JSON")


def _grid(text: str) -> tuple[int, int]:
    try:
        a, b = text.lower().split("x")
        nV, nh = int(a), int(b)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(
            f"grid must look like 40x40 (V x h), got {text!r}"
        ) from exc
    if nV < 2 or nh < 2:
        raise argparse.ArgumentTypeError(f"grid needs at least 2x2 points, got {text!r}")
    return nV, nh


def _load(args: argparse.Namespace) -> ParameterSet:
    return load_parameters(args.params)


def _out(args: argparse.Namespace, command: str) -> Path:
    return ensure_dir(args.out if args.out is not None else default_out_dir(command))


# ---------------------------------------------------------------------------------------
# trim
# ---------------------------------------------------------------------------------------


def cmd_trim(args: argparse.Namespace) -> int:
    from .trim import trim_level_flight

    params = _load(args)
    res = trim_level_flight(args.V, args.h, args.gamma, params)
    if args.json:
        doc = res.as_dict() | {"provenance": provenance(params=params)}
        print(json.dumps(to_jsonable(doc), indent=2))
    else:
        print(
            f"trim at V = {res.V:g} ft/s, h = {res.h:g} ft, gamma = {res.gamma:g} rad "
            f"(qbar = {res.qbar:.1f} psf, Mach = {res.mach:.3f})"
        )
        print(f"  alpha    = {res.alpha:.10f} rad")
        print(f"  phi      = {res.phi:.10f}")
        print(f"  delta_e  = {res.delta_e:.10f} rad")
        print(f"  delta_c  = {res.delta_c:.10f} rad")
        print("  eta      = [" + ", ".join(f"{v:.10g}" for v in res.eta) + "]")
        print(
            f"  residual = {res.residual_norm:.3e} (scaled, max-norm), "
            f"{res.iterations} Newton iterations"
        )
        for name, a in res.authority.items():
            print(
                f"  authority {name:8s}: {a['up_percent']:6.1f} % up, "
                f"{a['down_percent']:6.1f} % down (of the Table-3 range)"
            )
        print("  status   = " + ("trimmable" if res.ok else f"NOT trimmable: {res.reason}"))
    if not res.ok:
        raise CommandFailed(f"not trimmable: {res.reason}")
    return 0


# ---------------------------------------------------------------------------------------
# envelope
# ---------------------------------------------------------------------------------------


def envelope_rows(result) -> list[dict[str, Any]]:
    """CSV rows of an :class:`~fahv_analysis.trim.EnvelopeResult`."""
    rows = []
    for pt in result.points:
        rows.append(
            {
                "V_ftps": pt.V,
                "h_ft": pt.h,
                "gamma_rad": pt.gamma,
                "trimmable": pt.ok,
                "converged": pt.converged,
                "violation": pt.violation,
                "reason": pt.reason,
                "alpha_rad": pt.alpha,
                "phi": pt.phi,
                "delta_e_rad": pt.delta_e,
                "delta_c_rad": pt.delta_c,
                "eta1": pt.eta[0],
                "eta2": pt.eta[1],
                "eta3": pt.eta[2],
                "qbar_psf": pt.qbar,
                "mach": pt.mach,
                "residual_scaled": pt.residual_norm,
                "newton_iterations": pt.iterations,
                "phi_authority_percent": pt.authority["phi"]["min_percent"],
                "delta_e_authority_percent": pt.authority["delta_e"]["min_percent"],
            }
        )
    return rows


def cmd_envelope(args: argparse.Namespace) -> int:
    from .figures import save_figure
    from .figures.envelope import envelope_figure
    from .trim import envelope_grid, trim_envelope

    params = _load(args)
    out = _out(args, "envelope")
    nV, nh = args.grid
    V, h = envelope_grid(params, nV, nh)
    result = trim_envelope(V, h, params, args.gamma)
    rows = envelope_rows(result)
    csv_path = write_csv(rows, out / "envelope.csv")
    fig = envelope_figure(result, f"Trim envelope, {params.name}, gamma = {args.gamma:g} rad")
    figs = save_figure(fig, out / "envelope", ("png", "svg"))
    n_ok = int(result.ok.sum())
    summary = {
        "grid": [nV, nh],
        "points": len(rows),
        "trimmable": n_ok,
        "not_trimmable": len(rows) - n_ok,
        "by_violation": _count([pt.violation or "trimmable" for pt in result.points]),
        "max_residual_trimmable": max(
            (pt.residual_norm for pt in result.points if pt.ok), default=float("nan")
        ),
        "files": [str(csv_path)] + [str(f) for f in figs],
        "provenance": provenance(params=params),
    }
    write_json(summary, out / "envelope_summary.json")
    if args.json:
        print(json.dumps(to_jsonable(summary), indent=2))
    else:
        print(f"trim envelope {nV} x {nh} over Table 1: {n_ok} of {len(rows)} points trimmable")
        for k, v in summary["by_violation"].items():
            print(f"  {k:16s} {v}")
        print("wrote " + ", ".join(summary["files"]))
    return 0


def _count(items: Sequence[str]) -> dict[str, int]:
    out: dict[str, int] = {}
    for it in items:
        out[it] = out.get(it, 0) + 1
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


# ---------------------------------------------------------------------------------------
# diagram
# ---------------------------------------------------------------------------------------


def _gains(args: argparse.Namespace):
    from .params.gains import load_gains

    return load_gains(args.gains)


def cmd_diagram(args: argparse.Namespace) -> int:
    from . import diagram
    from .closed_loop import build_closed_loop

    params = _load(args)
    cl = build_closed_loop(args.design, params, _gains(args), reference=args.reference)
    out = _out(args, "diagram")
    stem = out / f"closed_loop_{args.design}_{args.reference}"
    formats = ["dot", "svg", "tikz"] if args.format == "all" else [args.format]
    written = []
    for fmt in formats:
        if fmt == "dot":
            path = stem.with_suffix(".dot")
            path.write_text(diagram.to_dot(cl))
        elif fmt == "svg":
            path = stem.with_suffix(".svg")
            path.write_text(diagram.render_svg(cl))
        else:
            path = stem.with_suffix(".tex")
            path.write_text(diagram.to_tikz(cl))
        written.append(str(path))
    table = out / f"connections_{args.design}_{args.reference}.txt"
    table.write_text(cl.config.sgn_Q_record + "\n\n" + cl.connection_table() + "\n")
    written.append(str(table))
    if args.json:
        print(
            json.dumps(
                {"files": written, "connections": len(cl.connections), "sgn_Q": cl.config.sgn_Q},
                indent=2,
            )
        )
    else:
        print(
            f"{len(cl.connections)} connections, {len(cl.blocks)} blocks; {cl.config.sgn_Q_record}"
        )
        print("wrote " + ", ".join(written))
    return 0


# ---------------------------------------------------------------------------------------
# simulate
# ---------------------------------------------------------------------------------------


def _gain_list(text: str) -> list[str]:
    return ["paper", "retuned"] if text == "both" else [text]


def cmd_simulate(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from .runs import (
        claims_inputs,
        default_specs,
        feasibility_json,
        half_step_specs,
        run_batch,
        step_convergence,
        write_claims,
        write_figures,
    )
    from .scenarios import RunSpec, load_scenarios

    params = _load(args)
    out = _out(args, "simulate")
    scenarios = load_scenarios()
    gain_sets = _gain_list(args.gains)
    if args.all:
        specs = default_specs(
            gain_sets,
            extra=not args.no_extra,
            horizon=args.horizon,
            step=args.step,
            dt_out=args.dt_out,
        )
        if args.engine != "fast":
            from dataclasses import replace

            specs = [replace(s, engine=args.engine) for s in specs]
    else:
        if args.scenario is None or args.case is None:
            raise ValueError("give --scenario and --case, or --all")
        specs = [
            RunSpec(
                args.scenario,
                args.case,
                args.design,
                g,
                args.engine,
                args.horizon,
                args.step,
                args.dt_out,
                args.sigma0,
            )
            for g in gain_sets
        ]
    for spec in specs:
        spec.validate(scenarios)
    bar = tqdm(total=len(specs), desc="scenarios", unit="run", disable=args.json or None)
    summary: dict[str, Any] = {}

    def progress(label: str, doc: dict) -> None:
        m = doc["metrics"]
        summary[label] = {
            "status": m["status"],
            "max_abs_z_V": m["max_abs_z_V"],
            "max_abs_z_h": m["max_abs_z_h"],
            "max_abs_S_gamma": m["max_abs_S_gamma"],
            "phi_saturation_s": m["saturation"]["phi"]["total_time_s"],
            "delta_e_saturation_s": m["saturation"]["delta_e"]["total_time_s"],
            "wall_time_s": m["wall_time_s"],
            "message": m["message"],
        }
        bar.update(1)
        bar.set_postfix_str(f"{label}: {m['status']}")

    params_file = str(args.params) if args.params else None
    batch = specs + (half_step_specs(specs) if args.convergence else [])
    bar.total = len(batch)
    docs = run_batch(batch, out, params_file=params_file, workers=args.workers, progress=progress)
    bar.close()
    if args.convergence:
        conv = step_convergence(specs, out)
        for label, d in conv.items():
            summary[label]["convergence"] = d
        write_json(conv, out / "convergence.json")
        keep = {s.label() for s in specs}
        docs = {k: v for k, v in docs.items() if k in keep}
        summary = {k: v for k, v in summary.items() if k in keep}
    if not args.no_figures:
        write_figures(docs, out, params)
    if args.all:
        inputs = claims_inputs(docs, gain_sets, params)
        write_json(inputs["offsets"], out / "equilibrium_offsets.json")
        write_json(feasibility_json(inputs["feasibility"]), out / "feasibility.json")
        write_claims(docs, out, gain_sets, **inputs)
    write_json(summary, out / "summary.json")
    if args.json:
        print(json.dumps(to_jsonable(summary), indent=2))
    else:
        for label, s in summary.items():
            print(
                f"{label:45s} {s['status']:9s} max|z_V| = {s['max_abs_z_V']:9.3f} ft/s  "
                f"max|z_h| = {s['max_abs_z_h']:9.2f} ft  phi sat {s['phi_saturation_s']:6.1f} s"
                + (f"  ({s['message']})" if s["message"] else "")
            )
        print(f"wrote {out}")
    return 0


# ---------------------------------------------------------------------------------------
# errata
# ---------------------------------------------------------------------------------------


def cmd_errata(args: argparse.Namespace) -> int:
    from .errata import design_comparison, e13_demonstration, e13_figure, sigma_figure
    from .figures import save_figure
    from .runs import default_specs, run_batch

    params = _load(args)
    out = _out(args, "errata")
    gain_sets = _gain_list(args.gains)
    runs_dir = Path(args.runs) if args.runs else out / "runs"
    params_file = str(args.params) if args.params else None
    specs = default_specs(gain_sets, extra=True, horizon=args.horizon)
    docs = run_batch(specs, runs_dir, params_file=params_file, workers=args.workers)
    rows = design_comparison(docs, runs_dir)
    write_csv(rows, out / "design_comparison.csv")
    figs = []
    for g in gain_sets:
        for sc in (1, 3):
            for case in ("I", "II"):
                figs += save_figure(
                    sigma_figure(docs, runs_dir, sc, case, g),
                    out / f"e1_sigma_s{sc}_case{case}_{g}",
                )
    demo = e13_demonstration(params, gains=gain_sets[0])
    write_json({k: v for k, v in demo.items() if k != "results"}, out / "e13.json")
    figs += save_figure(e13_figure(demo), out / "e13_sigma")
    if args.json:
        print(json.dumps(to_jsonable({"design_comparison": rows, "e13": demo["table"]}), indent=2))
    else:
        for r in rows:
            print(
                f"{r['scenarios']} case {r['case']:2s} {r['gains']:8s}: max|dV| constrained "
                f"vs unconstrained = {r.get('max_abs_dV_constrained_vs_unconstrained', 0):.3g}"
                f" ft/s, max|sigma_phi| (printed) = {r['constrained_max_abs_sigma_phi']:.3g}"
            )
        for name, e in demo["table"].items():
            print(
                f"E13 {name:38s}: max|sigma_delta_e| = {e['max_abs_sigma_delta_e']:.4g}, "
                f"final = {e['final_sigma_delta_e']:.4g}, ever increased: "
                f"{e['sigma_delta_e_ever_increased']}"
            )
        print(f"wrote {out}")
    return 0


# ---------------------------------------------------------------------------------------
# margins
# ---------------------------------------------------------------------------------------


def cmd_margins(args: argparse.Namespace) -> int:
    from .linear.envelope_margins import envelope_margins

    params = _load(args)
    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    out = _out(args, "margins")
    nV, nh = args.grid
    run = envelope_margins(
        params,
        args.gains,
        args.design,
        (nV, nh),
        workers=args.workers,
        out_dir=out,
        progress=not args.no_progress,
        resume=not args.no_resume,
        maps=not args.no_maps,
        gamma=args.gamma,
    )
    summary = run.summary()
    if args.json:
        print(json.dumps(to_jsonable(summary), indent=2))
    else:
        print(
            f"margins of the {run.design} design (gains {run.gains_name}) over a {nV} x {nh} "
            f"grid: {run.n_trimmable} of {run.n_points} points trimmable "
            f"({run.computed} computed, {run.reused} reused from {out})"
        )
        for k, v in run.status_counts().items():
            print(f"  {k:20s} {v}")
        units = {"disk_phase_deg": " deg", "pm_deg": " deg", "delay_margin_s": " s"}
        for loop, entry in summary["worst_case"].items():
            parts = []
            for col, item in entry.items():
                if col == "points":
                    continue
                parts.append(
                    f"{col} {item['value']:.4g}{units.get(col, '')} at "
                    f"({item['V_ftps']:.0f} ft/s, {item['h_ft']:.0f} ft)"
                )
            if parts:
                print(f"  worst {loop}: " + "; ".join(parts))
        print("wrote " + ", ".join(str(run.files[k]) for k in ("csv", "json", "points", "summary")))
    if not run.ok:
        raise CommandFailed(run.reason)
    return 0


# ---------------------------------------------------------------------------------------
# verify
# ---------------------------------------------------------------------------------------


def _float_list(text: str) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from exc
    return vals


def _peaks(text: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for part in text.split(","):
        name, sep, value = part.partition("=")
        if not sep:
            raise argparse.ArgumentTypeError(f"peaks look like z_V=1.2,z_h=40, got {text!r}")
        try:
            out[name.strip()] = float(value)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"peak {name!r}: {value!r} is not a number") from exc
    return out


def _recheck(args: argparse.Namespace) -> int:
    # no cvxpy here: the recheck is solver-free
    from verification.certificates import recheck_certificate_file

    res = recheck_certificate_file(args.recheck)
    if args.json:
        print(
            json.dumps(
                to_jsonable(
                    {
                        "path": res.path,
                        "status": res.status,
                        "kind": res.kind,
                        "reason": res.reason,
                        "claims": res.claims,
                    }
                ),
                indent=2,
            )
        )
    elif res.ok:
        claims = ", ".join(f"{k} = {v}" for k, v in res.claims.items())
        print(f"{res.path}: {res.kind} certificate holds ({claims})")
    if res.status == "fails":
        raise CommandFailed(res.reason)
    if res.status == "invalid":
        raise ValueError(res.reason)
    return 0


def cmd_verify(args: argparse.Namespace) -> int:
    """``fahv verify``: certificates at the nominal trim (and a grid), or a recheck."""
    if args.recheck is not None:
        return _recheck(args)
    from verification.certificates import (
        ellipsoid_document,
        lyapunov_document,
        write_certificate,
    )
    from verification.pipeline import default_rbf_errors, verify_grid, verify_nominal

    from .params import parameter_hash

    params = _load(args)
    gains = _gains(args)
    out = _out(args, "verify")
    designs = (
        ["constrained", "constrained-linear", "unconstrained"]
        if args.design == "all"
        else [args.design]
    )
    origin = provenance(params=params, gains=gains)
    meta_base = {
        "params": params.name,
        "params_hash": parameter_hash(params),
        "provenance": origin,
        "gains": gains.name,
        "point": {
            "V_ftps": params.nominal.V,
            "h_ft": params.nominal.h,
            "gamma_rad": params.nominal.gamma,
        },
    }
    rbf = default_rbf_errors(
        params, gains, n_validation=args.rbf_samples, corridor=args.rbf_corridor
    )
    write_json(rbf.summary() | {"provenance": origin}, out / "rbf_error.json")
    summary: dict[str, Any] = {
        "rbf_error": {
            k: {"delta_m": f.delta_m, "w_norm": f.w_norm, "unit": f.unit}
            for k, f in rbf.fits.items()
        },
        "designs": {},
        "files": [str(out / "rbf_error.json")],
        "provenance": origin,
    }
    failures = []
    for design in designs:
        nv = verify_nominal(
            design,
            params,
            gains,
            rbf,
            flexible_deviation=args.eta_bounds,
            c_alpha=args.c_alpha,
            c_Q=args.c_Q,
            peaks=args.peaks,
        )
        meta = meta_base | {"design": design}
        if nv.lyapunov is not None and nv.lyapunov.ok:
            path = out / f"lyapunov_{design}_nominal.json"
            write_certificate(
                lyapunov_document(
                    nv.lyapunov,
                    meta | {"removed_states": nv.point.model.removed if nv.point.model else {}},
                ),
                path,
            )
            summary["files"].append(str(path))
        if nv.ellipsoid is not None:
            for ell in nv.ellipsoid.ellipsoids:
                path = out / f"ellipsoid_{design}_nominal_{ell.optimized_for}.json"
                write_certificate(
                    ellipsoid_document(
                        nv.ellipsoid,
                        ell,
                        meta
                        | {"disturbance_notes": nv.disturbance.notes if nv.disturbance else []},
                    ),
                    path,
                )
                summary["files"].append(str(path))
        summary["designs"][design] = nv.summary()
        if not nv.ok:
            failures.append(f"{design}: {nv.reason}")
        if not args.json:
            _print_nominal(nv)
        if args.grid is not None:
            gv = verify_grid(design, params, gains, *args.grid)
            gdir = ensure_dir(out / f"grid_{design}")
            files = []
            for idx, cert in gv.certificates.items():
                if cert.ok:
                    pt = next(p for p in gv.models.points if p.index == idx)
                    m = meta | {"point": {"V_ftps": pt.V, "h_ft": pt.h}, "grid_index": list(idx)}
                    files.append(
                        write_certificate(
                            lyapunov_document(cert, m), gdir / f"lyapunov_{pt.name}.json"
                        )
                    )
            for k, reg in enumerate(gv.regions.regions):
                members = [list(p) for p in gv.regions.members[k]]
                files.append(
                    write_certificate(
                        lyapunov_document(reg, meta | {"grid_members": members}),
                        gdir / f"cqlf_region_{k}.json",
                    )
                )
            from verification.figures import region_map_figure

            from .figures import save_figure

            fig = region_map_figure(
                gv.regions,
                f"{design}, {params.name}, gains {gains.name}",
                {i: c.eps for i, c in gv.certificates.items() if c.ok},
            )
            files += save_figure(fig, gdir / "cqlf_regions", ("png", "svg"))
            write_json(gv.summary(), gdir / "grid_summary.json")
            files.append(gdir / "grid_summary.json")
            summary["designs"][design]["grid"] = gv.regions.summary() | {
                "not_trimmed_or_no_model": {p.name: p.reason for p in gv.models.points if not p.ok},
                "points_certified": sum(1 for c in gv.certificates.values() if c.ok),
            }
            summary["files"] += [str(f) for f in files]
            if not args.json:
                g = summary["designs"][design]["grid"]
                print(
                    f"  grid {args.grid[0]}x{args.grid[1]}: "
                    f"{g['points_with_model']} points with a model, "
                    f"{g['points_certified']} certified, CQLF regions of sizes {g['regions']}"
                    f" ({g['points_without_model']} points without a model, reasons in "
                    f"{gdir / 'grid_summary.json'})"
                )
    write_json(summary, out / "verify_summary.json")
    summary["files"].append(str(out / "verify_summary.json"))
    if args.json:
        print(json.dumps(to_jsonable(summary), indent=2))
    else:
        print(f"wrote {len(summary['files'])} files under {out}")
    if failures:
        raise CommandFailed("; ".join(failures))
    return 0


def _print_nominal(nv) -> None:
    print(f"{nv.design} at the nominal trim (V = {nv.point.V:g} ft/s, h = {nv.point.h:g} ft):")
    if not nv.point.ok:
        print(f"  no model: {nv.point.reason}")
        return
    lc = nv.lyapunov
    if lc is not None:
        status = "certified" if lc.ok else f"NOT certified: {lc.reason}"
        print(
            f"  decay certificate: eps = {lc.eps:.6g} 1/s vs -max Re lambda = "
            f"{min(lc.spectral_decay_rates):.6g} 1/s ({status})"
        )
    el = nv.ellipsoid
    if el is not None:
        ins = ", ".join(f"{n} <= {w:.4g}" for n, w in zip(el.input_names, el.wbar, strict=True))
        print(f"  invariant ellipsoid ({el.norm}, w: {ins}):")
        for name, b in el.bounds.items():
            off = nv.point.offsets.get(name, 0.0)
            ref = el.worst_case.get(name)
            extra = f"  (worst case of the linear model {ref:.4g}: bound / worst = " + (
                f"{b / ref:.3g})" if ref else "n/a)"
            )
            print(f"    |{name} - ({off:.4g})| <= {b:.6g}{extra if ref is not None else ''}")
        if not el.ok:
            print(f"    NOT verified: {el.reason}")
    pb = nv.paper
    if pb is not None:
        held = [c.name for c in pb.conditions if c.holds]
        failed = [c.name for c in pb.conditions if not c.holds]
        print(
            f"  paper's bound (88), (91): eps = {pb.eps:.4g} (limited by {pb.eps_limiting}), "
            f"C = {pb.C:.6g}, sqrt(C/eps) = {pb.sqrt_C_over_eps:.6g}"
        )
        print(f"    gain conditions hold: {held}; fail: {failed or 'none'}")
    for c in nv.ellipsoid_vs_peaks:
        print(
            f"    ellipsoid vs simulated peak of {c.output}: {c.absolute_bound:.4g} vs "
            f"{c.peak:.4g}: {c.verdict}"
        )
    for c in nv.paper_vs_peaks:
        print(
            f"    paper's bound vs simulated peak of {c.output}: bound / peak = "
            f"{c.conservatism:.3g} ({'holds' if c.holds else 'violated'})"
        )
    for n in nv.notes:
        print(f"  note: {n}")


# ---------------------------------------------------------------------------------------
# montecarlo
# ---------------------------------------------------------------------------------------


def cmd_montecarlo(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from .montecarlo import CampaignSpec, make_backend, run_campaign
    from .montecarlo.summary import summarize_campaign, summary_lines
    from .params.gains import load_gains

    params = _load(args)
    gains = load_gains(args.gains)
    spec = CampaignSpec(
        args.scenario, args.case, args.runs, args.seed, args.gains, args.design,
        args.horizon, args.step, args.dt_out,
    )  # fmt: skip
    import os

    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    for name in ("worst_case_evals", "margin_evals"):
        if getattr(args, name) < 1:
            raise ValueError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if args.margin_samples < 0:
        raise ValueError(f"--margin-samples must be >= 0, got {args.margin_samples}")
    backend = make_backend(workers, args.dask)
    out = _out(
        args, f"montecarlo/s{spec.scenario}_case{spec.case}_{Path(spec.gains).stem}_seed{spec.seed}"
    )
    bar = tqdm(
        total=spec.runs, desc="runs", unit="run", disable=args.no_progress or args.json or None
    )
    departed = [0]

    def progress(row: dict, done: int, total: int) -> None:
        if row.get("status") not in ("ok", "error"):
            departed[0] += 1
        bar.n = done
        bar.set_postfix_str(f"departed {departed[0]}")
        bar.refresh()

    result = run_campaign(
        spec, out, params=params, gains=gains, backend=backend,
        retry_errors=args.retry_errors, progress=progress,
    )  # fmt: skip
    bar.close()
    doc = summarize_campaign(result, () if args.no_figures else ("png", "svg"))
    report: dict[str, Any] = {
        "directory": str(out),
        "backend": result.backend,
        "computed_runs": len(result.computed),
        "wall_time_s": result.wall_time_s,
        "runs_per_minute": result.runs_per_minute(),
        "statistics": doc["statistics"],
        "provenance": provenance(params=params, gains=gains, scenarios=True),
    }
    worst_lines: list[str] = []
    if args.worst_case:
        from .montecarlo.worst_case import worst_case_margin, worst_case_tracking

        wt = worst_case_tracking(
            spec, result.rows, params, gains, max_evals=args.worst_case_evals, out=out
        )
        wm = worst_case_margin(
            spec.size, spec.seed, params, gains, design=spec.design or "constrained",
            samples=args.margin_samples, max_evals=args.margin_evals, out=out,
        )  # fmt: skip
        report["worst_case_tracking"] = wt.as_dict()
        report["worst_case_margin"] = wm.as_dict()
        worst_lines = [f"worst case, tracking: {wt.text()}", f"worst case, margin: {wm.text()}"]
    write_json(report, out / "result.json")
    if args.json:
        print(json.dumps(to_jsonable(report), indent=2))
    else:
        for line in summary_lines(doc["statistics"], doc["spec"]):
            print(line)
        rpm = result.runs_per_minute()
        print(
            f"{len(result.computed)} runs computed in {result.wall_time_s:.1f} s"
            + (f" ({rpm:.1f} runs/min, {result.backend})" if rpm else "")
        )
        for line in worst_lines:
            print(line)
        print(f"wrote {out}")
    if not result.complete:
        raise CommandFailed(f"campaign incomplete: {len(result.rows)} of {spec.runs} runs")
    return 0


# ---------------------------------------------------------------------------------------
# report
# ---------------------------------------------------------------------------------------


def cmd_report(args: argparse.Namespace) -> int:
    from .report.builder import build_report

    params_file = str(args.params) if args.params else None
    run_dir = build_report(
        args.out,
        quick=args.quick,
        params_file=params_file,
        gain_sets=_gain_list(args.gains),
        workers=args.workers,
        cache_root=args.cache,
        progress=not args.no_progress,
    )
    if args.json:
        print(
            json.dumps(
                {"report": str(run_dir / "index.html"), "markdown": str(run_dir / "report.md")},
                indent=2,
            )
        )
    else:
        print(f"wrote {run_dir / 'index.html'} and {run_dir / 'report.md'}")
    return 0


# ---------------------------------------------------------------------------------------
# parser
# ---------------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``fahv`` (all sub-commands)."""
    parser = argparse.ArgumentParser(
        prog="fahv",
        description="Analysis and verification of the FAHV robust adaptive DSC controller "
        "(units: ft, slug, s, lbf, rad).",
    )
    parser.add_argument("--version", action="version", version=f"fahv-analysis {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser(
        "trim",
        help="trim the vehicle at one flight condition",
        description="Trim the CFM in level (or constant-gamma) flight: solve for "
        "alpha [rad], phi [-], delta_e [rad] (delta_c = k_ec0 delta_e) and the "
        "flexible displacements eta with eta' = 0.",
    )
    p.add_argument("--V", type=float, required=True, help="speed [ft/s]")
    p.add_argument("--h", type=float, required=True, help="altitude [ft]")
    p.add_argument("--gamma", type=float, default=0.0, help="flight-path angle [rad] (default 0)")
    _common(p, out=False, json_flag=True)
    p.set_defaults(func=cmd_trim)

    p = sub.add_parser(
        "envelope",
        help="trim over the flight envelope of Table 1",
        description="Trim a V x h grid over Table 1 (V in ft/s, h in ft) and write "
        "the trimmable-envelope table (CSV) and map (PNG, SVG) with the reason for "
        "every non-trimmable point.",
    )
    p.add_argument(
        "--grid",
        type=_grid,
        default=(40, 40),
        metavar="NVxNH",
        help="grid size, V points x h points (default 40x40)",
    )
    p.add_argument("--gamma", type=float, default=0.0, help="flight-path angle [rad] (default 0)")
    _common(p, json_flag=True)
    p.set_defaults(func=cmd_envelope)

    p = sub.add_parser(
        "diagram",
        help="draw the closed-loop interconnect",
        description="Write the interconnect diagram of a design, generated from "
        "the python-control interconnect: Graphviz DOT, SVG (needs Graphviz "
        "'dot') or a standalone TikZ file, plus the connection table.",
    )
    p.add_argument("--format", choices=["dot", "svg", "tikz", "all"], default="svg")
    p.add_argument(
        "--design",
        choices=["constrained", "constrained-linear", "unconstrained"],
        default="constrained",
    )
    p.add_argument(
        "--reference",
        choices=["step", "constant_qbar", "external"],
        default="step",
        help="reference generation: step commands (scenarios 1/2), constant qbar "
        "(3/4) or external references (linearization)",
    )
    _gains_arg(p)
    _common(p, json_flag=True)
    p.set_defaults(func=cmd_diagram)

    p = sub.add_parser(
        "simulate",
        help="run the paper's scenarios 1-4 (cases I, II)",
        description="Simulate a scenario of the paper's section 5 from the Table-2 "
        "trim (times in s, speeds in ft/s, altitudes in ft): time histories (NPZ, "
        "CSV), metrics (JSON) and figures in the layout of the paper's Figs. 2-13; "
        "with --all the eight runs, the constrained-linear comparisons and the "
        "claims table of SPEC 6.",
    )
    p.add_argument("--scenario", type=int, choices=[1, 2, 3, 4])
    p.add_argument("--case", choices=["I", "II", "nominal"])
    p.add_argument("--all", action="store_true", help="all scenarios and cases")
    p.add_argument(
        "--no-extra",
        action="store_true",
        help="with --all, skip the constrained-linear comparison runs",
    )
    p.add_argument("--engine", choices=["fast", "control"], default="fast")
    p.add_argument(
        "--design",
        choices=["constrained", "constrained-linear", "unconstrained"],
        default=None,
        help="default: the scenario's design (SPEC 5)",
    )
    p.add_argument("--gains", default="paper", help="paper, retuned, both, or a gain file")
    p.add_argument("--horizon", type=float, default=None, help="simulated time [s] (default 300)")
    p.add_argument("--step", type=float, default=2e-3, help="fast-engine step [s] (default 0.002)")
    p.add_argument("--dt-out", type=float, default=0.1, help="output interval [s]")
    p.add_argument(
        "--sigma0",
        type=float,
        default=None,
        help="initial value of both sigma states (erratum E13 demonstrations)",
    )
    p.add_argument("--workers", type=int, default=1, help="parallel processes")
    p.add_argument(
        "--convergence",
        action="store_true",
        help="also run every case at step/2 and report the difference",
    )
    p.add_argument("--no-figures", action="store_true")
    _common(p, json_flag=True)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser(
        "errata",
        help="demonstrate errata E1 and E13 on the scenarios",
        description="Scenarios 1 and 3 with the constrained, unconstrained and "
        "constrained-linear designs side by side (E1: the printed sigma systems "
        "stay in their band), and a run from sigma(0) = 0.01 integrated by the "
        "engines and by a plain fixed-step RK4 (E13).",
    )
    p.add_argument("--gains", default="paper", help="paper, retuned, both, or a gain file")
    p.add_argument(
        "--runs",
        default=None,
        metavar="DIR",
        help="reuse the scenario runs of a 'fahv simulate --all' directory",
    )
    p.add_argument("--horizon", type=float, default=None, help="simulated time [s]")
    p.add_argument("--workers", type=int, default=1)
    _common(p, json_flag=True)
    p.set_defaults(func=cmd_errata)

    p = sub.add_parser(
        "margins",
        help="closed-loop stability margins over the flight envelope",
        description="At every point of a V x h grid over Table 1 (V in ft/s, h in ft): "
        "trim, closed-loop operating point (offsets z_V [ft/s], z_h [ft], S_gamma [rad]), "
        "exact linearization, loops broken at the plant inputs phi and delta_e (L = -G, "
        "negative feedback), gain/phase/delay margins (crossovers in rad/s, delays in s), "
        "disk margins (skew 0; loop-at-a-time and multiloop) and closed-loop poles. "
        "Writes margins.csv / margins.json (one row per point and loop, failures with "
        "their reason), margins_points.json, maps (PNG, SVG) and a part file from which "
        "an interrupted run resumes.",
    )
    p.add_argument(
        "--grid",
        type=_grid,
        default=(20, 20),
        metavar="NVxNH",
        help="grid size, V points x h points (default 20x20)",
    )
    p.add_argument(
        "--design",
        choices=["constrained", "constrained-linear", "unconstrained"],
        default="constrained",
        help="controller design (SPEC 4 item 7; default constrained)",
    )
    _gains_arg(p)
    p.add_argument(
        "--workers", type=int, default=1, metavar="N", help="worker processes (default 1)"
    )
    p.add_argument("--gamma", type=float, default=0.0, help="flight-path angle [rad] (default 0)")
    p.add_argument(
        "--no-resume",
        action="store_true",
        help="recompute every point (default: reuse finished points of the same inputs)",
    )
    p.add_argument("--no-maps", action="store_true", help="do not draw the margin maps")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _common(p, json_flag=True)
    p.set_defaults(func=cmd_margins)

    p = sub.add_parser(
        "verify",
        help="Lyapunov certificates, ultimate bounds and the paper's bound",
        description="Certify the linearized closed loop at the nominal trim (Lyapunov decay "
        "rate eps [1/s], invariant ellipsoid bounds on z_V [ft/s], z_h [ft], S_gamma [rad] "
        "for unknown inputs of the size of the RBF errors [ft/s^2, rad/s, rad/s^2]), "
        "evaluate the paper's bound (88), (91), optionally over an envelope grid "
        "(per-point certificates and regions with a common Lyapunov function), and write "
        "the certificates as JSON. --recheck FILE re-verifies a stored certificate without "
        "any solver (exit 0 holds, 1 does not hold, 2 unreadable or tampered).",
    )
    p.add_argument(
        "--design",
        choices=["constrained", "constrained-linear", "unconstrained", "all"],
        default="constrained",
    )
    _gains_arg(p)
    p.add_argument(
        "--grid",
        type=_grid,
        default=None,
        metavar="NVxNH",
        help="also certify an envelope grid (V points x h points over Table 1)",
    )
    p.add_argument(
        "--recheck", metavar="FILE", default=None, help="re-verify a stored certificate file"
    )
    p.add_argument(
        "--eta-bounds",
        type=_float_list,
        default=None,
        metavar="E1,E2,E3[,D1,D2,D3]",
        help="simulated bounds of |eta_i - eta_i*| [-] (and |eta_i'| [1/s]): flexible modes "
        "become a bounded perturbation of the rigid loop (default: kept in the model)",
    )
    p.add_argument(
        "--c-alpha", type=float, default=None, help="bound of |d alpha_d_bar/dt| [rad/s^2]"
    )
    p.add_argument("--c-Q", type=float, default=None, help="bound of |d Q_d_bar/dt| [rad/s^3]")
    p.add_argument(
        "--peaks",
        type=_peaks,
        default=None,
        metavar="z_V=..,z_h=..,S_gamma=..",
        help="simulated peaks max|z_V| [ft/s], max|z_h| [ft], max|S_gamma| [rad] to compare",
    )
    p.add_argument(
        "--rbf-samples",
        type=int,
        default=200_000,
        metavar="N",
        help="validation samples of the RBF error estimate (default 200000)",
    )
    p.add_argument(
        "--rbf-corridor",
        action="store_true",
        help="sample the RBF error only inside the qbar/Mach corridor (200-2200 psf, "
        "Mach 7-12) instead of the whole admissible box of Table 1",
    )
    _common(p, json_flag=True)
    p.set_defaults(func=cmd_verify)

    p = sub.add_parser(
        "montecarlo",
        help="Monte Carlo robustness campaign over the uncertainty of SPEC 3.6",
        description="Sample the plant uncertainty (s_k uniform in [-1, 1], p = 0.3 for "
        "case I, 0.2 for case II; run k of seed S depends only on (S, k)), simulate a "
        "scenario with the fast engine from the Table-2 trim, and write one row per run "
        "(the sample and all metrics: max|z_V| [ft/s], max|z_h| [ft], saturation times "
        "[s], departure) to runs.jsonl as runs finish, then runs.csv, statistics.json, "
        "sensitivity.csv (rank correlations) and figures. An interrupted campaign resumes "
        "where it stopped; a failed run is a row with its error. --worst-case adds "
        "bounded searches for the worst s (max|z_V|; multiloop disk margin at the nominal "
        "trim) compared with the case I/II directions.",
    )
    p.add_argument("--scenario", type=int, choices=[1, 2, 3, 4], default=1)
    p.add_argument("--case", choices=["I", "II"], default="I", help="size p: I 0.30, II 0.20")
    p.add_argument("--runs", type=int, default=1000, help="number of runs (default 1000)")
    p.add_argument("--seed", type=int, default=7, help="seed of the samples (default 7)")
    p.add_argument("--gains", default="paper", help="paper, retuned, or a gain file")
    p.add_argument(
        "--design",
        choices=["constrained", "constrained-linear", "unconstrained"],
        default=None,
        help="default: the scenario's design",
    )
    p.add_argument("--horizon", type=float, default=None, help="simulated time [s] (default 300)")
    p.add_argument("--step", type=float, default=2e-3, help="fast-engine step [s] (default 0.002)")
    p.add_argument("--dt-out", type=float, default=0.1, help="output interval [s] (default 0.1)")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="worker processes: a local process pool (default: one per CPU; 1 runs in "
        "this process), or the LocalCluster's workers with --dask local",
    )
    p.add_argument(
        "--dask",
        default=None,
        metavar="local|tcp://HOST:PORT",
        help="run on dask.distributed: a LocalCluster, or the scheduler at the address",
    )
    p.add_argument("--retry-errors", action="store_true", help="recompute runs that failed")
    p.add_argument("--worst-case", action="store_true", help="also run the worst-case searches")
    p.add_argument(
        "--worst-case-evals",
        type=int,
        default=40,
        metavar="N",
        help="simulations of the tracking worst-case search (default 40)",
    )
    p.add_argument(
        "--margin-samples",
        type=int,
        default=100,
        metavar="N",
        help="random samples before the disk-margin search (default 100)",
    )
    p.add_argument(
        "--margin-evals",
        type=int,
        default=300,
        metavar="N",
        help="evaluations of the disk-margin search (default 300)",
    )
    p.add_argument("--no-figures", action="store_true")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _common(p, json_flag=True)
    p.set_defaults(func=cmd_montecarlo)

    p = sub.add_parser(
        "report",
        help="run the analysis and write the stability/margin report",
        description="Run what the report needs (provenance, diagram, trim envelope, the "
        "scenarios with their convergence check and claims table, the errata, margins over "
        "the envelope, certificates and bounds) and write a self-contained index.html, the "
        "same as report.md, figures (SVG, PDF, PNG) and tables (CSV) under "
        "reports/out/<run-id>/. Stages are cached by a hash of their inputs: a second run "
        "with nothing changed reuses them, an interrupted one resumes.",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="coarse grids and a 20-s horizon (minutes instead of ~10)",
    )
    p.add_argument("--gains", default="both", help="paper, retuned or both (default both)")
    p.add_argument("--workers", type=int, default=2, help="parallel processes (default 2)")
    p.add_argument(
        "--cache",
        type=Path,
        default=None,
        metavar="DIR",
        help="stage cache (default reports/out/cache)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    _common(p, json_flag=True)
    p.set_defaults(func=cmd_report)

    return parser


def _gains_arg(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--gains",
        default="paper",
        metavar="SET",
        help="controller gain set: paper (Table 4), retuned, or a TOML file",
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``fahv`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except CommandFailed as exc:
        print(f"fahv {args.command}: {exc}", file=sys.stderr)
        return 1
    except (ParameterFileError, ValueError, FileNotFoundError, OSError, RuntimeError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"fahv {args.command}: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"fahv {args.command}: interrupted (finished results are kept)", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
