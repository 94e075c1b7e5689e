"""Benchmark: a plug-in design's margins, linearized through its compiled loop or through
its interconnect, side by side in one process.

    python benchmarks/bench_plugin_linearization.py [--grid 6x6] [--design lqr-baseline]

Since the LQR baseline (and any plug-in design whose blocks all have kernels) is
linearized through the compiled loop (complex step,
:func:`fahv_analysis.linear.reduction.plugin_compiled_loop`), the interconnect path
(:mod:`fahv_analysis.linear.generic`: python-control evaluations, Richardson finite
differences) is only the fallback. This script times both in the same process: "generic"
is the fallback forced (``plugin_compiled_loop`` patched to return None in the two modules
that use it, which is exactly the code path of a design without kernels), "compiled" the
default. Timed: :func:`~fahv_analysis.linear.point_margins.point_margins` per point (best
of 3, after a warm-up, at the nominal trim and at three grid trims), and
:func:`~fahv_analysis.studies.envelope_margins.envelope_margins` on a grid (serial, in
memory, best of 2); with ``--worst-case`` the disk-margin search
:func:`~fahv_analysis.studies.montecarlo.worst_case.worst_case_margin` (4 samples and 4
evaluations at p = 0.2, seed 7; time per evaluation). Also records the largest relative
difference between the two paths' margin tables, per point (the same analysis; the
difference is the finite-difference error, large where a central difference straddles a
saturation corner: a command within one step of its limit, where the complex step stays
on the operating point's branch).
With ``--paper`` also the paper's constrained design's envelope margins on the same grid
(once, compiled), for scale. Writes ``benchmarks/results/plugin_linearization_<grid>.json``.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import time

from _timing import best_of, record

from fahv_analysis.linear import generic, linearize
from fahv_analysis.linear.point_margins import point_margins
from fahv_analysis.params import default_parameters
from fahv_analysis.studies.envelope_margins import envelope_margins
from fahv_analysis.system.designs import build_design
from fahv_analysis.trim import envelope_grid, trim_envelope, trim_level_flight


@contextlib.contextmanager
def generic_path():
    """The interconnect fallback forced (as for a design without kernels)."""
    saved = linearize.plugin_compiled_loop, generic.plugin_compiled_loop
    linearize.plugin_compiled_loop = generic.plugin_compiled_loop = lambda cl, breaks=(): None
    try:
        yield
    finally:
        linearize.plugin_compiled_loop, generic.plugin_compiled_loop = saved


def _numbers(rows):
    values = {}
    for r in rows:
        for k, v in r.items():
            if isinstance(v, float) and math.isfinite(v):
                values[(r["point"], r["loop"], k)] = v
    return values


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", default="6x6")
    ap.add_argument("--design", default="lqr-baseline")
    ap.add_argument("--worst-case", action="store_true", help="also time worst_case_margin")
    ap.add_argument("--paper", action="store_true",
                    help="also time the paper's constrained design")  # fmt: skip
    args = ap.parse_args()
    nV, nh = (int(s) for s in args.grid.split("x"))
    params = default_parameters()
    cl = build_design(args.design, params, None, reference="external").closed_loop
    nom = params.nominal
    trims = {"nominal": trim_level_flight(nom.V, nom.h, nom.gamma, params)}
    V, h = envelope_grid(params, nV, nh)
    env = [p for p in trim_envelope(V, h, params, 0.0).points if p.ok]
    for k in (0, len(env) // 2, len(env) - 1):
        trims[f"grid point V={env[k].V:.0f} h={env[k].h:.0f}"] = env[k]
    paths = {"generic": generic_path, "compiled": contextlib.nullcontext}
    per_point: dict[str, dict[str, float]] = {}
    status: dict[str, dict[str, str]] = {}
    for label, trim in trims.items():
        per_point[label], status[label] = {}, {}
        for path, ctx in paths.items():
            with ctx():
                pm = point_margins(cl, trim)  # warm-up (compiles the loops once)
                per_point[label][path] = best_of(lambda t=trim: point_margins(cl, t), 3)
                status[label][path] = pm.status
    envelope: dict[str, float] = {}
    tables = {}
    statuses: dict[str, dict] = {}
    for path, ctx in paths.items():
        best = math.inf
        with ctx():
            for _ in range(2):
                t0 = time.perf_counter()
                run = envelope_margins(params, "paper", args.design, (nV, nh), progress=False)
                best = min(best, time.perf_counter() - t0)
        envelope[path] = best
        tables[path] = _numbers(run.rows)
        statuses[path] = {(r["point"], r["loop"]): r["status"] for r in run.rows}
    if args.paper:  # the paper's design on the same grid, for scale (compiled, as always)
        t0 = time.perf_counter()
        envelope_margins(params, "paper", "constrained", (nV, nh), progress=False)
        envelope["paper constrained (compiled)"] = time.perf_counter() - t0
    worst_case: dict[str, dict[str, float]] = {}
    if args.worst_case:
        from fahv_analysis.studies.montecarlo.worst_case import worst_case_margin

        for path, ctx in paths.items():
            with ctx():
                t0 = time.perf_counter()
                wc = worst_case_margin(0.2, 7, params, "paper", design=args.design, samples=4,
                                       starts=1, max_evals=4)  # fmt: skip
                wall = time.perf_counter() - t0
            n = len(wc.evaluations)
            worst_case[path] = {"wall_s": wall, "evaluations": n, "per_evaluation_s": wall / n,
                                "worst_objective": wc.worst.objective}  # fmt: skip
    a, b = tables["compiled"], tables["generic"]
    common = [k for k in a if k in b and b[k] != 0.0]
    rel = {k: abs(a[k] - b[k]) / abs(b[k]) for k in common}
    by_point: dict[int, float] = {}
    for (point, _loop, _col), r in rel.items():
        by_point[point] = max(by_point.get(point, 0.0), r)
    worst_key = max(rel, key=rel.get, default=None)
    worst_rel = 0.0 if worst_key is None else rel[worst_key]
    status_differs = sorted(
        {k[0]: (statuses["generic"][k], s) for k, s in statuses["compiled"].items()
         if statuses["generic"].get(k) != s}.items()
    )  # fmt: skip
    out = {
        "design": args.design,
        "grid": [nV, nh],
        "how": "one process; generic = plugin_compiled_loop patched to None (the fallback "
        "path: python-control evaluations, Richardson finite differences); compiled = "
        "default (complex step through the generated loop). point_margins best of 3 after "
        "a warm-up; envelope_margins serial, in memory, best of 2. The machine has 2 cores "
        "shared with other sessions: ratios, not absolute times, are what transfers.",
        "point_margins_s": per_point,
        "point_margins_status": status,
        "point_margins_ratio": {k: v["generic"] / v["compiled"] for k, v in per_point.items()},
        "envelope_margins_s": envelope,
        "envelope_margins_ratio": envelope["generic"] / envelope["compiled"],
        "envelope_margins_repeats": "generic, compiled: best of 2; paper: once",
        "worst_case_margin": worst_case,
        "table_numbers_compared": len(common),
        "table_numbers_only_in_one": len(set(a) ^ set(b)),
        "table_max_relative_difference": worst_rel,
        "table_max_relative_difference_at": None if worst_key is None else list(worst_key),
        "status_differs": {
            str(k): {"generic": g, "compiled": c} for k, (g, c) in status_differs
        },  # fmt: skip
        "table_max_relative_difference_by_point": {str(k): v for k, v in sorted(by_point.items())},
    }
    written = record(f"plugin_linearization_{nV}x{nh}", out)
    for label, v in per_point.items():
        print(f"point_margins {label}: generic {v['generic'] * 1e3:.0f} ms, compiled "
              f"{v['compiled'] * 1e3:.0f} ms ({v['generic'] / v['compiled']:.1f}x)")  # fmt: skip
    if "paper constrained (compiled)" in envelope:
        print(f"envelope_margins {nV}x{nh} paper constrained: "
              f"{envelope['paper constrained (compiled)']:.2f} s")  # fmt: skip
    print(f"envelope_margins {nV}x{nh}: generic {envelope['generic']:.2f} s, compiled "
          f"{envelope['compiled']:.2f} s ({out['envelope_margins_ratio']:.1f}x)")  # fmt: skip
    for which, v in worst_case.items():
        print(f"worst_case_margin {which}: {v['per_evaluation_s']:.2f} s per evaluation "
              f"({v['evaluations']} evaluations, worst {v['worst_objective']:.6g})")  # fmt: skip
    print(f"status differs at points {status_differs}")
    print(f"tables: {len(common)} numbers, max relative difference {worst_rel:.2e} "
          f"at {worst_key}; by point {out['table_max_relative_difference_by_point']}; "
          f"wrote {written}")  # fmt: skip


if __name__ == "__main__":
    main()
