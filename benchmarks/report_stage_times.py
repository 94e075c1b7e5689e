"""Stage wall times of a ``fahv report`` run, from its stage cache (issue 15).

    python benchmarks/report_stage_times.py LABEL=CACHE_DIR [LABEL=CACHE_DIR ...] \\
        [--total LABEL=SECONDS ...] [--note TEXT]

Reads each cache's ``stages.store.jsonl`` (one row per finished stage, with its wall
time) and merges them into ``benchmarks/results/wall_times.json`` under
``report_stages``, with the total wall time of each run when given (``time fahv report``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import RESULTS, machine  # noqa: E402


def stage_times(cache: Path) -> dict[str, float]:
    """Stage name -> wall time [s] of the stages finished in ``cache`` (a stage's directory
    is ``<name>-<first 16 digits of its store key>``)."""
    names = {
        d.name.rsplit("-", 1)[1]: d.name.rsplit("-", 1)[0] for d in cache.iterdir() if d.is_dir()
    }
    out = {}
    for line in (cache / "stages.store.jsonl").read_text().splitlines():
        row = json.loads(line)
        name = names.get(row["key"][:16], row["key"][:16])
        out[name] = round(row["value"]["wall_time_s"], 1)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("caches", nargs="+", metavar="LABEL=CACHE_DIR")
    ap.add_argument("--total", action="append", default=[], metavar="LABEL=SECONDS")
    ap.add_argument("--note", default="")
    args = ap.parse_args()
    totals = {k: float(v) for k, v in (t.split("=", 1) for t in args.total)}
    runs = {}
    for item in args.caches:
        label, cache = item.split("=", 1)
        runs[label] = {"stages_s": stage_times(Path(cache)), "total_s": totals.get(label)}
    path = RESULTS / "wall_times.json"
    doc = json.loads(path.read_text()) if path.is_file() else {}
    doc["report_stages"] = {"machine": machine(), "note": args.note, "runs": runs}
    RESULTS.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=2) + "\n")
    print(json.dumps(runs, indent=2))


if __name__ == "__main__":
    main()
