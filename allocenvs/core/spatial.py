"""Spatial algebra shared by every layer: ``skew``, SO(3) exp/log, the grasp matrix.

One name per operation.  The public functions :func:`skew`, :func:`so3_exp`,
:func:`so3_log` and :func:`grasp_matrix` check their arguments and name them
in the error; each calls the compiled kernel that the simulation loops call
directly (:func:`so3_exp_kernel`, :func:`so3_log_kernel`; ``_skew_kernel``
inside this module): plain float64 arrays in and out, no input checks,
inlinable into other kernels.

``skew(w) v = w x v``; ``so3_exp(w)`` is Rodrigues' formula for the rotation by
``|w|`` about ``w / |w|``; ``so3_log(R)`` is its inverse on ``|w| <= pi``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .checks import array, rotation
from .jit import njit_cached

__all__ = [
    "grasp_matrix",
    "skew",
    "so3_exp",
    "so3_exp_kernel",
    "so3_log",
    "so3_log_kernel",
    "wrap_angle",
]

FloatArray = NDArray[np.float64]

# Below this angle the series forms are used; their truncation error, O(theta^2)
# relative, is then under 1e-16.
_SMALL = 1e-8
# Within this distance of pi the axis is read from the symmetric part of R,
# because sin(theta) in the antisymmetric part has lost its digits.
_NEAR_PI = 1e-6


@njit_cached
def _skew_kernel(w: np.ndarray) -> np.ndarray:
    """The cross-product matrix ``w^`` with ``w^ v = w x v``."""
    out = np.zeros((3, 3))
    out[0, 1] = -w[2]
    out[0, 2] = w[1]
    out[1, 0] = w[2]
    out[1, 2] = -w[0]
    out[2, 0] = -w[1]
    out[2, 1] = w[0]
    return out


@njit_cached
def so3_exp_kernel(w: np.ndarray) -> np.ndarray:
    """``exp(w^) = I + sin(t)/t w^ + (1 - cos(t))/t^2 w^ w^``, ``t = |w|``."""
    t = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    K = _skew_kernel(w)
    if t < _SMALL:
        a = 1.0 - t * t / 6.0
        b = 0.5 - t * t / 24.0
    else:
        a = math.sin(t) / t
        b = (1.0 - math.cos(t)) / (t * t)
    return np.eye(3) + a * K + b * (K @ K)


@njit_cached
def so3_log_kernel(R: np.ndarray) -> np.ndarray:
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


def skew(w: ArrayLike) -> FloatArray:
    """The cross-product matrix ``w^`` (3 x 3) with ``w^ v = w x v``."""
    return np.asarray(_skew_kernel(array("w", w, (3,))), dtype=np.float64)


def so3_exp(w: ArrayLike) -> FloatArray:
    """Rotation matrix ``exp(w^)``: rotation by ``|w|`` rad about ``w`` (Rodrigues)."""
    return np.asarray(so3_exp_kernel(array("w", w, (3,))), dtype=np.float64)


def so3_log(R: ArrayLike) -> FloatArray:
    """Rotation vector ``w`` (3,), ``|w| <= pi``, with ``exp(w^) = R``."""
    return np.asarray(so3_log_kernel(rotation("R", R)), dtype=np.float64)


def grasp_matrix(r: ArrayLike, R_c: ArrayLike | None = None) -> FloatArray:
    """Grasp matrix ``G = [G_1 ... G_N]`` (6 x 6N), ``G_i = [[I, 0], [(R_c r_i)^, I]]`` (eq. 4.15).

    ``G h`` is the net wrench about the object centre of the contact wrenches
    ``h = [f_1; n_1; ...; f_N; n_N]`` (world frame).  ``r`` (N, 3): object centre
    to contact ``i`` in the object frame; ``R_c`` object to world (default I).
    """
    r_arr = np.atleast_2d(np.asarray(r, dtype=np.float64))
    if r_arr.ndim != 2 or r_arr.shape[1] != 3 or r_arr.shape[0] < 1:
        raise ValueError(f"r has shape {r_arr.shape}, expected (N, 3)")
    r_arr = array("r", r_arr, r_arr.shape)
    R = np.eye(3) if R_c is None else rotation("R_c", R_c)
    G = np.zeros((6, 6 * r_arr.shape[0]))
    for i, ri in enumerate(r_arr):
        G[:, 6 * i : 6 * i + 6] = np.eye(6)
        G[3:, 6 * i : 6 * i + 3] = _skew_kernel(np.ascontiguousarray(R @ ri))
    return G


@njit_cached
def wrap_angle(a: float) -> float:
    """The angle ``a`` (rad) wrapped to the half-open ``(-pi, pi]``.

    ``a - 2 pi k`` for the one integer ``k`` that puts it there, computed
    exactly in the float ``2 pi``: ``fmod`` is exact, and so is the one
    correction by ``2 pi`` (Sterbenz's lemma).  It equals
    ``atan2(sin(a), cos(a))`` but at the boundary: ``-pi`` wraps to ``pi``
    (that formula gives ``-pi`` for ``a = -pi``, whose float sine is negative),
    and for large ``|a|`` the float period ``2 pi`` departs from the true one
    by about ``4e-17 |a|``.  A compiled kernel: callable from Python and from
    other kernels; a non-finite ``a`` gives NaN.
    """
    two_pi = 2.0 * math.pi
    r = np.fmod(a, two_pi)
    if r > math.pi:
        r -= two_pi
    elif r <= -math.pi:
        r += two_pi
    return float(r)
