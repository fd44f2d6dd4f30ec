"""``njit`` with numba's on-disk cache, falling back when no cache can be written.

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

import os
import tempfile
from collections.abc import Callable
from typing import Any, TypeVar

from numba import njit
from numba.core import config as _config

__all__ = ["njit_cached"]

F = TypeVar("F", bound=Callable[..., Any])

_fallback_done = False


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
