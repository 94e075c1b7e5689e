"""Hypothesis strategies for the verification tests: random (scaled) system matrices."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

#: conditioning limits of the property tests (stated in the test docstrings)
MAX_ORDER = 5
ENTRY = 1.0  # entries of the unscaled matrix in [-1, 1]
MIN_MARGIN = 0.02  # distance of the rightmost eigenvalue from the imaginary axis
MAX_LOG_SCALE = 3  # diagonal similarity 10^k, |k| <= 3 (badly scaled states)

elements = st.floats(-ENTRY, ENTRY, allow_nan=False, allow_infinity=False, width=64)


@st.composite
def square(draw, n_min: int = 1, n_max: int = MAX_ORDER) -> np.ndarray:
    """A random square matrix with entries in [-1, 1]."""
    n = draw(st.integers(n_min, n_max))
    return draw(arrays(np.float64, (n, n), elements=elements))


@st.composite
def scaling(draw, n: int) -> np.ndarray:
    """A diagonal similarity ``10^k`` with integer-free exponents in [-3, 3]."""
    k = draw(arrays(np.float64, (n,), elements=st.floats(-MAX_LOG_SCALE, MAX_LOG_SCALE)))
    return 10.0**k


def spectral_abscissa(A: np.ndarray) -> float:
    """``max Re lambda(A)``."""
    return float(np.max(np.linalg.eigvals(A).real))


@st.composite
def hurwitz(draw, scaled: bool = True, n_max: int = MAX_ORDER) -> np.ndarray:
    """``D (M - (a(M) + margin) I) D^-1``: Hurwitz with ``-max Re lambda = margin``,
    ``margin`` in [0.02, 1], optionally badly scaled by ``D``."""
    M = draw(square(n_max=n_max))
    margin = draw(st.floats(MIN_MARGIN, 1.0))
    A = M - (spectral_abscissa(M) + margin) * np.eye(M.shape[0])
    if scaled:
        d = draw(scaling(M.shape[0]))
        A = (d[:, None] * A) / d[None, :]
    return A


@st.composite
def unstable(draw) -> np.ndarray:
    """A matrix with an eigenvalue of real part in [1e-3, 1] (right half-plane)."""
    M = draw(square())
    delta = draw(st.floats(1e-3, 1.0))
    A = M - (spectral_abscissa(M) - delta) * np.eye(M.shape[0])
    d = draw(scaling(M.shape[0]))
    return (d[:, None] * A) / d[None, :]


@st.composite
def normal_hurwitz(draw) -> np.ndarray:
    """``U Lambda U^T`` with ``U`` orthogonal and ``Lambda`` block-diagonal (real poles and
    rotation blocks with negative real part): a normal Hurwitz matrix."""
    n = draw(st.integers(1, MAX_ORDER))
    blocks = []
    size = 0
    while size < n:
        re = -draw(st.floats(MIN_MARGIN, 3.0))
        if n - size >= 2 and draw(st.booleans()):
            im = draw(st.floats(0.1, 5.0))
            blocks.append(np.array([[re, im], [-im, re]]))
            size += 2
        else:
            blocks.append(np.array([[re]]))
            size += 1
    L = np.zeros((n, n))
    k = 0
    for b in blocks:
        m = b.shape[0]
        L[k : k + m, k : k + m] = b
        k += m
    G = draw(arrays(np.float64, (n, n), elements=st.floats(-1, 1)))
    U, _ = np.linalg.qr(G + 3.0 * np.eye(n))
    return U @ L @ U.T
