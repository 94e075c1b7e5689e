"""Metrics of a scenario run (issue: scenarios; SPEC 6).

Errors: ``z_V = V - V_d`` [ft/s], ``z_h = h - h_d`` [ft], ``S_gamma = gamma - gamma_d``
[rad]; maxima overall and after the first 10 s (the controller's start-up transient from
its initial adaptive states). Saturation intervals of phi and delta_e are where the
*commanded* input is at or beyond a limit of Table 3; with the fast engine their ends are
the located switching events (exact), otherwise the output samples. Divergence: the
engine's hard stop and the first time a state leaves the admissible box of Table 1.
For a diverged run, ``before_departure`` holds the maxima up to the departure (the first
time a state leaves Table 1, else the engine's stop): numbers computed after a departure
describe the divergence, not the controller or the vehicle.

``feasibility`` is a diagnostic *of the run*: the acceleration phi_max would give at the
simulated state, up to the departure. It is not the vehicle's capability along the
reference (that is :mod:`fahv_analysis.studies.feasibility`, SPEC 7.7, which the claims table
uses).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fahv_analysis.model.cfm import cfm_rhs
from fahv_analysis.simulation.engines.result import SimulationResult
from fahv_analysis.system.block import ROLE_PLANT, interconnect_states
from fahv_analysis.system.closed_loop import ClosedLoop

AFTER = 10.0  # s, start-up transient excluded from the "after" maxima


def _plain(value: Any) -> Any:
    """``value`` with every :class:`Record` (at any depth) turned into a plain dict."""
    if isinstance(value, Record):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


class Record(Mapping):
    """A frozen dataclass that reads like the dict it replaces.

    ``m.total_time_s`` and ``m["total_time_s"]`` are the same value; ``keys()``,
    ``items()``, ``get()``, ``in``, ``dict(m)`` and ``==`` against a plain dict work as
    for a dict (the metrics of a stored ``metrics.json`` are plain dicts and compare equal
    to the typed metrics they were written from). Item assignment is refused: use
    :func:`dataclasses.replace`.
    """

    __slots__ = ()

    def __getitem__(self, key: str) -> Any:
        if isinstance(key, str) and key in self._field_names():
            return getattr(self, key)
        raise KeyError(key)

    def __iter__(self) -> Iterator[str]:
        return iter(self._field_names())

    def __len__(self) -> int:
        return len(self._field_names())

    @classmethod
    def _field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    def to_dict(self) -> dict[str, Any]:
        """The record as nested plain dicts and lists (JSON-ready with
        :func:`fahv_analysis.io.to_jsonable`)."""
        return _plain(self)


@dataclass(frozen=True, eq=False)
class SaturationSummary(Record):
    """Where a commanded input is at or beyond a limit of Table 3.

    Attributes
    ----------
    saturates : bool
        Any interval at all.
    intervals : list of [float, float]
        Start and end times [s] of the saturated intervals.
    intervals_at_upper_limit : int
        How many of them reach the upper limit.
    total_time_s : float
        Total saturated time [s].
    longest_interval : [float, float] or None
        The longest interval [s].
    returns_to_linear_at_s : float or None
        End of the longest interval [s] (None when it lasts to the end of the run).
    source : str
        ``"located events"`` (fast engine) or the output sampling.
    """

    saturates: bool
    intervals: list[list[float]]
    intervals_at_upper_limit: int
    total_time_s: float
    longest_interval: list[float] | None
    returns_to_linear_at_s: float | None
    source: str


@dataclass(frozen=True, eq=False)
class BoxExit(Record):
    """The first time a plant state leaves the admissible ranges of Table 1.

    Attributes
    ----------
    time_s : float
        Time [s].
    variable : str
        ``V``, ``h``, ``gamma``, ``alpha`` or ``Q``.
    value : float
        Its value then (ft/s, ft, rad, rad/s).
    range : list of float
        The Table-1 range ``[lower, upper]``.
    """

    time_s: float
    variable: str
    value: float
    range: list[float]


@dataclass(frozen=True, eq=False)
class FinalValues(Record):
    """Values at the end of the run: ``V``, ``V_d``, ``z_V`` [ft/s]; ``h``, ``h_d``,
    ``z_h`` [ft]; ``S_gamma`` [rad]."""

    V: float
    h: float
    z_V: float
    z_h: float
    S_gamma: float
    V_d: float
    h_d: float


@dataclass(frozen=True, eq=False)
class Saturations(Record):
    """:class:`SaturationSummary` of the fuel ratio ``phi`` and the elevator ``delta_e``."""

    phi: SaturationSummary
    delta_e: SaturationSummary


@dataclass(frozen=True, eq=False)
class Divergence(Record):
    """Whether and how a run departed.

    Attributes
    ----------
    engine_stopped : bool
        The engine stopped the run (a hard bound was left or the integrator failed).
    engine_message : str
        The engine's reason.
    left_admissible_box : BoxExit or None
        The first exit from Table 1 (None: the run stayed inside).
    """

    engine_stopped: bool
    engine_message: str
    left_admissible_box: BoxExit | None


@dataclass(frozen=True, eq=False)
class StateRange(Record):
    """Minimum, maximum and final value of one state over the run (its unit)."""

    min: float
    max: float
    final: float


@dataclass(frozen=True, eq=False)
class SignalPeak(Record):
    """Largest magnitude and final value of one signal over the run (its unit)."""

    max_abs: float
    final: float


@dataclass(frozen=True, eq=False)
class AccelerationFeasibility(Record):
    """The reference's acceleration against what ``phi_max`` gives along the simulated
    trajectory (:func:`acceleration_feasibility`); accelerations in ft/s^2, times in s."""

    along: str
    until_s: float
    reference_peak_acceleration_ftps2: float
    reference_peak_time_s: float
    available_acceleration_at_peak_ftps2: float
    min_available_acceleration_ftps2: float
    max_deficit_ftps2: float
    time_with_deficit_s: float
    feasible: bool


@dataclass(frozen=True, eq=False)
class BeforeDeparture(Record):
    """Maxima of a diverged run up to its departure (``until_s`` [s]): ``|z_V|`` [ft/s],
    ``|z_h|`` [ft], ``|S_gamma|`` [rad] and the largest ``|eta_i|``."""

    until_s: float
    max_abs_z_V: float
    max_abs_z_h: float
    max_abs_S_gamma: float
    max_abs_eta: float


@dataclass(frozen=True, eq=False)
class ScenarioMetrics(Record):
    """All metrics of one scenario run (module docstring; SPEC 6).

    A typed record that still reads like the nested dict it replaced
    (``m["saturation"]["phi"]["total_time_s"] == m.saturation.phi.total_time_s``), so
    that metrics read back from ``metrics.json`` (plain dicts) and fresh ones are used
    alike; :meth:`to_dict` gives the plain form, :meth:`from_dict` the typed one.

    Attributes
    ----------
    status, message : str
        The engine's status (``"ok"``, ``"diverged"``, ``"failed"``) and reason.
    t_end_s : float
        Last output time [s].
    max_abs_z_V, max_abs_z_V_after_10s : float or None
        Largest ``|V - V_d|`` [ft/s], overall and after the first 10 s.
    max_abs_z_h, max_abs_z_h_after_10s : float or None
        Largest ``|h - h_d|`` [ft].
    max_abs_S_gamma, max_abs_S_gamma_after_10s : float or None
        Largest ``|gamma - gamma_d|`` [rad].
    final : FinalValues
        Values at the end.
    saturation : Saturations
        Saturation intervals of ``phi`` and ``delta_e``.
    divergence : Divergence
        Engine stop and exit from Table 1.
    flexible : dict of str to StateRange
        ``eta1..3`` and their rates.
    sigma : dict of str to SignalPeak
        The auxiliary states ``sigma_phi``, ``sigma_delta_e``.
    feasibility : AccelerationFeasibility
        A diagnostic of the run (module docstring).
    engine : str
        ``"fast"`` or ``"control"``.
    engine_stats : dict
        The integrator's statistics.
    before_departure : BeforeDeparture or None
        Maxima up to the departure of a diverged run (None when it did not diverge).
    time_to_reach_h_s, time_to_reach_V_s : float or None
        Time [s] after which ``h`` (``V``) stays within 1 % of the commanded change.
    V_target : float
        The final speed command [ft/s].
    V_gain_ftps, h_gain_ft : float
        Change of ``V`` [ft/s] and ``h`` [ft] over the run.
    wall_time_s : float or None
        Wall time of the simulation [s] (set by
        :func:`~fahv_analysis.simulation.scenarios.run_scenario`).
    max_abs_V_minus_V_r : float or None
        Largest ``|V - V_r|`` [ft/s] against the scenario's speed reference V_r where a
        reference governor stands between it and the controller's V_d (constrained-ff);
        None without one (then V_d is the scenario's reference and this is max_abs_z_V).
    """

    status: str
    message: str
    t_end_s: float
    max_abs_z_V: float | None
    max_abs_z_V_after_10s: float | None
    max_abs_z_h: float | None
    max_abs_z_h_after_10s: float | None
    max_abs_S_gamma: float | None
    max_abs_S_gamma_after_10s: float | None
    final: FinalValues
    saturation: Saturations
    divergence: Divergence
    flexible: dict[str, StateRange]
    sigma: dict[str, SignalPeak]
    feasibility: AccelerationFeasibility
    engine: str
    engine_stats: dict[str, Any] = field(default_factory=dict)
    before_departure: BeforeDeparture | None = None
    time_to_reach_h_s: float | None = None
    V_target: float = float("nan")
    time_to_reach_V_s: float | None = None
    V_gain_ftps: float = float("nan")
    h_gain_ft: float = float("nan")
    wall_time_s: float | None = None
    max_abs_V_minus_V_r: float | None = None

    @property
    def ok(self) -> bool:
        """The run finished without departing (``status == "ok"``)."""
        return self.status == "ok"

    @property
    def reason(self) -> str:
        """Why the run departed (empty when ok)."""
        return "" if self.ok else self.message

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ScenarioMetrics:
        """Typed metrics from their plain form (a run's ``metrics.json`` ``"metrics"``).

        Parameters
        ----------
        data : Mapping
            The nested mapping :meth:`to_dict` writes.
        """
        d = dict(data)
        box = d["divergence"]["left_admissible_box"]
        d["final"] = FinalValues(**d["final"])
        d["saturation"] = Saturations(
            **{k: SaturationSummary(**v) for k, v in d["saturation"].items()}
        )
        d["divergence"] = Divergence(
            **{**d["divergence"], "left_admissible_box": None if box is None else BoxExit(**box)}
        )
        d["flexible"] = {k: StateRange(**v) for k, v in d["flexible"].items()}
        d["sigma"] = {k: SignalPeak(**v) for k, v in d["sigma"].items()}
        d["feasibility"] = AccelerationFeasibility(**d["feasibility"])
        if d.get("before_departure") is not None:
            d["before_departure"] = BeforeDeparture(**d["before_departure"])
        return cls(**d)


def _intervals_from_samples(t: np.ndarray, flag: np.ndarray) -> list[tuple[float, float]]:
    out = []
    start = None
    for k in range(len(t)):
        if flag[k] and start is None:
            start = t[k]
        if not flag[k] and start is not None:
            out.append((float(start), float(t[k])))
            start = None
    if start is not None:
        out.append((float(start), float(t[-1])))
    return out


def _intervals_from_events(
    res: SimulationResult, kind: str, initial: int
) -> list[tuple[float, float]]:
    """Saturation intervals from located events (mode != 0 means saturated)."""
    out = []
    mode = initial
    start = 0.0 if mode != 0 else None
    for ev in res.events:
        if ev.kind != kind:
            continue
        if mode == 0 and ev.new != 0:
            start = ev.time
        elif mode != 0 and ev.new == 0 and start is not None:
            out.append((float(start), float(ev.time)))
            start = None
        mode = ev.new
    if start is not None:
        out.append((float(start), float(res.t[-1])))
    return out


def saturation_summary(
    res: SimulationResult, signal: str, lower: float, upper: float, event_kind: str
) -> SaturationSummary:
    """Intervals where the commanded ``signal`` is at/beyond a limit; total time; the time the
    input returns to its linear range after its longest saturation.

    Parameters
    ----------
    res : SimulationResult
        The run.
    signal : str
        The commanded input's signal name (``"phi_c"``, ``"delta_e_c"``).
    lower, upper : float
        Its limits (Table 3; phi dimensionless, delta_e in rad).
    event_kind : str
        The fast engine's event kind of this saturation (``"saturation phi"``); its
        located events give exact interval ends.

    Returns
    -------
    SaturationSummary
    """
    c = res.signal(signal)
    flag = (c >= upper) | (c <= lower)
    if res.engine in ("fast", "adaptive") and res.events is not None:
        initial = 1 if c[0] >= upper else (-1 if c[0] <= lower else 0)
        intervals = _intervals_from_events(res, event_kind, initial)
        # drop chattering shorter than one output sample only if samples never saw it
        source = "located events"
    else:
        intervals = _intervals_from_samples(res.t, flag)
        source = f"samples every {res.t[1] - res.t[0]:g} s" if len(res.t) > 1 else "samples"
    upper_hits = [iv for iv in intervals if np.any(c[(res.t >= iv[0]) & (res.t <= iv[1])] >= upper)]
    total = float(sum(b - a for a, b in intervals))
    longest = max(intervals, key=lambda iv: iv[1] - iv[0]) if intervals else None
    return SaturationSummary(
        saturates=bool(intervals),
        intervals=[[a, b] for a, b in intervals],
        intervals_at_upper_limit=len(upper_hits),
        total_time_s=total,
        longest_interval=list(longest) if longest else None,
        returns_to_linear_at_s=float(longest[1]) if longest and longest[1] < res.t[-1] else None,
        source=source,
    )


def admissible_box_exit(res: SimulationResult, cl: ClosedLoop) -> BoxExit | None:
    """First time a plant state leaves the admissible ranges of Table 1 (and which).

    Parameters
    ----------
    res : SimulationResult
        The run.
    cl : ClosedLoop
        Its closed loop (the ranges of its nominal parameters).

    Returns
    -------
    BoxExit or None
        None when the run stayed inside Table 1.
    """
    env = cl.nominal_params.envelope
    checks = (("V", env.V), ("h", env.h), ("gamma", env.gamma), ("alpha", env.alpha), ("Q", env.Q))
    first = None
    for name, rng in checks:
        v = res.plant(name)
        bad = np.flatnonzero((v < rng.lower) | (v > rng.upper))
        if bad.size and (first is None or res.t[bad[0]] < first.time_s):
            k = int(bad[0])
            first = BoxExit(
                time_s=float(res.t[k]),
                variable=name,
                value=float(v[k]),
                range=[rng.lower, rng.upper],
            )
    return first


def departure_time(res: SimulationResult, cl: ClosedLoop) -> float | None:
    """Time [s] a diverged run departs: its first exit from Table 1, else the time the
    engine stopped it; None for a run that did not diverge.

    Parameters
    ----------
    res : SimulationResult
        The run.
    cl : ClosedLoop
        Its closed loop.
    """
    if res.status == "ok":
        return None
    box = admissible_box_exit(res, cl)
    return float(box.time_s) if box else float(res.t[-1])


def acceleration_feasibility(
    res: SimulationResult, cl: ClosedLoop, until: float | None = None
) -> AccelerationFeasibility:
    """The reference's acceleration V_d' against what phi_max gives at the simulated state,
    up to ``until`` [s] (the departure of a diverged run; default: the whole run).

    ``a_max(t)`` is V' of the (possibly perturbed) plant at the simulated state with
    ``phi = phi_max`` and the simulated elevator. This is a diagnostic of the run (its
    state may already be far from the reference), not the vehicle's capability along the
    reference: that is :func:`fahv_analysis.studies.feasibility.reference_feasibility`.

    Parameters
    ----------
    res : SimulationResult
        The run.
    cl : ClosedLoop
        Its closed loop (the plant parameters and the limit ``phi_max``).
    until : float, optional
        Last time [s] considered (default: the whole run).
    """
    n = len(res.t) if until is None else max(1, int(np.searchsorted(res.t, until, "left")))
    plant_names = [
        e.label
        for e in interconnect_states(cl.system)
        if e.spec is not None and ROLE_PLANT in e.spec.roles
    ]
    X = np.stack([res.state(n_)[:n] for n_ in plant_names], axis=1)
    phi_max = cl.plant_params.input_limits.phi.upper
    U = np.stack([np.full(n, phi_max), res.signal("delta_e")[:n]], axis=1)
    a_max = cfm_rhs(X, U, cl.plant_params)[:, 0]
    vd_dot = res.signal("V_d_dot")[:n]
    deficit = vd_dot - a_max
    k_peak = int(np.argmax(vd_dot))
    dt = float(res.t[1] - res.t[0]) if len(res.t) > 1 else 0.0
    return AccelerationFeasibility(
        along="simulated trajectory",
        until_s=float(res.t[n - 1]),
        reference_peak_acceleration_ftps2=float(vd_dot[k_peak]),
        reference_peak_time_s=float(res.t[k_peak]),
        available_acceleration_at_peak_ftps2=float(a_max[k_peak]),
        min_available_acceleration_ftps2=float(np.min(a_max)),
        max_deficit_ftps2=float(np.max(deficit)),
        time_with_deficit_s=float(np.sum(deficit > 0) * dt),
        feasible=bool(np.max(deficit) <= 0.0),
    )


def before_departure(res: SimulationResult, cl: ClosedLoop, until: float) -> BeforeDeparture:
    """Maxima of a diverged run up to its departure time ``until`` [s] (exclusive).

    Parameters
    ----------
    res : SimulationResult
        The run.
    cl : ClosedLoop
        Its closed loop.
    until : float
        The departure time [s] (:func:`departure_time`).
    """
    keep = res.t < until
    if not np.any(keep):
        keep = np.zeros(len(res.t), dtype=bool)
        keep[0] = True
    z_h = res.plant("h") - res.signal("h_d")

    def peak(y):
        return float(np.max(np.abs(y[keep])))

    return BeforeDeparture(
        until_s=float(until),
        max_abs_z_V=peak(res.signal("z_V")),
        max_abs_z_h=peak(z_h),
        max_abs_S_gamma=peak(res.signal("S_gamma")),
        max_abs_eta=max(peak(res.plant(n)) for n in ("eta1", "eta2", "eta3")),
    )


def _settle_time(t: np.ndarray, y: np.ndarray, target: float, tol: float) -> float | None:
    """First time after which ``|y - target| <= tol`` for the rest of the run."""
    ok = np.abs(y - target) <= tol
    if not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return float(t[0]) if bad.size == 0 else float(t[min(bad[-1] + 1, len(t) - 1)])


def _block_signals(cl: ClosedLoop) -> set[str]:
    """The signals a closed loop has: its inputs and every block output."""
    sys = cl.system
    return set(sys.input_labels) | {lab for sub in sys.syslist for lab in sub.output_labels}


def scenario_metrics(
    res: SimulationResult, cl: ClosedLoop, scenario, wall_time_s: float | None = None
) -> ScenarioMetrics:
    """All metrics of one run (module docstring).

    Parameters
    ----------
    res : SimulationResult
        The run.
    cl : ClosedLoop
        Its closed loop.
    scenario : Scenario
        The scenario simulated (its commands ``h_cmd`` [ft], ``V_cmd`` [ft/s]).
    wall_time_s : float, optional
        Wall time of the simulation [s], recorded with the metrics.

    Returns
    -------
    ScenarioMetrics
    """
    t = res.t
    z_v = res.signal("z_V")
    z_h = res.plant("h") - res.signal("h_d")
    s_g = res.signal("S_gamma")
    after = t >= AFTER
    lim = cl.plant_params.input_limits

    def peak(y, mask=None):
        yy = y if mask is None else y[mask]
        return float(np.max(np.abs(yy))) if yy.size else None

    t_dep = departure_time(res, cl)  # "until_s" of before_departure
    h_cmd = scenario.h_cmd
    h0 = float(res.plant("h")[0])
    v_final = float(res.signal("V_d")[-1]) if scenario.V_cmd is None else scenario.V_cmd
    v0 = float(res.plant("V")[0])
    return ScenarioMetrics(
        status=res.status,
        message=res.message,
        t_end_s=float(t[-1]),
        max_abs_z_V=peak(z_v),
        max_abs_z_V_after_10s=peak(z_v, after),
        max_abs_z_h=peak(z_h),
        max_abs_z_h_after_10s=peak(z_h, after),
        max_abs_S_gamma=peak(s_g),
        max_abs_S_gamma_after_10s=peak(s_g, after),
        final=FinalValues(
            V=float(res.plant("V")[-1]),
            h=float(res.plant("h")[-1]),
            z_V=float(z_v[-1]),
            z_h=float(z_h[-1]),
            S_gamma=float(s_g[-1]),
            V_d=float(res.signal("V_d")[-1]),
            h_d=float(res.signal("h_d")[-1]),
        ),
        saturation=Saturations(
            phi=saturation_summary(res, "phi_c", lim.phi.lower, lim.phi.upper, "saturation phi"),
            delta_e=saturation_summary(
                res, "delta_e_c", lim.delta_e.lower, lim.delta_e.upper, "saturation delta_e"
            ),
        ),
        divergence=Divergence(
            engine_stopped=res.status != "ok",
            engine_message=res.message,
            left_admissible_box=admissible_box_exit(res, cl),
        ),
        flexible={
            name: StateRange(
                min=float(np.min(res.plant(name))),
                max=float(np.max(res.plant(name))),
                final=float(res.plant(name)[-1]),
            )
            for name in ("eta1", "eta2", "eta3", "eta1_dot", "eta2_dot", "eta3_dot")
        },
        sigma={
            name: SignalPeak(
                max_abs=float(np.max(np.abs(res.signal(name)))),
                final=float(res.signal(name)[-1]),
            )
            for name in ("sigma_phi", "sigma_delta_e")
            # a plug-in design may have no auxiliary systems (the compiled engines log
            # such a signal as zeros)
            if name in res.signal_names and (cl.interface is None or name in _block_signals(cl))
        },
        feasibility=acceleration_feasibility(res, cl, t_dep),
        engine=res.engine,
        engine_stats=res.stats,
        before_departure=None if t_dep is None else before_departure(res, cl, t_dep),
        time_to_reach_h_s=_settle_time(t, res.plant("h"), h_cmd, 0.01 * abs(h_cmd - h0)),
        V_target=v_final,
        time_to_reach_V_s=_settle_time(t, res.plant("V"), v_final, 0.01 * abs(v_final - v0)),
        V_gain_ftps=float(res.plant("V")[-1] - v0),
        h_gain_ft=float(res.plant("h")[-1] - h0),
        wall_time_s=wall_time_s,
        # only where a block of this loop produces V_r (a reference governor stands
        # between it and V_d): the compiled engines log every known signal, absent ones
        # as zeros, so the name in the result alone would give |V| here
        max_abs_V_minus_V_r=(
            peak(res.plant("V") - res.signal("V_r"))
            if "V_r" in res.signal_names and "V_r" in _block_signals(cl)
            else None
        ),
    )
