"""ScenarioMetrics: a typed record that reads like the nested dict it replaced."""

from __future__ import annotations

import json

import pytest

from fahv_analysis.io import to_jsonable
from fahv_analysis.simulation.metrics import (
    SaturationSummary,
    ScenarioMetrics,
    StateRange,
)
from fahv_analysis.simulation.scenarios import RunSpec, run_scenario


@pytest.fixture(scope="module")
def metrics(params, gains) -> ScenarioMetrics:
    return run_scenario(RunSpec(1, "I", horizon=2.0, dt_out=0.05), params, gains).metrics


def test_attributes_and_keys_agree(metrics):
    assert isinstance(metrics, ScenarioMetrics)
    assert isinstance(metrics.saturation.phi, SaturationSummary)
    assert isinstance(metrics.flexible["eta1"], StateRange)
    assert metrics["saturation"]["phi"]["total_time_s"] == metrics.saturation.phi.total_time_s
    assert metrics["final"]["V"] == metrics.final.V
    assert metrics.ok == (metrics.status == "ok") and metrics.reason == ""
    assert metrics.wall_time_s is not None and metrics.wall_time_s > 0.0
    assert "max_abs_z_V" in metrics and "no such metric" not in metrics
    assert metrics.get("no such metric", 7) == 7
    with pytest.raises(KeyError):
        metrics["no such metric"]
    with pytest.raises(TypeError):
        metrics["status"] = "diverged"  # a frozen record: dataclasses.replace instead


def test_plain_form_round_trips_through_json(metrics):
    plain = json.loads(json.dumps(to_jsonable(metrics)))
    assert plain == metrics.to_dict()
    assert metrics == plain  # a stored metrics.json compares equal to the fresh record
    back = ScenarioMetrics.from_dict(plain)
    assert back == metrics and back.saturation.delta_e == metrics.saturation.delta_e
    changed = dict(plain, max_abs_z_V=plain["max_abs_z_V"] + 1.0)
    assert ScenarioMetrics.from_dict(changed) != metrics
    assert list(metrics) == list(plain)  # same keys in the same order as before


def test_speed_error_against_V_r_only_where_a_governor_makes_V_r():
    """The compiled engines log every known signal (absent ones as zeros): a loop without
    a reference governor has no V_r, so the metric is None there, not max |V - 0|; with
    one (constrained-ff) it is the speed error against the scenario's reference."""
    import numpy as np

    from fahv_analysis.simulation.scenarios import RunSpec, run_scenario

    for engine in ("adaptive", "fixed-step"):
        run = run_scenario(RunSpec(1, "II", design="constrained", engine=engine, horizon=0.5))
        assert run.metrics["max_abs_V_minus_V_r"] is None, engine
    run = run_scenario(RunSpec(1, "II", design="constrained-ff", horizon=0.5))
    res = run.result
    expected = float(np.max(np.abs(res.plant("V") - res.signal("V_r"))))
    assert run.metrics["max_abs_V_minus_V_r"] == expected
    assert 0.0 < expected < 10.0  # a tracking error, not a speed
