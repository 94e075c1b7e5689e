"""Where a result came from: its input files, the package version and the code.

Every result document the package writes (``fahv trim --json``, ``envelope_summary.json``,
a run's ``metrics.json``, ``rbf_error.json``, ``campaign.json``, the margins files,
``verify_summary.json``, certificates, the report's ``manifest.json``) carries one block
built by :func:`provenance`::

    "provenance": {
      "package": "fahv-analysis",
      "package_version": "0.1.0",
      "code_fingerprint": "<SHA-256 of the package's source and data files>",
      "code_location": "<directory of the imported fahv_analysis>",
      "parameters": {"name": ..., "source": "shipped default parker2007-representative",
                     "path": ..., "sha256": "<SHA-256 of the file's bytes>",
                     "values_sha256": ..., "values_match_file": true},
      "gains": {"paper": {"name": "paper", "source": "shipped paper", "path": ...,
                          "sha256": ..., "values_sha256": ..., "values_match_file": true}},
      "scenarios": {"source": "shipped scenarios", "path": ..., "sha256": ...}
    }

``source`` is ``"shipped default <name>"`` / ``"shipped <name>"`` for a file shipped in
the package, ``"file"`` for a user's file (``path`` absolute) and ``"in memory"`` for a
set that was built without a file. ``values_match_file`` is false when the values were
changed after loading (:func:`~fahv_analysis.params.schema.replace_values` keeps the file
name): the file's hash then does not describe the values, ``values_sha256`` does. Keys
that a result does not depend on (no gains for a trim) are left out.

:func:`code_fingerprint` hashes the files of the *imported* packages ``fahv_analysis`` and
``fahv_analysis.verification`` (located through the import system, so it is the same
whether they run from a checkout, where ``verification/`` sits at the top of the
repository, or from site-packages): every resumable store (scenario batches, envelope
margins, Monte Carlo campaigns, report stages) keys its results by it, so a change to any
source or data file recomputes instead of resuming results made by other code.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import json
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from fahv_analysis import __version__

#: the packages whose files make up the code fingerprint
CODE_PACKAGES = ("fahv_analysis", "fahv_analysis.verification")
#: files under a package directory that are not code (caches, compiled files)
_SKIP_SUFFIXES = (".pyc", ".pyo", ".nbi", ".nbc")


def package_directory(package: str) -> Path:
    """Directory of an importable package (found without importing it).

    Parameters
    ----------
    package : str
        Top-level package name.

    Raises
    ------
    ModuleNotFoundError
        When the package cannot be found.
    """
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        raise ModuleNotFoundError(f"package {package!r} not found")
    return Path(next(iter(spec.submodule_search_locations))).resolve()


def package_files(package: str) -> Iterator[tuple[str, Path]]:
    """Source and data files of a package, sorted: ``(name, path)`` with ``name`` the
    package's dotted name as a path followed by the file's path inside the package
    directory (``fahv_analysis/trim.py``, ``fahv_analysis/verification/checks.py``), so
    the names are the same in a checkout and in site-packages.

    Left out: ``__pycache__`` directories, compiled and numba cache files
    (``.pyc``, ``.nbi``, ``.nbc``) and hidden files.
    """
    root = package_directory(package)
    prefix = package.replace(".", "/")
    for path in sorted(root.rglob("*")):
        rel = path.relative_to(root)
        if not path.is_file() or "__pycache__" in rel.parts:
            continue
        if path.suffix in _SKIP_SUFFIXES or any(p.startswith(".") for p in rel.parts):
            continue
        yield f"{prefix}/{rel.as_posix()}", path


@functools.cache
def code_fingerprint() -> str:
    """SHA-256 over the names and bytes of every source and data file of ``fahv_analysis``
    and ``fahv_analysis.verification`` as imported (:func:`package_files`); computed once
    per process.

    A stored result is resumed only by the code that made it: any edit of a source file,
    a shipped parameter, gain or scenario file or a template changes the fingerprint.
    """
    files: dict[str, Path] = {}
    for package in CODE_PACKAGES:  # installed, the second lies inside the first
        files.update(package_files(package))
    h = hashlib.sha256()
    for name, path in sorted(files.items()):
        data = path.read_bytes()
        h.update(f"{name}\0{len(data)}\0".encode())
        h.update(data)
    return h.hexdigest()


def file_sha256(path: str | Path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve()
    except OSError:
        return False


def _file_fields(source_file: str | None, shipped: dict[str, Path], label: str) -> dict[str, Any]:
    """``source``, ``path`` and ``sha256`` of a set read from ``source_file``."""
    path = Path(source_file) if source_file else None
    if path is None or not path.is_file():
        return {"source": "in memory", "path": None, "sha256": None}
    for name, shipped_path in shipped.items():
        if _same_file(path, shipped_path):
            return {
                "source": f"{label}{name}",
                "path": str(path.resolve()),
                "sha256": file_sha256(path),
            }
    return {"source": "file", "path": str(path.resolve()), "sha256": file_sha256(path)}


def parameters_record(params: Any = None) -> dict[str, Any]:
    """Provenance of a vehicle parameter set.

    Parameters
    ----------
    params : ParameterSet, str, Path or None
        The set, or its file (``None``: the shipped default set).
    """
    from fahv_analysis.params import (
        DEFAULT_SET,
        load_parameters,
        parameter_hash,
        shipped_parameter_file,
    )

    if params is None or isinstance(params, str | Path):
        params = load_parameters(params)
    rec: dict[str, Any] = {"name": params.name}
    shipped = {DEFAULT_SET: shipped_parameter_file()}
    rec.update(_file_fields(params.source_file, shipped, "shipped default "))
    rec["values_sha256"] = parameter_hash(params)
    if rec["path"] is not None:
        from_file = parameter_hash(load_parameters(rec["path"]))
        rec["values_match_file"] = from_file == rec["values_sha256"]
    return rec


def _gains_hash(gains: Any) -> str:
    from fahv_analysis.params.gains import gains_to_mapping

    text = json.dumps(gains_to_mapping(gains), sort_keys=True, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def gains_record(gains: Any) -> dict[str, Any]:
    """Provenance of a controller gain set.

    Parameters
    ----------
    gains : GainSet, str or Path
        The set, a shipped name (``paper``, ``retuned``) or a gain file.
    """
    from fahv_analysis.params.gains import SHIPPED_GAINS, load_gains, shipped_gain_file

    if isinstance(gains, str | Path):
        gains = load_gains(gains)
    rec: dict[str, Any] = {"name": gains.name}
    shipped = {name: shipped_gain_file(name) for name in SHIPPED_GAINS}
    rec.update(_file_fields(gains.source_file, shipped, "shipped "))
    rec["values_sha256"] = _gains_hash(gains)
    if rec["path"] is not None:
        rec["values_match_file"] = _gains_hash(load_gains(rec["path"])) == rec["values_sha256"]
    return rec


def scenarios_record(path: str | Path | None = None) -> dict[str, Any]:
    """Provenance of the scenario definitions (``None``: the shipped ``scenarios.toml``)."""
    from importlib import resources

    # the path of scenarios.scenario_file(), without importing the simulation code
    shipped = Path(str(resources.files("fahv_analysis.params").joinpath("scenarios.toml")))
    p = shipped if path is None else Path(path)
    source = "shipped scenarios" if _same_file(p, shipped) else "file"
    return {"source": source, "path": str(p.resolve()), "sha256": file_sha256(p)}


def design_files_record() -> dict[str, Any]:
    """Provenance of the shipped design-parameter files (``params/designs/*.toml``: the
    additions of the designs beyond the paper, e.g. ``constrained-ff``), by design name."""
    from importlib import resources

    root = Path(str(resources.files("fahv_analysis.params").joinpath("designs")))
    return {
        p.stem: {"source": "shipped design", "path": str(p.resolve()), "sha256": file_sha256(p)}
        for p in sorted(root.glob("*.toml"))
    }


def provenance(
    *,
    params: Any = None,
    gains: Any = None,
    scenarios: bool | str | Path = False,
) -> dict[str, Any]:
    """The provenance block of a result document (module docstring).

    Parameters
    ----------
    params : ParameterSet, str, Path or None
        The vehicle parameters the result was computed with (``None``: the shipped
        default set).
    gains : GainSet, str, Path, a sequence of these, or None
        The gain set(s); ``None`` when the result does not depend on gains. With gains
        the block also records the shipped design files (:func:`design_files_record`).
    scenarios : bool, str or Path
        ``True`` for the shipped scenario definitions, a path for another file, ``False``
        when the result does not depend on them.

    Returns
    -------
    dict
        JSON-ready: package, version, code fingerprint and location, and the input
        records.
    """
    block: dict[str, Any] = {
        "package": "fahv-analysis",
        "package_version": __version__,
        "code_fingerprint": code_fingerprint(),
        "code_location": str(package_directory("fahv_analysis")),
        "parameters": parameters_record(params),
    }
    if gains is not None:
        many = gains if isinstance(gains, Sequence) and not isinstance(gains, str) else [gains]
        block["gains"] = {}
        for record in (gains_record(g) for g in many):
            key = record["name"]
            if key in block["gains"]:  # two sets of the same name: tell them apart by file
                key = f"{key} ({record['path'] or 'in memory'})"
            block["gains"][key] = record
        # the designs beyond the paper read their additions' parameters from these files
        block["design_files"] = design_files_record()
    if scenarios is not False:
        block["scenarios"] = scenarios_record(None if scenarios is True else scenarios)
    return block


__all__ = [
    "CODE_PACKAGES",
    "code_fingerprint",
    "design_files_record",
    "file_sha256",
    "gains_record",
    "package_directory",
    "package_files",
    "parameters_record",
    "provenance",
    "scenarios_record",
]
