"""Operating points and linearization of a plug-in design, from its interconnect alone.

The paper's designs, and the plug-in designs whose blocks all have kernels, are
linearized through the compiled loop (complex-step, exact;
:func:`fahv_analysis.linear.linearize.plugin_compiled_loop`). This module is the fallback
for a plug-in design (:mod:`fahv_analysis.system.designs`) with a block without kernels
(a plain ``control.nlsys``): it declares what the analyses need in its
:class:`~fahv_analysis.system.interface.DesignInterface`, and this module works on the
python-control interconnect itself:

- the closed-loop equilibrium at a trim (SPEC 7.2): the plant held at the trim, the
  references ``(V_d, h_d)`` and the design's ``equilibrium_states`` unknown, solved so
  that those states are stationary and the applied inputs equal the trim inputs;
- Jacobians by Richardson-extrapolated central differences,
  ``D = (4 D(h/2) - D(h)) / 3`` with ``D(h) = (f(x + h e_j) - f(x - h e_j)) / 2h``
  (error O(h^4), steps ``h_j = 1e-5`` times the state's typical magnitude): accurate to
  about 1e-10 relative where the loop is smooth (the saturations in their linear range
  at an equilibrium, which :func:`generic_operating_point` checks);
- the equilibrium's equations are evaluated through the compiled loop when there is one
  (bit-identical to the interconnect's, without python-control's overhead per call);
- loop breaks at the plant inputs: the interconnect rebuilt from the same blocks with the
  plant's inputs renamed ``<input>_in`` (external), while the signals the controller
  applies stay outputs (the loop convention of :mod:`fahv_analysis.linear.loops`).
"""

from __future__ import annotations

import numpy as np

from fahv_analysis.linear.reduction import plugin_compiled_loop, reduced_model
from fahv_analysis.linear.types import LinearModel, OperatingPoint
from fahv_analysis.model.cfm import STATE_NAMES
from fahv_analysis.system.closed_loop import BlockInfo, ClosedLoop, connect_blocks
from fahv_analysis.system.interface import matches
from fahv_analysis.trim import TrimResult

REL_STEP = 1e-5


def _iface(cl: ClosedLoop):
    if cl.interface is None:
        raise ValueError("not a plug-in design: use the compiled linearization")
    return cl.interface


def state_scales(cl: ClosedLoop) -> np.ndarray:
    """Typical magnitude of each state (the design's, else 1)."""
    from fahv_analysis.simulation.engines.control_engine import closed_loop_state_scales

    return closed_loop_state_scales(cl)


def broken_system(cl: ClosedLoop, breaks: tuple[str, ...]):
    """The interconnect with the plant inputs ``breaks`` taken from external inputs
    ``<b>_in`` (appended after the reference inputs); outputs unchanged.

    Parameters
    ----------
    cl : ClosedLoop
        A plug-in design's closed loop.
    breaks : tuple of str
        Plant inputs to break (members of ``DesignInterface.loop_inputs``).
    """
    iface = _iface(cl)
    if not breaks:
        return cl.system
    for b in breaks:
        if b not in iface.loop_inputs:
            raise ValueError(f"unknown loop break {b!r}; the design breaks {iface.loop_inputs}")
    blocks = []
    for info in cl.blocks:
        sys = info.system
        if info.name == iface.plant_block:
            sys = sys.copy(name=info.name)
            sys.update_names(inputs=[f"{s}_in" if s in breaks else s for s in sys.input_labels])
        blocks.append(BlockInfo(info.name, info.group, sys))
    inplist = list(cl.system.input_labels) + [f"{b}_in" for b in breaks]
    sys, _ = connect_blocks(blocks, inplist, list(cl.system.output_labels), cl.system.name)
    if list(sys.state_labels) != cl.state_names:
        raise RuntimeError("the broken interconnect orders the states differently")
    return sys


def interconnect_jacobians(
    sys, x: np.ndarray, u: np.ndarray, x_scale: np.ndarray, u_scale: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``A, B, C, D`` of an interconnect at ``(x, u)`` (Richardson central differences).

    Parameters
    ----------
    sys : control.InterconnectedSystem
    x, u : ndarray
        State and input.
    x_scale, u_scale : ndarray
        Typical magnitudes (steps are ``1e-5`` of them).
    """
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)

    def f(xx, uu):
        return np.concatenate([sys.dynamics(0.0, xx, uu), sys.output(0.0, xx, uu)])

    def column(fun, v, j, h):
        e = np.zeros_like(v)
        e[j] = h
        d1 = (fun(v + e) - fun(v - e)) / (2.0 * h)
        e[j] = h / 2.0
        d2 = (fun(v + e) - fun(v - e)) / h
        return (4.0 * d2 - d1) / 3.0

    n, m = len(x), len(u)
    J_x = np.column_stack(
        [column(lambda v: f(v, u), x, j, REL_STEP * x_scale[j]) for j in range(n)]
    )
    J_u = np.column_stack(
        [column(lambda v: f(x, v), u, j, REL_STEP * u_scale[j]) for j in range(m)]
    )
    return J_x[:n], J_u[:n], J_x[n:], J_u[n:]


def _input_scales(labels) -> np.ndarray:
    typical = {"V_d": 1e4, "V_d_dot": 10.0, "h_d": 1e5, "h_d_dot": 100.0, "V_cmd": 1e4,
               "h_cmd": 1e5, "phi_in": 1.0, "delta_e_in": 0.1}  # fmt: skip
    return np.array([typical.get(s, 1.0) for s in labels])


def _evaluators(cl: ClosedLoop):
    """``(rhs, out)``: the interconnect's ``dynamics`` and ``output`` at ``(x, u)``, through
    the compiled loop when the design's blocks all have kernels (the same numbers, bit for
    bit, without python-control's per-call overhead), else python-control's."""
    cc = plugin_compiled_loop(cl)
    if cc is None:
        return (lambda x, u: cl.system.dynamics(0.0, x, u)), (
            lambda x, u: cl.system.output(0.0, x, u)
        )

    def rhs(x, u):
        return cc.evaluate(x, u)[0]

    def out(x, u):
        return cc.outputs(cc.evaluate(x, u)[1])

    return rhs, out


def generic_operating_point(cl: ClosedLoop, trim: TrimResult, *, tol: float = 1e-7):
    """Closed-loop equilibrium of a plug-in design at a trim (module docstring).

    Parameters
    ----------
    cl : ClosedLoop
        A plug-in design's closed loop with ``reference="external"``.
    trim : TrimResult
        A converged plant trim.
    tol : float
        Tolerance of the scaled residual (stationarity of every non-frozen state and the
        applied inputs against the trim inputs).

    Returns
    -------
    OperatingPoint
        ``ok = False`` with the reason when the solve fails or a command is saturated.
    """
    from scipy.optimize import root

    iface = _iface(cl)
    if cl.reference != "external":
        raise ValueError("operating points of a plug-in design need reference='external'")
    names = cl.state_names
    n = len(names)
    if not trim.converged:
        z = np.zeros(n)
        return OperatingPoint(False, f"trim did not converge: {trim.reason}", trim, z,
                              np.zeros(4), np.inf)  # fmt: skip
    u0 = np.array([trim.V, 0.0, trim.h, 0.0])
    x0 = np.asarray(iface.initial_state(cl, trim.state, u0), dtype=float)
    plant = [names.index(f"plant_{s}") for s in STATE_NAMES]
    x0[plant] = trim.state
    unknown = [i for i, s in enumerate(names) if matches(s, iface.equilibrium_states)]
    live = [i for i, s in enumerate(names) if not matches(s, iface.frozen_states)]
    scales = state_scales(cl)
    labels = list(cl.system.output_labels)
    i_phi, i_de = labels.index("phi"), labels.index("delta_e")
    lim = cl.plant_params.input_limits

    rhs, out = _evaluators(cl)

    def assemble(z):
        xx = x0.copy()
        xx[unknown] = z[2:] * scales[unknown]
        uu = np.array([z[0] * 1e4, 0.0, z[1] * 1e5, 0.0])
        return xx, uu

    def residual(z):
        xx, uu = assemble(z)
        y = out(xx, uu)
        r = np.empty(2 + len(unknown))
        r[0] = (y[i_phi] - trim.phi) / lim.phi.width
        r[1] = (y[i_de] - trim.delta_e) / lim.delta_e.width
        r[2:] = rhs(xx, uu)[unknown] / scales[unknown]
        return r

    z0 = np.concatenate([[trim.V / 1e4, trim.h / 1e5], x0[unknown] / scales[unknown]])
    sol = root(residual, z0, method="hybr", options={"xtol": 1e-14})
    xs, us = assemble(sol.x)
    xdot = rhs(xs, us)
    y = out(xs, us)
    scaled = np.concatenate([residual(sol.x), xdot[live] / scales[live]])
    res = float(np.max(np.abs(scaled)))
    sig = dict(zip(labels, y, strict=True))
    offsets = {k: float(sig[k]) for k in ("z_V", "z_h", "S_gamma") if k in sig}
    reason = ""
    if not np.isfinite(res) or res > tol:
        reason = f"no closed-loop equilibrium found (scaled residual {res:.3g}; {sol.message})"
    elif not lim.phi.lower < sig["phi_c"] < lim.phi.upper:
        reason = f"equilibrium phi_c = {sig['phi_c']:.4g} is saturated"
    elif not lim.delta_e.lower < sig["delta_e_c"] < lim.delta_e.upper:
        reason = f"equilibrium delta_e_c = {sig['delta_e_c']:.4g} rad is saturated"
    return OperatingPoint(not reason, reason, trim, xs, us, res, offsets)


def generic_linearization(
    cl: ClosedLoop,
    op: OperatingPoint,
    *,
    breaks: tuple[str, ...] = (),
    outputs: tuple[str, ...] | None = None,
    freeze_adaptation: bool = True,
) -> LinearModel:
    """Reduced linear model of a plug-in design at an operating point (same contract as
    :func:`fahv_analysis.linear.linearize.closed_loop_linearization`).

    Parameters
    ----------
    cl : ClosedLoop
        Built with ``reference="external"``.
    op : OperatingPoint
        From :func:`generic_operating_point`.
    breaks : tuple of str
        Plant inputs at which the loop is broken.
    outputs : tuple of str, optional
        Signals to output (default: the broken signals, or ``z_V, S_gamma``).
    freeze_adaptation : bool
        Remove the design's frozen states.
    """
    iface = _iface(cl)
    order = tuple(b for b in iface.loop_inputs if b in breaks)
    sys = broken_system(cl, order)
    u_full = np.concatenate([op.u, [op.trim.phi if b == "phi" else op.trim.delta_e for b in order]])
    jac = interconnect_jacobians(
        sys, op.x, u_full, state_scales(cl), _input_scales(sys.input_labels)
    )
    return reduced_model(
        cl, jac, tuple(sys.output_labels), order, outputs, freeze_adaptation, "vanishing dynamics"
    )


def generic_full_linearization(
    cl: ClosedLoop, op: OperatingPoint, outputs: tuple[str, ...] = ("z_V", "S_gamma")
) -> LinearModel:
    """Linearization of every state (adaptation included) of a plug-in design.

    Parameters
    ----------
    cl : ClosedLoop
        Built with ``reference="external"``.
    op : OperatingPoint
        The equilibrium.
    outputs : tuple of str
        Signals to output.
    """
    sys = cl.system
    A, B, C, D = interconnect_jacobians(
        sys, op.x, op.u, state_scales(cl), _input_scales(sys.input_labels)
    )
    labels = list(sys.output_labels)
    rows = [labels.index(o) for o in outputs]
    return LinearModel(
        A, B, C[rows], D[rows], tuple(cl.state_names), tuple(sys.input_labels), tuple(outputs)
    )
