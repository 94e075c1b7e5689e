"""The closed loop: blocks joined by signal name with ``control.interconnect``.

Designs (SPEC 4 item 7):

``constrained``
    (31), (68) with the auxiliary systems (30), (67) exactly as printed (``paper``
    variant; erratum E1 says they cannot act).
``constrained-linear``
    the same control laws with the ``linear`` compensator ``sigma' = -k sigma + D``.
``unconstrained``
    (93), (94): no sigma; the saturation stays in the plant (scenarios 2 and 4).
``constrained-ff`` (SPEC 4.1, beyond the paper)
    ``constrained`` plus an alpha feed-forward from the nominal trim map, integral action
    on the altitude error in the guidance (anti-windup) and a reference governor on the
    velocity command (:mod:`fahv_analysis.system.blocks.feedforward`); its parameters are
    a design file (:mod:`fahv_analysis.params.design_ff`). It is registered here, in
    :data:`EXTENSION_DESIGNS`, until the design plug-in interface lands; :data:`DESIGNS`
    stays the paper's three designs (the margin and certificate stages iterate those).

References: ``step`` (two prefilters, inputs ``V_cmd, h_cmd``; scenarios 1/2),
``constant_qbar`` (altitude prefilter and the constant-qbar speed, input ``h_cmd``;
scenarios 3/4) or ``external`` (no reference blocks; inputs ``V_d, V_d_dot, h_d,
h_d_dot``, used for linearization, SPEC 7.2).

The known control direction ``sgn_Q = sign(g_Q)`` is evaluated once from the nominal
model at the nominal trim and recorded in :class:`ControllerConfig` (SPEC 2, E3).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import control
import numpy as np

from fahv_analysis.model.cfm import STATE_NAMES
from fahv_analysis.params import ParameterSet
from fahv_analysis.params.gains import GainSet
from fahv_analysis.system.block import (
    ROLE_PLANT,
    ROLE_SIGMA,
    interconnect_states,
    state_scales,
)
from fahv_analysis.system.blocks.altitude import (
    aoa_step_block,
    fpa_step_block,
    mlp_block,
    pitch_step_block,
)
from fahv_analysis.system.blocks.auxiliary import sigma_block, xi_block
from fahv_analysis.system.blocks.feedforward import (
    alpha_feedforward_block,
    integral_guidance_block,
    velocity_governor_block,
)
from fahv_analysis.system.blocks.filters import command_filter_block
from fahv_analysis.system.blocks.guidance import guidance_block
from fahv_analysis.system.blocks.plant import PLANT_SCALES, plant_block
from fahv_analysis.system.blocks.rbf import same_network
from fahv_analysis.system.blocks.references import constant_qbar_block, prefilter_block
from fahv_analysis.system.blocks.saturation import saturation_block
from fahv_analysis.system.blocks.velocity import velocity_controller_block
from fahv_analysis.system.controller_config import (  # noqa: F401 (re-exported)
    ALL_DESIGNS,
    DESIGNS,
    EXTENSION_DESIGNS,
    ControllerConfig,
    FFSetup,
    controller_config,
    controller_networks,
    ff_setup,
)
from fahv_analysis.system.interface import DesignInterface

REFERENCES = ("step", "constant_qbar", "external")
GROUPS = ("references", "velocity controller", "altitude controller", "actuators", "plant")

#: typical magnitudes of the references and their rates (ft/s, ft/s^2; ft, ft/s)
_REF_SCALES = {
    "V": {"scale": PLANT_SCALES["V"], "rate_scale": 10.0},
    "h": {"scale": PLANT_SCALES["h"], "rate_scale": 100.0},
}

#: default reference prefilter and constant-qbar values of the paper's section 5
#: (the scenario files carry them as data; these are used when none is given)
PAPER_OMEGA_F = 0.03
PAPER_ZETA_F = 0.95
PAPER_QBAR_C = 2075.44


@dataclass(frozen=True)
class Connection:
    """One signal connection of the interconnect: ``source.signal -> destination.input``."""

    signal: str
    source: str
    destination: str
    destination_input: str


@dataclass(frozen=True)
class BlockInfo:
    """A block of the closed loop and its diagram group."""

    name: str
    group: str
    system: control.NonlinearIOSystem


@dataclass
class ClosedLoop:
    """The closed-loop diagram: the interconnect plus what it was built from.

    The same object is simulated (``engines``), linearized (``linear``) and drawn
    (:mod:`fahv_analysis.system.diagram`).
    """

    system: control.InterconnectedSystem
    design: str
    reference: str
    blocks: tuple[BlockInfo, ...]
    config: ControllerConfig | None
    plant_params: ParameterSet
    nominal_params: ParameterSet
    connections: tuple[Connection, ...] = field(default_factory=tuple)
    #: what the analyses need to know about a design other than the paper's (None: a
    #: paper design, known to the compiled loop); see :mod:`fahv_analysis.system.interface`
    interface: DesignInterface | None = None

    @property
    def state_names(self) -> list[str]:
        """State labels of the interconnect (``<block>_<state>``)."""
        return list(self.system.state_labels)

    def state_index(self, label: str) -> int:
        """Index of a state label such as ``plant_V`` or ``sigma_phi_sigma``."""
        return self.state_names.index(label)

    def block(self, name: str) -> control.NonlinearIOSystem:
        """The block called ``name``."""
        for b in self.blocks:
            if b.name == name:
                return b.system
        raise KeyError(f"no block {name!r} in the closed loop")

    def connection_table(self) -> str:
        """Printable table of every connection (signal, source, destination)."""
        w = max(len(c.signal) for c in self.connections)
        ws = max(len(c.source) for c in self.connections)
        lines = [f"{'signal':{w}s}  {'source':{ws}s}  destination", "-" * (w + ws + 30)]
        for c in self.connections:
            lines.append(
                f"{c.signal:{w}s}  {c.source:{ws}s}  {c.destination}.{c.destination_input}"
            )
        return "\n".join(lines)

    def initial_state(
        self,
        plant_state: np.ndarray,
        *,
        sigma_phi: float | None = None,
        sigma_delta_e: float | None = None,
        t0: float = 0.0,
        external_input: np.ndarray | None = None,
    ) -> np.ndarray:
        """Closed-loop initial state from a plant state (usually a trim).

        Every state starts where its block declares (:class:`~fahv_analysis.system.block.
        StateSpec` ``initial``): the plant states at ``plant_state``; references at the
        plant's V and h with zero rates; adaptive and auxiliary states at the gain set's
        initial values; the command filters at their commands, as the paper requires:
        gamma_f(0) = gamma_d(0), alpha_d(0) = alpha_d_bar(0), Q_d(0) = Q_d_bar(0).

        Parameters
        ----------
        plant_state : array_like, shape (11,)
            The CFM state.
        sigma_phi, sigma_delta_e : float, optional
            Initial values of the auxiliary states of the blocks of these names.
        t0 : float
            Initial time [s].
        external_input : array_like, optional
            The interconnect's inputs at ``t0`` (default: the references implied by the
            plant state: commands equal to the current V, h).
        """
        x0 = np.asarray(plant_state, dtype=float)
        if x0.shape != (11,):
            raise ValueError(f"plant_state must have 11 entries, got {x0.shape}")
        if self.interface is not None:
            u = self.default_input(x0) if external_input is None else external_input
            return np.asarray(self.interface.initial_state(self, x0, np.asarray(u, float)), float)
        entries = interconnect_states(self.system)
        x = np.zeros(len(entries))  # states of blocks without a declaration start at 0
        plant = [e.index for e in entries if e.spec is not None and ROLE_PLANT in e.spec.roles]
        if len(plant) != 11:
            raise ValueError(f"the closed loop has {len(plant)} plant states, expected 11")
        x[plant] = x0
        overrides = {"sigma_phi": sigma_phi, "sigma_delta_e": sigma_delta_e}
        from_signal = []
        for e in entries:
            if e.index in plant or e.spec is None:
                continue
            v = overrides.get(e.block)
            if v is not None and ROLE_SIGMA in e.spec.roles:
                x[e.index] = v
            elif isinstance(e.spec.initial, str):
                from_signal.append(e)
            else:
                x[e.index] = e.spec.initial
        u = self.default_input(x0) if external_input is None else np.asarray(external_input, float)
        # states that start at a signal (references, command filters): one pass per level
        # of their mutual dependence
        for _ in range(len(from_signal) + 1):
            signals = self.signals(t0, x, u)
            changed = False
            for e in from_signal:
                v = signals[e.spec.initial]
                if x[e.index] != v:
                    x[e.index] = v
                    changed = True
            if not changed:
                break
        return x

    def signals(self, t: float, x: np.ndarray, u: np.ndarray) -> dict[str, float]:
        """Every signal of the interconnect (external inputs and block outputs) by name,
        evaluated by python-control.

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray
            State of the interconnect (units of its state labels).
        u : ndarray
            External inputs of the interconnect.
        """
        sys = self.system
        _, ylist = sys._compute_static_io(t, np.asarray(x, float), np.asarray(u, float))
        out = dict(zip(sys.input_labels, np.asarray(u, float), strict=True))
        k = 0
        for sub in sys.syslist:
            for label in sub.output_labels:
                out.setdefault(label, float(ylist[k]))
                k += 1
        return out

    @property
    def state_scales(self) -> np.ndarray:
        """Typical magnitude of every state, as the blocks declare (1 where undeclared)."""
        return state_scales(self.system)

    def default_input(self, plant_state: np.ndarray) -> np.ndarray:
        """Interconnect input that holds the references at the plant's V and h."""
        V, h = float(plant_state[0]), float(plant_state[1])
        if self.reference == "step":
            return np.array([V, h])
        if self.reference == "constant_qbar":
            return np.array([h])
        return np.array([V, 0.0, h, 0.0])


def _connections(
    sys: control.InterconnectedSystem, blocks: list[BlockInfo]
) -> tuple[Connection, ...]:
    """Connections from the interconnect's connection map (inputs x outputs), ordered by
    the source block's group and name."""
    order = {b.name: GROUPS.index(b.group) for b in blocks}
    in_owner, out_owner = [], []
    for s in sys.syslist:
        in_owner += [(s.name, lab) for lab in s.input_labels]
        out_owner += [(s.name, lab) for lab in s.output_labels]
    conns = []
    rows, cols = np.nonzero(sys.connect_map)
    for r, c in zip(rows, cols, strict=True):
        if sys.connect_map[r, c] != 1:
            raise RuntimeError("unexpected gain in the connection map")
        dst, dst_in = in_owner[r]
        src, sig = out_owner[c]
        conns.append(Connection(sig, src, dst, dst_in))
    return tuple(sorted(conns, key=lambda c: (order[c.source], c.source, c.signal, c.destination)))


def connect_blocks(
    blocks: list[BlockInfo], inplist: list[str], outlist: list[str], name: str
) -> tuple[control.InterconnectedSystem, tuple[Connection, ...]]:
    """Join blocks by signal name with ``control.interconnect`` (every signal used).

    Parameters
    ----------
    blocks : list of BlockInfo
        The blocks and their diagram groups (:data:`GROUPS`).
    inplist, outlist : list of str
        External inputs and logged outputs (signal names).
    name : str
        Name of the interconnect.

    Returns
    -------
    system, connections
        The interconnect and its connection table.

    Raises
    ------
    RuntimeError
        When python-control reports an unused or unconnected signal.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sys = control.interconnect(
            [b.system for b in blocks],
            inplist=list(inplist),
            outlist=list(outlist),
            inputs=list(inplist),
            outputs=list(outlist),
            check_unused=True,
            name=name,
        )
    problems = [
        str(w.message)
        for w in caught
        if "unused" in str(w.message).lower() or "unconnected" in str(w.message).lower()
    ]
    if problems:
        raise RuntimeError(f"closed loop {name}: " + "; ".join(problems))
    return sys, _connections(sys, blocks)


def build_closed_loop(
    design: str,
    plant_params: ParameterSet,
    gains: GainSet,
    *,
    nominal_params: ParameterSet | None = None,
    reference: str = "step",
    omega_f: float = PAPER_OMEGA_F,
    zeta_f: float = PAPER_ZETA_F,
    qbar_c: float = PAPER_QBAR_C,
    config: ControllerConfig | None = None,
) -> ClosedLoop:
    """Build the closed loop of one design with ``control.interconnect`` by signal name.

    Parameters
    ----------
    design : {"constrained", "constrained-linear", "unconstrained", "constrained-ff"}
        SPEC 4 item 7 and 4.1.
    plant_params : ParameterSet
        Parameters of the simulated plant (perturbed for cases I/II).
    gains : GainSet
        Controller design parameters.
    nominal_params : ParameterSet, optional
        Nominal parameters (sgn_Q, network normalisation, constant-qbar density model);
        default ``plant_params``.
    reference : {"step", "constant_qbar", "external"}
        Reference generation (module docstring).
    omega_f, zeta_f : float
        Prefilter natural frequency [rad/s] and damping.
    qbar_c : float
        Dynamic pressure of the constant-qbar reference [psf].
    config : ControllerConfig, optional
        Reuse a configuration (skips the sgn_Q trim).

    Returns
    -------
    ClosedLoop
        With no unused signals (``check_unused``; a warning would be an error here).
    """
    if design not in ALL_DESIGNS:
        raise ValueError(f"unknown design {design!r}; expected one of {ALL_DESIGNS}")
    if reference not in REFERENCES:
        raise ValueError(f"unknown reference {reference!r}; expected one of {REFERENCES}")
    nominal = plant_params if nominal_params is None else nominal_params
    cfg = controller_config(design, gains, nominal) if config is None else config
    if cfg.design != design:
        raise ValueError(f"config is for design {cfg.design!r}, not {design!r}")
    gv, ga, ini = gains.velocity, gains.altitude, gains.initial
    nets = cfg.networks
    constrained = design != "unconstrained"
    lim = plant_params.input_limits
    ff = cfg.ff
    governed = ff is not None and reference != "external"
    v_ref_out = ("V_r", "V_r_dot") if governed else ("V_d", "V_d_dot")

    blocks: list[BlockInfo] = []

    def add(group: str, sys: control.NonlinearIOSystem) -> None:
        blocks.append(BlockInfo(sys.name, group, sys))

    if reference == "step":
        add(
            "references",
            prefilter_block("ref_V", "V", omega_f, zeta_f, v_ref_out, **_REF_SCALES["V"]),
        )
        add("references", prefilter_block("ref_h", "h", omega_f, zeta_f, **_REF_SCALES["h"]))
        inplist = ["V_cmd", "h_cmd"]
    elif reference == "constant_qbar":
        add("references", prefilter_block("ref_h", "h", omega_f, zeta_f, **_REF_SCALES["h"]))
        atm = nominal.atmosphere
        add(
            "references",
            constant_qbar_block(qbar_c, atm.rho0, atm.h0, atm.hs, outputs=v_ref_out),
        )
        inplist = ["h_cmd"]
    else:
        inplist = ["V_d", "V_d_dot", "h_d", "h_d_dot"]
    if governed:
        gd = ff.design.governor
        add(
            "references",
            velocity_governor_block(
                ff.V, ff.h, ff.a_hi, ff.a_lo, gd.k_g, gd.margin, ff.g, gd.k_z, gd.governor
            ),
        )

    add(
        "velocity controller",
        velocity_controller_block(
            nets["xi_V"],
            gv.k_V,
            gv.Gamma_V,
            gv.b_V,
            constrained=constrained,
            initial_weight=ini.w_V,
        ),
    )
    add(
        "velocity controller",
        xi_block(
            "xi_phi", "z_V", gv.k_V, gv.k_xi_phi, gv.psi_V, initial=ini.xi_phi,
            description="xi_phi (32)",
        ),
    )  # fmt: skip
    if constrained:
        add(
            "velocity controller",
            sigma_block(
                "sigma_phi",
                cfg.sigma_variant,
                "z_V",
                "phi",
                "phi_c",
                gv.k_sigma_phi,
                gv.psi_phi,
                1.0,
                initial=ini.sigma_phi,
                description="sigma_phi (30)",
            ),
        )
    if ff is None:
        add("altitude controller", guidance_block(ga.k_h))
    else:
        gi = ff.design.integral
        add(
            "altitude controller",
            integral_guidance_block(
                ga.k_h, gi.k_Ih, gi.altitude_integral, (lim.phi.lower, lim.phi.upper),
                (lim.delta_e.lower, lim.delta_e.upper), gi.freeze_on_phi, gi.freeze_on_delta_e,
            ),
        )  # fmt: skip
    add(
        "altitude controller",
        command_filter_block(
            "filter_gamma",
            "gamma_d",
            None,
            "gamma_d_dot",
            ga.tau_gamma,
            scale=PLANT_SCALES["gamma"],
            description="gamma_d' filter",
        ),  # fmt: skip
    )
    add("altitude controller", fpa_step_block(nets["xi_gamma"], ga.k_gamma, ga.a_gamma))
    alpha_cmd = "alpha_d_bar"
    if ff is not None:
        add(
            "altitude controller",
            alpha_feedforward_block(
                ff.V,
                ff.h,
                ff.alpha_star,
                ff.g_gamma,
                ff.design.feedforward.alpha_ff,
                ff.design.feedforward.gamma_rate_ff,
            ),  # fmt: skip
        )
        alpha_cmd = "alpha_d_cmd"
    add(
        "altitude controller",
        command_filter_block(
            "filter_alpha",
            alpha_cmd,
            "alpha_d",
            "alpha_d_dot",
            ga.tau_alpha,
            scale=PLANT_SCALES["alpha"],
            description="alpha_d filter (52)",
        ),
    )
    add("altitude controller", aoa_step_block(nets["xi_alpha"], ga.k_alpha, ga.a_alpha))
    add(
        "altitude controller",
        command_filter_block(
            "filter_Q",
            "Q_d_bar",
            "Q_d",
            "Q_d_dot",
            ga.tau_Q,
            scale=PLANT_SCALES["Q"],
            description="Q_d filter (62)",
        ),  # fmt: skip
    )
    add(
        "altitude controller",
        pitch_step_block(
            nets["xi_Q"],
            ga.k_Q,
            ga.a_Q,
            cfg.sgn_Q,
            constrained=constrained,
            shared_basis="xi_alpha_sq" if same_network(nets["xi_Q"], nets["xi_alpha"]) else None,
        ),
    )
    add(
        "altitude controller",
        mlp_block(
            ga.lambda_mlp, ga.vartheta, ga.a_gamma, ga.a_alpha, ga.a_Q, initial=ini.varphi_hat
        ),
    )
    add(
        "altitude controller",
        xi_block(
            "xi_delta_e", "S_Q", ga.k_Q, ga.k_xi_delta_e, ga.psi_Q, initial=ini.xi_delta_e,
            description="xi_delta_e (69)",
        ),
    )  # fmt: skip
    if constrained:
        add(
            "altitude controller",
            sigma_block(
                "sigma_delta_e",
                cfg.sigma_variant,
                "S_Q",
                "delta_e",
                "delta_e_c",
                ga.k_sigma_delta_e,
                ga.psi_delta_e,
                cfg.sgn_Q,
                initial=ini.sigma_delta_e,
                description="sigma_delta_e (67)",
            ),
        )
    add("actuators", saturation_block("sat_phi", "phi_c", "phi", lim.phi.lower, lim.phi.upper))
    add(
        "actuators",
        saturation_block(
            "sat_delta_e", "delta_e_c", "delta_e", lim.delta_e.lower, lim.delta_e.upper
        ),
    )
    add("plant", plant_block(plant_params))

    outlist = closed_loop_outputs(design, reference)
    sys, conns = connect_blocks(blocks, inplist, outlist, f"closed_loop_{design}")
    return ClosedLoop(sys, design, reference, tuple(blocks), cfg, plant_params, nominal, conns)


def extend_closed_loop(
    cl: ClosedLoop,
    blocks: list[tuple[str, control.NonlinearIOSystem]],
    outputs: tuple[str, ...] = (),
) -> ClosedLoop:
    """The closed loop with more blocks, joined to it by signal name.

    Parameters
    ----------
    cl : ClosedLoop
        The loop to extend (unchanged).
    blocks : list of (group, system)
        Blocks to add, each with its diagram group (one of :data:`GROUPS`).
    outputs : tuple of str
        Signals of the new blocks to add to the interconnect's outputs (a signal no block
        reads must be an output).

    Returns
    -------
    ClosedLoop
        Same design, configuration and parameters; the compiled loop and the engines see
        the new blocks (a block without a :class:`~fahv_analysis.system.block.BlockSpec`
        runs on the python-control engine only).
    """
    for group, _ in blocks:
        if group not in GROUPS:
            raise ValueError(f"unknown group {group!r}; expected one of {GROUPS}")
    infos = list(cl.blocks) + [BlockInfo(b.name, g, b) for g, b in blocks]
    sys, conns = connect_blocks(
        infos,
        list(cl.system.input_labels),
        list(cl.system.output_labels) + list(outputs),
        str(cl.system.name),
    )
    return ClosedLoop(
        sys,
        cl.design,
        cl.reference,
        tuple(infos),
        cl.config,
        cl.plant_params,
        cl.nominal_params,
        conns,
    )


#: signals logged by the closed loop (interconnect outputs after the plant states; the
#: compiled closed loop writes them in this order)
LOGGED_SIGNALS: tuple[str, ...] = (
    "V_d",
    "V_d_dot",
    "h_d",
    "h_d_dot",
    "z_V",
    "phi_c",
    "phi",
    "gamma_d",
    "gamma_d_dot",
    "S_gamma",
    "alpha_d_bar",
    "alpha_d",
    "alpha_d_dot",
    "S_alpha",
    "Q_d_bar",
    "Q_d",
    "Q_d_dot",
    "S_Q",
    "u_Q",
    "delta_e_c",
    "delta_e",
    "xi_gamma_sq",
    "xi_alpha_sq",
    "xi_Q_sq",
    "xi_phi",
    "xi_delta_e",
    "varphi_hat",
    "sigma_phi",
    "sigma_delta_e",
)
#: signals of the constrained-ff additions (appended after the paper's)
FF_SIGNALS: tuple[str, ...] = ("V_r", "V_r_dot", "alpha_star", "alpha_d_cmd", "xi_h")
LOGGED_SIGNALS = LOGGED_SIGNALS + FF_SIGNALS
_REFERENCE_SIGNALS = ("V_d", "V_d_dot", "h_d", "h_d_dot", "V_r", "V_r_dot")
_SIGMA_SIGNALS = ("sigma_phi", "sigma_delta_e")


def closed_loop_outputs(design: str, reference: str) -> list[str]:
    """Output signals of the closed loop: the plant states and :data:`LOGGED_SIGNALS`
    (without the references when they are external inputs, without sigma when the design
    has none).

    Parameters
    ----------
    design : str
        Controller design (``constrained``, ``constrained-linear``, ``unconstrained``, an
        extended design).
    reference : str
        Reference generation (one of :data:`REFERENCES`; ``external`` takes the references
        as inputs).
    """
    out = list(STATE_NAMES)
    for name in LOGGED_SIGNALS:
        if reference == "external" and name in _REFERENCE_SIGNALS:
            continue
        if design == "unconstrained" and name in _SIGMA_SIGNALS:
            continue
        if design not in EXTENSION_DESIGNS and name in FF_SIGNALS:
            continue
        out.append(name)
    return out
