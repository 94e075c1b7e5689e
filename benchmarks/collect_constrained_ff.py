"""Collect the constrained-ff design's numbers (issue 16 part 3) into one results file.

Reads the outputs of the package's own commands (nothing is recomputed here except
maxima over the stored time histories):

- ``fahv simulate --all --no-extra --with-design constrained-ff --out BATCH`` and
  ``fahv simulate --scenario N --case C --design constrained-ff``: the survival table per
  scenario x case (max|z_V| against the governed reference V_d and against the scenario's
  reference V_r, max|z_h| overall / after 10 s / after 30 s, departure time) and the
  claims-table column (rebuilt with :func:`rebuild_claims`);
- ``fahv montecarlo --design constrained-ff --worst-case --out MC``: departure fraction,
  Wilson interval, worst cases;
- ``fahv margins --design constrained-ff --out MARGINS``: envelope-minimum margins;
- ``fahv verify --design constrained-ff --out VERIFY``: the certified decay rate.

Usage::

    python benchmarks/collect_constrained_ff.py BATCH FF_RUNS MC MARGINS VERIFY OUT.json \
        [PAPER_MARGINS PAPER_VERIFY [VERIFY_GRID]]

(BATCH: the ``fahv simulate --all`` directory, for the paper's runs, the feasibility and
the offsets; FF_RUNS: a directory with the constrained-ff runs of the current code.)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np


def _history_maxima(run_dir: Path) -> dict:
    d = np.load(run_dir / "history.npz", allow_pickle=True)
    t = d["t"]
    names = [str(s) for s in d["signal_names"]]
    states = [str(s) for s in d["state_names"]]
    sig, x = d["signals"], d["x"]

    def col(name):
        if name in names:
            return sig[:, names.index(name)]
        return x[:, states.index(f"plant_{name}")]

    z_h = col("h") - col("h_d")
    out = {}
    for tag, t0 in (("", 0.0), ("_after_10s", 10.0), ("_after_30s", 30.0)):
        k = t >= t0
        out[f"max_abs_z_h{tag}"] = float(np.max(np.abs(z_h[k]))) if k.any() else None
        out[f"max_abs_z_V{tag}"] = float(np.max(np.abs(col("z_V")[k]))) if k.any() else None
        if "V_r" in names:  # against the scenario's reference, ahead of the governor
            e = col("V") - col("V_r")
            out[f"max_abs_V_minus_V_r{tag}"] = float(np.max(np.abs(e[k]))) if k.any() else None
    return out


def survival(sim: Path) -> dict:
    table = {}
    for run_dir in sorted(sim.glob("s*_case*_constrained-ff_paper")):
        m = json.loads((run_dir / "metrics.json").read_text())["metrics"]
        row = {
            "status": m["status"],
            "t_end_s": m["t_end_s"],
            "departure_time_s": m.get("departure_time_s"),
            "message": m["message"],
            "phi_saturation_s": m["saturation"]["phi"]["total_time_s"],
            "delta_e_saturation_s": m["saturation"]["delta_e"]["total_time_s"],
            "wall_time_s": m.get("wall_time_s"),
        }
        row.update(_history_maxima(run_dir))
        table[run_dir.name.split("_constrained")[0]] = row
    return table


def rebuild_claims(batch: Path, ff_runs: Path, out: Path) -> Path:
    """The claims table (paper gains and the constrained-ff column) from the paper's runs
    of ``batch`` (a ``fahv simulate --all`` directory, whose ``feasibility.json`` and
    ``equilibrium_offsets.json`` are reused) and the constrained-ff runs found under
    ``ff_runs`` (single ``fahv simulate --design constrained-ff`` runs of the current
    code); written to ``out`` (claims.csv/json/md)."""
    from fahv_analysis.paper.claims_files import write_claims
    from fahv_analysis.params import default_parameters
    from fahv_analysis.simulation.scenarios import load_scenarios
    from fahv_analysis.system.blocks.references import constant_qbar_speed

    docs = {}
    for m in sorted(batch.glob("s*_case*_*/metrics.json")):
        if "constrained-ff" not in m.parent.name:
            docs[m.parent.name] = json.loads(m.read_text())
    for m in sorted(ff_runs.glob("**/s*_case*_constrained-ff_paper/metrics.json")):
        docs[m.parent.name] = json.loads(m.read_text())
    feas = {
        (int(k[1 : k.index("_")]), k.split("_case")[1]): v
        for k, v in json.loads((batch / "feasibility.json").read_text()).items()
    }
    offsets = json.loads((batch / "equilibrium_offsets.json").read_text())
    params, sc = default_parameters(), load_scenarios()[3]
    atm = params.atmosphere
    v_end = float(constant_qbar_speed(sc.h_cmd, 0.0, sc.qbar_c, atm.rho0, atm.h0, atm.hs)[0])
    out.mkdir(parents=True, exist_ok=True)
    write_claims(docs, out, ("paper",), offsets, feas, v_end, designs=("constrained-ff",))
    return out / "claims.json"


def main(argv: list[str]) -> int:
    batch, ff_runs, mc, margins, verify, out = (Path(a) for a in argv[1:7])
    doc: dict = {"design": "constrained-ff", "gains": "paper"}
    doc["survival"] = {}
    for d in sorted(p for p in ff_runs.glob("**/") if list(p.glob("s*_case*_constrained-ff_*"))):
        doc["survival"].update(survival(d))
    claims = json.loads(
        rebuild_claims(batch, ff_runs, out.parent / "constrained_ff_claims").read_text()
    )
    doc["claims_column"] = {
        r["claim"]: {
            "ours": r["ours"].get("constrained-ff"),
            "verdict": r["verdict"].get("constrained-ff"),
            "reason": r["reason"].get("constrained-ff"),
        }
        for r in claims
    }
    stats = json.loads((mc / "statistics.json").read_text())["statistics"]
    doc["montecarlo"] = {
        k: stats.get(k)
        for k in ("runs", "departed", "departed_fraction", "departed_fraction_ci95",
                  "status_counts", "departure_time_s")
    }  # fmt: skip
    res = mc / "result.json"
    if res.is_file():
        doc["montecarlo"]["wall_time_s"] = json.loads(res.read_text()).get("wall_time_s")
    doc["worst_case"] = {}
    for kind in ("tracking", "margin"):
        f = mc / f"worst_case_{kind}.json"
        if f.is_file():
            w = json.loads(f.read_text())
            doc["worst_case"][kind] = {
                "objective": w["objective"],
                "p": w["p"],
                "worst_value": w["worst"]["objective"],
                "worst_details": w["worst"]["details"],
                "worst_s": w["worst"]["s"],
                "cases": w["cases"],
                "evaluations": w["evaluations"],
                "wall_time_s": w["wall_time_s"],
            }
    summ = json.loads((margins / "margins_summary.json").read_text())
    doc["margins"] = {
        k: summ.get(k)
        for k in ("grid", "points", "trimmable", "status", "worst_case", "wall_time_s")
    }
    import csv

    unstable = [
        {k: float(r[k]) for k in ("V_ftps", "h_ft", "qbar_psf", "slowest_pole_real",
                                  "slowest_pole_imag")}
        for r in csv.DictReader((margins / "margins.csv").open())
        if r["loop"] == "phi" and r["status"] == "unstable"
    ]  # fmt: skip
    doc["margins"]["unstable_points"] = unstable
    # the velocity lag against the best controller that tracks h_d (feasibility, SPEC 7.7)
    feas = json.loads((batch / "feasibility.json").read_text())
    doc["velocity_lag_vs_best_controller"] = {}
    for run, row in doc["survival"].items():
        f = feas.get(run, {})
        best = (f.get("best_controller_tracking_h") or {}).get("max_lag_ftps")
        lag = row.get("max_abs_V_minus_V_r")
        doc["velocity_lag_vs_best_controller"][run] = {
            "flyable_verdict": f.get("verdict"),
            "best_controller_ok": (f.get("best_controller_tracking_h") or {}).get("ok"),
            "best_controller_max_lag_ftps": best,
            "first_order_max_velocity_error_ftps": f.get("max_velocity_error_ftps"),
            "run_max_abs_V_minus_V_r_ftps": lag,
            "run_minus_best_ftps": None
            if best is None or lag is None or row["status"] != "ok"
            else lag - best,
        }
    lyap = json.loads((verify / "lyapunov_constrained-ff_nominal.json").read_text())
    doc["certificate_nominal"] = {
        "eps_per_s": lyap["claims"]["eps"],
        "solver": lyap["solver"],
        "spectral_decay_rate_per_s": lyap["metadata"]["spectral_decay_rates"],
        "states": lyap["metadata"]["state_names"],
    }
    if len(argv) > 8:  # the paper's design through the same commands, side by side
        pm, pv = Path(argv[7]), Path(argv[8])
        ps = json.loads((pm / "margins_summary.json").read_text())
        lp = json.loads((pv / "lyapunov_constrained_nominal.json").read_text())
        doc["paper_design_same_session"] = {
            "margins_status": ps.get("status"),
            "margins_worst_case": ps.get("worst_case"),
            "certified_eps_nominal_per_s": lp["claims"]["eps"],
        }
    if len(argv) > 9:  # fahv verify --design constrained-ff --grid: per-point certificates
        vg = Path(argv[9])
        grid = json.loads((vg / "verify_summary.json").read_text())["designs"]["constrained-ff"]
        eps = sorted(
            (json.loads(f.read_text())["claims"]["eps"], f.stem.removeprefix("lyapunov_"))
            for f in (vg / "grid_constrained-ff").glob("lyapunov_*.json")
        )
        doc["certificates_grid"] = {
            k: v for k, v in grid["grid"].items() if k != "not_trimmed_or_no_model"
        }
        doc["certificates_grid"]["eps_min"] = eps[0] if eps else None
        doc["certificates_grid"]["eps_max"] = eps[-1] if eps else None
    Path(out).write_text(json.dumps(doc, indent=2, default=str) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
