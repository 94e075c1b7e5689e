"""The result of a feasibility study and its verdict (SPEC 7.7;
:mod:`fahv_analysis.studies.feasibility`): sample statuses, the per-sample arrays and the
"flyable by some controller within tolerance" verdict."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fahv_analysis.studies.feasibility.demand import ReferenceDemand

STATUSES = (
    "feasible",
    "acceleration_deficit",
    "deceleration_deficit",
    "no_balance",
    "outside_table1",
    "not_solved",
)
DEFAULT_VELOCITY_TOLERANCE = 1.0  # ft/s, SPEC 7.7 "within tolerance" (stated in verdicts)


@dataclass(frozen=True)
class FeasibilityVerdict:
    """The verdict of one reference x plant as a typed result (SPEC 7.7).

    Attributes
    ----------
    ok : bool
        Every sample was settled, so the verdict can be trusted (False: "undetermined").
    flyable : bool or None
        Flyable by some controller within tolerance; None when not ``ok``.
    reason : str
        Empty when flyable; otherwise why not (or why undetermined), with time and numbers.
    text : str
        The full sentence (:meth:`FeasibilityResult.verdict`).
    time_s : float or None
        The time the reason refers to [s] (first infeasible sample, first sample without
        balance, first unsettled sample); None when flyable everywhere.
    numbers : dict
        The numbers of the reason (peak deficit, velocity error, tolerance, ...).
    """

    ok: bool
    flyable: bool | None
    reason: str
    text: str
    time_s: float | None
    numbers: dict[str, Any]


@dataclass
class FeasibilityResult:
    """Feasibility of one reference for one plant (module docstring).

    Per-sample arrays (length ``len(t)``) and a summary. The solution arrays hold the trim
    along the reference where ``feasible``, the best achievable point otherwise (the
    least-squares point for ``no_balance``).

    Attributes
    ----------
    label : str
        Reference and plant (e.g. ``"scenario 1, case I"``).
    demand : ReferenceDemand
        The demands.
    status : ndarray of str
        One of :data:`STATUSES` per sample.
    alpha, phi, delta_e : ndarray
        Solution [rad, -, rad].
    eta : ndarray, shape (N, 3)
        Flexible displacements [-] of the solution.
    V_dot_demanded : ndarray
        V_d' [ft/s^2].
    V_dot_achievable : ndarray
        V' of the solution [ft/s^2] (= V_d' where feasible, a_max / a_min at a deficit,
        nan where no balance exists).
    a_max, a_min : ndarray
        Largest / smallest V' at the demanded gamma, gamma' within the limits [ft/s^2]
        (nan where no admissible balance exists).
    deficit : ndarray
        ``V_d' - a_max`` if positive, ``V_d' - a_min`` if negative, else 0 [ft/s^2]
        (nan where no balance exists).
    residual : ndarray
        Max-norm of the scaled residual of the equations the solution meets (all six when
        feasible, the five balance rows at a deficit, the least-squares residual when no
        balance exists).
    alpha_hold_lower, alpha_hold_upper : ndarray
        Range of alpha the elevator can hold in pitch (Q' = 0, delta_e at its limits) at
        the solution's phi [rad]; nan where not computed (feasible samples).
    optimizer : ndarray of str
        ``"newton"`` (feasible), ``"ends+slsqp"`` (deficit: exact ends, SLSQP check),
        ``"least_squares"`` (no balance) and the optimizer's message where it matters.
    optimality_gap : ndarray
        At a deficit, SLSQP's value minus the best exact end [ft/s^2] (<= ~0: the end is a
        local optimum; a positive gap means SLSQP's point was taken).
    reason : ndarray of str
        Per sample, why it is not feasible (empty when feasible).
    velocity_lag : ndarray
        Lag of the best controller (module docstring) [ft/s], >= 0.
    velocity_lead : ndarray
        The same for deceleration deficits [ft/s].
    velocity_tolerance : float
        Tolerance of the verdict [ft/s].
    plant : str
        Name / note of the plant parameter set.
    """

    label: str
    demand: ReferenceDemand
    status: np.ndarray
    alpha: np.ndarray
    phi: np.ndarray
    delta_e: np.ndarray
    eta: np.ndarray
    V_dot_demanded: np.ndarray
    V_dot_achievable: np.ndarray
    a_max: np.ndarray
    a_min: np.ndarray
    deficit: np.ndarray
    residual: np.ndarray
    alpha_hold_lower: np.ndarray
    alpha_hold_upper: np.ndarray
    optimizer: np.ndarray
    optimality_gap: np.ndarray
    reason: np.ndarray
    velocity_lag: np.ndarray
    velocity_lead: np.ndarray
    velocity_tolerance: float
    plant: str = ""
    wall_time_s: float = 0.0
    box: dict[str, list[float]] = field(default_factory=dict)

    # ---- per-sample views ----
    @property
    def t(self) -> np.ndarray:
        """Sample times [s]."""
        return self.demand.t

    @property
    def feasible(self) -> np.ndarray:
        """Boolean mask of feasible samples."""
        return self.status == "feasible"

    @property
    def ok(self) -> bool:
        """Every sample was settled (no ``not_solved``): the verdict can be trusted."""
        return not bool(np.any(self.status == "not_solved"))

    # ---- summary ----
    def intervals(self, mask: np.ndarray) -> list[tuple[float, float]]:
        """Maximal runs of consecutive samples where ``mask`` holds, as ``(t_first,
        t_last)`` [s]."""
        out = []
        k = np.flatnonzero(mask)
        if k.size == 0:
            return out
        breaks = np.flatnonzero(np.diff(k) > 1)
        starts = np.concatenate([[k[0]], k[breaks + 1]])
        ends = np.concatenate([k[breaks], [k[-1]]])
        return [(float(self.t[a]), float(self.t[b])) for a, b in zip(starts, ends, strict=True)]

    @property
    def feasible_intervals(self) -> list[tuple[float, float]]:
        """Intervals of consecutive feasible samples [s]."""
        return self.intervals(self.feasible)

    @property
    def infeasible_intervals(self) -> list[tuple[float, float]]:
        """Intervals of consecutive infeasible samples [s]."""
        return self.intervals(~self.feasible)

    @property
    def first_infeasible_time(self) -> float | None:
        """First sample time [s] that is not feasible (None: all feasible)."""
        k = np.flatnonzero(~self.feasible)
        return float(self.t[k[0]]) if k.size else None

    @property
    def pitch_balance_everywhere(self) -> bool:
        """No sample lacks the gamma'/pitch/modal balance (SPEC 7.7)."""
        return not bool(np.any(np.isin(self.status, ("no_balance", "outside_table1"))))

    @property
    def max_velocity_error(self) -> float:
        """Peak of the best controller's lag or lead [ft/s]."""
        return float(max(np.max(self.velocity_lag), np.max(self.velocity_lead)))

    @property
    def flyable(self) -> bool | None:
        """Flyable by some controller within tolerance (SPEC 7.7); None when a sample
        was not settled. A one-sample demand (:func:`point_demand`) has nothing to
        integrate: it is flyable when it is feasible."""
        if not self.ok:
            return None
        if len(self.t) == 1:  # nothing to integrate: a single demand is met or it is not
            return bool(self.feasible[0])
        return self.pitch_balance_everywhere and self.max_velocity_error <= self.velocity_tolerance

    def peak_deficit(self) -> dict[str, float] | None:
        """Largest |deficit| and where (None: no deficit)."""
        d = np.where(np.isfinite(self.deficit), np.abs(self.deficit), 0.0)
        if not np.any(d > 0):
            return None
        k = int(np.argmax(d))
        return {
            "time_s": float(self.t[k]),
            "deficit_ftps2": float(self.deficit[k]),
            "demanded_ftps2": float(self.V_dot_demanded[k]),
            "achievable_ftps2": float(self.V_dot_achievable[k]),
            "phi": float(self.phi[k]),
            "alpha_rad": float(self.alpha[k]),
            "delta_e_rad": float(self.delta_e[k]),
        }

    def lag_recovered_at(self) -> float | None:
        """First time [s] after the peak lag at which the best controller's lag is back to
        0 (the earliest time the limiting input can leave saturation); None if never
        within the reference or if there is no lag."""
        lag = self.velocity_lag
        if not np.any(lag > 0):
            return None
        k = int(np.argmax(lag))
        back = np.flatnonzero(lag[k:] <= 0.0)
        return float(self.t[k + back[0]]) if back.size else None

    def verdict(self) -> str:
        """ "flyable by some controller within tolerance (...)" or "not flyable: <reason,
        time, numbers>" (or "undetermined: ..." when a sample was not settled)."""
        tol = self.velocity_tolerance
        if not self.ok:
            k = int(np.flatnonzero(self.status == "not_solved")[0])
            return f"undetermined: at t = {self.t[k]:.1f} s {self.reason[k]}"
        bad = np.flatnonzero(np.isin(self.status, ("no_balance", "outside_table1")))
        if bad.size:
            k = int(bad[0])
            return f"not flyable: at t = {self.t[k]:.1f} s {self.reason[k]}"
        if len(self.t) == 1 and not self.feasible[0]:
            return f"not flyable: at t = {self.t[0]:.1f} s {self.reason[0]}"
        err = self.max_velocity_error
        pk = self.peak_deficit()
        if err > tol:
            first = self.first_infeasible_time
            lag_k = int(np.argmax(np.maximum(self.velocity_lag, self.velocity_lead)))
            what = "acceleration" if pk["deficit_ftps2"] > 0 else "deceleration"
            return (
                f"not flyable: from t = {first:.1f} s the vehicle cannot give the reference's "
                f"{what} (deficit up to {abs(pk['deficit_ftps2']):.2f} ft/s^2 at t = "
                f"{pk['time_s']:.1f} s: V_d' = {pk['demanded_ftps2']:.2f}, best achievable "
                f"{pk['achievable_ftps2']:.2f} ft/s^2 at phi = {pk['phi']:.3f}); the best "
                f"controller's velocity error reaches {err:.1f} ft/s at t = "
                f"{self.t[lag_k]:.1f} s (tolerance {tol:g} ft/s)"
            )
        if pk is None:
            return (
                "flyable by some controller within tolerance: admissible inputs and attitude "
                f"exist at every sample (tolerance {tol:g} ft/s)"
            )
        return (
            f"flyable by some controller within tolerance: deficits up to "
            f"{abs(pk['deficit_ftps2']):.3g} ft/s^2 integrate to a velocity error of "
            f"{err:.3g} ft/s <= {tol:g} ft/s"
        )

    def verdict_result(self) -> FeasibilityVerdict:
        """:meth:`verdict` as a :class:`FeasibilityVerdict` (``ok``, ``flyable``,
        ``reason`` and the numbers behind it)."""
        text = self.verdict()
        flyable = self.flyable
        numbers: dict[str, Any] = {
            "velocity_tolerance_ftps": self.velocity_tolerance,
            "max_velocity_error_ftps": self.max_velocity_error,
            "peak_deficit": self.peak_deficit(),
        }
        t_at: float | None = None
        if not self.ok:
            t_at = float(self.t[np.flatnonzero(self.status == "not_solved")[0]])
        elif not self.pitch_balance_everywhere:
            bad = np.isin(self.status, ("no_balance", "outside_table1"))
            t_at = float(self.t[np.flatnonzero(bad)[0]])
        elif self.first_infeasible_time is not None:
            t_at = self.first_infeasible_time
        if flyable:
            reason = ""
        else:
            reason = text.split(": ", 1)[1] if ": " in text else text
        return FeasibilityVerdict(self.ok, flyable, reason, text, t_at, numbers)

    def summary(self) -> dict[str, Any]:
        """Plain-data summary (for JSON, the claims table and the report)."""
        counts = {s: int(np.sum(self.status == s)) for s in STATUSES}
        lag_k = int(np.argmax(self.velocity_lag))
        return {
            "label": self.label,
            "plant": self.plant,
            "samples": len(self.t),
            "t_end_s": float(self.t[-1]),
            "counts": counts,
            "ok": self.ok,
            "flyable": self.flyable,
            "verdict": self.verdict(),
            "verdict_reason": self.verdict_result().reason,
            "velocity_tolerance_ftps": self.velocity_tolerance,
            "first_infeasible_time_s": self.first_infeasible_time,
            "feasible_intervals": [list(iv) for iv in self.feasible_intervals],
            "infeasible_intervals": [list(iv) for iv in self.infeasible_intervals],
            "peak_deficit": self.peak_deficit(),
            "max_velocity_error_ftps": self.max_velocity_error,
            "max_velocity_lag_ftps": float(self.velocity_lag[lag_k]),
            "max_velocity_lag_time_s": float(self.t[lag_k]),
            "lag_recovered_at_s": self.lag_recovered_at(),
            "pitch_balance_everywhere": self.pitch_balance_everywhere,
            "max_residual": float(np.nanmax(self.residual)),
            "max_optimality_gap_ftps2": float(np.nanmax(self.optimality_gap))
            if np.any(np.isfinite(self.optimality_gap))
            else None,
            "first_reason": next((str(r) for r in self.reason if r), ""),
            "box": self.box,
            "wall_time_s": self.wall_time_s,
        }

    def as_dict(self, samples: bool = False) -> dict[str, Any]:
        """:meth:`summary`, plus the per-sample :meth:`rows` when ``samples``."""
        d = self.summary()
        if samples:
            d["rows"] = self.rows()
        return d

    def rows(self) -> list[dict[str, Any]]:
        """One dict per sample (CSV/figures: demand vs best achievable)."""
        dm = self.demand
        out = []
        for k in range(len(self.t)):
            out.append(
                {
                    "t": float(dm.t[k]),
                    "V_d": float(dm.V_d[k]),
                    "h_d": float(dm.h_d[k]),
                    "gamma_d": float(dm.gamma_d[k]),
                    "gamma_d_dot": float(dm.gamma_d_dot[k]),
                    "status": str(self.status[k]),
                    "V_dot_demanded": float(self.V_dot_demanded[k]),
                    "V_dot_achievable": float(self.V_dot_achievable[k]),
                    "a_max": float(self.a_max[k]),
                    "a_min": float(self.a_min[k]),
                    "deficit": float(self.deficit[k]),
                    "alpha": float(self.alpha[k]),
                    "phi": float(self.phi[k]),
                    "delta_e": float(self.delta_e[k]),
                    "alpha_hold_lower": float(self.alpha_hold_lower[k]),
                    "alpha_hold_upper": float(self.alpha_hold_upper[k]),
                    "residual": float(self.residual[k]),
                    "velocity_lag": float(self.velocity_lag[k]),
                    "velocity_lead": float(self.velocity_lead[k]),
                    "optimizer": str(self.optimizer[k]),
                    "reason": str(self.reason[k]),
                }
            )
        return out
