"""Shared fixtures and the Hypothesis profiles.

Profiles: ``ci`` (default; bounded examples, no deadline) and ``thorough`` (many more
examples). Select with ``HYPOTHESIS_PROFILE=thorough pytest``.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci",
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
)
settings.register_profile(
    "thorough",
    max_examples=1000,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(scope="session")
def params():
    """The shipped default parameter set."""
    from fahv_analysis.params import default_parameters

    return default_parameters()


@pytest.fixture(scope="session")
def packed(params):
    from fahv_analysis.model import pack_parameters

    return pack_parameters(params)


@pytest.fixture(scope="session")
def nominal_trim(params):
    from fahv_analysis.trim import trim_level_flight

    res = trim_level_flight(params.nominal.V, params.nominal.h, params.nominal.gamma, params)
    assert res.ok, res.reason
    return res


@pytest.fixture()
def rng():
    return np.random.default_rng(12345)
