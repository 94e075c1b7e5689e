"""The claims table of SPEC 6: the paper's claims C1-C12 against this package's runs.

Input: the metrics of the scenario runs (:func:`fahv_analysis.metrics.scenario_metrics`),
keyed ``(scenario, case, design, gains)``; plus, for C3/C4, the closed-loop operating
point offsets at the trim (no integral action in the FPA step, SPEC 6). For every claim
and gain set the table gives our value, a verdict and the physical reason for a
difference. Verdicts:

``reproduced``
    our value satisfies the paper's statement;
``not reproduced``
    it does not (the ``reason`` column says why, with numbers);
``not evaluated``
    a run it needs is missing.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

RunKey = tuple[int, str, str, str]  # scenario, case, design, gains

CLAIMS: tuple[tuple[str, str, str], ...] = (
    ("C1", "S1 case I max abs velocity error", "< 11 ft/s"),
    ("C2", "S1 case II max abs velocity error", "< 2.5 ft/s"),
    ("C3", "S1 max abs altitude error, both cases", "< 1.5 ft"),
    ("C4", "S1 max abs FPA error, both cases", "< 4e-4 rad"),
    ("C5", "S1 phi saturates, delta_e stays within limits", "yes / yes"),
    ("C6", "S1 phi leaves saturation after", "~53 s (I), ~63 s (II)"),
    ("C7", "S1 V reaches 10 600 ft/s and h 98 500 ft", "in ~200 s"),
    ("C8", "S2, S4 diverge once inputs saturate", "unstable"),
    ("C9", "S3 climb 13 500 ft, V gains ~2916 ft/s to ~10 762 ft/s", "in ~295 s"),
    ("C10", "S3 only phi saturates", "yes"),
    ("C11", "larger uncertainty -> larger max velocity error and longer saturation", "yes"),
    ("C12", "flexible states converge / stay bounded", "yes"),
)


@dataclass
class ClaimRow:
    """One row of the claims table."""

    claim: str
    statement: str
    paper: str
    ours: dict[str, str] = field(default_factory=dict)
    verdict: dict[str, str] = field(default_factory=dict)
    reason: dict[str, str] = field(default_factory=dict)


def _get(runs: Mapping[RunKey, dict], key: RunKey) -> dict | None:
    return runs.get(key)


def _fmt(v: float | None, unit: str = "", digits: int = 3) -> str:
    if v is None:
        return "n/a"
    return f"{v:.{digits}g}{(' ' + unit) if unit else ''}"


def _diverged(m: dict) -> bool:
    return m["status"] != "ok"


def _div_text(m: dict) -> str:
    box = m["divergence"]["left_admissible_box"]
    extra = ""
    if box:
        extra = (
            f"; left Table 1 at t = {box['time_s']:.1f} s ({box['variable']} = {box['value']:.4g})"
        )
    return f"{m['message'] or 'diverged'}{extra}"


def _verdict(per: dict[str, bool]) -> str:
    """``reproduced`` when every case satisfies the claim, ``partly reproduced (...)``
    when some do, ``not reproduced`` otherwise."""
    good = [k for k, v in per.items() if v]
    if len(good) == len(per):
        return "reproduced"
    if good:
        return f"partly reproduced ({', '.join(good)})"
    return "not reproduced"


def _feasibility_text(m: dict) -> str:
    f = m["feasibility"]
    return (
        f"the reference asks up to {f['reference_peak_acceleration_ftps2']:.1f} ft/s^2 "
        f"(t = {f['reference_peak_time_s']:.0f} s) while phi_max gives "
        f"{f['available_acceleration_at_peak_ftps2']:.1f} ft/s^2 there (deficit up to "
        f"{f['max_deficit_ftps2']:.1f} ft/s^2 for {f['time_with_deficit_s']:.0f} s): "
        "no controller can track V_d while phi saturates"
    )


def _only_phi_saturates(r: ClaimRow, runs: dict[str, dict | None], g: str) -> None:
    """C5 / C10: phi saturates and delta_e stays within its limits, per case."""
    if any(runs[c] is None for c in ("I", "II")):
        r.ours[g], r.verdict[g], r.reason[g] = "n/a", "not evaluated", "run missing"
        return
    parts, per, reasons = [], {}, []
    for c in ("I", "II"):
        m = runs[c]
        sp, sd = m["saturation"]["phi"], m["saturation"]["delta_e"]
        parts.append(
            f"{c}: phi sat {sp['total_time_s']:.1f} s, delta_e sat {sd['total_time_s']:.2f} s"
        )
        per[f"case {c}"] = sp["saturates"] and not sd["saturates"] and not _diverged(m)
        if sd["saturates"]:
            first = sd["intervals"][0]
            reasons.append(
                f"case {c}: delta_e saturates ({len(sd['intervals'])} interval(s), "
                f"first {first[0]:.2f}-{first[1]:.2f} s)"
            )
        if _diverged(m):
            reasons.append(f"case {c} diverged: {_div_text(m)}")
    r.ours[g] = "; ".join(parts)
    r.verdict[g] = _verdict(per)
    r.reason[g] = "; ".join(reasons)


def claims_table(
    runs: Mapping[RunKey, dict],
    gain_sets: tuple[str, ...],
    offsets: Mapping[str, dict] | None = None,
) -> list[ClaimRow]:
    """Build the claims table (module docstring).

    Parameters
    ----------
    runs : mapping
        ``(scenario, case, design, gains) -> metrics``.
    gain_sets : tuple of str
        Gain sets to report (columns), e.g. ``("paper", "retuned")``.
    offsets : mapping, optional
        ``gains -> {"z_h": ..., "S_gamma": ..., "alpha": ..., "K_gamma_k_h": ...}``: the
        steady offsets of the closed-loop equilibrium at the Table-2 trim.
    """
    rows = [ClaimRow(c, s, p) for c, s, p in CLAIMS]
    by = {r.claim: r for r in rows}
    offsets = offsets or {}
    for g in gain_sets:
        s1 = {c: _get(runs, (1, c, "constrained", g)) for c in ("I", "II")}
        s3 = {c: _get(runs, (3, c, "constrained", g)) for c in ("I", "II")}
        s2 = {c: _get(runs, (2, c, "unconstrained", g)) for c in ("I", "II")}
        s4 = {c: _get(runs, (4, c, "unconstrained", g)) for c in ("I", "II")}
        # C1, C2
        for claim, case, limit in (("C1", "I", 11.0), ("C2", "II", 2.5)):
            r, m = by[claim], s1[case]
            if m is None:
                r.ours[g], r.verdict[g], r.reason[g] = "n/a", "not evaluated", "run missing"
                continue
            v = m["max_abs_z_V"]
            r.ours[g] = _fmt(v, "ft/s") + (" (diverged)" if _diverged(m) else "")
            ok = (v < limit) and not _diverged(m)
            r.verdict[g] = "reproduced" if ok else "not reproduced"
            reasons = []
            if _diverged(m):
                reasons.append(_div_text(m))
            if not m["feasibility"]["feasible"]:
                reasons.append(_feasibility_text(m))
            r.reason[g] = "; ".join(reasons) if reasons and not ok else ""
        # C3, C4
        for claim, key, limit, unit in (
            ("C3", "max_abs_z_h", 1.5, "ft"),
            ("C4", "max_abs_S_gamma", 4e-4, "rad"),
        ):
            r = by[claim]
            ms = [s1[c] for c in ("I", "II")]
            if any(m is None for m in ms):
                r.ours[g], r.verdict[g], r.reason[g] = "n/a", "not evaluated", "run missing"
                continue
            vals = [m[key] for m in ms]
            after = [m[key + "_after_10s"] for m in ms]
            r.ours[g] = (
                f"I: {_fmt(vals[0], unit)}, II: {_fmt(vals[1], unit)} "
                f"(after 10 s: {_fmt(after[0], unit)}, {_fmt(after[1], unit)})"
            )
            per = {
                f"case {c}": v < limit and not _diverged(m)
                for c, v, m in zip(("I", "II"), vals, ms, strict=True)
            }
            ok = all(per.values())
            r.verdict[g] = _verdict(per)
            off = offsets.get(g)
            if not ok:
                text = []
                if off:
                    if claim == "C3":
                        text.append(
                            f"no integral action in the FPA step: at the Table-2 trim the "
                            f"closed-loop equilibrium itself has z_h = {off['z_h']:.1f} ft "
                            f"(= V S_gamma / k_h, S_gamma = -alpha*/K_gamma with alpha* = "
                            f"{off['alpha']:.4f} rad, K_gamma k_h = {off['K_gamma_k_h']:.3g})"
                        )
                    else:
                        text.append(
                            f"no integral action in the FPA step: the equilibrium has "
                            f"S_gamma = {off['S_gamma']:.2e} rad = -alpha*/K_gamma"
                        )
                for c, m in zip(("I", "II"), ms, strict=True):
                    if _diverged(m):
                        text.append(f"case {c} diverged: {_div_text(m)}")
                r.reason[g] = "; ".join(text)
        # C5
        _only_phi_saturates(by["C5"], s1, g)
        # C6
        r = by["C6"]
        if any(s1[c] is None for c in ("I", "II")):
            r.ours[g], r.verdict[g], r.reason[g] = "n/a", "not evaluated", "run missing"
        else:
            t_back = {c: s1[c]["saturation"]["phi"]["returns_to_linear_at_s"] for c in ("I", "II")}
            r.ours[g] = f"I: {_fmt(t_back['I'], 's')}, II: {_fmt(t_back['II'], 's')}"
            paper = {"I": 53.0, "II": 63.0}
            per = {
                f"case {c}": t_back[c] is not None and abs(t_back[c] - paper[c]) <= 0.25 * paper[c]
                for c in ("I", "II")
            }
            ok = all(per.values())
            r.verdict[g] = _verdict(per)
            r.reason[g] = (
                ""
                if ok
                else (
                    "the end of the phi saturation is set by the acceleration deficit of the "
                    "vehicle along the reference (" + _feasibility_text(s1["I"]) + ")"
                )
            )
        # C7
        r = by["C7"]
        if any(s1[c] is None for c in ("I", "II")):
            r.ours[g], r.verdict[g], r.reason[g] = "n/a", "not evaluated", "run missing"
        else:
            parts, per, reasons = [], {}, []
            for c in ("I", "II"):
                m = s1[c]
                tv, th = m["time_to_reach_V_s"], m["time_to_reach_h_s"]
                parts.append(f"{c}: V in {_fmt(tv, 's')}, h in {_fmt(th, 's')}")
                per[f"case {c}"] = tv is not None and th is not None and tv <= 250 and th <= 250
                if _diverged(m):
                    reasons.append(f"case {c} diverged: {_div_text(m)}")
                elif tv is None:
                    reasons.append(
                        f"case {c}: V = {m['final']['V']:.0f} ft/s at {m['t_end_s']:.0f} s"
                    )
            r.ours[g] = "; ".join(parts)
            r.verdict[g] = _verdict(per)
            r.reason[g] = "; ".join(reasons)
        # C8
        r = by["C8"]
        ms = [m for m in (*s2.values(), *s4.values()) if m is not None]
        if len(ms) < 4:
            r.ours[g], r.verdict[g], r.reason[g] = "n/a", "not evaluated", "runs missing"
        else:
            div = {f"S{s}/{c}": _diverged(m) for s, d in ((2, s2), (4, s4)) for c, m in d.items()}
            r.ours[g] = ", ".join(f"{k}: {'diverged' if v else 'stable'}" for k, v in div.items())
            ok = all(div.values())
            r.verdict[g] = _verdict(div)
            same = []
            for s_u, s_c in ((s2, s1), (s4, s3)):
                for c in ("I", "II"):
                    if s_u[c] is not None and s_c[c] is not None:
                        same.append(
                            abs(s_u[c]["max_abs_z_V"] - s_c[c]["max_abs_z_V"])
                            / max(s_c[c]["max_abs_z_V"], 1e-12)
                        )
            r.reason[g] = (
                "erratum E1: the printed auxiliary systems cannot act (|sigma| <= psi), so the "
                "constrained design behaves like the unconstrained one; largest relative "
                f"difference of max |z_V| between S1/S3 and S2/S4: {max(same):.2e}"
                if same
                else ""
            )
            if ok:
                r.reason[g] = ("both designs diverge alike (E1); " + r.reason[g]) if same else ""
        # C9
        r = by["C9"]
        if any(s3[c] is None for c in ("I", "II")):
            r.ours[g], r.verdict[g], r.reason[g] = "n/a", "not evaluated", "run missing"
        else:
            parts, per, reasons = [], {}, []
            for c in ("I", "II"):
                m = s3[c]
                parts.append(
                    f"{c}: dh = {m['h_gain_ft']:.0f} ft, dV = {m['V_gain_ftps']:.0f} "
                    f"ft/s, V_d(end) = {m['final']['V_d']:.1f} ft/s"
                )
                per[f"case {c}"] = (
                    abs(m["h_gain_ft"] - 13500) < 0.02 * 13500
                    and abs(m["V_gain_ftps"] - 2916) < 0.05 * 2916
                    and not _diverged(m)
                )
                if _diverged(m):
                    reasons.append(f"case {c} diverged: {_div_text(m)}")
            r.ours[g] = "; ".join(parts)
            r.verdict[g] = _verdict(per)
            reasons.append(
                "the end speed follows from V_d = sqrt(2 qbar_c exp((h_d - h0)/hs)"
                "/rho0) alone (10 762.1 ft/s)"
            )
            r.reason[g] = "; ".join(reasons)
        # C10
        _only_phi_saturates(by["C10"], s3, g)
        # C11
        r = by["C11"]
        pairs = [(s1["I"], s1["II"], "S1"), (s3["I"], s3["II"], "S3")]
        if any(a is None or b is None for a, b, _ in pairs):
            r.ours[g], r.verdict[g], r.reason[g] = "n/a", "not evaluated", "runs missing"
        else:
            parts, per = [], {}
            for a, b, name in pairs:
                za, zb = a["max_abs_z_V"], b["max_abs_z_V"]
                ta = a["saturation"]["phi"]["total_time_s"]
                tb = b["saturation"]["phi"]["total_time_s"]
                parts.append(
                    f"{name}: max|z_V| I {za:.3g} vs II {zb:.3g} ft/s, phi sat "
                    f"I {ta:.0f} vs II {tb:.0f} s"
                )
                per[name] = za > zb and ta > tb and not (_diverged(a) or _diverged(b))
            ok = all(per.values())
            r.ours[g] = "; ".join(parts)
            r.verdict[g] = _verdict(per)
            r.reason[g] = "" if ok else "needs both cases to finish; a diverged run ends early"
        # C12
        r = by["C12"]
        ms = [m for m in (*s1.values(), *s3.values()) if m is not None]
        if len(ms) < 4:
            r.ours[g], r.verdict[g], r.reason[g] = "n/a", "not evaluated", "runs missing"
        else:
            peak = max(
                max(abs(m["flexible"][n]["min"]), abs(m["flexible"][n]["max"]))
                for m in ms
                for n in ("eta1", "eta2", "eta3")
            )
            per = {
                f"S{s}/{c}": not _diverged(m) for s, d in ((1, s1), (3, s3)) for c, m in d.items()
            }
            bounded = all(per.values())
            r.ours[g] = f"max |eta_i| = {peak:.3g} over S1, S3 (both cases)"
            r.verdict[g] = _verdict(per)
            r.reason[g] = (
                "" if bounded else "a run diverged (the flexible states follow the rigid body)"
            )
    return rows


def claims_rows_flat(rows: list[ClaimRow]) -> list[dict[str, Any]]:
    """One flat dict per claim and gain set (for CSV)."""
    out = []
    for r in rows:
        for g in r.ours:
            out.append(
                {
                    "claim": r.claim,
                    "statement": r.statement,
                    "paper": r.paper,
                    "gains": g,
                    "ours": r.ours[g],
                    "verdict": r.verdict[g],
                    "reason": r.reason[g],
                }
            )
    return out
