"""The rigid-body demands of a reference along its sample times (the first part of the
feasibility study, :mod:`fahv_analysis.studies.feasibility`): from a scenario's reference
blocks' own kernels, or at one point."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from fahv_analysis.params import ParameterSet, default_parameters
from fahv_analysis.system.blocks.references import constant_qbar_speed, prefilter_rates

# ---------------------------------------------------------------------------------------
# the reference
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReferenceDemand:
    """The rigid-body demands of a reference at its sample times.

    Attributes
    ----------
    t : ndarray
        Sample times [s].
    V_d, V_d_dot : ndarray
        Speed [ft/s] and its rate [ft/s^2].
    h_d, h_d_dot, h_d_ddot : ndarray
        Altitude [ft] and its first two derivatives [ft/s, ft/s^2].
    gamma_d, gamma_d_dot : ndarray
        Flight-path angle asin(h_d'/V_d) [rad] and its rate [rad/s].
    label : str
        Where it comes from (e.g. ``"scenario 1"``).
    """

    t: np.ndarray
    V_d: np.ndarray
    V_d_dot: np.ndarray
    h_d: np.ndarray
    h_d_dot: np.ndarray
    h_d_ddot: np.ndarray
    gamma_d: np.ndarray
    gamma_d_dot: np.ndarray
    label: str = ""

    def __len__(self) -> int:
        return len(self.t)

    def subset(self, index: np.ndarray | slice | int) -> ReferenceDemand:
        """The demands at some of the samples (``index`` into the sample axis)."""
        idx = np.atleast_1d(np.arange(len(self.t))[index])
        arrays = {
            name: getattr(self, name)[idx]
            for name in ("t", "V_d", "V_d_dot", "h_d", "h_d_dot", "h_d_ddot", "gamma_d")
        }
        return ReferenceDemand(**arrays, gamma_d_dot=self.gamma_d_dot[idx], label=self.label)


def demand_from_reference(
    t: np.ndarray,
    V_d: np.ndarray,
    V_d_dot: np.ndarray,
    h_d: np.ndarray,
    h_d_dot: np.ndarray,
    h_d_ddot: np.ndarray,
    label: str = "",
) -> ReferenceDemand:
    """The demands (gamma_d, gamma_d') of given reference histories.

    Parameters
    ----------
    t : array_like
        Sample times [s], increasing.
    V_d, V_d_dot : array_like
        Speed reference [ft/s] and its rate [ft/s^2].
    h_d, h_d_dot, h_d_ddot : array_like
        Altitude reference [ft] and its derivatives [ft/s, ft/s^2].
    label : str
        Name of the reference.

    Raises
    ------
    ValueError
        If the arrays differ in length, are not finite, V_d <= 0 or |h_d'| >= V_d.
    """
    arrays = [np.atleast_1d(np.asarray(a, dtype=float)) for a in (t, V_d, V_d_dot, h_d)]
    arrays += [np.atleast_1d(np.asarray(a, dtype=float)) for a in (h_d_dot, h_d_ddot)]
    names = ("t", "V_d", "V_d_dot", "h_d", "h_d_dot", "h_d_ddot")
    n = len(arrays[0])
    for name, a in zip(names, arrays, strict=True):
        if a.shape != (n,):
            raise ValueError(f"reference: {name} has shape {a.shape}, expected ({n},)")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"reference: {name} must be finite")
    t, V, Vd, h, hd, hdd = arrays
    if n > 1 and np.any(np.diff(t) <= 0):
        raise ValueError("reference: sample times must increase")
    if np.any(V <= 0):
        raise ValueError("reference: V_d must be > 0 ft/s")
    ratio = hd / V
    if np.any(np.abs(ratio) >= 1):
        raise ValueError("reference: |h_d'| must be below V_d")
    gamma = np.arcsin(ratio)
    gamma_dot = (hdd * V - hd * Vd) / (V * V * np.cos(gamma))
    return ReferenceDemand(t, V, Vd, h, hd, hdd, gamma, gamma_dot, label)


def scenario_reference(
    scenario,
    params: ParameterSet | None = None,
    times: np.ndarray | None = None,
    dt: float = 0.1,
    horizon: float | None = None,
) -> ReferenceDemand:
    """The reference of a scenario (SPEC 5) at its sample times.

    The prefilter states start where the closed loop starts them (at the Table-2 trim
    values of ``params``, rates 0) and are integrated with the prefilter kernel itself
    (:func:`~fahv_analysis.system.blocks.references.prefilter_rates`, DOP853, rtol 1e-12); the
    constant-qbar speed uses :func:`~fahv_analysis.system.blocks.references.constant_qbar_speed`
    with the atmosphere of ``params`` (the controller's nominal model, as in the closed
    loop).

    Parameters
    ----------
    scenario : Scenario or int
        A scenario of :func:`fahv_analysis.simulation.scenarios.load_scenarios` (or its number).
    params : ParameterSet, optional
        Nominal parameters (initial condition and atmosphere of the reference).
    times : array_like, optional
        Sample times [s]; default ``0, dt, ..., horizon``.
    dt : float
        Sample interval [s] when ``times`` is not given (the report's is 0.1 s).
    horizon : float, optional
        Last time [s] (default: the scenario's).
    """
    from fahv_analysis.simulation.scenarios import load_scenarios

    if isinstance(scenario, int | np.integer):
        scenarios = load_scenarios()
        if int(scenario) not in scenarios:
            raise ValueError(f"unknown scenario {scenario!r}; have {sorted(scenarios)}")
        scenario = scenarios[int(scenario)]
    params = default_parameters() if params is None else params
    if times is None:
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be finite and > 0, got {dt!r}")
        end = scenario.horizon if horizon is None else float(horizon)
        if not (np.isfinite(end) and end > 0):
            raise ValueError(f"horizon must be finite and > 0, got {horizon!r}")
        times = np.arange(0.0, end + 0.5 * dt, dt)
    times = np.asarray(times, dtype=float)
    nom = params.nominal
    step = scenario.reference == "step"
    omega, zeta = scenario.omega_f, scenario.zeta_f

    def rhs(_t, y):
        a, b = prefilter_rates(y[0], y[1], scenario.h_cmd, omega, zeta)
        if not step:
            return [a, b]
        c, d = prefilter_rates(y[2], y[3], scenario.V_cmd, omega, zeta)
        return [a, b, c, d]

    y0 = [nom.h, 0.0] + ([nom.V, 0.0] if step else [])
    sol = solve_ivp(
        rhs,
        (float(times[0]), float(times[-1])),
        y0,
        method="DOP853",
        rtol=1e-12,
        atol=[1e-9, 1e-12] * (2 if step else 1),
        t_eval=times,
    )
    if not sol.success:  # pragma: no cover - a linear ODE
        raise RuntimeError(f"reference integration failed: {sol.message}")
    h, hd = sol.y[0], sol.y[1]
    hdd = np.array(
        [prefilter_rates(a, b, scenario.h_cmd, omega, zeta)[1] for a, b in zip(h, hd, strict=True)]
    )
    if step:
        V, Vd = sol.y[2], sol.y[3]
    else:
        atm = params.atmosphere
        pairs = [
            constant_qbar_speed(a, b, scenario.qbar_c, atm.rho0, atm.h0, atm.hs)
            for a, b in zip(h, hd, strict=True)
        ]
        V = np.array([v for v, _ in pairs])
        Vd = np.array([w for _, w in pairs])
    return demand_from_reference(times, V, Vd, h, hd, hdd, f"scenario {scenario.number}")


def point_demand(
    V: float, h: float, gamma: float = 0.0, V_dot: float = 0.0, gamma_dot: float = 0.0
) -> ReferenceDemand:
    """A one-sample demand at a flight condition (e.g. zero demand at the Table-2 point:
    its trim).

    Parameters
    ----------
    V, h, gamma : float
        Speed [ft/s], altitude [ft] and flight-path angle [rad].
    V_dot : float
        Demanded acceleration [ft/s^2].
    gamma_dot : float
        Demanded flight-path rate [rad/s] (Q = gamma_dot).
    """
    vals = {"V": V, "h": h, "gamma": gamma, "V_dot": V_dot, "gamma_dot": gamma_dot}
    for name, v in vals.items():
        if not np.isfinite(v):
            raise ValueError(f"point_demand: {name} must be finite, got {v!r}")
    if V <= 0 or abs(gamma) >= np.pi / 2:
        raise ValueError(f"point_demand: need V > 0 and |gamma| < pi/2, got {V!r}, {gamma!r}")

    def one(v: float) -> np.ndarray:
        return np.array([float(v)])

    return ReferenceDemand(
        t=one(0.0),
        V_d=one(V),
        V_d_dot=one(V_dot),
        h_d=one(h),
        h_d_dot=one(V * np.sin(gamma)),
        h_d_ddot=one(np.nan),
        gamma_d=one(gamma),
        gamma_d_dot=one(gamma_dot),
        label="point",
    )
