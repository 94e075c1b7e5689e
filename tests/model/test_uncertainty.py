"""Uncertainty model of SPEC 3.6."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from fahv_analysis.model import (
    UNCERTAIN_KEYS,
    UncertaintySample,
    perturb_parameters,
    sample_uncertainty,
    uncertainty_case,
)
from fahv_analysis.params.schema import SECTIONS


def test_zero_size_returns_nominal_exactly(params):
    s = UncertaintySample(0.0, tuple([1.0] * len(UNCERTAIN_KEYS)))
    q = perturb_parameters(params, s)
    for section in SECTIONS:
        assert getattr(q, section) == getattr(params, section)


@given(
    size=st.floats(0.0, 0.5),
    s=hnp.arrays(np.float64, len(UNCERTAIN_KEYS), elements=st.floats(-1.0, 1.0)),
)
def test_perturbed_coefficients_within_p_of_nominal(params, size, s):
    q = perturb_parameters(params, UncertaintySample(size, tuple(s)))
    for key in UNCERTAIN_KEYS:
        nominal, perturbed = params.get(key), q.get(key)
        assert abs(perturbed - nominal) <= size * abs(nominal) * (1 + 1e-12) + 1e-300
    # nothing else changes
    for section in SECTIONS:
        for name in getattr(params, section).__dataclass_fields__:
            key = f"{section}.{name}"
            if key not in UNCERTAIN_KEYS:
                assert q.get(key) == params.get(key)


def test_cases(params):
    one = uncertainty_case("I")
    two = uncertainty_case("II")
    assert one.size == 0.30 and two.size == 0.20
    q = perturb_parameters(params, one)
    assert q.lift.CL_alpha == pytest.approx(0.7 * params.lift.CL_alpha)
    assert q.drag.CD_0 == pytest.approx(1.3 * params.drag.CD_0)
    assert q.canard.k_ec0 == pytest.approx(0.7 * params.canard.k_ec0)
    assert "perturbed" in q.provenance["lift.CL_alpha"].note
    with pytest.raises(ValueError, match="unknown uncertainty case"):
        uncertainty_case("III")


def test_sampler_is_reproducible_and_independent_of_order():
    a = [sample_uncertainty(0.3, seed=7, run=k) for k in range(5)]
    b = [sample_uncertainty(0.3, seed=7, run=k) for k in reversed(range(5))][::-1]
    assert a == b
    assert a[0] != a[1]
    assert all(-1 <= v <= 1 for smp in a for v in smp.directions)
    assert sample_uncertainty(0.3, seed=8, run=0) != a[0]


def test_sample_validation():
    with pytest.raises(ValueError, match="expected 14 directions"):
        UncertaintySample(0.3, (0.0,))
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        UncertaintySample(0.3, tuple([2.0] * len(UNCERTAIN_KEYS)))
    with pytest.raises(ValueError, match="size"):
        UncertaintySample(-0.1, tuple([0.0] * len(UNCERTAIN_KEYS)))
