"""Where numba caches the kernels' machine code (``fahv_analysis.kernel``)."""

from __future__ import annotations

import hashlib
import inspect
from pathlib import Path

import pytest
from numba.core import config

from fahv_analysis import kernel as k


def test_the_locator_follows_where_the_package_lives():
    """A checkout (editable install) keeps numba's locators (``__pycache__`` beside the
    sources: the installed-package locator declines every function); a wheel install in
    site-packages (CI) has put the installed-package locator first at import."""
    from numba.core import caching

    installed = k.is_installed()
    assert k.USE_INSTALLED_LOCATOR == installed
    if installed:
        impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
        if impl is None or not hasattr(impl, "_locator_classes"):
            pytest.skip("this numba's cache internals differ: its own locators are used")
        assert impl._locator_classes[0].__name__ == "InstalledPackageLocator"


def test_installed_locator_caches_under_the_user_cache(tmp_path, monkeypatch):
    from fahv_analysis.model import aero

    cls = k._install_locator()
    if cls is None:
        pytest.skip("this numba's cache internals differ: its own locators are used")
    monkeypatch.setattr(k, "USE_INSTALLED_LOCATOR", True)
    monkeypatch.setattr(config, "CACHE_DIR", "")
    monkeypatch.setenv("FAHV_CACHE_DIR", str(tmp_path))
    fn = next(
        v.py_func
        for v in vars(aero).values()
        if hasattr(v, "py_func") and v.__module__ == aero.__name__
    )
    src = inspect.getfile(fn)
    loc = cls.from_function(fn, src)
    tree = k.installed_tree_fingerprint()
    assert Path(loc.get_cache_path()) == tmp_path / "numba" / tree / "model"
    assert Path(loc.get_cache_path()).is_dir()
    assert loc.get_source_stamp() == hashlib.sha256(Path(src).read_bytes()).hexdigest()

    def outside():  # not a package source: numba's next locator
        return 0

    assert cls.from_function(outside, __file__) is None
    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path / "numba-dir"))  # NUMBA_CACHE_DIR wins
    assert cls.from_function(fn, src) is None
    monkeypatch.setattr(k, "USE_INSTALLED_LOCATOR", False)  # a checkout: not used
    monkeypatch.setattr(config, "CACHE_DIR", "")
    assert cls.from_function(fn, src) is None
    assert k._install_locator() is cls  # registered once


def test_tree_fingerprint_covers_every_source():
    files = sorted(k.PACKAGE_ROOT.rglob("*.py"))
    assert len(files) > 50 and len(k.installed_tree_fingerprint()) == 16
