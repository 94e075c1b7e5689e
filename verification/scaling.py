"""State and time scaling of linear models before an LMI is solved (numpy/scipy only).

The closed loop mixes ft/s, ft, rad and flexible modes, and its poles range from about
-6300 to -0.29 rad/s at the nominal trim. An LMI written in those coordinates is badly
conditioned, so every solve happens in *balanced, time-scaled* coordinates:

    x = S x_b,  S = diag(s),   A_b = S^-1 A S,   A_n = A_b / rho,

where ``s`` comes from LAPACK's balancing (``gebal`` via :func:`scipy.linalg.matrix_balance`,
no permutation), which returns powers of two, and ``rho`` is the power of two nearest
to ``||A_b||_2`` (a change of the time unit). Entries below ``1e-12`` of the largest are
ignored when the balancing is computed (not in ``A``), and the scaling is kept within
``2^+-60`` of its geometric mean. Because both are powers of two, the maps
between the coordinates are exact in floating point: a certificate found for ``A_n`` is
mapped back without rounding and then re-checked in the original coordinates.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

#: relative size below which an entry is ignored when computing the balancing
SMALL = 1e-12
#: largest state scaling exponent (base 2) relative to the geometric mean
MAX_LOG2_SCALE = 60


def nearest_power_of_two(x: float) -> float:
    """The power of two nearest to ``x > 0`` (in the log sense)."""
    if not np.isfinite(x) or x <= 0.0:
        raise ValueError(f"expected a finite positive number, got {x!r}")
    return float(np.exp2(np.round(np.log2(x))))


@dataclass(frozen=True)
class Balancing:
    """Exact (power-of-two) state and time scaling of one or several matrices.

    Attributes
    ----------
    s : ndarray (n,)
        State scaling, ``x = diag(s) x_b`` (powers of two).
    rho : float
        Time scaling [1/s] (power of two): ``A_n = S^-1 A S / rho``.
    """

    s: np.ndarray
    rho: float

    def to_scaled(self, A: np.ndarray) -> np.ndarray:
        """``S^-1 A S / rho`` (exact)."""
        return (A / self.s[:, None]) * self.s[None, :] / self.rho

    def input_to_scaled(self, B: np.ndarray) -> np.ndarray:
        """``S^-1 B / rho`` for an input matrix (exact)."""
        return (B / self.s[:, None]) / self.rho

    def output_to_scaled(self, C: np.ndarray) -> np.ndarray:
        """``C S`` for an output matrix (exact)."""
        return C * self.s[None, :]

    def quadratic_form_to_original(self, Pn: np.ndarray) -> np.ndarray:
        """``P = S^-1 P_n S^-1`` for ``V = x_b^T P_n x_b = x^T P x`` (exact)."""
        return (Pn / self.s[:, None]) / self.s[None, :]

    def shape_matrix_to_original(self, Qn: np.ndarray) -> np.ndarray:
        """``Q = S Q_n S`` for an ellipsoid ``x_b^T Q_n^-1 x_b <= 1`` (exact)."""
        return (Qn * self.s[:, None]) * self.s[None, :]


def balance(A: np.ndarray | Sequence[np.ndarray]) -> Balancing:
    """Power-of-two balancing of one matrix, or one common balancing of several.

    For several matrices (a common Lyapunov function needs one coordinate system) the
    balancing is that of the elementwise sum of ``|A_k| / ||A_k||_2``; ``rho`` is the power
    of two nearest to the largest ``||S^-1 A_k S||_2``.

    Parameters
    ----------
    A : ndarray (n, n) or sequence of them
        System matrices [1/s].
    """
    mats = (
        [np.asarray(A, dtype=float)]
        if isinstance(A, np.ndarray)
        else [np.asarray(a, dtype=float) for a in A]
    )
    if not mats:
        raise ValueError("balance: no matrices given")
    n = mats[0].shape[0]
    for a in mats:
        if a.ndim != 2 or a.shape != (n, n):
            raise ValueError(f"balance: all matrices must be {n} x {n}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError("balance: matrices must be finite")
    if len(mats) == 1:
        ref = mats[0]
    else:
        ref = sum(np.abs(a) / max(np.linalg.norm(a, 2), np.finfo(float).tiny) for a in mats)
    # entries below SMALL * max|entry| are ignored for the balancing (not in A): a
    # 1e-175 coupling would otherwise ask for scale factors of 1e87
    ref = np.where(np.abs(ref) >= SMALL * float(np.max(np.abs(ref))), ref, 0.0)
    if not np.any(ref):
        s = np.ones(n)
    else:
        _, (s, _) = scipy.linalg.matrix_balance(ref, permute=False, separate=True)
        s = np.asarray(s, dtype=float)
    # keep the scaling within 2^+-MAX_LOG2_SCALE of its geometric mean (exact powers of 2)
    e = np.log2(s)
    e = np.clip(e - np.round(np.mean(e)), -MAX_LOG2_SCALE, MAX_LOG2_SCALE)
    s = np.exp2(np.round(e))
    norms = [np.linalg.norm((a / s[:, None]) * s[None, :], 2) for a in mats]
    top = max(norms)
    rho = nearest_power_of_two(top) if top > 0 else 1.0
    return Balancing(s, rho)
