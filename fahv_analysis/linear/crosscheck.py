"""Cross-checks of the exact linearization against python-control (SPEC 7.3).

The exact Jacobians come from complex-step differentiation of the compiled closed loop
(:mod:`fahv_analysis.linear.linearize`). This module compares them with
``control.linearize`` of the python-control interconnect, which differentiates the
interconnect's own block functions by forward differences (absolute step ``eps``,
default ``1e-6``). For the loop broken at a plant input the interconnect is rebuilt from
the same blocks with the plant's input renamed ``<input>_in`` and exposed as an external
input, and the applied signal (the saturation's output) as the output: the python-control
twin of :func:`~fahv_analysis.engines.compiled.compile_closed_loop` with ``breaks``.

``control.linearize`` takes forward differences with an absolute step ``eps``; their
error is of order ``eps |f''| / 2 + u |f| / eps`` (``u`` the unit roundoff). This closed
loop has very large second derivatives: the elevator command is linear in the command
filter states with gains up to ``1/tau^3 = 8000`` rad/rad and the drag is quadratic in
the elevator, so ``d^2 V'/d gamma_f^2 ~ 3e10`` at the nominal trim; and the robust terms
``z mu/(xi^2 + z^2)`` have second derivatives of order ``k^2/z`` in ``xi`` at ``xi = 0``.
With the default ``eps = 1e-6`` the forward difference is then off by up to ~3 % of a
matrix column (measured: ``dV'/d gamma_f`` exact -536556.9, forward -552139.7), an error
that falls linearly with ``eps`` (truncation), not a disagreement of the models. The
default comparison is therefore *central*: the mean of ``control.linearize`` with
``+eps`` and with ``-eps`` (forward and backward differences of the interconnect), whose
error is ``O(eps^2)``. Differences are measured relative to each matrix column,
``max_i |dA_ij| / max(max_i |A_ij|, floor)``. With ``eps = 1e-6`` the measured agreement
is below 8e-6 at the points tried (nominal trim, (9000 ft/s, 95 000 ft), (10 500 ft/s,
110 000 ft); all designs, all breaks), limited by the representation of ``x + eps``
(the spacing of doubles at h = 1e5 ft is 1.5e-11 ft, a 1.5e-5 relative error of the
step); the tests use 1e-4. A larger step is not safe: with ``eps = 1e-5`` the elevator
command moves by ``8000 eps = 0.08`` rad and can cross the saturation near the edge of
the envelope.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import control
import numpy as np

from ..closed_loop import ClosedLoop
from ..engines.compiled import LOOP_BREAKS, SIGNAL_NAMES, compile_closed_loop
from .linearize import _operating_modes, compiled_jacobians
from .operating_point import OperatingPoint


def broken_loop_interconnect(
    cl: ClosedLoop, breaks: tuple[str, ...]
) -> control.InterconnectedSystem:
    """The closed loop rebuilt with ``control.interconnect``, opened at plant inputs.

    Parameters
    ----------
    cl : ClosedLoop
        The closed loop (any reference generation).
    breaks : tuple of str
        Plant inputs to open (``"phi"``, ``"delta_e"``).

    Returns
    -------
    control.InterconnectedSystem
        Inputs: ``cl``'s inputs followed by ``<break>_in`` (the plant inputs); outputs:
        the applied signals ``<break>`` (saturation outputs). States in the order of
        ``cl.system``.
    """
    for b in breaks:
        if b not in LOOP_BREAKS:
            raise ValueError(f"unknown loop break {b!r}; expected a subset of {LOOP_BREAKS}")
    breaks = tuple(b for b in LOOP_BREAKS if b in breaks)
    plant = cl.block("plant")
    inputs = [f"{lab}_in" if lab in breaks else lab for lab in plant.input_labels]
    twin = control.nlsys(
        plant.updfcn,
        plant.outfcn,
        inputs=inputs,
        outputs=list(plant.output_labels),
        states=list(plant.state_labels),
        name=plant.name,
        params=dict(plant.params),
    )
    systems = [twin if b.name == "plant" else b.system for b in cl.blocks]
    inplist = list(cl.system.input_labels) + [f"{b}_in" for b in breaks]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sys = control.interconnect(
            systems,
            inplist=inplist,
            outlist=list(breaks),
            inputs=inplist,
            outputs=list(breaks),
            check_unused=False,
            name=f"{cl.system.name}_broken_{'_'.join(breaks)}",
        )
    if list(sys.state_labels) != list(cl.system.state_labels):
        raise RuntimeError("the rebuilt interconnect orders its states differently")
    return sys


@dataclass(frozen=True)
class LinearizationCrosscheck:
    """Exact (complex-step) against python-control (finite-difference) Jacobians.

    Attributes
    ----------
    breaks : tuple of str
        Loop breaks (empty: the unbroken closed loop).
    errors : dict
        Per matrix (``"A"``, ``"B"``, ``"C"``, ``"D"``): largest column-scaled difference
        (module docstring).
    max_abs : dict
        Per matrix: largest absolute difference.
    eps : float
        Difference step of ``control.linearize``.
    scheme : str
        ``"central"`` or ``"forward"``.
    """

    breaks: tuple[str, ...]
    errors: dict[str, float]
    max_abs: dict[str, float]
    eps: float
    scheme: str

    @property
    def worst(self) -> float:
        """Largest column-scaled difference over all matrices."""
        return max(self.errors.values())


def _column_scaled(exact: np.ndarray, approx: np.ndarray, floor: float) -> float:
    if exact.size == 0:
        return 0.0
    scale = np.maximum(np.max(np.abs(exact), axis=0), floor)
    return float(np.max(np.abs(approx - exact) / scale[None, :]))


def linearization_crosscheck(
    cl: ClosedLoop,
    op: OperatingPoint,
    breaks: tuple[str, ...] = (),
    *,
    eps: float = 1e-6,
    scheme: str = "central",
    floor: float = 1e-6,
) -> LinearizationCrosscheck:
    """Compare the exact full-state Jacobians with ``control.linearize`` at ``op``.

    Parameters
    ----------
    cl : ClosedLoop
        Built with ``reference="external"``.
    op : OperatingPoint
        The operating point (state ``op.x``, input ``op.u``).
    breaks : tuple of str
        Plant inputs to open; empty compares the unbroken loop with outputs
        ``z_V, S_gamma, phi, delta_e``.
    eps : float
        Step of ``control.linearize`` (absolute).
    scheme : {"central", "forward"}
        ``"central"``: mean of ``control.linearize`` with ``+eps`` and ``-eps``;
        ``"forward"``: ``control.linearize`` as is (module docstring).
    floor : float
        Smallest column scale (module docstring).
    """
    if scheme not in ("central", "forward"):
        raise ValueError(f"scheme must be 'central' or 'forward', got {scheme!r}")
    if not eps > 0.0:
        raise ValueError(f"eps must be > 0, got {eps!r}")
    breaks = tuple(b for b in LOOP_BREAKS if b in breaks)
    cc = compile_closed_loop(cl, breaks)
    u_full = np.concatenate(
        [op.u, [op.trim.phi if b == "phi" else op.trim.delta_e for b in breaks]]
    )
    modes = _operating_modes(compile_closed_loop(cl), op.x, op.u)
    A, B, C, D = compiled_jacobians(cc, op.x, u_full, modes)
    if breaks:
        sys = broken_loop_interconnect(cl, breaks)
        outputs = list(breaks)
    else:
        sys = cl.system
        outputs = ["z_V", "S_gamma", "phi", "delta_e"]
    rows = [SIGNAL_NAMES.index(o) for o in outputs]
    out_idx = [list(sys.output_labels).index(o) for o in outputs]
    steps = (eps, -eps) if scheme == "central" else (eps,)
    lins = [control.linearize(sys, op.x, u_full, eps=h) for h in steps]

    def mean(attr: str) -> np.ndarray:
        return sum(np.asarray(getattr(lin, attr)) for lin in lins) / len(lins)

    exact = {"A": A, "B": B, "C": C[rows], "D": D[rows]}
    approx = {"A": mean("A"), "B": mean("B"), "C": mean("C")[out_idx], "D": mean("D")[out_idx]}
    errors = {k: _column_scaled(exact[k], approx[k], floor) for k in exact}
    max_abs = {
        k: float(np.max(np.abs(exact[k] - approx[k]))) if exact[k].size else 0.0 for k in exact
    }
    return LinearizationCrosscheck(breaks, errors, max_abs, eps, scheme)
