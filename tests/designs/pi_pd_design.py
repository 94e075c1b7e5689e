"""A user's design, outside the package: PI velocity loop + PD pitch loop (issue 14 §4).

Loaded by path (``--design tests/designs/pi_pd_design.py:build``); uses only the public
interface (blocks library, ``BlockSpec`` and ``make_system``, ``connect_blocks``,
``Design``, ``DesignInterface``). The controller is declared by a ``BlockSpec`` over two
numba kernels (defined at module level, so the generated compiled loop imports them):

    phi_c     = phi*   - k_p z_V - k_i int z_V                      (PI on V - V_d)
    theta_d   = alpha* + k_h (h_d - h)                               (altitude -> pitch)
    delta_e_c = delta_e* + k_theta (theta - theta_d) + k_q Q         (PD on pitch)

with theta = alpha + gamma and (alpha*, phi*, delta_e*) the nominal trim. The gains are
rough (signs and sizes from the LQR baseline's at the nominal trim), not tuned: the
design exists to exercise the pipeline. ``build_without_kernels`` is the same controller
as a plain ``control.nlsys`` (no declaration), which runs on the python-control engine.
"""

from __future__ import annotations

import control
import numpy as np

from fahv_analysis.kernel import kernel
from fahv_analysis.model.cfm import STATE_NAMES
from fahv_analysis.system.block import BlockSpec, StateSpec, make_system
from fahv_analysis.system.blocks.plant import plant_block
from fahv_analysis.system.blocks.references import constant_qbar_block, prefilter_block
from fahv_analysis.system.blocks.saturation import saturation_block
from fahv_analysis.system.closed_loop import BlockInfo, ClosedLoop, connect_blocks
from fahv_analysis.system.designs import Design
from fahv_analysis.system.interface import REFERENCE_INPUTS, DesignInterface
from fahv_analysis.trim import trim_level_flight

GAINS = {"k_p": 0.02, "k_i": 0.002, "k_h": 2.8e-4, "k_theta": 10.0, "k_q": 3.0}
INPUTS = ("V", "h", "gamma", "alpha", "Q", "V_d", "V_d_dot", "h_d", "h_d_dot")
OUTPUTS = ("phi_c", "delta_e_c", "z_V", "z_h", "S_gamma")
#: packed parameter order
PACKED = ("phi0", "de0", "alpha0", "k_p", "k_i", "k_h", "k_theta", "k_q")


@kernel
def pi_pd_output(t, x, u, p, modes, y):
    """``[phi_c, delta_e_c, z_V, z_h, S_gamma]``; ``p`` = :data:`PACKED`."""
    z_V = u[0] - u[5]
    z_h = u[1] - u[7]
    theta_d = p[2] - p[5] * z_h
    y[0] = p[0] - p[3] * z_V - p[4] * x[0]
    y[1] = p[1] + p[6] * (u[3] + u[2] - theta_d) + p[7] * u[4]
    y[2] = z_V
    y[3] = z_h
    y[4] = u[2]


@kernel
def pi_pd_update(t, x, u, p, modes, xdot):
    """``int z_V' = V - V_d``."""
    xdot[0] = u[0] - u[5]


def _spec(phi0: float, de0: float, alpha0: float) -> BlockSpec:
    values = {"phi0": phi0, "de0": de0, "alpha0": alpha0, **GAINS}
    return BlockSpec(
        kind="PI/PD controller", name="pi_pd", inputs=INPUTS, outputs=OUTPUTS,
        states=(StateSpec("int_z_V", 10.0),), params=values, packed=PACKED,
        update=pi_pd_update, output=pi_pd_output, description="PI velocity + PD pitch",
    )  # fmt: skip


def _controller(phi0: float, de0: float, alpha0: float, kernels: bool = True):
    spec = _spec(phi0, de0, alpha0)
    if kernels:
        return make_system(spec)
    p = spec.pack()

    def rhs(t, x, u, params):
        xdot = np.empty(1)
        pi_pd_update(0.0, np.asarray(x, float), np.asarray(u, float), p, np.zeros(0, np.int64),
                     xdot)  # fmt: skip
        return xdot

    def out(t, x, u, params):
        y = np.empty(5)
        pi_pd_output(0.0, np.asarray(x, float), np.asarray(u, float), p, np.zeros(0, np.int64),
                     y)  # fmt: skip
        return y

    return control.nlsys(rhs, out, inputs=list(INPUTS), outputs=list(OUTPUTS),
                         states=["int_z_V"], name="pi_pd")  # fmt: skip


def build(vehicle_params, gains=None, *, plant_params=None, reference="step", omega_f=0.03,
          zeta_f=0.95, qbar_c=2075.44, kernels=True):  # fmt: skip
    """PI velocity loop + PD pitch loop (a test design loaded by path)."""
    nom = vehicle_params.nominal
    trim = trim_level_flight(nom.V, nom.h, nom.gamma, vehicle_params)
    plant = vehicle_params if plant_params is None else plant_params
    lim = plant.input_limits
    blocks = []
    if reference == "step":
        blocks += [("references", prefilter_block("ref_V", "V", omega_f, zeta_f)),
                   ("references", prefilter_block("ref_h", "h", omega_f, zeta_f))]  # fmt: skip
    elif reference == "constant_qbar":
        atm = vehicle_params.atmosphere
        qbar = constant_qbar_block(qbar_c, atm.rho0, atm.h0, atm.hs)
        blocks += [("references", prefilter_block("ref_h", "h", omega_f, zeta_f)),
                   ("references", qbar)]  # fmt: skip
    blocks += [
        ("velocity controller", _controller(trim.phi, trim.delta_e, trim.alpha, kernels)),
        ("actuators", saturation_block("sat_phi", "phi_c", "phi", lim.phi.lower, lim.phi.upper)),
        ("actuators", saturation_block("sat_delta_e", "delta_e_c", "delta_e",
                                       lim.delta_e.lower, lim.delta_e.upper)),
        ("plant", plant_block(plant)),
    ]  # fmt: skip
    infos = [BlockInfo(s.name, grp, s) for grp, s in blocks]
    outlist = list(STATE_NAMES)
    if reference != "external":
        outlist += ["V_d", "V_d_dot", "h_d", "h_d_dot"]
    outlist += ["z_V", "z_h", "S_gamma", "phi_c", "phi", "delta_e_c", "delta_e"]
    sys, conns = connect_blocks(infos, list(REFERENCE_INPUTS[reference]), outlist, "pi_pd")

    def initial_state(cl, plant_state, u):
        names = cl.state_names
        x = np.zeros(len(names))
        for i, s in enumerate(STATE_NAMES):
            x[names.index(f"plant_{s}")] = plant_state[i]
        for label, v in (("ref_V_r", plant_state[0]), ("ref_h_r", plant_state[1])):
            if label in names:
                x[names.index(label)] = v
        return x

    iface = DesignInterface(
        equilibrium_states=("pi_pd_int",), initial_state=initial_state, compiled=kernels
    )
    cl = ClosedLoop(
        system=sys, design="pi-pd", reference=reference, blocks=tuple(infos), config=None,
        plant_params=plant, nominal_params=vehicle_params, connections=conns, interface=iface,
    )  # fmt: skip
    return Design("pi-pd", cl, "PI velocity loop + PD pitch loop (test design)", "built-in")


def build_without_kernels(vehicle_params, gains=None, **options):
    """The same design with its controller as a plain ``control.nlsys`` (no compiled
    kernels: the python-control engine runs it)."""
    return build(vehicle_params, gains, kernels=False, **options)


def not_a_design(vehicle_params, gains=None, **options):
    """Returns the wrong thing (for the bad-input test)."""
    return 42
