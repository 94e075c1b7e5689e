"""Feasibility along a whole reference (:mod:`fahv_analysis.studies.feasibility`): every
sample's trim or deficit, the velocity lag of the best controller, and the verdict;
:func:`scenario_feasibility` for a scenario's reference and an uncertainty case."""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from fahv_analysis.model import vector as pv
from fahv_analysis.params import ParameterSet, default_parameters
from fahv_analysis.studies.feasibility.demand import (
    ReferenceDemand,
    scenario_reference,
)
from fahv_analysis.studies.feasibility.equations import (
    _BALANCE,
    _OPT_TOL,
    DEFAULT_TOL,
    UNKNOWN_NAMES,
    AdmissibleBox,
    _alpha_hold,
    _continue_failed,
    _end_slope,
    _ends,
    _envelope_violation,
    _Equations,
    _initial_guess,
    _newton,
    _slsqp_extreme,
)
from fahv_analysis.studies.feasibility.verdicts import (
    DEFAULT_VELOCITY_TOLERANCE,
    FeasibilityResult,
)


def _runs(k: np.ndarray) -> list[tuple[int, int]]:
    """First and last index of each run of consecutive integers in sorted ``k``."""
    if k.size == 0:
        return []
    cut = np.flatnonzero(np.diff(k) > 1)
    starts = np.concatenate([[k[0]], k[cut + 1]])
    ends = np.concatenate([k[cut], [k[-1]]])
    return [(int(a), int(b)) for a, b in zip(starts, ends, strict=True)]


def _hold_text(lower: float, upper: float) -> str:
    """'alpha in [a, b] rad', 'alpha <= b rad', ... for the elevator's pitch authority."""
    if np.isfinite(lower) and np.isfinite(upper):
        return f"alpha in [{lower:.4f}, {upper:.4f}] rad"
    if np.isfinite(upper):
        return f"alpha <= {upper:.4f} rad"
    if np.isfinite(lower):
        return f"alpha >= {lower:.4f} rad"
    return "no alpha (no pitch balance with delta_e at either limit)"


def _lag(t: np.ndarray, excess: np.ndarray) -> np.ndarray:
    """Lindley recursion e_{k+1} = max(0, e_k + trapezoid(excess)) [ft/s]."""
    e = np.zeros(len(t))
    x = np.where(np.isfinite(excess), excess, 0.0)
    for k in range(1, len(t)):
        e[k] = max(0.0, e[k - 1] + 0.5 * (x[k] + x[k - 1]) * (t[k] - t[k - 1]))
    return e


def reference_feasibility(
    demand: ReferenceDemand,
    plant: ParameterSet | None = None,
    *,
    velocity_tolerance: float = DEFAULT_VELOCITY_TOLERANCE,
    tol: float = DEFAULT_TOL,
    label: str = "",
    plant_label: str = "",
    optimum_checks: int = 24,
) -> FeasibilityResult:
    """Feasibility of ``demand`` for the plant ``plant`` at every sample (module
    docstring, SPEC 7.7).

    Parameters
    ----------
    demand : ReferenceDemand
        From :func:`scenario_reference`, :func:`demand_from_reference` or
        :func:`point_demand`.
    plant : ParameterSet, optional
        The (possibly perturbed) plant, e.g.
        ``perturb_parameters(params, uncertainty_case("I"))``; default the shipped set.
    velocity_tolerance : float
        Tolerance on the best controller's velocity error [ft/s] for the verdict.
    tol : float
        Tolerance on the scaled residual of the equations (module docstring).
    label : str
        Name of the result (default: the demand's label).
    plant_label : str
        Name of the plant (default: the parameter set's name).
    optimum_checks : int
        Deficit samples (spread over each deficit class, plus the peak and the ends of
        every deficit interval) at which the best end is also checked by SLSQP; samples
        whose end fails the first-order check are always checked.

    Returns
    -------
    FeasibilityResult
    """
    import time

    plant = default_parameters() if plant is None else plant
    if not (np.isfinite(velocity_tolerance) and velocity_tolerance >= 0):
        raise ValueError(f"velocity_tolerance must be finite and >= 0, got {velocity_tolerance!r}")
    if not (np.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be finite and > 0, got {tol!r}")
    t_start = time.perf_counter()
    p = pv.pack_parameters(plant)
    box = AdmissibleBox.of(plant)
    N = len(demand)
    eq = _Equations(demand, p)
    all_free = np.ones(6, dtype=bool)
    all_rows = np.arange(6)

    # 1. the trim along the reference (all samples at once, continuation on failures)
    z, norm, conv = _newton(eq, _initial_guess(plant, N), all_free, all_rows, tol)
    z, norm, conv = _continue_failed(eq, z, norm, conv, all_free, all_rows, tol)
    inside = conv & box.inside(z)

    # 2. the ends of the balance family: a_max, a_min at every sample
    start = np.where(conv[:, None], z, _initial_guess(plant, N))
    Vend, Zend, adm, res_end = _ends(eq, start, box, tol)
    Vmax = np.where(adm, Vend, -np.inf)
    Vmin = np.where(adm, Vend, np.inf)
    any_adm = np.any(adm, axis=1)
    a_max = np.where(any_adm, np.max(Vmax, axis=1), np.nan)
    a_min = np.where(any_adm, np.min(Vmin, axis=1), np.nan)
    j_max = np.argmax(Vmax, axis=1)
    j_min = np.argmin(Vmin, axis=1)
    vd = demand.V_d_dot

    status = np.full(N, "not_solved", dtype=object)
    reason = np.full(N, "", dtype=object)
    optimizer = np.full(N, "", dtype=object)
    gap = np.full(N, np.nan)
    sol = z.copy()
    residual = np.where(conv, norm, np.nan)
    achieved = np.full(N, np.nan)
    status[inside] = "feasible"
    optimizer[inside] = "newton"
    achieved[inside] = vd[inside]

    # a sample whose demand lies between a_min and a_max must have a solution on the
    # family: retry the tracking solve from the interpolation of the two ends
    between = ~inside & any_adm & (vd <= a_max) & (vd >= a_min)
    if np.any(between):
        k = np.flatnonzero(between)
        w = np.clip((vd[k] - a_min[k]) / np.maximum(a_max[k] - a_min[k], 1e-300), 0.0, 1.0)
        z0 = (1 - w[:, None]) * Zend[k, j_min[k]] + w[:, None] * Zend[k, j_max[k]]
        zz, nn, cc = _newton(eq.take(k), z0, all_free, all_rows, tol)
        good = cc & box.inside(zz)
        kk = k[good]
        sol[kk], residual[kk], status[kk], optimizer[kk] = zz[good], nn[good], "feasible", "newton"
        achieved[kk] = vd[kk]
        for i in k[~good]:
            reason[i] = (
                f"V_d' = {vd[i]:.4g} ft/s^2 lies within the achievable range [{a_min[i]:.4g}, "
                f"{a_max[i]:.4g}] but the trim along the reference was not found"
            )

    # 3. deficits: the best end, checked for first-order optimality at every sample and
    #    by SLSQP at the samples that fail the check and at a spread of the others
    acc = ~inside & ~between & any_adm & (vd > a_max)
    dec = ~inside & ~between & any_adm & (vd < a_min)
    for mask, sign, name in (
        (acc, 1.0, "acceleration_deficit"),
        (dec, -1.0, "deceleration_deficit"),
    ):
        k = np.flatnonzero(mask)
        if k.size == 0:
            continue
        jj = j_max[k] if sign > 0 else j_min[k]
        sol[k] = Zend[k, jj]
        achieved[k] = Vend[k, jj]
        residual[k] = res_end[k, jj]
        status[k] = name
        slope, comp = _end_slope(eq.take(k), sol[k], jj // 2, jj % 2 == 1)
        kkt = (sign * slope <= 1e-9) & (comp > 1e-6)
        for n_i, i in enumerate(k):
            optimizer[i] = "ends (first-order optimal)" if kkt[n_i] else "ends (not optimal)"
        check = set(k[~kkt].tolist())
        if optimum_checks > 0:
            check.update(k[np.linspace(0, k.size - 1, min(optimum_checks, k.size)).astype(int)])
            check.add(int(k[np.argmax(sign * (vd[k] - achieved[k]))]))
            for a, b in _runs(k):
                check.update((a, b))
        for i in sorted(check):
            eq1 = eq.take(np.array([i]))
            zs, vs, rs, success, msg = _slsqp_extreme(eq1, sol[i], box, sign)
            gap[i] = sign * (vs - achieved[i])
            better = success and rs <= 1e3 * tol and gap[i] > _OPT_TOL
            if better:
                sol[i], achieved[i], residual[i] = zs, vs, rs
                optimizer[i] = "slsqp (better than the ends)"
            else:
                optimizer[i] += " + slsqp " + ("agrees" if success else f"failed: {msg}")
            n_i = int(np.searchsorted(k, i))
            if not (kkt[n_i] or better):
                status[i] = "not_solved"
                reason[i] = (
                    "the best end of the balance family is not a local optimum and SLSQP did "
                    f"not improve it ({msg})"
                )
        still = k[(status[k] == name) & (sign * (vd[k] - achieved[k]) <= 0)]
        if still.size:  # SLSQP reached the demand: the trim along the reference exists
            zz, nn, cc = _newton(eq.take(still), sol[still], all_free, all_rows, tol)
            good = cc & box.inside(zz)
            ks = still[good]
            sol[ks], residual[ks], status[ks], optimizer[ks] = (
                zz[good],
                nn[good],
                "feasible",
                "newton",
            )
            achieved[ks] = vd[ks]
            for i in still[~good]:
                status[i] = "not_solved"
                reason[i] = (
                    "SLSQP reached the demanded V' but the trim along the reference was not found"
                )
        a_max[k] = np.where(sign > 0, achieved[k], a_max[k])
        a_min[k] = np.where(sign < 0, achieved[k], a_min[k])

    # 4. no admissible point of the balance family: bounded least squares
    nob = ~inside & ~any_adm
    prev = None
    for i in np.flatnonzero(nob):
        eq1 = eq.take(np.array([i]))
        start = z[i] if conv[i] else (prev if prev is not None else _initial_guess(plant, 1)[0])
        x0 = np.clip(start, box.lower, box.upper)
        ls = least_squares(
            lambda zz, e=eq1: e.residual(zz[None, :])[0, _BALANCE],
            x0,
            jac=lambda zz, e=eq1: e.jacobian(zz[None, :])[0][_BALANCE],
            bounds=(box.lower, box.upper),
            xtol=1e-15,
            ftol=1e-15,
            gtol=1e-15,
            max_nfev=400,
        )
        zz = np.clip(ls.x, box.lower, box.upper)
        rr = eq1.residual(zz[None, :])[0]
        rmax = float(np.max(np.abs(rr[_BALANCE])))
        prev = zz
        sol[i], residual[i] = zz, rmax
        optimizer[i] = f"least_squares ({ls.message})"
        if rmax <= 1e3 * tol:
            status[i] = "not_solved"
            reason[i] = (
                "bounded least squares found a balance point that the ends of the family "
                f"missed (residual {rmax:.3g})"
            )
        else:
            status[i] = "no_balance"
    # samples still unsettled
    for i in np.flatnonzero(status == "not_solved"):
        if not reason[i]:
            reason[i] = "no solver settled this sample"

    # 5. what the elevator can hold at the solution's phi (where not feasible)
    hold_lo = np.full(N, np.nan)
    hold_hi = np.full(N, np.nan)
    bad = np.flatnonzero(status != "feasible")
    if bad.size:
        lo, hi = _alpha_hold(eq.take(bad), sol[bad], box, tol)
        hold_lo[bad], hold_hi[bad] = lo, hi
    # independent check: the residual of every returned point, recomputed from the CFM
    check = np.abs(eq.residual(sol))
    full = np.max(check, axis=1)
    balance = np.max(check[:, _BALANCE], axis=1)
    for i in np.flatnonzero((status == "feasible") & ~(full <= tol)):
        status[i] = "not_solved"
        reason[i] = f"the trim along the reference has residual {full[i]:.3g} > tol {tol:g}"
    deficit_rows = np.isin(status, ("acceleration_deficit", "deceleration_deficit"))
    for i in np.flatnonzero(deficit_rows & ~(balance <= 1e3 * tol)):
        status[i] = "not_solved"
        reason[i] = f"the best admissible point has balance residual {balance[i]:.3g}"
    residual = np.where(status == "feasible", full, balance)
    rates = eq.rates(sol)
    for i in np.flatnonzero(status == "no_balance"):
        r = rates[i]
        reason[i] = (
            f"no admissible attitude holds gamma_d' = {demand.gamma_d_dot[i]:.3g} rad/s with "
            f"the pitch balance: best bounded least-squares point alpha = {sol[i, 0]:.4f} rad, "
            f"phi = {sol[i, 1]:.3f}, delta_e = {sol[i, 2]:.4f} rad leaves gamma' - gamma_d' = "
            f"{r[1] - demand.gamma_d_dot[i]:.3g} rad/s, Q' = {r[2]:.3g} rad/s^2; at that phi "
            f"the elevator holds {_hold_text(hold_lo[i], hold_hi[i])}"
        )
    for i in np.flatnonzero(
        (status == "acceleration_deficit") | (status == "deceleration_deficit")
    ):
        reason[i] = (
            f"V_d' = {vd[i]:.3f} ft/s^2 but at gamma_d = {demand.gamma_d[i]:.4f} rad the best "
            f"admissible point gives V' = {achieved[i]:.3f} ft/s^2 (phi = {sol[i, 1]:.3f}, "
            f"alpha = {sol[i, 0]:.4f} rad, delta_e = {sol[i, 2]:.4f} rad; at that phi the "
            f"elevator holds {_hold_text(hold_lo[i], hold_hi[i])})"
        )
    # the reference itself outside Table 1 overrides
    env_bad = _envelope_violation(plant, demand)
    for i in np.flatnonzero(env_bad != ""):
        status[i], reason[i] = "outside_table1", env_bad[i]

    deficit = np.zeros(N)
    deficit = np.where(status == "acceleration_deficit", vd - a_max, deficit)
    deficit = np.where(status == "deceleration_deficit", vd - a_min, deficit)
    deficit = np.where(np.isin(status, ("no_balance", "not_solved")), np.nan, deficit)
    a_max = np.where(status == "no_balance", np.nan, a_max)
    a_min = np.where(status == "no_balance", np.nan, a_min)
    lag = _lag(demand.t, vd - a_max)
    lead = _lag(demand.t, a_min - vd)
    return FeasibilityResult(
        label=label or demand.label,
        demand=demand,
        status=status.astype(str),
        alpha=sol[:, 0],
        phi=sol[:, 1],
        delta_e=sol[:, 2],
        eta=sol[:, 3:6],
        V_dot_demanded=vd.copy(),
        V_dot_achievable=achieved,
        a_max=a_max,
        a_min=a_min,
        deficit=deficit,
        residual=residual,
        alpha_hold_lower=hold_lo,
        alpha_hold_upper=hold_hi,
        optimizer=optimizer.astype(str),
        optimality_gap=gap,
        reason=reason.astype(str),
        velocity_lag=lag,
        velocity_lead=lead,
        velocity_tolerance=float(velocity_tolerance),
        plant=plant_label or plant.name,
        wall_time_s=time.perf_counter() - t_start,
        box={
            name: [float(box.lower[i]), float(box.upper[i])]
            for i, name in enumerate(UNKNOWN_NAMES[:3])
        },
    )


def scenario_feasibility(
    scenario: int,
    case: str = "nominal",
    params: ParameterSet | None = None,
    *,
    dt: float = 0.1,
    horizon: float | None = None,
    velocity_tolerance: float = DEFAULT_VELOCITY_TOLERANCE,
    sample=None,
) -> FeasibilityResult:
    """Feasibility of scenario ``scenario``'s reference for the plant of ``case``
    (``"nominal"``, ``"I"``, ``"II"``) or of an explicit uncertainty ``sample``.

    Parameters
    ----------
    scenario : int
        Scenario number (SPEC 5).
    case : str
        Uncertainty case (SPEC 3.6); labels the result when ``sample`` is given.
    params : ParameterSet, optional
        Nominal parameters (the reference's initial condition and atmosphere; the plant is
        their perturbation).
    dt : float
        Sample interval [s].
    horizon : float, optional
        Last sample time [s] (default: the scenario's horizon).
    velocity_tolerance : float
        Tolerance of the verdict [ft/s].
    sample : UncertaintySample, optional
        Overrides the case's deterministic perturbation.
    """
    from fahv_analysis.model.uncertainty import perturb_parameters, uncertainty_case

    params = default_parameters() if params is None else params
    demand = scenario_reference(scenario, params, dt=dt, horizon=horizon)
    unc = uncertainty_case(case) if sample is None else sample
    plant = perturb_parameters(params, unc)
    return reference_feasibility(
        demand,
        plant,
        velocity_tolerance=velocity_tolerance,
        label=f"scenario {scenario}, {unc.label or 'case ' + case}",
        plant_label=f"{params.name}, {unc.label or 'case ' + case} (p = {unc.size:g})",
    )
