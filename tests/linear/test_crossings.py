"""Crossings of the classical margins are never dropped and never invented (issue 12,
section 2): crossings planted exactly on grid points, sampled and exact responses that
disagree, repeated integrators, and poles on the imaginary axis counted with a tolerance.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fahv_analysis.linear import margins as margins_module
from fahv_analysis.linear.axis_poles import axis_poles, classify_poles
from fahv_analysis.linear.frequency_grid import (
    StateSpaceData,
    automatic_frequency_grid,
    frequency_response,
    integrator_band,
)
from fahv_analysis.linear.margins import _crossings, classical_margins, closed_loop_poles

s = control.tf("s")
SQRT3 = math.sqrt(3.0)


def _loop(sys, how: str = "ss") -> StateSpaceData:
    q = control.ss(sys) if how == "ss" else control.tf2ss(sys)
    return StateSpaceData(q.A, q.B, q.C, q.D)


def _auto(L: StateSpaceData):
    return automatic_frequency_grid({"L": L}, closed_loop_poles(L))


# ---------------------------------------------------------------------------------------
# crossings planted exactly on grid points
# ---------------------------------------------------------------------------------------

#: L = 1/(s^3 + 2 s^2 + 3 s + 4): Im L(j w) = 0 at w = sqrt(3) where L = -1/2
CUBIC = _loop(control.tf([1], [1, 2, 3, 4]))
#: L = 2 sqrt(2)/(s + 1)^3: |L(j 1)| = 1 with arg L = -135 deg (PM = 45 deg)
LAG3 = _loop(control.tf([2.0 * math.sqrt(2.0)], [1, 3, 3, 1]))

PHASE_GRIDS = {
    "automatic": None,
    "middle": np.array([0.5, SQRT3, 3.0]),
    "first": np.array([SQRT3, 2.0, 3.0]),
    "last": np.array([0.5, 1.0, SQRT3]),
    "dense": np.unique(np.concatenate([np.logspace(-2, 2, 2000), [SQRT3]])),
}
GAIN_GRIDS = {
    "automatic": None,
    "middle": np.array([0.5, 1.0, 2.0]),
    "first": np.array([1.0, 2.0, 3.0]),
    "last": np.array([0.25, 0.5, 1.0]),
    "dense": np.unique(np.concatenate([np.logspace(-2, 2, 2000), [1.0]])),
}


@pytest.mark.parametrize("where", PHASE_GRIDS)
def test_phase_crossover_planted_on_a_grid_point(where):
    grid = PHASE_GRIDS[where]
    if grid is None:
        grid = _auto(CUBIC).omega
        assert np.any(np.abs(grid / SQRT3 - 1.0) < 1e-14)  # the candidate is a grid point
    cm = classical_margins(CUBIC, grid)
    assert cm.ok
    assert cm.phase_crossovers == pytest.approx((SQRT3,), rel=1e-12)
    assert cm.gain_increase == pytest.approx(2.0, rel=1e-12)
    assert cm.gain_increase_frequency == pytest.approx(SQRT3, rel=1e-12)


@pytest.mark.parametrize("where", GAIN_GRIDS)
def test_gain_crossover_planted_on_a_grid_point(where):
    grid = GAIN_GRIDS[where]
    if grid is None:
        grid = _auto(LAG3).omega
        assert np.any(np.abs(grid - 1.0) < 1e-14)
    cm = classical_margins(LAG3, grid)
    assert cm.ok
    assert cm.gain_crossovers == pytest.approx((1.0,), rel=1e-12)
    assert cm.phase_margin == pytest.approx(45.0, rel=1e-11)
    assert cm.delay_margin == pytest.approx(math.pi / 4.0, rel=1e-11)
    assert cm.gain_increase == pytest.approx(8.0 / (2.0 * math.sqrt(2.0)), rel=1e-12)


def _perturbed_response(targets: dict[float, complex]):
    """A ``frequency_response`` whose sampled values at the ``targets`` frequencies are
    multiplied by the given factors (the sampled and the exact response disagree there
    by more than the crossing tolerance)."""
    original = margins_module.frequency_response

    def fake(sys, omega, **kw):
        H = original(sys, omega, **kw)
        for w0, factor in targets.items():
            H[np.asarray(omega) == w0] *= factor
        return H

    return fake


@pytest.mark.parametrize("rel", [1e-9, -1e-9, 1e-6, -1e-6])
@pytest.mark.parametrize("offset", [0.0, 1e-6, -1e-6])
def test_sampled_and_exact_disagree_at_a_phase_crossover(monkeypatch, rel, offset):
    """The issue's failure: at the crossing inserted as a grid point (and at its
    neighbours) the sampled response has the wrong sign of Im L. The exact response
    decides; the crossing is found, once."""
    w0 = float(SQRT3 * (1.0 + offset))
    grid = np.array([0.5, float(SQRT3 * (1 - 1e-6)), SQRT3, float(SQRT3 * (1 + 1e-6)), 3.0])
    assert w0 in grid
    monkeypatch.setattr(
        margins_module, "frequency_response", _perturbed_response({w0: np.exp(1j * rel)})
    )
    cm = classical_margins(CUBIC, grid)
    assert cm.phase_crossovers == pytest.approx((SQRT3,), rel=1e-12)
    assert cm.gain_increase == pytest.approx(2.0, rel=1e-12)


@pytest.mark.parametrize("rel", [1e-9, -1e-9, 1e-6, -1e-6])
def test_sampled_and_exact_disagree_at_a_gain_crossover(monkeypatch, rel):
    monkeypatch.setattr(margins_module, "frequency_response", _perturbed_response({1.0: 1 + rel}))
    cm = classical_margins(LAG3, np.array([0.5, 1.0 - 1e-6, 1.0, 1.0 + 1e-6, 2.0]))
    assert cm.gain_crossovers == pytest.approx((1.0,), rel=1e-12)
    assert cm.phase_margin == pytest.approx(45.0, rel=1e-11)


def test_noisy_samples_give_the_exact_crossings(monkeypatch):
    """Relative noise of 1e-8 (100 times the crossing tolerance) on every sample: the
    crossings come from the exact response, none is added or lost."""
    rng = np.random.default_rng(3)
    original = margins_module.frequency_response

    def noisy(sys, omega, **kw):
        H = original(sys, omega, **kw)
        return H * (1.0 + 1e-8 * (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)))

    L = _loop((s + 0.1) * (s + 0.1) / s**3 / (s + 1))  # type 3, asymptotically real at inf
    ref = classical_margins(L, np.logspace(-2, 5, 20001))
    monkeypatch.setattr(margins_module, "frequency_response", noisy)
    cm = classical_margins(L, np.logspace(-2, 5, 20001))
    assert cm.phase_crossovers == pytest.approx(ref.phase_crossovers, rel=1e-12)
    assert cm.gain_crossovers == pytest.approx(ref.gain_crossovers, rel=1e-12)
    assert len(cm.phase_crossovers) == 1 and len(cm.gain_crossovers) == 1


def test_crossing_helper_cases():
    w = np.array([0.5, 1.0, 1.5])
    # sampled sign at 1.0 wrong (beyond the tolerance): the exact values move the sign
    # change to [1.0, 1.5], where the root is
    out = _crossings(lambda x: x - 1.0 - 2e-9, w, np.array([-0.5, 1e-9, 0.5]), 1e-10)
    assert [(c.how, round(c.frequency, 12)) for c in out] == [("bracketed", 1.000000002)]
    # a run at rounding level at the first grid point: a crossing at the edge
    out = _crossings(lambda x: x - 0.5, w, np.array([0.0, 0.5, 1.0]), 1e-10)
    assert [(c.how, c.frequency) for c in out] == [("edge", 0.5)]
    # a touch: the same sign on both sides of a zero
    out = _crossings(lambda x: (x - 1.0) ** 2, w, np.array([0.25, 0.0, 0.25]), 1e-10)
    assert [(c.how, c.frequency) for c in out] == [("touch", 1.0)]
    # a sample at exactly 0.0 whose exact value is not at rounding level: no crossing
    out = _crossings(lambda x: 1e-3 + 0 * x, w, np.array([1e-3, 0.0, 1e-3]), 1e-10)
    assert out == []
    # a non-finite sample is evaluated exactly (finite here: the crossing is found) ...
    out = _crossings(lambda x: x - 1.0, w, np.array([-0.5, np.inf, 0.5]), 1e-10)
    assert [(c.how, c.frequency) for c in out] == [("bracketed", 1.0)]
    # ... and a pole on the axis (non-finite exactly too) breaks the search there
    out = _crossings(
        lambda x: 1.0 / (x - 1.0) if x != 1.0 else np.inf, w, np.array([-2.0, np.inf, 2.0]), 1e-10
    )
    assert out == []


def test_a_touch_is_reported_with_a_note():
    """L = 10 (s^2 + 0.2 s + 1)/(s + 1)^2: |L(j w)| >= 1 with equality only at w = 1, where
    L = +1 (a touch of the unit circle from outside: PM = 180 deg there)."""
    L = _loop(10.0 * control.tf([1, 0.2, 1], [1, 2, 1]))
    for grid in (_auto(L).omega, np.logspace(-2, 2, 4001)):
        cm = classical_margins(L, grid)
        assert cm.ok
        assert cm.gain_crossovers == pytest.approx((1.0,), abs=1e-5)
        assert abs(cm.phase_margin) == pytest.approx(180.0, abs=1e-3)
        assert any("touch" in n for n in cm.notes) and "touch" in cm.reason


# ---------------------------------------------------------------------------------------
# repeated integrators: no spurious crossings near 0 rad/s or along the real axis
# ---------------------------------------------------------------------------------------

TYPE_LOOPS = {
    # (loop, expected phase crossovers [rad/s], gain crossover [rad/s], integrators)
    "type1": ((s + 0.1) / s / (s + 1), (), 0.3162, 1),
    "type2": ((s + 0.1) / s**2 / (s + 1), (), 0.7907, 2),
    "type3": ((s + 0.1) * (s + 0.1) / s**3 / (s + 1), (0.1118,), 0.7951, 3),
    "type2-lag": (5.0 * (s + 0.5) / s**2 / (s + 5) / (s + 10), (6.5192,), None, 2),
}
DENSE_GRIDS = {
    "automatic": None,
    "dense": np.logspace(-8, 5, 26001),
    "dense-from-0": np.concatenate([[0.0], np.logspace(-10, 6, 16001)]),
}


@pytest.mark.parametrize("how", ["ss", "tf2ss"])
@pytest.mark.parametrize("grid_name", DENSE_GRIDS)
@pytest.mark.parametrize("name", TYPE_LOOPS)
def test_repeated_integrators_give_no_spurious_crossings(name, grid_name, how):
    sys, pc, wgc, k = TYPE_LOOPS[name]
    L = _loop(sys, how)
    grid = DENSE_GRIDS[grid_name]
    cm = classical_margins(L, _auto(L) if grid is None else grid)
    assert cm.integrators == k and cm.open_loop_unstable_poles == 0
    assert cm.ok and cm.winding_consistent is True
    # python-control's polynomial method: every real-axis crossing and unit-gain crossing
    gm, pm, _, wpc, wc, _ = control.stability_margins(sys, returnall=True)
    wpc = [x for x, g in zip(wpc, gm, strict=True) if x > 0 and np.isfinite(g)]
    assert cm.phase_crossovers == pytest.approx(tuple(sorted(wpc)), rel=1e-9)
    assert cm.phase_crossovers == pytest.approx(pc, abs=1e-4)
    assert cm.gain_crossovers == pytest.approx(tuple(sorted(wc)), rel=1e-9)
    if wgc is not None:
        assert cm.phase_margin_frequency == pytest.approx(wgc, abs=1e-4)
    # no critical gain of a pseudo-crossing near 0 rad/s (|L| -> inf there)
    assert all(g > 1e-6 for g in cm.critical_gains)
    if cm.gain_reduction > 0:
        assert cm.gain_reduction_frequency > 1e-3


def test_im_l_exactly_zero_on_a_dense_grid_is_no_phase_crossover(monkeypatch):
    """Samples of a type-3 loop whose Im L rounds to exactly 0.0 (emulated: wherever the
    true |Im L|/|L| < 1e-3, i.e. along the high-frequency asymptote L ~ -1/w^2): no
    phase crossover there, only the genuine one at 0.1118 rad/s."""
    original = margins_module.frequency_response

    def rounded(sys, omega, **kw):
        H = original(sys, omega, **kw)
        small = np.abs(H.imag) < 1e-3 * np.abs(H)
        return np.where(small, H.real + 0j, H)

    L = _loop((s + 0.1) * (s + 0.1) / s**3 / (s + 1))
    w = np.logspace(-2, 6, 40001)
    monkeypatch.setattr(margins_module, "frequency_response", rounded)
    cm = classical_margins(L, w)
    assert cm.phase_crossovers == pytest.approx((math.sqrt(0.0125),), rel=1e-9)
    assert cm.gain_reduction == pytest.approx(0.0625, rel=1e-9)
    assert math.isinf(cm.gain_increase)


def test_modal_evaluation_falls_back_where_its_terms_cancel():
    """The triple pole of a type-3 loop is split by rounding into three eigenvalues of
    modulus 2e-6: the modal sum cancels (terms ~1e11 times the result at 1e4 rad/s) and
    the evaluation must not use it there."""
    sys = (s + 0.1) * (s + 0.1) / s**3 / (s + 1)
    L = _loop(sys).balanced()
    w = np.logspace(0, 5, 11)
    exact = np.array([complex(sys(1j * x)) for x in w])
    np.testing.assert_allclose(frequency_response(L, w)[:, 0, 0], exact, rtol=1e-12)


def test_integrator_band():
    L = _loop((s + 0.1) / s**2 / (s + 1))
    assert integrator_band(L) == pytest.approx(1e-3, rel=1e-9)  # 0.01 x the zero at 0.1
    assert integrator_band(CUBIC) == 0.0  # no pole at the origin
    cm = classical_margins(L, np.logspace(-6, 2, 801))
    assert "not searched" in cm.reason and cm.ok


# ---------------------------------------------------------------------------------------
# poles on the imaginary axis: counted with a stated tolerance
# ---------------------------------------------------------------------------------------


@given(sign=st.sampled_from([-1.0, 1.0]), size=st.floats(0.0, 1e-12))
def test_a_zero_pole_rounded_to_either_side_is_at_the_origin(sign, size):
    poles = np.array([sign * size, 1.63, -0.04 + 0.039j, -0.04 - 0.039j, -20.0, -300.0])
    ap = classify_poles(poles, scale=132.0, n_states=14)
    assert ap.unstable == 1 and ap.origin == 1 and ap.imaginary_axis == 0


@pytest.mark.parametrize("k", [1, 2, 3, 4])
@pytest.mark.parametrize("how", ["ss", "tf2ss"])
def test_repeated_poles_at_the_origin_are_counted(k, how):
    L = _loop((s + 1) ** 2 / (s**k * (s + 2) ** 2), how)
    ap = axis_poles(L)
    assert ap.origin == k and ap.unstable == 0 and ap.imaginary_axis == 0
    assert ap.origin_radius <= np.linalg.norm(L.balanced().A, 1) * 1e-3


def test_slow_genuine_poles_are_not_integrators():
    # example21 of python-control's margin tests: poles 5e-4 (unstable), -1e-4, -0.01
    L = _loop(
        0.002
        * (s + 0.02)
        * (s + 0.05)
        * (s + 5)
        * (s + 10)
        / ((s - 0.0005) * (s + 0.0001) * (s + 0.01) * (s + 0.2) * (s + 1) * (s + 100) ** 2)
    )
    ap = axis_poles(L)
    assert ap.origin == 0 and ap.unstable == 1 and ap.imaginary_axis == 0


def test_undamped_poles_are_on_the_axis():
    ap = axis_poles(_loop(control.tf([1], [1, 0, 100])))
    assert ap.imaginary_axis == 2 and ap.origin == 0 and ap.unstable == 0


@pytest.mark.parametrize(
    ("k", "increase", "crossovers"), [(-0.5, 2.0, (0.0, math.inf)), (0.5, math.inf, ())]
)
def test_static_loops(k, increase, crossovers):
    L = StateSpaceData(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[k]]))
    cm = classical_margins(L, np.array([0.0, 1.0]))
    assert cm.ok and cm.gain_increase == increase and cm.phase_crossovers == crossovers
    assert math.isinf(cm.phase_margin)


def test_static_unit_loop_has_a_phase_margin_of_180_deg():
    # L = 1: |L| = 1 at every frequency, a phase change of 180 deg gives L = -1
    L = StateSpaceData(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[1.0]]))
    cm = classical_margins(L, np.array([0.0, 1.0]))
    assert cm.phase_margin == 180.0 and cm.delay_margin == 0.0 and cm.notes
