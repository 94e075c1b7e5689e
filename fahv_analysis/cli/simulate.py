"""``fahv simulate``: the paper's scenarios 1-4 (cases I, II, nominal)."""

from __future__ import annotations

import argparse
import json
from typing import Any

from fahv_analysis.cli.common import (
    add_common_options,
    add_design_arg,
    add_executor_args,
    add_run_time_args,
    check_design_gains,
    check_gain_sets,
    check_nominal_trim,
    design_type,
    gain_list,
    gains_type,
    is_plugin_design,
    load_params,
    make_out_dir,
    number_type,
    out_path,
    validate_specs,
)
from fahv_analysis.errors import BadInput


def cmd_simulate(args: argparse.Namespace) -> int:
    from fahv_analysis.console import progress_bar
    from fahv_analysis.figures.scenario import write_scenario_figures
    from fahv_analysis.io import to_jsonable, write_json
    from fahv_analysis.paper.claims_files import write_claims
    from fahv_analysis.simulation.scenarios import RunSpec, load_scenarios
    from fahv_analysis.studies.scenario_batch import default_specs, half_step_specs, run_scenarios

    params = load_params(args)
    scenarios = load_scenarios()
    gain_sets = gain_list(args.gains)
    if args.with_design and not args.all:
        raise BadInput("--with-design applies only with --all (use --design for one run)")
    from fahv_analysis.system.closed_loop import EXTENSION_DESIGNS

    # a column each: plug-in designs and the designs beyond the paper (constrained-ff)
    plugins = [d for d in args.with_design if is_plugin_design(d) or d in EXTENSION_DESIGNS]
    if len(plugins) != len(args.with_design):
        raise BadInput("--with-design: the paper's designs already run with --all")
    if is_plugin_design(args.design):
        check_design_gains(args, params, args.design)
    else:
        check_gain_sets(gain_sets)
    for d in plugins:  # their own default gains
        check_design_gains(argparse.Namespace(gains="paper"), params, d)
    if args.all:
        given = [
            opt
            for opt, value in (
                ("--scenario", args.scenario),
                ("--case", args.case),
                ("--design", args.design),
                ("--sigma0", args.sigma0),
            )
            if value is not None
        ]
        if given:
            raise BadInput(
                f"--all runs every scenario, case and design: {', '.join(given)} cannot be "
                "combined with it"
            )
        specs = default_specs(
            gain_sets,
            extra=not args.no_extra,
            horizon=args.horizon,
            step=args.step,
            dt_out=args.dt_out,
            designs=plugins,
            engine=args.engine,
            rtol=args.rtol,
            atol=args.atol,
        )
    else:
        missing = [
            opt
            for opt, value in (("--scenario N", args.scenario), ("--case I|II|nominal", args.case))
            if value is None
        ]
        if missing:
            raise BadInput(
                f"{' and '.join(missing)} required (or --all for every scenario and case)"
            )
        if args.no_extra:
            raise BadInput("--no-extra applies only with --all")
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
                rtol=args.rtol,
                atol=args.atol,
            )
            for g in gain_sets
        ]
    validate_specs(specs + (half_step_specs(specs) if args.convergence else []), scenarios)
    out_path(args, "simulate")
    check_nominal_trim(params)
    out = make_out_dir(args, "simulate")
    bar = progress_bar(total=len(specs), desc="scenarios", unit="run", disable=args.json or None)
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

    bar.total = len(specs) * (2 if args.convergence else 1)
    study = run_scenarios(
        specs,
        out,
        params=params,
        params_file=str(args.params) if args.params else None,
        convergence=args.convergence,
        claims=args.all,
        gain_sets=gain_sets,
        workers=args.workers,
        dask=args.dask,
        progress=progress,
    )
    bar.close()
    docs = study.docs
    summary = {k: v for k, v in summary.items() if k in docs}
    for label, d in (study.convergence or {}).items():
        summary[label]["convergence"] = d
    if not args.no_figures:
        write_scenario_figures(docs, study.runs_dir, params)
    if args.all:
        write_claims(docs, out, gain_sets, designs=plugins, **study.claims_inputs)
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


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``fahv simulate`` to the sub-command parsers."""
    p = sub.add_parser(
        "simulate",
        help="run the paper's scenarios 1-4 (cases I, II)",
        description="Simulate a scenario of the paper's section 5 from the Table-2 "
        "trim (times in s, speeds in ft/s, altitudes in ft): time histories (NPZ, "
        "CSV), metrics (JSON) and figures in the layout of the paper's Figs. 2-13; "
        "with --all the eight runs, the constrained-linear comparisons and the "
        "claims table of SPEC 6.",
    )
    p.add_argument(
        "--scenario",
        type=int,
        choices=[1, 2, 3, 4],
        help="scenario of the paper's section 5 (required unless --all)",
    )
    p.add_argument(
        "--case",
        choices=["I", "II", "nominal"],
        help="uncertainty case: I (30 %%), II (20 %%) or nominal; no default: required "
        "unless --all",
    )
    p.add_argument("--all", action="store_true", help="all scenarios and cases")
    p.add_argument(
        "--no-extra",
        action="store_true",
        help="with --all, skip the constrained-linear comparison runs",
    )
    p.add_argument(
        "--engine",
        choices=["adaptive", "fixed-step", "control"],
        default="adaptive",
        help="adaptive: error-controlled ESDIRK, tolerances --rtol/--atol (default); "
        "fixed-step: SDIRK3 at --step (expert option); control: python-control (slow)",
    )
    add_design_arg(p, None, help_default="default: the scenario's design (SPEC 5)")
    p.add_argument(
        "--with-design",
        type=design_type(),
        action="append",
        default=[],
        metavar="DESIGN",
        help="with --all, also run scenarios 1-4 x cases I, II of this plug-in design or "
        "constrained-ff (repeatable; a claims-table column each)",
    )
    p.add_argument(
        "--gains",
        type=gains_type("paper", "retuned", "both"),
        default="paper",
        help="paper, retuned, both, or a gain file",
    )
    add_run_time_args(p)
    p.add_argument(
        "--sigma0",
        type=number_type("finite"),
        default=None,
        help="initial value of both sigma states (erratum E13 demonstrations)",
    )
    add_executor_args(p)
    p.add_argument(
        "--convergence",
        action="store_true",
        help="also run every case at a tenth of --rtol and --atol (fixed-step engine: at "
        "half the step) and report the difference",
    )
    p.add_argument("--no-figures", action="store_true")
    add_common_options(p, json_flag=True)
    p.set_defaults(func=cmd_simulate)
