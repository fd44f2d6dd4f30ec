"""allocenvs.core.jit: the numba kernels compile and run where no cache can be written."""

from __future__ import annotations

import subprocess
import sys
import textwrap


def test_import_and_solve_without_any_cache_locator(tmp_path) -> None:
    """Read-only install: numba finds no cache location (only NUMBA_CACHE_DIR would do).

    Before core.jit's fallback, ``import allocenvs`` raised ``RuntimeError: cannot
    cache function ...: no locator available``.
    """
    code = textwrap.dedent(
        """
        import numba.core.caching as c
        c.CacheImpl._locator_classes = [
            k for k in c.CacheImpl._locator_classes if k.__name__ == "_UserProvidedCacheLocator"
        ]
        import numpy as np
        import allocenvs
        from allocenvs.allocation import make_allocator
        for name in ("wls", "pdip", "simplex", "dca", "pinv"):
            r = make_allocator(name, np.eye(2), -1, 1)(np.array([0.5, -0.25]))
            assert r.status == "optimal" and r.vce < 1e-4, (name, r)
        print("ok")
        """
    )
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "TMPDIR": str(tmp_path)}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().endswith("ok")
