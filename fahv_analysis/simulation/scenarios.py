"""The paper's scenarios 1-4 (section 5, SPEC 5) as data, and their runner.

A scenario is read from ``fahv_analysis/params/scenarios.toml`` (commands, reference kind,
design, horizon, prefilter constants). A *run* is a scenario under an uncertainty case
(``I``: 30 %, ``II``: 20 %, ``nominal``) with a gain set, a design (default: the
scenario's) and an engine. :func:`run_scenario` simulates it from the Table-2 trim of the
nominal model and returns the time histories and the metrics of
:mod:`fahv_analysis.simulation.metrics`; :func:`write_run` writes them (time histories as NPZ and
CSV, metrics as JSON) and the figures.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from fahv_analysis.errors import BadInput, NotTrimmable, short_value
from fahv_analysis.model.uncertainty import (
    CASE_SIZES,
    UncertaintySample,
    perturb_parameters,
    uncertainty_case,
)
from fahv_analysis.params import ParameterSet, default_parameters
from fahv_analysis.params.gains import GainSet, load_gains
from fahv_analysis.params.loader import read_toml_file
from fahv_analysis.params.schema import ParameterFileError
from fahv_analysis.simulation.engines import DEFAULT_RTOL
from fahv_analysis.simulation.engines.result import SimulationResult
from fahv_analysis.simulation.metrics import ScenarioMetrics
from fahv_analysis.system.closed_loop import (
    ALL_DESIGNS,
    DESIGNS,
    ClosedLoop,
    build_closed_loop,
    controller_config,
)
from fahv_analysis.trim import trim_level_flight

#: ``adaptive``: error-controlled ESDIRK (default); ``fixed-step``: the fixed-step SDIRK3
#: engine (expert option, the benchmark's baseline); ``control``: python-control
ENGINES = ("adaptive", "fixed-step", "control")
#: earlier name of the fixed-step engine, still accepted
ENGINE_ALIASES = {"fast": "fixed-step"}
DEFAULT_STEP = 2e-3  # s, step of the fixed-step engine
#: the most fixed-step engine steps of one run (horizon / step; about 20 us per step)
MAX_STEPS = 10**8
#: the most output samples of one run (horizon / dt_out)
MAX_OUTPUT_SAMPLES = 10**6
CASES = ("I", "II")


@dataclass(frozen=True)
class Scenario:
    """One scenario of the paper (SPEC 5).

    Attributes
    ----------
    number : int
        1-4.
    title : str
        Short description.
    reference : str
        ``step`` (scenarios 1, 2) or ``constant_qbar`` (3, 4).
    V_cmd, h_cmd : float
        Commands [ft/s], [ft] (``V_cmd`` is None at constant dynamic pressure).
    design : str
        The scenario's design (``constrained`` or ``unconstrained``).
    extra_designs : tuple of str
        Designs also run for comparison (``constrained-linear`` for 1 and 3).
    horizon : float
        Simulated time [s] (300 in the paper).
    omega_f, zeta_f, qbar_c : float
        Prefilter natural frequency [rad/s] and damping, constant dynamic pressure [psf].
    figures : str
        The paper's figures of this scenario.
    """

    number: int
    title: str
    reference: str
    V_cmd: float | None
    h_cmd: float
    design: str
    extra_designs: tuple[str, ...]
    horizon: float
    omega_f: float
    zeta_f: float
    qbar_c: float
    figures: str = ""

    def commands(self) -> np.ndarray:
        """The constant interconnect input: ``[V_cmd, h_cmd]`` or ``[h_cmd]``."""
        if self.reference == "step":
            return np.array([self.V_cmd, self.h_cmd], dtype=float)
        return np.array([self.h_cmd], dtype=float)


def scenario_file() -> Path:
    """The shipped scenario definitions."""
    return Path(str(resources.files("fahv_analysis.params").joinpath("scenarios.toml")))


def load_scenarios(path: str | Path | None = None) -> dict[int, Scenario]:
    """Read and validate the scenario definitions.

    Raises
    ------
    ParameterFileError
        Naming the file, the key and the problem.
    """
    path = scenario_file() if path is None else Path(path)
    where = str(path)
    data = read_toml_file(path, "scenario file")
    ref = data.get("reference")
    if not isinstance(ref, dict):
        raise ParameterFileError(f"{where}: reference: missing section")
    consts = {}
    for key in ("omega_f", "zeta_f", "qbar_c"):
        entry = ref.get(key)
        value = entry.get("value") if isinstance(entry, dict) else None
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        if not ok or not math.isfinite(value) or not 0 < value < 1e300:
            raise ParameterFileError(
                f"{where}: reference.{key}: expected a positive number, got {short_value(value)}"
            )
        consts[key] = float(value)
    out: dict[int, Scenario] = {}
    for name, sc in data.get("scenario", {}).items():
        key = f"scenario.{name}"
        try:
            number = int(name)
        except ValueError as exc:
            raise ParameterFileError(f"{where}: {key}: scenario names are numbers") from exc
        allowed = {
            "title",
            "reference",
            "V_cmd",
            "h_cmd",
            "design",
            "extra_designs",
            "horizon",
            "figures",
        }
        for k in sc:
            if k not in allowed:
                raise ParameterFileError(f"{where}: {key}.{k}: unknown key")
        reference = sc.get("reference")
        if reference not in ("step", "constant_qbar"):
            raise ParameterFileError(
                f"{where}: {key}.reference: {reference!r} is not 'step' or 'constant_qbar'"
            )
        design = sc.get("design")
        extra = tuple(sc.get("extra_designs", ()))
        for d in (design, *extra):
            if d not in DESIGNS:
                raise ParameterFileError(f"{where}: {key}.design: {d!r} is not one of {DESIGNS}")
        for k in ("h_cmd", "horizon") + (("V_cmd",) if reference == "step" else ()):
            v = sc.get(k)
            ok = isinstance(v, int | float) and not isinstance(v, bool)
            if not ok or not math.isfinite(v) or abs(v) > 1e300:  # math: no overflow on big ints
                raise ParameterFileError(
                    f"{where}: {key}.{k}: expected a finite number, got {short_value(v)}"
                )
        if not sc["horizon"] > 0:
            raise ParameterFileError(f"{where}: {key}.horizon: must be > 0")
        out[number] = Scenario(
            number=number,
            title=str(sc.get("title", "")),
            reference=reference,
            V_cmd=float(sc["V_cmd"]) if reference == "step" else None,
            h_cmd=float(sc["h_cmd"]),
            design=design,
            extra_designs=extra,
            horizon=float(sc["horizon"]),
            figures=str(sc.get("figures", "")),
            **consts,
        )
    if not out:
        raise ParameterFileError(f"{where}: scenario: no scenarios defined")
    return dict(sorted(out.items()))


@dataclass(frozen=True)
class RunSpec:
    """What to simulate: scenario, uncertainty case, design, gains, engine.

    Attributes
    ----------
    scenario : int
    case : str
        ``I``, ``II`` or ``nominal``.
    design : str or None
        Default: the scenario's design.
    gains : str
        Gain-set name (``paper``, ``retuned``) or file.
    engine : str
        ``adaptive`` (the default, as in the commands, the scenario batches and the Monte
        Carlo campaigns), ``fixed-step`` or ``control`` (:data:`ENGINES`; ``fast`` is read
        as ``fixed-step``).
    horizon : float or None
        Override of the scenario's horizon [s].
    step : float
        Step of the fixed-step engine [s] (default 2 ms; ignored by the others).
    dt_out : float
        Output interval [s].
    sigma0 : float or None
        Initial value of both sigma states (default: the gain set's, 0).
    uncertainty : UncertaintySample or None
        An explicit plant perturbation (Monte Carlo); overrides ``case``'s deterministic
        directions (``case`` then only labels the run).
    """

    scenario: int
    case: str
    design: str | None = None
    gains: str = "paper"
    engine: str = "adaptive"
    horizon: float | None = None
    step: float = DEFAULT_STEP
    dt_out: float = 0.05
    sigma0: float | None = None
    uncertainty: UncertaintySample | None = None
    rtol: float = DEFAULT_RTOL
    atol: float | None = None

    def __post_init__(self) -> None:
        if self.engine in ENGINE_ALIASES:
            object.__setattr__(self, "engine", ENGINE_ALIASES[self.engine])

    def refined(self) -> RunSpec | None:
        """The run of the convergence check: a tenth of the tolerances (adaptive engine),
        half the step (fixed-step engine); None for the python-control engine."""
        from dataclasses import replace

        if self.engine == "adaptive":
            atol = None if self.atol is None else self.atol / 10
            return replace(self, rtol=self.rtol / 10, atol=atol)
        if self.engine == "fixed-step":
            return replace(self, step=self.step / 2)
        return None

    def label(self, scenarios: dict[int, Scenario] | None = None) -> str:
        """A file-system-friendly name, e.g. ``s1_caseI_constrained_paper``."""
        from fahv_analysis.system.designs import design_label

        design = design_label(self.design or (scenarios or load_scenarios())[self.scenario].design)
        gname = Path(self.gains).stem if self.gains not in ("paper", "retuned") else self.gains
        extra = "" if self.sigma0 is None else f"_sigma0-{self.sigma0:g}"
        eng = "" if self.engine == "adaptive" else f"_{self.engine}"
        step = ""
        if self.engine == "fixed-step" and self.step != DEFAULT_STEP:
            step = f"_step{self.step:g}"
        if self.engine == "adaptive" and (self.rtol != DEFAULT_RTOL or self.atol is not None):
            step = f"_rtol{self.rtol:g}" + ("" if self.atol is None else f"_atol{self.atol:g}")
        unc = "" if self.uncertainty is None else f"_{self.uncertainty.label.replace(' ', '-')}"
        return f"s{self.scenario}_case{self.case}_{design}_{gname}{extra}{eng}{step}{unc}"

    def validate(self, scenarios: dict[int, Scenario]) -> None:
        """Check every field before anything is computed.

        Besides names and signs, the cost of a run is bounded: at most
        :data:`MAX_STEPS` fast-engine steps (``horizon / step``) and
        :data:`MAX_OUTPUT_SAMPLES` output samples (``horizon / dt_out``).

        Raises
        ------
        BadInput
            (a ``ValueError``) naming the offending field and its value.
        """
        if self.scenario not in scenarios:
            raise BadInput(f"unknown scenario {self.scenario!r}; have {sorted(scenarios)}")
        if self.case not in CASE_SIZES:
            raise BadInput(f"unknown case {self.case!r}; expected one of {list(CASE_SIZES)}")
        if self.design is not None and self.design not in ALL_DESIGNS:
            from fahv_analysis.system.designs import resolve_design

            resolve_design(self.design)  # a registered name or a file/module (BadInput)
        if self.engine not in ENGINES:
            raise BadInput(f"unknown engine {self.engine!r}; expected one of {ENGINES}")
        for name in ("step", "dt_out", "horizon", "sigma0", "rtol", "atol"):
            v = getattr(self, name)
            if v is None and name in ("horizon", "sigma0", "atol"):
                continue
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise BadInput(f"{name} must be a finite number, got {short_value(v)}")
            if name in ("rtol", "atol") and not 1e-13 <= v <= 0.1:
                raise BadInput(f"{name} must be in [1e-13, 0.1], got {v!r}")
            if name != "sigma0" and not v > 0:
                raise BadInput(f"{name} must be > 0 s, got {v!r}")
        horizon = scenarios[self.scenario].horizon if self.horizon is None else self.horizon
        if self.engine == "fixed-step" and horizon / self.step > MAX_STEPS * (1 + 1e-9):
            raise BadInput(
                f"horizon / step = {horizon:g} s / {self.step:g} s = {horizon / self.step:.3g} "
                f"steps is too many: at most {MAX_STEPS:.0e} (about 20 us each: more than half "
                "an hour per run)"
            )
        if horizon / self.dt_out > MAX_OUTPUT_SAMPLES * (1 + 1e-9):
            raise BadInput(
                f"horizon / dt_out = {horizon:g} s / {self.dt_out:g} s = "
                f"{horizon / self.dt_out:.3g} output samples is too many: at most "
                f"{MAX_OUTPUT_SAMPLES:.0e} (the history of every state and signal is kept in "
                "memory and written to disk)"
            )


@dataclass
class ScenarioRun:
    """A finished run: its spec, the simulation and the metrics."""

    spec: RunSpec
    scenario: Scenario
    result: SimulationResult
    metrics: ScenarioMetrics | None = None
    wall_time_s: float = 0.0
    sgn_Q_record: str = ""


def plugin_gains(gains: str) -> str | None:
    """The gain argument of a plug-in design: ``None`` (its default) for the default name
    ``paper``, else the file or name given."""
    return None if gains == "paper" else gains


#: one-entry caches of what every run of a campaign shares (the nominal model's trim and
#: the controller configuration): ``(key objects..., value)``, hits by identity of the
#: frozen parameter and gain objects (a campaign's worker reuses them for all its runs)
_TRIM_CACHE: list[tuple[Any, ...]] = []
_CONFIG_CACHE: list[tuple[Any, ...]] = []


def nominal_trim(params: ParameterSet) -> Any:
    """The Table-2 trim of the nominal model of ``params`` (computed once per parameter
    object: :class:`~fahv_analysis.params.ParameterSet` is frozen).

    Parameters
    ----------
    params : ParameterSet
        Nominal vehicle parameters.

    Returns
    -------
    TrimResult
        :func:`~fahv_analysis.trim.trim_level_flight` at the nominal ``V``, ``h``,
        ``gamma``.
    """
    if _TRIM_CACHE and _TRIM_CACHE[0][0] is params:
        return _TRIM_CACHE[0][1]
    nom = params.nominal
    trim = trim_level_flight(nom.V, nom.h, nom.gamma, params)
    _TRIM_CACHE[:] = [(params, trim)]
    return trim


def _controller_config(design: str, gains: GainSet, params: ParameterSet) -> Any:
    """:func:`~fahv_analysis.system.closed_loop.controller_config`, once per (design, gain
    object, parameter object): all frozen, so the configuration is the same."""
    if _CONFIG_CACHE:
        d, g, p, cfg = _CONFIG_CACHE[0]
        if d == design and g is gains and p is params:
            return cfg
    cfg = controller_config(design, gains, params)
    _CONFIG_CACHE[:] = [(design, gains, params, cfg)]
    return cfg


def scenario_closed_loop(
    spec: RunSpec,
    params: ParameterSet,
    gains: GainSet,
    scenarios: dict[int, Scenario] | None = None,
) -> ClosedLoop:
    """The closed loop of a run: perturbed plant, nominal controller configuration.

    Parameters
    ----------
    spec : RunSpec
        The run.
    params : ParameterSet
        Nominal parameters (perturbed by the run's case for the plant).
    gains : GainSet
        Controller gains.
    scenarios : dict of int to Scenario, optional
        Default: :func:`load_scenarios`.
    """
    scenarios = load_scenarios() if scenarios is None else scenarios
    spec.validate(scenarios)
    sc = scenarios[spec.scenario]
    design = spec.design or sc.design
    sample = spec.uncertainty if spec.uncertainty is not None else uncertainty_case(spec.case)
    plant = perturb_parameters(params, sample)
    if design not in ALL_DESIGNS:  # a plug-in design (system.designs): its own gain file
        from fahv_analysis.system.designs import build_design

        return build_design(
            design,
            params,
            plugin_gains(spec.gains),
            plant_params=plant,
            reference=sc.reference,
            omega_f=sc.omega_f,
            zeta_f=sc.zeta_f,
            qbar_c=sc.qbar_c,
        ).closed_loop
    cfg = _controller_config(design, gains, params)
    return build_closed_loop(
        design,
        plant,
        gains,
        nominal_params=params,
        reference=sc.reference,
        omega_f=sc.omega_f,
        zeta_f=sc.zeta_f,
        qbar_c=sc.qbar_c,
        config=cfg,
    )


def run_scenario(
    spec: RunSpec,
    params: ParameterSet | None = None,
    gains: GainSet | None = None,
    scenarios: dict[int, Scenario] | None = None,
) -> ScenarioRun:
    """Simulate one run from the Table-2 trim of the nominal model.

    Parameters
    ----------
    spec : RunSpec
        What to run.
    params : ParameterSet, optional
        Nominal vehicle parameters (the plant is perturbed by ``spec.case``).
    gains : GainSet, optional
        Default: ``load_gains(spec.gains)``.
    scenarios : dict of int to Scenario, optional
        Default: :func:`load_scenarios`.

    Returns
    -------
    ScenarioRun
        With the time histories and the metrics (a diverged run is a result, not an error).
    """
    from fahv_analysis.simulation.engines.adaptive import simulate_adaptive
    from fahv_analysis.simulation.engines.control_engine import simulate_control
    from fahv_analysis.simulation.engines.fast import simulate_fast
    from fahv_analysis.simulation.metrics import scenario_metrics

    params = default_parameters() if params is None else params
    scenarios = load_scenarios() if scenarios is None else scenarios
    design = spec.design or scenarios[spec.scenario].design
    if gains is None and design in ALL_DESIGNS:
        gains = load_gains(spec.gains)
    cl = scenario_closed_loop(spec, params, gains, scenarios)
    sc = scenarios[spec.scenario]
    trim = nominal_trim(params)
    if not trim.ok:
        raise NotTrimmable(f"the nominal Table-2 trim failed: {trim.reason}")
    x0 = cl.initial_state(trim.state, sigma_phi=spec.sigma0, sigma_delta_e=spec.sigma0)
    horizon = sc.horizon if spec.horizon is None else spec.horizon
    t0 = time.perf_counter()
    # a plug-in design without compiled kernels runs on the python-control engine (the
    # result's ``engine`` field says which engine ran)
    compiled = cl.interface is None or cl.interface.compiled
    if spec.engine == "adaptive" and compiled:
        atol = None if spec.atol is None else spec.atol * cl.state_scales
        res = simulate_adaptive(
            cl, x0, sc.commands(), horizon, rtol=spec.rtol, atol=atol, dt_out=spec.dt_out
        )
    elif spec.engine == "fixed-step" and compiled:
        res = simulate_fast(cl, x0, sc.commands(), horizon, step=spec.step, dt_out=spec.dt_out)
    else:
        res = simulate_control(cl, x0, sc.commands(), horizon, dt_out=spec.dt_out)
    wall = time.perf_counter() - t0
    metrics = scenario_metrics(res, cl, sc, wall_time_s=wall)
    record = cl.config.sgn_Q_record if cl.config is not None else ""
    return ScenarioRun(spec, sc, res, metrics, wall, record)


def spec_dict(spec: RunSpec) -> dict[str, Any]:
    """Plain-data form of a spec (for JSON and cache keys)."""
    return asdict(spec)
