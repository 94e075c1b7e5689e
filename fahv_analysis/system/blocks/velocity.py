"""RBF velocity controller (31)-(33) and its unconstrained form (93).

    z_V   = V - V_d
    phi_c = -k_V (z_V - sigma_phi) + V_d' - z_V mu_phi/(xi_phi^2 + z_V^2) - w_V^T xi_V(V)   (31)
    w_V'  = Gamma_V (xi_V(V) z_V - b_V w_V)                                                 (33)

with ``mu_phi = k_V^2 z_V^2 / 2``. The unconstrained design (93) drops ``sigma_phi``.
The controller assumes V' = F_V(V) + phi (27), i.e. a unit input gain; the true gain g_V
is about 28 ft/s^2 per unit phi at the nominal trim (SPEC 3.5), which makes the effective
loop gain large (the fast engine is built for it).
"""

from __future__ import annotations

import control

from fahv_analysis.kernel import kernel
from fahv_analysis.system.block import ROLE_ADAPTIVE, BlockSpec, StateSpec, make_system
from fahv_analysis.system.blocks.auxiliary import robust_gain_term
from fahv_analysis.system.blocks.base import check_positive
from fahv_analysis.system.blocks.rbf import (
    RBFNetwork,
    network_from_packed,
    rbf_dot,
    rbf_normalise,
    rbf_value_normalised,
)


@kernel
def velocity_command(z_v, v_d_dot, sigma_phi, xi_phi, w_dot_xi, k_v):
    """Desired fuel equivalence ratio phi_c of (31) (pass ``sigma_phi = 0`` for (93))."""
    return -k_v * (z_v - sigma_phi) + v_d_dot - robust_gain_term(z_v, xi_phi, k_v) - w_dot_xi


@kernel
def weight_rates_into(w, x, z_v, centres, lower, upper, width, gamma_v, b_v, out):
    """Adaptive law (33): write ``w_V'`` into ``out``; returns ``w^T xi_V(x)`` (used by (31))
    so that the basis is evaluated once."""
    xn = rbf_normalise(x, lower, upper)
    wxi = 0.0 * z_v
    for i in range(centres.shape[0]):
        r = rbf_value_normalised(xn, centres, width, i)
        out[i] = gamma_v * (r * z_v - b_v * w[i])
        wxi = wxi + w[i] * r
    return wxi


#: index of the network in the packed parameters ``[k_V, Gamma_V, b_V, network...]``
_NET = 3


@kernel
def velocity_output(t, x, u, p, modes, y):
    """``[phi_c, z_V]`` of (31)/(93): ``u = [V, V_d, V_d', xi_phi(, sigma_phi)]``."""
    c, lo, hi, s = network_from_packed(p, _NET)
    z = u[0] - u[1]
    sigma = u[4] if u.shape[0] > 4 else 0.0 * u[0]
    wxi = rbf_dot(x, u[0:1], c, lo, hi, s)
    y[0] = velocity_command(z, u[2], sigma, u[3], wxi, p[0])
    y[1] = z


@kernel
def velocity_update(t, x, u, p, modes, xdot):
    """Adaptive law (33)."""
    c, lo, hi, s = network_from_packed(p, _NET)
    weight_rates_into(x, u[0:1], u[0] - u[1], c, lo, hi, s, p[1], p[2], xdot)


@kernel
def velocity_output_update(t, x, u, p, modes, y, xdot):
    """:func:`velocity_output` and :func:`velocity_update` with one basis evaluation."""
    c, lo, hi, s = network_from_packed(p, _NET)
    z = u[0] - u[1]
    sigma = u[4] if u.shape[0] > 4 else 0.0 * u[0]
    wxi = weight_rates_into(x, u[0:1], z, c, lo, hi, s, p[1], p[2], xdot)
    y[0] = velocity_command(z, u[2], sigma, u[3], wxi, p[0])
    y[1] = z


def velocity_controller_spec(
    network: RBFNetwork,
    k_V: float,
    Gamma_V: float,
    b_V: float,
    constrained: bool = True,
    name: str = "velocity_controller",
    *,
    initial_weight: float = 0.0,
) -> BlockSpec:
    """Declaration of the velocity controller (see :func:`velocity_controller_block`).

    Parameters
    ----------
    network : RBFNetwork
        ``xi_V`` over the input ``V``.
    k_V : float
        Gain [1/s].
    Gamma_V : float
        Adaptation gain (``Gamma_V I``).
    b_V : float
        Leakage.
    constrained : bool
        With the ``sigma_phi`` input (31), else (93).
    name : str
        Block name.
    initial_weight : float
        Initial value of every weight.
    """
    if network.inputs != ("V",):
        raise ValueError(f"block {name!r}: the network must have the single input 'V'")
    inputs = ("V", "V_d", "V_d_dot", "xi_phi") + (("sigma_phi",) if constrained else ())
    states = tuple(
        StateSpec(f"w{i}", 1.0, initial=float(initial_weight), roles={ROLE_ADAPTIVE})
        for i in range(network.size)
    )
    return BlockSpec(
        kind="RBF velocity controller",
        name=name,
        inputs=inputs,
        outputs=("phi_c", "z_V"),
        states=states,
        params={
            "k_V": check_positive(name, "k_V", k_V),
            "Gamma_V": check_positive(name, "Gamma_V", Gamma_V),
            "b_V": check_positive(name, "b_V", b_V),
            "network": network,
        },
        packed=("k_V", "Gamma_V", "b_V", "network"),
        update=velocity_update,
        output=velocity_output,
        output_update=velocity_output_update,
        description="RBF velocity law (31)" if constrained else "RBF velocity law (93)",
    )


def velocity_controller_block(
    network: RBFNetwork,
    k_V: float,
    Gamma_V: float,
    b_V: float,
    constrained: bool = True,
    name: str = "velocity_controller",
    *,
    initial_weight: float = 0.0,
) -> control.NonlinearIOSystem:
    """Velocity controller (31), (33) (``constrained=False``: (93)).

    Inputs ``V, V_d, V_d_dot, xi_phi`` (and ``sigma_phi`` when constrained); states the
    weights ``w_V[i]``; outputs ``phi_c, z_V``.

    Parameters
    ----------
    network : RBFNetwork
        ``xi_V`` over the input ``V``.
    k_V : float
        Gain [1/s].
    Gamma_V : float
        Adaptation gain (``Gamma_V I``).
    b_V : float
        Leakage.
    constrained : bool
        With the ``sigma_phi`` input (31), else (93).
    name : str
        Block name.
    initial_weight : float
        Initial value of every weight.
    """
    return make_system(
        velocity_controller_spec(
            network, k_V, Gamma_V, b_V, constrained, name, initial_weight=initial_weight
        )
    )
