"""The first command after ``pip install`` against a warm one (issue 15, numba's cache).

    python benchmarks/bench_first_run.py [--src .] [--deps /work/venv]

Builds the wheel of ``--src``, then, with a new empty ``FAHV_CACHE_DIR`` (nothing cached
on this machine):

- venv A: a fresh virtual environment, ``pip install`` of the wheel (dependencies from
  ``--deps`` through a ``.pth`` file), ``fahv simulate --scenario 1 --case I --horizon 1``
  twice: the first compiles every kernel (a new machine), the second is warm;
- venv B: another fresh virtual environment, the same wheel, the same cache directory,
  the same command twice: the first command after a reinstall of code that has run on
  this machine before (a new venv, a CI job with a cached ``~/.cache``).

Results are merged into ``benchmarks/results/wall_times.json`` under
``first_run_after_install``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import RESULTS, machine  # noqa: E402

COMMAND = ["simulate", "--scenario", "1", "--case", "I", "--horizon", "1", "-q"]


def _venv(root: Path, deps_python: str, wheel: Path) -> Path:
    subprocess.run([sys.executable, "-m", "venv", str(root)], check=True)
    py = root / "bin" / "python"
    purelib = "import sysconfig; print(sysconfig.get_paths()['purelib'])"
    shared = subprocess.run([deps_python, "-c", purelib], capture_output=True, text=True)
    mine = subprocess.run([str(py), "-c", purelib], capture_output=True, text=True)
    Path(mine.stdout.strip(), "_shared_deps.pth").write_text(shared.stdout.strip() + "\n")
    subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", str(wheel)], check=True)
    return root / "bin" / "fahv"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--src", default=str(Path(__file__).resolve().parents[1]))
    ap.add_argument("--deps", default="/work/venv", help="venv holding the dependencies")
    args = ap.parse_args()
    deps_python = str(Path(args.deps) / "bin" / "python")
    tmp = Path(tempfile.mkdtemp(prefix="fahv-first-run-"))
    try:
        whl_dir = tmp / "wheel"
        subprocess.run(
            [deps_python, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation"]
            + ["-w", str(whl_dir), args.src],
            check=True,
        )
        wheel = next(whl_dir.glob("*.whl"))
        env = {**os.environ, "FAHV_CACHE_DIR": str(tmp / "cache")}
        env.pop("NUMBA_CACHE_DIR", None)
        runs: dict[str, list[float]] = {}
        for label in ("A", "B"):
            fahv = _venv(tmp / f"venv{label}", deps_python, wheel)
            runs[label] = []
            for i in range(2):
                out = tmp / f"out{label}{i}"
                t0 = time.perf_counter()
                subprocess.run(
                    [str(fahv), *COMMAND, "--out", str(out)], env=env, cwd=tmp, check=True
                )
                runs[label].append(round(time.perf_counter() - t0, 3))
                print(f"venv {label} run {i + 1}: {runs[label][-1]:.1f} s", flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    path = RESULTS / "wall_times.json"
    doc = json.loads(path.read_text()) if path.is_file() else {}
    doc["first_run_after_install"] = {
        "machine": machine(),
        "command": ["fahv", *COMMAND],
        "new_machine_first_s": runs["A"][0],
        "new_machine_second_s": runs["A"][1],
        "reinstall_first_s": runs["B"][0],
        "reinstall_second_s": runs["B"][1],
    }
    RESULTS.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=2) + "\n")
    print(f"written {path}")


if __name__ == "__main__":
    main()
