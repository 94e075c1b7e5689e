"""Would a k_Ih scheduled with the FPA input gain stabilise constrained-ff over the
envelope? At every trimmable point of a ``fahv margins`` run of constrained-ff, the reduced
loop (SPEC 7.2) with k_Ih(V, h) = 0.5 g_gamma(V, h) / g_gamma(Table-2 point) (g_gamma: the
nominal map of the alpha feed-forward) is linearized and its slowest pole recorded. An
analysis of a candidate only: nothing of the design or its files is changed.

Usage::

    python benchmarks/constrained_ff_kih_schedule_check.py MARGINS.csv OUT.json
"""

from __future__ import annotations

import csv
import json
import sys
from dataclasses import replace

import numpy as np


def main(argv: list[str]) -> int:
    import fahv_analysis.system.closed_loop as clm
    from fahv_analysis.linear.linearize import closed_loop_linearization
    from fahv_analysis.linear.operating_point import closed_loop_operating_point
    from fahv_analysis.params import default_parameters
    from fahv_analysis.params.gains import load_gains
    from fahv_analysis.system.blocks.feedforward import table_lookup
    from fahv_analysis.trim import trim_level_flight

    params, gains = default_parameters(), load_gains("paper")
    nom = params.nominal
    base = clm.controller_config("constrained-ff", gains, params)
    ff = base.ff
    g0 = float(table_lookup(nom.V, nom.h, ff.V, ff.h, ff.g_gamma))
    points = [
        (float(r["V_ftps"]), float(r["h_ft"]))
        for r in csv.DictReader(open(argv[1]))
        if r["loop"] == "phi" and r["status"] != "not trimmable"
    ]
    out = []
    for V, h in points:
        g = float(table_lookup(V, h, ff.V, ff.h, ff.g_gamma))
        k = 0.5 * g / g0
        design = replace(ff.design, integral=replace(ff.design.integral, k_Ih=k))
        cfg = replace(base, ff=replace(ff, design=design))
        cl = clm.build_closed_loop("constrained-ff", params, gains, reference="external",
                                   config=cfg)  # fmt: skip
        op = closed_loop_operating_point(cl, trim_level_flight(V, h, 0.0, params))
        s = float("nan")
        if op.ok:
            s = float(np.max(np.linalg.eigvals(closed_loop_linearization(cl, op).A).real))
        out.append({"V_ftps": V, "h_ft": h, "g_gamma": g, "k_Ih": k, "slowest_pole_real": s})
    unstable = [o for o in out if not o["slowest_pole_real"] < 0]
    doc = {
        "g_gamma_nominal": g0,
        "rule": "k_Ih(V, h) = 0.5 g_gamma(V, h) / g_gamma(Table-2 point)",
        "points": out,
        "unstable": len(unstable),
        "largest_slowest_pole_real": max(o["slowest_pole_real"] for o in out),
    }
    with open(argv[2], "w") as f:
        json.dump(doc, f, indent=1)
    slowest = doc["largest_slowest_pole_real"]
    print(f"{len(out)} points, {len(unstable)} unstable, slowest {slowest}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
