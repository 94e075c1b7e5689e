"""RobustAndOptimalControl.jl's disk-margin tests, ported: every continuous-time case, its
expected values as written there and its tolerances.

Source: repository ``JuliaControl/RobustAndOptimalControl.jl``, file
``test/test_diskmargin.jl`` (read at commit 07b54c87196b6f60cf761703b6bde26ab5b53a7e).

Conventions (mapped): Julia's loops are in negative feedback, as ours. ``diskmargin(L,
sigma)`` gives the disk ``alpha`` (``dm.α``) of skew ``sigma`` (0 here, our ``skew``), the
critical frequency ``ω0`` (our ``frequency``), the gain interval ``[γmin, γmax]`` (our
``gain_low``, ``gain_high``) and the phase margin ``ϕm`` in degrees (our ``phase``).
``diskmargin(L, sigma, w)`` evaluates the disk at the single frequency ``w``: ours is the
per-frequency curve ``per_frequency`` (``1/mu``) at that grid point, with
:func:`disk_equivalents`. For ``alpha > 2`` (skew 0) the disk contains every gain above
``γmin`` and, beyond infinity, the negative gains: Julia then reports ``γmax < γmin``
(``γmax = (2 + α)/(2 - α) < 0``), ours ``gain_high = inf``. ``loop_diskmargin(L)``: the
loop-at-a-time margins, channel ``i`` open and the others closed (our
:func:`~fahv_analysis.linear.loops.loop_at_a_time`, Julia's ``broken_feedback``).
``diskmargin(K*P)`` of a MIMO loop: simultaneous independent perturbations of every
channel (our multiloop :func:`disk_margin`, the mu upper bound). ``sim_diskmargin(P, K)``:
simultaneous perturbations at the plant inputs and outputs at once; here the loop is
broken at both points, ``L2 = [[0, K], [-P, 0]]`` from ``(e_u, e_y)`` to ``(K e_y, -P e_u)``
(closing ``e = -L2 e`` gives ``u = -K y``, ``y = P u``), a 4 x 4 multiloop disk margin.

Grids: Julia's own grid where its test has one (``w = 2π .* exp10.(LinRange(-2, 2, 300))``
before the MIMO cases), and the automatic grid.

The mu tests of the same file (``structured_singular_value(freqresp(L3, w))``) are matrix
tests of a *discrete-time* system's frequency response: ported as tests of
:func:`mu_upper_bound` on those matrices (``z = exp(j w Ts)``), with Julia's tolerances.

Not ported: the discrete-time margins of ``L3`` (``loop_diskmargin(L3, 0, 4.05)`` with
``Ts = 0.01``; our disk margins are continuous-time), the ``Particles`` (uncertain) runs,
the loop-scaling test (``glover_mcfarlane``, ``loop_scale``, ``hinfnorm2``: no margin),
the passivity tests (``ispassive``, ``passivity_index``: not in this package), the property
aliases (``dm.alpha == dm.α``, ``propertynames``) and the plots.
"""

from __future__ import annotations

import functools
import math

import control
import numpy as np
import pytest

from fahv_analysis.linear.frequency_grid import StateSpaceData, automatic_frequency_grid
from fahv_analysis.linear.loops import loop_at_a_time
from fahv_analysis.linear.margins import (
    closed_loop_poles,
    disk_equivalents,
    disk_margin,
    mu_upper_bound,
)

GRIDS = ("automatic", "julia")
#: ``w = 2π .* exp10.(LinRange(-2, 2, 300))``
JULIA_W = 2.0 * np.pi * 10.0 ** np.linspace(-2.0, 2.0, 300)

s = control.tf("s")


def _loop(sys) -> StateSpaceData:
    q = control.ss(sys)
    return StateSpaceData(q.A, q.B, q.C, q.D)


def _grid(L: StateSpaceData, grid: str):
    if grid == "julia":
        return JULIA_W
    return automatic_frequency_grid({"L": L}, closed_loop_poles(L))


# ---------------------------------------------------------------------------------------
# "Example from the diskmargin paper": L = 25/(s^3 + 10 s^2 + 10 s + 10), atol 0.02
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("grid", GRIDS)
@pytest.mark.parametrize(
    ("key", "expected"), [("ω0", 1.94), ("γmin", 0.63), ("γmax", 1.59), ("α", 0.46)]
)
def test_diskmargin_paper_example(grid, key, expected):
    L = _loop(control.tf(25, [1, 10, 10, 10]))
    dm = disk_margin(L, _grid(L, grid), skew=0.0)
    assert dm.ok
    actual = {"ω0": dm.frequency, "γmin": dm.gain_low, "γmax": dm.gain_high, "α": dm.alpha}[key]
    assert abs(actual - expected) <= 0.02


# ---------------------------------------------------------------------------------------
# "αmax > 2": L = 6.25 (s + 3)(s + 5)/(s (s + 1)^2 (s^2 + 0.18 s + 100)) at w = 200
# ---------------------------------------------------------------------------------------


def _alpha_above_two():
    L = _loop(6.25 * (s + 3) * (s + 5) / (s * (s + 1) ** 2 * (s**2 + 0.18 * s + 100)))
    grid = np.array([100.0, 200.0, 300.0])
    dm = disk_margin(L, grid, skew=0.0)
    alpha = float(dm.per_frequency[1])  # the disk at w = 200 rad/s alone
    return alpha, disk_equivalents(alpha, 0.0)


def test_alpha_above_two_gain_interval_wraps():
    alpha, (low, high, _) = _alpha_above_two()
    assert alpha > 2.0
    # Julia: dm.γmax < dm.γmin (the interval wraps through infinity); ours: gain_high inf
    assert math.isinf(high) and high > low


def test_alpha_above_two_gain_low():
    _, (low, _, _) = _alpha_above_two()
    assert abs(low - 0.0) <= 1e-6  # dm.γmin ≈ 0 atol = 1e-6


def test_alpha_above_two_phase():
    _, (_, _, phase) = _alpha_above_two()
    assert abs(phase - 90.0) <= 1e-4  # dm.ϕm ≈ 90 atol = 1e-4


# ---------------------------------------------------------------------------------------
# "Loop at a time": P = ss([0 a; -a 0], I(2), [1 a; -a 1], 0), K = I, a = 10
# ---------------------------------------------------------------------------------------


def _plant(a: float = 10.0):
    P = control.ss([[0.0, a], [-a, 0.0]], np.eye(2), [[1.0, a], [-a, 1.0]], np.zeros((2, 2)))
    K = control.ss([], [], [], np.eye(2))
    return P, K


#: Julia's ``≈`` without a tolerance: rtol = sqrt(eps)
RTOL_DEFAULT = math.sqrt(np.finfo(float).eps)


@pytest.mark.parametrize("where", ("input", "output"))
def test_broken_feedback_is_an_integrator(where):
    # tf(minreal(broken_feedback(Li, 1))) ≈ tf(1, [1, 0]) (and Lo)
    P, K = _plant()
    L = _loop(K * P if where == "input" else P * K)
    L1 = loop_at_a_time(L, 0)
    w = np.logspace(-3, 3, 61)
    np.testing.assert_allclose(
        L1.balanced().response(w)[:, 0, 0], 1.0 / (1j * w), rtol=RTOL_DEFAULT
    )


@functools.cache
def _loop_diskmargin(grid: str):
    P, K = _plant()
    L1 = loop_at_a_time(_loop(K * P), 0)
    return disk_margin(L1, _grid(L1, grid), skew=0.0)


@pytest.mark.parametrize("grid", GRIDS)
def test_loop_diskmargin_alpha(grid):
    dm = _loop_diskmargin(grid)
    assert dm.alpha == pytest.approx(2.0, rel=RTOL_DEFAULT)  # dm.α ≈ 2


@pytest.mark.parametrize("grid", GRIDS)
def test_loop_diskmargin_gain(grid):
    assert _loop_diskmargin(grid).gain_high > 1e10  # dm.γmax > 1e10


@pytest.mark.parametrize("grid", GRIDS)
def test_loop_diskmargin_phase(grid):
    assert _loop_diskmargin(grid).phase == pytest.approx(90.0, rel=RTOL_DEFAULT)  # dm.ϕm ≈ 90


# ---------------------------------------------------------------------------------------
# "MIMO": simultaneous margins of the same plant, atol 0.002
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("grid", GRIDS)
def test_diskmargin_mimo_at_the_input(grid):
    P, K = _plant()
    L = _loop(K * P)
    dm = disk_margin(L, _grid(L, grid), skew=0.0)
    assert abs(dm.alpha - 0.0998) <= 0.002  # diskmargin(K*P).α ≈ 0.0998 (from DM paper)


def _input_output_loop() -> StateSpaceData:
    """The loop broken at the plant inputs and outputs at once (module docstring)."""
    P, K = _plant()
    A, B, C, D = (np.asarray(M, dtype=float) for M in (P.A, P.B, P.C, P.D))
    Dk = np.asarray(K.D, dtype=float)
    n_u, n_y = B.shape[1], C.shape[0]
    B2 = np.hstack([B, np.zeros((A.shape[0], n_y))])
    C2 = np.vstack([np.zeros((n_u, A.shape[0])), -C])
    D2 = np.block([[np.zeros((n_u, n_u)), Dk], [-D, np.zeros((n_y, n_y))]])
    return StateSpaceData(A, B2, C2, D2)


def test_input_output_loop_closes_to_the_same_loop():
    P, K = _plant()
    np.testing.assert_allclose(
        np.sort_complex(closed_loop_poles(_input_output_loop())),
        np.sort_complex(closed_loop_poles(_loop(K * P))),
        atol=1e-12,
    )


@pytest.mark.parametrize("grid", GRIDS)
def test_sim_diskmargin(grid):
    L = _input_output_loop()
    dm = disk_margin(L, _grid(L, grid), skew=0.0)
    assert abs(dm.alpha - 0.0499) <= 0.002  # sim_diskmargin(P, K).α ≈ 0.0499


# ---------------------------------------------------------------------------------------
# structured_singular_value on the frequency response of the discrete-time L3
# ---------------------------------------------------------------------------------------

_L3 = dict(
    A=[
        [1.0, 0.0, 9.84, 0.0, 0.0],
        [0.0, 1.0, 0.01, 2.14634e-6, 0.0],
        [0.0, 0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 1.0, -1.73983959887],
        [0.0, 0.0, 0.0, 0.0, 0.56597684805],
    ],
    B=[
        [0.0, 4.901416e-5, 0.00019883877999999998],
        [0.0, 0.0, 0.0],
        [0.0, 0.0, 4.0414389999999996e-5],
        [0.0, -0.02004649371, 0.0],
        [0.0, -0.00490141631, 0.0],
    ],
    C=[
        [0.0, -0.83516488404, 0.0, 0.0, 0.0],
        [186.74725411661, 0.0, 0.0, 0.0, 0.0],
        [-7.44299057498, 0.0, 7035.08410814126, 0.0, 0.0],
    ],
    D=[[0.0, 0.0, 0.0], [34875.36444283988, 0.0, 0.0], [48304.01940122544, 0.0, 0.0]],
)
TS = 0.01


def _discrete_response(sys: StateSpaceData, w: np.ndarray) -> np.ndarray:
    """``freqresp`` of a discrete-time system: ``C (z I - A)^-1 B + D``, ``z = e^{j w Ts}``."""
    return np.array([sys.response_at(np.exp(1j * x * TS)) for x in w])


def test_structured_singular_value_of_L3():
    L3 = StateSpaceData(**{k: np.array(v) for k, v in _L3.items()})
    w = np.array([0.01, 0.1, 1.0, 10.0, 100.0])
    mu = 1e5 * np.array(
        [
            2.961061403927230,
            2.961017564832289,
            0.029884614923336,
            0.029880921297303,
            0.000453111209111,
            0.000452684368322,
            0.000033811562301,
            0.000033712186847,
            0.000003489834242,
            0.000003488286208,
        ]
    )
    # @test mu2 ≈ mu[2:2:end] rtol=1e-6
    np.testing.assert_allclose(mu_upper_bound(_discrete_response(L3, w)), mu[1::2], rtol=1e-6)


@functools.cache
def _feedback_mu():
    L3 = StateSpaceData(**{k: np.array(v) for k, v in _L3.items()})
    # L = feedback(L3, K) with K = I: the discrete-time closed loop L3 (I + L3)^-1
    w = 10.0 ** np.linspace(-2.0, 2.0, 300)
    H = _discrete_response(L3, w)
    T = np.linalg.solve((np.eye(3)[None] + H).transpose(0, 2, 1), H.transpose(0, 2, 1))
    return mu_upper_bound(T.transpose(0, 2, 1))


def test_structured_singular_value_of_the_closed_loop_at_low_frequency():
    assert _feedback_mu()[0] == pytest.approx(1.0, rel=1e-3)  # mu[1] ≈ 1 rtol=1e-3


def test_structured_singular_value_of_the_closed_loop_peak():
    # maximum(mu) ≈ 2.503148529400597 rtol=1e-3
    assert np.max(_feedback_mu()) == pytest.approx(2.503148529400597, rel=1e-3)


def test_structured_singular_value_of_the_closed_loop_at_high_frequency():
    # mu[end] ≈ 0.397718223553195 rtol=0.03
    assert _feedback_mu()[-1] == pytest.approx(0.397718223553195, rel=0.03)
