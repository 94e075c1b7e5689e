"""One orchestration per study (issue 13 §4): the command and the report stage call the
same study function, and neither repeats its steps."""

from __future__ import annotations

import ast
import importlib
import inspect

import pytest

#: study -> (the function both call, the steps inside it neither caller may repeat)
STUDIES = {
    "scenarios": ("run_scenarios", {"run_batch", "step_convergence", "claims_inputs"}),
    "errata": ("run_errata", {"design_comparison", "e13_demonstration", "run_batch"}),
    "margins": ("envelope_margins", {"trim_envelope", "run_tasks"}),
    "verification": (
        "run_verification",
        {
            "verify_grid",
            "verify_nominal",
            "default_rbf_errors",
            "write_certificate",
            "lyapunov_document",
            "ellipsoid_document",
            "region_map_figure",
        },
    ),
    "montecarlo": ("run_campaign", {"evaluate_run", "run_tasks"}),
}
#: study -> (CLI module, report module)
CALLERS = {
    "scenarios": ("fahv_analysis.cli.simulate", "fahv_analysis.report.sections.scenarios"),
    "errata": ("fahv_analysis.cli.errata", "fahv_analysis.report.sections.errata"),
    "margins": ("fahv_analysis.cli.margins", "fahv_analysis.report.sections.margins"),
    "verification": ("fahv_analysis.cli.verify", "fahv_analysis.report.sections.verification"),
    "montecarlo": ("fahv_analysis.cli.montecarlo", "fahv_analysis.report.sections.montecarlo"),
}


def _called(module: str) -> set[str]:
    tree = ast.parse(inspect.getsource(importlib.import_module(module)))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            names.add(f.id if isinstance(f, ast.Name) else getattr(f, "attr", ""))
    return names


@pytest.mark.parametrize("study", sorted(STUDIES))
def test_the_command_and_the_report_call_the_same_study(study):
    fn, steps = STUDIES[study]
    for module in CALLERS[study]:
        called = _called(module)
        assert fn in called, f"{module} does not call {fn}"
        assert not (called & steps), f"{module} repeats steps of {fn}: {called & steps}"


def test_the_checker_sees_a_repeated_step():
    assert "run_batch" in _called("fahv_analysis.studies.scenario_batch")
    assert "verify_grid" in _called("fahv_analysis.studies.verification_study")
