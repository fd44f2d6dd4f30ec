"""``njit`` with numba's on-disk cache, kept fresh across the package, with a fallback.

numba checks a cached kernel against its own source file only, but a kernel
inlines the compiled functions it calls from other modules: the envs' step
kernels embed the plants' (``envs/rov.py`` calls ``plants/rov.py``'s stepper),
so after an edit of a plant the env would go on loading the old plant code from
its cache.  :func:`njit_cached` therefore stamps the cache of every kernel of
this package with a digest of all the package's sources (``allocenvs/**/*.py``):
an edit anywhere in the package recompiles every kernel on its next use, never
a stale one.  (numba's cache locators are extended for this; a numba without
them keeps its own per-file stamps.)

numba caches compiled kernels next to their source (``__pycache__``) or in the
user's cache directory.  On a read-only install with no writable home (a
container with a read-only root, a service user without a home) neither
exists, and ``njit(cache=True)`` raises ``RuntimeError: cannot cache function
...: no locator available`` when the module is imported.  :func:`njit_cached`
then points numba at a private directory under the system's temporary
directory (``NUMBA_CACHE_DIR`` set by the user always wins), and if even that
cannot be written it compiles without a cache.  Either way the import
succeeds; without a cache every new process compiles the kernels again on
first use.
"""

from __future__ import annotations

import functools
import hashlib
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from numba import njit
from numba.core import caching as _caching
from numba.core import config as _config

__all__ = ["njit_cached"]

F = TypeVar("F", bound=Callable[..., Any])

_fallback_done = False
#: the package whose sources stamp its kernels' caches
_PACKAGE = Path(__file__).resolve().parents[1]


@functools.lru_cache(maxsize=1)
def package_digest() -> str:
    """SHA-256 of every ``.py`` file of the package (names and contents), once a process.

    The modules a process runs are the ones it imported, so a later edit of a
    file is for the next process to see.
    """
    h = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        h.update(path.relative_to(_PACKAGE).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _in_package(py_file: str) -> bool:
    try:
        return Path(py_file).resolve().is_relative_to(_PACKAGE)
    except OSError:
        return False


def _package_stamped(base: Any) -> type:
    """``base`` (a numba cache locator) for this package's files, stamped by the package."""

    class PackageStamped(base):
        def get_source_stamp(self) -> Any:
            return (super().get_source_stamp(), package_digest())

        @classmethod
        def from_function(cls, py_func: Any, py_file: str) -> Any:
            if not _in_package(py_file):
                return None
            return super().from_function(py_func, py_file)

    PackageStamped.__name__ = PackageStamped.__qualname__ = f"Package{base.__name__}"
    return PackageStamped


def _install_package_locators() -> None:
    """Put package-stamped versions of numba's file locators first in its search."""
    impl = getattr(_caching, "CacheImpl", None) or getattr(_caching, "_CacheImpl", None)
    names = ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator")
    bases: list[Any] = [getattr(_caching, n, None) or getattr(_caching, "_" + n, None)
                        for n in names]  # fmt: skip
    classes = getattr(impl, "_locator_classes", None)
    if not isinstance(classes, list) or any(b is None for b in bases):
        return  # an unknown numba: its own per-file stamps stay
    if any(getattr(c, "_allocenvs", False) for c in classes):
        return
    stamped = [_package_stamped(b) for b in bases]
    for c in stamped:
        c._allocenvs = True  # type: ignore[attr-defined]
    classes[:0] = stamped


_install_package_locators()


def _use_temporary_cache() -> bool:
    """Point numba's cache at a private temporary directory; False if none is writable."""
    global _fallback_done
    if _fallback_done:
        return bool(getattr(_config, "CACHE_DIR", ""))
    _fallback_done = True
    if getattr(_config, "CACHE_DIR", ""):  # the user's choice; it failed too
        return False
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    path = os.path.join(tempfile.gettempdir(), f"allocenvs-numba-cache-{uid}")
    try:
        os.makedirs(path, mode=0o700, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=path)
        probe.close()
    except OSError:
        return False
    setattr(_config, "CACHE_DIR", path)  # noqa: B010 (numba sets its config dynamically)
    return True


def njit_cached(fn: F | None = None, **options: Any) -> Any:
    """``numba.njit(cache=True, **options)``, usable with or without arguments.

    Falls back as the module docstring says when numba finds no cache location.
    """

    def decorate(f: F) -> F:
        try:
            return njit(cache=True, **options)(f)
        except RuntimeError as exc:
            if "no locator available" not in str(exc):
                raise
        if _use_temporary_cache():
            try:
                return njit(cache=True, **options)(f)
            except RuntimeError:
                pass
        return njit(**options)(f)

    return decorate if fn is None else decorate(fn)
