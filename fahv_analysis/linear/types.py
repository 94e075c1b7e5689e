"""The result types of the linear analyses: a closed-loop operating point and a linear
state-space model (shared by the compiled linearization, :mod:`fahv_analysis.linear.linearize`,
and the interconnect linearization of plug-in designs without kernels,
:mod:`fahv_analysis.linear.generic`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from fahv_analysis.trim import TrimResult

if TYPE_CHECKING:
    from fahv_analysis.system.closed_loop import ClosedLoop


@dataclass
class OperatingPoint:
    """A closed-loop equilibrium at a trim.

    Attributes
    ----------
    ok : bool
        Solved (residual below tolerance) with the commands inside the linear range of the
        saturations.
    reason : str
        Why not, when not ok.
    trim : TrimResult
        The plant trim.
    x : ndarray
        Closed-loop state (interconnect order).
    u : ndarray
        Interconnect input (references or commands).
    residual : float
        Max-norm of the scaled stationarity residual.
    offsets : dict
        Steady errors ``z_V`` [ft/s], ``z_h`` [ft], ``S_gamma`` [rad], ``S_alpha`` [rad],
        ``S_Q`` [rad/s] at the equilibrium.
    frozen : dict
        Held states and their values (``xi_phi``, ``xi_delta_e``).
    outside_dead_band : dict
        Whether ``|z_V| >= psi_V`` and ``|S_Q| >= psi_Q`` (then xi = 0 is the long-run value).
    frozen_rates : dict
        Rates of the held states at the point (0 when xi = 0 or inside the dead band).
    fpa_step : dict
        The FPA step's terms at the equilibrium (module docstring): ``varphi_hat`` (MLP
        estimate), ``xi_gamma_sq`` (|xi_gamma|^2), ``K_gamma`` and ``K_gamma_plain``
        (without the MLP term) [1/s], ``alpha_d`` [rad].
    """

    ok: bool
    reason: str
    trim: TrimResult
    x: np.ndarray
    u: np.ndarray
    residual: float
    offsets: dict[str, float] = field(default_factory=dict)
    frozen: dict[str, float] = field(default_factory=dict)
    outside_dead_band: dict[str, bool] = field(default_factory=dict)
    frozen_rates: dict[str, float] = field(default_factory=dict)
    fpa_step: dict[str, float] = field(default_factory=dict)

    def to_control(self, cl: ClosedLoop | None = None):
        """The point as python-control's ``control.OperatingPoint``.

        For ``control.linearize(cl.system, op.to_control(cl))`` and the other
        python-control functions that take an operating point.

        Parameters
        ----------
        cl : ClosedLoop, optional
            The closed loop the point belongs to; when given, the interconnect's outputs
            at the point are included (``outputs``), else they are None.

        Returns
        -------
        control.OperatingPoint
            ``states`` = :attr:`x` (interconnect order), ``inputs`` = :attr:`u`.
        """
        import control

        outputs = None if cl is None else np.asarray(cl.system.output(0.0, self.x, self.u))
        return control.OperatingPoint(self.x.copy(), self.u.copy(), outputs)


@dataclass
class LinearModel:
    """A linear state-space model ``x' = A x + B u, y = C x + D u`` of the closed loop.

    Attributes
    ----------
    A, B, C, D : ndarray
        Matrices (deviations from the operating point).
    state_names, input_names, output_names : tuple of str
        Labels (interconnect state labels, input labels, signal names).
    removed : dict
        Removed state label -> reason (``"adaptation frozen"``, ``"reference"``,
        ``"vanishing dynamics"``).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    removed: dict[str, str] = field(default_factory=dict)

    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A`` [rad/s]."""
        return np.linalg.eigvals(self.A)

    @property
    def ss(self):
        """The model as a ``control.StateSpace`` (:meth:`to_statespace`)."""
        return self.to_statespace()

    def to_statespace(self):
        """The model as a ``control.StateSpace`` with named signals."""
        import control

        return control.ss(
            self.A,
            self.B,
            self.C,
            self.D,
            states=list(self.state_names),
            inputs=list(self.input_names),
            outputs=list(self.output_names),
        )
