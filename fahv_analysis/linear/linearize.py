"""Exact linearization of the closed loop (SPEC 7.2, 7.3).

The Jacobians of the compiled closed-loop right-hand side generated from the interconnect
(:func:`fahv_analysis.system.compiled.compile_closed_loop`) are taken by complex-step
differentiation: every block kernel is complex-step safe, so ``A = df/dx``, ``B = df/du``
and the signal Jacobians ``C, D`` are exact to rounding. The switching branches are those
of the operating point (saturations linear, dead bands and bands as the state selects).

For margins and certificates the model is reduced as SPEC 7.2 prescribes:

- adaptation frozen: the states the blocks declare as adaptive weights (``w_V``, the MLP
  estimate ``varphi_hat``) or robust terms (``xi_phi``, ``xi_delta_e``) are held (removed
  as states; :data:`FROZEN_ROLES`);
- references enter as external inputs (use a closed loop with ``reference="external"``;
  states with the role ``reference`` are removed);
- states whose linearized dynamics vanish identically (zero row in ``A`` and ``B``: the
  printed sigma frozen in its band) are removed.

A plug-in design (``cl.interface`` given) is linearized the same way when every block of
its loop has kernels (:func:`plugin_compiled_loop`); it declares its frozen and vanishing
states and its plant block (where the loops break) in its
:class:`~fahv_analysis.system.interface.DesignInterface` instead of state roles
(:func:`declared_removals`). A plug-in design with a block without kernels falls back to
the finite-difference linearization of its interconnect (:mod:`fahv_analysis.linear.generic`).

What was removed, and why, is recorded in :attr:`LinearModel.removed`. The poles of the
full-state linearization (adaptation included) are available from :func:`full_linearization`.
"""

from __future__ import annotations

import numpy as np

from fahv_analysis.linear.operating_point import OperatingPoint
from fahv_analysis.linear.reduction import (
    FROZEN_ROLES,
    declared_removals,
    plugin_compiled_loop,
    reduced_model,
)
from fahv_analysis.linear.types import LinearModel
from fahv_analysis.system.closed_loop import ClosedLoop
from fahv_analysis.system.compiled import CompiledLoop, compile_closed_loop

COMPLEX_STEP = 1e-30
__all__ = [
    "COMPLEX_STEP",
    "FROZEN_ROLES",
    "closed_loop_linearization",
    "compiled_jacobians",
    "declared_removals",
    "full_linearization",
    "plugin_compiled_loop",
    "reduced_model",
]


def compiled_jacobians(
    cc: CompiledLoop, x: np.ndarray, u: np.ndarray, modes=None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Complex-step Jacobians of the compiled closed loop at ``(x, u)``.

    Parameters
    ----------
    cc : CompiledLoop
        The compiled closed loop.
    x, u : ndarray
        State and input at which to differentiate.
    modes : ndarray, optional
        Saturation/dead-band branches to hold (default: those at ``(x, u)``).

    Returns
    -------
    A, B : ndarray
        ``d xdot / dx`` (n x n) and ``d xdot / du`` (n x m).
    C, D : ndarray
        ``d signals / dx`` and ``d signals / du`` over all signals of the loop
        (:attr:`~fahv_analysis.system.compiled.CompiledLoop.signal_names`).
    """
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    n, m = len(x), len(u)
    ns = cc.n_signals
    A = np.zeros((n, n))
    C = np.zeros((ns, n))
    B = np.zeros((n, m))
    D = np.zeros((ns, m))
    uc = u.astype(complex)
    for j in range(n):
        xc = x.astype(complex)
        xc[j] += 1j * COMPLEX_STEP
        f, s = cc.evaluate(xc, uc, modes)
        A[:, j] = f.imag / COMPLEX_STEP
        C[:, j] = s.imag / COMPLEX_STEP
    xc = x.astype(complex)
    for j in range(m):
        uj = u.astype(complex)
        uj[j] += 1j * COMPLEX_STEP
        f, s = cc.evaluate(xc, uj, modes)
        B[:, j] = f.imag / COMPLEX_STEP
        D[:, j] = s.imag / COMPLEX_STEP
    return A, B, C, D


def _operating_modes(cc: CompiledLoop, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    return cc.modes_at(x, u)


def _break_values(op: OperatingPoint, breaks: tuple[str, ...]) -> list[float]:
    """The trim values of the broken plant inputs (the break inputs at the point)."""
    return [op.trim.phi if b == "phi" else op.trim.delta_e for b in breaks]


def full_linearization(
    cl: ClosedLoop,
    op: OperatingPoint,
    outputs: tuple[str, ...] = ("z_V", "S_gamma", "phi", "delta_e"),
) -> LinearModel:
    """Linearization of every state of the closed loop (adaptation included).

    Parameters
    ----------
    cl : ClosedLoop
        Built with ``reference="external"``.
    op : OperatingPoint
        The closed-loop equilibrium.
    outputs : tuple of str
        Signal names to output.
    """
    if cl.interface is not None:  # a plug-in design: compiled if it can be
        cc = plugin_compiled_loop(cl)
        if cc is None:
            from fahv_analysis.linear.generic import generic_full_linearization

            return generic_full_linearization(cl, op, outputs)
    else:
        cc = compile_closed_loop(cl)
    modes = _operating_modes(cc, op.x, op.u)
    A, B, C, D = compiled_jacobians(cc, op.x, op.u, modes)
    rows = [cc.signal_index(o) for o in outputs]
    return LinearModel(
        A, B, C[rows], D[rows], cc.state_names, tuple(cl.system.input_labels), tuple(outputs)
    )


def closed_loop_linearization(
    cl: ClosedLoop,
    op: OperatingPoint,
    *,
    breaks: tuple[str, ...] = (),
    outputs: tuple[str, ...] | None = None,
    freeze_adaptation: bool = True,
) -> LinearModel:
    """Reduced linear model of the closed loop at an operating point (SPEC 7.2).

    The paper's designs and the plug-in designs whose blocks all have kernels are
    linearized through the compiled loop (:func:`compiled_jacobians`, exact); a plug-in
    design with a block without kernels through its interconnect
    (:func:`fahv_analysis.linear.generic.generic_linearization`, finite differences).

    Parameters
    ----------
    cl : ClosedLoop
        Built with ``reference="external"`` (references are inputs).
    op : OperatingPoint
        From :func:`~fahv_analysis.linear.operating_point.closed_loop_operating_point`.
    breaks : tuple of str
        Open the loop at these plant inputs (``"phi"``, ``"delta_e"``); the model's inputs
        are then the broken plant inputs and, by default, its outputs the applied signals
        at the same points (the loop transfer is ``L = -G``, negative feedback).
    outputs : tuple of str, optional
        Signal names to output (default: the broken signals, or ``z_V, S_gamma``).
    freeze_adaptation : bool
        Hold the adaptive states (module docstring).

    Returns
    -------
    LinearModel
        Inputs: the break inputs when ``breaks`` is given, else the external references.
    """
    if cl.reference != "external":
        raise ValueError(
            "linearize a closed loop built with reference='external' "
            "(references are inputs, SPEC 7.2)"
        )
    vanishing = "vanishing dynamics (frozen in its band)"
    if cl.interface is not None:  # a plug-in design: compiled if it can be
        cc = plugin_compiled_loop(cl, tuple(breaks))
        if cc is None:
            from fahv_analysis.linear.generic import generic_linearization

            return generic_linearization(
                cl, op, breaks=breaks, outputs=outputs, freeze_adaptation=freeze_adaptation
            )
        vanishing = "vanishing dynamics"
        unbroken = plugin_compiled_loop(cl)
    else:
        cc = compile_closed_loop(cl, breaks)
        unbroken = compile_closed_loop(cl)
    u_full = np.concatenate([op.u, _break_values(op, cc.breaks)])
    modes = _operating_modes(unbroken, op.x, op.u)
    jac = compiled_jacobians(cc, op.x, u_full, modes)
    return reduced_model(cl, jac, cc.signal_names, cc.breaks, outputs, freeze_adaptation, vanishing)
