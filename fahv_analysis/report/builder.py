"""``fahv report``: run what the report needs and write it (SPEC 8).

Stages (each cached by a hash of its inputs, :mod:`fahv_analysis.report.stages`):
provenance, diagram, envelope, scenarios (with the step-convergence runs, figures and the
claims table), errata, margins, verification, Monte Carlo, feasibility, designs. The
single-process stages (:data:`SIDE_STAGES`) run in a side process while the grid studies
run on ``workers`` processes. The report itself reads only the stages'
files; it is written as a self-contained ``index.html`` (figures inline as SVG), the same
content as ``report.md``, every figure as SVG and PDF under ``figures/`` and the tables
as CSV under ``tables/``, plus ``manifest.json``.
"""

from __future__ import annotations

import json
import shutil
import time
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from fahv_analysis import __version__
from fahv_analysis.io import ensure_dir, write_json
from fahv_analysis.params import load_parameters, parameter_hash
from fahv_analysis.params.gains import gains_to_mapping, load_gains
from fahv_analysis.report.document import (
    Assets,
)
from fahv_analysis.report.overview import overview
from fahv_analysis.report.sections.designs import section_designs, stage_designs
from fahv_analysis.report.sections.diagram import section_diagram, stage_diagram
from fahv_analysis.report.sections.envelope import section_envelope, stage_envelope
from fahv_analysis.report.sections.errata import errata_entries, section_errata, stage_errata
from fahv_analysis.report.sections.feasibility import section_feasibility, stage_feasibility
from fahv_analysis.report.sections.manifest import manifest, section_manifest
from fahv_analysis.report.sections.margins import (
    section_margins,
    stage_margins,
)
from fahv_analysis.report.sections.montecarlo import section_montecarlo, stage_montecarlo
from fahv_analysis.report.sections.montecarlo import summary_bullet as mc_summary_bullet
from fahv_analysis.report.sections.provenance import (
    section_provenance,
    stage_provenance,
)
from fahv_analysis.report.sections.scenarios import (
    section_claims,
    section_scenarios,
    stage_scenarios,
)
from fahv_analysis.report.sections.summary import (
    section_summary,
)
from fahv_analysis.report.sections.verification import (
    section_verification,
    stage_verification,
)
from fahv_analysis.report.stages import StageResult, run_stage

FULL = {
    "envelope_grid": (40, 40),
    "margins_grid": (20, 20),
    "horizon": 300.0,
    "verify_grid": (10, 10),
    "e13_horizon": 3.0,
    "mc_runs": 48,
    "mc_worst_evals": 10,
    "mc_margin_samples": 100,
    "mc_margin_evals": 200,
    "feas_dt": 0.5,
    "feas_horizon": None,
    "feas_best": True,
    "feas_mc_samples": 32,
    "ff_mc_runs": 30,
    "designs_mc_runs": 48,
}
QUICK = {
    "envelope_grid": (10, 10),
    "margins_grid": (4, 4),
    "horizon": 20.0,
    "verify_grid": (3, 3),
    "e13_horizon": 0.5,
    "mc_runs": 8,
    "mc_worst_evals": 3,
    "mc_margin_samples": 12,
    "mc_margin_evals": 30,
    "feas_dt": 2.0,
    "feas_horizon": 20.0,
    "feas_best": False,
    "feas_mc_samples": 4,
    "ff_mc_runs": 2,
    "designs_mc_runs": 4,
}


# ---------------------------------------------------------------------------------------
# stages
# ---------------------------------------------------------------------------------------


# ---------------------------------------------------------------------------------------
# sections
# ---------------------------------------------------------------------------------------


# ---------------------------------------------------------------------------------------
# assembly
# ---------------------------------------------------------------------------------------


#: package data the report opens: (package, file relative to it)
REQUIRED_DATA = (
    ("fahv_analysis.paper", "errata.toml"),
    ("fahv_analysis.report", "templates/report.html.j2"),
    ("fahv_analysis.report", "templates/report.md.j2"),
    ("fahv_analysis.params", "scenarios.toml"),
    ("fahv_analysis.params", "gains/paper.toml"),
    ("fahv_analysis.params", "gains/retuned.toml"),
)
#: Python packages the stages import (import name, distribution)
REQUIRED_MODULES = (
    ("jinja2", "jinja2"),
    ("matplotlib", "matplotlib"),
    ("control", "control"),
    ("slycot", "slycot"),
    ("cvxpy", "cvxpy"),
    ("clarabel", "clarabel"),
    ("tqdm", "tqdm"),
)


class ReportInputError(RuntimeError):
    """An input a report stage needs is missing (found before any stage runs)."""


def check_report_inputs(params_file: str | None, gain_sets: list[str]) -> list[str]:
    """Check, before any stage runs, that everything the stages open is there.

    Package data (:data:`REQUIRED_DATA`: templates, ``errata.toml``, the shipped scenario
    and gain files), the parameter file and every gain file (loaded and validated), the
    scenario definitions and the Python packages the stages import
    (:data:`REQUIRED_MODULES`). Graphviz ``dot`` is optional: without it the diagram is
    written as DOT and TikZ but not rendered, and the returned note says so (the report's
    diagram section says it too).

    Parameters
    ----------
    params_file : str or None
        Vehicle parameter file (None: the shipped set).
    gain_sets : list of str
        Gain-set names or files.

    Returns
    -------
    list of str
        Notes on optional inputs that are missing (the report degrades, with the reason).

    Raises
    ------
    ReportInputError
        Every missing package input and unimportable package, in one line.
    ParameterFileError
        When the parameter file, a gain file or the scenario file cannot be used (its
        message names the file and the key).
    """
    import importlib.util

    from fahv_analysis.simulation.scenarios import load_scenarios

    missing = []
    for package, name in REQUIRED_DATA:
        try:
            ok = resources.files(package).joinpath(name).is_file()
        except (ModuleNotFoundError, TypeError):
            ok = False
        if not ok:
            missing.append(f"package data {package.replace('.', '/')}/{name}")
    if not missing:
        try:
            if not errata_entries():
                missing.append("errata: fahv_analysis/paper/errata.toml lists no erratum")
        except (tomllib.TOMLDecodeError, KeyError) as exc:
            missing.append(f"errata: fahv_analysis/paper/errata.toml unusable ({exc})")
    for module, dist in REQUIRED_MODULES:
        if importlib.util.find_spec(module) is None:
            missing.append(f"Python package {dist} (not importable)")
    if missing:
        raise ReportInputError(
            "cannot start the report, missing: "
            + "; ".join(missing)
            + " (an incomplete installation: reinstall fahv-analysis)"
        )
    load_parameters(params_file)
    for g in gain_sets:
        load_gains(g)
    load_scenarios()
    notes = []
    if shutil.which("dot") is None:
        notes.append(
            "Graphviz 'dot' not found: the interconnect diagram is written as DOT and TikZ "
            "but not rendered (Debian: apt-get install graphviz)"
        )
    return notes


def build_report(
    out: Path | None = None,
    *,
    quick: bool = False,
    params_file: str | None = None,
    gain_sets: list[str] | None = None,
    workers: int = 1,
    dask: str | None = None,
    cache_root: Path | None = None,
    progress: bool = True,
    self_contained: bool = False,
    formats: tuple[str, ...] = ("png",),
) -> Path:
    """Run the stages and write the report; returns the report directory.

    Parameters
    ----------
    out : Path, optional
        Report directory (default ``reports/out/<run-id>``, run-id from the date and time).
    quick : bool
        Coarse grids and a short horizon (:data:`QUICK`) instead of :data:`FULL`.
    params_file : str, optional
        Vehicle parameter file (default: the shipped set).
    gain_sets : list of str
        Gain sets to analyse (default ``["paper", "retuned"]``).
    workers : int
        Parallel processes (or Dask workers) of the grid studies: scenarios, margins,
        verification grid, Monte Carlo. With more than one (or Dask), the stages that run
        in one process (:data:`SIDE_STAGES`: provenance, diagram, envelope, feasibility)
        run in one more process beside them, so that no core idles while a grid study is
        in one of its serial parts; with 1, everything runs in this process.
    dask : str, optional
        ``"local"`` or ``tcp://HOST:PORT``: run the grid studies on ``dask.distributed``.
    cache_root : Path, optional
        Stage cache (default ``reports/out/cache``).
    progress : bool
        Progress bars and notes on stderr (bars only on a terminal).
    self_contained : bool
        Figures inlined into one ``index.html`` (several MB; SVG when written, else PNG);
        by default the page shows the files in ``figures/`` beside it, so that it opens fast.
    formats : tuple of str
        Figure file formats (default PNG, what the page shows; the paper mode adds SVG and
        PDF). Each figure is drawn once and written once per format; the formats are an
        input of every stage's hash.

    Raises
    ------
    ReportInputError, ParameterFileError
        Before any stage runs or anything is written, when an input is missing
        (:func:`check_report_inputs`).
    """
    from fahv_analysis.figures.style import check_formats, figure_style

    t_start = time.perf_counter()
    formats = check_formats(formats)
    settings = dict(QUICK if quick else FULL)
    gain_sets = ["paper", "retuned"] if gain_sets is None else list(gain_sets)
    notes = check_report_inputs(params_file, gain_sets)
    from jinja2 import Environment, FileSystemLoader, select_autoescape

    from fahv_analysis.console import note as console_note
    from fahv_analysis.console import progress_bar

    if progress:
        for note in notes:
            console_note(f"report: note: {note}")
    stamp = time.strftime("%Y%m%d-%H%M%S")
    run_dir = ensure_dir(out if out is not None else Path("reports") / "out" / f"report-{stamp}")
    cache_root = ensure_dir(
        cache_root if cache_root is not None else Path("reports") / "out" / "cache"
    )
    params = load_parameters(params_file)
    p_hash = parameter_hash(params)
    g_hash = {g: json.dumps(gains_to_mapping(load_gains(g)), sort_keys=True) for g in gain_sets}
    stages: list[StageResult] = []
    plan = [
        "provenance",
        "diagram",
        "envelope",
        "scenarios",
        "errata",
        "margins",
        "verification",
        "montecarlo",
        "feasibility",
        "designs",
    ]
    bar = progress_bar(total=len(plan), desc="report", unit="stage", disable=not progress or None)

    def done(stage: StageResult) -> StageResult:
        stages.append(stage)
        bar.update(1)
        bar.set_postfix_str(
            f"{stage.name}: {'cached' if stage.reused else f'{stage.wall_time_s:.0f} s'}"
        )
        return stage

    def _run(name: str, inputs: dict[str, Any], root: Path, fn) -> StageResult:
        return run_stage(name, {**inputs, "figure_formats": list(formats)}, root, fn)

    feas_keys = ("horizon", "feas_dt", "feas_horizon", "feas_best", "feas_mc_samples")
    feas_settings = {k: settings[k] for k in (*feas_keys, "ff_mc_runs")}
    # the stages that run in one process (no grid of tasks) go to a side process, beside
    # the grid studies, which keep ``workers`` processes busy but not every core all the
    # time (their serial parts: trims, certificates, figures)
    side = _side_executor(workers, dask)
    side_stages = [
        ("provenance", {"params": p_hash, "gains": g_hash}, (params_file, gain_sets)),
        ("diagram", {"params": p_hash, "design": "constrained"}, (params_file,)),
        (
            "envelope",
            {"params": p_hash, "grid": settings["envelope_grid"]},
            (params_file, settings["envelope_grid"]),
        ),
        ("feasibility", {"params": p_hash, **feas_settings}, (params_file, feas_settings)),
    ]
    pending = {}
    try:
        for name, inputs, args in side_stages:
            inputs = {**inputs, "figure_formats": list(formats)}
            if side is None:
                with figure_style("report", 1, formats):
                    result = run_stage(name, inputs, cache_root, SIDE_STAGES[name](*args))
                pending[name] = result
            else:
                pending[name] = side.submit(_side_stage, name, inputs, cache_root, args, formats)
        with figure_style("report", 1, formats):
            run_bar = progress_bar(
                desc="scenario runs", unit="run", disable=not progress or None, leave=False
            )
            s_scen = done(
                _run(
                    "scenarios",
                    {
                        "params": p_hash,
                        "gains": g_hash,
                        "horizon": settings["horizon"],
                        "designs": _design_records(columns_only=True),
                    },
                    cache_root,
                    stage_scenarios(
                        params_file,
                        gain_sets,
                        settings["horizon"],
                        workers,
                        lambda label, doc: run_bar.update(1),
                        dask,
                        designs=_claims_designs(),
                    ),
                )
            )
            run_bar.close()
            s_err = done(
                _run(
                    "errata",
                    {
                        "params": p_hash,
                        "gains": g_hash,
                        "scenarios": s_scen.input_hash,
                        "e13_horizon": settings["e13_horizon"],
                    },
                    cache_root,
                    stage_errata(
                        params_file,
                        gain_sets,
                        s_scen.directory,
                        settings["e13_horizon"],
                        settings["horizon"],
                        workers,
                        dask,
                    ),
                )
            )
            s_marg = done(
                _run(
                    "margins",
                    {"params": p_hash, "gains": g_hash, "grid": settings["margins_grid"]},
                    cache_root,
                    stage_margins(params_file, gain_sets, settings["margins_grid"], workers, dask),
                )
            )
            s_ver = done(
                _run(
                    "verification",
                    {
                        "params": p_hash,
                        "gains": g_hash,
                        "grid": settings["verify_grid"],
                        "scenarios": s_scen.input_hash,
                    },
                    cache_root,
                    stage_verification(
                        params_file,
                        gain_sets,
                        settings["verify_grid"],
                        s_scen.directory,
                        workers,
                        dask,
                    ),
                )
            )
            mc_settings = {
                k: settings[k] for k in settings if k.startswith("mc_") or k == "horizon"
            }
            s_mc = done(
                _run(
                    "montecarlo",
                    {"params": p_hash, "gains": g_hash, **mc_settings},
                    cache_root,
                    stage_montecarlo(params_file, gain_sets, mc_settings, workers, dask),
                )
            )
            design_settings = {
                k: settings[k]
                for k in (
                    "horizon",
                    "margins_grid",
                    "designs_mc_runs",
                    "mc_margin_samples",
                    "mc_margin_evals",
                )
            }
            s_des = done(
                _run(
                    "designs",
                    {"params": p_hash, "designs": _design_records(), **design_settings},
                    cache_root,
                    stage_designs(params_file, design_settings, workers),
                )
            )
        side_results = {
            name: done(r if isinstance(r, StageResult) else r.result())
            for name, r in pending.items()
        }
    finally:
        if side is not None:
            side.shutdown(wait=True, cancel_futures=True)
    s_prov, s_diag = side_results["provenance"], side_results["diagram"]
    s_env, s_feas = side_results["envelope"], side_results["feasibility"]
    stages.sort(key=lambda st: plan.index(st.name))
    bar.close()

    assets = Assets(run_dir, self_contained=self_contained)
    sections = [
        section_provenance(s_prov, assets),
        section_diagram(s_diag, assets),
        section_envelope(s_env, assets),
        section_scenarios(s_scen, assets, gain_sets),
        section_claims(s_scen, assets, gain_sets),
        section_margins(s_marg, assets, gain_sets),
        section_verification(s_ver, assets, gain_sets),
        section_montecarlo(s_mc, assets, gain_sets),
        section_feasibility(s_feas, assets),
        section_designs(s_des, assets),
        section_errata(s_err, assets, gain_sets),
    ]
    wall = time.perf_counter() - t_start
    man = manifest(
        params_file, gain_sets, stages, {**settings, "quick": quick, "workers": workers}, wall
    )
    man["notes"] = notes
    write_json(man, run_dir / "manifest.json")
    summary = section_summary(s_scen, s_err, s_marg, s_ver, s_env, gain_sets)
    summary.bullets.extend(mc_summary_bullet(s_mc, g) for g in gain_sets)
    sections.insert(0, summary)
    sections.append(section_manifest(man))
    env = Environment(
        loader=FileSystemLoader(str(resources.files("fahv_analysis.report").joinpath("templates"))),
        autoescape=select_autoescape(["html", "j2"]),
        trim_blocks=True,
        lstrip_blocks=True,
    )
    title = "FAHV robust adaptive DSC: stability and margin report"
    mode = f"QUICK (coarse grids, {settings['horizon']:g}-s horizon)" if quick else "full"
    subtitle = (
        f"fahv-analysis {__version__}, code {man['provenance']['code_fingerprint'][:12]}"
        + ("" if man["git_revision"].startswith("unknown") else f" (git {man['git_revision'][:12]}"
           + (", uncommitted changes)" if man["git_dirty"] else ")"))
        + f"; parameter set {params.name}; gain sets {', '.join(gain_sets)}; {mode} run of "
        f"{man['date']}"
    )  # fmt: skip
    ctx = {
        "title": title,
        "subtitle": subtitle,
        "sections": sections,
        "overview": overview(stages, gain_sets, [s.key for s in sections]),
    }
    (run_dir / "index.html").write_text(
        env.get_template("report.html.j2").render(**ctx), encoding="utf-8"
    )
    md_env = Environment(loader=env.loader, autoescape=False, trim_blocks=True, lstrip_blocks=True)
    (run_dir / "report.md").write_text(
        md_env.get_template("report.md.j2").render(**ctx), encoding="utf-8"
    )
    return run_dir


#: the stages that run in one process, beside the grid studies (``build_report``)
SIDE_STAGES = {
    "provenance": stage_provenance,
    "diagram": stage_diagram,
    "envelope": stage_envelope,
    "feasibility": stage_feasibility,
}


def _side_executor(workers: int, dask: str | None):
    """The process of :data:`SIDE_STAGES` (None: in this process, with ``workers`` 1 and
    no Dask). Spawned, not forked: a forked copy of a process that has run the
    semidefinite programs' solver threads hangs."""
    if workers <= 1 and dask is None:
        return None
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))


def _side_stage(
    name: str,
    inputs: dict[str, Any],
    cache_root: Path,
    args: tuple,
    formats: tuple[str, ...],
) -> StageResult:
    """Run (or reuse) the side stage ``name`` in the side process (``_side_executor``)."""
    from fahv_analysis.console import QUIET, set_verbosity
    from fahv_analysis.figures.style import figure_style

    set_verbosity(QUIET)  # the parent draws the progress
    with figure_style("report", 1, formats):
        return run_stage(name, inputs, cache_root, SIDE_STAGES[name](*args))


def _claims_designs() -> list[str]:
    """The compared designs beyond the paper's (their claims-table columns)."""
    from fahv_analysis.studies.design_comparison import default_designs
    from fahv_analysis.system.closed_loop import DESIGNS

    return [d.design for d in default_designs() if d.design not in DESIGNS]


def _design_records(columns_only: bool = False) -> list[dict[str, Any]]:
    """The compared designs' identities (their files' digests enter the stage hash);
    ``columns_only``: those of :func:`_claims_designs`."""
    from fahv_analysis.studies.design_comparison import default_designs
    from fahv_analysis.system.designs import design_record

    keep = set(_claims_designs()) if columns_only else None
    return [
        design_record(d.design, None) | {"label": d.label}
        for d in default_designs()
        if keep is None or d.design in keep
    ]


# ---------------------------------------------------------------------------------------
# margins
# ---------------------------------------------------------------------------------------


# ---------------------------------------------------------------------------------------
# verification
# ---------------------------------------------------------------------------------------
