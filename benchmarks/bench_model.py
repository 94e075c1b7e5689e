"""Benchmark of the vehicle model and the trim (issue: foundation).

    python benchmarks/bench_model.py

Measures CFM right-hand-side evaluations per second, batched (10 000 states) and single
(one state per call, from Python), the batched complex-step Jacobian, and the full
envelope trim on a 40 x 40 grid. Writes ``benchmarks/results/model.json``.
"""

from __future__ import annotations

import numpy as np
from _timing import best_of, record

from fahv_analysis.model import cfm_jacobians, cfm_rhs, pack_parameters
from fahv_analysis.params import default_parameters
from fahv_analysis.trim import envelope_grid, trim_envelope, trim_level_flight


def main() -> None:
    params = default_parameters()
    p = pack_parameters(params)
    trim = trim_level_flight(7846.0, 85000.0, 0.0, params)
    rng = np.random.default_rng(0)
    n = 10_000
    X = trim.state + rng.normal(size=(n, 11)) * np.array(
        [100, 1000, 0.01, 0.01, 0.01, 0.1, 0.1, 0.1, 1, 1, 1]
    )
    U = np.tile(trim.input, (n, 1))
    cfm_rhs(X, U, p)  # compile
    t_batch = best_of(lambda: cfm_rhs(X, U, p), repeat=7)
    x1, u1 = X[0], U[0]
    t_single = best_of(lambda: cfm_rhs(x1, u1, p), repeat=5, number=2000)
    cfm_jacobians(X[:1000], U[:1000], p)
    t_jac = best_of(lambda: cfm_jacobians(X[:1000], U[:1000], p), repeat=5)
    V, h = envelope_grid(params, 40, 40)
    trim_envelope(V, h, params)  # warm-up (compilation)
    t_env = best_of(lambda: trim_envelope(V, h, params), repeat=3)
    env = trim_envelope(V, h, params)
    data = {
        "rhs_batched_10000_evals_per_s": n / t_batch,
        "rhs_single_evals_per_s": 1.0 / t_single,
        "jacobian_batched_1000_per_s": 1000 / t_jac,
        "envelope_trim_40x40_s": t_env,
        "envelope_trimmable_points": int(env.ok.sum()),
    }
    path = record("model", data)
    for k, v in data.items():
        print(f"{k:36s} {v:.4g}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
