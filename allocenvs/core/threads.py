"""One core per env process: scipy's bundled OpenBLAS limited to one thread on import.

Why.  scipy's wheels bundle their own OpenBLAS (``scipy.libs/``), separate
from numpy's (``numpy.libs/``); ``scipy.linalg`` and numba's linear algebra
(which calls scipy's LAPACK) run on it.  Its LU solve (``dgetrs``) goes
parallel whatever the size, and after every parallel call OpenBLAS's worker
threads busy-wait for about 0.1 s before they sleep.  The envs call it for
3x3 problems: ``scipy.linalg.expm`` of the reference models' ZOH in a ROV or
quadrotor ``reset`` (every reset until the models cached it per pole pair;
since, a reset to new poles, such as the ``"random"`` task's) and of the arms'
joint filters when the arms env is made.  One such call kept a second core
busy for about 110 ms on the 2-core development machine, so that stepping
with a reset now and then took 1.6-2.0 cores instead of one, and an env
process beside a busy one ran at about half its speed.  One thread solves
these problems faster, too (no hand-over: a quadrotor reset took about a
tenth of the time).

What.  :func:`setup_threads`, called when :mod:`allocenvs` is imported, sets
scipy's bundled OpenBLAS to one thread.  It leaves alone:

* numpy's BLAS (that of ``@``, ``np.dot`` and ``np.linalg`` on a user's
  large matrices): in the pip wheels it is another library, untouched;
* a BLAS that scipy shares with numpy (a conda or distribution build, where
  there is no ``scipy.libs``): it is not limited, because the limit would
  reach the user's numpy products; set ``OPENBLAS_NUM_THREADS=1`` there;
* every BLAS, when the user has set ``OPENBLAS_NUM_THREADS``,
  ``GOTO_NUM_THREADS`` or ``OMP_NUM_THREADS`` (the user has chosen);
* everything, when ``ALLOCENVS_BLAS_THREADS=keep`` (the opt-out);
  ``ALLOCENVS_BLAS_THREADS=N`` sets scipy's OpenBLAS to ``N`` threads instead of 1.

What it costs a user.  In a process that imported allocenvs, large
``scipy.linalg`` calls (and numba's ``np.linalg`` in compiled code) run on one
thread; numpy's are as fast as before.  ``threadpoolctl.threadpool_limits``
undoes it for a block of code, or ``ALLOCENVS_BLAS_THREADS=keep`` for the process.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

__all__ = ["OPT_OUT_VAR", "USER_THREAD_VARS", "scipy_blas_libraries", "setup_threads"]

#: the variable that sets (or, ``keep``, switches off) the limit
OPT_OUT_VAR = "ALLOCENVS_BLAS_THREADS"
#: variables by which a user has already chosen BLAS threads: then nothing is changed
USER_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")


def _scipy_dirs() -> tuple[Path, ...]:
    """Where a scipy wheel keeps its own shared libraries: ``scipy/``, ``scipy.libs/`` beside
    it (Linux, Windows) and the ``scipy_openblas32`` package (builds that link that one)."""
    import scipy

    pkg = Path(scipy.__file__).resolve().parent
    return pkg, pkg.with_name("scipy.libs"), pkg.with_name("scipy_openblas32")


def scipy_blas_libraries(controller: Any) -> list[Any]:
    """The library controllers of ``controller`` (a ``threadpoolctl.ThreadpoolController``)
    that are scipy's bundled BLAS (none where scipy uses a BLAS shared with numpy)."""
    dirs = _scipy_dirs()

    def bundled(path: str) -> bool:
        real = Path(path).resolve()
        return any(real.is_relative_to(d) for d in dirs)

    return [lib for lib in controller.lib_controllers
            if lib.user_api == "blas" and bundled(lib.filepath)]  # fmt: skip


def setup_threads(environ: Any = None) -> int | None:
    """Limit scipy's bundled OpenBLAS as the module docstring says; return the thread count
    set, or None when nothing was changed (opted out, a user's variable, no such library)."""
    env = os.environ if environ is None else environ
    wish = env.get(OPT_OUT_VAR, "").strip().lower()
    if wish == "keep" or any(env.get(var) for var in USER_THREAD_VARS):
        return None
    if wish:
        n = int(wish) if wish.isdigit() else 0
        if n < 1:
            raise ValueError(f"{OPT_OUT_VAR} must be 'keep' or a positive integer, got {wish!r}")
    else:
        n = 1
    import scipy.linalg  # noqa: F401 (loads scipy's BLAS, if it was not yet)
    from threadpoolctl import ThreadpoolController

    libs = scipy_blas_libraries(ThreadpoolController())
    for lib in libs:
        lib.set_num_threads(n)
    return n if libs else None
