"""The claims table of SPEC 6: the paper's claims C1-C12 against this package's runs.

The claims, their paper values and the thresholds of the verdicts are data
(``fahv_analysis/paper/claims.toml``, :func:`load_claims`). Inputs of the table:

- the metrics of the scenario runs
  (:func:`fahv_analysis.simulation.metrics.scenario_metrics`), keyed
  ``(scenario, case, design, gains)``;
- for C3/C4, the closed-loop equilibrium at the Table-2 trim (no integral action in the
  FPA and alpha steps, SPEC 6; :func:`fahv_analysis.studies.scenario_batch.equilibrium_offsets`);
- for C1/C2/C6, the feasibility of the reference for the perturbed plant
  (:mod:`fahv_analysis.studies.feasibility`, SPEC 7.7), keyed ``(scenario, case)``: computed
  along the reference, not along a run.

For every claim and gain set the table gives our value, a verdict and the physical reason
for a difference. A run that diverged is explained by its departure (time, variable,
value when it left Table 1); no value or reason uses a number computed after a departure.
Verdicts:

``reproduced``
    our value satisfies the paper's statement;
``partly reproduced (...)``
    some of the cases the claim covers do (listed);
``not reproduced``
    it does not (the ``reason`` column says why, with numbers);
``not evaluated``
    a run it needs is missing.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

RunKey = tuple[int, str, str, str]  # scenario, case, design, gains
FeasibilityKey = tuple[int, str]  # scenario, case
CASES = ("I", "II")

#: keys each claim of claims.toml may carry besides statement and paper
_ALLOWED = {
    "C1": {"limit", "unit"},
    "C2": {"limit", "unit"},
    "C3": {"limit", "unit"},
    "C4": {"limit", "unit"},
    "C5": set(),
    "C6": {"time_I", "time_II", "unit", "relative_tolerance"},
    "C7": {"time_limit", "unit"},
    "C8": set(),
    "C9": {"h_gain", "h_relative_tolerance", "V_gain", "V_relative_tolerance", "unit"},
    "C10": set(),
    "C11": set(),
    "C12": set(),
}


@dataclass(frozen=True)
class ClaimSpec:
    """One claim of ``claims.toml``: its text and the numbers of its verdict."""

    claim: str
    statement: str
    paper: str
    values: Mapping[str, Any] = field(default_factory=dict)

    def number(self, key: str) -> float:
        """A numeric threshold of the claim."""
        return float(self.values[key])


def claims_file() -> Path:
    """The shipped claims file."""
    return Path(str(resources.files("fahv_analysis.paper").joinpath("claims.toml")))


def load_claims(path: str | Path | None = None) -> dict[str, ClaimSpec]:
    """Read and validate the claims file (C1-C12, in order).

    Raises
    ------
    ValueError
        Naming the file, the claim and the key that is missing, unknown or not a number.
    """
    path = claims_file() if path is None else Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ValueError(f"{path}: cannot read the claims: {exc}") from exc
    table = data.get("claim")
    if not isinstance(table, dict):
        raise ValueError(f"{path}: claim: missing section")
    missing = [c for c in _ALLOWED if c not in table]
    unknown = [c for c in table if c not in _ALLOWED]
    if missing or unknown:
        raise ValueError(f"{path}: claim: missing {missing}, unknown {unknown}")
    out = {}
    for name in _ALLOWED:
        entry = table[name]
        for key in ("statement", "paper"):
            if not isinstance(entry.get(key), str) or not entry[key]:
                raise ValueError(f"{path}: claim.{name}.{key}: expected a non-empty string")
        extra = {k: v for k, v in entry.items() if k not in ("statement", "paper")}
        for k, v in extra.items():
            if k not in _ALLOWED[name]:
                raise ValueError(f"{path}: claim.{name}.{k}: unknown key")
            if k != "unit" and (isinstance(v, bool) or not isinstance(v, int | float)):
                raise ValueError(f"{path}: claim.{name}.{k}: expected a number, got {v!r}")
        need = _ALLOWED[name] - {"unit"} - set(extra)
        if need:
            raise ValueError(f"{path}: claim.{name}: missing {sorted(need)}")
        out[name] = ClaimSpec(name, entry["statement"], entry["paper"], extra)
    return out


#: (claim, statement, paper value) of every claim, in order
CLAIMS: tuple[tuple[str, str, str], ...] = tuple(
    (c.claim, c.statement, c.paper) for c in load_claims().values()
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

    def missing(self, g: str, what: str = "run missing") -> None:
        """Mark the claim not evaluated for gain set ``g``.

        Parameters
        ----------
        g : str
            The gain set.
        what : str
            Why it was not evaluated.
        """
        self.ours[g], self.verdict[g], self.reason[g] = "n/a", "not evaluated", what


def _fmt(v: float | None, unit: str = "", digits: int = 3) -> str:
    if v is None:
        return "n/a"
    return f"{v:.{digits}g}{(' ' + unit) if unit else ''}"


def _departed(m: dict) -> bool:
    return m["status"] != "ok"


def _departure_time(m: dict) -> float | None:
    if not _departed(m):
        return None
    pre = m.get("before_departure")
    if pre and pre.get("until_s") is not None:
        return float(pre["until_s"])
    box = m["divergence"]["left_admissible_box"]
    return float(box["time_s"]) if box else None


def _departure_text(m: dict) -> str:
    """How a diverged run departs: when and which state left Table 1 (its value there)."""
    box = m["divergence"]["left_admissible_box"]
    if box:
        lo, hi = box.get("range", (None, None))
        rng = f" [{lo:g}, {hi:g}]" if lo is not None else ""
        return (
            f"departed at t = {box['time_s']:.2f} s ({box['variable']} = {box['value']:.4g} "
            f"left Table 1{rng})"
        )
    return m["message"] or "diverged"


def _departed_ours(m: dict, key: str | None = None, unit: str = "") -> str:
    t = _departure_time(m)
    head = f"departed at {t:.2f} s" if t is not None else "departed"
    pre = m.get("before_departure") or {}
    if key and key in pre:
        return f"{head} (before: {_fmt(pre[key], unit)})"
    return head


def _verdict(per: dict[str, bool]) -> str:
    """``reproduced`` when every case satisfies the claim, ``partly reproduced (...)``
    when some do, ``not reproduced`` otherwise."""
    good = [k for k, v in per.items() if v]
    if len(good) == len(per):
        return "reproduced"
    if good:
        return f"partly reproduced ({', '.join(good)})"
    return "not reproduced"


def _velocity_feasibility_text(f: dict | None, case: str, limit: float) -> str:
    """C1/C2: what the reference asks of the perturbed vehicle (SPEC 7.7), and whether any
    controller can keep the velocity error below ``limit`` [ft/s]."""
    if f is None:
        return ""
    head = f"along the reference (SPEC 7.7, independent of the run), case {case}: "
    if f["flyable"] is None:
        return head + f["verdict"]
    if not f["pitch_balance_everywhere"]:
        return head + f["verdict"] + "; no controller can track it"
    pk = f["peak_deficit"]
    if pk is None:
        return head + (
            "admissible inputs and attitude exist at every t, so the velocity error is the "
            "controller's"
        )
    err = f["max_velocity_error_ftps"]
    text = head + (
        f"phi_max cannot give V_d' from t = {f['first_infeasible_time_s']:.1f} s (deficit up "
        f"to {pk['deficit_ftps2']:.2f} ft/s^2 at t = {pk['time_s']:.1f} s: V_d' = "
        f"{pk['demanded_ftps2']:.2f}, best achievable {pk['achievable_ftps2']:.2f} ft/s^2); the "
        f"best controller's velocity error reaches {err:.1f} ft/s at t = "
        f"{f['max_velocity_lag_time_s']:.1f} s"
    )
    text += _best_controller_text(f)
    if err > limit:
        return text + f", so no controller keeps it below {limit:g} ft/s"
    return text + f", within {limit:g} ft/s: a controller could meet the claim"


def _best_controller_text(f: dict) -> str:
    """The best controller that tracks h_d at its own speed (a larger lag than the first
    order's; where it is stuck no controller keeping h on h_d flies the reference)."""
    b = f.get("best_controller_tracking_h")
    if not b:
        return ""
    if b["stuck"]:
        st = b["stuck"]
        return (
            f" (a lower bound: tracking h_d at its own speed the best controller lags up to "
            f"{b['max_lag_ftps']:.0f} ft/s and is stuck at t = {st['time_s']:.1f} s, V = "
            f"{st['V_ftps']:.0f} ft/s, h = {st['h_ft']:.0f} ft: {st['status']})"
        )
    return (
        f" (a lower bound: tracking h_d at its own speed the best controller lags up to "
        f"{b['max_lag_ftps']:.0f} ft/s at t = {b['max_lag_time_s']:.1f} s)"
    )


def _recovery_text(f: dict | None, case: str) -> str:
    """C6: the earliest time any controller can leave phi_max (the best controller's
    velocity lag is recovered)."""
    if f is None:
        return ""
    head = f"case {case}: along the reference (SPEC 7.7) "
    if f["flyable"] is None or not f["pitch_balance_everywhere"]:
        return head + f["verdict"]
    if f["peak_deficit"] is None:
        return head + "phi_max is never needed"
    t_back = f["lag_recovered_at_s"]
    if t_back is None:
        return head + (
            f"the velocity lag of the best controller ({f['max_velocity_error_ftps']:.0f} ft/s "
            f"at its peak) is not recovered within the {f['t_end_s']:.0f}-s reference: no "
            "controller can leave phi_max before its end"
        )
    return head + (
        f"phi_max cannot give V_d' from t = {f['first_infeasible_time_s']:.1f} s and the best "
        f"controller's velocity lag ({f['max_velocity_error_ftps']:.0f} ft/s at its peak) is "
        f"recovered at t = {t_back:.1f} s: no controller can leave phi_max earlier"
    )


def _equilibrium_text(off: Mapping[str, Any], what: str) -> str:
    """C3/C4: the steady offsets of the closed-loop equilibrium, with the exact relation
    S_gamma = -(alpha* - S_alpha)/K_gamma and K_gamma from the gains."""
    rel = (
        f"S_gamma = -(alpha* - S_alpha)/K_gamma = {off['S_gamma']:.4e} rad (alpha* = "
        f"{off['alpha']:.4f} rad, S_alpha = {off['S_alpha']:.3e} rad: the alpha step has no "
        "integral action either; K_gamma = k_gamma + 1/(2 a_gamma^2) + a_gamma^2/2 + "
        f"a_gamma^2/2 phi_hat |xi_gamma|^2 = {off['K_gamma']:.4f} from the gains with the "
        f"equilibrium's phi_hat = {off['varphi_hat']:.4g}, |xi_gamma|^2 = "
        f"{off['xi_gamma_sq']:.4g}; K_gamma k_h = {off['K_gamma_k_h']:.5g}, "
        f"{off['K_gamma_plain_k_h']:.5g} without the MLP term)"
    )
    head = "no integral action in the FPA step: at the Table-2 trim the closed-loop equilibrium"
    if what == "z_h":
        return f"{head} itself has z_h = V S_gamma / k_h = {off['z_h']:.2f} ft with {rel}"
    return f"{head} itself has {rel}"


def _s1_value_claim(
    r: ClaimRow,
    g: str,
    spec: ClaimSpec,
    case: str,
    m: dict | None,
    feas: dict | None,
) -> None:
    """C1/C2: max |z_V| of scenario 1, one case."""
    if m is None:
        r.missing(g)
        return
    limit = spec.number("limit")
    unit = spec.values.get("unit", "")
    if _departed(m):
        r.ours[g] = _departed_ours(m, "max_abs_z_V", unit)
        r.verdict[g] = "not reproduced"
        parts = [f"case {case} {_departure_text(m)}"]
    elif m.get("max_abs_V_minus_V_r") is not None:
        # a reference governor: judged against the scenario's reference V_r, not against
        # the governed V_d the controller tracks (that would hide the governor's lag)
        v = m["max_abs_V_minus_V_r"]
        r.ours[g] = f"{_fmt(v, unit)} against V_r"
        ok = v < limit
        r.verdict[g] = "reproduced" if ok else "not reproduced"
        parts = [
            f"case {case}: max |V - V_r| = {v:.4g} ft/s against the scenario's reference "
            f"(max |z_V| = {m['max_abs_z_V']:.4g} ft/s against the governed V_d)"
        ]
    else:
        v = m["max_abs_z_V"]
        r.ours[g] = _fmt(v, unit)
        ok = v < limit
        r.verdict[g] = "reproduced" if ok else "not reproduced"
        parts = [] if ok else [f"case {case}: max |z_V| = {v:.4g} ft/s"]
    if r.verdict[g] != "reproduced":
        text = _velocity_feasibility_text(feas, case, limit)
        if text:
            parts.append(text)
        if not _departed(m) and feas and feas.get("flyable") is not None:
            best = feas["max_velocity_error_ftps"]
            run_v = v  # the run's error as judged above
            parts.append(
                f"the run's {run_v:.4g} ft/s is {run_v - best:.4g} ft/s above the best controller's"
                if run_v >= best
                else f"the run's {run_v:.4g} ft/s is below the first-order estimate "
                f"of the best controller's {best:.4g} ft/s (a_max is evaluated along the "
                "reference, not along the lagging trajectory)"
            )
    r.reason[g] = "; ".join(parts)


def _bounds_claim(
    r: ClaimRow,
    g: str,
    spec: ClaimSpec,
    key: str,
    runs: dict[str, dict | None],
    off: Mapping[str, Any] | None,
) -> None:
    """C3/C4: max |z_h| or max |S_gamma| of scenario 1, both cases."""
    if any(runs[c] is None for c in CASES):
        r.missing(g)
        return
    limit = spec.number("limit")
    unit = spec.values.get("unit", "")
    parts, per, text = [], {}, []
    for c in CASES:
        m = runs[c]
        if _departed(m):
            parts.append(f"{c}: {_departed_ours(m, key, unit)}")
            per[f"case {c}"] = False
            text.append(f"case {c} {_departure_text(m)}")
        else:
            v, after = m[key], m[key + "_after_10s"]
            parts.append(f"{c}: {_fmt(v, unit)} (after 10 s: {_fmt(after, unit)})")
            per[f"case {c}"] = v < limit
    r.ours[g] = "; ".join(parts)
    r.verdict[g] = _verdict(per)
    if not all(per.values()) and off:
        text.insert(0, _equilibrium_text(off, "z_h" if key == "max_abs_z_h" else "S_gamma"))
    r.reason[g] = "; ".join(text) if not all(per.values()) else ""


def _only_phi_saturates(r: ClaimRow, runs: dict[str, dict | None], g: str) -> None:
    """C5 / C10: phi saturates and delta_e stays within its limits, per case."""
    if any(runs[c] is None for c in CASES):
        r.missing(g)
        return
    parts, per, reasons = [], {}, []
    for c in CASES:
        m = runs[c]
        if _departed(m):
            parts.append(f"{c}: {_departed_ours(m)}")
            per[f"case {c}"] = False
            reasons.append(f"case {c} {_departure_text(m)}")
            continue
        sp, sd = m["saturation"]["phi"], m["saturation"]["delta_e"]
        parts.append(
            f"{c}: phi sat {sp['total_time_s']:.1f} s, delta_e sat {sd['total_time_s']:.2f} s"
        )
        per[f"case {c}"] = sp["saturates"] and not sd["saturates"]
        if sd["saturates"]:
            first = sd["intervals"][0]
            reasons.append(
                f"case {c}: delta_e saturates ({len(sd['intervals'])} interval(s), "
                f"first {first[0]:.2f}-{first[1]:.2f} s)"
            )
        if not sp["saturates"]:
            reasons.append(f"case {c}: phi never saturates")
    r.ours[g] = "; ".join(parts)
    r.verdict[g] = _verdict(per)
    r.reason[g] = "; ".join(reasons)


def _c6(r, g, spec, s1, feas) -> None:
    if any(s1[c] is None for c in CASES):
        r.missing(g)
        return
    tol = spec.number("relative_tolerance")
    parts, per, reasons = [], {}, []
    for c in CASES:
        m = s1[c]
        paper = spec.number(f"time_{c}")
        if _departed(m):
            parts.append(f"{c}: {_departed_ours(m)}")
            per[f"case {c}"] = False
            reasons.append(f"case {c} {_departure_text(m)}")
            continue
        t_back = m["saturation"]["phi"]["returns_to_linear_at_s"]
        parts.append(f"{c}: {_fmt(t_back, 's')}")
        per[f"case {c}"] = t_back is not None and abs(t_back - paper) <= tol * paper
    r.ours[g] = ", ".join(parts)
    r.verdict[g] = _verdict(per)
    if not all(per.values()):
        for c in CASES:
            text = _recovery_text(feas.get((1, c)), c)
            if text:
                reasons.append(text)
    r.reason[g] = "; ".join(reasons) if not all(per.values()) else ""


def _c7(r, g, spec, s1) -> None:
    if any(s1[c] is None for c in CASES):
        r.missing(g)
        return
    limit = spec.number("time_limit")
    parts, per, reasons = [], {}, []
    for c in CASES:
        m = s1[c]
        if _departed(m):
            parts.append(f"{c}: {_departed_ours(m)}")
            per[f"case {c}"] = False
            reasons.append(f"case {c} {_departure_text(m)}")
            continue
        tv, th = m["time_to_reach_V_s"], m["time_to_reach_h_s"]
        parts.append(f"{c}: V in {_fmt(tv, 's')}, h in {_fmt(th, 's')}")
        per[f"case {c}"] = tv is not None and th is not None and tv <= limit and th <= limit
        if tv is None:
            reasons.append(f"case {c}: V = {m['final']['V']:.0f} ft/s at {m['t_end_s']:.0f} s")
        if th is None:
            reasons.append(f"case {c}: h = {m['final']['h']:.0f} ft at {m['t_end_s']:.0f} s")
    r.ours[g] = "; ".join(parts)
    r.verdict[g] = _verdict(per)
    r.reason[g] = "; ".join(reasons)


def _c8(r, g, s1, s2, s3, s4, plugin: bool = False) -> None:
    """C8: the unconstrained design of S2/S4 diverges *while* the constrained one of S1/S3
    does not; the contrast is reproduced only where both halves hold. A plug-in design
    (``plugin``) runs scenarios 2 and 4 itself (it has no unconstrained variant), and
    erratum E1, about the paper's auxiliary systems, does not concern it."""
    pairs = [(2, 1, s2, s1), (4, 3, s4, s3)]
    if any(d[c] is None for _, _, a, b in pairs for d in (a, b) for c in CASES):
        r.missing(g, "runs missing")
        return

    def state(m):
        return _departed_ours(m) if _departed(m) else "bounded"

    ours, per, both, neither, same_t = [], {}, [], [], []
    for su, sc, du, dc in pairs:
        for c in CASES:
            mu, mc = du[c], dc[c]
            ours.append(f"S{su}/{c}: {state(mu)}, S{sc}/{c}: {state(mc)}")
            per[f"S{su} vs S{sc}, case {c}"] = _departed(mu) and not _departed(mc)
            if _departed(mu) and _departed(mc):
                both.append(f"S{sc}/{c}")
                tu, tc = _departure_time(mu), _departure_time(mc)
                if tu is not None and tc is not None:
                    same_t.append(abs(tu - tc))
            elif not _departed(mu):
                neither.append(f"S{su}/{c}")
    r.ours[g] = "; ".join(ours)
    r.verdict[g] = _verdict(per)
    reasons = []
    if plugin:
        if both:
            reasons.append(f"the design departs in S1/S3 as well ({', '.join(both)})")
        if neither:
            reasons.append(
                f"the design stays bounded in {', '.join(neither)} (a plug-in design runs "
                "scenarios 2 and 4 itself: it has no unconstrained variant)"
            )
        r.reason[g] = "; ".join(reasons)
        return
    if both:
        reasons.append(
            f"the constrained design departs as well ({', '.join(both)}), so the contrast "
            "the claim states is not reproduced"
        )
    if neither:
        reasons.append(f"the unconstrained design stays bounded in {', '.join(neither)}")
    if reasons:
        e1 = (
            "erratum E1: the printed auxiliary systems cannot act (|sigma| <= psi), so the "
            "constrained design behaves like the unconstrained one"
        )
        if same_t:
            e1 += (
                " (identical departure times)"
                if max(same_t) == 0.0
                else f" (departure times differ by at most {max(same_t):.3g} s)"
            )
        reasons.append(e1)
    r.reason[g] = "; ".join(reasons)


def _c9(r, g, spec, s3, v_end: float | None) -> None:
    if any(s3[c] is None for c in CASES):
        r.missing(g)
        return
    dh, dh_tol = spec.number("h_gain"), spec.number("h_relative_tolerance")
    dv, dv_tol = spec.number("V_gain"), spec.number("V_relative_tolerance")
    parts, per, reasons = [], {}, []
    for c in CASES:
        m = s3[c]
        if _departed(m):
            parts.append(f"{c}: {_departed_ours(m)}")
            per[f"case {c}"] = False
            reasons.append(f"case {c} {_departure_text(m)}")
            continue
        parts.append(
            f"{c}: dh = {m['h_gain_ft']:.0f} ft, dV = {m['V_gain_ftps']:.0f} "
            f"ft/s, V_d(end) = {m['final']['V_d']:.1f} ft/s"
        )
        per[f"case {c}"] = (
            abs(m["h_gain_ft"] - dh) < dh_tol * dh and abs(m["V_gain_ftps"] - dv) < dv_tol * dv
        )
    r.ours[g] = "; ".join(parts)
    r.verdict[g] = _verdict(per)
    if v_end is not None:
        reasons.append(
            "the end speed follows from V_d = sqrt(2 qbar_c exp((h_d - h0)/hs)/rho0) alone "
            f"({v_end:.1f} ft/s at h_d = h_cmd)"
        )
    r.reason[g] = "; ".join(reasons)


def _c11(r, g, s1, s3) -> None:
    pairs = [(s1["I"], s1["II"], "S1"), (s3["I"], s3["II"], "S3")]
    if any(a is None or b is None for a, b, _ in pairs):
        r.missing(g, "runs missing")
        return
    parts, per, reasons = [], {}, []
    for a, b, name in pairs:
        if _departed(a) or _departed(b):
            parts.append(
                f"{name}: I {_departed_ours(a) if _departed(a) else 'bounded'}, "
                f"II {_departed_ours(b) if _departed(b) else 'bounded'}"
            )
            per[name] = False
            reasons.append(
                f"{name}: needs both cases to finish; "
                + "; ".join(
                    f"case {c} {_departure_text(m)}"
                    for c, m in (("I", a), ("II", b))
                    if _departed(m)
                )
            )
            continue
        za, zb = a["max_abs_z_V"], b["max_abs_z_V"]
        ta = a["saturation"]["phi"]["total_time_s"]
        tb = b["saturation"]["phi"]["total_time_s"]
        parts.append(
            f"{name}: max|z_V| I {za:.3g} vs II {zb:.3g} ft/s, phi sat I {ta:.0f} vs II {tb:.0f} s"
        )
        per[name] = za > zb and ta > tb
    r.ours[g] = "; ".join(parts)
    r.verdict[g] = _verdict(per)
    r.reason[g] = "; ".join(reasons)


def _c12(r, g, s1, s3) -> None:
    runs = {f"S{s}/{c}": d[c] for s, d in ((1, s1), (3, s3)) for c in CASES}
    if any(m is None for m in runs.values()):
        r.missing(g, "runs missing")
        return
    bounded = {k: m for k, m in runs.items() if not _departed(m)}
    per = {k: not _departed(m) for k, m in runs.items()}
    if bounded:
        peak = max(
            max(abs(m["flexible"][n]["min"]), abs(m["flexible"][n]["max"]))
            for m in bounded.values()
            for n in ("eta1", "eta2", "eta3")
        )
        ours = f"max |eta_i| = {peak:.3g} over {', '.join(bounded)}"
    else:
        ours = "every run departs"
    departed = [k for k in runs if k not in bounded]
    if departed:
        ours += "; departed: " + ", ".join(departed)
    r.ours[g] = ours
    r.verdict[g] = _verdict(per)
    r.reason[g] = (
        "; ".join(f"{k} {_departure_text(m)}" for k, m in runs.items() if _departed(m))
        + " (the flexible states follow the rigid body)"
        if departed
        else ""
    )


def claims_table(
    runs: Mapping[RunKey, dict],
    gain_sets: tuple[str, ...],
    offsets: Mapping[str, dict] | None = None,
    feasibility: Mapping[FeasibilityKey, dict] | None = None,
    constant_qbar_end_speed: float | None = None,
    claims: Mapping[str, ClaimSpec] | None = None,
    designs: Sequence[str] = (),
) -> list[ClaimRow]:
    """Build the claims table (module docstring).

    Parameters
    ----------
    runs : mapping
        ``(scenario, case, design, gains) -> metrics``.
    gain_sets : tuple of str
        Gain sets to report (columns), e.g. ``("paper", "retuned")``.
    offsets : mapping, optional
        ``gains -> equilibrium offsets`` at the Table-2 trim
        (:func:`fahv_analysis.studies.scenario_batch.equilibrium_offsets`).
    feasibility : mapping, optional
        ``(scenario, case) -> FeasibilityResult.summary()`` of the reference for the
        case's plant (:mod:`fahv_analysis.studies.feasibility`).
    constant_qbar_end_speed : float, optional
        The constant-qbar reference's speed at h_d = h_cmd [ft/s] (C9).
    claims : mapping, optional
        The claims (default :func:`load_claims`).
    designs : sequence of str
        Plug-in designs, one column each after the gain sets: the claims judged on that
        design's runs of scenarios 1-4 (its default gains, key gains ``"paper"``; the
        claims about the paper's unconstrained design, C8, read its runs of scenarios 2
        and 4).
    """
    specs = load_claims() if claims is None else claims
    rows = [ClaimRow(c.claim, c.statement, c.paper) for c in specs.values()]
    by = {r.claim: r for r in rows}
    offsets = offsets or {}
    feas = dict(feasibility or {})
    columns = [(g, "constrained", "unconstrained", g) for g in gain_sets]
    columns += [(d, d, d, "paper") for d in designs]
    for g, constrained, unconstrained, gkey in columns:
        s1 = {c: runs.get((1, c, constrained, gkey)) for c in CASES}
        s3 = {c: runs.get((3, c, constrained, gkey)) for c in CASES}
        s2 = {c: runs.get((2, c, unconstrained, gkey)) for c in CASES}
        s4 = {c: runs.get((4, c, unconstrained, gkey)) for c in CASES}
        for claim, case in (("C1", "I"), ("C2", "II")):
            _s1_value_claim(by[claim], g, specs[claim], case, s1[case], feas.get((1, case)))
        _bounds_claim(by["C3"], g, specs["C3"], "max_abs_z_h", s1, offsets.get(g))
        _bounds_claim(by["C4"], g, specs["C4"], "max_abs_S_gamma", s1, offsets.get(g))
        _only_phi_saturates(by["C5"], s1, g)
        _c6(by["C6"], g, specs["C6"], s1, feas)
        _c7(by["C7"], g, specs["C7"], s1)
        _c8(by["C8"], g, s1, s2, s3, s4, plugin=constrained == unconstrained)
        _c9(by["C9"], g, specs["C9"], s3, constant_qbar_end_speed)
        _only_phi_saturates(by["C10"], s3, g)
        _c11(by["C11"], g, s1, s3)
        _c12(by["C12"], g, s1, s3)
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
