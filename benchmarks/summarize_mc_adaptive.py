"""Summary of the measured 1000-run campaigns with the adaptive engine and of the
side-by-side per-run comparison with the fixed-step engine (issue 15), from the files the
runs wrote under benchmarks/results/mc_adaptive/ (see its README.md: the commands).

    .venv/bin/python benchmarks/summarize_mc_adaptive.py

Writes benchmarks/results/montecarlo_adaptive.json. Wall times were measured on a shared
2-core machine: the load average (loadavg.log, timeline.log) and the CPU time the
campaign obtained (/usr/bin/time -v) are reported beside them.
"""

from __future__ import annotations

import json
import re
import statistics
from pathlib import Path

from _timing import RESULTS, record

D = RESULTS / "mc_adaptive"
OLD = json.loads((RESULTS / "montecarlo.json").read_text())
OLD_MIN = {
    "paper": OLD["full_campaign_paper_step0.002"]["wall_min"],
    "retuned": OLD["full_campaign_retuned_step0.004"]["wall_min"],
}
OLD_STEP = {"paper": 0.002, "retuned": 0.004}


def gnu_time(path: Path) -> dict:
    text = path.read_text()

    def num(label):
        m = re.search(rf"{re.escape(label)}: ([0-9.:]+)", text)
        return m.group(1) if m else None

    el = num("Elapsed (wall clock) time (h:mm:ss or m:ss)").split(":")
    secs = sum(float(x) * 60**i for i, x in enumerate(reversed(el)))
    user, sys_ = float(num("User time (seconds)")), float(num("System time (seconds)"))
    return {
        "elapsed_s": secs,
        "cpu_s (user + sys, all processes)": user + sys_,
        "cpu_share_of_one_core": (user + sys_) / secs,
        "max_rss_mb (largest process)": float(num("Maximum resident set size (kbytes)")) / 1024,
    }


def rows(directory: Path) -> list[dict]:
    return [
        json.loads(line)["value"] for line in (directory / "runs.jsonl").read_text().splitlines()
    ]


def loads(start: str, end: str) -> dict:
    vals = []
    for line in (D / "loadavg.log").read_text().splitlines():
        t, one = line.split()[:2]
        if start <= t <= end:
            vals.append(float(one))
    return {"1-min load average, mean": statistics.mean(vals), "min": min(vals),
            "max": max(vals), "samples": len(vals)} if vals else {}  # fmt: skip


timeline = {}
for line in (D / "timeline.log").read_text().splitlines():
    parts = line.split()
    stamp = next(x for x in parts if re.fullmatch(r"\d{4}-\d\d-\d\dT[\d:]+", x))
    timeline.setdefault(parts[1], {})[parts[0]] = stamp
doc: dict = {"campaigns_1000_runs": {}, "same_session_per_run": {}}
for g in ("paper", "retuned"):
    res = json.loads((D / f"{g}.stdout.json").read_text())
    st = res["statistics"]
    t0, t1 = timeline[g]["start"][11:19], timeline[g]["end"][11:19]
    doc["campaigns_1000_runs"][g] = {
        "command": f"fahv montecarlo --scenario 1 --case I --seed 7 --runs 1000 --workers 2 "
        f"--gains {g} --engine adaptive --no-figures",
        "wall_time_s (campaign's own)": res["wall_time_s"],
        "wall_time_min": res["wall_time_s"] / 60,
        "gnu_time": gnu_time(D / f"{g}.stderr.log"),
        "load_average_during_the_run": loads(t0, t1),
        "status_counts": st["status_counts"],
        "departed_fraction": st["departed_fraction"],
        "departed_fraction_wilson_95": st["departed_fraction_ci95"],
        "old_fixed_step_campaign_min": OLD_MIN[g],
        "old_fixed_step_step_s": OLD_STEP[g],
        "old_status_counts": OLD[f"full_campaign_{g}_step{OLD_STEP[g]:g}"]["status_counts"],
        "old_departed_fraction_wilson_95": OLD[f"full_campaign_{g}_step{OLD_STEP[g]:g}"][
            "departed_fraction_ci95"
        ],
        "wall_time_ratio_old_over_new (different machine load)": OLD_MIN[g]
        * 60
        / res["wall_time_s"],
    }
for g in ("paper", "retuned"):  # a second measurement with the final code, if made
    rerun = D / f"{g}_rerun.stdout.json"
    if not rerun.exists() or not rerun.read_text().strip():
        continue
    res = json.loads(rerun.read_text())
    st = res["statistics"]
    t0 = timeline[f"{g}_rerun"]["start"][11:19]
    t1 = timeline[f"{g}_rerun"].get("end", "99")[11:19]
    vals = [
        float(line.split()[1])
        for line in (D / "loadavg_rerun.log").read_text().splitlines()
        if t0 <= line.split()[0] <= t1
    ]
    doc["campaigns_1000_runs"][f"{g} (second run, final code)"] = {
        "wall_time_s (campaign's own)": res["wall_time_s"],
        "wall_time_min": res["wall_time_s"] / 60,
        "gnu_time": gnu_time(D / f"{g}_rerun.stderr.log"),
        "load_average_during_the_run": {
            "1-min load average, mean": statistics.mean(vals) if vals else None,
            "min": min(vals, default=None),
            "max": max(vals, default=None),
        },
        "status_counts": st["status_counts"],
        "departed_fraction": st["departed_fraction"],
        "departed_fraction_wilson_95": st["departed_fraction_ci95"],
        "same_statistics_as_the_first_run": st
        == json.loads((D / f"{g}.stdout.json").read_text())["statistics"],
        "wall_time_ratio_old_over_new": OLD_MIN[g] * 60 / res["wall_time_s"],
    }
cmp = D / "compare"
for g in ("paper", "retuned"):
    runs = {}
    for d in sorted(p for p in cmp.iterdir() if p.is_dir() and p.name.startswith(g)):
        eng = "fixed-step" if "fixed-step" in d.name else "adaptive"
        rs = rows(d)
        res = json.loads((cmp / f"{d.name}.stdout.json").read_text())
        runs.setdefault(eng, []).append({
            "directory": d.name,
            "runs": len(rs),
            "campaign_wall_s": res["wall_time_s"],
            "gnu_time": gnu_time(cmp / f"{d.name}.stderr.log"),
            "mean_run_wall_s (inside the worker)": statistics.mean(r["wall_time_s"] for r in rs),
            "mean_engine_wall_s": statistics.mean(r["engine_stats.wall_time_s"] for r in rs),
            "statuses": {s: sum(r["status"] == s for r in rs) for s in {r["status"] for r in rs}},
        })  # fmt: skip
    a = statistics.mean(x["mean_run_wall_s (inside the worker)"] for x in runs["adaptive"])
    f = statistics.mean(x["mean_run_wall_s (inside the worker)"] for x in runs["fixed-step"])
    ca = statistics.mean(
        x["gnu_time"]["cpu_s (user + sys, all processes)"] for x in runs["adaptive"]
    )
    cf = statistics.mean(
        x["gnu_time"]["cpu_s (user + sys, all processes)"] for x in runs["fixed-step"]
    )
    doc["same_session_per_run"][g] = {
        "fixed_step_s": OLD_STEP[g],
        "runs": runs,
        "per_run_wall_ratio_fixed_over_adaptive": f / a,
        "cpu_ratio_fixed_over_adaptive (whole command, startup included)": cf / ca,
        "old_campaign_min_divided_by_per_run_wall_ratio": OLD_MIN[g] / (f / a),
    }
cpu = D / "per_run_cpu.json"
if cpu.exists():
    pc = json.loads(cpu.read_text())
    doc["per_run_cpu_one_process"] = pc
    doc["target_3x_faster_than_the_old_campaigns"] = {
        g: {
            "old_campaign_min": OLD_MIN[g],
            "cpu_ratio_fixed_over_adaptive_per_run": pc[g]["cpu_ratio_fixed_over_adaptive"],
            "old_campaign_min_over_cpu_ratio (if all its time were per-run simulation)": OLD_MIN[g]
            / pc[g]["cpu_ratio_fixed_over_adaptive"],
            "measured_campaign_cpu_min (user + sys, all processes)": doc["campaigns_1000_runs"][g][
                "gnu_time"
            ]["cpu_s (user + sys, all processes)"]
            / 60,
            "measured_campaign_cpu_min_over_2 (two idle cores)": doc["campaigns_1000_runs"][g][
                "gnu_time"
            ]["cpu_s (user + sys, all processes)"]
            / 120,
            "measured_campaign_min (this machine's load)": doc["campaigns_1000_runs"][g][
                "wall_time_min"
            ],
            "met_by_cpu_ratio": pc[g]["cpu_ratio_fixed_over_adaptive"] >= 3.0,
            "met_by_measured_wall_time": doc["campaigns_1000_runs"][g]["wall_time_min"]
            <= OLD_MIN[g] / 3,
        }
        for g in ("paper", "retuned")
    }
phi = D / "phi_saturation_check.json"
if phi.exists():
    doc["phi_saturation_time_check"] = json.loads(phi.read_text())
path = record("montecarlo_adaptive", doc)
print(json.dumps(doc, indent=1))
print(f"wrote {path}")
