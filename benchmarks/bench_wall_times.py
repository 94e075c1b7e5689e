"""Warm wall time of whole ``fahv`` commands, side by side for several installs (issue 15).

    python benchmarks/bench_wall_times.py --fahv before=/tmp/perf-before/.venv/bin/fahv \\
        --fahv after=.venv/bin/fahv --repeat 3
    python benchmarks/bench_wall_times.py --fahv after=.venv/bin/fahv --only help,simulate-1s

Each command runs as a fresh process (what a user waits for: imports, trim, numba cache
loads, computation, figure files), in a new empty ``--out`` directory; the report runs
with a new empty ``--cache`` directory (empty stage cache, warm numba cache). The installs
are interleaved command by command and repetition by repetition, so that the load of the
shared machine falls on all of them alike; the median and the minimum wall time are
recorded, and the median CPU time of the process tree (user + system, less sensitive to
the load of a shared machine, blind to parallelism). Run
every command once beforehand (``--warmup``, default 1) so that numba's on-disk cache
is warm. Results are merged into ``benchmarks/results/wall_times.json`` (``--record
NAME``): a run with ``--only`` updates those commands.
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import RESULTS, machine  # noqa: E402

#: name -> arguments after ``fahv`` (small sizes: the wall time of a whole command)
COMMANDS: dict[str, list[str]] = {
    "help": ["--help"],
    "trim": ["trim", "--V", "7846", "--h", "85000"],
    "simulate-1s": ["simulate", "--scenario", "1", "--case", "I", "--horizon", "1"],
    "simulate": ["simulate", "--scenario", "1", "--case", "I"],
    "margins": ["margins", "--grid", "3x3", "--no-progress"],
    "envelope": ["envelope", "--grid", "10x10"],
    "verify": ["verify"],
    "feasibility": ["feasibility", "--scenario", "1", "--case", "I"],
    "montecarlo": ["montecarlo", "--scenario", "1", "--case", "I", "--runs", "4"]
    + ["--horizon", "5", "--no-progress"],
    "errata": ["errata", "--gains", "paper", "--horizon", "5"],
    "diagram": ["diagram", "--format", "dot"],
    "report-quick": ["report", "--quick", "--no-progress"],
}
#: commands that take no ``--out``
NO_OUT = {"help", "trim"}


def run_once(fahv: str, name: str, scratch: Path) -> tuple[float, float, int]:
    """Wall time [s], CPU time of the process tree [s] (user + system) and exit code of
    one run of command ``name``."""
    args = list(COMMANDS[name])
    if name not in NO_OUT:
        out = Path(tempfile.mkdtemp(dir=scratch))
        args += ["--out", str(out / "out"), "-q"]
        if args[0] == "report":
            args += ["--cache", str(out / "cache")]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([fahv, *args], capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    if proc.returncode not in (0, 1):
        sys.stderr.write(f"{name}: exit {proc.returncode}\n{proc.stderr[-2000:]}\n")
    return wall, cpu, proc.returncode


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fahv", action="append", required=True, metavar="LABEL=PATH")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--only", default="", help="comma-separated command names")
    ap.add_argument("--record", default="wall_times", help="results file name ('' = none)")
    args = ap.parse_args()
    installs = dict(item.split("=", 1) for item in args.fahv)
    names = [n for n in args.only.split(",") if n] or list(COMMANDS)
    scratch = Path(tempfile.mkdtemp(prefix="fahv-wall-"))
    results: dict[str, dict[str, dict]] = {}
    try:
        for name in names:
            times: dict[str, list[float]] = {label: [] for label in installs}
            cpus: dict[str, list[float]] = {label: [] for label in installs}
            codes: dict[str, int] = {}
            for rep in range(args.warmup + args.repeat):
                for label, fahv in installs.items():
                    wall, cpu, code = run_once(fahv, name, scratch)
                    codes[label] = code
                    if rep >= args.warmup:
                        times[label].append(wall)
                        cpus[label].append(cpu)
            results[name] = {
                label: {
                    "args": COMMANDS[name],
                    "median_s": round(statistics.median(t), 3),
                    "min_s": round(min(t), 3),
                    "runs_s": [round(x, 3) for x in t],
                    "cpu_median_s": round(statistics.median(cpus[label]), 3),
                    "exit_code": codes[label],
                }
                for label, t in times.items()
            }
            line = "  ".join(f"{lb} {r['median_s']:.2f} s" for lb, r in results[name].items())
            print(f"{name:14s} {line}", flush=True)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    if args.record:  # merged: other keys and other commands' results are kept
        path = RESULTS / f"{args.record}.json"
        doc = json.loads(path.read_text()) if path.is_file() else {}
        doc.update(machine=machine(), installs=installs, repeat=args.repeat)
        doc["commands"] = {**doc.get("commands", {}), **results}
        RESULTS.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(doc, indent=2) + "\n")
        print(f"written {path}")


if __name__ == "__main__":
    main()
