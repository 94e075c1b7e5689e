"""Auxiliary systems of the constrained design: sigma_phi (30), sigma_delta_e (67) and the
robust-term states xi_phi (32), xi_delta_e (69).

sigma, variant ``paper`` (exactly as printed, errata E1, E2, E13):

    sigma' = -k sigma - (|z D| + D^2/2)/sigma - D    if |sigma| > psi
    sigma' = 0                                       if |sigma| <= psi

with ``(z, D) = (z_V, phi - phi_c)`` for sigma_phi and ``(S_Q, Du_Q)`` for sigma_delta_e,
``Du_Q = sgn_Q (delta_e - delta_e_c)`` (SPEC 2). The band is taken closed at its edge
(the paper writes ``>= psi`` active); the difference is a set of measure zero and makes
the freeze at a located band crossing exact. E1: for ``|sigma| > psi`` and ``k > 1/2``,
``d|sigma|/dt <= |D| (1 - sqrt(2k)) < 0``, so |sigma| never grows, decays into the band
and stays frozen there; the printed system cannot produce the mechanism of Remarks 3, 5.
E13: near the band edge the term ``(D^2/2)/sigma`` changes at rates ~ D^2/psi^2; an
explicit fixed-step integration steps across the band and manufactures spurious sigma.
The engines locate the crossing and freeze sigma there.

sigma, variant ``linear`` (ours; command-filtered compensation of Farrell et al. 2009):

    sigma' = -k sigma + D

A command above the upper limit (D < 0) drives sigma negative and, through
``-k_V (z_V - sigma)`` in (31), pulls the command back toward the limit (E2: the printed
``-D`` has the opposite sign).

xi (32), (69):

    xi' = -k_xi xi - mu xi / (xi^2 + z^2)     if |z| >= psi,    mu = k^2 z^2 / 2
    xi' = 0                                   otherwise
"""

from __future__ import annotations

import control

from fahv_analysis.kernel import kernel
from fahv_analysis.system.block import (
    AUTO,
    ROLE_ROBUST,
    ROLE_SIGMA,
    ROLE_VANISHING,
    BlockSpec,
    StateSpec,
    SurfaceSpec,
    SwitchSpec,
    make_system,
)
from fahv_analysis.system.blocks.base import (
    BlockParameterError,
    check_positive,
    check_sign,
    cs_abs,
)

SIGMA_VARIANTS = ("paper", "linear")
#: integer codes of the variants (:func:`sigma_rate`)
SIGMA_NONE, SIGMA_PAPER, SIGMA_LINEAR = 0, 1, 2


@kernel
def sigma_in_band(sigma, psi):
    """Whether the printed sigma is frozen (``|sigma| <= psi``): 1 or 0."""
    if cs_abs(sigma).real <= psi:
        return 1
    return 0


@kernel
def sigma_rate_paper_in_mode(sigma, z, delta, k_sigma, frozen):
    """Printed auxiliary system (30)/(67) on the branch ``frozen`` (1: in the band)."""
    if frozen == 1:
        return 0.0 * sigma
    return -k_sigma * sigma - (cs_abs(z * delta) + 0.5 * delta * delta) / sigma - delta


@kernel
def sigma_rate_paper(sigma, z, delta, k_sigma, psi):
    """Printed auxiliary system (30)/(67); frozen for ``|sigma| <= psi``."""
    return sigma_rate_paper_in_mode(sigma, z, delta, k_sigma, sigma_in_band(sigma, psi))


@kernel
def sigma_rate_linear(sigma, delta, k_sigma):
    """Linear compensator ``-k sigma + D`` (variant ``linear``)."""
    return -k_sigma * sigma + delta


@kernel
def sigma_rate(variant, sigma, z, delta, k_sigma, psi):
    """Dispatch on the variant code (:data:`SIGMA_PAPER`, :data:`SIGMA_LINEAR`)."""
    if variant == SIGMA_PAPER:
        return sigma_rate_paper(sigma, z, delta, k_sigma, psi)
    if variant == SIGMA_LINEAR:
        return sigma_rate_linear(sigma, delta, k_sigma)
    return 0.0 * sigma


@kernel
def robust_gain_term(z, xi, k):
    """``z mu / (xi^2 + z^2)`` with ``mu = k^2 z^2 / 2`` of (31), (68); 0 at z = xi = 0."""
    den = xi * xi + z * z
    if den.real == 0.0:
        return 0.0 * z
    return 0.5 * k * k * z * z * z / den


@kernel
def xi_active(z, psi):
    """Whether xi moves (``|z| >= psi``): 1 or 0."""
    if cs_abs(z).real < psi:
        return 0
    return 1


@kernel
def xi_rate_in_mode(xi, z, k, k_xi, active):
    """Rate of xi on the branch ``active`` (1: outside the dead band)."""
    if active == 0:
        return 0.0 * xi
    mu = 0.5 * k * k * z * z
    return -k_xi * xi - mu * xi / (xi * xi + z * z)


@kernel
def xi_rate(xi, z, k, k_xi, psi):
    """Rate of xi_phi (32) / xi_delta_e (69) (erratum E8: denominator xi^2 + z^2)."""
    return xi_rate_in_mode(xi, z, k, k_xi, xi_active(z, psi))


@kernel
def state_output(t, x, u, p, modes, y):
    """Output ``[x[0]]``."""
    y[0] = x[0]


@kernel
def sigma_paper_update(t, x, u, p, modes, xdot):
    """Printed sigma (30)/(67): ``u = [z, applied, commanded]``,
    ``p = [k_sigma, psi, direction]``, ``modes[0]`` 1 in the band."""
    m = modes[0]
    if m == AUTO:
        m = sigma_in_band(x[0], p[1])
    delta = p[2] * (u[1] - u[2])
    xdot[0] = sigma_rate_paper_in_mode(x[0], u[0], delta, p[0], m)


@kernel
def sigma_linear_update(t, x, u, p, modes, xdot):
    """Linear compensator ``-k sigma + D``."""
    delta = p[2] * (u[1] - u[2])
    xdot[0] = sigma_rate_linear(x[0], delta, p[0])


@kernel
def sigma_modes(t, x, u, p, modes):
    """1 in the band ``|sigma| <= psi``, else 0."""
    modes[0] = sigma_in_band(x[0], p[1])


@kernel
def sigma_transition(t, x0, x, u, p, old, new):
    """The printed sigma never leaves its band; a sign change of sigma over a step
    crosses the band."""
    if old[0] == 1:
        new[0] = 1
        return
    m = sigma_in_band(x[0], p[1])
    if m == 0 and x0[0].real * x[0].real < 0.0:
        m = 1
    new[0] = m


@kernel
def sigma_guard(q, old, new, x0, x, u, p):
    """Signed distance to the band on the side where the step started."""
    s0 = 1.0 if x0[0].real >= 0.0 else -1.0
    return s0 * x[0].real - p[1]


@kernel
def sigma_enter(q, old, new, x0, x, p):
    """At the band crossing sigma is put on the band edge, where (30)/(67) freezes it."""
    if new == 1:
        x[0] = p[1] if x0[0].real >= 0.0 else -p[1]


@kernel
def sigma_surfaces(t, x, u, p, w):
    """``[|sigma| - psi]``."""
    w[0] = cs_abs(x[0]).real - p[1]


def sigma_spec(
    name: str,
    variant: str,
    error: str,
    applied: str,
    commanded: str,
    k_sigma: float,
    psi: float,
    direction: float = 1.0,
    *,
    initial: float = 0.0,
    scale: float = 1e-3,
    description: str = "",
) -> BlockSpec:
    """Declaration of the auxiliary system sigma (see :func:`sigma_block`).

    Parameters
    ----------
    name : str
        ``sigma_phi`` or ``sigma_delta_e``.
    variant : {"paper", "linear"}
        The printed system or the linear compensator (structural: chooses the kernels).
    error : str
        Tracking-error input (``z_V`` or ``S_Q``).
    applied, commanded : str
        Applied and commanded input signals; ``D = direction (applied - commanded)``.
    k_sigma : float
        Gain [1/s], > 0.
    psi : float
        Band half-width, > 0 (used by the ``paper`` variant).
    direction : {+1, -1}
        ``sgn_Q`` for the elevator (works in u-units, SPEC 2), +1 for phi.
    initial : float
        Initial value of sigma.
    scale : float
        Typical magnitude of sigma.
    description : str
        One line for diagrams.
    """
    if variant not in SIGMA_VARIANTS:
        raise BlockParameterError(
            f"block {name!r}: parameter 'variant': {variant!r} is not one of {SIGMA_VARIANTS}"
        )
    state = StateSpec(
        "sigma", scale, initial=float(initial), roles={ROLE_SIGMA, ROLE_VANISHING}, signal=name
    )
    common = dict(
        kind="auxiliary sigma",
        name=name,
        inputs=(error, applied, commanded),
        outputs=(name,),
        states=(state,),
        params={
            "variant": variant,
            "k_sigma": check_positive(name, "k_sigma", k_sigma),
            "psi": check_positive(name, "psi", psi),
            "direction": check_sign(name, "direction", direction),
        },
        packed=("k_sigma", "psi", "direction"),
        output=state_output,
        feedthrough=False,
        description=description or name,
    )
    if variant == "linear":
        return BlockSpec(update=sigma_linear_update, **common)
    return BlockSpec(
        update=sigma_paper_update,
        switches=(SwitchSpec(f"band {name}", (0, 1)),),
        surfaces=(SurfaceSpec(f"|{name}| = psi ({name} band)", "state", 0),),
        mode=sigma_modes,
        transition=sigma_transition,
        guard=sigma_guard,
        enter=sigma_enter,
        surface_values=sigma_surfaces,
        **common,
    )


def sigma_block(
    name: str,
    variant: str,
    error: str,
    applied: str,
    commanded: str,
    k_sigma: float,
    psi: float,
    direction: float = 1.0,
    *,
    initial: float = 0.0,
    scale: float = 1e-3,
    description: str = "",
) -> control.NonlinearIOSystem:
    """Auxiliary system sigma as a block.

    Parameters
    ----------
    name : str
        ``sigma_phi`` or ``sigma_delta_e``.
    variant : {"paper", "linear"}
        The printed system or the linear compensator (structural: chooses the kernels).
    error : str
        Tracking-error input (``z_V`` or ``S_Q``).
    applied, commanded : str
        Applied and commanded input signals; ``D = direction (applied - commanded)``.
    k_sigma : float
        Gain [1/s], > 0.
    psi : float
        Band half-width, > 0 (used by the ``paper`` variant).
    direction : {+1, -1}
        ``sgn_Q`` for the elevator (works in u-units, SPEC 2), +1 for phi.
    initial : float
        Initial value of sigma.
    scale : float
        Typical magnitude of sigma.
    description : str
        One line for diagrams.
    """
    return make_system(
        sigma_spec(
            name,
            variant,
            error,
            applied,
            commanded,
            k_sigma,
            psi,
            direction,
            initial=initial,
            scale=scale,
            description=description,
        )  # fmt: skip
    )


@kernel
def xi_update(t, x, u, p, modes, xdot):
    """xi (32)/(69): ``u = [z]``, ``p = [k, k_xi, psi]``, ``modes[0]`` 1 outside the
    dead band."""
    m = modes[0]
    if m == AUTO:
        m = xi_active(u[0], p[2])
    xdot[0] = xi_rate_in_mode(x[0], u[0], p[0], p[1], m)


@kernel
def xi_modes(t, x, u, p, modes):
    """1 outside the dead band ``|z| >= psi``, else 0."""
    modes[0] = xi_active(u[0], p[2])


@kernel
def xi_guard(q, old, new, x0, x, u, p):
    """``|z| - psi``."""
    return cs_abs(u[0]).real - p[2]


@kernel
def xi_surfaces(t, x, u, p, w):
    """``[|z| - psi]``."""
    w[0] = cs_abs(u[0]).real - p[2]


def xi_spec(
    name: str,
    error: str,
    k: float,
    k_xi: float,
    psi: float,
    *,
    initial: float = 0.0,
    scale: float = 1.0,
    description: str = "",
) -> BlockSpec:
    """Declaration of the robust-term state xi (see :func:`xi_block`).

    Parameters
    ----------
    name : str
        ``xi_phi`` or ``xi_delta_e``.
    error : str
        ``z_V`` or ``S_Q``.
    k : float
        The loop gain in mu (``k_V`` or ``k_Q``) [1/s].
    k_xi : float
        Decay gain [1/s].
    psi : float
        Dead band of the error (``psi_V`` [ft/s] or ``psi_Q`` [rad/s]).
    initial, scale : float
        Initial value and typical magnitude of xi.
    description : str
        One line for diagrams.
    """
    return BlockSpec(
        kind="robust term",
        name=name,
        inputs=(error,),
        outputs=(name,),
        states=(StateSpec("xi", scale, initial=float(initial), roles={ROLE_ROBUST}, signal=name),),
        params={
            "k": check_positive(name, "k", k),
            "k_xi": check_positive(name, "k_xi", k_xi),
            "psi": check_positive(name, "psi", psi),
        },
        packed=("k", "k_xi", "psi"),
        update=xi_update,
        output=state_output,
        feedthrough=False,
        switches=(SwitchSpec(f"dead band {name}", (0, 1)),),
        surfaces=(SurfaceSpec(f"|{error}| = psi ({name} dead band)", "input", 0),),
        mode=xi_modes,
        guard=xi_guard,
        surface_values=xi_surfaces,
        description=description or name,
    )


def xi_block(
    name: str,
    error: str,
    k: float,
    k_xi: float,
    psi: float,
    *,
    initial: float = 0.0,
    scale: float = 1.0,
    description: str = "",
) -> control.NonlinearIOSystem:
    """Robust-term state xi (32)/(69) as a block.

    Parameters
    ----------
    name : str
        ``xi_phi`` or ``xi_delta_e``.
    error : str
        ``z_V`` or ``S_Q``.
    k : float
        The loop gain in mu (``k_V`` or ``k_Q``) [1/s].
    k_xi : float
        Decay gain [1/s].
    psi : float
        Dead band of the error (``psi_V`` [ft/s] or ``psi_Q`` [rad/s]).
    initial, scale : float
        Initial value and typical magnitude of xi.
    description : str
        One line for diagrams.
    """
    return make_system(
        xi_spec(name, error, k, k_xi, psi, initial=initial, scale=scale, description=description)
    )
