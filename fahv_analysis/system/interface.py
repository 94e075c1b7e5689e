"""What the analyses need to know about a design besides its interconnect (issue 14 §1).

A design (see :mod:`fahv_analysis.system.designs`) returns a
:class:`~fahv_analysis.system.closed_loop.ClosedLoop` whose ``interface`` field holds a
:class:`DesignInterface`: where the loops are broken (the plant inputs), which states are
held for linearization (adaptation frozen), which vanish at an equilibrium (removed from
the reduced model), which states are solved for at a closed-loop equilibrium, and which
signals the metrics read. The paper's designs carry ``interface = None``: the compiled
closed loop of :mod:`fahv_analysis.system.compiled` knows them.

The signal contract (what every design's interconnect must output, besides the 11 plant
states): ``V_d, V_d_dot, h_d, h_d_dot`` (unless the references are external inputs),
``z_V`` [ft/s], ``z_h`` [ft], ``S_gamma`` [rad] (flight-path-angle error of the design, or
its equivalent), ``phi_c, phi`` (commanded and applied fuel equivalence ratio [-]),
``delta_e_c, delta_e`` (commanded and applied elevator [rad]). The interconnect inputs
depend on the reference kind: ``[V_cmd, h_cmd]`` (step), ``[h_cmd]`` (constant qbar) or
``[V_d, V_d_dot, h_d, h_d_dot]`` (external).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

#: signals every design outputs (besides the plant states and the references)
REQUIRED_SIGNALS = ("z_V", "z_h", "S_gamma", "phi_c", "phi", "delta_e_c", "delta_e")
REFERENCE_SIGNALS = ("V_d", "V_d_dot", "h_d", "h_d_dot")
REFERENCE_INPUTS = {
    "step": ("V_cmd", "h_cmd"),
    "constant_qbar": ("h_cmd",),
    "external": ("V_d", "V_d_dot", "h_d", "h_d_dot"),
}


@dataclass(frozen=True)
class DesignInterface:
    """The analysis-facing declaration of a design.

    Attributes
    ----------
    loop_inputs : tuple of str
        Plant inputs where loops are broken for margins (SPEC 7.3), ``("phi", "delta_e")``.
    plant_block : str
        Name of the plant block (the block whose inputs are replaced at a loop break).
    frozen_states : tuple of str
        State-label prefixes held constant for linearization (adaptive states).
    vanishing_states : tuple of str
        State-label prefixes whose dynamics vanish at an equilibrium (removed from the
        reduced model with that reason, like the printed sigma frozen in its band).
    equilibrium_states : tuple of str
        State-label prefixes solved for at a closed-loop equilibrium (integrators,
        filters); every other non-plant state keeps its :attr:`initial_state` value.
    metric_signals : dict
        The signals that the metrics read, by role: ``{"z_V": ..., "z_h": ...}``.
    initial_state : callable
        ``initial_state(cl, plant_state, u) -> x``: the interconnect's initial state from a
        plant state (11,) and the interconnect input ``u`` (references start at the
        plant's V and h with zero rates).
    state_scales : callable or None
        ``state_scales(cl) -> ndarray``: typical magnitude of each state (tolerances of the
        reference engine, steps of the numerical linearization); default 1 for non-plant
        states.
    compiled : bool
        Whether the fast engine has the design's kernels (else the python-control
        engine runs it, and the result says so). Operating points and linearizations of
        a plug-in design come from its compiled loop when every block has kernels (exact
        complex-step Jacobians, :mod:`fahv_analysis.linear.linearize`), else from its
        interconnect (:mod:`fahv_analysis.linear.generic`, finite differences).
    notes : tuple of str
        What the design's construction recorded (grid points filled, and the like).
    """

    loop_inputs: tuple[str, ...] = ("phi", "delta_e")
    plant_block: str = "plant"
    frozen_states: tuple[str, ...] = ()
    vanishing_states: tuple[str, ...] = ()
    equilibrium_states: tuple[str, ...] = ()
    metric_signals: dict[str, str] = field(default_factory=lambda: {"z_V": "z_V", "z_h": "z_h"})
    initial_state: Callable[..., np.ndarray] | None = None
    state_scales: Callable[..., np.ndarray] | None = None
    compiled: bool = False
    notes: tuple[str, ...] = ()


def matches(label: str, prefixes: tuple[str, ...]) -> bool:
    """Whether a state label starts with one of ``prefixes``.

    Parameters
    ----------
    label : str
        Interconnect state label.
    prefixes : tuple of str
        Label prefixes.
    """
    return any(label.startswith(p) for p in prefixes)
