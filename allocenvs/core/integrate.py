"""Fixed-step RK4 under a zero-order hold, one implementation for every plant.

:func:`rk4_stepper` returns a plant's compiled stepper
``step(s, w, p, h, n_sub) -> s_new``: ``n_sub`` classical Runge-Kutta steps
of length ``h`` from the state ``s`` with the forcing ``w`` held (the actuator
command, or what the plant computes from it once per step) and the packed
parameters ``p``.  The plant module supplies the derivative as a compiled
``_derivative(s, w, p, ds)`` that writes ``ds``.

How: the stepper is the code of :func:`_rk4_zoh` below, bound to the plant
module's globals, so numba compiles it with the plant's ``_derivative`` as an
ordinary call (inlined, and cached on disk under the plant's name).  The two
obvious alternatives are worse: passing the derivative as an argument costs
about 15 us per call in numba's type dispatch (more than the step itself),
and a closure over it cannot be cached (its key changes with every process).

numba checks a cached function against its own source file only, which for the
stepper is this one; the stepper's name therefore carries a digest of the plant
module's source, so that an edit of the plant (its ``_derivative`` compiled into
the stepper) compiles a fresh stepper instead of loading the old one.
"""

from __future__ import annotations

import hashlib
import sys
import types
from typing import Any

import numpy as np

from .jit import njit_cached

__all__ = ["rk4_stepper"]


def _rk4_zoh(s: np.ndarray, w: np.ndarray, p: np.ndarray, h: float, n_sub: int) -> np.ndarray:
    """``n_sub`` RK4 steps of ``h`` from ``s`` with ``w`` held; the new state (a copy)."""
    n = s.shape[0]
    work = np.empty((5, n))
    k1, k2, k3, k4, tmp = work[0], work[1], work[2], work[3], work[4]
    x = s.copy()
    for _ in range(n_sub):
        _derivative(x, w, p, k1)  # type: ignore[name-defined]  # noqa: F821 (the plant's)
        for i in range(n):
            tmp[i] = x[i] + 0.5 * h * k1[i]
        _derivative(tmp, w, p, k2)  # type: ignore[name-defined]  # noqa: F821
        for i in range(n):
            tmp[i] = x[i] + 0.5 * h * k2[i]
        _derivative(tmp, w, p, k3)  # type: ignore[name-defined]  # noqa: F821
        for i in range(n):
            tmp[i] = x[i] + h * k3[i]
        _derivative(tmp, w, p, k4)  # type: ignore[name-defined]  # noqa: F821
        for i in range(n):
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return x


def rk4_stepper(module_name: str) -> Any:
    """The compiled RK4 stepper of the plant module ``module_name`` (module docstring).

    The module must already define a compiled ``_derivative(s, w, p, ds)`` and
    import numpy as ``np``.
    """
    module = sys.modules[module_name]
    if not hasattr(module, "_derivative"):
        raise TypeError(f"{module_name} defines no compiled _derivative(s, w, p, ds)")
    code = _rk4_zoh.__code__
    source = getattr(module, "__file__", None)
    digest = "nosource"
    if source is not None:
        with open(source, "rb") as f:
            digest = hashlib.sha256(f.read()).hexdigest()[:16]
    name = f"_rk4_{module_name.rsplit('.', 1)[-1]}_{digest}"
    fn = types.FunctionType(code, module.__dict__, name)
    fn.__qualname__ = fn.__name__
    fn.__doc__ = _rk4_zoh.__doc__
    return njit_cached(fn)
