"""What the controller blocks are built from: the design names, the controller
configuration of a gain set (the known control direction ``sgn_Q`` from the nominal model,
the RBF networks of SPEC 4) and the ``constrained-ff`` additions' maps (SPEC 4.1).

Used by :mod:`fahv_analysis.system.closed_loop`, which builds the blocks from them (and
re-exports every name here).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fahv_analysis.errors import BadInput, NotTrimmable
from fahv_analysis.model.com import com_decomposition
from fahv_analysis.params import ParameterSet
from fahv_analysis.params.design_ff import FFDesignParameters, load_ff_design
from fahv_analysis.params.gains import GainSet
from fahv_analysis.system.blocks.rbf import RBFNetwork, grid_network

DESIGNS = ("constrained", "constrained-linear", "unconstrained")
#: designs beyond the paper (SPEC 4.1) built by :mod:`fahv_analysis.system.closed_loop`
EXTENSION_DESIGNS = ("constrained-ff",)
ALL_DESIGNS = DESIGNS + EXTENSION_DESIGNS


@dataclass(frozen=True)
class FFSetup:
    """What the ``constrained-ff`` additions are built from: the design file and the maps
    of :mod:`fahv_analysis.trim_maps` on one grid (alpha* of the nominal model; the
    governor's acceleration limits of the nominal model perturbed to the adverse corner
    of size ``p_design``, SPEC 3.6)."""

    design: FFDesignParameters
    V: np.ndarray
    h: np.ndarray
    alpha_star: np.ndarray
    a_hi: np.ndarray
    a_lo: np.ndarray
    g: float
    record: str
    g_gamma: np.ndarray | None = None


def ff_setup(nominal: ParameterSet, design: FFDesignParameters | None = None) -> FFSetup:
    """Maps and parameters of the ``constrained-ff`` design from the *nominal* model.

    Parameters
    ----------
    nominal : ParameterSet
        The nominal vehicle parameters the maps are computed from (never a perturbed plant).
    design : FFDesignParameters, optional
        The ``constrained-ff`` design parameters (default: the shipped design file).
    """
    from fahv_analysis.model.uncertainty import (
        UncertaintySample,
        perturb_parameters,
        uncertainty_case,
    )
    from fahv_analysis.trim_maps import nominal_maps

    d = load_ff_design() if design is None else design
    nV, nh = int(d.feedforward.map_nV), int(d.feedforward.map_nh)
    m_alpha = nominal_maps(nominal, nV, nh)
    p = float(d.governor.p_design)
    if p > 0:
        adverse = UncertaintySample(p, uncertainty_case("I").directions, f"adverse p = {p:g}")
        m_gov = nominal_maps(perturb_parameters(nominal, adverse), nV, nh)
    else:
        m_gov = m_alpha
    record = (
        f"maps {len(m_alpha.V)} x {len(m_alpha.h)} over Table 1 of {nominal.name}: alpha* of the "
        f"nominal model ({m_alpha.filled['alpha_star']} nodes filled), governor limits of the "
        f"adverse corner at p = {p:g} ({m_gov.filled['a_max']} nodes without level flight at "
        "phi_max, limit 0 there)"
    )
    return FFSetup(
        d, m_alpha.V, m_alpha.h, m_alpha.alpha_star, m_gov.a_max, m_gov.a_min,
        float(nominal.get("atmosphere.g")), record, m_alpha.g_gamma,
    )  # fmt: skip


@dataclass(frozen=True)
class ControllerConfig:
    """Everything the controller blocks are built from.

    Attributes
    ----------
    design : str
        One of :data:`DESIGNS`.
    gains : GainSet
        Design parameters (Table 4 for the ``paper`` set).
    sgn_Q : float
        Known control direction ``sign(g_Q)``.
    sgn_Q_record : str
        How ``sgn_Q`` was obtained (model, point, value of g_Q).
    networks : dict
        ``xi_V``, ``xi_gamma``, ``xi_alpha``, ``xi_Q`` (:class:`RBFNetwork`).
    ff : FFSetup or None
        The additions of ``constrained-ff`` (None for the paper's designs).
    """

    design: str
    gains: GainSet
    sgn_Q: float
    sgn_Q_record: str
    networks: dict[str, RBFNetwork]
    ff: FFSetup | None = None

    @property
    def sigma_variant(self) -> str | None:
        """``paper``, ``linear`` or ``None`` (unconstrained)."""
        return {
            "constrained": "paper",
            "constrained-linear": "linear",
            "constrained-ff": "paper",
        }.get(self.design)


def controller_networks(gains: GainSet, nominal: ParameterSet) -> dict[str, RBFNetwork]:
    """The four RBF networks of SPEC 4, normalised over Table 1 of ``nominal``.

    Parameters
    ----------
    gains : GainSet
        Gains giving the networks' centres per axis and widths.
    nominal : ParameterSet
        Vehicle parameters whose Table-1 ranges normalise the inputs.
    """
    env = nominal.envelope
    n = gains.networks
    return {
        "xi_V": grid_network(
            "xi_V", ("V",), [env.V.lower], [env.V.upper], int(n.centres_V), n.width_V
        ),
        "xi_gamma": grid_network(
            "xi_gamma",
            ("gamma", "alpha"),
            [env.gamma.lower, env.alpha.lower],
            [env.gamma.upper, env.alpha.upper],
            int(n.grid_gamma_alpha),
            n.width_gamma,
        ),
        "xi_alpha": grid_network(
            "xi_alpha",
            ("gamma", "alpha", "Q"),
            [env.gamma.lower, env.alpha.lower, env.Q.lower],
            [env.gamma.upper, env.alpha.upper, env.Q.upper],
            int(n.grid_gamma_alpha_Q),
            n.width_alpha,
        ),
        "xi_Q": grid_network(
            "xi_Q",
            ("gamma", "alpha", "Q"),
            [env.gamma.lower, env.alpha.lower, env.Q.lower],
            [env.gamma.upper, env.alpha.upper, env.Q.upper],
            int(n.grid_gamma_alpha_Q),
            n.width_Q,
        ),
    }


def controller_config(
    design: str,
    gains: GainSet,
    nominal: ParameterSet,
    ff_design: FFDesignParameters | None = None,
) -> ControllerConfig:
    """Controller configuration, with ``sgn_Q`` from the nominal model at its nominal trim.

    Parameters
    ----------
    design : str
        One of :data:`ALL_DESIGNS`.
    gains : GainSet
        Design parameters.
    nominal : ParameterSet
        The *nominal* vehicle parameters (never the perturbed plant's).
    ff_design : FFDesignParameters, optional
        Parameters of the ``constrained-ff`` additions (default: the shipped file).
    """
    if design not in ALL_DESIGNS:
        raise ValueError(f"unknown design {design!r}; expected one of {ALL_DESIGNS}")
    from fahv_analysis.trim import trim_level_flight

    nom = nominal.nominal
    trim = trim_level_flight(nom.V, nom.h, nom.gamma, nominal)
    if not trim.converged:
        raise NotTrimmable(f"nominal trim failed, cannot evaluate sgn_Q: {trim.reason}")
    g_q = float(com_decomposition(trim.state, trim.input, nominal).g_Q)
    if g_q == 0.0:
        raise BadInput(
            f"{nominal.source_file or nominal.name}: g_Q = 0 at the nominal trim: the elevator "
            "has no pitch authority, so the control direction sgn_Q is unknown"
        )
    sgn = float(np.sign(g_q))
    record = (
        f"sgn_Q = {sgn:+.0f} from g_Q = {g_q:.6g} 1/s^2 of the nominal model "
        f"({nominal.name}) at its trim V = {nom.V:g} ft/s, h = {nom.h:g} ft"
    )
    ff = ff_setup(nominal, ff_design) if design in EXTENSION_DESIGNS else None
    return ControllerConfig(design, gains, sgn, record, controller_networks(gains, nominal), ff)


__all__ = [
    "ALL_DESIGNS",
    "DESIGNS",
    "EXTENSION_DESIGNS",
    "ControllerConfig",
    "FFSetup",
    "controller_config",
    "controller_networks",
    "ff_setup",
]
