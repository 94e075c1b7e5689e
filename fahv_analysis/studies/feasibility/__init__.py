"""Feasibility along a reference: can *any* controller fly it? (SPEC 7.7)

For a scenario's reference and a plant (nominal, case I, case II, any uncertainty sample)
this module decides, at every sample time ``t``, whether admissible inputs and attitude
exist that realise the reference's rigid-body demands -- the "trim along the reference":
find the angle of attack alpha [rad], the fuel equivalence ratio phi [-], the elevator
deflection delta_e [rad] and the flexible displacements eta [-] such that, at

    V = V_d(t),  h = h_d(t),  gamma = gamma_d(t) = asin(h_d'/V_d),  Q = gamma_d'(t),
    eta' = 0,

the CFM (paper (1)-(6), SPEC 3.1) gives

    V' = V_d'(t),  gamma' = gamma_d'(t),  Q' = 0,  eta_i'' = 0  (i = 1..3),

with alpha, phi, delta_e (and delta_c = k_ec0 delta_e) inside Tables 1 and 3. With
``Q = gamma_d'`` and ``gamma' = gamma_d'`` the kinematics (4) give alpha' = 0; ``Q' = 0``
neglects gamma_d'' (first order, as SPEC 7.7 states); the flexible modes sit at their
quasi-static deflection (eta' = eta'' = 0), and

    gamma_d' = (h_d'' V_d - h_d' V_d') / (V_d^2 cos gamma_d).

The reference values come from the reference blocks' own kernels
(:func:`~fahv_analysis.system.blocks.references.prefilter_rates`, integrated from the closed
loop's initial reference state, and
:func:`~fahv_analysis.system.blocks.references.constant_qbar_speed`), not from a hand-derived
formula.

Where the trim along the reference has no admissible solution, the smallest deficit is
computed: on the one-parameter family of points that meet the demanded gamma, gamma',
the pitch balance and the modal balance within the limits, the largest achievable V'
(``a_max``, and the smallest, ``a_min``). The family's ends are where a limit becomes
active; every end is solved exactly (batched Newton with one unknown at its bound) and
the best admissible end is checked as a local optimum of the bounded problem

    maximise V'(z)  s.t.  gamma'(z) = gamma_d', Q'(z) = 0, eta''(z) = 0,  z in the box

by :func:`scipy.optimize.minimize` (SLSQP, bounds and equality constraints), started from
it; a better point found by SLSQP replaces it and the sample records both (never a silent
near-miss). When no point of the box meets the gamma'/pitch/modal balance, a bounded
least-squares problem (:func:`scipy.optimize.least_squares`) gives the smallest residual
and the sample is ``no_balance``; the angle of attack the elevator can hold at that phi
(Q' = 0 with delta_e at either limit) is reported with it.

Residuals are scaled as in :mod:`fahv_analysis.trim`:
``r = [V'/g, gamma' V/g, Q' I_yy/(qbar S cbar), eta_i''/omega_i^2]``.

Sample statuses (:data:`STATUSES`):

``feasible``
    the trim along the reference exists within the limits;
``acceleration_deficit``
    V_d' > a_max: phi_max (with the attitude that holds gamma_d') cannot accelerate the
    vehicle as fast as the reference asks; ``deficit = V_d' - a_max > 0`` [ft/s^2];
``deceleration_deficit``
    V_d' < a_min: the vehicle cannot slow down as fast as asked; ``deficit < 0``;
``no_balance``
    no admissible (alpha, phi, delta_e) meets the demanded gamma' and the pitch balance;
``outside_table1``
    the reference itself (V_d, h_d, gamma_d, Q = gamma_d', qbar, Mach) leaves Table 1;
``not_solved``
    the solvers did not settle the question at this sample (the reason says why); a run
    with such a sample gets no verdict either way.

Verdict (SPEC 7.7): a reference x plant is "flyable by some controller within tolerance"
when the pitch balance exists at every t and the deficits integrate to a velocity error
below ``velocity_tolerance``. The velocity error is the lag of the best controller that
tracks exactly where it can and holds the limiting input while it cannot:

    e(t_{k+1}) = max(0, e(t_k) + integral over [t_k, t_{k+1}] of (V_d' - a_max) dt)

(and the same with ``a_min - V_d'`` for a lead), with ``a_max`` evaluated along the
reference rather than along the lagging trajectory (first order). Its peak is the number
compared with the tolerance; the time at which it returns to 0 is the earliest time any
controller can leave the saturated input. Thrust grows with qbar, so a lagging vehicle
accelerates less than a_max along V_d: this lag is a *lower bound* of any controller's
(a "not flyable" verdict stands; a small lag is optimistic). The lag of the best
controller that tracks h_d at its own speed, and where that controller gets stuck, is
:func:`fahv_analysis.studies.feasibility_study.best_controller`.

The study is split by stage: :mod:`~fahv_analysis.studies.feasibility.demand` (the demands
along the reference), :mod:`~fahv_analysis.studies.feasibility.equations` (the pointwise
trim and deficit), :mod:`~fahv_analysis.studies.feasibility.verdicts` (the result and its
verdict), :mod:`~fahv_analysis.studies.feasibility.along_reference` (the whole reference);
everything public is importable from here.
"""

from fahv_analysis.studies.feasibility.along_reference import (
    reference_feasibility,
    scenario_feasibility,
)
from fahv_analysis.studies.feasibility.demand import (
    ReferenceDemand,
    demand_from_reference,
    point_demand,
    scenario_reference,
)
from fahv_analysis.studies.feasibility.equations import (
    DEFAULT_TOL,
    UNKNOWN_NAMES,
    AdmissibleBox,
    elevator_alpha_authority,
)
from fahv_analysis.studies.feasibility.equations import _Equations as _Equations
from fahv_analysis.studies.feasibility.equations import _slsqp_extreme as _slsqp_extreme
from fahv_analysis.studies.feasibility.verdicts import (
    DEFAULT_VELOCITY_TOLERANCE,
    STATUSES,
    FeasibilityResult,
    FeasibilityVerdict,
)

__all__ = [
    "DEFAULT_TOL",
    "DEFAULT_VELOCITY_TOLERANCE",
    "STATUSES",
    "UNKNOWN_NAMES",
    "AdmissibleBox",
    "FeasibilityResult",
    "FeasibilityVerdict",
    "ReferenceDemand",
    "demand_from_reference",
    "elevator_alpha_authority",
    "point_demand",
    "reference_feasibility",
    "scenario_feasibility",
    "scenario_reference",
]
