"""Altitude guidance (37): the flight-path-angle command

    gamma_d = (-k_h (h - h_d) + h_d') / V            [rad]

(erratum E6: the printed ``h_d`` in the numerator is its derivative).
"""

from __future__ import annotations

import control

from fahv_analysis.kernel import kernel
from fahv_analysis.system.block import BlockSpec, make_system
from fahv_analysis.system.blocks.base import check_positive


@kernel
def flight_path_command(h, h_d, h_d_dot, V, k_h):
    """gamma_d of (37) [rad].

    For ``V <= 0`` (not a flight condition) the command is 0 instead of inf: python-control
    evaluates every block once with all internal signals at zero while it resolves the
    interconnect, and a non-finite output there would poison every signal (0 * inf = nan in
    its connection matrix product). Such a value is never part of a converged evaluation.
    """
    if V.real <= 0.0:
        return 0.0 * V
    return (-k_h * (h - h_d) + h_d_dot) / V


@kernel
def guidance_output(t, x, u, p, modes, y):
    """Output ``gamma_d`` of (37) from ``u = [h, h_d, h_d_dot, V]``, ``p = [k_h]``."""
    y[0] = flight_path_command(u[0], u[1], u[2], u[3], p[0])


def guidance_spec(k_h: float, name: str = "guidance") -> BlockSpec:
    """Declaration of the guidance block (see :func:`guidance_block`).

    Parameters
    ----------
    k_h : float
        Altitude error gain [1/s], > 0.
    name : str
        Block name.
    """
    return BlockSpec(
        kind="guidance",
        name=name,
        inputs=("h", "h_d", "h_d_dot", "V"),
        outputs=("gamma_d",),
        params={"k_h": check_positive(name, "k_h", k_h)},
        packed=("k_h",),
        output=guidance_output,
        description="guidance (37)",
    )


def guidance_block(k_h: float, name: str = "guidance") -> control.NonlinearIOSystem:
    """Static guidance block: inputs ``h, h_d, h_d_dot, V``; output ``gamma_d``.

    Parameters
    ----------
    k_h : float
        Altitude error gain [1/s], > 0.
    name : str
        Block name.
    """
    return make_system(guidance_spec(k_h, name))
