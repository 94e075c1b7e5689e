"""Benchmark of integrators on the same compiled closed loop (issue 15).

    python benchmarks/bench_engines.py --quick      # 5-s and 30-s horizons (development)
    python benchmarks/bench_engines.py              # + the 300-s runs and the sweep

Scenario 1, case II, retuned gains, from the Table-2 trim. Every integrator calls the
same compiled right-hand side (the loop generated from the interconnect):

- ``fixed-step``: today's fast engine (fixed-step SDIRK3, branches held per step, events
  located), in numba, no Python callback;
- ``adaptive``: the error-controlled engine (ESDIRK3(2), exact Jacobian, events located),
  in numba, no Python callback;
- scipy ``solve_ivp`` LSODA, BDF, Radau with the exact (complex-step) Jacobian as ``jac``,
  the compiled RHS through a Python callback (a numba closure: the cheapest callback),
  branches following the state (the saturations are kinks of the vector field), the
  saturation crossings located by ``events``;
- SUNDIALS CVODE (BDF) through scikit-sundae, same callbacks, its own root finding;
- python-control ``input_output_response`` on the interconnect (LSODA at the same
  tolerances; 5 s and 30 s only: it is slow).
Runs shorter than 5 s are timed three times and the fastest kept (the machine is shared).

The printed sigma starts at 0, inside its band (frozen there), so following the state's
branches is the same vector field as holding them; no band crossing occurs.

Reported for each: wall time (callback compilation excluded), RHS and Jacobian
evaluations, and the error against the reference (scipy Radau at rtol 1e-10; its distance
to the adaptive engine at rtol 1e-9 and, up to 30 s, to the fixed-step engine at h/8 =
0.25 ms is reported: over 300 s the fixed-step engine at h/8 is still 1.2e-3 ft/s from
its run at h/16, too coarse for a reference) in
max_t |z_V - z_V,ref| [ft/s], max_t |z_h - z_h,ref| [ft] (z_h = h - h_d), the peaks
max|z_V|, max|z_h|, and the saturation times (per limit surface, the largest distance from
a crossing to the nearest crossing of the other run, and the crossing counts).
Writes ``benchmarks/results/engines.json`` and ``engines_work_precision.png``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from typing import Any

import numpy as np
from _timing import RESULTS, record

DT_OUT = 0.05
SURFACES = ("phi upper", "phi lower", "delta_e upper", "delta_e lower")


# ---------------------------------------------------------------- the loop
def setup() -> dict[str, Any]:
    from fahv_analysis.params import default_parameters
    from fahv_analysis.params.gains import load_gains
    from fahv_analysis.simulation.engines import adaptive
    from fahv_analysis.simulation.scenarios import RunSpec, load_scenarios, scenario_closed_loop
    from fahv_analysis.system.compiled import compile_closed_loop
    from fahv_analysis.trim import trim_level_flight

    params = default_parameters()
    sc = load_scenarios()
    spec = RunSpec(1, "II", gains="retuned")
    cl = scenario_closed_loop(spec, params, load_gains("retuned"), sc)
    nom = params.nominal
    trim = trim_level_flight(nom.V, nom.h, nom.gamma, params)
    x0 = cl.initial_state(trim.state)
    u = sc[1].commands()
    cc = compile_closed_loop(cl)
    return {
        "cl": cl,
        "cc": cc,
        "ctx": cc.p,
        "engine": cc.specialize(adaptive),
        "x0": x0,
        "u": u,
        "scales": cc.state_scales,
        # the four saturation surfaces, in the order of SURFACES
        "sat": np.array(
            [
                [s.label for s in cc.surfaces].index(f"{c} at its {side} limit")
                for c in ("phi_c", "delta_e_c")
                for side in ("upper", "lower")
            ]
        ),
        "iV": cc.state_names.index("plant_V"),
        "ih": cc.state_names.index("plant_h"),
    }


def callbacks(S: dict[str, Any]):
    """numba closures over the loop's arrays: f(x, xdot, sig), jac(x, J), sw(x, f, sig, w)."""
    import numba

    cc = S["cc"]
    ctx, u = S["ctx"], S["u"]
    auto = cc.auto_modes()
    rhs, surface_values, _jacobian = cc.rhs, cc.module.surface_values, S["engine"]._jacobian

    @numba.njit
    def f(x, xdot, sig):
        rhs(x, u, ctx, auto, xdot, sig)

    @numba.njit
    def jac(x, J):
        _jacobian(x, u, ctx, auto, J)

    @numba.njit
    def sw(x, f0, sig, w):
        rhs(x, u, ctx, auto, f0, sig)
        surface_values(x, u, ctx, sig, w)

    n = len(S["x0"])
    xd, sg, J = np.zeros(n), np.zeros(cc.n_signals), np.zeros((n, n))
    w = np.zeros(cc.n_surfaces)
    f(S["x0"], xd, sg)
    jac(S["x0"], J)
    sw(S["x0"], xd, sg, w)
    return f, jac, sw


def histories(S, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """z_V [ft/s] and z_h [ft] along states X (rows) from the loop's signals."""
    cc = S["cc"]
    auto = cc.auto_modes()
    n = X.shape[1]
    xd, sg = np.zeros(n), np.zeros(cc.n_signals)
    izv, ihd = cc.signal_index("z_V"), cc.signal_index("h_d")
    zv, zh = np.empty(len(X)), np.empty(len(X))
    for k, x in enumerate(X):
        cc.rhs(np.ascontiguousarray(x), S["u"], S["ctx"], auto, xd, sg)
        zv[k] = sg[izv]
        zh[k] = x[S["ih"]] - sg[ihd]
    return zv, zh


def engine_crossings(events) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {s: [] for s in SURFACES}
    for e in events:
        if not e.kind.startswith("saturation"):
            continue
        inp = e.kind.split()[-1]
        pair = {e.old, e.new}
        if 1 in pair:
            out[f"{inp} upper"].append(e.time)
        if -1 in pair:
            out[f"{inp} lower"].append(e.time)
    return out


def _record(name, settings, horizon, wall, nfev, njev, steps, status, X, S, crossings):
    zv, zh = histories(S, X)
    return {
        "name": name,
        "settings": settings,
        "horizon_s": horizon,
        "wall_s": wall,
        "rhs_evaluations": int(nfev),
        "jacobian_evaluations": int(njev),
        "steps": None if steps is None else int(steps),
        "status": status,
        "_zv": zv,
        "_zh": zh,
        "_cross": crossings,
    }


# ---------------------------------------------------------------- the integrators
def run_fixed(S, horizon: float, step: float = 2e-3, rtol: float = 1e-9) -> dict:
    from fahv_analysis.simulation.engines.fast import simulate_fast

    t = time.perf_counter()
    r = simulate_fast(S["cl"], S["x0"], S["u"], horizon, step=step, dt_out=DT_OUT, rtol=rtol,
                      compiled=S["cc"])  # fmt: skip
    wall = time.perf_counter() - t
    st = r.stats
    return _record("fixed-step", {"step_s": step, "newton_rtol": rtol}, horizon, wall,
                   st["rhs_evaluations"], st["jacobians"], st["steps"], r.status, r.x, S,
                   engine_crossings(r.events))  # fmt: skip


def run_adaptive(S, horizon: float, rtol: float = 1e-6) -> dict:
    from fahv_analysis.simulation.engines.adaptive import simulate_adaptive

    t = time.perf_counter()
    r = simulate_adaptive(S["cl"], S["x0"], S["u"], horizon, rtol=rtol, dt_out=DT_OUT,
                          compiled=S["cc"])  # fmt: skip
    wall = time.perf_counter() - t
    st = r.stats
    return _record("adaptive", {"rtol": rtol}, horizon, wall, st["rhs_evaluations"],
                   st["jacobians"], st["steps"], r.status, r.x, S,
                   engine_crossings(r.events))  # fmt: skip


class _Counted:
    def __init__(self, S, cb):
        self.f, self.jac, self.sw = cb
        n = len(S["x0"])
        self.n = n
        self.nf = self.nj = 0
        self.sig = np.zeros(S["cc"].n_signals)
        self.w = np.zeros(S["cc"].n_surfaces)
        self.sat = S["sat"]
        self.f0 = np.zeros(n)
        self._wx = None

    def rhs(self, t, x):
        self.nf += 1
        xd = np.empty(self.n)
        self.f(x, xd, self.sig)
        return xd

    def jacobian(self, t, x):
        self.nj += 1
        J = np.empty((self.n, self.n))
        self.jac(np.ascontiguousarray(x), J)
        return J

    def switch(self, t, x, k):
        # the four saturation functions share one evaluation per state
        if self._wx is None or self._wx[0] != t or not np.array_equal(self._wx[1], x):
            self.sw(np.ascontiguousarray(x), self.f0, self.sig, self.w)
            self._wx = (t, np.array(x))
        return self.w[self.sat[k]]


def run_scipy(S, cb, horizon: float, method: str, rtol: float = 1e-6) -> dict:
    from scipy.integrate import solve_ivp

    c = _Counted(S, cb)
    events = []
    for k in range(4):

        def ev(t, x, k=k):
            return c.switch(t, x, k)

        events.append(ev)
    T = np.arange(int(round(horizon / DT_OUT)) + 1) * DT_OUT
    t = time.perf_counter()
    sol = solve_ivp(c.rhs, (0.0, T[-1]), S["x0"], method=method, t_eval=T, rtol=rtol,
                    atol=rtol * S["scales"], jac=c.jacobian, events=events)  # fmt: skip
    wall = time.perf_counter() - t
    cross = {s: [float(v) for v in sol.t_events[k]] for k, s in enumerate(SURFACES)}
    return _record(f"scipy {method}", {"rtol": rtol, "atol": "rtol * state scales"}, horizon,
                   wall, sol.nfev, sol.njev, None, "ok" if sol.success else sol.message,
                   sol.y.T, S, cross)  # fmt: skip


def run_cvode(S, cb, horizon: float, rtol: float = 1e-6) -> dict:
    from sksundae.cvode import CVODE

    f, jac, sw = cb
    n = len(S["x0"])
    sig, w, f0 = np.zeros(S["cc"].n_signals), np.zeros(S["cc"].n_surfaces), np.zeros(n)
    sat = S["sat"]
    Jw = np.zeros((n, n))

    def rhsfn(t, y, yp):
        f(y, yp, sig)

    def jacfn(t, y, yp, JJ):
        jac(y, Jw)
        JJ[:, :] = Jw

    def eventsfn(t, y, events):
        sw(y, f0, sig, w)
        events[:] = w[sat]

    eventsfn.terminal = [False] * 4
    T = np.arange(int(round(horizon / DT_OUT)) + 1) * DT_OUT
    solver = CVODE(rhsfn, method="BDF", rtol=rtol, atol=rtol * S["scales"], jacfn=jacfn,
                   eventsfn=eventsfn, num_events=4, max_num_steps=100000)  # fmt: skip
    if not _CVODE_WARM:  # numba compiles the callbacks for SUNDIALS' read-only arrays once
        solver.solve(T[:3], S["x0"])
        _CVODE_WARM.append(True)
    t = time.perf_counter()
    sol = solver.solve(T, S["x0"])
    wall = time.perf_counter() - t
    cross: dict[str, list[float]] = {s: [] for s in SURFACES}
    if sol.t_events is not None:
        for te, ie in zip(sol.t_events, sol.i_events, strict=True):
            for k in np.flatnonzero(ie):
                cross[SURFACES[k]].append(float(te))
    return _record("SUNDIALS CVODE (scikit-sundae)", {"rtol": rtol, "method": "BDF"}, horizon,
                   wall, sol.nfev, sol.njev, None, "ok" if sol.success else sol.message,
                   sol.y, S, cross)  # fmt: skip


_CVODE_WARM: list = []


def run_control(S, horizon: float, rtol: float = 1e-6) -> dict:
    import control

    sys_ = S["cl"].system
    T = np.arange(int(round(horizon / DT_OUT)) + 1) * DT_OUT
    U = np.tile(S["u"][:, None], (1, T.size))
    t = time.perf_counter()
    resp = control.input_output_response(
        sys_, T, U, S["x0"], solve_ivp_method="LSODA", return_x=True,
        solve_ivp_kwargs={"rtol": rtol, "atol": rtol * S["scales"]},
    )  # fmt: skip
    wall = time.perf_counter() - t
    return _record("python-control input_output_response", {"rtol": rtol, "method": "LSODA"},
                   horizon, wall, resp.nfev if hasattr(resp, "nfev") else -1, 0, None,
                   "ok" if resp.success else resp.message, resp.states.T, S,
                   {s: [] for s in SURFACES})  # fmt: skip


def best(fn, budget_s: float = 5.0, repeat: int = 3) -> dict:
    """The run of ``fn`` with the least wall time over ``repeat`` runs when one takes less
    than ``budget_s`` (the machine is shared: the best of three filters others' load)."""
    rec = fn()
    n = 1
    while n < repeat and rec["wall_s"] < budget_s:
        again = fn()
        n += 1
        if again["wall_s"] < rec["wall_s"]:
            rec = again
    rec["timed_runs"] = n
    return rec


# ---------------------------------------------------------------- errors
def _hausdorff(a: list[float], b: list[float]) -> float:
    if not a and not b:
        return 0.0
    if not a or not b:
        return float("inf")
    A, B = np.asarray(a), np.asarray(b)
    d = np.abs(A[:, None] - B[None, :])
    return float(max(d.min(axis=1).max(), d.min(axis=0).max()))


def add_errors(rec: dict, ref: dict, with_crossings: bool = True) -> dict:
    n = min(len(rec["_zv"]), len(ref["_zv"]))
    zv, zvr = rec["_zv"][:n], ref["_zv"][:n]
    zh, zhr = rec["_zh"][:n], ref["_zh"][:n]
    rec["error"] = {
        "samples_compared": n,
        "max_abs_z_V_difference_ftps": float(np.max(np.abs(zv - zvr))),
        "max_abs_z_h_difference_ft": float(np.max(np.abs(zh - zhr))),
        "peak_abs_z_V_ftps": float(np.max(np.abs(zv))),
        "peak_abs_z_V_error_ftps": float(abs(np.max(np.abs(zv)) - np.max(np.abs(zvr)))),
        "peak_abs_z_h_ft": float(np.max(np.abs(zh))),
        "peak_abs_z_h_error_ft": float(abs(np.max(np.abs(zh)) - np.max(np.abs(zhr)))),
    }
    if with_crossings:
        per = {s: _hausdorff(rec["_cross"][s], ref["_cross"][s]) for s in SURFACES}
        rec["error"]["saturation_time_error_s"] = max(per.values())
        rec["error"]["saturation_time_error_per_surface_s"] = per
        rec["error"]["saturation_crossings"] = {s: len(rec["_cross"][s]) for s in SURFACES}
        rec["error"]["reference_saturation_crossings"] = {
            s: len(ref["_cross"][s]) for s in SURFACES
        }
    return rec


def public(rec: dict) -> dict:
    return {k: v for k, v in rec.items() if not k.startswith("_")}


# ---------------------------------------------------------------- CPU-time ratio
def cpu_ratio_vs_control(S, horizon: float, rtol: float = 1e-6, repeat: int = 3) -> dict:
    """CPU time (``time.process_time``: this process only, so the other processes of a
    shared machine do not enter, unlike the wall times above) of the adaptive engine (least
    of ``repeat`` runs) and of python-control's ``input_output_response`` (one run) on the
    same interconnect, tolerances and output grid, side by side."""
    import control

    from fahv_analysis.simulation.engines.adaptive import simulate_adaptive

    T = np.arange(int(round(horizon / DT_OUT)) + 1) * DT_OUT
    U = np.tile(S["u"][:, None], (1, T.size))
    adaptive = []
    for _ in range(repeat):
        c = time.process_time()
        simulate_adaptive(S["cl"], S["x0"], S["u"], horizon, rtol=rtol, dt_out=DT_OUT,
                          compiled=S["cc"])  # fmt: skip
        adaptive.append(time.process_time() - c)
    c, w = time.process_time(), time.perf_counter()
    control.input_output_response(
        S["cl"].system, T, U, S["x0"], solve_ivp_method="LSODA",
        solve_ivp_kwargs={"rtol": rtol, "atol": rtol * S["scales"]},
    )  # fmt: skip
    pc, pw = time.process_time() - c, time.perf_counter() - w
    return {
        "horizon_s": horizon,
        "adaptive_cpu_s (least of the runs)": min(adaptive),
        "adaptive_cpu_s_runs": adaptive,
        "python_control_cpu_s": pc,
        "python_control_wall_s": pw,
        "ratio_cpu_time_python_control_over_adaptive": pc / min(adaptive),
        "load_average": list(os.getloadavg()),
    }


# ---------------------------------------------------------------- fixed costs
def fixed_costs(S, horizon: float = 5.0) -> dict:
    """Wall time [s] of every part of one short run (best of five; the machine is shared):
    what ``run_scenario`` does besides integrating, and the engine's own overhead (a run of
    one output interval)."""
    from fahv_analysis.params import default_parameters
    from fahv_analysis.params.gains import load_gains
    from fahv_analysis.simulation.engines.adaptive import simulate_adaptive
    from fahv_analysis.simulation.metrics import scenario_metrics
    from fahv_analysis.simulation.scenarios import (
        RunSpec,
        load_scenarios,
        nominal_trim,
        run_scenario,
        scenario_closed_loop,
    )
    from fahv_analysis.system.compiled import compile_closed_loop
    from fahv_analysis.trim import trim_level_flight

    params, gains, sc = default_parameters(), load_gains("retuned"), load_scenarios()
    spec = RunSpec(1, "II", gains="retuned", horizon=horizon, dt_out=DT_OUT)
    nom = params.nominal
    cl, x0, u, cc = S["cl"], S["x0"], S["u"], S["cc"]
    trim = trim_level_flight(nom.V, nom.h, nom.gamma, params)
    res = simulate_adaptive(cl, x0, u, horizon, dt_out=DT_OUT, compiled=cc)

    def t(fn) -> float:
        return best_of(fn, repeat=5)

    out = {
        "horizon_s": horizon,
        "build the closed loop (scenario_closed_loop, python-control interconnect)": t(
            lambda: scenario_closed_loop(spec, params, gains, sc)
        ),
        "nominal trim (trim_level_flight)": t(
            lambda: trim_level_flight(nom.V, nom.h, nom.gamma, params)
        ),
        "nominal trim, cached per parameter object (nominal_trim)": t(lambda: nominal_trim(params)),
        "initial state (ClosedLoop.initial_state, python-control static outputs)": t(
            lambda: cl.initial_state(trim.state)
        ),
        "generate + load the compiled loop (compile_closed_loop)": t(
            lambda: compile_closed_loop(cl)
        ),
        "engine call of one output interval (setup, first steps, result assembly)": t(
            lambda: simulate_adaptive(cl, x0, u, DT_OUT, dt_out=DT_OUT, compiled=cc)
        ),
        f"engine call of {horizon:g} s (the benchmark's adaptive run)": t(
            lambda: simulate_adaptive(cl, x0, u, horizon, dt_out=DT_OUT, compiled=cc)
        ),
        f"metrics of the {horizon:g}-s run (scenario_metrics)": t(
            lambda: scenario_metrics(res, cl, sc[1])
        ),
        f"run_scenario of {horizon:g} s (all of the above)": t(
            lambda: run_scenario(spec, params, gains, sc)
        ),
    }
    out["engine_steps"] = res.stats["steps"]
    out["engine_rhs_evaluations"] = res.stats["rhs_evaluations"]
    return out


def best_of(fn, repeat: int = 5) -> float:
    """Least wall time [s] of ``repeat`` calls of ``fn``."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


# ---------------------------------------------------------------- memory
# Peak memory of one run, in a fresh interpreter per engine. The child's own peak is
# VmHWM of /proc/self/status (the high-water mark of its address space). Its
# ru_maxrss is NOT: Linux keeps the larger of the parent's peak and the child's across
# fork/vfork + exec, so a child of this (large) benchmark process reports this process's
# peak (the 456 MB of the first measurement: this process's own ru_maxrss).
MEMORY = """
import json, resource, time, tracemalloc

def hwm():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")

from fahv_analysis.simulation.scenarios import RunSpec, run_scenario
after_imports = hwm()
spec = RunSpec(1, "II", gains="retuned", horizon={h}, engine="{engine}")
if {warm}:
    run_scenario(RunSpec(1, "II", gains="retuned", horizon=1.0, engine="{engine}"))
before_run = hwm()
tracemalloc.start()
run = run_scenario(spec)
traced_peak = tracemalloc.get_traced_memory()[1] / 2**20
tracemalloc.stop()
print(json.dumps({{"status": run.result.status, "engine_s": run.result.stats["wall_time_s"],
    "peak_rss_mb": hwm(), "rss_after_imports_mb": after_imports,
    "rss_before_run_mb": before_run, "python_heap_peak_of_the_run_mb": traced_peak,
    "ru_maxrss_mb (inherited from the parent, not this run's)":
        resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}}))
"""


def peak_memory(engine: str, horizon: float) -> dict:
    """Peak memory of one ``run_scenario`` (scenario 1, case II, retuned) of ``horizon`` s in
    a fresh interpreter: VmHWM [MB] (imports, closed loop, trim, run, metrics), the part
    before the run, and tracemalloc's peak of the Python heap (numpy arrays included)
    during the run."""
    code = MEMORY.format(h=horizon, engine=engine, warm=True)
    # warm the numba cache in a first process (compiling would count in the peak)
    subprocess.run([sys.executable, "-c", code.replace("horizon=" + repr(horizon), "horizon=1.0")],
                   capture_output=True, check=True)  # fmt: skip
    code = MEMORY.format(h=horizon, engine=engine, warm=False)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------- figure
def figure(sweep: list[dict], path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    names = sorted({r["name"] for r in sweep})
    for name in names:
        rs = sorted((r for r in sweep if r["name"] == name), key=lambda r: r["wall_s"])
        w = [r["wall_s"] for r in rs]
        axes[0].loglog(w, [max(r["error"]["max_abs_z_V_difference_ftps"], 1e-12) for r in rs],
                       "o-", label=name)  # fmt: skip
        axes[1].loglog(w, [max(r["error"]["saturation_time_error_s"], 1e-9) for r in rs],
                       "o-", label=name)  # fmt: skip
    axes[0].axhline(0.01, color="k", lw=0.8, ls="--")
    axes[1].axhline(0.01, color="k", lw=0.8, ls="--")
    axes[0].set(xlabel="wall time [s]", ylabel="max |z_V - z_V,ref| [ft/s]")
    axes[1].set(xlabel="wall time [s]", ylabel="saturation time error [s]")
    axes[0].legend(fontsize=7)
    h = sweep[0]["horizon_s"]
    fig.suptitle(f"Work-precision, scenario 1 case II retuned, {h:g} s (dashed: targets)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def targets(doc: dict) -> dict:
    """The issue's targets from this run's numbers (ratios of wall times in this run)."""
    out: dict[str, Any] = {}
    for key, block in doc["runs"].items():
        by = {r["name"]: r for r in block["engines"]}
        if "adaptive" not in by:
            continue
        a = by["adaptive"]
        e = a["error"]
        t: dict[str, Any] = {
            "adaptive_wall_s": a["wall_s"],
            "speedup_vs_fixed_step_2ms": by["fixed-step"]["wall_s"] / a["wall_s"],
            "speedup_vs_scipy_LSODA_rtol1e-6": by["scipy LSODA"]["wall_s"] / a["wall_s"],
            "adaptive_max_abs_z_V_difference_ftps": e["max_abs_z_V_difference_ftps"],
            "adaptive_saturation_time_error_s": e["saturation_time_error_s"],
            "adaptive_within_0.01_ftps_and_10_ms": bool(
                e["max_abs_z_V_difference_ftps"] <= 0.01 and e["saturation_time_error_s"] <= 0.01
            ),
            "fixed_step_within_0.01_ftps_and_10_ms": bool(
                by["fixed-step"]["error"]["max_abs_z_V_difference_ftps"] <= 0.01
                and by["fixed-step"]["error"]["saturation_time_error_s"] <= 0.01
            ),
        }
        pc = by.get("python-control input_output_response")
        if pc is not None:
            t["speedup_vs_python_control"] = pc["wall_s"] / a["wall_s"]
        cv = by.get("SUNDIALS CVODE (scikit-sundae)")
        if cv is not None:
            t["speedup_vs_cvode_rtol1e-6"] = cv["wall_s"] / a["wall_s"]
        out[key] = t
    return out


def memory_doc() -> dict:
    """Peak memory of one 300-s run per engine (fresh interpreters), and the target."""
    doc: dict[str, Any] = {e: peak_memory(e, 300.0) for e in ("adaptive", "fixed-step")}
    doc["target_mb"] = 300.0
    doc["within_target"] = all(doc[e]["peak_rss_mb"] <= 300.0 for e in ("adaptive", "fixed-step"))
    doc["method"] = (
        "VmHWM of a fresh interpreter running run_scenario(s1, II, retuned, 300 s) after a "
        "first process warmed the numba cache; ru_maxrss is inherited from the parent "
        "across fork + exec on Linux, so it shows the benchmark process's peak instead"
    )
    return doc


# ---------------------------------------------------------------- main
def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="5-s and 30-s horizons only")
    ap.add_argument("--control-horizon", type=float, default=5.0)
    ap.add_argument(
        "--control-also", type=float, nargs="*", default=[30.0],
        help="further horizons [s] with a python-control run (slow: minutes at 30 s)",
    )  # fmt: skip
    ap.add_argument(
        "--horizons", type=float, nargs="*", default=None,
        help="the horizons [s] instead of 5, 30 (and 300 without --quick)",
    )  # fmt: skip
    ap.add_argument(
        "--cpu-ratio-only", action="store_true",
        help="only the CPU-time ratio python-control / adaptive at --control-horizon "
        "(engines_cpu_ratio.json)",
    )  # fmt: skip
    ap.add_argument(
        "--memory-only", action="store_true",
        help="only the peak memory of one 300-s run per engine (engines_memory.json)",
    )  # fmt: skip
    args = ap.parse_args()
    if args.cpu_ratio_only:
        S = setup()
        run_adaptive(S, 1.0)  # the numba cache
        doc = {"cpu_time_ratio_vs_python_control": cpu_ratio_vs_control(S, args.control_horizon)}
        print(json.dumps(doc, indent=1))
        print(f"wrote {record('engines_cpu_ratio', doc)}")
        return
    if args.memory_only:
        doc = {"peak_memory_one_300s_run": memory_doc(),
               "this_process_peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
               / 1024}  # fmt: skip
        print(json.dumps(doc, indent=1))
        print(f"wrote {record('engines_memory', doc)}")
        return
    S = setup()
    t = time.perf_counter()
    cb = callbacks(S)
    compile_s = time.perf_counter() - t
    run_fixed(S, 1.0)  # warm the numba cache
    try:
        run_adaptive(S, 1.0)
        have_adaptive = True
    except ImportError:
        have_adaptive = False
    try:
        import sksundae  # noqa: F401

        have_cvode = True
    except ImportError:
        have_cvode = False
    horizons = [args.control_horizon, 30.0] + ([] if args.quick else [300.0])
    if args.horizons:
        horizons = args.horizons
    doc: dict[str, Any] = {
        "scenario": "1, case II, retuned gains, Table-2 trim",
        "reference": "scipy Radau at rtol 1e-10 (atol 1e-10 times the state scales)",
        "callback_compilation_s (not timed)": compile_s,
        "cvode_available": have_cvode,
        "runs": {},
    }

    def headline(h: float) -> list[dict]:
        recs = [best(lambda: run_fixed(S, h))]
        if have_adaptive:
            recs.append(best(lambda: run_adaptive(S, h)))
        for m in ("LSODA", "BDF", "Radau"):
            recs.append(best(lambda m=m: run_scipy(S, cb, h, m)))
        if have_cvode:
            recs.append(best(lambda: run_cvode(S, cb, h)))
        if h <= args.control_horizon or h in args.control_also:
            recs.append(run_control(S, h))
        return recs

    for h in horizons:
        ref = run_scipy(S, cb, h, "Radau", rtol=1e-10)
        checks = {"adaptive rtol 1e-9": add_errors(run_adaptive(S, h, rtol=1e-9), ref)["error"]}
        if h <= 30.0:  # 4 minutes at 300 s
            fine = run_fixed(S, h, step=2.5e-4, rtol=1e-10)
            checks["fixed-step h/8 = 0.25 ms"] = add_errors(fine, ref)["error"]
        recs = headline(h)
        for r in recs:
            add_errors(r, ref, with_crossings=not r["name"].startswith("python-control"))
        block: dict[str, Any] = {
            "reference": public(ref),
            "reference_cross_checks": checks,
            "engines": [public(r) for r in recs],
        }
        by = {r["name"]: r for r in recs}
        if have_adaptive:
            a = by["adaptive"]["wall_s"]
            block["ratios_wall_time_vs_adaptive"] = {
                n: r["wall_s"] / a for n, r in by.items() if n != "adaptive"
            }
        doc["runs"][f"{h:g}s"] = block
        print(json.dumps(block.get("ratios_wall_time_vs_adaptive", {}), indent=1), flush=True)
        if h == 30.0:
            sweep = []
            for step in (4e-3, 2e-3, 1e-3, 5e-4):
                sweep.append(best(lambda step=step, h=h: run_fixed(S, h, step=step)))
            if have_adaptive:
                for rtol in (1e-4, 1e-5, 1e-6, 1e-7, 1e-8):
                    sweep.append(best(lambda rtol=rtol, h=h: run_adaptive(S, h, rtol=rtol)))
            for m in ("LSODA", "BDF", "Radau"):
                for rtol in (1e-4, 1e-6, 1e-8):
                    fn = lambda m=m, rtol=rtol, h=h: run_scipy(S, cb, h, m, rtol=rtol)  # noqa: E731
                    sweep.append(best(fn))
            if have_cvode:
                for rtol in (1e-4, 1e-6, 1e-8):
                    sweep.append(best(lambda rtol=rtol, h=h: run_cvode(S, cb, h, rtol=rtol)))
            for r in sweep:
                add_errors(r, ref)
            doc["work_precision_30s"] = [public(r) for r in sweep]
            figure(sweep, RESULTS / "engines_work_precision.png")
    doc["targets"] = targets(doc)
    if have_adaptive:
        doc["cpu_time_ratio_vs_python_control"] = cpu_ratio_vs_control(S, args.control_horizon)
    if have_adaptive:
        doc["fixed_costs_of_one_short_run_s"] = fixed_costs(S, args.control_horizon)
    doc["peak_memory_one_300s_run"] = memory_doc()
    doc["this_process_peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    path = record("engines_quick" if args.quick or args.horizons else "engines", doc)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
