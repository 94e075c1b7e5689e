"""``fahv report``: run the analysis and write the report."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from fahv_analysis.cli.common import (
    add_common_options,
    add_executor_args,
    add_formats_arg,
    check_gain_sets,
    check_output_dir,
    gain_list,
    gains_type,
    load_params,
    output_dir,
)
from fahv_analysis.console import QUIET, verbosity


def cmd_report(args: argparse.Namespace) -> int:
    from fahv_analysis.report.builder import build_report

    load_params(args)
    check_gain_sets(gain_list(args.gains))
    if args.out is None:
        check_output_dir(Path("reports") / "out", "the default output directory (give --out DIR)")
    if args.cache is None:
        check_output_dir(Path("reports") / "out" / "cache", "the default --cache directory")
    params_file = str(args.params) if args.params else None
    formats = args.formats or ("png",)
    if args.paper:
        formats = (*formats, *(f for f in ("svg", "pdf") if f not in formats))
    run_dir = build_report(
        args.out,
        quick=args.quick,
        params_file=params_file,
        gain_sets=gain_list(args.gains),
        workers=args.workers,
        dask=args.dask,
        cache_root=args.cache,
        progress=not args.no_progress and verbosity() > QUIET,
        self_contained=args.self_contained,
        formats=formats,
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


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``fahv report`` to the sub-command parsers."""
    p = sub.add_parser(
        "report",
        help="run the analysis and write the stability/margin report",
        description="Run what the report needs (provenance, diagram, trim envelope, the "
        "scenarios with their convergence check and claims table, the errata, margins over "
        "the envelope, certificates and bounds) and write a self-contained index.html, the "
        "same as report.md, figures (PNG; SVG and PDF too with --paper) and tables (CSV) under "
        "reports/out/<run-id>/. Stages are cached by a hash of their inputs: a second run "
        "with nothing changed reuses them, an interrupted one resumes.",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="coarse grids and a 20-s horizon (minutes instead of ~10)",
    )
    p.add_argument(
        "--gains",
        type=gains_type("paper", "retuned", "both"),
        default="both",
        help="paper, retuned, both (default) or a gain file",
    )
    add_executor_args(p, workers_default=2, workers_help="parallel processes (default 2)")
    p.add_argument(
        "--cache",
        type=output_dir,
        default=None,
        metavar="DIR",
        help="stage cache (default reports/out/cache)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument(
        "--self-contained",
        action="store_true",
        help="one index.html with every figure inlined (several MB; default: the page "
        "shows the figures in figures/ beside it and opens fast)",
    )
    p.add_argument(
        "--paper",
        action="store_true",
        help="paper mode: vector figures (SVG and PDF) besides the PNG files",
    )
    add_formats_arg(p, "png")
    add_common_options(p, json_flag=True)
    p.set_defaults(func=cmd_report)
