"""The three additions of the ``constrained-ff`` design (SPEC 4.1, issue 16 part 3), one
block each, over scalar kernels:

- **alpha feed-forward** (``alpha_ff``): the command of the alpha_d filter (52) becomes
  ``alpha_d_cmd = alpha_d_bar + s_ff alpha*(V, h) + s_gff (1/g_gamma(V, h) - 1) gamma_d'``
  with alpha*(V, h) the level-flight trim angle of attack of the *nominal* model and
  g_gamma = d gamma'/d alpha its FPA input gain there (:mod:`fahv_analysis.trim_maps`),
  interpolated bilinearly at the measured V, h. The first term is the trim; the second
  turns (47)'s ``+ gamma_d'``, which treats gamma' = F_gamma + alpha as if alpha entered
  with unit gain, into the alpha the nominal model needs for the demanded flight-path
  rate (first order: the trim along the reference of SPEC 7.7). At the start (the nominal
  trim, gamma_d' = 0) alpha_d(0) = alpha(0), so S_alpha(0) = 0 and the kick
  Q_d_bar(0) = -(k_alpha + 1) S_alpha(0) vanishes.
- **integral action in the guidance** (``guidance``, replacing (37)):
  ``gamma_d = (-k_h z_h - s_I k_Ih xi_h + h_d')/V`` with ``xi_h' = z_h = h - h_d``, frozen
  (anti-windup by conditional integration) while an input saturates (phi and/or delta_e,
  chosen by the design file). "Saturates" is read from the saturation blocks' outputs
  (applied input != command), so the anti-windup switches on the saturation's own branch,
  at the same located event, instead of carrying a second mode entry on the same
  switching surface (such a second entry switched one step after the first). The state
  xi_h has the role "integral action": an operating point solves for it (z_h = 0 there).
  With ``s_I = 0`` it stays 0 (its dynamics vanish and the linearization removes it).
- **reference governor on the velocity command** (``governor``): the scenario's speed
  reference (V_r, V_r') passes through ``V_g' = clip(V_r' + k_g (V_r - V_g), lo, hi)``
  with ``hi = a_hi(V, h) - g h_d'/V - m + k_z (V - V_g)`` and
  ``lo = a_lo(V, h) - g h_d'/V + m + k_z (V - V_g)``: the acceleration the velocity loop
  is asked for, about ``V_g' - k_V z_V`` (the loop (31) treats V' = F_V + phi with unit
  gain), never exceeds what the model of the map (nominal, or the adverse corner of the
  design's uncertainty size) delivers at phi_max in level flight at the vehicle's (V, h),
  less the climb's share g sin(gamma) and a margin m (with ``k_z = k_V`` the term
  ``k_z z_V`` is the loop's own correction). This is
  the scalar, first-order form of a reference governor (Garone, Di Cairano and
  Kolmanovsky, "Reference and command governors for systems with constraints: a survey
  on theory and applications", Automatica 75, 2017): the applied reference moves toward
  the desired one only as fast as the constraint allows, and equals it (e' = -k_g e,
  no overshoot) once it does. ``s_gov = 0`` removes the limits (V_g = V_r exactly).

Each addition is switchable (``s_ff``, ``s_I``, ``s_gov`` in {0, 1}) so that its effect can
be shown alone.
"""

from __future__ import annotations

import control
import numpy as np

from fahv_analysis.kernel import kernel
from fahv_analysis.system.block import (
    ROLE_INTEGRAL,
    ROLE_REFERENCE,
    BlockSpec,
    StateSpec,
    make_system,
)
from fahv_analysis.system.blocks.base import (
    BlockParameterError,
    check_array,
    check_finite,
    check_limits,
    check_positive,
)


@kernel
def table_lookup(x, y, xg, yg, table):
    """Bilinear interpolation of ``table[j, i]`` (rows over ``yg``, columns over ``xg``,
    both increasing) at ``(x, y)``, clamped to the grid (complex-step safe: the cell is
    chosen from the real parts)."""
    nx = xg.shape[0]
    ny = yg.shape[0]
    xr = min(max(x.real, xg[0]), xg[nx - 1])
    yr = min(max(y.real, yg[0]), yg[ny - 1])
    xc = x - x.real + xr  # clamped, keeping the imaginary part inside the grid
    yc = y - y.real + yr
    if x.real < xg[0] or x.real > xg[nx - 1]:
        xc = 0.0 * x + xr
    if y.real < yg[0] or y.real > yg[ny - 1]:
        yc = 0.0 * y + yr
    i = min(max(np.searchsorted(xg, xr) - 1, 0), nx - 2)
    j = min(max(np.searchsorted(yg, yr) - 1, 0), ny - 2)
    tx = (xc - xg[i]) / (xg[i + 1] - xg[i])
    ty = (yc - yg[j]) / (yg[j + 1] - yg[j])
    return (
        (1.0 - tx) * (1.0 - ty) * table[j, i]
        + tx * (1.0 - ty) * table[j, i + 1]
        + (1.0 - tx) * ty * table[j + 1, i]
        + tx * ty * table[j + 1, i + 1]
    )


@kernel
def alpha_command_with_feedforward(
    alpha_d_bar, gamma_d_dot, V, h, s_ff, s_gff, Vg, hg, alpha_table, gain_table
):
    """``(alpha_d_cmd, alpha_star)`` [rad]: (47)'s alpha_d_bar plus the nominal trim alpha
    and the flight-path-rate correction (module docstring)."""
    alpha_star = s_ff * table_lookup(V, h, Vg, hg, alpha_table)
    g_gamma = table_lookup(V, h, Vg, hg, gain_table)
    extra = s_gff * (1.0 / g_gamma - 1.0) * gamma_d_dot
    return alpha_d_bar + alpha_star + extra, alpha_star


@kernel
def flight_path_command_integral(h, h_d, h_d_dot, V, xi_h, k_h, k_ih, s_i):
    """gamma_d [rad] of the guidance with integral action (module docstring); 0 for
    ``V <= 0`` as in :func:`~fahv_analysis.system.blocks.guidance.flight_path_command`."""
    if V.real <= 0.0:
        return 0.0 * V
    return (-k_h * (h - h_d) - s_i * k_ih * xi_h + h_d_dot) / V


@kernel
def altitude_integral_rate(h, h_d, frozen):
    """``xi_h'`` [ft]: ``z_h`` unless frozen (an input saturates)."""
    if frozen:
        return 0.0 * h
    return h - h_d


@kernel
def integral_frozen(phi_c, phi, de_c, de, freeze_phi, freeze_de):
    """Whether the altitude integrator is frozen: an input it watches is saturated, i.e.
    the applied input (the saturation block's output on its branch) differs from the
    command. Reading the saturation's own output, the anti-windup switches exactly when
    the saturation does (one mode entry per switching surface, no event of its own)."""
    sat_phi = phi_c.real != phi.real
    sat_de = de_c.real != de.real
    return (freeze_phi > 0.5 and sat_phi) or (freeze_de > 0.5 and sat_de)


@kernel
def governor_limits(V_g, V, h, h_d_dot, Vg, hg, a_hi_table, a_lo_table, margin, g, k_z):
    """``(lo, hi)`` [ft/s^2]: the admissible range of the governed reference's rate."""
    climb = 0.0 * V
    if V.real > 0.0:  # (python-control evaluates blocks at all-zero signals once)
        climb = g * h_d_dot / V
    lead = k_z * (V - V_g)
    hi = table_lookup(V, h, Vg, hg, a_hi_table) - climb - margin + lead
    lo = table_lookup(V, h, Vg, hg, a_lo_table) - climb + margin + lead
    if lo.real > hi.real:  # no room: hold the middle
        mid = 0.5 * (lo + hi)
        return mid, mid
    return lo, hi


@kernel
def governor_rate(V_g, V_r, V_r_dot, lo, hi, k_g, s_gov):
    """``V_g'`` [ft/s^2] (module docstring)."""
    want = V_r_dot + k_g * (V_r - V_g)
    if s_gov < 0.5:
        return want
    if want.real > hi.real:
        return hi
    if want.real < lo.real:
        return lo
    return want


def _switch(block: str, name: str, value: float) -> float:
    v = check_finite(block, name, value)
    if v not in (0.0, 1.0):
        raise BlockParameterError(f"block {block!r}: parameter {name!r}: {value!r} must be 0 or 1")
    return v


def _map(block: str, V, h, table, name: str):
    Vg = check_array(block, f"{name}.V", V, (None,))
    hg = check_array(block, f"{name}.h", h, (None,))
    tab = check_array(block, name, table, (len(hg), len(Vg)))
    for axis, arr in (("V", Vg), ("h", hg)):
        if len(arr) < 2 or np.any(np.diff(arr) <= 0):
            raise BlockParameterError(
                f"block {block!r}: parameter {name}.{axis}: needs >= 2 increasing nodes"
            )
    return Vg, hg, tab


@kernel
def _maps_from_packed(p, k, n_tables):
    """``(V, h, tables...)`` of maps packed at ``p[k:]`` as ``[n_V, n_h, V, h, table_1,
    ...]`` (tables row-major, rows over h); returns the axes and a (n_tables, n_h, n_V)
    view."""
    nv = int(p[k])
    nh = int(p[k + 1])
    o = k + 2
    vg = p[o : o + nv]
    hg = p[o + nv : o + nv + nh]
    o = o + nv + nh
    tabs = p[o : o + n_tables * nh * nv].reshape((n_tables, nh, nv))
    return vg, hg, tabs


def _packed_maps(V: np.ndarray, h: np.ndarray, *tables: np.ndarray) -> np.ndarray:
    return np.concatenate([[len(V), len(h)], V, h] + [np.ravel(t) for t in tables])


class _Maps:
    """Map axes and tables packed for the kernels (:func:`_maps_from_packed`)."""

    def __init__(self, V, h, *tables):
        self.V, self.h, self.tables = V, h, tables
        self.packed = _packed_maps(V, h, *tables)


@kernel
def alpha_feedforward_output(t, x, u, p, modes, y):
    """``[alpha_d_cmd, alpha_star]``; ``u = [alpha_d_bar, gamma_d', V, h]``,
    ``p = [s_ff, s_gff, maps (alpha_star, g_gamma)]``."""
    vg, hg, tabs = _maps_from_packed(p, 2, 2)
    a, s = alpha_command_with_feedforward(
        u[0], u[1], u[2], u[3], p[0], p[1], vg, hg, tabs[0], tabs[1]
    )
    y[0] = a
    y[1] = s


def alpha_feedforward_block(
    V: np.ndarray,
    h: np.ndarray,
    alpha_star: np.ndarray,
    g_gamma: np.ndarray,
    enabled: float = 1.0,
    gamma_rate: float = 1.0,
    name: str = "alpha_ff",
) -> control.NonlinearIOSystem:
    """Static block: inputs ``alpha_d_bar, gamma_d_dot, V, h``; outputs ``alpha_d_cmd,
    alpha_star``.

    Parameters
    ----------
    V, h : array_like
        Map axes [ft/s], [ft].
    alpha_star : array_like, shape (len(h), len(V))
        Nominal trim angle of attack [rad].
    g_gamma : array_like, shape (len(h), len(V))
        Nominal FPA input gain d gamma'/d alpha [1/s], > 0.
    enabled, gamma_rate : {0, 1}
        ``s_ff`` and ``s_gff``.
    name : str
        Block name.
    """
    Vg, hg, tab = _map(name, V, h, alpha_star, "alpha_star")
    _, _, gtab = _map(name, V, h, g_gamma, "g_gamma")
    if np.any(gtab <= 0):
        raise BlockParameterError(f"block {name!r}: parameter 'g_gamma': must be > 0")
    spec = BlockSpec(
        kind="alpha feed-forward",
        name=name,
        inputs=("alpha_d_bar", "gamma_d_dot", "V", "h"),
        outputs=("alpha_d_cmd", "alpha_star"),
        params={
            "s_ff": _switch(name, "s_ff", enabled),
            "s_gff": _switch(name, "s_gff", gamma_rate),
            "maps": _Maps(Vg, hg, tab, gtab),
        },
        packed=("s_ff", "s_gff", "maps"),
        output=alpha_feedforward_output,
        description="alpha feed-forward",
    )
    return make_system(spec)


@kernel
def integral_guidance_update(t, x, u, p, modes, xdot):
    """``xi_h' = z_h`` unless an input saturates or the integral is switched off
    (``s_I = 0``: xi_h stays 0); ``u = [h, h_d, h_d', V, phi_c, delta_e_c, phi,
    delta_e]``, ``p = [k_h, k_Ih, s_I, freeze_phi, freeze_de]``."""
    frozen = integral_frozen(u[4], u[6], u[5], u[7], p[3], p[4]) or p[2] < 0.5
    xdot[0] = altitude_integral_rate(u[0], u[1], frozen)


@kernel
def integral_guidance_output(t, x, u, p, modes, y):
    """``[gamma_d, xi_h]``."""
    y[0] = flight_path_command_integral(u[0], u[1], u[2], u[3], x[0], p[0], p[1], p[2])
    y[1] = x[0]


def integral_guidance_block(
    k_h: float,
    k_ih: float,
    enabled: float,
    phi_limits: tuple[float, float],
    delta_e_limits: tuple[float, float],
    freeze_phi: float = 1.0,
    freeze_delta_e: float = 1.0,
    name: str = "guidance",
) -> control.NonlinearIOSystem:
    """Guidance with integral action and anti-windup: inputs ``h, h_d, h_d_dot, V,
    phi_c, delta_e_c, phi, delta_e`` (commanded and applied inputs: the integrator is
    frozen while they differ, i.e. while the saturation block is on a limit branch);
    state ``xi_h`` [ft s]; outputs ``gamma_d, xi_h``.

    Parameters
    ----------
    k_h : float
        Altitude error gain [1/s] (37).
    k_ih : float
        Integral gain [1/s^2], >= 0.
    enabled : {0, 1}
        ``s_I``.
    phi_limits, delta_e_limits : (float, float)
        Saturation limits of the commands (Table 3); checked, recorded on the block (the
        anti-windup reads the saturation's output instead of comparing with them).
    freeze_phi, freeze_delta_e : {0, 1}
        Freeze the integrator while phi / delta_e saturates.
    name : str
        Block name.
    """
    k_h = check_positive(name, "k_h", k_h)
    k_ih = check_finite(name, "k_Ih", k_ih)
    if k_ih < 0:
        raise BlockParameterError(f"block {name!r}: parameter 'k_Ih': {k_ih!r} must be >= 0")
    plo, phi_hi = check_limits(name, "phi_limits", *phi_limits)
    dlo, dhi = check_limits(name, "delta_e_limits", *delta_e_limits)
    prm = {
        "k_h": k_h, "k_ih": k_ih, "s_i": _switch(name, "s_I", enabled),
        "freeze_phi": _switch(name, "freeze_phi", freeze_phi),
        "freeze_de": _switch(name, "freeze_delta_e", freeze_delta_e),
        "phi_lo": plo, "phi_hi": phi_hi, "de_lo": dlo, "de_hi": dhi,
    }  # fmt: skip
    spec = BlockSpec(
        kind="integral guidance",
        name=name,
        inputs=("h", "h_d", "h_d_dot", "V", "phi_c", "delta_e_c", "phi", "delta_e"),
        outputs=("gamma_d", "xi_h"),
        states=(
            StateSpec(
                "xi_h",
                1.0,
                initial=0.0,
                roles={ROLE_INTEGRAL},
                signal="xi_h",
                label="xi_h [ft s]",
            ),
        ),  # fmt: skip
        params=prm,
        packed=("k_h", "k_ih", "s_i", "freeze_phi", "freeze_de"),
        update=integral_guidance_update,
        output=integral_guidance_output,
        direct_inputs=("h", "h_d", "h_d_dot", "V"),
        description="guidance with integral action",
    )
    return make_system(spec)


@kernel
def _governor_rate_of(x, u, p):
    vg, hg, tabs = _maps_from_packed(p, 5, 2)
    lo, hi = governor_limits(x[0], u[3], u[4], u[2], vg, hg, tabs[0], tabs[1], p[1], p[2], p[4])
    return governor_rate(x[0], u[0], u[1], lo, hi, p[0], p[3])


@kernel
def governor_update(t, x, u, p, modes, xdot):
    """``V_g'``; ``u = [V_r, V_r', h_d', V, h]``, ``p = [k_g, margin, g, s_gov, k_z,
    maps (a_hi, a_lo)]``."""
    xdot[0] = _governor_rate_of(x, u, p)


@kernel
def governor_output(t, x, u, p, modes, y):
    """``[V_d, V_d']`` = ``[V_g, V_g']``."""
    y[0] = x[0]
    y[1] = _governor_rate_of(x, u, p)


def velocity_governor_block(
    V: np.ndarray,
    h: np.ndarray,
    a_hi: np.ndarray,
    a_lo: np.ndarray,
    k_g: float,
    margin: float,
    g: float,
    k_z: float,
    enabled: float = 1.0,
    name: str = "governor",
) -> control.NonlinearIOSystem:
    """Reference governor: inputs ``V_r, V_r_dot, h_d_dot, V, h``; state ``V_g`` [ft/s]
    (starts at the vehicle's V); outputs ``V_d, V_d_dot``.

    Parameters
    ----------
    V, h : array_like
        Map axes [ft/s], [ft].
    a_hi, a_lo : array_like, shape (len(h), len(V))
        Level-flight acceleration limits [ft/s^2] of the map's model.
    k_g : float
        Pull-in rate toward V_r [1/s], > 0.
    margin : float
        Margin m [ft/s^2], >= 0.
    g : float
        Gravity [ft/s^2] of the nominal model.
    k_z : float
        Gain of the velocity error in the limits [1/s], >= 0 (module docstring).
    enabled : {0, 1}
        ``s_gov``.
    name : str
        Block name.
    """
    Vg, hg, hi_tab = _map(name, V, h, a_hi, "a_hi")
    _, _, lo_tab = _map(name, V, h, a_lo, "a_lo")
    margin = check_finite(name, "margin", margin)
    if margin < 0:
        raise BlockParameterError(f"block {name!r}: parameter 'margin': {margin!r} must be >= 0")
    k_z = check_finite(name, "k_z", k_z)
    if k_z < 0:
        raise BlockParameterError(f"block {name!r}: parameter 'k_z': {k_z!r} must be >= 0")
    prm = {
        "k_g": check_positive(name, "k_g", k_g), "margin": margin,
        "g": check_positive(name, "g", g), "s_gov": _switch(name, "s_gov", enabled), "k_z": k_z,
        "maps": _Maps(Vg, hg, hi_tab, lo_tab),
    }  # fmt: skip
    spec = BlockSpec(
        kind="reference governor",
        name=name,
        inputs=("V_r", "V_r_dot", "h_d_dot", "V", "h"),
        outputs=("V_d", "V_d_dot"),
        states=(
            StateSpec(
                "V_g", 1.0, initial="V", roles={ROLE_REFERENCE}, signal="V_d", label="V_g [ft/s]"
            ),
        ),  # fmt: skip
        params=prm,
        packed=tuple(prm),
        update=governor_update,
        output=governor_output,
        description="reference governor",
    )
    return make_system(spec)
