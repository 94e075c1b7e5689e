"""First-order DSC command filters (52), (62) and the gamma_d-dot filter (SPEC 4 item 3).

    tau y' + y = u,      so    y' = (u - y) / tau

The filter outputs its value ``y`` (the filtered command, e.g. alpha_d) and its rate
``y'`` (used as the command derivative in the next DSC step, e.g. alpha_d-dot in (57)).
Unit DC gain; for a bounded input the output stays within the input's range; the lag
error ``|y - u|`` of a ramp-like input is at most ``tau sup|u'|``.
"""

from __future__ import annotations

import control

from fahv_analysis.kernel import kernel
from fahv_analysis.system.block import ROLE_FILTER, BlockSpec, StateSpec, make_system
from fahv_analysis.system.blocks.base import check_positive


@kernel
def command_filter_rate(y, u, tau):
    """Rate ``(u - y)/tau`` of the first-order filter (52)/(62) [units of y per s]."""
    return (u - y) / tau


@kernel
def filter_update(t, x, u, p, modes, xdot):
    """State derivative ``(u - y)/tau``."""
    xdot[0] = command_filter_rate(x[0], u[0], p[0])


@kernel
def filter_output_value_rate(t, x, u, p, modes, y):
    """Outputs ``[y, y']``."""
    y[0] = x[0]
    y[1] = command_filter_rate(x[0], u[0], p[0])


@kernel
def filter_output_value(t, x, u, p, modes, y):
    """Output ``[y]``."""
    y[0] = x[0]


@kernel
def filter_output_rate(t, x, u, p, modes, y):
    """Output ``[y']``."""
    y[0] = command_filter_rate(x[0], u[0], p[0])


def command_filter_spec(
    name: str,
    command: str,
    value: str | None,
    rate: str | None,
    tau: float,
    *,
    scale: float = 1.0,
    description: str = "",
) -> BlockSpec:
    """Declaration of the first-order command filter (see :func:`command_filter_block`).

    Parameters
    ----------
    name : str
        Block name (e.g. ``filter_alpha``).
    command : str
        Input signal (e.g. ``alpha_d_bar``).
    value, rate : str or None
        Output names of the filtered value and of its rate; ``None`` omits the output.
    tau : float
        Time constant [s], > 0.
    scale : float
        Typical magnitude of the state [units of the command].
    description : str
        One line for diagrams.
    """
    tau = check_positive(name, "tau", tau)
    if value is None and rate is None:
        raise ValueError(f"block {name!r}: needs at least one output")
    outputs = tuple(s for s in (value, rate) if s is not None)
    if value is not None and rate is not None:
        out = filter_output_value_rate
    elif value is not None:
        out = filter_output_value
    else:
        out = filter_output_rate
    state = StateSpec("y", scale=scale, initial=command, roles={ROLE_FILTER}, signal=value)
    return BlockSpec(
        kind="command filter",
        name=name,
        inputs=(command,),
        outputs=outputs,
        states=(state,),
        params={"tau": tau},
        packed=("tau",),
        update=filter_update,
        output=out,
        feedthrough=rate is not None,
        description=description or f"{command} filter",
    )


def command_filter_block(
    name: str,
    command: str,
    value: str | None,
    rate: str | None,
    tau: float,
    *,
    scale: float = 1.0,
    description: str = "",
) -> control.NonlinearIOSystem:
    """First-order command filter; its state starts at its command.

    Parameters
    ----------
    name : str
        Block name (e.g. ``filter_alpha``).
    command : str
        Input signal (e.g. ``alpha_d_bar``).
    value, rate : str or None
        Output names of the filtered value and of its rate; ``None`` omits the output.
    tau : float
        Time constant [s], > 0.
    scale : float
        Typical magnitude of the state [units of the command].
    description : str
        One line for diagrams.
    """
    return make_system(
        command_filter_spec(name, command, value, rate, tau, scale=scale, description=description)
    )
