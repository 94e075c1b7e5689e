"""A compiled loop pickles (it travels to the workers of a batch): the round trip, in
this process and in a fresh interpreter, gives the identical right-hand side."""

from __future__ import annotations

import pickle
import subprocess
import sys

import numpy as np
import pytest

from fahv_analysis.system.compiled import compile_closed_loop

from ..helpers import subprocess_env


@pytest.fixture(scope="module")
def loop_and_point(closed_loops, nominal_trim):
    cl = closed_loops[("constrained", "step")]
    cc = compile_closed_loop(cl, breaks=("phi",))
    x = cl.initial_state(nominal_trim.state, sigma_phi=0.01, sigma_delta_e=-0.02)
    x = x * (1 + 1e-3 * np.sin(np.arange(len(x))))  # off the equilibrium
    u = np.concatenate([cl.default_input(nominal_trim.state), [0.1]])
    return cc, x, u


def test_a_pickled_loop_evaluates_identically(loop_and_point):
    cc, x, u = loop_and_point
    back = pickle.loads(pickle.dumps(cc))
    assert back.source == cc.source and back.breaks == ("phi",)
    assert back.state_names == cc.state_names
    np.testing.assert_array_equal(back.p, cc.p)
    f0, s0 = cc.evaluate(x, u)
    f1, s1 = back.evaluate(x, u)
    assert f0.tobytes() == f1.tobytes() and s0.tobytes() == s1.tobytes()
    np.testing.assert_array_equal(back.modes_at(x, u), cc.modes_at(x, u))


def test_a_pickled_loop_evaluates_identically_in_a_fresh_interpreter(loop_and_point, tmp_path):
    cc, x, u = loop_and_point
    blob = tmp_path / "loop.pkl"
    blob.write_bytes(pickle.dumps((cc, x, u)))
    code = (
        "import pickle, sys\n"
        f"cc, x, u = pickle.loads(open({str(blob)!r}, 'rb').read())\n"
        "f, s = cc.evaluate(x, u)\n"
        "sys.stdout.write((f.tobytes() + s.tobytes()).hex())\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code],
        env=subprocess_env(),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    f, s = cc.evaluate(x, u)
    assert bytes.fromhex(proc.stdout) == f.tobytes() + s.tobytes()
