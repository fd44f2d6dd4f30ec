"""Compiled helpers for the per-step hot path of the environments."""

from __future__ import annotations

import math

import numpy as np

from ..core.jit import njit_cached


@njit_cached
def saturate(u: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """``(clip(u, lo, hi), mask of entries at a limit, all entries finite)``.

    An entry counts as at its limit within 1e-6 of the actuator's range, so
    that an interior-point answer a hair inside a bound reads as saturated.
    """
    m = u.shape[0]
    out = np.empty(m)
    at = np.zeros(m, dtype=np.bool_)
    finite = True
    for j in range(m):
        v = u[j]
        if not math.isfinite(v):
            finite = False
        w = min(max(v, lo[j]), hi[j])
        out[j] = w
        tol = 1e-6 * (hi[j] - lo[j]) if math.isfinite(hi[j] - lo[j]) else 0.0
        at[j] = w <= lo[j] + tol or w >= hi[j] - tol
    return out, at, finite


@njit_cached
def all_finite32(x: np.ndarray) -> bool:
    """True when every entry of the float32 vector ``x`` is finite."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True
