"""Hypothesis strategies for admissible states and inputs (Table 1, Table 3)."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from fahv_analysis.params import default_parameters

_P = default_parameters()
_E = _P.envelope


def _unit_floats():
    return st.floats(0.0, 1.0, allow_nan=False, allow_infinity=False)


@st.composite
def admissible_states(draw, n: int | None = None):
    """States (n, 11) or (11,) inside the admissible box of Table 1 (eta within +-2)."""
    shape = (11,) if n is None else (n, 11)
    u = draw(hnp.arrays(np.float64, shape, elements=_unit_floats()))
    lo = np.array(
        [
            _E.V.lower,
            _E.h.lower,
            _E.gamma.lower,
            _E.alpha.lower,
            _E.Q.lower,
            -2,
            -2,
            -2,
            -20,
            -20,
            -20,
        ],
        dtype=float,
    )
    hi = np.array(
        [_E.V.upper, _E.h.upper, _E.gamma.upper, _E.alpha.upper, _E.Q.upper, 2, 2, 2, 20, 20, 20],
        dtype=float,
    )
    return lo + u * (hi - lo)


@st.composite
def admissible_inputs(draw, n: int | None = None):
    """Inputs (n, 2) or (2,) inside Table 1."""
    shape = (2,) if n is None else (n, 2)
    u = draw(hnp.arrays(np.float64, shape, elements=_unit_floats()))
    lo = np.array([_E.phi.lower, _E.delta_e.lower])
    hi = np.array([_E.phi.upper, _E.delta_e.upper])
    return lo + u * (hi - lo)
