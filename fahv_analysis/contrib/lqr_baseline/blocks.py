"""The LQR baseline's controller block, declared by a :class:`BlockSpec` over kernels.

Control law (scheduled on the references, :mod:`.schedule`)::

    e   = (V - V_d, h - h_d, gamma - gamma_d, alpha - alpha*(s), Q),
          gamma_d = asin(h_d' / V_d),  s = (V_d, h_d)
    u_c = u*(s) - K_x(s) e - K_i(s) xi,     xi = (int z_V, int z_h)
    xi' = (z_V, z_h) - K_i(s)^-1 (u - u_c) / T_t,     u = sat(u_c)

(back-calculation, Astrom & Hagglund, Advanced PID Control, ISA 2006, ch. 3, in its
multivariable form: while a command is saturated, the integrators move the command back
to the limit with time constant T_t; inside the limits it is plain integral action). The
commands ``u_c = (phi_c, delta_e_c)`` go to the saturation blocks of the blocks library;
the applied inputs ``u = (phi, delta_e)`` they return are inputs of this block, read by
its update only (as a back-calculation reads the actuator), so the saturation's branch is
the saturation block's, held and located by the engines like every other switch, and the
block itself is smooth in its inputs.

The gain table travels in the block's packed parameter vector (:func:`lqr_spec`):
``p = [nV, nh, V_grid (nV), h_grid (nh), table (nV nh 17, row-major), T_t]``; the kernels
unpack it and interpolate bilinearly (:func:`~.schedule.interpolate_into`), so the
python-control block and the generated compiled loop run the same machine code.
"""

from __future__ import annotations

import control
import numpy as np

from fahv_analysis.kernel import kernel
from fahv_analysis.system.block import BlockSpec, StateSpec, make_system

from .schedule import N_TABLE, Schedule, interpolate_into

#: outputs of :func:`lqr_law_into`, in order
LAW_OUTPUTS = ("phi_c", "delta_e_c", "z_V", "z_h", "S_gamma", "gamma_d")
#: inputs the outputs depend on (plant states and references)
INPUTS = ("V", "h", "gamma", "alpha", "Q", "V_d", "V_d_dot", "h_d", "h_d_dot")
#: inputs read by the back-calculation only (the saturations' outputs)
APPLIED = ("phi", "delta_e")
#: typical magnitudes of the integrators [ft], [ft s]
INTEGRATOR_SCALES = {"int_z_V": 10.0, "int_z_h": 100.0}


@kernel
def schedule_arrays(p):
    """``V_grid, h_grid, table`` (views of the packed vector ``p``) and ``T_t`` [s]."""
    nV = int(p[0])
    nh = int(p[1])
    o = 2
    V_grid = p[o : o + nV]
    o += nV
    h_grid = p[o : o + nh]
    o += nh
    n = nV * nh * N_TABLE
    table = p[o : o + n].reshape((nV, nh, N_TABLE))
    return V_grid, h_grid, table, p[o + n]


@kernel
def lqr_law_into(x, u, p, y, row):
    """The control law: ``y`` = :data:`LAW_OUTPUTS` (6), ``row`` the interpolated table
    row (17: K row-major, phi*, delta_e*, alpha*).

    ``u`` starts with :data:`INPUTS`; ``x`` = xi (2); ``p`` the packed parameters.
    """
    V_grid, h_grid, table, _t_t = schedule_arrays(p)
    V, h, gamma, alpha, Q = u[0], u[1], u[2], u[3], u[4]
    V_d, h_d, h_d_dot = u[5], u[7], u[8]
    interpolate_into(V_d, h_d, V_grid, h_grid, table, row)
    # python-control evaluates outputs on provisional zero inputs while it resolves the
    # interconnect (a NaN there would poison every signal): guard V_d = 0 and |ratio| > 1
    if V_d.real == 0.0 or abs((h_d_dot / V_d).real) >= 1.0:
        gamma_d = 0.0 * V_d
    else:
        gamma_d = np.arcsin(h_d_dot / V_d)
    e0 = V - V_d
    e1 = h - h_d
    e2 = gamma - gamma_d
    e3 = alpha - row[16]
    e4 = Q
    for r in range(2):
        b = 7 * r
        y[r] = row[14 + r] - (
            row[b] * e0
            + row[b + 1] * e1
            + row[b + 2] * e2
            + row[b + 3] * e3
            + row[b + 4] * e4
            + row[b + 5] * x[0]
            + row[b + 6] * x[1]
        )
    y[2] = e0
    y[3] = e1
    y[4] = e2
    y[5] = gamma_d


@kernel
def back_calculation_into(y, row, applied_phi, applied_de, t_t, xdot):
    """``xi' = z - K_i^-1 (u - u_c) / T_t`` from the law's outputs ``y`` and ``row``."""
    d0 = applied_phi - y[0]
    d1 = applied_de - y[1]
    k00, k01, k10, k11 = row[5], row[6], row[12], row[13]
    det = k00 * k11 - k01 * k10
    xdot[0] = y[2] - (k11 * d0 - k01 * d1) / (det * t_t)
    xdot[1] = y[3] - (-k10 * d0 + k00 * d1) / (det * t_t)


@kernel
def lqr_output(t, x, u, p, modes, y):
    """Block output :data:`LAW_OUTPUTS`."""
    row = np.empty(N_TABLE, dtype=u.dtype)
    lqr_law_into(x, u, p, y, row)


@kernel
def lqr_update(t, x, u, p, modes, xdot):
    """Integrators with back-calculation: ``u[9], u[10]`` are the applied phi, delta_e."""
    row = np.empty(N_TABLE, dtype=u.dtype)
    y = np.empty(6, dtype=u.dtype)
    lqr_law_into(x, u, p, y, row)
    back_calculation_into(y, row, u[9], u[10], p[p.shape[0] - 1], xdot)


def lqr_spec(schedule: Schedule, tracking_time: float, name: str = "lqr") -> BlockSpec:
    """Declaration of the scheduled LQR with integrators (see :func:`lqr_block`).

    Parameters
    ----------
    schedule : Schedule
        Gains and trim values on the grid (packed into the kernel parameters).
    tracking_time : float
        Tracking time constant T_t of the back-calculation [s], > 0.
    name : str
        Block name.
    """
    table = np.ascontiguousarray(schedule.table, dtype=float)
    if table.ndim != 3 or table.shape[2] != N_TABLE:
        raise ValueError("schedule table has the wrong width")
    if not np.all(np.isfinite(table)):
        raise ValueError("schedule table has undesigned (non-finite) entries")
    t_t = float(tracking_time)
    if not t_t > 0.0:
        raise ValueError(f"block {name!r}: tracking time T_t must be > 0, got {t_t!r}")
    nV, nh = table.shape[:2]
    states = tuple(StateSpec(s, v, label=f"{s} [{u}]") for (s, v), u in
                   zip(INTEGRATOR_SCALES.items(), ("ft", "ft s"), strict=True))  # fmt: skip
    return BlockSpec(
        kind="gain-scheduled LQR",
        name=name,
        inputs=INPUTS + APPLIED,
        outputs=LAW_OUTPUTS,
        states=states,
        params={
            "dims": np.array([nV, nh], dtype=float),
            "V_grid": np.ascontiguousarray(schedule.V_grid, dtype=float),
            "h_grid": np.ascontiguousarray(schedule.h_grid, dtype=float),
            "table": table,
            "T_t": t_t,
        },
        packed=("dims", "V_grid", "h_grid", "table", "T_t"),
        update=lqr_update,
        output=lqr_output,
        feedthrough=True,
        direct_inputs=INPUTS,
        description="scheduled LQR + integrators (back-calculation)",
    )


def lqr_block(
    schedule: Schedule, tracking_time: float, name: str = "lqr"
) -> control.NonlinearIOSystem:
    """The scheduled LQR with integrators as a block.

    Parameters
    ----------
    schedule : Schedule
        Gains and trim values on the grid.
    tracking_time : float
        Tracking time constant T_t of the back-calculation [s].
    name : str
        Block name; states ``int_z_V`` [ft], ``int_z_h`` [ft s]; inputs :data:`INPUTS`
        and :data:`APPLIED`; outputs :data:`LAW_OUTPUTS`.
    """
    return make_system(lqr_spec(schedule, tracking_time, name))
