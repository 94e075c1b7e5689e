"""Envelope margins and one scenario run, before and after, side by side in one run.

    python benchmarks/bench_before_after.py [--before DIR] [--grid NVxNH] [--rounds N]

"Before" is a checkout of an earlier commit with its own environment (default
``/tmp/before``, made by ``git worktree add /tmp/before 2d37863`` and
``/work/tools/mkvenv.sh /tmp/before``); "after" is this checkout, run by this interpreter.
Each measurement is a fresh child process of the checkout's interpreter (started outside
both checkouts, so that each imports its own package) that warms up first (numba
compilation and caches are not timed) and then times:

- ``margins``: :func:`envelope_margins` of the constrained design with the paper gains on
  the grid (default 20 x 20 over Table 1), serial, in memory (no store, no maps);
- ``scenario``: one 300-s run of scenario 1, case II, retuned gains, on the fixed-step
  engine (2-ms SDIRK3; named ``fast`` before the rename) in both checkouts: the same
  integrator, so the ratio measures the loop (hand-wired before, generated after);
- ``scenario_default``: the same run on each checkout's default engine (fixed-step before,
  the error-controlled adaptive engine after).

The two checkouts alternate (before, after, then after, before, ...) for ``--rounds``
rounds; the best time of each is kept and the ratio is after / before (< 1: faster).
Both must compute the same thing: the number of analysed points, the sum of the phase
margins and the final state of the run are recorded and compared.
Writes ``benchmarks/results/before_after.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from _timing import record

CHILD = r"""
import json, math, sys, time
kind, nV, nh = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
import fahv_analysis
out = {"package": fahv_analysis.__file__}
if kind == "margins":
    try:
        from fahv_analysis.studies.envelope_margins import envelope_margins
    except ImportError:
        from fahv_analysis.linear.envelope_margins import envelope_margins
    import inspect
    kw = {"progress": False}
    if "maps" in inspect.signature(envelope_margins).parameters:
        kw["maps"] = False
    envelope_margins(None, "paper", "constrained", (3, 3), **kw)  # warm-up
    t = time.perf_counter()
    run = envelope_margins(None, "paper", "constrained", (nV, nh), **kw)
    out["wall_s"] = time.perf_counter() - t
    rows = run.rows
    ok = [r for r in rows if r.get("status") == "ok"]
    out["rows"] = len(rows)
    out["rows_ok"] = len(ok)
    pm = [r.get("pm_deg") for r in ok]
    out["sum_pm_deg"] = sum(v for v in pm if isinstance(v, float) and math.isfinite(v))
else:
    try:
        from fahv_analysis.simulation.scenarios import ENGINES, RunSpec, run_scenario
    except ImportError:
        from fahv_analysis.scenarios import ENGINES, RunSpec, run_scenario
    # the fixed-step engine (2-ms SDIRK3) in both checkouts ("fast" before the rename),
    # or with kind "scenario_default" each checkout's default engine
    if kind == "scenario_default":
        spec = RunSpec(1, "II", gains="retuned", horizon=300.0)
    else:
        fixed = "fixed-step" if "fixed-step" in ENGINES else "fast"
        spec = RunSpec(1, "II", gains="retuned", horizon=300.0, engine=fixed)
    out["engine"] = spec.engine
    run_scenario(spec)  # warm-up (compiles or loads the numba caches)
    t = time.perf_counter()
    run = run_scenario(spec)
    out["wall_s"] = time.perf_counter() - t
    res = run.result
    out["engine_s"] = res.stats.get("wall_time_s")
    out["status"] = res.status
    out["final_state"] = [float(v) for v in res.x[-1]]
print(json.dumps(out))
"""


def child(python: str, kind: str, grid: tuple[int, int], cwd: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run(
        [python, "-c", CHILD, kind, str(grid[0]), str(grid[1])],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=3600,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"{python} {kind}: exit {proc.returncode}\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", default="/tmp/before", help="checkout of the earlier commit")
    ap.add_argument("--grid", default="20x20", help="margins grid NVxNH (default 20x20)")
    ap.add_argument("--rounds", type=int, default=3, help="alternations (default 3)")
    args = ap.parse_args()
    grid = tuple(int(v) for v in args.grid.lower().split("x"))
    before = Path(args.before)
    pythons = {"before": str(before / ".venv" / "bin" / "python"), "after": sys.executable}
    rev = subprocess.run(
        ["git", "-C", str(before), "rev-parse", "--short", "HEAD"],
        capture_output=True,
        text=True,
        check=False,
    ).stdout.strip()
    results: dict = {"before_commit": rev, "grid": list(grid), "rounds": args.rounds}
    with tempfile.TemporaryDirectory() as cwd:
        for kind in ("margins", "scenario", "scenario_default"):
            times: dict[str, list[float]] = {"before": [], "after": []}
            last: dict[str, dict] = {}
            for r in range(args.rounds):
                order = ("before", "after") if r % 2 == 0 else ("after", "before")
                for label in order:
                    out = child(pythons[label], kind, grid, cwd)
                    times[label].append(out["wall_s"])
                    last[label] = out
                    print(f"{kind} {label}: {out['wall_s']:.3f} s", flush=True)
            best = {k: min(v) for k, v in times.items()}
            entry = {
                "wall_s_all": times,
                "wall_s_best": best,
                "ratio_after_over_before": best["after"] / best["before"],
                "packages": {k: v["package"] for k, v in last.items()},
            }
            if kind == "margins":
                entry["same_result"] = all(
                    last["before"][k] == last["after"][k] for k in ("rows", "rows_ok")
                ) and abs(last["before"]["sum_pm_deg"] - last["after"]["sum_pm_deg"]) <= 1e-6 * max(
                    1.0, abs(last["before"]["sum_pm_deg"])
                )
                entry["rows"] = {k: v["rows"] for k, v in last.items()}
                entry["rows_ok"] = {k: v["rows_ok"] for k, v in last.items()}
                entry["sum_pm_deg"] = {k: v["sum_pm_deg"] for k, v in last.items()}
            else:
                xb, xa = last["before"]["final_state"], last["after"]["final_state"]
                entry["status"] = {k: v["status"] for k, v in last.items()}
                entry["engine"] = {k: v["engine"] for k, v in last.items()}
                entry["engine_s"] = {k: v["engine_s"] for k, v in last.items()}
                entry["max_abs_final_state_difference"] = max(
                    abs(a - b) for a, b in zip(xa, xb, strict=False)
                )
                entry["same_state_length"] = len(xa) == len(xb)
            results[kind] = entry
            print(json.dumps({kind: entry}, indent=1, default=str), flush=True)
    try:
        results["load_average_1min_at_end"] = os.getloadavg()[0]
    except OSError:
        pass
    print(record("before_after", results))


if __name__ == "__main__":
    main()
