"""Every public function and method of every public module of ``fahv_analysis`` and
``fahv_analysis.verification`` has a docstring whose numpy-style ``Parameters`` section
documents each of its parameters (python-control's habit, ``control/tests/docstrings_test.py``);
unknown keyword arguments raise instead of being ignored.

One argument whose meaning the summary line gives may go without a ``Parameters``
section. The command modules (``fahv_analysis.cli``) are documented by their ``--help``
text, which tests/test_cli*.py check.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import pytest

import fahv_analysis

#: module prefix -> why it is not covered here
EXCLUDED = {
    "fahv_analysis.cli": "commands are documented by their --help text (tests/test_cli*.py)",
}

#: modules whose docstrings are being written on another branch: their gaps are expected
#: failures (listed) until then; empty, as every public function is documented
PENDING: dict[str, str] = {}  # module prefix -> why its docstrings are pending


def _modules() -> list[str]:
    names = []
    for pkg in (fahv_analysis, importlib.import_module("fahv_analysis.verification")):
        names.append(pkg.__name__)
        for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
            if any(part.startswith("_") for part in info.name.split(".")):
                continue
            names.append(info.name)
    return sorted(
        n for n in set(names) if not any(n == p or n.startswith(p + ".") for p in EXCLUDED)
    )


def _public_callables():
    for name in _modules():
        mod = importlib.import_module(name)
        for attr, obj in vars(mod).items():
            if attr.startswith("_") or getattr(obj, "__module__", None) != name:
                continue
            if inspect.isfunction(obj):
                yield name, f"{name}.{attr}", obj
            elif inspect.isclass(obj):
                for meth, fn in vars(obj).items():
                    if isinstance(fn, classmethod | staticmethod):
                        fn = fn.__func__
                    if not meth.startswith("_") and inspect.isfunction(fn):
                        yield name, f"{name}.{attr}.{meth}", fn


def _documented(doc: str) -> set[str]:
    """Names in the numpy-style ``Parameters`` section (``a, b : type`` or ``**kw``)."""
    lines = doc.splitlines()
    if "Parameters" not in lines:
        return set()
    names: set[str] = set()
    body = lines[lines.index("Parameters") + 2 :]
    for k, line in enumerate(body):
        if line and not line.startswith(" "):
            if k + 1 < len(body) and set(body[k + 1].strip()) == {"-"}:
                break  # the next section
            m = re.match(r"^(\*{0,2}[\w]+(?:\s*,\s*\*{0,2}[\w]+)*)\s*(?::|$)", line)
            if m:
                names.update(n.strip() for n in m.group(1).split(","))
    return names


def _cases():
    for module, name, fn in _public_callables():
        pending = next((r for p, r in PENDING.items() if module.startswith(p)), None)
        marks = [pytest.mark.xfail(reason=f"pending: {pending}", strict=False)] if pending else []
        yield pytest.param(name, fn, id=name, marks=marks)


def test_the_walk_finds_the_package():
    mods = _modules()
    assert "fahv_analysis.verification.lyapunov" in mods
    assert "fahv_analysis.simulation.engines.fast" in mods
    assert not any(m.startswith("fahv_analysis.cli") for m in mods)
    assert len(list(_public_callables())) > 250


@pytest.mark.parametrize(("name", "fn"), list(_cases()))
def test_public_functions_document_their_parameters(name, fn):
    doc = inspect.getdoc(fn) or ""
    assert doc, f"{name} has no docstring"
    params = []
    for p in inspect.signature(fn).parameters.values():
        if p.name in ("self", "cls"):
            continue
        prefix = {p.VAR_POSITIONAL: "*", p.VAR_KEYWORD: "**"}.get(p.kind, "")
        params.append(prefix + p.name)
    if len(params) <= 1 and "Parameters" not in doc.splitlines():
        return  # one obvious argument, described in the summary line
    documented = _documented(doc)
    missing = [p for p in params if p not in documented and p.lstrip("*") not in documented]
    assert not missing, f"{name}: parameters not in its Parameters section: {missing}"


def test_the_parser_sees_a_missing_parameter():
    def f(a, b, *args, **options):
        """Summary.

        Parameters
        ----------
        a, b : float
            Numbers.
        **options
            More.

        Returns
        -------
        c : float
        """

    assert _documented(inspect.getdoc(f)) == {"a", "b", "**options"}


def test_unknown_keywords_raise():
    import numpy as np
    from fahv_analysis.verification.lyapunov import certify_decay_rate, certify_many

    from fahv_analysis.studies.envelope_margins import envelope_margins

    with pytest.raises(TypeError):
        envelope_margins(grid=(3, 3), progres=False)
    with pytest.raises(TypeError):
        certify_decay_rate(-np.eye(2), tolerance=1e-3)
    with pytest.raises(TypeError):
        certify_many([-np.eye(2)], tolerance=1e-3)
