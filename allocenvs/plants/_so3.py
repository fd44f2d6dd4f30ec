"""Rotation-group primitives shared by the plants, compiled so kernels can inline them.

``skew(w) v = w x v``; ``exp_so3(w)`` is Rodrigues' formula for the rotation by
``|w|`` about ``w / |w|``; ``log_so3(R)`` is its inverse on ``|w| <= pi``.  The
functions take and return plain float64 arrays and do not check their input:
the public, checked versions live in :mod:`allocenvs.plants.grasped_object`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Below this angle the series forms are used; their truncation error, O(theta^2)
# relative, is then under 1e-16.
_SMALL = 1e-8
# Within this distance of pi the axis is read from the symmetric part of R,
# because sin(theta) in the antisymmetric part has lost its digits.
_NEAR_PI = 1e-6


@njit(cache=True)
def skew(w: np.ndarray) -> np.ndarray:
    """The cross-product matrix ``w^`` with ``w^ v = w x v``."""
    out = np.zeros((3, 3))
    out[0, 1] = -w[2]
    out[0, 2] = w[1]
    out[1, 0] = w[2]
    out[1, 2] = -w[0]
    out[2, 0] = -w[1]
    out[2, 1] = w[0]
    return out


@njit(cache=True)
def exp_so3(w: np.ndarray) -> np.ndarray:
    """``exp(w^) = I + sin(t)/t w^ + (1 - cos(t))/t^2 w^ w^``, ``t = |w|``."""
    t = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    K = skew(w)
    if t < _SMALL:
        a = 1.0 - t * t / 6.0
        b = 0.5 - t * t / 24.0
    else:
        a = math.sin(t) / t
        b = (1.0 - math.cos(t)) / (t * t)
    return np.eye(3) + a * K + b * (K @ K)


@njit(cache=True)
def log_so3(R: np.ndarray) -> np.ndarray:
    """Rotation vector ``w`` with ``exp(w^) = R`` and ``|w| <= pi``."""
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    v = np.empty(3)
    v[0] = 0.5 * (R[2, 1] - R[1, 2])
    v[1] = 0.5 * (R[0, 2] - R[2, 0])
    v[2] = 0.5 * (R[1, 0] - R[0, 1])  # v = sin(t) * axis
    # atan2 keeps the digits of t near 0 and near pi, where acos(c) loses half of them.
    t = math.atan2(math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]), c)
    if t < _SMALL:
        return v * (1.0 + t * t / 6.0)
    if math.pi - t > _NEAR_PI:
        return v * (t / math.sin(t))
    # Near pi: (R + I) / 2 = cos^2(t/2) I + sin^2(t/2) n n^T ~ n n^T; take the
    # best-conditioned column, then fix the sign of n by the antisymmetric part.
    k = 0
    for i in range(1, 3):
        if R[i, i] > R[k, k]:
            k = i
    col = np.empty(3)
    for i in range(3):
        col[i] = 0.5 * (R[i, k] + (1.0 if i == k else 0.0))
    n = col / math.sqrt(max(col[k], 1e-300))
    n = n / math.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
    if n[0] * v[0] + n[1] * v[1] + n[2] * v[2] < 0.0:
        n = -n
    return n * t
