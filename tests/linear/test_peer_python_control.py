"""python-control's margin tests, ported: every continuous-time case, its expected values
as written there and its tolerances.

Source: repository ``python-control/python-control``, file ``control/tests/margin_test.py``
(read at commit 05006bf40eada38a05d6104b56a8023bc9a1eaa2; its continuous-time cases are
the same as in the installed control 0.10.2).

Conventions (mapped, not assumed):

- python-control's loops are ``L`` in negative feedback, as ours.
- ``stability_margins(sys)`` returns ``(gm, pm, sm, wpc, wgc, wms)``. ``gm`` is the
  critical gain ``1/|L(j w)|`` at a phase crossover (``w >= 0``, ``L(j w) <= 0``) *nearest
  to 1 in log* (python-control's selection: with a gain-reduction margin nearer 1 than the
  gain-increase one, ``gm < 1``); ``pm`` the phase margin of smallest magnitude, in
  ``[-180, 180)``; ``sm`` the smallest *local minimum* of ``|1 + L(j w)|`` over ``w > 0``
  (stationary points only: ``inf`` when ``|1 + L|`` has no interior minimum). ``margin``
  returns ``(gm, pm, wpc, wgc)``. With ``returnall=True`` every crossing is listed.
- Ours: :func:`classical_margins` lists every phase crossover (``phase_crossovers``,
  ``critical_gains``, including ``w = 0`` when ``L(0) < 0``) and every gain crossover
  (``gain_crossovers``, ``phase_margins`` in (-180, 180]); the margins proper are
  ``gain_increase`` (smallest critical gain > 1), ``gain_reduction`` (largest < 1) and
  ``phase_margin`` (smallest magnitude), only for a stable nominal closed loop. So
  python-control's ``gm`` is compared twice: with python-control's selection applied to
  our list of crossings (any loop), and with whichever of our ``gain_increase`` /
  ``gain_reduction`` is nearer 1 in log (stable loops). ``sm`` is our disk margin of skew
  1 (``M = S``: ``alpha = 1/sup |S| = inf |1 + L|``), which includes the limits ``w = 0``
  and ``w -> inf``: equal to python-control's ``sm`` when the infimum is an interior
  minimum, and attained at an end of the frequency axis where python-control reports
  ``inf``.
- Crossings at ``w = inf`` (``D < 0``) are not considered by python-control; none of these
  cases has one.

Grids: every case is run on the automatic grid
(:func:`~fahv_analysis.linear.frequency_grid.automatic_frequency_grid`) and on a dense user
grid: for the systems of the fixture ``tsys`` python-control's own
``np.logspace(-2, 2, 2000)`` of ``test_stability_margins_omega`` /
``test_stability_margins_3input``, for the others (``margin(sys)`` there, no grid)
``np.logspace(-5, 5, 10001)``, which spans their poles and zeros. Tolerances: 1.5e-3
for the six margins (``test_margin_sys``, ``test_stability_margins_omega``), 1.5e-2 for the
``returnall`` lists (``test_stability_margins``), each ``test_zmore_*`` case its own.

Every expected ``inf`` or ``nan`` is justified by its case in :data:`JUSTIFIED` (a test
checks that none is left unexplained).

Not ported (not continuous-time state-space loops): ``test_frd`` and ``test_frd_indexing``
(frequency-response data without a model: :func:`classical_margins` needs state-space
data), the discrete-time tests (``test_stability_margins_discrete*``,
``test_stability_margins_moving_average_phase``, the discrete case of
``test_phase_crossover_frequencies``) and ``test_mimo_disk_margin_exception`` (the
no-slycot path of python-control). From the ``returnall`` lists of ``sm`` only the
smallest entry is compared: we compute the infimum of ``|1 + L|``, not its other local
minima.
"""

from __future__ import annotations

import functools
import math

import control
import numpy as np
import pytest
from numpy import inf, nan

from fahv_analysis.linear.frequency_grid import (
    StateSpaceData,
    automatic_frequency_grid,
    frequency_response,
)
from fahv_analysis.linear.margins import (
    classical_margins,
    closed_loop_poles,
    disk_equivalents,
    disk_margin,
)

s = control.tf("s")

GRIDS = ("automatic", "dense")
#: python-control's omega of test_stability_margins_omega / _3input / test_margin_3input
DENSE = np.logspace(-2, 2, 2000)
#: dense grid of the other cases (their slowest feature is at 1e-4 rad/s)
DENSE_WIDE = np.logspace(-5, 5, 10001)

# ---------------------------------------------------------------------------------------
# the systems (margin_test.py: fixture ``tsys`` and ``tsys_zmoresystems``)
# ---------------------------------------------------------------------------------------

_ex21 = (
    0.002
    * (s + 0.02)
    * (s + 0.05)
    * (s + 5)
    * (s + 10)
    / ((s - 0.0005) * (s + 0.0001) * (s + 0.01) * (s + 0.2) * (s + 1) * (s + 100) ** 2)
)

SYSTEMS = {
    "(s+2)/(s2+2s+3)": control.tf([1, 2], [1, 2, 3]),
    "1/(s3+2s2+3s+4)": control.tf([1], [1, 2, 3, 4]),
    "ss[[1,4],[3,2]]": control.ss([[1.0, 4.0], [3.0, 2.0]], [[1.0], [-4.0]], [[1.0, 0.0]], [[0.0]]),
    "8.75(4s2+0.4s+1)/..": (8.75 * (4 * s**2 + 0.4 * s + 1))
    / ((100 * s + 1) * (s**2 + 0.22 * s + 1))
    / (s**2 / 10.0**2 + 2 * 0.04 * s / 10.0 + 1),
    "1/(1+s)": 1 / (1 + s),
    "3(10+s)/(2+s)": 3 * (10 + s) / (2 + s),
    "0.01(10-s)/((2+s)(1+s))": 0.01 * (10 - s) / (2 + s) / (1 + s),
    # tsys_zmoresystems
    "typem1": s / (s + 1),
    "type0": 1 / (s + 1) ** 3,
    "type1": (s + 0.1) / s / (s + 1),
    "type2": (s + 0.1) / s**2 / (s + 1),
    "type3": (s + 0.1) * (s + 0.1) / s**3 / (s + 1),
    "example21": _ex21,
    # test_mag_phase_omega
    "15/(s3+6s2+11s+6)": control.tf(15, [1, 6, 11, 6]),
    # test_phase_crossover_frequencies
    "2/(s3+3s2+3s+1)": control.tf([2], [1, 3, 3, 1]),
    "200/(s3+21s2+20s)": control.tf([200.0], [1.0, 21.0, 20.0, 0.0]),
    # test_siso_disk_margin
    "25/(s3+10s2+10s+10)": control.tf(25, [1, 10, 10, 10]),
}

#: fixture ``tsys``: (stability_margins(sys), stability_margins(sys, returnall=True))
TSYS = {
    "(s+2)/(s2+2s+3)": ((inf, inf, inf, nan, nan, nan), ([], [], [], [], [], [])),
    "1/(s3+2s2+3s+4)": (
        (2.0, inf, 0.4170, 1.7321, nan, 1.6620),
        ([2.0], [], [1.2500, 0.4170], [1.7321], [], [0.1690, 1.6620]),
    ),
    "ss[[1,4],[3,2]]": (
        (inf, 147.0743, inf, nan, 2.5483, nan),
        ([], [147.0743], [], [], [2.5483], []),
    ),
    "8.75(4s2+0.4s+1)/..": (
        (2.2716, 97.5941, 0.5591, 10.0053, 0.0850, 9.9918),
        (
            [2.2716],
            [97.5941, -157.7844, 134.7359],
            [1.0381, 0.5591],
            [10.0053],
            [0.0850, 0.9373, 1.0919],
            [0.4064, 9.9918],
        ),
    ),
    "1/(1+s)": ((inf, inf, inf, nan, nan, nan), ([], [], [], [], [], [])),
    "3(10+s)/(2+s)": ((inf, inf, inf, nan, nan, nan), ([], [], [], [], [], [])),
    "0.01(10-s)/((2+s)(1+s))": (
        (300.0, inf, 0.9917, 5.6569, nan, 2.3171),
        ([300.0], [], [0.9917], [5.6569], [], 2.3171),
    ),
}

#: test_zmore_margin: (system, K, atol, margin(sys * K) = (gm, pm, wpc, wgc))
ZMORE = [
    ("typem1", 2.0, 1.5e-3, (inf, -120.0007, nan, 0.5774)),
    ("type0", 0.8, 1.5e-3, (10.0014, inf, 1.7322, nan)),
    ("type0", 2.0, 1e-2, (4.000, 67.6058, 1.7322, 0.7663)),
    ("type1", 1.0, 1e-4, (inf, 144.9032, nan, 0.3162)),
    ("type2", 1.0, 1e-4, (inf, 44.4594, nan, 0.7907)),
    ("type3", 1.0, 1.5e-3, (0.0626, 37.1748, 0.1119, 0.7951)),
    ("example21", 1.0, 1e-2, (0.0100, -14.5640, 0, 0.0022)),
    ("example21", 1000.0, 1e-2, (0.1793, 22.5215, 0.0243, 0.0630)),
    ("example21", 5000.0, 1.5e-3, (4.5596, 21.2101, 0.4385, 0.1868)),
]

#: test_zmore_stability_margins: example21, K = 1, returnall, rtol = atol = 1e-3
ZMORE_ALL = (
    [0.01, 179.2931, 2.2798e4, 1.5946e07, 7.2477e08],
    [-14.5640],
    [0.2496],
    [0, 0.0243, 0.4385, 6.8640, 84.9323],
    [0.0022],
    [0.0022],
)

#: test_phase_crossover_frequencies (continuous-time cases): (omega, gains), atol 1.5e-3
PHASE_CROSSOVERS = {
    "1/(s3+2s2+3s+4)": ([1.7325, 0.0], [-0.5, 0.25]),
    "1/(1+s)": ([0.0], [1.0]),
    "2/(s3+3s2+3s+1)": ([1.732, 0.0], [-0.25, 2.0]),
    "200/(s3+21s2+20s)": ([4.47213595, 0], [-0.47619048, inf]),
}

#: why an expected value is inf or nan, by case
JUSTIFIED = {
    "(s+2)/(s2+2s+3)": (
        "arg L(jw) = atan(w/2) - atan2(2w, 3 - w^2) lies in (-90, 0] deg for w >= 0 (one zero, "
        "two stable poles): L never reaches the negative real axis (gm = inf, wpc = nan); "
        "|L| <= |L(0)| = 2/3 < 1: no gain crossover (pm = inf, wgc = nan); |1 + L| rises "
        "from 5/3, then falls to its infimum 1 as w -> inf: no interior minimum (sm = inf, "
        "wms = nan)"
    ),
    "1/(s3+2s2+3s+4)": ("|L(jw)| <= |L(0)| = 1/4 < 1: no gain crossover (pm = inf, wgc = nan)"),
    "ss[[1,4],[3,2]]": (
        "L = (s - 18)/((s + 2)(s - 5)): Im L(jw) = -w (w^2 + 64)/|den|^2 = 0 only at w = 0, "
        "where L(0) = 1.8 > 0 (gm = "
        "inf, wpc = nan); |1 + L| decreases to its infimum 1 as w -> inf (sm = inf, wms = "
        "nan). The nominal closed loop is unstable (poles 6.39, -4.39): python-control "
        "reports the crossings regardless, so do our lists"
    ),
    "8.75(4s2+0.4s+1)/..": "no inf or nan",
    "1/(1+s)": (
        "arg L in (-90, 0] deg and |L| < 1 for w > 0: no crossover of either kind; |1 + L| "
        "decreases to 1 as w -> inf (no interior minimum)"
    ),
    "3(10+s)/(2+s)": (
        "L = 3(s + 10)/(s + 2) has arg in (-90, 0] deg and |L| >= 3 > 1: no crossover; |1 + L| "
        "decreases to its infimum 4 as w -> inf (no interior minimum)"
    ),
    "0.01(10-s)/((2+s)(1+s))": (
        "|L(jw)| <= |L(0)| = 0.05 < 1: no gain crossover (pm = inf, wgc = nan)"
    ),
    "typem1": (
        "L = K s/(s + 1): arg L in [0, 90) deg, L(0) = 0 (critical gain inf): no finite "
        "critical gain (gm = inf, wpc = nan)"
    ),
    "type0": ("K = 0.8: |L| <= 0.8 < 1, no gain crossover (pm = inf, wgc = nan)"),
    "type1": (
        "arg L = -90 + atan(10 w) - atan(w) deg stays in (-90, -35): no phase crossover "
        "(gm = inf, wpc = nan)"
    ),
    "type2": (
        "arg L = -180 + atan(10 w) - atan(w) deg > -180 for w > 0; -180 only in the limit "
        "w -> 0 where |L| -> inf (critical gain 0, no margin): the closed loop "
        "s^3 + s^2 + K s + 0.1 K is stable for every K > 0 (gm = inf, wpc = nan; Matlab "
        "reports 0 for this limit)"
    ),
    "type3": "no inf or nan",
    "example21": "no inf or nan",
}


def _loop(sys) -> StateSpaceData:
    q = control.ss(sys)
    return StateSpaceData(q.A, q.B, q.C, q.D)


@functools.cache
def _grid(name: str, K: float, grid: str):
    if grid == "dense":
        return DENSE if name in TSYS else DENSE_WIDE
    L = _loop(SYSTEMS[name] * K)
    return automatic_frequency_grid({"L": L}, closed_loop_poles(L))


@functools.cache
def _classical(name: str, K: float, grid: str):
    return classical_margins(_loop(SYSTEMS[name] * K), _grid(name, K, grid))


@functools.cache
def _stability_margin(name: str, K: float, grid: str):
    # python-control's sm is a property of the Nyquist curve, computed whether or not the
    # nominal closed loop is stable: disk margin of skew 1 evaluated as if stable
    return disk_margin(_loop(SYSTEMS[name] * K), _grid(name, K, grid), skew=1.0, stable=True)


def _pc_gain_margin_from_lists(cm) -> tuple[float, float]:
    """python-control's selection over our list: the critical gain nearest 1 in log."""
    pairs = [
        (k, w)
        for k, w in zip(cm.critical_gains, cm.phase_crossovers, strict=True)
        if math.isfinite(w) and 0.0 < k < inf
    ]
    if not pairs:
        return inf, nan
    return min(pairs, key=lambda p: abs(math.log(p[0])))


def _pc_phase_margin_from_lists(cm) -> tuple[float, float]:
    if not cm.phase_margins:
        return inf, nan
    j = int(np.argmin(np.abs(cm.phase_margins)))
    return cm.phase_margins[j], cm.gain_crossovers[j]


def _pc_gain_margin_from_fields(cm) -> tuple[float, float]:
    """Our margins proper, in python-control's selection (nearest 1 in log)."""
    pairs = []
    if math.isfinite(cm.gain_increase):
        pairs.append((cm.gain_increase, cm.gain_increase_frequency))
    if cm.gain_reduction > 0.0:
        pairs.append((cm.gain_reduction, cm.gain_reduction_frequency))
    if not pairs:
        return inf, nan
    return min(pairs, key=lambda p: abs(math.log(p[0])))


def _pc_stability_margin(dm) -> tuple[float, float]:
    """Our infimum of |1 + L| mapped to python-control's sm: an interior minimum, or inf
    where the infimum lies at an end of the frequency axis (w = 0 or w -> inf)."""
    if dm.frequency <= dm.omega[0] or dm.frequency >= dm.omega[-1]:
        return inf, nan
    return dm.alpha, dm.frequency


def _close(actual: float, expected: float, atol: float, rtol: float = 0.0) -> bool:
    if math.isnan(expected):
        return math.isnan(actual)
    if math.isinf(expected):
        return actual == expected
    return abs(actual - expected) <= atol + rtol * abs(expected)


# ---------------------------------------------------------------------------------------
# test_stability_margins / _omega / _3input, test_margin_sys (fixture tsys)
# ---------------------------------------------------------------------------------------

_KEYS = ("gm", "pm", "sm", "wpc", "wgc", "wms")


def _tsys_params():
    for name, (ref, _) in TSYS.items():
        for grid in GRIDS:
            for i, key in enumerate(_KEYS):
                yield pytest.param(name, grid, key, ref[i], id=f"{name}-{grid}-{key}")


@pytest.mark.parametrize(("name", "grid", "key", "expected"), list(_tsys_params()))
def test_stability_margins(name, grid, key, expected):
    cm = _classical(name, 1.0, grid)
    gm, wpc = _pc_gain_margin_from_lists(cm)
    pm, wgc = _pc_phase_margin_from_lists(cm)
    sm, wms = _pc_stability_margin(_stability_margin(name, 1.0, grid))
    actual = dict(gm=gm, pm=pm, sm=sm, wpc=wpc, wgc=wgc, wms=wms)[key]
    assert _close(actual, expected, 1.5e-3), (actual, expected, cm.reason)


def _tsys_field_params():
    for name, (ref, _) in TSYS.items():
        for grid in GRIDS:
            for key in ("gm", "pm", "wpc", "wgc"):
                yield pytest.param(
                    name, grid, key, ref[_KEYS.index(key)], id=f"{name}-{grid}-{key}"
                )


@pytest.mark.parametrize(("name", "grid", "key", "expected"), list(_tsys_field_params()))
def test_stability_margins_fields(name, grid, key, expected):
    """Our margins proper (gain_increase / gain_reduction, phase_margin) against the same
    values; an unstable nominal loop must be reported as such (nan margins, ok False)."""
    cm = _classical(name, 1.0, grid)
    L = _loop(SYSTEMS[name])
    unstable = bool(np.any(closed_loop_poles(L).real >= 0.0))
    if unstable:
        assert not cm.ok and "unstable" in cm.reason
        assert math.isnan(cm.phase_margin) and math.isnan(cm.gain_increase)
        return
    assert cm.ok, cm.reason
    gm, wpc = _pc_gain_margin_from_fields(cm)
    pm, wgc = (cm.phase_margin, cm.phase_margin_frequency)
    actual = dict(gm=gm, pm=pm, wpc=wpc, wgc=wgc)[key]
    assert _close(actual, expected, 1.5e-3), (actual, expected, cm.reason)


def _tsys_all_params():
    for name, (_, refall) in TSYS.items():
        for grid in GRIDS:
            for i, key in enumerate(_KEYS):
                yield pytest.param(name, grid, key, refall[i], id=f"{name}-{grid}-{key}")


@pytest.mark.parametrize(("name", "grid", "key", "expected"), list(_tsys_all_params()))
def test_stability_margins_returnall(name, grid, key, expected):
    cm = _classical(name, 1.0, grid)
    finite = [j for j, w in enumerate(cm.phase_crossovers) if math.isfinite(w)]
    lists = {
        "gm": [cm.critical_gains[j] for j in finite],
        "wpc": [cm.phase_crossovers[j] for j in finite],
        "pm": list(cm.phase_margins),
        "wgc": list(cm.gain_crossovers),
    }
    if key in ("sm", "wms"):
        # only the smallest local minimum (module docstring)
        sm, wms = _pc_stability_margin(_stability_margin(name, 1.0, grid))
        exp = np.atleast_1d(np.asarray(expected, dtype=float))
        ref_sm = np.asarray(TSYS[name][1][2], dtype=float)
        if ref_sm.size == 0:
            assert math.isinf(sm)
            return
        j = int(np.argmin(ref_sm))
        actual, want = (sm, ref_sm[j]) if key == "sm" else (wms, exp[j])
        assert _close(actual, float(want), 1.5e-2), (actual, want)
        return
    np.testing.assert_allclose(lists[key], np.asarray(expected, dtype=float), atol=1.5e-2)


def test_every_inf_or_nan_is_justified():
    for name, (ref, _) in TSYS.items():
        if any(math.isinf(x) or math.isnan(x) for x in ref):
            assert name in JUSTIFIED and JUSTIFIED[name] != "no inf or nan", name
    for name, _, _, result in ZMORE:
        if any(math.isinf(x) or math.isnan(x) for x in result):
            assert name in JUSTIFIED and JUSTIFIED[name] != "no inf or nan", name


def test_justifications_hold():
    """The facts the justifications state, checked independently (python-control's
    polynomial method and the closed-loop poles)."""
    # ss[[1,4],[3,2]]: L = (s - 18)/((s + 2)(s - 5)), closed loop unstable
    L = SYSTEMS["ss[[1,4],[3,2]]"]
    num, den = control.tfdata(control.tf(L))
    np.testing.assert_allclose(np.squeeze(num), [1.0, -18.0], atol=1e-12)
    np.testing.assert_allclose(np.squeeze(den), [1.0, -3.0, -10.0], atol=1e-12)
    assert np.any(control.feedback(L, 1).poles().real > 0)
    # type2: s^3 + s^2 + K s + 0.1 K is stable for every K > 0 (Routh: 1 * K > 0.1 K)
    for K in (1e-6, 1.0, 1e6):
        assert np.all(np.roots([1.0, 1.0, K, 0.1 * K]).real < 0)
    # |1 + L| has no interior local minimum (its infimum lies at w -> inf)
    w = np.logspace(-4, 5, 20001)
    for name in ("(s+2)/(s2+2s+3)", "1/(1+s)", "3(10+s)/(2+s)", "ss[[1,4],[3,2]]"):
        d = np.abs(1.0 + frequency_response(_loop(SYSTEMS[name]).balanced(), w)[:, 0, 0])
        step = np.diff(d)
        sign = np.sign(step)[np.abs(step) > 1e-12]
        assert not np.any((sign[:-1] < 0) & (sign[1:] > 0)), name
        assert d.min() >= d[-1] - 1e-9, name


# ---------------------------------------------------------------------------------------
# test_zmore_margin, test_zmore_stability_margins
# ---------------------------------------------------------------------------------------


def _zmore_params():
    for name, K, atol, result in ZMORE:
        for grid in GRIDS:
            for i, key in enumerate(("gm", "pm", "wpc", "wgc")):
                yield pytest.param(
                    name, K, grid, key, result[i], atol, id=f"{name}-K{K:g}-{grid}-{key}"
                )


@pytest.mark.parametrize(("name", "K", "grid", "key", "expected", "atol"), list(_zmore_params()))
def test_zmore_margin(name, K, grid, key, expected, atol):
    cm = _classical(name, K, grid)
    gm, wpc = _pc_gain_margin_from_lists(cm)
    pm, wgc = _pc_phase_margin_from_lists(cm)
    actual = dict(gm=gm, pm=pm, wpc=wpc, wgc=wgc)[key]
    assert _close(actual, expected, atol), (actual, expected, cm.reason)


@pytest.mark.parametrize(("name", "K", "grid", "key", "expected", "atol"), list(_zmore_params()))
def test_zmore_margin_fields(name, K, grid, key, expected, atol):
    cm = _classical(name, K, grid)
    L = _loop(SYSTEMS[name] * K)
    if np.any(closed_loop_poles(L).real >= 0.0):
        assert not cm.ok and math.isnan(cm.gain_increase) and math.isnan(cm.phase_margin)
        return
    assert cm.ok, cm.reason
    gm, wpc = _pc_gain_margin_from_fields(cm)
    actual = dict(gm=gm, pm=cm.phase_margin, wpc=wpc, wgc=cm.phase_margin_frequency)[key]
    assert _close(actual, expected, atol), (actual, expected, cm.reason)


@pytest.mark.parametrize("grid", GRIDS)
@pytest.mark.parametrize("key", _KEYS)
def test_zmore_stability_margins(grid, key):
    cm = _classical("example21", 1.0, grid)
    expected = np.asarray(ZMORE_ALL[_KEYS.index(key)], dtype=float)
    if key in ("sm", "wms"):
        sm, wms = _pc_stability_margin(_stability_margin("example21", 1.0, grid))
        actual = np.array([sm if key == "sm" else wms])
    else:
        finite = [j for j, w in enumerate(cm.phase_crossovers) if math.isfinite(w)]
        actual = {
            "gm": np.array([cm.critical_gains[j] for j in finite]),
            "wpc": np.array([cm.phase_crossovers[j] for j in finite]),
            "pm": np.array(cm.phase_margins),
            "wgc": np.array(cm.gain_crossovers),
        }[key]
    np.testing.assert_allclose(actual, expected, rtol=1e-3, atol=1e-3)


# ---------------------------------------------------------------------------------------
# test_phase_crossover_frequencies (continuous-time cases), _mimo
# ---------------------------------------------------------------------------------------


def _phase_crossover_params():
    for name, (omega, gains) in PHASE_CROSSOVERS.items():
        for grid in GRIDS:
            for w_ref, g_ref in zip(omega, gains, strict=True):
                yield pytest.param(name, grid, w_ref, g_ref, id=f"{name}-{grid}-w{w_ref:g}")


@pytest.mark.parametrize(("name", "grid", "w_ref", "g_ref"), list(_phase_crossover_params()))
def test_phase_crossover_frequencies(name, grid, w_ref, g_ref):
    """python-control lists every real-axis crossing (both signs) with ``L(j w)``; ours lists
    the negative ones (phase crossovers, with the critical gain ``-1/L``). A positive
    crossing at ``w = 0`` is ``L(0)`` (``inf`` for an integrator)."""
    cm = _classical(name, 1.0, grid)
    if g_ref < 0.0:
        match = [
            (w, k)
            for w, k in zip(cm.phase_crossovers, cm.critical_gains, strict=True)
            if abs(w - w_ref) <= 1.5e-3
        ]
        assert len(match) == 1, (cm.phase_crossovers, cm.reason)
        assert abs(-1.0 / match[0][1] - g_ref) <= 1.5e-3
    else:
        assert w_ref == 0.0
        L0 = frequency_response(_loop(SYSTEMS[name]).balanced(), [0.0])[0, 0, 0]
        assert _close(float(L0.real) if math.isfinite(abs(L0)) else inf, g_ref, 1.5e-3)
        assert all(abs(w - w_ref) > 1.5e-3 for w in cm.phase_crossovers)


def test_phase_crossover_frequencies_mimo():
    tf = control.tf(
        [[[1], [2]], [[3], [4]]],
        [[[1, 2, 3, 4], [1, 1]], [[1, 1], [1, 1]]],
    )
    with pytest.raises(ValueError, match="SISO"):
        classical_margins(_loop(tf), np.array([0.0, 1.0]))


# ---------------------------------------------------------------------------------------
# test_mag_phase_omega (no literal values there: python-control's two paths agree; here
# ours against python-control's polynomial method)
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("grid", GRIDS)
@pytest.mark.parametrize("key", ("gm", "pm", "wpc", "wgc"))
def test_mag_phase_omega(grid, key):
    name = "15/(s3+6s2+11s+6)"
    gm_pc, pm_pc, _, wpc_pc, wgc_pc, _ = control.stability_margins(SYSTEMS[name])
    cm = _classical(name, 1.0, grid)
    gm, wpc = _pc_gain_margin_from_lists(cm)
    pm, wgc = _pc_phase_margin_from_lists(cm)
    actual = dict(gm=gm, pm=pm, wpc=wpc, wgc=wgc)[key]
    expected = dict(gm=gm_pc, pm=pm_pc, wpc=wpc_pc, wgc=wgc_pc)[key]
    assert _close(actual, float(expected), 1.5e-3)


# ---------------------------------------------------------------------------------------
# test_siso_disk_margin, test_siso_disk_margin_return_all
# ---------------------------------------------------------------------------------------

#: omega of test_siso_disk_margin
SISO_DISK_OMEGA = np.logspace(-1, 2, 1001)


def _disk_grid(L: StateSpaceData, grid: str, omega: np.ndarray):
    return omega if grid == "dense" else automatic_frequency_grid({"L": L}, closed_loop_poles(L))


@pytest.mark.parametrize("grid", GRIDS)
def test_siso_disk_margin(grid):
    L = _loop(SYSTEMS["25/(s3+10s2+10s+10)"])
    dm = disk_margin(L, _disk_grid(L, grid, SISO_DISK_OMEGA), skew=0.0)
    assert dm.ok
    assert abs(dm.alpha - 0.46) <= 0.1  # disk margin of 0.46
    assert abs(dm.gain_db - 4.05) <= 0.1  # disk-based gain margin of 4.05 dB
    assert abs(dm.phase - 25.8) <= 0.1  # disk-based phase margin of 25.8 deg
    # the S-based disk margin (skew 1) is python-control's stability margin
    _, _, sm, *_ = control.stability_margins(SYSTEMS["25/(s3+10s2+10s+10)"])
    dm1 = disk_margin(L, _disk_grid(L, grid, SISO_DISK_OMEGA), skew=1.0)
    assert abs(dm1.alpha - sm) <= 0.01


def _returnall(dm) -> tuple[float, float, float, float]:
    """``disk_margins(..., returnall=True)`` at its argmin: python-control's curve is ours
    on the grid (``per_frequency``, not refined between grid points)."""
    k = int(np.argmin(dm.per_frequency))
    alpha = float(dm.per_frequency[k])
    _, high, phase = disk_equivalents(alpha, dm.skew)
    return float(dm.omega[k]), alpha, 20.0 * math.log10(high), phase


def test_siso_disk_margin_return_all():
    """On python-control's grid only: ``omega[np.argmin(DM)]`` is a grid argmin (1.9498
    there, within 0.01 of 1.94). The refined peak is at 1.9550 rad/s (checked against a
    brute-force search below; Julia's test of the same loop: ω0 ≈ 1.94 atol 0.02)."""
    L = _loop(SYSTEMS["25/(s3+10s2+10s+10)"])
    dm = disk_margin(L, SISO_DISK_OMEGA, skew=0.0)
    w_peak, alpha, gain_db, phase = _returnall(dm)
    assert abs(w_peak - 1.94) <= 0.01  # sensitivity peak at 1.94 rad/s
    assert abs(alpha - 0.46) <= 0.1  # disk margin of 0.46
    assert abs(gain_db - 4.05) <= 0.1  # disk-based gain margin of 4.05 dB
    assert abs(phase - 25.8) <= 0.1  # disk-based phase margin of 25.8 deg
    # python-control's own curve on the same grid
    alpha_pc, _, _ = control.disk_margins(control.ss(*L.matrices), dm.omega, returnall=True)
    np.testing.assert_allclose(dm.per_frequency, alpha_pc, rtol=1e-9)


@pytest.mark.parametrize("grid", GRIDS)
def test_siso_disk_margin_refined_peak(grid):
    L = _loop(SYSTEMS["25/(s3+10s2+10s+10)"])
    dm = disk_margin(L, _disk_grid(L, grid, SISO_DISK_OMEGA), skew=0.0)
    w = np.linspace(1.8, 2.1, 300001)
    Lw = frequency_response(L.balanced(), w)[:, 0, 0]
    alpha_w = 2.0 * np.abs(1.0 + Lw) / np.abs(1.0 - Lw)
    assert dm.alpha <= alpha_w.min() * (1.0 + 1e-12)
    assert dm.alpha == pytest.approx(alpha_w.min(), rel=1e-9)
    assert dm.frequency == pytest.approx(w[np.argmin(alpha_w)], abs=2e-6)


# ---------------------------------------------------------------------------------------
# test_mimo_disk_margin, test_mimo_disk_margin_return_all
# ---------------------------------------------------------------------------------------

MIMO_DISK_OMEGA = np.logspace(-1, 3, 1001)


def _mimo_loops():
    P = control.ss([[0, 10], [-10, 0]], np.eye(2), [[1, 10], [-10, 1]], 0)  # plant
    K = control.ss([], [], [], [[1, -2], [0, 1]])  # controller
    return {"output": _loop(P * K), "input": _loop(K * P)}


@pytest.mark.parametrize("grid", GRIDS)
@pytest.mark.parametrize("where", ("output", "input"))
def test_mimo_disk_margin(grid, where):
    L = _mimo_loops()[where]
    dm = disk_margin(L, _disk_grid(L, grid, MIMO_DISK_OMEGA), skew=0.0)
    assert dm.ok
    assert abs(dm.alpha - 0.3754) <= 0.1  # disk margin of 0.3754
    assert abs(dm.gain_db - 3.3) <= 0.1  # disk-based gain margin of 3.3 dB
    assert abs(dm.phase - 21.26) <= 0.1  # disk-based phase margin of 21.26 deg


@pytest.mark.parametrize("grid", GRIDS)
@pytest.mark.parametrize("where", ("output", "input"))
def test_mimo_disk_margin_return_all(grid, where):
    L = _mimo_loops()[where]
    dm = disk_margin(L, _disk_grid(L, grid, MIMO_DISK_OMEGA), skew=0.0)
    w_peak, alpha, gain_db, phase = _returnall(dm)
    # "sensitivity peak at 0 rad/s (or smallest provided)", atol 0.01
    assert abs(w_peak - dm.omega[0]) <= 0.01
    assert abs(alpha - 0.3754) <= 0.1
    assert abs(gain_db - 3.3) <= 0.1
    assert abs(phase - 21.26) <= 0.1
    # python-control's mu bound (slycot ab13md) on the same grid
    alpha_pc, _, _ = control.disk_margins(control.ss(*L.matrices), dm.omega, returnall=True)
    np.testing.assert_allclose(dm.per_frequency, alpha_pc, rtol=1e-6)
