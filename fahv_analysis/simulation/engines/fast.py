"""The fast engine: the closed-loop right-hand side generated from the interconnect
(:mod:`fahv_analysis.system.compiled`) integrated by a compiled, fixed-step, L-stable
implicit method with event location (the kernels in :mod:`.sdirk`, compiled per loop).

Integrator
    The three-stage, third-order, stiffly accurate, L-stable SDIRK method of Alexander
    (1977) (gamma = 0.43586652150845899). Stages are solved by Newton's method with a
    frozen finite-difference Jacobian (refreshed every ``jacobian_every`` steps, after an
    event and whenever Newton converges slowly) and one LU factorisation of
    ``I - h gamma J``. L-stability damps the very fast modes of this loop (the velocity
    loop with the controller's unit-gain assumption reaches thousands of rad/s) and the
    step is chosen for accuracy, not stability. A step whose Newton iteration fails even
    with a fresh Jacobian is halved (down to 2^-40 of the nominal step).

Nonsmooth closed loop
    The saturations (21), (22), the dead bands of (32), (69) and the bands of the printed
    auxiliary systems (30), (67) are switching surfaces. Each step integrates with the
    branches held (a smooth vector field); when a branch at the end of a step differs, the
    crossing is located (Illinois method on the step fraction, with bisection where the
    implicit stage has no solution past the crossing) and the step is cut there. At a band
    crossing of the printed sigma, sigma is set to +-psi and frozen (SPEC 4 item 5,
    erratum E13): an explicit method steps across the band and manufactures sigma.

The output grid is exact: steps end on every output time.
"""

from __future__ import annotations

import time

import numpy as np

from fahv_analysis.simulation.engines import sdirk
from fahv_analysis.simulation.engines.result import SimulationEvent, SimulationResult
from fahv_analysis.system.closed_loop import LOGGED_SIGNALS, ClosedLoop
from fahv_analysis.system.compiled import CompiledLoop, compile_closed_loop


def state_scales(compiled: CompiledLoop) -> np.ndarray:
    """Typical magnitude of every state (absolute tolerances and finite-difference steps),
    as the blocks declare them."""
    return compiled.state_scales


def logged_signals(compiled: CompiledLoop, sig: np.ndarray) -> np.ndarray:
    """The columns :data:`~fahv_analysis.system.closed_loop.LOGGED_SIGNALS` of signal rows
    ``sig`` (n, n_signals) of the compiled loop (zero where the loop has no such signal).

    Parameters
    ----------
    compiled : CompiledLoop
        The loop whose signal vector ``sig`` holds.
    sig : ndarray, shape (n, n_signals)
        Signal rows.
    """
    out = np.zeros((sig.shape[0], len(LOGGED_SIGNALS)), dtype=sig.dtype)
    names = compiled.signal_names
    for k, name in enumerate(LOGGED_SIGNALS):
        if name in names:
            out[:, k] = sig[:, names.index(name)]
    return out


#: the kernels of :mod:`.sdirk` compiled per generated loop: loop module name -> module
_SPECIALIZED: dict[str, object] = {}


def simulate_fast(
    cl: ClosedLoop,
    x0: np.ndarray,
    u: np.ndarray,
    t_end: float,
    *,
    step: float = 1e-3,
    dt_out: float = 0.01,
    rtol: float = 1e-9,
    jacobian_every: int = 50,
    max_newton: int = 8,
    max_events: int = 100_000,
    compiled: CompiledLoop | None = None,
) -> SimulationResult:
    """Simulate the closed loop with the fast engine.

    Parameters
    ----------
    cl : ClosedLoop
        The closed loop (its compiled form is built unless ``compiled`` is given).
    x0 : array_like
        Initial interconnect state (:meth:`ClosedLoop.initial_state`).
    u : array_like
        Constant interconnect input (the step commands).
    t_end : float
        Final time [s].
    step : float
        Integration step [s] (the nominal fixed step; cut at events and output times).
    dt_out : float
        Output interval [s]; ``t_end`` should be a multiple of it.
    rtol : float
        Newton tolerance, relative (absolute: ``rtol`` times the state scales).
    jacobian_every : int
        Steps between Jacobian refreshes.
    max_newton : int
        Newton iterations per implicit stage; a stage that has not converged by then is
        retried with a fresh Jacobian, then with halved steps (``stats["failed_newton"]``).
    max_events : int
        Most switching events stored in ``events`` (later ones are still located and
        counted in ``stats["events"]``).
    compiled : CompiledLoop, optional
        ``compile_closed_loop(cl)``, reused across runs.

    Returns
    -------
    SimulationResult
    """
    for name, v in (("t_end", t_end), ("step", step), ("dt_out", dt_out), ("rtol", rtol)):
        if not np.isfinite(v) or v <= 0:
            raise ValueError(f"simulate_fast: {name} must be finite and > 0, got {v!r}")
    cc = compile_closed_loop(cl) if compiled is None else compiled
    x0 = np.ascontiguousarray(x0, dtype=float)
    u = np.ascontiguousarray(u, dtype=float)
    if x0.shape != (cc.n_states,) or u.shape != (cc.n_inputs,):
        raise ValueError(
            f"x0/u shapes {x0.shape}/{u.shape}, expected ({cc.n_states},)/({cc.n_inputs},)"
        )
    n_out = int(round(t_end / dt_out)) + 1
    out_t = np.zeros(n_out)
    out_x = np.zeros((n_out, cc.n_states))
    out_sig = np.zeros((n_out, cc.n_signals))
    ev_t = np.zeros(max_events)
    ev_mode = np.zeros(max_events, dtype=np.int64)
    ev_old = np.zeros(max_events, dtype=np.int64)
    ev_new = np.zeros(max_events, dtype=np.int64)
    info = np.zeros(9, dtype=np.int64)
    xscale = state_scales(cc)
    atol = rtol * xscale
    engine = _SPECIALIZED.get(cc.module.__name__)
    if engine is None:  # once per process and loop (specializing hashes the template)
        engine = _SPECIALIZED[cc.module.__name__] = cc.specialize(sdirk)
    t_wall = time.perf_counter()
    engine._integrate(
        x0,
        u,
        0.0,
        float(step),
        n_out,
        float(dt_out),
        cc.p,
        xscale,
        atol,
        float(rtol),
        int(jacobian_every),
        int(max_newton),
        out_t,
        out_x,
        out_sig,
        ev_t,
        ev_mode,
        ev_old,
        ev_new,
        info,
    )
    wall = time.perf_counter() - t_wall
    k = int(info[2])
    n_ev = int(info[3])
    status = {sdirk.ST_OK: "ok", sdirk.ST_DIVERGED: "diverged", sdirk.ST_FAILED: "failed"}[
        int(info[0])
    ]
    message = ""
    if status == "diverged":
        message = f"diverged at t = {out_t[k - 1]:.4f} s: {cc.divergence_reasons[int(info[1])]}"
    elif status == "failed":
        message = f"integration failed near t = {out_t[k - 1]:.4f} s (Newton did not converge)"
    events = [
        SimulationEvent(
            float(ev_t[i]), cc.mode_names[int(ev_mode[i])], int(ev_old[i]), int(ev_new[i])
        )
        for i in range(min(n_ev, max_events))
    ]
    stats = {
        "steps": int(info[4]),
        "rhs_evaluations": int(info[5]),
        "jacobians": int(info[6]),
        "failed_newton": int(info[7]),
        "halvings": int(info[8]),
        "events": n_ev,
        "wall_time_s": wall,
        "step_s": float(step),
    }
    return SimulationResult(
        out_t[:k].copy(),
        out_x[:k].copy(),
        logged_signals(cc, out_sig[:k]),
        cc.state_names,
        LOGGED_SIGNALS,
        status,
        message,
        "fast",
        events,
        stats,
    )
