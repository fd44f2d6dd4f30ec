"""Compiled post-processing shared by every allocator: clip, ``B u``, VCE and DE.

It runs on every allocation, so it is one small compiled function rather than a
handful of numpy calls (each of which costs about a microsecond of overhead).
"""

from __future__ import annotations

import math

import numpy as np

from ..core.jit import njit_cached

ZERO_NORM = 1e-12  # SPEC §1.3: a norm below this counts as zero


@njit_cached
def vce_de(nu_d: np.ndarray, nu: np.ndarray) -> tuple[float, float]:
    """VCE (eq. 2.56) and DE (eq. 2.57) with the zero cases of SPEC §1.3."""
    n = nu_d.shape[0]
    e2 = 0.0
    nd2 = 0.0
    nn2 = 0.0
    for i in range(n):
        e2 += (nu_d[i] - nu[i]) ** 2
        nd2 += nu_d[i] ** 2
        nn2 += nu[i] ** 2
    vce = math.sqrt(e2)
    nd = math.sqrt(nd2)
    nn = math.sqrt(nn2)
    if nd < ZERO_NORM:
        return vce, 0.0
    inv_nn = 1.0 / nn if nn >= ZERO_NORM else 0.0
    d2 = 0.0
    for i in range(n):
        d2 += (nu_d[i] / nd - nu[i] * inv_nn) ** 2
    return vce, math.sqrt(d2)


@njit_cached
def all_finite(x: np.ndarray) -> bool:
    """True when every entry of the 1-D array ``x`` is finite."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@njit_cached
def max_abs(x: np.ndarray) -> float:
    """``max |x_i|`` of a 1-D array, or ``inf`` if an entry is not finite."""
    out = 0.0
    for i in range(x.shape[0]):
        v = x[i]
        if not math.isfinite(v):
            return math.inf
        out = max(out, abs(v))
    return out


@njit_cached
def finish(
    B: np.ndarray, u: np.ndarray, u_min: np.ndarray, u_max: np.ndarray, nu_d: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float, float, bool, bool]:
    """Clip ``u`` into the box, form ``nu = B u`` and the metrics.

    The clip only removes rounding (every method returns a feasible ``u`` up to
    floating point), except for the unmanaged methods, whose answer *is* the
    clipped one.  ``finite`` is False when the method produced NaN or inf;
    ``clipped`` is True when some entry moved by more than rounding.
    """
    n, m = B.shape
    out = np.empty(m)
    finite = True
    clipped = False
    for j in range(m):
        v = u[j]
        if not math.isfinite(v):
            finite = False
            v = 0.0
        w = min(max(v, u_min[j]), u_max[j])
        if abs(w - v) > 1e-9 * (1.0 + abs(w)):
            clipped = True
        out[j] = w
    nu = np.zeros(n)
    for i in range(n):
        s = 0.0
        for j in range(m):
            s += B[i, j] * out[j]
        nu[i] = s
    vce, de = vce_de(nu_d, nu)
    return out, nu, vce, de, finite, clipped
