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


@pytest.fixture(scope="session")
def gains():
    """The paper's Table-4 gain set."""
    from fahv_analysis.params.gains import load_gains

    return load_gains("paper")


@pytest.fixture(scope="session")
def closed_loops(params, gains):
    """Closed loops of every design and reference, built once per session."""
    from fahv_analysis.closed_loop import DESIGNS, REFERENCES, build_closed_loop, controller_config

    out = {}
    for design in DESIGNS:
        cfg = controller_config(design, gains, params)
        for ref in REFERENCES:
            out[(design, ref)] = build_closed_loop(design, params, gains, reference=ref, config=cfg)
    return out
