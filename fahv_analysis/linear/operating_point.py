"""Closed-loop operating points (SPEC 7.2).

At a trim of the vehicle, the closed loop's equilibrium is found with the plant held at
the trim and the references constant: the unknowns are the reference values (V_d, h_d)
and the controller states (weights w_V, MLP estimate, command filters); the equations are
their stationarity and that the controller's applied inputs equal the trim inputs.

The robust-term states xi_phi, xi_delta_e are held at given values ("frozen", like the
adaptation for margin analysis). Their long-run value is 0: whenever the tracking error
is outside its dead band (``|z| >= psi``), xi' = -(k_xi + k^2/2 ... ) xi drives xi to 0,
and at the equilibria of this loop the errors are outside their dead bands (the
operating point reports it). The auxiliary sigma states are 0.

Because neither the FPA step (47) nor the alpha step (57) has integral action, the
equilibrium has steady offsets (SPEC 6, expected findings). At the equilibrium the command
filters sit at their commands (alpha_d = alpha_d_bar) and gamma_d' = 0, so (47) reads
alpha_d = -K_gamma S_gamma with

    K_gamma = k_gamma + 1/(2 a_gamma^2) + a_gamma^2/2 + (a_gamma^2/2) phi_hat |xi_gamma|^2,

and alpha_d = alpha* - S_alpha, where alpha* is the trim angle of attack and S_alpha != 0
the steady error of the alpha step. Hence, exactly,

    S_gamma = -(alpha* - S_alpha) / K_gamma,      z_h = V S_gamma / k_h

(the second from the guidance law (37) with gamma = 0). With Table-4 gains at the Table-2
trim K_gamma = 6.0537 (k_gamma + 1/(2 a_gamma^2) + a_gamma^2/2 = 6 without the MLP term),
K_gamma k_h = 12.107 and z_h = -37.84 ft; the rough form alpha* V/(K_gamma k_h) ignores
S_alpha. :attr:`OperatingPoint.fpa_step` holds K_gamma, phi_hat and |xi_gamma|^2 of the
equilibrium, from which the relation is checked (tests/test_closed_loop.py). z_V is small
but nonzero (the leakage b_V of the weight update).
"""

from __future__ import annotations

import numpy as np

from fahv_analysis.linear.types import OperatingPoint
from fahv_analysis.system.block import (
    ROLE_ADAPTIVE,
    ROLE_FILTER,
    ROLE_INTEGRAL,
    ROLE_PLANT,
    ROLE_REFERENCE,
    ROLE_ROBUST,
    interconnect_states,
)
from fahv_analysis.system.blocks.saturation import LINEAR
from fahv_analysis.system.closed_loop import ClosedLoop
from fahv_analysis.system.compiled import CompiledLoop, compile_closed_loop
from fahv_analysis.trim import TrimResult

COMPLEX_STEP = 1e-30


def fpa_step_gain(
    k_gamma: float, a_gamma: float, varphi_hat: float = 0.0, xi_gamma_sq: float = 0.0
) -> float:
    """The FPA step's total gain on S_gamma in (47) [1/s]:
    ``k_gamma + 1/(2 a_gamma^2) + a_gamma^2/2 + (a_gamma^2/2) varphi_hat xi_gamma_sq``.

    Parameters
    ----------
    k_gamma, a_gamma : float
        Gains of the FPA step (Table 4: 5 and 1).
    varphi_hat : float
        MLP estimate phi_hat (70) (0: the gain without the MLP term).
    xi_gamma_sq : float
        |xi_gamma|^2 of the FPA network at (gamma, alpha).
    """
    a2 = a_gamma * a_gamma
    return k_gamma + 0.5 / a2 + 0.5 * a2 + 0.5 * a2 * varphi_hat * xi_gamma_sq


def _unknown_indices(cl: ClosedLoop) -> np.ndarray:
    """The states solved for: adaptive weights, command filters and integrators of the
    tracking errors (declared roles; the integrators only while they are live,
    :func:`_live_integrators`)."""
    return np.array(
        [
            e.index
            for e in interconnect_states(cl.system)
            if e.spec is not None and e.spec.roles & {ROLE_ADAPTIVE, ROLE_FILTER, ROLE_INTEGRAL}
        ],
        dtype=np.int64,
    )


def _linear_modes(cc: CompiledLoop) -> np.ndarray:
    """Branches with the saturations held linear, everything else following the state."""
    modes = cc.auto_modes()
    for s in cc.layout.blocks:
        if s.spec.kind == "saturation":
            modes[s.m[0] : s.m[1]] = LINEAR
    return modes


def _live_integrators(
    cc: CompiledLoop, entries, x: np.ndarray, u: np.ndarray, modes: np.ndarray
) -> list[int]:
    """The integral-action states whose rate is not identically zero at ``(x, u)`` (a
    switched-off integrator has a zero row of the Jacobian: it stays at its initial value
    and is not solved for). Rows by complex step over every state and input."""
    idx = [e.index for e in entries if e.spec is not None and ROLE_INTEGRAL in e.spec.roles]
    live = []
    for i in idx:
        row = []
        for vec, j in [(0, j) for j in range(len(x))] + [(1, j) for j in range(len(u))]:
            xc, uc = x.astype(complex), u.astype(complex)
            (xc if vec == 0 else uc)[j] += 1j * COMPLEX_STEP
            row.append(cc.evaluate(xc, uc, modes)[0][i].imag)
        if np.any(np.asarray(row) != 0.0):
            live.append(i)
    return live


def closed_loop_operating_point(
    cl: ClosedLoop,
    trim: TrimResult,
    *,
    xi_phi: float = 0.0,
    xi_delta_e: float = 0.0,
    tol: float = 1e-7,
    compiled: CompiledLoop | None = None,
) -> OperatingPoint:
    """Equilibrium of the closed loop with the plant at ``trim`` (SPEC 7.2).

    Parameters
    ----------
    cl : ClosedLoop
        A closed loop with ``reference="external"`` or ``"step"``.
    trim : TrimResult
        A converged trim of the plant.
    xi_phi, xi_delta_e : float
        Values of the held robust-term states (default 0, their long-run value).
    tol : float
        Tolerance of the scaled residual.
    compiled : CompiledLoop, optional
        ``compile_closed_loop(cl)``, reused across calls.

    Returns
    -------
    OperatingPoint
        With ``ok = False`` and a reason when the trim did not converge, the solve failed
        or the equilibrium commands lie outside the linear range of the saturations.
    """
    if cl.reference not in ("external", "step"):
        raise ValueError(
            f"operating points need reference='external' or 'step' (got {cl.reference!r})"
        )
    if cl.interface is not None:  # a plug-in design
        from fahv_analysis.linear.generic import generic_operating_point

        return generic_operating_point(cl, trim, tol=tol)
    cc = compile_closed_loop(cl) if compiled is None else compiled
    n = cc.n_states
    x = np.zeros(n)
    u = np.zeros(cc.n_inputs)
    if not trim.converged:
        return OperatingPoint(False, f"trim did not converge: {trim.reason}", trim, x, u, np.inf)
    entries = interconnect_states(cl.system)
    x[[e.index for e in entries if ROLE_PLANT in e.spec.roles]] = trim.state
    held = {"xi_phi": xi_phi, "xi_delta_e": xi_delta_e}
    robust = {e.block: e.index for e in entries if ROLE_ROBUST in e.spec.roles}
    for block, value in held.items():
        x[robust[block]] = value
    unknown = _unknown_indices(cl)
    linear_modes = _linear_modes(cc)
    live = set(_live_integrators(cc, entries, x, u, linear_modes))
    integrals = {e.index for e in entries if e.spec is not None and ROLE_INTEGRAL in e.spec.roles}
    unknown = np.array([i for i in unknown if i not in integrals or i in live], dtype=np.int64)
    V, h = trim.V, trim.h
    external = cl.reference == "external"
    inputs = list(cl.system.input_labels)
    # the references are the unknowns z[0] = V_d, z[1] = h_d, at zero rate
    # (the speed reference V_r ahead of a reference governor and the governed V_d alike)
    speed_refs = [
        e.index
        for e in entries
        if ROLE_REFERENCE in e.spec.roles and e.spec.signal in ("V_d", "V_r")
    ]
    altitude_refs = [
        e.index for e in entries if ROLE_REFERENCE in e.spec.roles and e.spec.signal == "h_d"
    ]

    def assemble(z):
        xx = x.astype(z.dtype)
        xx[unknown] = z[2:]
        uu = np.zeros(cc.n_inputs, dtype=z.dtype)
        if external:
            uu[inputs.index("V_d")] = z[0]
            uu[inputs.index("h_d")] = z[1]
        else:
            uu[inputs.index("V_cmd")] = z[0]
            uu[inputs.index("h_cmd")] = z[1]
            xx[speed_refs] = z[0]
            xx[altitude_refs] = z[1]
        return xx, uu

    sc = _residual_scales(cc, unknown)
    lim = cl.plant_params.input_limits

    def residual(z):
        xx, uu = assemble(z)
        xdot, sig = cc.evaluate(xx, uu, linear_modes)
        r = np.empty(len(z), dtype=xdot.dtype)
        r[0] = (cc.signal(sig, "phi") - trim.phi) / lim.phi.width
        r[1] = (cc.signal(sig, "delta_e") - trim.delta_e) / lim.delta_e.width
        r[2:] = xdot[unknown] / sc
        return r

    def jacobian(z):
        J = np.empty((len(z), len(z)))
        for j in range(len(z)):
            zc = z.astype(complex)
            zc[j] += 1j * COMPLEX_STEP
            J[:, j] = residual(zc).imag / COMPLEX_STEP
        return J

    z0 = np.zeros(2 + len(unknown))
    # guess: the altitude offset that makes alpha_d = alpha* without integral action
    ga = cl.config.gains.altitude
    k_gamma = fpa_step_gain(ga.k_gamma, ga.a_gamma)
    z0[0], z0[1] = V, h + V * trim.alpha / (k_gamma * ga.k_h)
    if live:  # integral action: no steady error of what is integrated (z_h = 0)
        z0[1] = h
    # filters start at their commands given the guess (one evaluation per stage)
    filters = [e for e in entries if ROLE_FILTER in e.spec.roles]
    for e in filters:
        xx, uu = assemble(z0)
        _, sig = cc.evaluate(xx, uu, linear_modes)
        z0[2 + list(unknown).index(e.index)] = cc.signal(sig, e.spec.initial)
    z = _damped_newton(residual, jacobian, z0)
    res = float(np.max(np.abs(residual(z))))
    xs, us = assemble(z)
    xdot, sig = cc.evaluate(xs, us)  # AUTO branches: the real closed loop
    g = cl.config.gains
    z_v = float(cc.signal(sig, "z_V"))
    s_q = float(cc.signal(sig, "S_Q"))
    offsets = {
        "z_V": z_v,
        "z_h": float(h - cc.signal(sig, "h_d")),
        "S_gamma": float(cc.signal(sig, "S_gamma")),
        "S_alpha": float(cc.signal(sig, "S_alpha")),
        "S_Q": s_q,
    }
    vh, x2 = float(cc.signal(sig, "varphi_hat")), float(cc.signal(sig, "xi_gamma_sq"))
    fpa = {
        "varphi_hat": vh,
        "xi_gamma_sq": x2,
        "K_gamma": fpa_step_gain(ga.k_gamma, ga.a_gamma, vh, x2),
        "K_gamma_plain": fpa_step_gain(ga.k_gamma, ga.a_gamma),
        "alpha_d": float(cc.signal(sig, "alpha_d")),
    }
    outside = {"xi_phi": abs(z_v) >= g.velocity.psi_V, "xi_delta_e": abs(s_q) >= g.altitude.psi_Q}
    rates = {block: float(xdot[robust[block]]) for block in held}
    for e in entries:
        if e.spec is not None and ROLE_INTEGRAL in e.spec.roles:
            label = f"{e.block}_{e.spec.name}"
            if e.index in live:
                offsets[label] = float(xs[e.index])
            else:  # switched off: held at its initial value
                held[label] = float(xs[e.index])
                rates[label] = float(xdot[e.index])
    reason = ""
    if not np.isfinite(res) or res > tol:
        reason = f"no closed-loop equilibrium found (scaled residual {res:.3g})"
    else:
        phi_c, de_c = float(cc.signal(sig, "phi_c")), float(cc.signal(sig, "delta_e_c"))
        if not (lim.phi.lower < phi_c < lim.phi.upper):
            reason = f"equilibrium phi_c = {phi_c:.4g} is saturated"
        elif not (lim.delta_e.lower < de_c < lim.delta_e.upper):
            reason = f"equilibrium delta_e_c = {de_c:.4g} rad is saturated"
    return OperatingPoint(
        not reason,
        reason,
        trim,
        xs,
        us,
        res,
        offsets,
        held,
        outside,
        rates,
        fpa,
    )


def _damped_newton(residual, jacobian, z0, max_iter: int = 60):
    """Newton's method with the exact Jacobian: full steps first (the equilibrium
    equations are strongly nonlinear through the MLP estimate, and full Newton steps
    recover from overshoot), then, if that does not converge, a backtracking line search
    on the 2-norm of the residual."""
    z = np.array(z0, dtype=float)
    best_z, best = z, np.inf
    prev = np.inf
    for _ in range(max_iter):
        r = residual(z).real
        if not np.all(np.isfinite(r)):
            break
        norm = float(np.max(np.abs(r)))
        if norm < best:
            best_z, best = z, norm
        # converged to the rounding floor: tiny, or no longer decreasing once small
        if norm < 1e-14 or (norm < 1e-8 and norm > 0.5 * prev):
            return best_z
        prev = norm
        try:
            z = z - np.linalg.solve(jacobian(z), r)
        except np.linalg.LinAlgError:
            break
    if best < 1e-8:
        return best_z
    z = np.array(z0, dtype=float)
    r = residual(z).real
    norm = np.linalg.norm(r)  # 2-norm: the Newton direction descends on it
    for _ in range(max_iter):
        if np.max(np.abs(r)) < 1e-14:
            break
        try:
            dz = np.linalg.solve(jacobian(z), -r)
        except np.linalg.LinAlgError:
            dz = np.linalg.lstsq(jacobian(z), -r, rcond=None)[0]
        step = 1.0
        for _ls in range(30):
            zt = z + step * dz
            rt = residual(zt).real
            nt = np.linalg.norm(rt)
            if np.isfinite(nt) and nt < norm * (1.0 - 1e-4 * step):
                break
            step *= 0.5
        else:
            break
        z, r, norm = zt, rt, nt
    return z


def _residual_scales(cc: CompiledLoop, unknown: np.ndarray) -> np.ndarray:
    return cc.state_scales[unknown]
