"""The altitude integral gain k_Ih of constrained-ff: tracking against envelope stability.

For each k_Ih: scenarios 1 and 3 under case II (the flyable case) with the adaptive engine
(max|z_h| overall / after 10 s / after 30 s [ft], max|V - V_r| [ft/s]) and the envelope
stability of the reduced linearized loop (adaptation frozen, SPEC 7.2) at every trimmable
point of a ``fahv margins`` grid (the slowest pole; the margins study's "unstable").
The design file is the shipped one with only k_Ih changed (in memory); nothing is
written to the gain files.

Usage::

    python benchmarks/sweep_constrained_ff_kih.py OUT.json MARGINS.csv 0.5 0.3 0.2
"""

from __future__ import annotations

import csv
import json
import sys
import time
from pathlib import Path

import numpy as np


def main(argv: list[str]) -> int:
    import fahv_analysis.system.closed_loop as cl_module
    from fahv_analysis.linear.linearize import closed_loop_linearization
    from fahv_analysis.linear.operating_point import closed_loop_operating_point
    from fahv_analysis.params import default_parameters
    from fahv_analysis.params.design_ff import ff_design_from_mapping, shipped_design_file
    from fahv_analysis.params.gains import load_gains
    from fahv_analysis.params.loader import read_toml_file
    from fahv_analysis.simulation.scenarios import RunSpec, run_scenario
    from fahv_analysis.system.closed_loop import build_closed_loop, controller_config
    from fahv_analysis.trim import trim_level_flight

    out, margins_csv = Path(argv[1]), Path(argv[2])
    params, gains = default_parameters(), load_gains("paper")
    # the trimmable points of a ``fahv margins`` run (its margins.csv)
    points = [
        (float(r["V_ftps"]), float(r["h_ft"]))
        for r in csv.DictReader(margins_csv.open())
        if r["loop"] == "phi" and r["status"] != "not trimmable"
    ]
    doc: dict = {"points_from": str(margins_csv), "k_Ih": {}}
    original = cl_module.load_ff_design
    for k in (float(a) for a in argv[3:]):
        data = read_toml_file(shipped_design_file())
        data["integral"]["k_Ih"]["value"] = k
        design = ff_design_from_mapping(data, f"shipped file with k_Ih = {k:g}")
        cl_module.load_ff_design = lambda path=None, d=design: d  # noqa: E731
        rec: dict = {}
        for scenario in (1, 3):
            r = run_scenario(RunSpec(scenario, "II", "constrained-ff", "paper"), params)
            t, res = r.result.t, r.result
            z_h = np.abs(res.plant("h") - res.signal("h_d"))
            lag = np.abs(res.plant("V") - res.signal("V_r"))
            rec[f"s{scenario}_caseII"] = {
                "status": r.metrics.status,
                "t_end_s": r.metrics.t_end_s,
                "max_abs_z_h": float(z_h.max()),
                "max_abs_z_h_after_10s": float(z_h[t >= 10].max()) if (t >= 10).any() else None,
                "max_abs_z_h_after_30s": float(z_h[t >= 30].max()) if (t >= 30).any() else None,
                "max_abs_V_minus_V_r": float(lag.max()),
            }
        t0 = time.perf_counter()
        cfg = controller_config("constrained-ff", gains, params, design)
        cl = build_closed_loop("constrained-ff", params, gains, reference="external", config=cfg)
        unstable, slowest = [], -np.inf
        for V, h in points:
            op = closed_loop_operating_point(cl, trim_level_flight(V, h, 0.0, params))
            ev = np.linalg.eigvals(closed_loop_linearization(cl, op).A) if op.ok else [np.nan]
            s = float(np.max(np.real(ev)))
            slowest = max(slowest, s)
            if not op.ok or s >= 0.0:
                unstable.append({"V_ftps": V, "h_ft": h, "slowest_pole_real": s, "op": op.reason})
        rec["stability"] = {
            "trimmable_points": len(points),
            "unstable_or_no_operating_point": unstable,
            "largest_slowest_pole_real": slowest,
            "wall_time_s": time.perf_counter() - t0,
        }
        doc["k_Ih"][f"{k:g}"] = rec
        print(k, json.dumps(rec, default=str), flush=True)
    cl_module.load_ff_design = original
    out.write_text(json.dumps(doc, indent=2, default=str) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
