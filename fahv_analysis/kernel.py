"""The one decorator for compiled model and controller equations.

``@kernel`` is ``numba.njit(cache=True, error_model="numpy")``: machine code, cached on
disk, IEEE semantics for division (``x/0`` gives inf or nan instead of raising, as numpy
does; python-control evaluates block outputs on intermediate inputs while it resolves the
interconnect, and those values are discarded). Kernels take scalars (float or complex, for
complex-step derivatives) and float64 arrays of parameters.

Where the machine code is cached:

- a checkout (editable install, tests): numba's default, ``__pycache__`` beside each
  source file, stamped with the file's content; an edit recompiles that file's kernels;
- an installed package (the sources inside a ``site-packages`` directory): under
  :func:`cache_root` ``/numba/<tree>/``, where ``<tree>`` is a hash of every ``.py`` file
  of the installed package (:func:`installed_tree_fingerprint`). The cache then outlives
  the installation: the first command after a ``pip install`` of code that has run on
  this machine before (a new virtual environment, a reinstall) loads the machine code
  instead of compiling it (about a minute). Any change of the package's sources gives a
  new ``<tree>``, so that a kernel never runs machine code compiled against another
  version of a function it calls (numba's own stamp covers only the kernel's own file).
  ``NUMBA_CACHE_DIR``, when set, takes precedence (numba's rule).
"""

from __future__ import annotations

import functools
import hashlib
import os
import sysconfig
import tempfile
from pathlib import Path

from numba import njit

#: the package directory (``.../fahv_analysis``)
PACKAGE_ROOT = Path(__file__).resolve().parent


def cache_root() -> Path:
    """The user's cache directory of fahv-analysis (not created): ``$FAHV_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/fahv-analysis``, else ``~/.cache/fahv-analysis``."""
    env = os.environ.get("FAHV_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "fahv-analysis"


def fallback_cache_root() -> Path:
    """A per-user directory in the temporary directory, when :func:`cache_root` is not
    writable."""
    return Path(tempfile.gettempdir()) / f"fahv-analysis-{os.getuid()}"


def is_installed() -> bool:
    """Whether this package was imported from a ``site-packages`` directory (a wheel
    install) rather than from a checkout."""
    for key in ("purelib", "platlib"):
        try:
            PACKAGE_ROOT.relative_to(Path(sysconfig.get_paths()[key]).resolve())
            return True
        except (KeyError, ValueError):
            continue
    return False


@functools.lru_cache(maxsize=1)
def installed_tree_fingerprint() -> str:
    """SHA-256 (first 16 hex digits) over the names and bytes of every ``.py`` file of the
    package as installed; computed once per process."""
    h = hashlib.sha256()
    for f in sorted(PACKAGE_ROOT.rglob("*.py")):
        data = f.read_bytes()
        h.update(f"{f.relative_to(PACKAGE_ROOT).as_posix()}\0{len(data)}\0".encode())
        h.update(data)
    return h.hexdigest()[:16]


#: whether the kernels of this package are cached by ``InstalledPackageLocator``
USE_INSTALLED_LOCATOR = is_installed()


def _install_locator():
    """Put ``InstalledPackageLocator`` first in numba's cache locators; returns the class
    (None with a numba whose cache internals differ: numba's own locators then)."""
    from numba.core import caching, config

    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    mixin = getattr(caching, "_SourceFileBackedLocatorMixin", None)
    if impl is None or mixin is None or not hasattr(impl, "_locator_classes"):
        return None  # another numba: its own locators (site-packages/__pycache__)
    base = (mixin, caching._CacheLocator)

    class InstalledPackageLocator(*base):
        """numba cache locator of an installed package's kernels (module docstring)."""

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            rel = Path(py_file).resolve().parent.relative_to(PACKAGE_ROOT)
            sub = Path("numba") / installed_tree_fingerprint() / rel
            self._cache_path = str(cache_root() / sub)
            self._fallback = str(fallback_cache_root() / sub)

        def get_cache_path(self):
            return self._cache_path

        def get_source_stamp(self):
            # the file's content (a reinstall gives new modification times)
            return hashlib.sha256(Path(self._py_file).read_bytes()).hexdigest()

        def ensure_cache_path(self):
            try:
                super().ensure_cache_path()
            except OSError:
                self._cache_path = self._fallback
                super().ensure_cache_path()

        @classmethod
        def from_function(cls, py_func, py_file):
            if config.CACHE_DIR or not USE_INSTALLED_LOCATOR:
                return None
            try:
                Path(py_file).resolve().relative_to(PACKAGE_ROOT)
            except ValueError:
                return None
            return super().from_function(py_func, py_file)

    locators = impl._locator_classes
    for c in locators:
        if c.__name__ == "InstalledPackageLocator":
            return c
    locators.insert(0, InstalledPackageLocator)
    return InstalledPackageLocator


if USE_INSTALLED_LOCATOR:
    _install_locator()

kernel = njit(cache=True, error_model="numpy")
