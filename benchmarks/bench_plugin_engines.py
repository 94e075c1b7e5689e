"""Benchmark: a plug-in design's 300-s run on the python-control engine and on the
compiled adaptive engine generated from its declared blocks (issue 14).

    python benchmarks/bench_plugin_engines.py [--design lqr-baseline] [--case II]

Scenario 1 of the given case, full horizon, one process: the adaptive engine (compilation
warmed by a 1-s run first; best of 3) and the python-control engine (once: minutes), side
by side, with the metrics of both (they integrate the same interconnect to different
tolerances, so max |z_V| agrees to about the adaptive engine's rtol). Writes
``benchmarks/results/plugin_engines.json``.
"""

from __future__ import annotations

import argparse
import time

from _timing import record

from fahv_analysis.params import default_parameters
from fahv_analysis.simulation.scenarios import RunSpec, run_scenario


def _run(design: str, case: str, engine: str, horizon: float | None = None):
    t0 = time.perf_counter()
    run = run_scenario(RunSpec(1, case, design=design, engine=engine, horizon=horizon),
                       default_parameters())  # fmt: skip
    return time.perf_counter() - t0, run.metrics


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--design", default="lqr-baseline")
    ap.add_argument("--case", default="II", choices=("I", "II"))
    args = ap.parse_args()
    _run(args.design, args.case, "adaptive", horizon=1.0)  # compile
    fast = [_run(args.design, args.case, "adaptive") for _ in range(3)]
    slow = _run(args.design, args.case, "control")
    out = {"design": args.design, "scenario": 1, "case": args.case}
    for name, (wall, m) in (("adaptive", min(fast, key=lambda r: r[0])), ("control", slow)):
        out[name] = {
            "wall_time_s": wall,
            "engine": m["engine"],
            "status": m["status"],
            "t_end_s": m["t_end_s"],
            "max_abs_z_V": m["max_abs_z_V"],
            "max_abs_z_h": m["max_abs_z_h"],
            "phi_saturation_s": m["saturation"]["phi"]["total_time_s"],
        }
    out["speedup"] = out["control"]["wall_time_s"] / out["adaptive"]["wall_time_s"]
    path = record("plugin_engines", out)
    fast_s, slow_s = out["adaptive"]["wall_time_s"], out["control"]["wall_time_s"]
    print(f"adaptive {fast_s:.3f} s, python-control {slow_s:.1f} s; wrote {path}")


if __name__ == "__main__":
    main()
