"""Benchmark of the designs comparison (issue 14): the wall time of every study per design.

    python benchmarks/bench_designs.py                 # quick settings -> designs.json
    python benchmarks/bench_designs.py --full [--designs paper,lqr-baseline] [--workers 2]
                                                       # full settings -> designs_compared.json

Runs :func:`fahv_analysis.studies.design_comparison.compare_designs` with the quick
report's settings (20-s horizon, 4 x 4 margin grid, 4 Monte Carlo runs of case I with
seed 7, worst-case margin search with 12 samples and 30 evaluations), one process, and
records per design and study the wall time [s] with the numbers compared. A plug-in
design without compiled kernels (lqr-baseline) runs on the python-control engine, which
was what its simulation times measured until its blocks declared kernels (now the
adaptive engine runs it). Writes ``benchmarks/results/designs.json``.

``--full``: the studies at the full report's settings and the issue's Monte Carlo size
(300-s horizon, 20 x 20 margin grid, 1000 runs of case I with seed 7, worst-case margin
search with 100 samples and 200 evaluations), the designs named by ``--designs`` (labels of
:func:`~fahv_analysis.studies.design_comparison.default_designs`), ``--workers``
processes for the margins and the campaigns; the whole comparison document (numbers,
verdicts, wall time per study) goes to ``benchmarks/results/designs_compared.json``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time

from _timing import RESULTS, machine, peak_rss_mb, record

from fahv_analysis.io import to_jsonable
from fahv_analysis.params import default_parameters
from fahv_analysis.studies.design_comparison import (
    ComparisonSettings,
    compare_designs,
    comparison_verdicts,
    default_designs,
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="full settings (module docstring)")
    ap.add_argument("--designs", default="", help="comma-separated labels (default: all)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument(
        "--keep",
        action="store_true",
        help="with --full: keep the designs of the existing designs_compared.json that are "
        "not run now (each entry records the commit and date of its run) and write the "
        "verdicts again from all of them",
    )
    args = ap.parse_args()
    if args.full:
        settings = ComparisonSettings(horizon=None, margins_grid=(20, 20), mc_runs=1000,
                                      mc_seed=7, margin_samples=100, margin_evals=200)  # fmt: skip
    else:
        settings = ComparisonSettings(horizon=20.0, margins_grid=(4, 4), mc_runs=4, mc_seed=7,
                                      margin_samples=12, margin_evals=30)  # fmt: skip
    designs = default_designs()
    if args.designs:
        wanted = args.designs.split(",")
        unknown = sorted(set(wanted) - {d.label for d in designs})
        if unknown:
            raise SystemExit(f"--designs: unknown labels {unknown}")
        designs = [d for d in designs if d.label in wanted]
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        doc = compare_designs(designs, default_parameters(), settings, d, workers=args.workers)
    wall = time.perf_counter() - t0
    out = {
        "settings": doc["settings"],
        "workers": args.workers,
        "wall_time_s": wall,
        "peak_rss_mb": peak_rss_mb(),
        "per_design": {k: v["wall_time_s"] for k, v in doc["designs"].items()},
        "verdicts": doc["verdicts"],
    }
    if args.full:
        stamp = machine()
        out["designs"] = to_jsonable(doc["designs"])
        out["runs"] = {k: {"git": stamp["git"], "date": stamp["date"]} for k in out["designs"]}
        previous = RESULTS / "designs_compared.json"
        if args.keep and previous.is_file():
            old = json.loads(previous.read_text())
            if old.get("settings") != to_jsonable(out["settings"]):
                raise SystemExit("--keep: the existing file was made with other settings")
            old_runs = old.get("runs") or {
                k: {"git": old["machine"]["git"], "date": old["machine"]["date"]}
                for k in old["designs"]
            }
            for k, rec in old["designs"].items():
                if k not in out["designs"]:
                    out["designs"][k] = rec
                    out["per_design"][k] = old["per_design"][k]
                    out["runs"][k] = old_runs[k]
            out["verdicts"] = comparison_verdicts({"designs": out["designs"]})
    path = record("designs_compared" if args.full else "designs", out)
    for name, times in out["per_design"].items():
        print(name, ", ".join(f"{k} {v:.1f} s" for k, v in times.items()))
    print(f"total {wall:.0f} s; wrote {path}")


if __name__ == "__main__":
    main()
