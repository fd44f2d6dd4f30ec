"""Shared set-up of the LP-based allocators: fixed actuators, scaling, status mapping.

Actuators with collapsed bounds (``u_min = u_max``, a failure) are constants,
not variables: they leave the LP and their contribution ``B_fixed u_fixed``
moves to the right-hand side.  (Kept in, a dead actuator's large entry set the
row scale and hid a live actuator's small one below the pivot tolerance.)
The simplex tolerances are absolute, so the callers scale the LP of the free
actuators to O(1) data: columns by the actuator range (scaled bounds in
[-1, 1]) and rows of ``B S`` by their largest entry (so ``Wv |B| span`` of
1e-12 or 1e12 solves like 1).  Neither changes the solution, only the numbers
the pivots see.
"""

from __future__ import annotations

import numpy as np

from . import _simplex
from ._result import FAILED, MAX_ITER, OPTIMAL, FloatArray


def split_fixed(
    B: FloatArray, u_min: FloatArray, u_max: FloatArray
) -> tuple[np.ndarray, FloatArray]:
    """Indices of the free actuators (``u_min < u_max``) and ``B_fixed u_fixed``."""
    free = u_max > u_min
    fixed = ~free
    nu_fix = B[:, fixed] @ u_min[fixed] if fixed.any() else np.zeros(B.shape[0])
    return np.flatnonzero(free), np.asarray(nu_fix, dtype=np.float64)


def column_scale(u_min: FloatArray, u_max: FloatArray) -> FloatArray:
    """Per-actuator scale ``max(|u_min|, |u_max|)`` so that scaled bounds lie in [-1, 1]."""
    s = np.maximum(np.abs(u_min), np.abs(u_max))
    return np.where(s > 0.0, s, 1.0)


def row_scale(BS: FloatArray) -> FloatArray:
    """Per-row scale ``max_j |BS_ij|`` of the column-scaled ``B S``.

    A zero row gets the largest scale of the others (1 if all are zero), not 1:
    a fixed 1 would be a unit, and next to rows of 1e-11 it would make the
    others' l1 weights fall below the simplex's dual tolerance (the LP would
    stop at its first basis, "optimal" after 0 iterations, the error untouched).
    """
    r = np.max(np.abs(BS), axis=1) if BS.shape[1] else np.zeros(BS.shape[0])
    top = float(r.max()) if r.size else 0.0
    return np.where(r > 0.0, r, top if top > 0.0 else 1.0)


def status_name(code: int) -> str:
    if code == _simplex.OPTIMAL:
        return OPTIMAL
    if code == _simplex.ITERATION_LIMIT:
        return MAX_ITER
    return FAILED
