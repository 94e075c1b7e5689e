"""Actuator saturation (21), (22): ``u = min(max(u_c, lower), upper)``.

Used for the fuel equivalence ratio phi and the elevator delta_e with the limits of
Table 3 (asymmetric limits are allowed, Remark 2).
"""

from __future__ import annotations

import control

from fahv_analysis.kernel import kernel
from fahv_analysis.system.block import AUTO, BlockSpec, SurfaceSpec, SwitchSpec, make_system
from fahv_analysis.system.blocks.base import check_limits

SATURATED_LOW, LINEAR, SATURATED_HIGH = -1, 0, 1


@kernel
def saturation_mode(u, lower, upper):
    """Which branch of (21)/(22) applies: -1 (at the lower limit), 0 (linear), +1 (upper)."""
    if u.real >= upper:
        return SATURATED_HIGH
    if u.real <= lower:
        return SATURATED_LOW
    return LINEAR


@kernel
def saturate_in_mode(u, lower, upper, mode):
    """The branch ``mode`` of (21)/(22) (the fast engine holds the mode over a step)."""
    if mode == SATURATED_HIGH:
        return 0.0 * u + upper
    if mode == SATURATED_LOW:
        return 0.0 * u + lower
    return u


@kernel
def saturate(u, lower, upper):
    """Saturation (21)/(22) of a command ``u`` to ``[lower, upper]`` (complex-step safe:
    the derivative is 1 inside and 0 outside the limits)."""
    return saturate_in_mode(u, lower, upper, saturation_mode(u, lower, upper))


@kernel
def saturation_output(t, x, u, p, modes, y):
    """Block output: ``y = sat(u)`` on the branch ``modes[0]`` (:data:`AUTO`: the state's)."""
    m = modes[0]
    if m == AUTO:
        m = saturation_mode(u[0], p[0], p[1])
    y[0] = saturate_in_mode(u[0], p[0], p[1], m)


@kernel
def saturation_modes(t, x, u, p, modes):
    """The branch the command selects."""
    modes[0] = saturation_mode(u[0], p[0], p[1])


@kernel
def saturation_transition(t, x0, x, u, p, old, new):
    """The branch after a step held at ``old``: the command's, except that a step which
    carried the command from one limit to the other switches first to the linear branch
    (the next step finds the other limit, so that both crossings are located)."""
    new[0] = saturation_mode(u[0], p[0], p[1])
    if new[0] == -old[0] and old[0] != LINEAR:
        new[0] = LINEAR


@kernel
def saturation_guard(q, old, new, x0, x, u, p):
    """``u - upper`` for a transition at the upper limit, else ``u - lower``."""
    if old == SATURATED_HIGH or (old == LINEAR and new == SATURATED_HIGH):
        return u[0].real - p[1]
    return u[0].real - p[0]


@kernel
def saturation_surfaces(t, x, u, p, w):
    """``[u - upper, u - lower]``."""
    w[0] = u[0].real - p[1]
    w[1] = u[0].real - p[0]


def saturation_spec(name: str, command: str, applied: str, lower: float, upper: float) -> BlockSpec:
    """Declaration of the saturation block (see :func:`saturation_block`).

    Parameters
    ----------
    name : str
        Block name (e.g. ``sat_phi``).
    command, applied : str
        Input (commanded) and output (applied) signal names.
    lower, upper : float
        Limits, ``lower < upper`` (units of the signal).
    """
    lo, hi = check_limits(name, "limits", lower, upper)
    eq = {"phi": "(21)", "delta_e": "(22)"}.get(applied, "")
    return BlockSpec(
        kind="saturation",
        name=name,
        inputs=(command,),
        outputs=(applied,),
        params={"lower": lo, "upper": hi},
        packed=("lower", "upper"),
        output=saturation_output,
        switches=(SwitchSpec(f"saturation {applied}", (SATURATED_LOW, LINEAR, SATURATED_HIGH)),),
        surfaces=(
            SurfaceSpec(f"{command} at its upper limit", "input", 0),
            SurfaceSpec(f"{command} at its lower limit", "input", 0),
        ),
        mode=saturation_modes,
        transition=saturation_transition,
        guard=saturation_guard,
        surface_values=saturation_surfaces,
        description=f"saturation {eq}".strip(),
    )


def saturation_block(
    name: str, command: str, applied: str, lower: float, upper: float
) -> control.NonlinearIOSystem:
    """Static saturation block.

    Parameters
    ----------
    name : str
        Block name (e.g. ``sat_phi``).
    command, applied : str
        Input (commanded) and output (applied) signal names.
    lower, upper : float
        Limits, ``lower < upper`` (units of the signal).
    """
    return make_system(saturation_spec(name, command, applied, lower, upper))
