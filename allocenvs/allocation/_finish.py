"""Compiled post-processing shared by every allocator: clip, ``B u``, VCE, DE and "met".

It runs on every allocation, so it is one small compiled function rather than a
handful of numpy calls (each of which costs about a microsecond of overhead).
The norms are computed on vectors divided by their largest entry, so that a
demand anywhere in the float64 range (the env layer passes up to 1e300) gives
a finite VCE and DE instead of an overflow.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.jit import njit_cached

ZERO_NORM = 1e-12  # U-06: a norm below this counts as zero


@njit_cached
def scaled_norm(x: np.ndarray) -> float:
    """``||x||_2`` without overflow or underflow of the squares."""
    s = 0.0
    for i in range(x.shape[0]):
        s = max(s, abs(x[i]))
    if s == 0.0 or not math.isfinite(s):
        return s
    t = 0.0
    for i in range(x.shape[0]):
        t += (x[i] / s) ** 2
    return s * math.sqrt(t)


@njit_cached
def vce_de(nu_d: np.ndarray, nu: np.ndarray) -> tuple[float, float]:
    """VCE (eq. 2.56) and DE (eq. 2.57) with the zero cases of U-06, overflow-free.

    Each norm is taken of the vector divided by its own largest entry, so that
    neither overflows nor underflows (``nu_d`` of 1e300 beside ``nu`` of 10).
    """
    n = nu_d.shape[0]
    s = 0.0
    sd = 0.0
    sn = 0.0
    for i in range(n):
        sd = max(sd, abs(nu_d[i]))
        sn = max(sn, abs(nu[i]))
    s = max(sd, sn)
    if s == 0.0:
        return 0.0, 0.0
    if not math.isfinite(s):  # an infinite nu (B u overflowed): nothing is finite
        return math.inf, 2.0
    e2 = 0.0
    for i in range(n):
        e2 += (nu_d[i] / s - nu[i] / s) ** 2
    vce = s * math.sqrt(e2)
    nd = scaled_norm(nu_d)
    if nd < ZERO_NORM:
        return vce, 0.0
    nn = scaled_norm(nu)
    d2 = 0.0
    if nn >= ZERO_NORM:
        for i in range(n):
            d2 += ((nu_d[i] / sd) / (nd / sd) - (nu[i] / sn) / (nn / sn)) ** 2
    else:
        for i in range(n):
            d2 += ((nu_d[i] / sd) / (nd / sd)) ** 2
    return vce, math.sqrt(d2)


@njit_cached
def affine(P: np.ndarray, x: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """``P @ x + offset`` in one compiled call (two numpy operations cost ~1 us more)."""
    k, n = P.shape
    out = np.empty(k)
    for i in range(k):
        s = offset[i]
        for j in range(n):
            s += P[i, j] * x[j]
        out[i] = s
    return out


@njit_cached
def matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``A @ x`` summed in index order, compiled (callable from the other kernels)."""
    k, n = A.shape
    out = np.empty(k)
    for i in range(k):
        s = 0.0
        for j in range(n):
            s += A[i, j] * x[j]
        out[i] = s
    return out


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
    B: np.ndarray,
    u: np.ndarray,
    u_min: np.ndarray,
    u_max: np.ndarray,
    nu_d: np.ndarray,
    tol_abs: float,
    tol_rel: float,
) -> tuple[np.ndarray, np.ndarray, float, float, bool, bool]:
    """Clip ``u`` into the box, form ``nu = B u``, the metrics and whether the demand was met.

    The clip only removes rounding (every method returns a feasible ``u`` up to
    floating point), except for the unmanaged methods, whose answer *is* the
    clipped one.  ``finite`` is False when the method produced NaN or inf
    (those entries are replaced by 0 before the clip).  ``attained`` is
    ``vce <= tol_abs + tol_rel ||nu_d||``.
    """
    m = B.shape[1]
    out = np.empty(m)
    finite = True
    for j in range(m):
        v = u[j]
        if not math.isfinite(v):
            finite = False
            v = 0.0
        out[j] = min(max(v, u_min[j]), u_max[j])
    nu = matvec(B, out)
    vce, de = vce_de(nu_d, nu)
    tol = tol_abs
    if tol_rel > 0.0:
        tol += tol_rel * scaled_norm(nu_d)
    return out, nu, vce, de, finite, vce <= tol
