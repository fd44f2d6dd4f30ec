"""Compiled helpers for the per-step hot path of the environments."""

from __future__ import annotations

import math

import numpy as np

from ..allocation.metrics import vce_de_kernel
from ..core.jit import njit_cached

#: what an unbounded action space's +-inf becomes before allocation (see RobotEnv)
DEMAND_CLIP = 1e300


@njit_cached
def at_limit_mask(u: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Entries of ``u`` at a limit, within 1e-6 of the actuator's range.

    An interior-point answer a hair inside a bound reads as saturated.
    """
    m = u.shape[0]
    at = np.zeros(m, dtype=np.bool_)
    for j in range(m):
        span = hi[j] - lo[j]
        tol = 1e-6 * span if math.isfinite(span) else 0.0
        at[j] = u[j] <= lo[j] + tol or u[j] >= hi[j] - tol
    return at


@njit_cached
def clip_demand(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, bool]:
    """``(x clipped to [lo, hi] and to +-DEMAND_CLIP, whether x has a NaN)``.

    ``+-inf`` is clipped like any other out-of-range value (an unbounded action
    space admits it; it becomes the largest demand floating point can hold).  ``x``
    may be float32 (the action as a policy sends it): each entry is widened to
    float64 exactly before the clip, so the answer is that of ``x.astype(float)``.
    """
    n = x.shape[0]
    out = np.empty(n)
    nan = False
    for i in range(n):
        v = x[i]
        if v != v:
            nan = True
        w = min(max(v, lo[i]), hi[i])
        out[i] = min(max(w, -DEMAND_CLIP), DEMAND_CLIP)
    return out, nan


@njit_cached
def _finite(x: np.ndarray) -> bool:
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@njit_cached
def as_command(x: np.ndarray) -> tuple[np.ndarray, bool]:
    """``(x as a new float64 vector, whether every entry is finite)``: the raw plant's action
    (float32 or float64, widened exactly) in one call instead of a copy and a check."""
    n = x.shape[0]
    out = np.empty(n)
    finite = True
    for i in range(n):
        v = x[i]
        out[i] = v
        if not math.isfinite(v):
            finite = False
    return out, finite


def finite_command(u_cmd: np.ndarray) -> np.ndarray:
    """The raw plant's command, which must be finite (its action space is the actuator box)."""
    if not _finite(u_cmd):
        raise ValueError(f"action (u) must be finite, got {u_cmd}")
    return u_cmd


@njit_cached
def actuate(
    u_cmd: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    gain: np.ndarray,
    B: np.ndarray,
    nu_d: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
    """The plant's side of a step: ``u = sat(u_cmd)``, ``nu = B (gain * u)``, VCE and DE.

    Returns ``(u, at_limit, nu, vce, de)``; ``gain`` is the actuators'
    effectiveness (1 unless a fault scaled it).
    """
    n, m = B.shape
    u = np.empty(m)
    for j in range(m):
        u[j] = min(max(u_cmd[j], lo[j]), hi[j])
    at = at_limit_mask(u, lo, hi)
    nu = np.zeros(n)
    for i in range(n):
        s = 0.0
        for j in range(m):
            s += B[i, j] * gain[j] * u[j]
        nu[i] = s
    vce, de = vce_de_kernel(nu_d, nu)
    return u, at, nu, vce, de


@njit_cached
def all_finite32(x: np.ndarray) -> bool:
    """True when every entry of the float32 vector ``x`` is finite."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True
