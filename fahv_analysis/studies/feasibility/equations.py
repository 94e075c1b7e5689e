"""The trim along the reference and its deficit, pointwise (part of
:mod:`fahv_analysis.studies.feasibility`): the admissible box, the scaled CFM balance
equations, the batched Newton solver, the ends of the balance family, the SLSQP check of
the best end and the angle of attack the elevator can hold."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from fahv_analysis.model import vector as pv
from fahv_analysis.model.atmosphere import dynamic_pressure_and_mach
from fahv_analysis.model.cfm import cfm_rhs
from fahv_analysis.model.jacobians import COMPLEX_STEP
from fahv_analysis.params import ParameterSet
from fahv_analysis.studies.feasibility.demand import ReferenceDemand

#: CFM rows of the demands: V', gamma', Q', eta1'', eta2'', eta3''
_ROWS = np.array([0, 2, 4, 8, 9, 10])
#: unknowns of the trim along the reference
UNKNOWN_NAMES = ("alpha", "phi", "delta_e", "eta1", "eta2", "eta3")
_BALANCE = np.array([1, 2, 3, 4, 5])  # rows without V' (the family of admissible points)
_PITCH_MODAL = np.array([2, 3, 4, 5])  # Q', eta'' (the elevator's pitch balance)
DEFAULT_TOL = 1e-9  # scaled residual of the equations solved by Newton's method
_BOUND_TOL = 1e-12  # an unknown counts as at its bound within this (absolute)
_OPT_TOL = 1e-7  # ft/s^2: SLSQP must beat the exact end by more than this to replace it


# ---------------------------------------------------------------------------------------
# the equations and the batched solver
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class AdmissibleBox:
    """Bounds of the unknowns ``(alpha, phi, delta_e, eta1, eta2, eta3)``: alpha from
    Table 1, phi and delta_e from Tables 1 and 3 together, delta_e also limited by the
    canard's Table-1 range through delta_c = k_ec0 delta_e; eta unbounded."""

    lower: np.ndarray
    upper: np.ndarray
    sources: dict[str, str]

    @staticmethod
    def of(params: ParameterSet) -> AdmissibleBox:
        """The box of a parameter set (its limits and its k_ec0)."""
        env, lim = params.envelope, params.input_limits
        lo = np.full(6, -np.inf)
        hi = np.full(6, np.inf)
        lo[0], hi[0] = env.alpha.lower, env.alpha.upper
        lo[1] = max(env.phi.lower, lim.phi.lower)
        hi[1] = min(env.phi.upper, lim.phi.upper)
        de_lo = max(env.delta_e.lower, lim.delta_e.lower)
        de_hi = min(env.delta_e.upper, lim.delta_e.upper)
        k = params.canard.k_ec0
        if k != 0.0:
            a, b = sorted((env.delta_c.lower / k, env.delta_c.upper / k))
            de_lo, de_hi = max(de_lo, a), min(de_hi, b)
        lo[2], hi[2] = de_lo, de_hi
        src = {
            "alpha": "Table 1",
            "phi": "Tables 1 and 3",
            "delta_e": "Tables 1 and 3, delta_c = k_ec0 delta_e within Table 1",
        }
        return AdmissibleBox(lo, hi, src)

    def widened(self, factor: float = 1.0) -> AdmissibleBox:
        """The box grown by ``factor`` times its width on each side (bounded entries)."""
        w = np.where(np.isfinite(self.upper - self.lower), self.upper - self.lower, 0.0)
        return AdmissibleBox(self.lower - factor * w, self.upper + factor * w, self.sources)

    def inside(self, z: np.ndarray, tol: float = _BOUND_TOL) -> np.ndarray:
        """Rows of ``z`` (N, 6) inside the box (within ``tol``).

        Parameters
        ----------
        z : ndarray
            Rows ``(N, 6)`` in the box's coordinates.
        tol : float
            Tolerance on every bound.
        """
        z = np.atleast_2d(z)
        return np.all((z >= self.lower - tol) & (z <= self.upper + tol), axis=1) & np.all(
            np.isfinite(z), axis=1
        )


class _Equations:
    """The demands at N samples: states, targets and scales of the residual."""

    def __init__(self, demand: ReferenceDemand, p: np.ndarray, index: np.ndarray | None = None):
        k = np.arange(len(demand)) if index is None else index
        self.V = demand.V_d[k]
        self.h = demand.h_d[k]
        self.gamma = demand.gamma_d[k]
        self.Q = demand.gamma_d_dot[k]
        self.target = np.zeros((len(k), 6))
        self.target[:, 0] = demand.V_d_dot[k]
        self.target[:, 1] = demand.gamma_d_dot[k]
        self.p = p
        qbar, _ = dynamic_pressure_and_mach(self.V, self.h, p)
        g = p[pv.G]
        om2 = p[pv.OMEGA : pv.OMEGA + 3] ** 2
        self.scale = np.empty((len(k), 6))
        self.scale[:, 0] = 1.0 / g
        self.scale[:, 1] = self.V / g
        self.scale[:, 2] = p[pv.IYY] / (qbar * p[pv.S] * p[pv.CBAR])
        self.scale[:, 3:] = 1.0 / om2

    def take(self, idx: np.ndarray) -> _Equations:
        out = object.__new__(_Equations)
        for name in ("V", "h", "gamma", "Q", "target", "scale"):
            setattr(out, name, getattr(self, name)[idx])
        out.p = self.p
        return out

    def assemble(self, z: np.ndarray, rows_of: np.ndarray | None = None):
        sel = slice(None) if rows_of is None else rows_of
        N = z.shape[0]
        x = np.zeros((N, 11))
        x[:, 0], x[:, 1], x[:, 2] = self.V[sel], self.h[sel], self.gamma[sel]
        x[:, 3], x[:, 4] = z[:, 0], self.Q[sel]
        x[:, 5:8] = z[:, 3:6]
        return x, z[:, 1:3].copy()

    def rates(self, z: np.ndarray) -> np.ndarray:
        """``[V', gamma', Q', eta'']`` (N, 6) at the unknowns ``z``."""
        x, u = self.assemble(z)
        return cfm_rhs(x, u, self.p)[:, _ROWS]

    def residual(self, z: np.ndarray) -> np.ndarray:
        """Scaled residual (N, 6) of all six demands."""
        return (self.rates(z) - self.target) * self.scale

    def jacobian(self, z: np.ndarray) -> np.ndarray:
        """d residual / d z (N, 6, 6), exact by complex steps in the six unknowns only
        (the same differentiation as :func:`~fahv_analysis.model.jacobians.cfm_jacobians`)."""
        x, u = self.assemble(z)
        n = z.shape[0]
        xc = np.repeat(x.astype(np.complex128)[:, None, :], 6, axis=1)
        uc = np.repeat(u.astype(np.complex128)[:, None, :], 6, axis=1)
        for j, col in enumerate((3, None, None, 5, 6, 7)):
            if col is None:
                uc[:, j, j - 1] += 1j * COMPLEX_STEP
            else:
                xc[:, j, col] += 1j * COMPLEX_STEP
        f = cfm_rhs(xc.reshape(n * 6, 11), uc.reshape(n * 6, 2), self.p)[:, _ROWS]
        J = np.swapaxes(f.imag.reshape(n, 6, 6) / COMPLEX_STEP, 1, 2)
        return J * self.scale[:, :, None]


def _newton(
    eq: _Equations,
    z0: np.ndarray,
    free: np.ndarray,
    rows: np.ndarray,
    tol: float = DEFAULT_TOL,
    max_iter: int = 40,
    region: AdmissibleBox | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Batched damped Newton on the residual rows ``rows`` over the unknowns ``free``
    (the other unknowns stay at their values in ``z0``). Iterates down to the rounding
    floor. Samples whose iterate leaves ``region`` (when given) are abandoned: a solution
    searched for inside a box is not chased far outside it. Returns ``z``, the max-norm
    of the solved rows and a converged mask."""
    z = np.array(z0, dtype=float)
    fcols = np.flatnonzero(free)
    polish = max(1e-4 * tol, 1e-15)
    N = z.shape[0]

    def rnorm(idx, zz):
        r = eq.take(idx).residual(zz)[:, rows]
        return r, np.max(np.abs(r), axis=1)

    all_idx = np.arange(N)
    r, norm = rnorm(all_idx, z)
    norm = np.where(np.isfinite(norm), norm, np.inf)
    stalled = np.zeros(N, dtype=bool)
    slow = np.zeros(N, dtype=int)
    for _ in range(max_iter):
        act = np.flatnonzero((norm > polish) & ~stalled)
        if act.size == 0:
            break
        sub = eq.take(act)
        J = sub.jacobian(z[act])[:, rows][:, :, fcols]
        ra = r[act]
        dz = np.zeros((act.size, len(fcols)))
        good = np.all(np.isfinite(J), axis=(1, 2)) & np.all(np.isfinite(ra), axis=1)
        gi = np.flatnonzero(good)
        try:
            dz[gi] = np.linalg.solve(J[gi], -ra[gi][..., None])[..., 0]
        except np.linalg.LinAlgError:  # a singular row: solve row by row
            for i in gi:
                dz[i] = np.linalg.lstsq(J[i], -ra[i], rcond=None)[0]
        step = np.ones(act.size)
        pending = good.copy()
        stalled[act[~good]] = True
        before = norm[act].copy()
        for _ls in range(20):
            idx = np.flatnonzero(pending)
            if idx.size == 0:
                break
            trial = z[act[idx]].copy()
            trial[:, fcols] += step[idx, None] * dz[idx]
            rt, nt = rnorm(act[idx], trial)
            ok = np.isfinite(nt) & (
                (nt < (1.0 - 1e-4 * step[idx]) * norm[act[idx]]) | (nt <= polish)
            )
            acc = idx[ok]
            z[act[acc]] = trial[ok]
            r[act[acc]] = rt[ok]
            norm[act[acc]] = nt[ok]
            pending[acc] = False
            step[idx[~ok]] *= 0.5
        stalled[act[pending]] = True
        # at the rounding floor (converged, no longer halving) or creeping (no root near:
        # four damped steps in a row): stop iterating these samples
        after = norm[act]
        stalled[act[(before <= tol) & (after > 0.5 * before)]] = True
        slow[act] = np.where(step < 0.05, slow[act] + 1, 0)
        stalled[act[slow[act] >= 4]] = True
        if region is not None:
            stalled[act[~region.inside(z[act], 0.0)]] = True
    conv = norm <= tol
    if region is not None:
        conv &= region.inside(z, 0.0)
    return z, norm, conv


def _continue_failed(eq, z, norm, conv, free, rows, tol, region=None):
    """Retry samples that did not converge from their nearest converged sample in time
    (the previous sample's solution as the initial guess), sweeping until none more
    converges."""
    for _sweep in range(len(conv)):
        failed = np.flatnonzero(~conv)
        good = np.flatnonzero(conv)
        if failed.size == 0 or good.size == 0:
            break
        pos = np.searchsorted(good, failed)
        left = good[np.clip(pos - 1, 0, good.size - 1)]
        right = good[np.clip(pos, 0, good.size - 1)]
        nearest = np.where(np.abs(failed - left) <= np.abs(right - failed), left, right)
        z0 = z[failed].copy()
        z0[:, free] = z[nearest][:, free]
        z1, n1, c1 = _newton(eq.take(failed), z0, free, rows, tol, region=region)
        if not np.any(c1):
            break
        z[failed[c1]], norm[failed[c1]], conv[failed[c1]] = z1[c1], n1[c1], True
    return z, norm, conv


# ---------------------------------------------------------------------------------------
# result objects
# ---------------------------------------------------------------------------------------


# ---------------------------------------------------------------------------------------
# the computation
# ---------------------------------------------------------------------------------------


def _initial_guess(params: ParameterSet, n: int) -> np.ndarray:
    return np.tile(np.array([0.06, 0.33, 0.14, *params.nominal.eta]), (n, 1))


def _envelope_violation(params: ParameterSet, demand: ReferenceDemand) -> np.ndarray:
    env = params.envelope
    qbar, mach = dynamic_pressure_and_mach(demand.V_d, demand.h_d, params)
    out = np.full(len(demand), "", dtype=object)
    checks = (
        ("V_d", demand.V_d, env.V, "ft/s"),
        ("h_d", demand.h_d, env.h, "ft"),
        ("gamma_d", demand.gamma_d, env.gamma, "rad"),
        ("Q = gamma_d'", demand.gamma_d_dot, env.Q, "rad/s"),
        ("qbar", qbar, env.qbar, "psf"),
        ("Mach", mach, env.mach, ""),
    )
    for name, v, rng, unit in reversed(checks):  # the first violated check wins
        bad = (v < rng.lower) | (v > rng.upper)
        for k in np.flatnonzero(bad):
            out[k] = (
                f"the reference leaves Table 1: {name} = {v[k]:.6g} {unit} outside "
                f"[{rng.lower:g}, {rng.upper:g}]"
            ).replace("  ", " ")
    return out


def _ends(eq: _Equations, z_start: np.ndarray, box: AdmissibleBox, tol: float):
    """The admissible ends of the balance family at every sample: one unknown of
    (alpha, phi, delta_e) at one of its bounds, the other five solve the five balance
    rows. Returns ``(V' of each end (N, 6), z of each end (N, 6, 6), admissible (N, 6),
    residual (N, 6))``; ends are ordered (alpha lo, alpha hi, phi lo, phi hi, de lo, de hi)."""
    N = z_start.shape[0]
    Vdot = np.full((N, 6), np.nan)
    Z = np.full((N, 6, 6), np.nan)
    adm = np.zeros((N, 6), dtype=bool)
    res = np.full((N, 6), np.inf)
    j = 0
    for var in (0, 1, 2):
        for bound in (box.lower[var], box.upper[var]):
            free = np.ones(6, dtype=bool)
            free[var] = False
            z0 = np.clip(z_start, box.lower, box.upper)
            z0[:, var] = bound
            region = box.widened(1.0)
            z, norm, conv = _newton(eq, z0, free, _BALANCE, tol, region=region)
            z, norm, conv = _continue_failed(eq, z, norm, conv, free, _BALANCE, tol, region)
            ok = conv & box.inside(z)
            Vdot[:, j] = eq.rates(z)[:, 0]
            Z[:, j] = z
            adm[:, j] = ok
            res[:, j] = norm
            j += 1
    return Vdot, Z, adm, res


def _slsqp_extreme(eq1: _Equations, z0: np.ndarray, box: AdmissibleBox, sign: float):
    """Maximise (sign = +1) or minimise (-1) V' on the balance family within the box by
    SLSQP from ``z0`` (one sample). Returns ``(z, V', constraint residual, success,
    message)``; the residual is recomputed from the CFM, not taken from the solver."""
    g = eq1.p[pv.G]

    def fobj(z):
        return -sign * eq1.rates(z[None, :])[0, 0] / g

    def gobj(z):
        return -sign * eq1.jacobian(z[None, :])[0, 0, :] * (1.0 / g) / eq1.scale[0, 0]

    def fcon(z):
        return eq1.residual(z[None, :])[0, _BALANCE]

    def gcon(z):
        return eq1.jacobian(z[None, :])[0][_BALANCE]

    bounds = [
        (None if not np.isfinite(a) else a, None if not np.isfinite(b) else b)
        for a, b in zip(box.lower, box.upper, strict=True)
    ]
    res = minimize(
        fobj,
        z0,
        jac=gobj,
        method="SLSQP",
        bounds=bounds,
        constraints=[{"type": "eq", "fun": fcon, "jac": gcon}],
        options={"ftol": 1e-14, "maxiter": 200},
    )
    z = np.clip(res.x, box.lower, box.upper)
    resid = float(np.max(np.abs(fcon(z))))
    return z, float(eq1.rates(z[None, :])[0, 0]), resid, bool(res.success), str(res.message)


def _end_slope(eq: _Equations, z: np.ndarray, var: np.ndarray, at_upper: np.ndarray):
    """Rate of change of V' [ft/s^2 per unit step] when leaving an end of the balance
    family into the box (the first-order optimality check of an end).

    At an end, unknown ``var`` sits at a bound and the five balance rows hold; the family's
    tangent is the null vector of their 5 x 6 Jacobian, oriented so that ``var`` moves
    into the box. Returns ``(slope, tangent component of var)``; at a maximum the slope is
    <= 0, at a minimum >= 0 (a tangent component near 0 means the family touches the bound
    tangentially and the check is inconclusive)."""
    J = eq.jacobian(z)
    _, _, vh = np.linalg.svd(J[:, _BALANCE, :])
    d = vh[:, -1, :]
    comp = d[np.arange(len(var)), var]
    d = d * np.where(at_upper, -np.sign(comp), np.sign(comp))[:, None]
    grad = J[:, 0, :] / eq.scale[:, 0:1]
    return np.einsum("ij,ij->i", grad, d), np.abs(comp)


def _alpha_hold(eq: _Equations, z: np.ndarray, box: AdmissibleBox, tol: float):
    """The range of alpha [rad] the elevator can hold in pitch at the phi of ``z``:
    the roots of Q' = 0 (eta'' = 0) with delta_e at its two limits, on the branch of
    ``z`` (same sign of dQ'/dalpha; C_M is quadratic in alpha, the other root is not a
    trim the vehicle can reach). Returns ``(lower, upper)``, nan where not solved."""
    n = z.shape[0]
    J = eq.jacobian(z)
    s_alpha = np.sign(J[:, 2, 0])
    s_de = np.sign(J[:, 2, 2])
    free = np.array([True, False, False, True, True, True])
    roots = np.full((n, 2), np.nan)
    for j, bound in enumerate((box.lower[2], box.upper[2])):
        z0 = z.copy()
        z0[:, 2] = bound
        zz, _, conv = _newton(eq, z0, free, _PITCH_MODAL, tol, region=box.widened(1.0))
        same = np.sign(eq.jacobian(zz)[:, 2, 0]) == s_alpha
        ok = conv & same
        roots[ok, j] = zz[ok, 0]
    # alpha grows with delta_e when -s_de / s_alpha > 0
    grows = s_de * s_alpha < 0
    upper = np.where(grows, roots[:, 1], roots[:, 0])
    lower = np.where(grows, roots[:, 0], roots[:, 1])
    return lower, upper


def elevator_alpha_authority(
    V: np.ndarray,
    h: np.ndarray,
    gamma: np.ndarray,
    phi: np.ndarray,
    plant: ParameterSet,
    *,
    alpha_guess: np.ndarray | None = None,
    eta_guess: np.ndarray | None = None,
    tol: float = DEFAULT_TOL,
) -> tuple[np.ndarray, np.ndarray]:
    """The range of angle of attack [rad] the elevator can hold in pitch (Q = 0, Q' = 0,
    eta at its quasi-static deflection, delta_e at either limit of the admissible box) at
    given flight conditions and fuel ratio: the "elevator authority limit on alpha"
    against the thrust moment z_T T (paper (7), SPEC 3.2).

    Parameters
    ----------
    V, h, gamma, phi : array_like, shape (N,)
        Speed [ft/s], altitude [ft], flight-path angle [rad], applied fuel ratio [-].
    plant : ParameterSet
        The plant.
    alpha_guess, eta_guess : array_like, optional
        Starting branch (default: the nominal trim's values); the roots on the branch of
        the starting point are returned (C_M is quadratic in alpha).
    tol : float
        Tolerance of the scaled residual.

    Returns
    -------
    (lower, upper) : tuple of ndarray
        nan where no root was found on the branch.
    """
    V, h, gamma, phi = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (V, h, gamma, phi))
    n = len(V)
    zero = np.zeros(n)
    demand = ReferenceDemand(
        zero.copy(), V, zero.copy(), h, V * np.sin(gamma), np.full(n, np.nan), gamma, zero.copy()
    )
    eq = _Equations(demand, pv.pack_parameters(plant))
    z = _initial_guess(plant, n)
    if alpha_guess is not None:
        z[:, 0] = np.asarray(alpha_guess, dtype=float)
    if eta_guess is not None:
        z[:, 3:6] = np.asarray(eta_guess, dtype=float)
    z[:, 1] = phi
    return _alpha_hold(eq, z, AdmissibleBox.of(plant), tol)
