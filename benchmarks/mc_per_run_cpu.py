"""CPU time per Monte Carlo run, adaptive vs fixed-step engine, in one process (issue 15).

    .venv/bin/python benchmarks/mc_per_run_cpu.py [N]

The first N (default 8) runs of the campaign scenario 1, case I, seed 7, with the paper
gains (fixed-step at 2 ms, the old campaign's step) and the retuned gains (4 ms), each run
by both engines in turn; time.process_time() of each run_scenario (CPU time: insensitive
to the other processes of a shared machine, unlike wall time). Writes
benchmarks/results/mc_adaptive/per_run_cpu.json.
"""

from __future__ import annotations

import json
import statistics
import sys
import time

from _timing import RESULTS

from fahv_analysis.model.uncertainty import sample_uncertainty
from fahv_analysis.params import default_parameters
from fahv_analysis.params.gains import load_gains
from fahv_analysis.simulation.scenarios import RunSpec, run_scenario

N = int(sys.argv[1]) if len(sys.argv) > 1 else 8
params = default_parameters()
doc = {"runs": N, "scenario": "1, case I, seed 7, dt_out 0.1 s (the campaign's)"}
for gains, step in (("paper", 2e-3), ("retuned", 4e-3)):
    g = load_gains(gains)
    warm = RunSpec(1, "I", gains=gains, horizon=1.0, dt_out=0.1)
    run_scenario(warm, params, g)
    run_scenario(RunSpec(1, "I", gains=gains, horizon=1.0, dt_out=0.1, engine="fixed-step"),
                 params, g)  # fmt: skip
    cpu = {"adaptive": [], "fixed-step": []}
    status = {"adaptive": [], "fixed-step": []}
    for k in range(N):
        sample = sample_uncertainty(0.3, 7, k)
        for eng in ("adaptive", "fixed-step"):
            spec = RunSpec(1, "I", gains=gains, dt_out=0.1, uncertainty=sample, engine=eng,
                           step=step)  # fmt: skip
            t = time.process_time()
            r = run_scenario(spec, params, g)
            cpu[eng].append(time.process_time() - t)
            status[eng].append(r.result.status)
        print(gains, k, cpu["adaptive"][-1], cpu["fixed-step"][-1], flush=True)
    a, f = statistics.mean(cpu["adaptive"]), statistics.mean(cpu["fixed-step"])
    doc[gains] = {
        "fixed_step_s": step,
        "cpu_s_per_run": cpu,
        "statuses": status,
        "mean_cpu_s_adaptive": a,
        "mean_cpu_s_fixed_step": f,
        "cpu_ratio_fixed_over_adaptive": f / a,
    }
out = RESULTS / "mc_adaptive" / "per_run_cpu.json"
out.write_text(json.dumps(doc, indent=1) + "\n")
print(f"wrote {out}")
