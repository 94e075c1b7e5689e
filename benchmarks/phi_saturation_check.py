"""Which is less accurate on the phi-saturation time: the adaptive engine (rtol 1e-6) or
the fixed-step engine at 4 ms? Retuned gains, scenario 1, case I, seed 7: the runs of the
side-by-side comparison (compare/) with the largest difference are re-run with tight
references (adaptive rtol 1e-9 and 1e-10, fixed-step 1 ms and 0.5 ms).

    .venv/bin/python benchmarks/phi_saturation_check.py A F [RUNS [N]]

A, F: the runs.jsonl of the adaptive and fixed-step 4-ms comparison campaigns; RUNS:
run numbers to add (comma-separated) to the N (default 3) with the largest difference.
"""

import json
import sys
import time
from pathlib import Path

from fahv_analysis.model.uncertainty import sample_uncertainty
from fahv_analysis.params import default_parameters
from fahv_analysis.params.gains import load_gains
from fahv_analysis.simulation.scenarios import RunSpec, run_scenario


def rows(path):
    out = {}
    for line in Path(path).read_text().splitlines():
        v = json.loads(line)["value"]
        out[v["run"]] = v
    return out


A, F = rows(sys.argv[1]), rows(sys.argv[2])
extra = [int(k) for k in sys.argv[3].split(",")] if len(sys.argv) > 3 else []
n = int(sys.argv[4]) if len(sys.argv) > 4 else 3
key = "saturation.phi.total_time_s"
diff = sorted(((abs(A[k][key] - F[k][key]), k) for k in A if k in F), reverse=True)[:n]
diff += [(abs(A[k][key] - F[k][key]), k) for k in extra if k not in [r for _, r in diff]]
params, gains = default_parameters(), load_gains("retuned")
runs = {}
for d, k in diff:
    sample = sample_uncertainty(0.3, 7, k)
    res = {
        "campaign adaptive rtol 1e-6": A[k][key],
        "campaign fixed-step 4 ms": F[k][key],
        "abs_difference_s": d,
    }
    for label, kw in (
        ("adaptive rtol 1e-6", dict(engine="adaptive")),
        ("adaptive rtol 1e-8", dict(engine="adaptive", rtol=1e-8)),
        ("adaptive rtol 1e-10", dict(engine="adaptive", rtol=1e-10)),
        ("fixed-step 4 ms", dict(engine="fixed-step", step=4e-3)),
        ("fixed-step 1 ms", dict(engine="fixed-step", step=1e-3)),
        ("fixed-step 0.5 ms", dict(engine="fixed-step", step=5e-4)),
    ):
        t = time.perf_counter()
        r = run_scenario(
            RunSpec(1, "I", gains="retuned", dt_out=0.1, uncertainty=sample, **kw), params, gains
        )
        m = r.metrics
        res[label] = {
            "phi_saturated_s": m["saturation"]["phi"]["total_time_s"],
            "phi_intervals": len(m["saturation"]["phi"]["intervals"]),
            "status": m["status"],
            "wall_s": time.perf_counter() - t,
        }
        print(k, label, res[label], flush=True)
    ref = res["adaptive rtol 1e-10"]["phi_saturated_s"]
    res["error_vs_adaptive_rtol_1e-10_s"] = {
        lab: res[lab]["phi_saturated_s"] - ref for lab in res if isinstance(res[lab], dict)
    }
    runs[k] = res
out = Path(__file__).parent / "results" / "mc_adaptive" / "phi_saturation_check.json"
out.write_text(json.dumps(runs, indent=1) + "\n")
print("wrote", out)
