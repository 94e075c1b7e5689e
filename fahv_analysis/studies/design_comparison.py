"""Designs side by side (issue 14 §3): every design through the same studies, on the same
vehicle and the same uncertainty.

For each compared design (the paper's design with the paper and the retuned gains, the
LQR baseline, and any other registered design asked for) this runs, with the same
settings and seeds:

- scenario 1 under cases I and II (:func:`fahv_analysis.simulation.scenarios.run_scenario`):
  survival, max |z_V| [ft/s], max |z_h| [ft], saturation time of phi and delta_e [s];
- the envelope margins (:func:`fahv_analysis.studies.envelope_margins.envelope_margins`)
  on one grid: the smallest disk margin alpha and delay margin [s] per loop over the
  points with a stable closed loop, and how many trimmable points were unstable;
- the decay certificate at the nominal trim (:func:`verify_nominal`): certified eps [1/s];
- a Monte Carlo campaign of scenario 1, case I, with the same seed for every design: the
  departure fraction and its 95 % Wilson interval;
- the worst-case margin search (case I size): the smallest multiloop disk margin found.

The wall time of every study is recorded per design. Nothing here is judged by hand:
:func:`comparison_verdicts` states which design is best and worst on each quantity from
the numbers, and says when a quantity could not be computed for a design.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from fahv_analysis.io import ensure_dir, write_json
from fahv_analysis.params import ParameterSet

LOOPS = ("phi", "delta_e", "multiloop")
CASES = ("I", "II")


@dataclass(frozen=True)
class ComparedDesign:
    """One column of the comparison: a label, a design spec and its gain argument."""

    label: str
    design: str
    gains: str = "paper"


@dataclass(frozen=True)
class ComparisonSettings:
    """What every design is put through (the same for all).

    Attributes
    ----------
    scenario : int
        Scenario of the tracking runs and of the Monte Carlo campaign (1).
    horizon : float or None
        Simulated time [s] (None: the scenario's, 300 s).
    margins_grid : (int, int)
        Envelope grid of the margins.
    mc_runs, mc_seed : int
        Monte Carlo runs (case I) and their seed.
    margin_samples, margin_evals : int
        Starting samples and evaluation budget of the worst-case margin search.
    """

    scenario: int = 1
    horizon: float | None = None
    margins_grid: tuple[int, int] = (4, 4)
    mc_runs: int = 8
    mc_seed: int = 7
    margin_samples: int = 4
    margin_evals: int = 10


def default_designs() -> list[ComparedDesign]:
    """paper, retuned, lqr-baseline, and constrained-ff when it is registered."""
    from fahv_analysis.system.designs import registered_designs

    out = [
        ComparedDesign("paper", "constrained", "paper"),
        ComparedDesign("retuned", "constrained", "retuned"),
        ComparedDesign("lqr-baseline", "lqr-baseline", "paper"),
    ]
    if "constrained-ff" in registered_designs():
        out.append(ComparedDesign("constrained-ff", "constrained-ff", "paper"))
    return out


def _num(v: Any) -> float | None:
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else None


def _tracking(entry: ComparedDesign, params: ParameterSet, st: ComparisonSettings, out: Path):
    from fahv_analysis.simulation.scenarios import RunSpec, run_scenario

    res = {}
    for case in CASES:
        spec = RunSpec(
            st.scenario, case, design=entry.design, gains=entry.gains, engine="adaptive",
            horizon=st.horizon,
        )  # fmt: skip
        run = run_scenario(spec, params)
        m = run.metrics
        before = m.get("before_departure") or {}
        res[case] = {
            "survived": m["status"] == "ok",
            "status": m["status"],
            "t_end_s": m["t_end_s"],
            "message": m["message"],
            # a departed run's maxima describe the divergence: its values up to departure
            "max_abs_z_V": m["max_abs_z_V"] if m["status"] == "ok" else before.get("max_abs_z_V"),
            "max_abs_z_h": m["max_abs_z_h"] if m["status"] == "ok" else before.get("max_abs_z_h"),
            # a reference governor moves V_d away from the scenario's reference V_r: the
            # speed error against V_r (None without a governor, where V_d is V_r; a
            # departed run's value is up to the engine's stop, not ranked)
            "max_abs_V_minus_V_r": m.get("max_abs_V_minus_V_r"),
            "phi_saturation_s": m["saturation"]["phi"]["total_time_s"],
            "delta_e_saturation_s": m["saturation"]["delta_e"]["total_time_s"],
            "engine": m["engine"],
        }
    write_json(res, ensure_dir(out) / "tracking.json")
    return res


def _margins(entry, params, st, out, workers):
    from fahv_analysis.studies.envelope_margins import envelope_margins

    run = envelope_margins(params, entry.gains, entry.design, st.margins_grid, workers=workers,
                           out_dir=out, progress=False)  # fmt: skip
    worst = run.worst_case()
    counts = run.status_counts()
    res: dict[str, Any] = {"status_counts": counts, "trimmable": run.n_trimmable, "loops": {}}
    for loop in LOOPS:
        w = worst.get(loop, {})
        res["loops"][loop] = {
            "points": w.get("points", 0),
            "disk_alpha": (w.get("disk_alpha") or {}).get("value"),
            "delay_margin_s": (w.get("delay_margin_s") or {}).get("value"),
        }
    return res


def _certificate(entry, params, rbf_cache):
    from fahv_analysis.params.gains import load_gains
    from fahv_analysis.system.closed_loop import ALL_DESIGNS
    from fahv_analysis.verification.pipeline import default_rbf_errors, verify_nominal

    paper = entry.design in ALL_DESIGNS
    gname = entry.gains if paper else "paper"  # plug-ins: the paper's RBF allowance
    if gname not in rbf_cache:
        g = load_gains(gname)
        rbf_cache[gname] = (g, default_rbf_errors(params, g, n_validation=20000))
    gains, rbf = rbf_cache[gname]
    nv = verify_nominal(entry.design, params, gains if paper else entry.gains, rbf)
    lyap = nv.lyapunov
    return {
        "ok": bool(lyap is not None and lyap.ok),
        "eps": float(lyap.eps) if lyap is not None and lyap.ok else None,
        "reason": nv.reason,
    }


def _montecarlo(entry, params, st, out, workers):
    from fahv_analysis.studies.montecarlo import CampaignSpec, make_executor, run_campaign
    from fahv_analysis.studies.montecarlo.statistics import campaign_statistics

    spec = CampaignSpec(st.scenario, "I", st.mc_runs, st.mc_seed, entry.gains, entry.design,
                        horizon=st.horizon)  # fmt: skip
    res = run_campaign(spec, out, params=params, backend=make_executor(workers))
    stats = campaign_statistics(res.rows)
    return {
        "runs": stats["runs"],
        "departed": stats["departed"],
        "errors": stats["status_counts"].get("error", 0),
        "departed_fraction": stats["departed_fraction"],
        "departed_fraction_ci95": stats["departed_fraction_ci95"],
    }


def _worst_case(entry, params, st, out):
    from fahv_analysis.model.uncertainty import CASE_SIZES
    from fahv_analysis.params.gains import load_gains
    from fahv_analysis.studies.montecarlo.worst_case import worst_case_margin
    from fahv_analysis.system.closed_loop import ALL_DESIGNS

    gains = load_gains(entry.gains) if entry.design in ALL_DESIGNS else entry.gains
    wc = worst_case_margin(CASE_SIZES["I"], st.mc_seed, params, gains, design=entry.design,
                           samples=st.margin_samples, max_evals=st.margin_evals,
                           out=out)  # fmt: skip
    if wc.worst.details.get("status") == "error":  # 0 there means "not analysable"
        raise RuntimeError(f"margin analysis failed: {wc.worst.details.get('reason', '')}")
    return {
        "multiloop_disk_alpha": float(wc.worst.objective),
        "evaluations": len(wc.evaluations),
        "source": wc.worst.source,
        "status": wc.worst.details.get("status"),
    }


def compare_designs(
    designs: list[ComparedDesign] | None,
    params: ParameterSet,
    settings: ComparisonSettings | None = None,
    out: str | Path = "designs_compared",
    *,
    workers: int = 1,
) -> dict[str, Any]:
    """Run every study for every design (module docstring) and write ``comparison.json``.

    Parameters
    ----------
    designs : list of ComparedDesign, optional
        Default :func:`default_designs`.
    params : ParameterSet
        The nominal vehicle (the same for every design).
    settings : ComparisonSettings, optional
    out : path
        Directory (one sub-directory per design and study).
    workers : int
        Worker processes of the margins and the Monte Carlo campaigns.

    Returns
    -------
    dict
        ``settings``, ``designs`` (label -> quantities and ``wall_time_s`` per study) and
        ``verdicts`` (:func:`comparison_verdicts`). A study that fails for a design is
        recorded with its error, never dropped.
    """
    designs = default_designs() if designs is None else designs
    st = ComparisonSettings() if settings is None else settings
    out = ensure_dir(out)
    rbf_cache: dict[str, Any] = {}
    doc: dict[str, Any] = {"settings": asdict(st), "designs": {}}
    for entry in designs:
        d = ensure_dir(out / entry.label)
        rec: dict[str, Any] = {"design": entry.design, "gains": entry.gains, "wall_time_s": {}}
        studies = (
            ("tracking", lambda e=entry, d=d: _tracking(e, params, st, d / "scenario")),
            ("margins", lambda e=entry, d=d: _margins(e, params, st, d / "margins", workers)),
            ("certificate", lambda e=entry: _certificate(e, params, rbf_cache)),
            ("montecarlo", lambda e=entry, d=d: _montecarlo(e, params, st, d / "mc", workers)),
            ("worst_case", lambda e=entry, d=d: _worst_case(e, params, st, d / "worst_case")),
        )
        for name, fn in studies:
            t0 = time.perf_counter()
            try:
                rec[name] = fn()
            except Exception as exc:  # recorded as not computed, never dropped
                rec[name] = {"error": f"{type(exc).__name__}: {exc}"}
            rec["wall_time_s"][name] = time.perf_counter() - t0
        doc["designs"][entry.label] = rec
    doc["verdicts"] = comparison_verdicts(doc)
    write_json(doc, out / "comparison.json")
    return doc


# ---------------------------------------------------------------------------------------
# quantities and verdicts (from the numbers only)
# ---------------------------------------------------------------------------------------

#: quantity key -> (label, unit, better: "low" or "high", getter(record) -> value or None)
QUANTITIES: dict[str, tuple[str, str, str, Any]] = {}


def _q(key, label, unit, better, getter):
    QUANTITIES[key] = (label, unit, better, getter)


def _get(rec, *path):
    v: Any = rec
    for p in path:
        if not isinstance(v, dict) or p not in v:
            return None
        v = v[p]
    return v


def _speed_error(rec: dict | None) -> Any:
    """The speed error against the scenario's reference: ``max_abs_V_minus_V_r`` of a
    design with a reference governor, else ``max_abs_z_V`` (its V_d is the reference)."""
    if not isinstance(rec, dict):
        return None
    v = rec.get("max_abs_V_minus_V_r")
    return rec.get("max_abs_z_V") if v is None else v


def _unstable_points(rec: dict) -> int | None:
    """Trimmable grid points whose closed loop is unstable (None: margins not computed)."""
    counts = _get(rec, "margins", "status_counts")
    if not isinstance(counts, dict):
        return None
    return int(counts.get("unstable", 0))


for _c in CASES:
    _q(f"survived_{_c}", f"survives scenario 1, case {_c}", "", "high",
       lambda r, c=_c: _get(r, "tracking", c, "survived"))  # fmt: skip
    _q(f"max_abs_z_V_{_c}", f"max |z_V|, case {_c}", "ft/s", "low",
       lambda r, c=_c: _num(_get(r, "tracking", c, "max_abs_z_V")))  # fmt: skip
    _q(f"max_abs_V_minus_V_r_{_c}",
       f"max |V - V_r| against the scenario's reference (|z_V| without a governor), case {_c}",
       "ft/s", "low", lambda r, c=_c: _num(_speed_error(_get(r, "tracking", c))))  # fmt: skip
    _q(f"max_abs_z_h_{_c}", f"max |z_h|, case {_c}", "ft", "low",
       lambda r, c=_c: _num(_get(r, "tracking", c, "max_abs_z_h")))  # fmt: skip
    _q(f"phi_saturation_{_c}", f"phi saturated, case {_c}", "s", "low",
       lambda r, c=_c: _num(_get(r, "tracking", c, "phi_saturation_s")))  # fmt: skip
_q("unstable_points", "trimmable envelope points where the closed loop is unstable "
   "(the margin minima are over the stable ones)", "", "low",
   lambda r: _unstable_points(r))  # fmt: skip
for _l in LOOPS:
    _q(f"disk_alpha_{_l}", f"envelope-minimum disk margin alpha, loop {_l}", "", "high",
       lambda r, lp=_l: _num(_get(r, "margins", "loops", lp, "disk_alpha")))  # fmt: skip
for _l in LOOPS[:2]:
    _q(f"delay_margin_{_l}", f"envelope-minimum delay margin, loop {_l}", "s", "high",
       lambda r, lp=_l: _num(_get(r, "margins", "loops", lp, "delay_margin_s")))  # fmt: skip
_q("certified_eps", "certified decay rate eps at the nominal trim", "1/s", "high",
   lambda r: _num(_get(r, "certificate", "eps")))  # fmt: skip
_q("mc_departed_fraction", "Monte Carlo departure fraction (case I)", "", "low",
   lambda r: _num(_get(r, "montecarlo", "departed_fraction")))  # fmt: skip
_q("worst_case_disk_alpha", "worst-case multiloop disk margin found (case I size)", "", "high",
   lambda r: _num(_get(r, "worst_case", "multiloop_disk_alpha")))  # fmt: skip


def quantity_values(doc: dict[str, Any], key: str) -> dict[str, Any]:
    """``design label -> value`` of one quantity (None where not computed).

    Parameters
    ----------
    doc : dict
        The comparison (:func:`compare_designs`).
    key : str
        A key of :data:`QUANTITIES`.
    """
    getter = QUANTITIES[key][3]
    return {label: getter(rec) for label, rec in doc["designs"].items()}


def comparison_verdicts(doc: dict[str, Any]) -> dict[str, str]:
    """One sentence per quantity, written from the numbers: the best and worst design
    (ties named together), and the designs for which it could not be computed.

    Parameters
    ----------
    doc : dict
        The comparison (:func:`compare_designs`; ``designs`` is read).
    """
    out = {}
    for key, (label, unit, better, _g) in QUANTITIES.items():
        vals = quantity_values(doc, key)
        departed = []
        case = key.rsplit("_", 1)[-1]
        if key.startswith(("max_abs_", "phi_saturation_")):  # only runs that survived
            alive = quantity_values(doc, f"survived_{case}")
            departed = [k for k, v in alive.items() if v is False]
        known = {
            k: v for k, v in vals.items() if v is not None and not _nan(v) and k not in departed
        }
        missing = [k for k in vals if k not in known and k not in departed]
        tail = f"; not computed for {', '.join(missing)}" if missing else ""
        if departed:
            tail += (
                f"; {', '.join(departed)} departed (its maxima up to the departure describe "
                "the divergence, not ranked)"
            )
        if not known:
            out[key] = f"{label}: not computed for any design" + (
                "; " + tail.split("; ", 2)[-1] if departed else ""
            )
            continue
        if isinstance(next(iter(known.values())), bool):
            yes = [k for k, v in known.items() if v]
            no = [k for k, v in known.items() if not v]
            out[key] = (
                f"{label}: yes for {', '.join(yes) or 'none'}; no for {', '.join(no) or 'none'}"
                + tail
            )
            continue
        hi = max(known.values())
        lo = min(known.values())
        best_v, worst_v = (lo, hi) if better == "low" else (hi, lo)
        best = [k for k, v in known.items() if v == best_v]
        worst = [k for k, v in known.items() if v == worst_v]
        u = f" {unit}" if unit else ""
        if len(known) == 1:
            ((name, value),) = known.items()
            out[key] = f"{label}: only {name} to compare ({_fmt(value)}{u}){tail}"
        elif best_v == worst_v:
            out[key] = f"{label}: {_fmt(best_v)}{u} for every design{tail}"
        else:
            out[key] = (
                f"{label}: best {', '.join(best)} ({_fmt(best_v)}{u}), worst "
                f"{', '.join(worst)} ({_fmt(worst_v)}{u}){tail}"
            )
    return out


def _nan(v: Any) -> bool:
    return isinstance(v, float) and math.isnan(v)


def _fmt(v: float) -> str:
    return "inf" if v == math.inf else f"{v:.4g}"
