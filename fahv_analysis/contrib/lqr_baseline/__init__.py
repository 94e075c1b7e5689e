"""Gain-scheduled LQR with integral action: the classic FAHV baseline (SPEC 4.1).

Linear-quadratic regulation of the rigid states with integral action on the velocity and
altitude errors, designed with ``control.lqr`` at the trims of a (V, h) grid of the
nominal model and scheduled over it (Groves, Sigthorsson, Serrani, Yurkovich, Bolender,
Doman, AIAA GNC 2005, for the linearized Bolender-Doman model). Both inputs saturate at
Table 3; back-calculation anti-windup on the integrators.

Built only from the public interface: the blocks library (references, saturation,
plant), a :class:`~fahv_analysis.system.block.BlockSpec` with numba kernels for its own
controller block (:mod:`.blocks`: the generated compiled loop and the adaptive engine run
the design), :func:`fahv_analysis.trim.trim_points`, the model Jacobians and
:mod:`fahv_analysis.system.designs`. Registered as ``lqr-baseline`` in the entry-point
group ``fahv_analysis.designs``; ``--gains FILE`` takes another weight file
(``lqr-baseline.toml`` is the shipped one).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fahv_analysis.errors import BadInput
from fahv_analysis.model.cfm import STATE_NAMES
from fahv_analysis.params import ParameterSet
from fahv_analysis.system.block import spec_of
from fahv_analysis.system.blocks.plant import PLANT_SCALES, plant_block
from fahv_analysis.system.blocks.references import constant_qbar_block, prefilter_block
from fahv_analysis.system.blocks.saturation import saturation_block
from fahv_analysis.system.closed_loop import BlockInfo, ClosedLoop, connect_blocks
from fahv_analysis.system.designs import Design
from fahv_analysis.system.interface import REFERENCE_INPUTS, DesignInterface

from .blocks import lqr_block, lqr_law_into
from .schedule import N_TABLE, design_schedule
from .weights import LQRWeights, load_weights

NAME = "lqr-baseline"
#: typical magnitudes of the reference states (as the paper's designs declare them)
_REF_SCALES = {
    "V": {"scale": PLANT_SCALES["V"], "rate_scale": 10.0},
    "h": {"scale": PLANT_SCALES["h"], "rate_scale": 100.0},
}
__all__ = ["NAME", "build", "load_weights", "design_schedule"]


def _weights(gains) -> LQRWeights:
    if gains is None or gains == "paper" or gains == NAME:
        return load_weights()
    if isinstance(gains, str | Path) and Path(gains).suffix == ".toml":
        return load_weights(gains)
    raise BadInput(
        f"--gains {gains!s}: the lqr-baseline design takes an LQR weight file (.toml, like "
        "its lqr-baseline.toml), not a gain set of the paper's design"
    )


def _initial_state(nominal: ParameterSet):
    """Initial state: references at the plant's V, h; integrators such that the command
    equals the nominal trim input at the start (bumpless start)."""

    def initial_state(cl: ClosedLoop, plant_state: np.ndarray, u: np.ndarray) -> np.ndarray:
        from fahv_analysis.trim import trim_level_flight

        names = cl.state_names
        x = np.zeros(len(names))
        for i, s in enumerate(STATE_NAMES):
            x[names.index(f"plant_{s}")] = plant_state[i]
        V, h = float(plant_state[0]), float(plant_state[1])
        for label, v in (("ref_V_r", V), ("ref_h_r", h)):
            if label in names:
                x[names.index(label)] = v
        tr = trim_level_flight(V, h, float(plant_state[2]), nominal)
        if not tr.converged:
            return x  # integrators at 0: no trim to start from
        spec = spec_of(cl.system.syslist[[s.name for s in cl.system.syslist].index("lqr")])
        inputs = np.array([*plant_state[:5], V, 0.0, h, 0.0, tr.phi, tr.delta_e])
        y, row = np.empty(6), np.empty(N_TABLE)
        lqr_law_into(np.zeros(2), inputs, spec.pack(cl.system.params), y, row)
        Ki = row[:14].reshape(2, 7)[:, 5:]
        xi = np.linalg.solve(Ki, y[:2] - np.array([tr.phi, tr.delta_e]))
        x[names.index("lqr_int_z_V")] = xi[0]
        x[names.index("lqr_int_z_h")] = xi[1]
        return x

    return initial_state


def build(
    vehicle_params: ParameterSet,
    gains=None,
    *,
    plant_params: ParameterSet | None = None,
    reference: str = "step",
    omega_f: float = 0.03,
    zeta_f: float = 0.95,
    qbar_c: float = 2075.44,
) -> Design:
    """Gain-scheduled LQR with integral action on z_V and z_h (SPEC 4.1).

    Parameters
    ----------
    vehicle_params : ParameterSet
        Nominal vehicle (the schedule is designed on it).
    gains : str, Path or None
        An LQR weight file (default: the shipped ``lqr-baseline.toml``).
    plant_params : ParameterSet, optional
        The simulated plant (default ``vehicle_params``).
    reference : {"step", "constant_qbar", "external"}
        Reference generation (:mod:`fahv_analysis.system.designs`).
    omega_f, zeta_f, qbar_c : float
        Prefilter [rad/s], damping [-], constant dynamic pressure [psf].
    """
    weights = _weights(gains)
    schedule = design_schedule(vehicle_params, weights)
    plant = vehicle_params if plant_params is None else plant_params
    lim = plant.input_limits
    blocks: list[BlockInfo] = []

    def add(group, sys):
        blocks.append(BlockInfo(sys.name, group, sys))

    if reference == "step":
        add("references", prefilter_block("ref_V", "V", omega_f, zeta_f, **_REF_SCALES["V"]))
        add("references", prefilter_block("ref_h", "h", omega_f, zeta_f, **_REF_SCALES["h"]))
    elif reference == "constant_qbar":
        add("references", prefilter_block("ref_h", "h", omega_f, zeta_f, **_REF_SCALES["h"]))
        atm = vehicle_params.atmosphere
        add("references", constant_qbar_block(qbar_c, atm.rho0, atm.h0, atm.hs))
    add("velocity controller", lqr_block(schedule, weights.tracking_time))
    add("actuators", saturation_block("sat_phi", "phi_c", "phi", lim.phi.lower, lim.phi.upper))
    add(
        "actuators",
        saturation_block("sat_delta_e", "delta_e_c", "delta_e", lim.delta_e.lower,
                         lim.delta_e.upper),
    )  # fmt: skip
    add("plant", plant_block(plant))
    inplist = list(REFERENCE_INPUTS[reference])
    outlist = list(STATE_NAMES)
    if reference != "external":
        outlist += ["V_d", "V_d_dot", "h_d", "h_d_dot"]
    outlist += ["z_V", "z_h", "S_gamma", "gamma_d", "phi_c", "phi", "delta_e_c", "delta_e"]
    sys, conns = connect_blocks(blocks, inplist, outlist, f"closed_loop_{NAME}")
    iface = DesignInterface(
        loop_inputs=("phi", "delta_e"),
        plant_block="plant",
        frozen_states=(),
        vanishing_states=(),
        equilibrium_states=("lqr_int_",),
        initial_state=_initial_state(vehicle_params),
        compiled=True,
        notes=schedule.notes(),
    )
    cl = ClosedLoop(
        system=sys, design=NAME, reference=reference, blocks=tuple(blocks), config=None,
        plant_params=plant, nominal_params=vehicle_params, connections=conns, interface=iface,
    )  # fmt: skip
    return Design(NAME, cl, build.description, weights.name)


build.description = (
    "gain-scheduled LQR with integral action on z_V, z_h (control.lqr at the trims of a "
    "(V, h) grid), Table-3 saturation, back-calculation anti-windup"
)
