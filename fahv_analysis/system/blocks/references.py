"""Reference generation of the scenarios (paper section 5, SPEC 4 item 1).

Scenarios 1/2: each step command passes through the prefilter

    r'' = omega_f^2 (c - r) - 2 zeta_f omega_f r'

(the transfer function omega_f^2 / (s^2 + 2 zeta_f omega_f s + omega_f^2))

giving ``(r, r')`` = ``(V_d, V_d')`` and ``(h_d, h_d')``.

Scenarios 3/4 (constant dynamic pressure): ``h_d`` from the prefilter and

    V_d  = sqrt(2 qbar_c exp((h_d - h0)/hs) / rho0),      V_d' = V_d h_d' / (2 hs)

(the chain rule of the paper's relation).
"""

from __future__ import annotations

import control
import numpy as np

from fahv_analysis.kernel import kernel
from fahv_analysis.system.block import ROLE_REFERENCE, BlockSpec, StateSpec, make_system
from fahv_analysis.system.blocks.base import check_finite, check_positive


@kernel
def prefilter_rates(r, r_dot, command, omega, zeta):
    """``(r', r'')`` of the second-order reference prefilter."""
    return r_dot, omega * omega * (command - r) - 2.0 * zeta * omega * r_dot


@kernel
def constant_qbar_speed(h_d, h_d_dot, qbar_c, rho0, h0, hs):
    """Speed ``V_d`` [ft/s] and its rate ``V_d'`` [ft/s^2] that keep the dynamic pressure
    at ``qbar_c`` [psf] along the altitude reference ``h_d`` [ft], ``h_d'`` [ft/s]."""
    v = np.sqrt(2.0 * qbar_c * np.exp((h_d - h0) / hs) / rho0)
    return v, v * h_d_dot / (2.0 * hs)


@kernel
def prefilter_update(t, x, u, p, modes, xdot):
    """``[r', r'']`` from ``x = [r, r']``, ``u = [command]``, ``p = [omega, zeta]``."""
    a, b = prefilter_rates(x[0], x[1], u[0], p[0], p[1])
    xdot[0] = a
    xdot[1] = b


@kernel
def prefilter_output(t, x, u, p, modes, y):
    """Outputs ``[r, r']``."""
    y[0] = x[0]
    y[1] = x[1]


def prefilter_spec(
    name: str,
    signal: str,
    omega: float,
    zeta: float,
    outputs: tuple[str, str] | None = None,
    *,
    scale: float = 1.0,
    rate_scale: float = 1.0,
) -> BlockSpec:
    """Declaration of the reference prefilter (see :func:`prefilter_block`).

    Parameters
    ----------
    name : str
        Block name (e.g. ``ref_V``).
    signal : str
        ``V`` or ``h`` (names the signals).
    omega : float
        Natural frequency [rad/s], > 0 (paper: 0.03).
    zeta : float
        Damping ratio, > 0 (paper: 0.95).
    outputs : (str, str), optional
        Names of the two outputs.
    scale, rate_scale : float
        Typical magnitudes of ``r`` and ``r'`` (units of the signal, per s).
    """
    omega = check_positive(name, "omega", omega)
    zeta = check_positive(name, "zeta", zeta)
    value, rate = outputs if outputs else (f"{signal}_d", f"{signal}_d_dot")
    return BlockSpec(
        kind="reference prefilter",
        name=name,
        inputs=(f"{signal}_cmd",),
        outputs=(value, rate),
        states=(
            StateSpec("r", scale, initial=signal, roles={ROLE_REFERENCE}, signal=value),
            StateSpec("r_dot", rate_scale, initial=0.0, roles={ROLE_REFERENCE}, signal=rate),
        ),
        params={"omega": omega, "zeta": zeta},
        packed=("omega", "zeta"),
        update=prefilter_update,
        output=prefilter_output,
        feedthrough=False,
        description="prefilter",
    )


def prefilter_block(
    name: str,
    signal: str,
    omega: float,
    zeta: float,
    outputs: tuple[str, str] | None = None,
    *,
    scale: float = 1.0,
    rate_scale: float = 1.0,
) -> control.NonlinearIOSystem:
    """Second-order reference prefilter of one command.

    Inputs ``<signal>_cmd``; states ``r, r_dot``; outputs ``<signal>_d``, ``<signal>_d_dot``
    (or the two names in ``outputs``, e.g. ``("V_r", "V_r_dot")`` ahead of a reference
    governor). The reference starts at the current value of ``signal`` with zero rate.

    Parameters
    ----------
    name : str
        Block name (e.g. ``ref_V``).
    signal : str
        ``V`` or ``h`` (names the signals).
    omega : float
        Natural frequency [rad/s], > 0 (paper: 0.03).
    zeta : float
        Damping ratio, > 0 (paper: 0.95).
    outputs : (str, str), optional
        Names of the two outputs.
    scale, rate_scale : float
        Typical magnitudes of ``r`` and ``r'`` (units of the signal, per s).
    """
    return make_system(
        prefilter_spec(name, signal, omega, zeta, outputs, scale=scale, rate_scale=rate_scale)
    )


@kernel
def constant_qbar_output(t, x, u, p, modes, y):
    """``[V_d, V_d']`` from ``u = [h_d, h_d']``, ``p = [qbar_c, rho0, h0, hs]``."""
    v, vd = constant_qbar_speed(u[0], u[1], p[0], p[1], p[2], p[3])
    y[0] = v
    y[1] = vd


def constant_qbar_spec(
    qbar_c: float,
    rho0: float,
    h0: float,
    hs: float,
    name: str = "ref_qbar",
    outputs: tuple[str, str] = ("V_d", "V_d_dot"),
) -> BlockSpec:
    """Declaration of the constant-qbar block (see :func:`constant_qbar_block`).

    Parameters
    ----------
    qbar_c : float
        Dynamic pressure to hold [psf] (paper: 2075.44).
    rho0, h0, hs : float
        Density model of the vehicle parameters [slug/ft^3, ft, ft].
    name : str
        Block name.
    outputs : (str, str)
        Names of the two outputs.
    """
    return BlockSpec(
        kind="constant qbar",
        name=name,
        inputs=("h_d", "h_d_dot"),
        outputs=tuple(outputs),
        params={
            "qbar_c": check_positive(name, "qbar_c", qbar_c),
            "rho0": check_positive(name, "rho0", rho0),
            "h0": check_finite(name, "h0", h0),
            "hs": check_positive(name, "hs", hs),
        },
        packed=("qbar_c", "rho0", "h0", "hs"),
        output=constant_qbar_output,
        description="constant qbar (V_d, V_d')",
    )


def constant_qbar_block(
    qbar_c: float,
    rho0: float,
    h0: float,
    hs: float,
    name: str = "ref_qbar",
    outputs: tuple[str, str] = ("V_d", "V_d_dot"),
) -> control.NonlinearIOSystem:
    """Static block ``(h_d, h_d_dot) -> (V_d, V_d_dot)`` at constant dynamic pressure
    (``outputs`` renames the two outputs, e.g. ahead of a reference governor).

    Parameters
    ----------
    qbar_c : float
        Dynamic pressure to hold [psf] (paper: 2075.44).
    rho0, h0, hs : float
        Density model of the vehicle parameters [slug/ft^3, ft, ft].
    name : str
        Block name.
    outputs : (str, str)
        Names of the two outputs.
    """
    return make_system(constant_qbar_spec(qbar_c, rho0, h0, hs, name, outputs))
