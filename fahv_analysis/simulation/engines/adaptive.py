"""The adaptive engine (default): the compiled closed loop integrated by an
error-controlled, L-stable ESDIRK method with event location, all in numba.

Integrator
    ESDIRK3(2)4L[2]SA, the implicit part of ARK3(2)4L[2]SA (Kennedy & Carpenter 2003,
    Appl. Numer. Math. 44, 139-181): four stages, the first explicit (the derivative at
    the step's start), three implicit stages with the same diagonal gamma = 0.4358665...,
    third order, stage order two, stiffly accurate and L-stable, with an embedded
    second-order solution. The difference of the two, filtered by ``(I - h gamma J)^-1``
    (Hairer & Wanner, Solving ODEs II, IV.8, so that stiff components do not inflate it),
    is the local error estimate; the step is accepted when its weighted max norm
    ``max_i |e_i| / (atol_i + rtol max(|x_i|, |x_i'|))`` is at most 1, and the next step is
    ``h * clip(0.9 err^(-1/3), 0.2, 5)``. Stages are solved by simplified Newton iterations
    with the exact (complex-step) Jacobian of the compiled loop, reused across steps and
    refreshed after every switching event, after a Newton failure and when Newton
    converges slowly; one LU factorisation of ``I - h gamma J`` per step size.

Nonsmooth closed loop
    The saturations (21), (22), the dead bands of (32), (69) and the bands of the printed
    auxiliary systems (30), (67) are switching surfaces. Every step integrates with the
    branches held (a smooth vector field). When a branch at the end of an accepted step
    differs from the held one, the first crossing is located on the step's cubic Hermite
    interpolant (Illinois method on the step fraction, to 1e-12 of the step), the step is
    redone to the crossing, and the branch switches there. At a band crossing of the
    printed sigma, sigma is set to +-psi and frozen (SPEC 4 item 5, erratum E13).

Outputs
    Every ``dt_out`` by the cubic Hermite interpolant of the step that covers it (third
    order, as the method), signals evaluated with the step's branches.

The user's knobs are ``rtol`` (relative, dimensionless) and ``atol`` (absolute, in each
state's unit; default ``rtol`` times the state's typical magnitude,
as the blocks declare it). The only coupling to the compiled loop is the interface
:mod:`fahv_analysis.system.loop_interface`: this module's kernels are compiled per
generated loop (:meth:`~fahv_analysis.system.compiled.CompiledLoop.specialize`).
"""

from __future__ import annotations

import sys
import time

import numpy as np

from fahv_analysis.kernel import kernel
from fahv_analysis.simulation.engines.fast import logged_signals
from fahv_analysis.simulation.engines.linalg import lu_factor, lu_solve
from fahv_analysis.simulation.engines.result import SimulationEvent, SimulationResult
from fahv_analysis.system.closed_loop import LOGGED_SIGNALS, ClosedLoop
from fahv_analysis.system.compiled import CompiledLoop, compile_closed_loop
from fahv_analysis.system.loop_interface import (
    AUTO,
    N_MODES,
    N_SIGNALS,
    divergence,
    enter_mode,
    modes_from_state,
    rhs,
    switch_function,
    transition,
)

# ESDIRK3(2)4L[2]SA (Kennedy & Carpenter 2003, ARK3(2)4L[2]SA, implicit tableau)
_G = 1767732205903.0 / 4055673282236.0
_A = np.array(
    [
        [0.0, 0.0, 0.0, 0.0],
        [_G, _G, 0.0, 0.0],
        [2746238789719.0 / 10658868560708.0, -640167445237.0 / 6845629431997.0, _G, 0.0],
        [
            1471266399579.0 / 7840856788654.0,
            -4482444167858.0 / 7529755066697.0,
            11266239266428.0 / 11593286722821.0,
            _G,
        ],
    ]
)
_C = _A.sum(axis=1)
_BHAT = np.array(
    [
        2756255671327.0 / 12835298489170.0,
        -10771552573575.0 / 22201958757719.0,
        9247589265047.0 / 10645013368117.0,
        2193209047091.0 / 5459859503100.0,
    ]
)
_E = _A[3] - _BHAT  # error weights

COMPLEX_STEP = 1e-30
#: Newton stopping constant (weighted norm, in units of the tolerance)
KAPPA = 0.05
#: accept a stage after one Newton iteration when the previous contraction says so and
#: the correction is at most this (tolerance units: the nonlinear term is then negligible)
FIRST_ITERATION = 10.0
#: start the Newton iterations from the previous step's extrapolated interpolant
PREDICTOR = True
#: weighted RMS norm (True) or max norm (False) of errors and Newton corrections
NORM_RMS = False

ST_OK, ST_DIVERGED, ST_FAILED, ST_EVENTS = 0, 1, 2, 3
#: entries of the info vector of the compiled loop
INFO = (
    "status",
    "reason",
    "outputs",
    "events",
    "steps",
    "rejected",
    "rhs_evaluations",
    "jacobians",
    "factorizations",
    "newton_failures",
    "interpolated_events",
)
N_INFO = len(INFO)
_I_STEPS, _I_REJ, _I_RHS, _I_JAC, _I_LU, _I_NF, _I_IEV = range(4, 11)


@kernel
def _factor(J, h, LU, piv, info):
    n = J.shape[0]
    hg = h * _G
    for i in range(n):
        for j in range(n):
            LU[i, j] = -hg * J[i, j]
        LU[i, i] += 1.0
    info[_I_LU] += 1
    return lu_factor(LU, piv)


@kernel
def _step(ctx, x, f0, u, h, modes, LU, piv, atol, rtol, K, R, Z, D, F, sig, info, xout, nst,
          xp, fp, hp):  # fmt: skip
    """One ESDIRK step of size ``h`` from ``(x, f0 = f(x))`` with the branches held.

    Returns the Newton contraction (>= 0) on success, -1 if Newton failed. ``K`` receives
    the stage derivatives (``K[3] = f(xout)``), ``xout`` the third-order solution. The
    iteration of a stage stops when ``eta |dZ| <= KAPPA`` (weighted norm, tolerance units),
    ``eta = theta / (1 - theta)`` from the contraction ``theta`` of the last iterations
    (kept in ``nst[0]`` across stages and steps, Hairer & Wanner IV.8). The iteration
    starts from the previous step's interpolant ``(xp, fp) -> (x, f0)`` of size ``hp``
    extrapolated to the stage time (``hp <= 0``: from the previous stage's derivative).
    """
    n = x.shape[0]
    hg = h * _G
    theta_max = 0.0
    for m in range(n):
        K[0, m] = f0[m]
    for i in range(1, 4):
        for m in range(n):
            s = x[m]
            for j in range(i):
                s += h * _A[i, j] * K[j, m]
            R[m] = s
            Z[m] = s + hg * K[i - 1, m]
        if hp > 0.0 and PREDICTOR:
            _hermite(xp, fp, x, f0, hp, 1.0 + _C[i] * h / hp, Z)
        converged = False
        dn_prev = 0.0
        eta = max(nst[0], 1e-16) ** 0.8
        for it in range(8):
            rhs(Z, u, ctx, modes, F, sig)
            info[_I_RHS] += 1
            for m in range(n):
                D[m] = R[m] + hg * F[m] - Z[m]
            lu_solve(LU, piv, D)
            dn = 0.0
            for m in range(n):
                Z[m] += D[m]
                e = abs(D[m]) / (atol[m] + rtol * abs(Z[m]))
                if not (e <= 1e300):
                    return -1.0
                if NORM_RMS:
                    dn += e * e
                elif e > dn:
                    dn = e
            if NORM_RMS:
                dn = np.sqrt(dn / n)
            if it > 0:
                theta = dn / dn_prev
                if theta > theta_max:
                    theta_max = theta
                if theta >= 0.9:
                    return -1.0
                eta = theta / (1.0 - theta)
                nst[0] = eta
            if (it > 0 or dn <= FIRST_ITERATION) and eta * dn <= KAPPA or dn < 1e-12:
                converged = True
                break
            dn_prev = dn
        if not converged:
            return -1.0
        for m in range(n):
            K[i, m] = (Z[m] - R[m]) / hg
    for m in range(n):
        xout[m] = Z[m]
    return theta_max


@kernel
def _jacobian(x, u, p, modes, J):
    """Exact ``J = d xdot / dx`` by complex steps of :func:`rhs` (complex-step safe)."""
    n = x.shape[0]
    xc = np.empty(n, dtype=np.complex128)
    uc = np.empty(u.shape[0], dtype=np.complex128)
    fc = np.empty(n, dtype=np.complex128)
    sc = np.empty(N_SIGNALS, dtype=np.complex128)
    for m in range(u.shape[0]):
        uc[m] = u[m]
    for j in range(n):
        for m in range(n):
            xc[m] = x[m]
        xc[j] = x[j] + 1j * COMPLEX_STEP
        rhs(xc, uc, p, modes, fc, sc)
        for m in range(n):
            J[m, j] = fc[m].imag / COMPLEX_STEP


@kernel
def _error_norm(x, xn, K, h, LU, piv, atol, rtol, D):
    n = x.shape[0]
    for m in range(n):
        s = 0.0
        for i in range(4):
            s += _E[i] * K[i, m]
        D[m] = h * s
    lu_solve(LU, piv, D)
    err = 0.0
    for m in range(n):
        sc = atol[m] + rtol * max(abs(x[m]), abs(xn[m]))
        e = abs(D[m]) / sc
        if not (e <= 1e300):
            return 1e300
        if NORM_RMS:
            err += e * e
        elif e > err:
            err = e
    if NORM_RMS:
        err = np.sqrt(err / n)
    return err


@kernel
def _hermite(x0, f0, x1, f1, h, th, out):
    """Cubic Hermite interpolant of one step at the step fraction ``th``."""
    t2 = th * th
    t3 = t2 * th
    h00 = 2.0 * t3 - 3.0 * t2 + 1.0
    h10 = t3 - 2.0 * t2 + th
    h01 = -2.0 * t3 + 3.0 * t2
    h11 = t3 - t2
    for m in range(x0.shape[0]):
        out[m] = h00 * x0[m] + h10 * h * f0[m] + h01 * x1[m] + h11 * h * f1[m]


@kernel
def _write_outputs(ctx, u, t, h, x0, f0, x1, f1, modes, t_out0, dt_out, n_out, k_out,
                   out_t, out_x, out_sig, xw, fw, sig, final):  # fmt: skip
    """Write the outputs in (t, t + h] (``final``: the last one, t + h, may round)."""
    while k_out < n_out:
        tk = t_out0 + k_out * dt_out
        if tk > t + h * (1.0 + 1e-12) and not (final and k_out == n_out - 1):
            break
        th = (tk - t) / h
        th = min(max(th, 0.0), 1.0)
        _hermite(x0, f0, x1, f1, h, th, xw)
        rhs(xw, u, ctx, modes, fw, sig)
        out_t[k_out] = tk
        for m in range(xw.shape[0]):
            out_x[k_out, m] = xw[m]
        for m in range(N_SIGNALS):
            out_sig[k_out, m] = sig[m]
        k_out += 1
    return k_out


@kernel
def _integrate(ctx, x0, u, t_end, dt_out, n_out, h0, h_max, atol, rtol, max_steps,
               out_t, out_x, out_sig, ev_t, ev_mode, ev_old, ev_new, info):  # fmt: skip
    """Compiled integration loop (module docstring); ``info`` as :data:`INFO`."""
    n = x0.shape[0]
    x = x0.copy()
    xn = np.empty(n)
    xe = np.empty(n)
    xw = np.empty(n)
    f0 = np.empty(n)
    f1 = np.empty(n)
    fw = np.empty(n)
    K = np.zeros((4, n))
    R = np.empty(n)
    Z = np.empty(n)
    D = np.empty(n)
    F = np.empty(n)
    sig = np.empty(N_SIGNALS)
    auto = np.full(N_MODES, AUTO, dtype=np.int64)
    J = np.empty((n, n))
    LU = np.empty((n, n))
    piv = np.empty(n, dtype=np.int64)
    nst = np.ones(1)
    xp = np.empty(n)
    fp = np.empty(n)
    hp = -1.0
    modes = np.empty(N_MODES, dtype=np.int64)
    newm = np.empty(N_MODES, dtype=np.int64)
    max_ev = ev_t.shape[0]
    n_ev = 0
    status = ST_OK
    reason = 0
    rhs(x, u, ctx, auto, f0, sig)
    modes_from_state(x, u, ctx, sig, modes)
    rhs(x, u, ctx, modes, f0, sig)
    info[_I_RHS] += 1
    out_t[0] = 0.0
    for m in range(n):
        out_x[0, m] = x[m]
    for m in range(N_SIGNALS):
        out_sig[0, m] = sig[m]
    k_out = 1
    t_stop = (n_out - 1) * dt_out
    _jacobian(x, u, ctx, modes, J)
    info[_I_JAC] += 1
    jac_fresh = True
    h = min(h0, h_max)
    h_lu = -1.0
    t = 0.0
    last_rejected = False
    while k_out < n_out:
        if info[_I_STEPS] + info[_I_REJ] >= max_steps:
            status = ST_FAILED
            break
        final = False
        if t + h >= t_stop - 1e-12 * max(1.0, t_stop):
            h = t_stop - t
            final = True
        if h < 1e-14 * max(1.0, t):
            status = ST_FAILED
            break
        if h != h_lu:
            if not _factor(J, h, LU, piv, info):
                status = ST_FAILED
                break
            h_lu = h
        theta = _step(ctx, x, f0, u, h, modes, LU, piv, atol, rtol, K, R, Z, D, F, sig, info,
                      xn, nst, xp, fp, hp)  # fmt: skip
        if theta < 0.0:
            info[_I_NF] += 1
            if not jac_fresh:
                _jacobian(x, u, ctx, modes, J)
                info[_I_JAC] += 1
                jac_fresh = True
                h_lu = -1.0
            else:
                h *= 0.25
            continue
        err = _error_norm(x, xn, K, h, LU, piv, atol, rtol, D)
        if err > 1.0:
            info[_I_REJ] += 1
            fac = max(0.2, 0.9 * err ** (-1.0 / 3.0))
            h *= fac
            last_rejected = True
            continue
        # accepted: K[3] = f(xn) with the held branches
        for m in range(n):
            f1[m] = K[3, m]
        h_acc = h
        # branch check at the end of the step
        rhs(xn, u, ctx, auto, fw, sig)
        info[_I_RHS] += 1
        transition(x, xn, u, ctx, sig, modes, newm)
        first = -1
        th_first = 2.0
        for q in range(N_MODES):
            if newm[q] == modes[q]:
                continue
            rhs(x, u, ctx, auto, fw, sig)
            ga = switch_function(q, modes[q], newm[q], x, x, u, ctx, sig)
            rhs(xn, u, ctx, auto, fw, sig)
            gb = switch_function(q, modes[q], newm[q], x, xn, u, ctx, sig)
            info[_I_RHS] += 2
            th = 1.0
            if ga != 0.0 and ga * gb < 0.0:
                a = 0.0
                b = 1.0
                side = 0
                for _it in range(100):
                    tr = b - gb * (b - a) / (gb - ga) if gb != ga else 0.5 * (a + b)
                    if not (a < tr < b):
                        tr = 0.5 * (a + b)
                    _hermite(x, f0, xn, f1, h, tr, xw)
                    rhs(xw, u, ctx, auto, fw, sig)
                    gt = switch_function(q, modes[q], newm[q], x, xw, u, ctx, sig)
                    info[_I_RHS] += 1
                    if gt * ga > 0.0:
                        a = tr
                        ga = gt
                        if side == -1:
                            gb *= 0.5
                        side = -1
                    else:
                        b = tr
                        gb = gt
                        if side == 1:
                            ga *= 0.5
                        side = 1
                    if b - a < 1e-12 or gt == 0.0:
                        break
                th = b
            elif ga == 0.0:
                th = 0.0
            if th < th_first:
                th_first = th
                first = q
        t_new = t + h
        target = newm[first] if first >= 0 else 0
        if first >= 0 and th_first < 1.0:
            # redo the step to the crossing
            he = max(th_first, 1e-12) * h
            ok = _factor(J, he, LU, piv, info)
            h_lu = he
            th2 = -1.0
            if ok:
                th2 = _step(ctx, x, f0, u, he, modes, LU, piv, atol, rtol, K, R, Z, D, F, sig,
                            info, xe, nst, xp, fp, hp)  # fmt: skip
            if th2 >= 0.0:
                for m in range(n):
                    f1[m] = K[3, m]
            else:
                info[_I_IEV] += 1  # Newton failed on the short step: use the interpolant
                _hermite(x, f0, xn, f1, h, th_first, xe)
                rhs(xe, u, ctx, modes, f1, sig)
                info[_I_RHS] += 1
            for m in range(n):
                xn[m] = xe[m]
            t_new = t + he
            h_acc = he
            final = False
        for m in range(n):
            xp[m] = x[m]
            fp[m] = f0[m]
        hp = h_acc
        k_out = _write_outputs(ctx, u, t, h_acc, x, f0, xn, f1, modes, 0.0, dt_out, n_out,
                               k_out, out_t, out_x, out_sig, xw, fw, sig, final)  # fmt: skip
        for m in range(n):
            x[m] = xn[m]
        t = t_new
        info[_I_STEPS] += 1
        switched = False
        if first >= 0:
            # switch the first mode to its new branch; any other whose state is already
            # across its surface switches at the same time (xp: the step's start)
            rhs(x, u, ctx, auto, fw, sig)
            info[_I_RHS] += 1
            transition(xp, x, u, ctx, sig, modes, newm)
            newm[first] = target
            for q in range(N_MODES):
                if newm[q] == modes[q]:
                    continue
                enter_mode(q, modes[q], newm[q], xp, x, ctx)
                if n_ev < max_ev:
                    ev_t[n_ev] = t
                    ev_mode[n_ev] = q
                    ev_old[n_ev] = modes[q]
                    ev_new[n_ev] = newm[q]
                n_ev += 1
                modes[q] = newm[q]
                switched = True
            if n_ev >= 100 * max_ev:
                status = ST_EVENTS
                break
        d = divergence(x, ctx)
        if d != 0:
            status = ST_DIVERGED
            reason = d
            if k_out < n_out:
                rhs(x, u, ctx, modes, fw, sig)
                out_t[k_out] = t
                for m in range(n):
                    out_x[k_out, m] = x[m]
                for m in range(N_SIGNALS):
                    out_sig[k_out, m] = sig[m]
                k_out += 1
            break
        if switched:
            hp = -1.0  # the vector field changed: no extrapolation across the switch
            rhs(x, u, ctx, modes, f0, sig)
            info[_I_RHS] += 1
            _jacobian(x, u, ctx, modes, J)
            info[_I_JAC] += 1
            jac_fresh = True
            h_lu = -1.0
            last_rejected = False
            continue
        for m in range(n):
            f0[m] = f1[m]
        # next step size
        fac = 0.9 * max(err, 1e-10) ** (-1.0 / 3.0)
        fac = min(5.0, max(0.2, fac))
        if last_rejected:
            fac = min(fac, 1.0)
        last_rejected = False
        if 1.0 <= fac <= 1.2 and h_acc == h:
            fac = 1.0  # keep the factorisation
        h = min(h_acc * fac, h_max)
        if theta > 0.3:
            _jacobian(x, u, ctx, modes, J)
            info[_I_JAC] += 1
            jac_fresh = True
            h_lu = -1.0
        else:
            jac_fresh = False
    info[0] = status
    info[1] = reason
    info[2] = k_out
    info[3] = n_ev


#: the kernels of this module compiled per generated loop: loop module name -> module
_SPECIALIZED: dict[str, object] = {}


def _engine(cc: CompiledLoop):
    """This module's kernels bound to the loop of ``cc`` (specialized once per process and
    loop: the specialization reads and hashes this module's source)."""
    key = cc.module.__name__
    engine = _SPECIALIZED.get(key)
    if engine is None:
        engine = _SPECIALIZED[key] = cc.specialize(sys.modules[__name__])
    return engine


def simulate_adaptive(
    cl: ClosedLoop,
    x0: np.ndarray,
    u: np.ndarray,
    t_end: float,
    *,
    rtol: float = 1e-6,
    atol: np.ndarray | float | None = None,
    dt_out: float = 0.01,
    first_step: float = 1e-4,
    max_step: float = 1.0,
    max_steps: int = 10_000_000,
    max_events: int = 100_000,
    compiled: CompiledLoop | None = None,
) -> SimulationResult:
    """Simulate the closed loop with the adaptive engine.

    Parameters
    ----------
    cl : ClosedLoop
        The closed loop (its compiled form is built unless ``compiled`` is given).
    x0 : array_like
        Initial interconnect state (:meth:`ClosedLoop.initial_state`).
    u : array_like
        Constant interconnect input (the step commands).
    t_end : float
        Final time [s]; outputs every ``dt_out`` up to ``round(t_end / dt_out) * dt_out``.
    rtol : float
        Relative local error tolerance per step (dimensionless).
    atol : float or array_like, optional
        Absolute local error tolerance per state, in the state's unit (ft/s, ft, rad, ...);
        default ``rtol * state_scales``.
    dt_out : float
        Output interval [s].
    first_step, max_step : float
        Initial and largest step [s].
    max_steps : int
        Most steps (accepted and rejected) before the run is reported failed.
    max_events : int
        Events kept in the result (more are counted; a run with more than 100 times this
        many is stopped as failed: the switching is chattering).
    compiled : CompiledLoop, optional
        ``compile_closed_loop(cl)``, reused across runs (the engine's kernels are compiled
        once per loop structure and cached on disk).

    Returns
    -------
    SimulationResult
        ``stats`` with the counters of :data:`INFO` and the wall time [s].
    """
    for name, v in (("t_end", t_end), ("dt_out", dt_out), ("rtol", rtol),
                    ("first_step", first_step), ("max_step", max_step)):  # fmt: skip
        if not np.isfinite(v) or v <= 0:
            raise ValueError(f"simulate_adaptive: {name} must be finite and > 0, got {v!r}")
    cc = compile_closed_loop(cl) if compiled is None else compiled
    x0 = np.ascontiguousarray(x0, dtype=float)
    u = np.ascontiguousarray(u, dtype=float)
    if x0.shape != (cc.n_states,) or u.shape != (cc.n_inputs,):
        raise ValueError(
            f"x0/u shapes {x0.shape}/{u.shape}, expected ({cc.n_states},)/({cc.n_inputs},)"
        )
    scales = cc.state_scales
    if atol is None:
        atol_v = rtol * scales
    else:
        atol_v = np.broadcast_to(np.asarray(atol, dtype=float), scales.shape).copy()
        if not np.all(np.isfinite(atol_v)) or np.any(atol_v <= 0):
            raise ValueError("simulate_adaptive: atol must be finite and > 0")
    n_out = int(round(t_end / dt_out)) + 1
    out_t = np.zeros(n_out)
    out_x = np.zeros((n_out, cc.n_states))
    out_sig = np.zeros((n_out, cc.n_signals))
    ev_t = np.zeros(max_events)
    ev_mode = np.zeros(max_events, dtype=np.int64)
    ev_old = np.zeros(max_events, dtype=np.int64)
    ev_new = np.zeros(max_events, dtype=np.int64)
    info = np.zeros(N_INFO, dtype=np.int64)
    wall = time.perf_counter()
    engine = _engine(cc)
    engine._integrate(cc.p, x0, u, float(t_end), float(dt_out), n_out,
               float(first_step), float(max_step), atol_v, float(rtol), int(max_steps),
               out_t, out_x, out_sig, ev_t, ev_mode, ev_old, ev_new, info)  # fmt: skip
    wall = time.perf_counter() - wall
    k = int(info[2])
    n_ev = int(info[3])
    code = int(info[0])
    status = {ST_OK: "ok", ST_DIVERGED: "diverged"}.get(code, "failed")
    message = ""
    if code == ST_DIVERGED:
        message = f"diverged at t = {out_t[k - 1]:.4f} s: {cc.divergence_reasons[int(info[1])]}"
    elif code == ST_EVENTS:
        message = f"more than {100 * max_events} switching events (chattering) by t = " \
                  f"{out_t[k - 1]:.4f} s"  # fmt: skip
    elif code == ST_FAILED:
        message = f"integration failed after t = {out_t[k - 1]:.4f} s (step size underflow, " \
                  "Newton failure or the step limit)"  # fmt: skip
    events = [
        SimulationEvent(
            float(ev_t[i]), cc.mode_names[int(ev_mode[i])], int(ev_old[i]), int(ev_new[i])
        )
        for i in range(min(n_ev, max_events))
    ]
    stats = {name: int(info[i]) for i, name in enumerate(INFO) if i >= 3}
    stats.update({"wall_time_s": wall, "rtol": float(rtol), "atol": "rtol * state scales"
                  if atol is None else "user"})  # fmt: skip
    return SimulationResult(
        out_t[:k].copy(), out_x[:k].copy(), logged_signals(cc, out_sig[:k]), cc.state_names,
        LOGGED_SIGNALS, status, message, "adaptive", events, stats,
    )  # fmt: skip


__all__ = ["AUTO", "INFO", "simulate_adaptive"]


def integrator_for(adapter) -> object:
    """The compiled integration loop of this module over another loop ``adapter``.

    ``adapter`` is any object (usually a module) with the kernels of
    :mod:`fahv_analysis.system.loop_interface` (``rhs``, ``modes_from_state``,
    ``transition``, ``switch_function``, ``enter_mode``, ``divergence``). The same bytecode
    as the engine's is compiled against them (not cached): the tests run the engine on
    linear test systems with known solutions this way. Returns a function with the
    signature of ``_integrate``.
    """
    import types

    from numba import njit

    g = dict(globals())
    for name in ("rhs", "modes_from_state", "transition", "switch_function", "enter_mode",
                 "divergence"):  # fmt: skip
        g[name] = getattr(adapter, name)
    for name in ("_step", "_write_outputs", "_jacobian", "_integrate"):
        py = globals()[name].py_func
        g[name] = njit(error_model="numpy")(types.FunctionType(py.__code__, g, name))
    return g["_integrate"]
