"""Compiled helpers for the per-step hot path of the environments."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def saturate(u: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """``(clip(u, lo, hi), mask of entries at a limit, all entries finite)``."""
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
        at[j] = w <= lo[j] or w >= hi[j]
    return out, at, finite


@njit(cache=True)
def all_finite32(x: np.ndarray) -> bool:
    """True when every entry of the float32 vector ``x`` is finite."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True
