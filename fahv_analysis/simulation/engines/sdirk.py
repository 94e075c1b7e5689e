"""The SDIRK3 integration kernels of the fast engine, written against the interface of a
generated closed loop (:mod:`fahv_analysis.system.loop_interface`).

This module is a template: :func:`fahv_analysis.simulation.engines.fast.simulate_fast`
compiles a copy bound to one loop with
:meth:`fahv_analysis.system.compiled.CompiledLoop.specialize` (the import of the loop
interface below is then the generated module's). See :mod:`.fast` for the method.
"""

from __future__ import annotations

import numpy as np

from fahv_analysis.kernel import kernel
from fahv_analysis.simulation.engines.linalg import lu_factor, lu_solve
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

# SDIRK3 (Alexander 1977), L-stable, stiffly accurate
_G = 0.43586652150845899941601945
_B1 = -(6.0 * _G * _G - 16.0 * _G + 1.0) / 4.0
_B2 = (6.0 * _G * _G - 20.0 * _G + 5.0) / 4.0
_A = np.array([[_G, 0.0, 0.0], [(1.0 - _G) / 2.0, _G, 0.0], [_B1, _B2, _G]])

# status codes of the integration
ST_OK, ST_DIVERGED, ST_FAILED = 0, 1, 2


@kernel
def _jacobian(x, u, p, modes, xscale, J, f0, f1, xw, sig):
    n = x.shape[0]
    rhs(x, u, p, modes, f0, sig)
    for j in range(n):
        dj = 1e-7 * max(abs(x[j]), xscale[j])
        for m in range(n):
            xw[m] = x[m]
        xw[j] = x[j] + dj
        rhs(xw, u, p, modes, f1, sig)
        for m in range(n):
            J[m, j] = (f1[m] - f0[m]) / dj


@kernel
def _build_lu(J, h, LU, piv):
    n = J.shape[0]
    for i in range(n):
        for j in range(n):
            LU[i, j] = -h * _G * J[i, j]
        LU[i, i] += 1.0
    return lu_factor(LU, piv)


@kernel
def _sdirk_step(
    x0,
    u,
    h,
    p,
    modes,
    LU,
    piv,
    atol,
    rtol,
    maxit,
    out,
    K,
    R,
    Z,
    F,
    D,
    sig,
    counters,
    Kp,
):
    """One SDIRK3 step from x0 with held modes; returns 0 (ok) or 1 (Newton failed).

    ``Kp`` holds the stage derivatives of the previous step: the Newton iteration of stage
    i starts from ``R_i + h gamma Kp_i`` (the derivatives change little from step to step).
    """
    n = x0.shape[0]
    hg = h * _G
    for i in range(3):
        for m in range(n):
            s = x0[m]
            for j in range(i):
                s += h * _A[i, j] * K[j, m]
            R[m] = s
            Z[m] = s + hg * Kp[i, m]
        converged = False
        prev = 1e300
        for it in range(maxit):
            rhs(Z, u, p, modes, F, sig)
            counters[1] += 1
            for m in range(n):
                D[m] = -(Z[m] - hg * F[m] - R[m])
            lu_solve(LU, piv, D)
            err = 0.0
            for m in range(n):
                Z[m] += D[m]
                e = abs(D[m]) / (atol[m] + rtol * abs(Z[m]))
                if not (e <= 1e300):
                    return 1
                if e > err:
                    err = e
            if err <= 1.0:
                converged = True
                break
            if it >= 2 and err > 0.5 * prev:
                break
            prev = err
        if not converged:
            return 1
        for m in range(n):
            K[i, m] = (Z[m] - R[m]) / hg
    for m in range(n):
        out[m] = Z[m]
    return 0


@kernel
def _integrate(
    x0,
    u,
    t0,
    h,
    n_out,
    dt_out,
    p,
    xscale,
    atol,
    rtol,
    jac_every,
    maxit,
    out_t,
    out_x,
    out_sig,
    ev_t,
    ev_mode,
    ev_old,
    ev_new,
    info,
):
    """Compiled integration loop (see module docstring). ``info`` receives
    [status, reason, n_out written, events, steps, rhs evals, jacobians, failed steps,
    halvings]."""
    n = x0.shape[0]
    x = x0.copy()
    xn = np.empty(n)
    xs = np.empty(n)
    K = np.zeros((3, n))
    Kp = np.zeros((3, n))
    R = np.empty(n)
    Z = np.empty(n)
    F = np.empty(n)
    D = np.empty(n)
    f0 = np.empty(n)
    f1 = np.empty(n)
    xw = np.empty(n)
    sig = np.empty(N_SIGNALS)
    J = np.empty((n, n))
    LU = np.empty((n, n))
    piv = np.empty(n, dtype=np.int64)
    LUs = np.empty((n, n))
    pivs = np.empty(n, dtype=np.int64)
    modes = np.empty(N_MODES, dtype=np.int64)
    auto = np.full(N_MODES, AUTO, dtype=np.int64)
    newm = np.empty(N_MODES, dtype=np.int64)
    counters = np.zeros(4, dtype=np.int64)  # steps, rhs evals, jacobians, failed
    n_ev = 0
    halvings = 0
    max_ev = ev_t.shape[0]
    rhs(x, u, p, auto, f0, sig)
    modes_from_state(x, u, p, sig, modes)
    for i in range(3):
        for m in range(n):
            Kp[i, m] = f0[m]
    t = t0
    out_t[0] = t
    for m in range(n):
        out_x[0, m] = x[m]
    for m in range(N_SIGNALS):
        out_sig[0, m] = sig[m]
    _jacobian(x, u, p, modes, xscale, J, f0, f1, xw, sig)
    counters[2] += 1
    since_jac = 0
    k_out = 1
    status = 0
    reason = 0
    n_sub = int(np.ceil(dt_out / h - 1e-9))
    h_eff = dt_out / n_sub  # uniform steps inside every output interval
    h_lu = h_eff
    _build_lu(J, h_lu, LU, piv)
    while k_out < n_out:
        t_target = t0 + k_out * dt_out
        remaining = t_target - t
        hs = h_eff
        reaches = False
        if remaining <= hs * (1.0 + 1e-9):
            hs = remaining
            reaches = True
        if abs(hs - h_lu) > 1e-9 * h_lu:
            h_lu = hs
            _build_lu(J, h_lu, LU, piv)
        st = _sdirk_step(
            x,
            u,
            hs,
            p,
            modes,
            LU,
            piv,
            atol,
            rtol,
            maxit,
            xn,
            K,
            R,
            Z,
            F,
            D,
            sig,
            counters,
            Kp,
        )
        if st != 0:
            counters[3] += 1
            if since_jac > 0:
                _jacobian(x, u, p, modes, xscale, J, f0, f1, xw, sig)
                counters[2] += 1
                since_jac = 0
                _build_lu(J, h_lu, LU, piv)
                continue
            # halve until the step succeeds
            hh = hs
            ok = False
            for _ in range(40):
                hh = 0.5 * hh
                halvings += 1
                _build_lu(J, hh, LUs, pivs)
                st = _sdirk_step(
                    x,
                    u,
                    hh,
                    p,
                    modes,
                    LUs,
                    pivs,
                    atol,
                    rtol,
                    maxit,
                    xn,
                    K,
                    R,
                    Z,
                    F,
                    D,
                    sig,
                    counters,
                    Kp,
                )
                if st == 0:
                    ok = True
                    break
            if not ok:
                status = 2
                break
            hs = hh
            reaches = False
        # branch check at the end of the step
        rhs(xn, u, p, auto, f1, sig)
        transition(x, xn, u, p, sig, modes, newm)
        first = -1
        theta_first = 2.0
        for q in range(N_MODES):
            if newm[q] == modes[q]:
                continue
            # locate the crossing of mode q on theta in (0, 1]
            rhs(x, u, p, auto, f0, sig)
            ga = switch_function(q, modes[q], newm[q], x, x, u, p, sig)
            rhs(xn, u, p, auto, f0, sig)
            gb = switch_function(q, modes[q], newm[q], x, xn, u, p, sig)
            a = 0.0
            b = 1.0
            side = 0
            if ga == 0.0 or ga * gb > 0.0:
                theta = 1.0  # crossing not bracketed (touching): switch at the end
            else:
                theta = 1.0
                for _it in range(60):
                    if gb != ga:
                        tr = b - gb * (b - a) / (gb - ga)
                    else:
                        tr = 0.5 * (a + b)
                    if not (a < tr < b):
                        tr = 0.5 * (a + b)
                    _build_lu(J, tr * hs, LUs, pivs)
                    st = _sdirk_step(
                        x,
                        u,
                        tr * hs,
                        p,
                        modes,
                        LUs,
                        pivs,
                        atol,
                        rtol,
                        maxit,
                        xs,
                        K,
                        R,
                        Z,
                        F,
                        D,
                        sig,
                        counters,
                        Kp,
                    )
                    if st != 0:
                        gt = -ga  # no implicit solution past the crossing: new side
                    else:
                        rhs(xs, u, p, auto, f0, sig)
                        gt = switch_function(q, modes[q], newm[q], x, xs, u, p, sig)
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
                    if (b - a) * hs < 1e-13 or gt == 0.0:
                        break
                theta = b
            if theta < theta_first:
                theta_first = theta
                first = q
        if first >= 0 and theta_first < 1.0:
            # re-step to the first crossing
            _build_lu(J, theta_first * hs, LUs, pivs)
            st = _sdirk_step(
                x,
                u,
                theta_first * hs,
                p,
                modes,
                LUs,
                pivs,
                atol,
                rtol,
                maxit,
                xn,
                K,
                R,
                Z,
                F,
                D,
                sig,
                counters,
                Kp,
            )
            if st != 0:
                status = 2
                break
            hs = theta_first * hs
            reaches = False
        if first >= 0:
            old = modes[first]
            modes[first] = newm[first]
            enter_mode(first, old, modes[first], x, xn, p)
            if n_ev < max_ev:
                ev_t[n_ev] = t + hs
                ev_mode[n_ev] = first
                ev_old[n_ev] = old
                ev_new[n_ev] = modes[first]
            n_ev += 1
            since_jac = jac_every  # refresh after the switch
        for m in range(n):
            x[m] = xn[m]
        for i in range(3):
            for m in range(n):
                Kp[i, m] = K[i, m]
        t = t_target if reaches else t + hs
        counters[0] += 1
        since_jac += 1
        d = divergence(x, p)
        if d != 0:
            status = 1
            reason = d
        if reaches or d != 0:
            rhs(x, u, p, modes, f0, sig)
            out_t[k_out] = t
            for m in range(n):
                out_x[k_out, m] = x[m]
            for m in range(N_SIGNALS):
                out_sig[k_out, m] = sig[m]
            k_out += 1
        if d != 0:
            break
        if since_jac >= jac_every:
            _jacobian(x, u, p, modes, xscale, J, f0, f1, xw, sig)
            counters[2] += 1
            since_jac = 0
            _build_lu(J, h_lu, LU, piv)
    info[0] = status
    info[1] = reason
    info[2] = k_out
    info[3] = n_ev
    info[4] = counters[0]
    info[5] = counters[1]
    info[6] = counters[2]
    info[7] = counters[3]
    info[8] = halvings
