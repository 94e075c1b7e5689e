"""Altitude (FPA) controller: the three DSC steps (47), (57), (68)/(94) and the MLP
estimate (70)::

    S_gamma     = gamma - gamma_d
    alpha_d_bar = -(k_g + 1/(2 a_g^2) + a_g^2/2) S_gamma - (a_g^2/2) S_gamma phi_hat |xi_g|^2
                  + gamma_d'                                                         (47)
    S_alpha     = alpha - alpha_d
    Q_d_bar     = -(k_a + 1/(2 a_a^2) + a_a^2/2) S_alpha - (a_a^2/2) S_alpha phi_hat |xi_a|^2
                  + alpha_d' - S_gamma                                               (57)
    S_Q         = Q - Q_d
    u_Q         = -(1/(2 a_q^2) + a_q^2/2) S_Q - k_Q (S_Q - sigma_de) + Q_d'
                  - S_Q mu_de/(xi_de^2 + S_Q^2) - (a_q^2/2) S_Q phi_hat |xi_q|^2 - S_alpha   (68)
    delta_e_c   = sgn_Q u_Q                                 (known control direction, E3)
    phi_hat'    = sum_l lambda a_l^2 S_l^2 |xi_l|^2 / 2 - vartheta lambda phi_hat        (70)

with ``mu_de = k_Q^2 S_Q^2 / 2`` and ``|xi_l|^2 = xi_l^T xi_l``. The unconstrained law (94)
drops ``sigma_de``. The FPA step treats gamma' = F_gamma + alpha (39) as if alpha entered
with unit gain; the true gain g_gamma is about 0.07 1/s at the nominal point (SPEC 6).
"""

from __future__ import annotations

import control

from fahv_analysis.kernel import kernel
from fahv_analysis.system.block import ROLE_ADAPTIVE, BlockSpec, StateSpec, make_system
from fahv_analysis.system.blocks.auxiliary import robust_gain_term
from fahv_analysis.system.blocks.base import check_positive, check_sign
from fahv_analysis.system.blocks.rbf import RBFNetwork, network_from_packed, rbf_square_norm


@kernel
def fpa_virtual_control(s_gamma, gamma_d_dot, varphi_hat, xi_sq, k_gamma, a_gamma):
    """alpha_d_bar of (47) [rad]."""
    a2 = a_gamma * a_gamma
    return (
        -(k_gamma + 0.5 / a2 + 0.5 * a2) * s_gamma
        - 0.5 * a2 * s_gamma * varphi_hat * xi_sq
        + gamma_d_dot
    )


@kernel
def aoa_virtual_control(s_alpha, alpha_d_dot, s_gamma, varphi_hat, xi_sq, k_alpha, a_alpha):
    """Q_d_bar of (57) [rad/s]."""
    a2 = a_alpha * a_alpha
    return (
        -(k_alpha + 0.5 / a2 + 0.5 * a2) * s_alpha
        - 0.5 * a2 * s_alpha * varphi_hat * xi_sq
        + alpha_d_dot
        - s_gamma
    )


@kernel
def pitch_control(s_q, q_d_dot, s_alpha, sigma, xi, varphi_hat, xi_sq, k_q, a_q):
    """u_Q of (68) (pass ``sigma = 0`` for (94)); ``delta_e_c = sgn_Q u_Q``."""
    a2 = a_q * a_q
    return (
        -(0.5 / a2 + 0.5 * a2) * s_q
        - k_q * (s_q - sigma)
        + q_d_dot
        - robust_gain_term(s_q, xi, k_q)
        - 0.5 * a2 * s_q * varphi_hat * xi_sq
        - s_alpha
    )


@kernel
def mlp_rate(
    varphi_hat,
    s_gamma,
    xi_gamma_sq,
    s_alpha,
    xi_alpha_sq,
    s_q,
    xi_q_sq,
    lam,
    vartheta,
    a_gamma,
    a_alpha,
    a_q,
):
    """phi_hat' of (70)."""
    return (
        0.5
        * lam
        * (
            a_gamma * a_gamma * s_gamma * s_gamma * xi_gamma_sq
            + a_alpha * a_alpha * s_alpha * s_alpha * xi_alpha_sq
            + a_q * a_q * s_q * s_q * xi_q_sq
        )
        - vartheta * lam * varphi_hat
    )


#: index of the network in the packed parameters ``[k, a, network...]`` (pitch step:
#: ``[k_Q, a_Q, sgn_Q, network...]``)
_NET = 2
_NET_PITCH = 3


@kernel
def fpa_step_output(t, x, u, p, modes, y):
    """``[alpha_d_bar, S_gamma, xi_gamma_sq]`` of (47);
    ``u = [gamma, alpha, gamma_d, gamma_d', varphi_hat]``, ``p = [k_gamma, a_gamma, net]``."""
    c, lo, hi, s = network_from_packed(p, _NET)
    s_g = u[0] - u[2]
    xi2 = rbf_square_norm(u[0:2], c, lo, hi, s)
    y[0] = fpa_virtual_control(s_g, u[3], u[4], xi2, p[0], p[1])
    y[1] = s_g
    y[2] = xi2


@kernel
def aoa_step_output(t, x, u, p, modes, y):
    """``[Q_d_bar, S_alpha, xi_alpha_sq]`` of (57);
    ``u = [gamma, alpha, Q, alpha_d, alpha_d', S_gamma, varphi_hat]``."""
    c, lo, hi, s = network_from_packed(p, _NET)
    s_a = u[1] - u[3]
    xi2 = rbf_square_norm(u[0:3], c, lo, hi, s)
    y[0] = aoa_virtual_control(s_a, u[4], u[5], u[6], xi2, p[0], p[1])
    y[1] = s_a
    y[2] = xi2


@kernel
def pitch_step_output(t, x, u, p, modes, y):
    """``[delta_e_c, u_Q, S_Q, xi_Q_sq]`` of (68)/(94); ``u = [gamma, alpha, Q, Q_d, Q_d',
    S_alpha, xi_delta_e, varphi_hat(, sigma_delta_e)]``, ``p = [k_Q, a_Q, sgn_Q, net]``."""
    c, lo, hi, s = network_from_packed(p, _NET_PITCH)
    s_q = u[2] - u[3]
    xi2 = rbf_square_norm(u[0:3], c, lo, hi, s)
    sigma = u[8] if u.shape[0] > 8 else 0.0 * u[0]
    uq = pitch_control(s_q, u[4], u[5], sigma, u[6], u[7], xi2, p[0], p[1])
    y[0] = p[2] * uq
    y[1] = uq
    y[2] = s_q
    y[3] = xi2


@kernel
def pitch_step_shared_output(t, x, u, p, modes, y):
    """:func:`pitch_step_output` with ``|xi_Q|^2`` given as the last input (the pitch step
    shares the AOA step's network; ``u = [..., varphi_hat, (sigma_delta_e,) xi_sq]``)."""
    n = u.shape[0]
    s_q = u[2] - u[3]
    xi2 = u[n - 1]
    sigma = u[8] if n > 9 else 0.0 * u[0]
    uq = pitch_control(s_q, u[4], u[5], sigma, u[6], u[7], xi2, p[0], p[1])
    y[0] = p[2] * uq
    y[1] = uq
    y[2] = s_q
    y[3] = xi2


@kernel
def mlp_update(t, x, u, p, modes, xdot):
    """phi_hat' of (70); ``u = [S_gamma, S_alpha, S_Q, |xi_gamma|^2, |xi_alpha|^2,
    |xi_Q|^2]``, ``p = [lambda, vartheta, a_gamma, a_alpha, a_Q]``."""
    xdot[0] = mlp_rate(x[0], u[0], u[3], u[1], u[4], u[2], u[5], p[0], p[1], p[2], p[3], p[4])


@kernel
def mlp_output(t, x, u, p, modes, y):
    """Output ``[varphi_hat]``."""
    y[0] = x[0]


def _net(network: RBFNetwork, inputs: tuple[str, ...], block: str) -> None:
    if network.inputs != inputs:
        raise ValueError(
            f"block {block!r}: network {network.name!r} must have inputs {inputs}, "
            f"has {network.inputs}"
        )


def fpa_step_spec(
    network: RBFNetwork, k_gamma: float, a_gamma: float, name: str = "fpa_step"
) -> BlockSpec:
    """Declaration of step 1 (47) (see :func:`fpa_step_block`).

    Parameters
    ----------
    network : RBFNetwork
        ``xi_gamma``, the basis of the FPA step's uncertainty estimate.
    k_gamma : float
        Gain of the FPA error [1/s], > 0.
    a_gamma : float
        Design constant ``a_gamma`` of (47), > 0 (weighs the robust and adaptive terms).
    name : str
        Block name.
    """
    _net(network, ("gamma", "alpha"), name)
    return BlockSpec(
        kind="FPA step",
        name=name,
        inputs=("gamma", "alpha", "gamma_d", "gamma_d_dot", "varphi_hat"),
        outputs=("alpha_d_bar", "S_gamma", "xi_gamma_sq"),
        params={
            "k_gamma": check_positive(name, "k_gamma", k_gamma),
            "a_gamma": check_positive(name, "a_gamma", a_gamma),
            "network": network,
        },
        packed=("k_gamma", "a_gamma", "network"),
        output=fpa_step_output,
        description="FPA step (47)",
    )


def fpa_step_block(
    network: RBFNetwork, k_gamma: float, a_gamma: float, name: str = "fpa_step"
) -> control.NonlinearIOSystem:
    """Step 1 (47): inputs ``gamma, alpha, gamma_d, gamma_d_dot, varphi_hat``; outputs
    ``alpha_d_bar, S_gamma, xi_gamma_sq``.

    Parameters
    ----------
    network : RBFNetwork
        ``xi_gamma``, the basis of the FPA step's uncertainty estimate.
    k_gamma : float
        Gain of the FPA error [1/s], > 0.
    a_gamma : float
        Design constant ``a_gamma`` of (47), > 0 (weighs the robust and adaptive terms).
    name : str
        Block name.
    """
    return make_system(fpa_step_spec(network, k_gamma, a_gamma, name))


def aoa_step_spec(
    network: RBFNetwork, k_alpha: float, a_alpha: float, name: str = "aoa_step"
) -> BlockSpec:
    """Declaration of step 2 (57) (see :func:`aoa_step_block`).

    Parameters
    ----------
    network : RBFNetwork
        ``xi_alpha``, the basis of the angle-of-attack step's uncertainty estimate.
    k_alpha : float
        Gain of the angle-of-attack error [1/s], > 0.
    a_alpha : float
        Design constant ``a_alpha`` of (57), > 0.
    name : str
        Block name.
    """
    _net(network, ("gamma", "alpha", "Q"), name)
    return BlockSpec(
        kind="AOA step",
        name=name,
        inputs=("gamma", "alpha", "Q", "alpha_d", "alpha_d_dot", "S_gamma", "varphi_hat"),
        outputs=("Q_d_bar", "S_alpha", "xi_alpha_sq"),
        params={
            "k_alpha": check_positive(name, "k_alpha", k_alpha),
            "a_alpha": check_positive(name, "a_alpha", a_alpha),
            "network": network,
        },
        packed=("k_alpha", "a_alpha", "network"),
        output=aoa_step_output,
        description="AOA step (57)",
    )


def aoa_step_block(
    network: RBFNetwork, k_alpha: float, a_alpha: float, name: str = "aoa_step"
) -> control.NonlinearIOSystem:
    """Step 2 (57): inputs ``gamma, alpha, Q, alpha_d, alpha_d_dot, S_gamma, varphi_hat``;
    outputs ``Q_d_bar, S_alpha, xi_alpha_sq``.

    Parameters
    ----------
    network : RBFNetwork
        ``xi_alpha``, the basis of the angle-of-attack step's uncertainty estimate.
    k_alpha : float
        Gain of the angle-of-attack error [1/s], > 0.
    a_alpha : float
        Design constant ``a_alpha`` of (57), > 0.
    name : str
        Block name.
    """
    return make_system(aoa_step_spec(network, k_alpha, a_alpha, name))


def pitch_step_spec(
    network: RBFNetwork,
    k_Q: float,
    a_Q: float,
    sgn_Q: float,
    constrained: bool = True,
    name: str = "pitch_step",
    *,
    shared_basis: str | None = None,
) -> BlockSpec:
    """Declaration of step 3 (68)/(94) (see :func:`pitch_step_block`).

    Parameters
    ----------
    network : RBFNetwork
        ``xi_Q``, the basis of the pitch-rate step's uncertainty estimate.
    k_Q : float
        Gain of the pitch-rate error [1/s], > 0 (also in ``mu_de = k_Q^2 S_Q^2 / 2``).
    a_Q : float
        Design constant ``a_Q`` of (68), > 0.

    sgn_Q : {+1, -1}
        Known control direction ``sign(g_Q)`` (SPEC 2, erratum E3).

    constrained : bool
        With the ``sigma_delta_e`` input (68), else (94).
    name : str
        Block name.

    shared_basis : str, optional
        When ``xi_Q`` is the same network as another step's, the signal carrying its
        ``|xi|^2`` (e.g. ``xi_alpha_sq``): taken as an extra input instead of evaluating
        the network twice.
    """
    _net(network, ("gamma", "alpha", "Q"), name)
    inputs = ("gamma", "alpha", "Q", "Q_d", "Q_d_dot", "S_alpha", "xi_delta_e", "varphi_hat")
    if constrained:
        inputs += ("sigma_delta_e",)
    if shared_basis is not None:
        inputs += (shared_basis,)
    return BlockSpec(
        kind="pitch step",
        name=name,
        inputs=inputs,
        outputs=("delta_e_c", "u_Q", "S_Q", "xi_Q_sq"),
        params={
            "k_Q": check_positive(name, "k_Q", k_Q),
            "a_Q": check_positive(name, "a_Q", a_Q),
            "sgn_Q": check_sign(name, "sgn_Q", sgn_Q),
            "network": network,
        },
        packed=("k_Q", "a_Q", "sgn_Q", "network"),
        output=pitch_step_output if shared_basis is None else pitch_step_shared_output,
        description="pitch step (68)" if constrained else "pitch step (94)",
    )


def pitch_step_block(
    network: RBFNetwork,
    k_Q: float,
    a_Q: float,
    sgn_Q: float,
    constrained: bool = True,
    name: str = "pitch_step",
    *,
    shared_basis: str | None = None,
) -> control.NonlinearIOSystem:
    """Step 3 (68) (``constrained=False``: (94)): inputs ``gamma, alpha, Q, Q_d, Q_d_dot,
    S_alpha, xi_delta_e, varphi_hat`` (and ``sigma_delta_e``); outputs ``delta_e_c, u_Q, S_Q,
    xi_Q_sq``.

    Parameters
    ----------
    network : RBFNetwork
        ``xi_Q``, the basis of the pitch-rate step's uncertainty estimate.
    k_Q : float
        Gain of the pitch-rate error [1/s], > 0 (also in ``mu_de = k_Q^2 S_Q^2 / 2``).
    a_Q : float
        Design constant ``a_Q`` of (68), > 0.

    constrained : bool
        With the ``sigma_delta_e`` input (68), else (94).
    name : str
        Block name.
    sgn_Q : {+1, -1}
        Known control direction ``sign(g_Q)`` (SPEC 2, erratum E3).
    shared_basis : str, optional
        When ``xi_Q`` is the same network as another step's, the signal carrying its
        ``|xi|^2`` (e.g. ``xi_alpha_sq``): taken as an extra input instead of evaluating
        the network twice.
    """
    return make_system(
        pitch_step_spec(network, k_Q, a_Q, sgn_Q, constrained, name, shared_basis=shared_basis)
    )


def mlp_spec(
    lambda_mlp: float,
    vartheta: float,
    a_gamma: float,
    a_alpha: float,
    a_Q: float,
    name: str = "mlp",
    *,
    initial: float = 0.0,
) -> BlockSpec:
    """Declaration of the MLP estimate (70) (see :func:`mlp_block`).

    Parameters
    ----------
    lambda_mlp : float
        Adaptation gain ``lambda`` of (70), > 0.
    vartheta : float
        Leakage ``vartheta`` of (70) [-], > 0.
    a_gamma, a_alpha, a_Q : float
        Design constants of the three steps (47), (57), (68), > 0.
    name : str
        Block name.
    initial : float
        Initial estimate ``varphi_hat(0)`` [-], >= 0.
    """
    return BlockSpec(
        kind="MLP estimate",
        name=name,
        inputs=("S_gamma", "S_alpha", "S_Q", "xi_gamma_sq", "xi_alpha_sq", "xi_Q_sq"),
        outputs=("varphi_hat",),
        states=(
            StateSpec(
                "varphi_hat",
                1.0,
                initial=float(initial),
                roles={ROLE_ADAPTIVE},
                signal="varphi_hat",
            ),
        ),  # fmt: skip
        params={
            "lambda_mlp": check_positive(name, "lambda_mlp", lambda_mlp),
            "vartheta": check_positive(name, "vartheta", vartheta),
            "a_gamma": check_positive(name, "a_gamma", a_gamma),
            "a_alpha": check_positive(name, "a_alpha", a_alpha),
            "a_Q": check_positive(name, "a_Q", a_Q),
        },
        packed=("lambda_mlp", "vartheta", "a_gamma", "a_alpha", "a_Q"),
        update=mlp_update,
        output=mlp_output,
        feedthrough=False,
        description="MLP estimate (70)",
    )


def mlp_block(
    lambda_mlp: float,
    vartheta: float,
    a_gamma: float,
    a_alpha: float,
    a_Q: float,
    name: str = "mlp",
    *,
    initial: float = 0.0,
) -> control.NonlinearIOSystem:
    """MLP estimate (70): inputs ``S_gamma, S_alpha, S_Q, xi_gamma_sq, xi_alpha_sq,
    xi_Q_sq``; state and output ``varphi_hat``. From ``varphi_hat(0) >= 0`` it stays >= 0
    (the rate is ``>= -vartheta lambda varphi_hat``).

    Parameters
    ----------
    lambda_mlp : float
        Adaptation gain ``lambda`` of (70), > 0.
    vartheta : float
        Leakage ``vartheta`` of (70) [-], > 0.
    a_gamma, a_alpha, a_Q : float
        Design constants of the three steps (47), (57), (68), > 0.
    name : str
        Block name.
    initial : float
        Initial estimate ``varphi_hat(0)`` [-], >= 0.
    """
    return make_system(mlp_spec(lambda_mlp, vartheta, a_gamma, a_alpha, a_Q, name, initial=initial))
