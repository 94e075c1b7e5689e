"""``fahv verify``: Lyapunov certificates, ultimate bounds, the paper's bound."""

from __future__ import annotations

import argparse
import json
import math

from fahv_analysis.cli.common import (
    BOUND_REASON,
    MAX_BOUND,
    MAX_RBF_BASIS_VALUES,
    PEAK_NAMES,
    CommandFailed,
    add_common_options,
    add_design_arg,
    add_executor_args,
    add_gains_arg,
    check_design_gains,
    grid_type,
    int_type,
    is_plugin_design,
    load_gain_set,
    load_gain_set_named,
    load_params,
    make_out_dir,
    number_type,
)
from fahv_analysis.errors import BadInput


def _float_list(text: str) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r}"
        ) from None
    return vals


def _eta_bounds(text: str) -> list[float]:
    """``E1,E2,E3`` or ``E1,E2,E3,D1,D2,D3``: finite numbers >= 0."""
    vals = _float_list(text)
    if len(vals) not in (3, 6):
        raise argparse.ArgumentTypeError(
            f"expected 3 bounds of |eta_i - eta_i*| or 6 (and |eta_i'|), got {len(vals)} in "
            f"{text!r}"
        )
    if not all(math.isfinite(v) and v >= 0 for v in vals):
        raise argparse.ArgumentTypeError(f"bounds must be finite and >= 0, got {text!r}")
    if max(vals) > MAX_BOUND:
        raise argparse.ArgumentTypeError(
            f"{text!r} is too large: bounds at most {MAX_BOUND:g} ({BOUND_REASON})"
        )
    return vals


def _peaks(text: str) -> dict[str, float]:
    """``z_V=..,z_h=..,S_gamma=..``: known names, finite numbers >= 0, each once."""
    out: dict[str, float] = {}
    for part in text.split(","):
        name, sep, value = part.partition("=")
        name = name.strip()
        if not sep:
            raise argparse.ArgumentTypeError(f"peaks look like z_V=1.2,z_h=40, got {text!r}")
        if name not in PEAK_NAMES:
            raise argparse.ArgumentTypeError(
                f"unknown peak {name!r} in {text!r}; expected names {', '.join(PEAK_NAMES)}"
            )
        if name in out:
            raise argparse.ArgumentTypeError(f"peak {name!r} given twice in {text!r}")
        try:
            out[name] = float(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"peak {name!r}: {value!r} is not a number") from None
        if not (math.isfinite(out[name]) and 0 <= out[name] <= MAX_BOUND):
            raise argparse.ArgumentTypeError(
                f"peak {name!r}: expected a finite number from 0 to {MAX_BOUND:g}, got {value!r}"
            )
    return out


def _recheck(args: argparse.Namespace) -> int:
    # no cvxpy here: the recheck is solver-free
    from fahv_analysis.io import to_jsonable
    from fahv_analysis.verification.certificates import recheck_certificate_file

    res = recheck_certificate_file(args.recheck)
    if args.json:
        print(
            json.dumps(
                to_jsonable(
                    {
                        "path": res.path,
                        "status": res.status,
                        "kind": res.kind,
                        "reason": res.reason,
                        "claims": res.claims,
                    }
                ),
                indent=2,
            )
        )
    elif res.ok:
        claims = ", ".join(f"{k} = {v}" for k, v in res.claims.items())
        print(f"{res.path}: {res.kind} certificate holds ({claims})")
    if res.status == "fails":
        raise CommandFailed(res.reason)
    if res.status == "invalid":
        raise BadInput(res.reason)
    return 0


def cmd_verify(args: argparse.Namespace) -> int:
    """``fahv verify``: certificates at the nominal trim (and a grid), or a recheck."""
    from fahv_analysis.io import to_jsonable
    from fahv_analysis.provenance import provenance

    if args.recheck is not None:
        given = [
            opt
            for opt, value in (
                ("--grid", args.grid),
                ("--dask", args.dask),
                ("--eta-bounds", args.eta_bounds),
                ("--c-alpha", args.c_alpha),
                ("--c-Q", args.c_Q),
                ("--peaks", args.peaks),
                ("--out", args.out),
                ("--params", args.params),
            )
            if value is not None
        ]
        if given:
            raise BadInput(
                f"--recheck re-verifies a stored certificate and takes no other input: "
                f"{', '.join(given)} cannot be combined with it"
            )
        return _recheck(args)
    from fahv_analysis.simulation.scenarios import plugin_gains
    from fahv_analysis.studies.verification_study import run_verification

    params = load_params(args)
    plugin = is_plugin_design(args.design)
    check_design_gains(args, params, args.design)
    # a plug-in design is certified against the same disturbance allowance (the RBF
    # errors of the paper's networks) as the paper's design: the same uncertainty
    gains = load_gain_set_named("paper") if plugin else load_gain_set(args)
    design_gains = plugin_gains(args.gains) if plugin else gains
    net = gains.networks
    centres = int(max(net.centres_V, net.grid_gamma_alpha**2, net.grid_gamma_alpha_Q**3))
    if args.rbf_samples * centres > MAX_RBF_BASIS_VALUES:
        raise BadInput(
            f"--rbf-samples {args.rbf_samples} is too many for networks of {centres} centres: "
            f"at most {MAX_RBF_BASIS_VALUES // centres} (the fit holds a samples x centres "
            f"matrix, at most {MAX_RBF_BASIS_VALUES:.0e} values = "
            f"{MAX_RBF_BASIS_VALUES * 8 / 2**30:.1f} GiB)"
        )
    out = make_out_dir(args, "verify")
    designs = (
        ["constrained", "constrained-linear", "unconstrained"]
        if args.design == "all"
        else [args.design]
    )
    from fahv_analysis.figures import save_figure

    study = run_verification(
        out,
        params,
        gains,
        designs,
        design_gains=design_gains,
        origin=provenance(params=params, gains=gains),
        rbf_samples=args.rbf_samples,
        rbf_corridor=args.rbf_corridor,
        flexible_deviation=args.eta_bounds,
        c_alpha=args.c_alpha,
        c_Q=args.c_Q,
        peaks=args.peaks,
        grid=args.grid,
        workers=args.workers,
        dask=args.dask,
        save_figure=save_figure,
    )
    summary = study.summary
    if args.json:
        print(json.dumps(to_jsonable(summary), indent=2))
    else:
        for design, nv in study.nominal.items():
            _print_nominal(nv)
            if design in study.grids:
                g = summary["designs"][design]["grid"]
                gdir = study.grid_dirs[design]
                print(
                    f"  grid {args.grid[0]}x{args.grid[1]}: "
                    f"{g['points_with_model']} points with a model, "
                    f"{g['points_certified']} certified, CQLF regions of sizes {g['regions']}"
                    f" ({g['points_without_model']} points without a model, reasons in "
                    f"{gdir / 'grid_summary.json'})"
                )
        print(f"wrote {len(summary['files'])} files under {out}")
    if study.failures:
        raise CommandFailed("; ".join(study.failures))
    return 0


def _print_nominal(nv) -> None:
    print(f"{nv.design} at the nominal trim (V = {nv.point.V:g} ft/s, h = {nv.point.h:g} ft):")
    if not nv.point.ok:
        print(f"  no model: {nv.point.reason}")
        return
    lc = nv.lyapunov
    if lc is not None:
        status = "certified" if lc.ok else f"NOT certified: {lc.reason}"
        print(
            f"  decay certificate: eps = {lc.eps:.6g} 1/s vs -max Re lambda = "
            f"{min(lc.spectral_decay_rates):.6g} 1/s ({status})"
        )
    el = nv.ellipsoid
    if el is not None:
        ins = ", ".join(f"{n} <= {w:.4g}" for n, w in zip(el.input_names, el.wbar, strict=True))
        print(f"  invariant ellipsoid ({el.norm}, w: {ins}):")
        for name, b in el.bounds.items():
            off = nv.point.offsets.get(name, 0.0)
            ref = el.worst_case.get(name)
            extra = f"  (worst case of the linear model {ref:.4g}: bound / worst = " + (
                f"{b / ref:.3g})" if ref else "n/a)"
            )
            print(f"    |{name} - ({off:.4g})| <= {b:.6g}{extra if ref is not None else ''}")
        if not el.ok:
            print(f"    NOT verified: {el.reason}")
    pb = nv.paper
    if pb is not None:
        held = [c.name for c in pb.conditions if c.holds]
        failed = [c.name for c in pb.conditions if not c.holds]
        print(
            f"  paper's bound (88), (91): eps = {pb.eps:.4g} (limited by {pb.eps_limiting}), "
            f"C = {pb.C:.6g}, sqrt(C/eps) = {pb.sqrt_C_over_eps:.6g}"
        )
        print(f"    gain conditions hold: {held}; fail: {failed or 'none'}")
    for c in nv.ellipsoid_vs_peaks:
        print(
            f"    ellipsoid vs simulated peak of {c.output}: {c.absolute_bound:.4g} vs "
            f"{c.peak:.4g}: {c.verdict}"
        )
    for c in nv.paper_vs_peaks:
        print(
            f"    paper's bound vs simulated peak of {c.output}: bound / peak = "
            f"{c.conservatism:.3g} ({'holds' if c.holds else 'violated'})"
        )
    for n in nv.notes:
        print(f"  note: {n}")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``fahv verify`` to the sub-command parsers."""
    p = sub.add_parser(
        "verify",
        help="Lyapunov certificates, ultimate bounds and the paper's bound",
        description="Certify the linearized closed loop at the nominal trim (Lyapunov decay "
        "rate eps [1/s], invariant ellipsoid bounds on z_V [ft/s], z_h [ft], S_gamma [rad] "
        "for unknown inputs of the size of the RBF errors [ft/s^2, rad/s, rad/s^2]), "
        "evaluate the paper's bound (88), (91), optionally over an envelope grid "
        "(per-point certificates and regions with a common Lyapunov function), and write "
        "the certificates as JSON. --recheck FILE re-verifies a stored certificate without "
        "any solver (exit 0 holds, 1 does not hold, 2 unreadable or tampered).",
    )
    add_design_arg(p, "constrained", "all", help_default="all: the paper's three designs")
    add_gains_arg(p)
    p.add_argument(
        "--grid",
        type=grid_type("verify"),
        default=None,
        metavar="NVxNH",
        help="also certify an envelope grid (V points x h points over Table 1)",
    )
    p.add_argument(
        "--recheck", metavar="FILE", default=None, help="re-verify a stored certificate file"
    )
    p.add_argument(
        "--eta-bounds",
        type=_eta_bounds,
        default=None,
        metavar="E1,E2,E3[,D1,D2,D3]",
        help="simulated bounds of |eta_i - eta_i*| [-] (and |eta_i'| [1/s]): flexible modes "
        "become a bounded perturbation of the rigid loop (default: kept in the model)",
    )
    p.add_argument(
        "--c-alpha",
        type=number_type("nonnegative", "rad/s^2", upper=MAX_BOUND, reason=BOUND_REASON),
        default=None,
        help="bound of |d alpha_d_bar/dt| [rad/s^2]",
    )
    p.add_argument(
        "--c-Q",
        type=number_type("nonnegative", "rad/s^3", upper=MAX_BOUND, reason=BOUND_REASON),
        default=None,
        help="bound of |d Q_d_bar/dt| [rad/s^3]",
    )
    p.add_argument(
        "--peaks",
        type=_peaks,
        default=None,
        metavar="z_V=..,z_h=..,S_gamma=..",
        help="simulated peaks max|z_V| [ft/s], max|z_h| [ft], max|S_gamma| [rad] to compare",
    )
    p.add_argument(
        "--rbf-samples",
        type=int_type(10),
        default=200_000,
        metavar="N",
        help="validation samples of the RBF error estimate (default 200000)",
    )
    p.add_argument(
        "--rbf-corridor",
        action="store_true",
        help="sample the RBF error only inside the qbar/Mach corridor (200-2200 psf, "
        "Mach 7-12) instead of the whole admissible box of Table 1",
    )
    add_executor_args(p, workers_help="worker processes of --grid (default 1)")
    add_common_options(p, json_flag=True)
    p.set_defaults(func=cmd_verify)
