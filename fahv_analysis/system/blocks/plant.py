"""The CFM plant block: inputs the applied ``phi`` and ``delta_e``, states and outputs
the 11 CFM states (SPEC 2). The canard gearing ``delta_c = k_ec0 delta_e`` is inside
(:func:`fahv_analysis.model.cfm.cfm_rhs_kernel`)."""

from __future__ import annotations

import control
import numpy as np

from fahv_analysis.kernel import kernel
from fahv_analysis.model.cfm import STATE_NAMES, STATE_UNITS, cfm_rhs_kernel
from fahv_analysis.model.vector import as_packed
from fahv_analysis.params import ParameterSet
from fahv_analysis.system.block import (
    ROLE_FLEXIBLE,
    ROLE_PLANT,
    BlockSpec,
    StateSpec,
    make_system,
    state_label,
)

#: typical magnitude of each CFM state (tolerances and difference steps), in its unit
PLANT_SCALES = {
    "V": 1e4,
    "h": 1e5,
    "gamma": 0.05,
    "alpha": 0.1,
    "Q": 0.1,
    "eta1": 1.0,
    "eta2": 0.1,
    "eta3": 0.1,
    "eta1_dot": 1.0,
    "eta2_dot": 1.0,
    "eta3_dot": 1.0,
}
#: ranges outside which a simulation is declared diverged (not a flight condition)
PLANT_BOUNDS = {
    "V": (1000.0, 30000.0),
    "h": (0.0, 300000.0),
    "gamma": (-1.0, 1.0),
    "alpha": (-1.0, 1.0),
    "Q": (-5.0, 5.0),
}


@kernel
def plant_update(t, x, u, p, modes, xdot):
    """CFM (1)-(8): ``xdot = f(x, [phi, delta_e])``, ``p`` the packed vehicle parameters."""
    cfm_rhs_kernel(x, u, p, xdot)


@kernel
def plant_output(t, x, u, p, modes, y):
    """The outputs are the states."""
    for i in range(x.shape[0]):
        y[i] = x[i]


def plant_states() -> tuple[StateSpec, ...]:
    """The declarations of the 11 CFM states (scales, roles, divergence bounds)."""
    return tuple(
        StateSpec(
            s,
            scale=PLANT_SCALES[s],
            roles={ROLE_PLANT, ROLE_FLEXIBLE} if s.startswith("eta") else {ROLE_PLANT},
            signal=s,
            bounds=PLANT_BOUNDS.get(s),
            label=f"{s} [{unit}]",
        )
        for s, unit in zip(STATE_NAMES, STATE_UNITS, strict=True)
    )


def plant_spec(params: ParameterSet | np.ndarray, name: str = "plant") -> BlockSpec:
    """Declaration of the CFM plant block (see :func:`plant_block`).

    Parameters
    ----------
    params : ParameterSet or ndarray
        Vehicle parameters (possibly perturbed, SPEC 3.6) or their packed vector.
    name : str
        Block name; states are named after :data:`~fahv_analysis.model.cfm.STATE_NAMES`.
    """
    states = plant_states()
    return BlockSpec(
        kind="plant",
        name=name,
        inputs=("phi", "delta_e"),
        outputs=tuple(STATE_NAMES),
        states=states,
        params={"p": as_packed(params)},
        packed=("p",),
        update=plant_update,
        output=plant_output,
        feedthrough=False,
        description="CFM (1)-(8)",
    )


def plant_block(
    params: ParameterSet | np.ndarray, name: str = "plant"
) -> control.NonlinearIOSystem:
    """CFM plant as a ``NonlinearIOSystem``.

    Parameters
    ----------
    params : ParameterSet or ndarray
        Vehicle parameters (possibly perturbed, SPEC 3.6) or their packed vector.
    name : str
        Block name; states are named after :data:`~fahv_analysis.model.cfm.STATE_NAMES`.
    """
    return make_system(plant_spec(params, name))


def plant_state_labels(name: str = "plant") -> dict[str, str]:
    """CFM state name -> interconnect label of the plant block ``name``."""
    return {s: state_label(name, s) for s in STATE_NAMES}


def flexible_state_names() -> tuple[str, ...]:
    """The CFM states the plant declares as flexible modes."""
    return tuple(s.name for s in plant_states() if ROLE_FLEXIBLE in s.roles)
