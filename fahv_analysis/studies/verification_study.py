"""The verification study (``fahv verify``, the report's verification stage): one
orchestration of the certificates at the nominal trim and over an envelope grid.

:func:`run_verification` estimates the RBF approximation errors
(:func:`~fahv_analysis.verification.pipeline.default_rbf_errors`), verifies every design
at the nominal trim (:func:`~fahv_analysis.verification.pipeline.verify_nominal`: decay
certificate, invariant ellipsoid, the paper's bound), optionally certifies an envelope
grid (:func:`~fahv_analysis.studies.verification_grid.verify_grid`: per-point
certificates and regions with a common quadratic Lyapunov function), writes every
verified certificate as a self-checking JSON file
(:mod:`fahv_analysis.verification.certificates`) and, on request, re-checks each written
file without a solver.

Files in ``out`` (the layout of ``fahv verify --out``; ``<label>`` is
:func:`~fahv_analysis.system.designs.design_label` of the design)::

    rbf_error.json
    lyapunov_<label>_nominal.json
    ellipsoid_<label>_nominal_<output>.json
    grid_<label>/lyapunov_<point>.json, cqlf_region_<k>.json, grid_summary.json,
        grid.store.jsonl, cqlf_regions.<fmt> (the region map, when a figure saver is given)
    verify_summary.json

The region map is drawn here (:func:`fahv_analysis.verification.figures.region_map_figure`)
and saved by the caller's ``save_figure`` (figures are a layer above the studies).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fahv_analysis.io import ensure_dir, write_json
from fahv_analysis.params import ParameterSet, parameter_hash
from fahv_analysis.params.gains import GainSet
from fahv_analysis.studies.verification_grid import verify_grid
from fahv_analysis.system.designs import design_label
from fahv_analysis.verification import pipeline
from fahv_analysis.verification.certificates import (
    RecheckResult,
    ellipsoid_document,
    lyapunov_document,
    recheck_certificate_file,
    write_certificate,
)
from fahv_analysis.verification.pipeline import GridVerification, NominalVerification
from fahv_analysis.verification.rbf_error import RBFErrorReport

#: ``save_figure(fig, stem) -> paths written``
FigureSaver = Callable[[Any, Path], list[Path]]


@dataclass
class VerificationStudyResult:
    """What :func:`run_verification` verified and wrote.

    Attributes
    ----------
    directory : Path
        The output directory.
    rbf : RBFErrorReport
        The RBF approximation errors (the disturbance allowance of the ellipsoids).
    nominal : dict
        ``design -> NominalVerification`` at the nominal trim, in the order verified.
    grids : dict
        ``design -> GridVerification`` for every design certified over the grid.
    grid_dirs : dict
        ``design -> Path`` of its grid directory.
    certificates : list of Path
        Every certificate file written (nominal and grid), in writing order.
    files : list of Path
        Every file written, ``verify_summary.json`` last.
    rechecks : list of RecheckResult
        The solver-free re-check of each certificate file (empty unless requested).
    summary : dict
        The content of ``verify_summary.json``.
    failures : list of str
        ``"<design>: <reason>"`` for every design not verified at the nominal trim.
    """

    directory: Path
    rbf: RBFErrorReport
    nominal: dict[str, NominalVerification] = field(default_factory=dict)
    grids: dict[str, GridVerification] = field(default_factory=dict)
    grid_dirs: dict[str, Path] = field(default_factory=dict)
    certificates: list[Path] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)
    rechecks: list[RecheckResult] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Every design is verified at the nominal trim and every re-check holds."""
        return not self.failures and all(r.ok for r in self.rechecks)

    @property
    def reason(self) -> str:
        """Why not ok (empty when ok)."""
        bad = [r.reason for r in self.rechecks if not r.ok]
        return "; ".join(self.failures + bad)


def _grid_summary(gv: GridVerification) -> dict[str, Any]:
    return gv.regions.summary() | {
        "not_trimmed_or_no_model": {p.name: p.reason for p in gv.models.points if not p.ok},
        "points_certified": sum(1 for c in gv.certificates.values() if c.ok),
    }


def run_verification(
    out: str | Path,
    params: ParameterSet,
    gains: GainSet,
    designs: Sequence[str],
    *,
    design_gains: Any = None,
    origin: dict[str, Any],
    rbf_samples: int = 200_000,
    rbf_corridor: bool = False,
    flexible_deviation: Sequence[float] | None = None,
    c_alpha: float | None = None,
    c_Q: float | None = None,
    peaks: dict[str, float] | None = None,
    grid: tuple[int, int] | None = None,
    grid_designs: Sequence[str] | None = None,
    workers: int = 1,
    dask: str | None = None,
    save_figure: FigureSaver | None = None,
    recheck: bool = False,
) -> VerificationStudyResult:
    """Certificates at the nominal trim (and over a grid) of ``designs``, written to ``out``.

    Parameters
    ----------
    out : str or Path
        Output directory (created).
    params : ParameterSet
        Vehicle parameters.
    gains : GainSet
        Gains whose RBF networks give the disturbance allowance (the RBF errors), and
        whose name and file the certificates record.
    designs : sequence of str
        Designs verified at the nominal trim (paper designs or plug-in specs).
    design_gains : GainSet or mapping, optional
        The gains the designs are built with (default ``gains``; a plug-in design's own).
    origin : dict
        The provenance block (:func:`fahv_analysis.provenance.provenance`) of every file.
    rbf_samples : int
        Validation samples of the RBF error estimate.
    rbf_corridor : bool
        Sample the RBF error only inside the qbar/Mach corridor.
    flexible_deviation : sequence of float, optional
        Bounds of ``|eta_i - eta_i*|`` [-] (and ``|eta_i'|`` [1/s]): the flexible modes
        become a bounded perturbation of the rigid loop.
    c_alpha : float, optional
        Bound of ``|d alpha_d_bar/dt|`` [rad/s^2].
    c_Q : float, optional
        Bound of ``|d Q_d_bar/dt|`` [rad/s^3].
    peaks : dict, optional
        Simulated peaks ``z_V`` [ft/s], ``z_h`` [ft], ``S_gamma`` [rad] to compare with.
    grid : (int, int), optional
        Grid size (V points x h points over Table 1); ``None``: nominal trim only.
    grid_designs : sequence of str, optional
        Designs certified over the grid (default: all of ``designs``).
    workers : int
        Processes of the grid (or Dask workers).
    dask : str, optional
        ``"local"`` or ``tcp://HOST:PORT``: run the grid on ``dask.distributed``.
    save_figure : callable, optional
        ``save_figure(fig, stem) -> paths``: saves the region map of each grid
        (``None``: no figure).
    recheck : bool
        Re-check every certificate file written, without a solver.

    Returns
    -------
    VerificationStudyResult
    """
    out = ensure_dir(Path(out))
    design_gains = gains if design_gains is None else design_gains
    grid_designs = list(designs) if grid_designs is None else list(grid_designs)
    meta_base = {
        "params": params.name,
        "params_hash": parameter_hash(params),
        "provenance": origin,
        "gains": gains.name,
        "point": {
            "V_ftps": params.nominal.V,
            "h_ft": params.nominal.h,
            "gamma_rad": params.nominal.gamma,
        },
    }
    # through the module: a replacement of the pipeline's functions (tests) reaches here
    rbf = pipeline.default_rbf_errors(
        params, gains, n_validation=rbf_samples, corridor=rbf_corridor
    )
    res = VerificationStudyResult(out, rbf)
    res.files.append(write_json(rbf.summary() | {"provenance": origin}, out / "rbf_error.json"))
    summary: dict[str, Any] = {
        "rbf_error": {
            k: {"delta_m": f.delta_m, "w_norm": f.w_norm, "unit": f.unit}
            for k, f in rbf.fits.items()
        },
        "designs": {},
        "files": [],
        "provenance": origin,
    }

    def certificate(doc: dict[str, Any], path: Path) -> None:
        res.certificates.append(write_certificate(doc, path))
        res.files.append(path)

    for design in designs:
        nv = pipeline.verify_nominal(
            design,
            params,
            design_gains,
            rbf,
            flexible_deviation=flexible_deviation,
            c_alpha=c_alpha,
            c_Q=c_Q,
            peaks=peaks,
        )
        res.nominal[design] = nv
        meta = meta_base | {"design": design}
        label = design_label(design)
        if nv.lyapunov is not None and nv.lyapunov.ok:
            removed = nv.point.model.removed if nv.point.model else {}
            certificate(
                lyapunov_document(nv.lyapunov, meta | {"removed_states": removed}),
                out / f"lyapunov_{label}_nominal.json",
            )
        if nv.ellipsoid is not None:
            notes = nv.disturbance.notes if nv.disturbance else []
            for ell in nv.ellipsoid.ellipsoids:
                if ell.check.ok:
                    certificate(
                        ellipsoid_document(nv.ellipsoid, ell, meta | {"disturbance_notes": notes}),
                        out / f"ellipsoid_{label}_nominal_{ell.optimized_for}.json",
                    )
        summary["designs"][design] = nv.summary()
        if not nv.ok:
            res.failures.append(f"{design}: {nv.reason}")
        if grid is None or design not in grid_designs:
            continue
        gdir = ensure_dir(out / f"grid_{label}")
        res.grid_dirs[design] = gdir
        gv = verify_grid(
            design, params, design_gains, *grid, workers=workers, dask=dask, store_dir=gdir
        )
        res.grids[design] = gv
        for idx, cert in gv.certificates.items():
            if cert.ok:
                pt = next(p for p in gv.models.points if p.index == idx)
                m = meta | {"point": {"V_ftps": pt.V, "h_ft": pt.h}, "grid_index": list(idx)}
                certificate(lyapunov_document(cert, m), gdir / f"lyapunov_{pt.name}.json")
        for k, reg in enumerate(gv.regions.regions):
            members = [list(p) for p in gv.regions.members[k]]
            certificate(
                lyapunov_document(reg, meta | {"grid_members": members}),
                gdir / f"cqlf_region_{k}.json",
            )
        if save_figure is not None:
            from fahv_analysis.verification.figures import region_map_figure

            fig = region_map_figure(
                gv.regions,
                f"{design}, {params.name}, gains {gains.name}",
                {i: c.eps for i, c in gv.certificates.items() if c.ok},
            )
            res.files += save_figure(fig, gdir / "cqlf_regions")
        res.files.append(write_json(gv.summary(), gdir / "grid_summary.json"))
        summary["designs"][design]["grid"] = _grid_summary(gv)
    if recheck:
        res.rechecks = [recheck_certificate_file(f) for f in res.certificates]
    summary["files"] = [str(f) for f in res.files]
    res.files.append(write_json(summary, out / "verify_summary.json"))
    summary["files"].append(str(out / "verify_summary.json"))
    res.summary = summary
    return res
