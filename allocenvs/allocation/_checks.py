"""The argument checks of the allocators: ``B``, bounds, weights, demands.

Each check turns what a user passes (array-likes, scalars that broadcast,
``None`` for a default) into the float64 array an allocator stores, or raises
a ``ValueError`` that names the argument.  :class:`~allocenvs.allocation.Allocator`
checks ``B``, the bounds and the demand with them; the options of
:mod:`~allocenvs.allocation._options` check weights and ``u_pref`` with them;
:class:`~allocenvs.allocation.rate_limit.RateLimited` checks its rate vectors.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core import checks
from ._result import FloatArray

#: An array argument that may be left out (``update``'s ``B``, ``u_min``, ``u_max``).
OptionalArray = ArrayLike | None


def check_matrix(name: str, value: Any, shape: tuple[int, int] | None = None) -> FloatArray:
    """``value`` as a finite float64 ``(n, m)`` matrix with ``n, m >= 1`` (a new array)."""
    arr = checks.real_array(name, value)
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array (n, m), got shape {arr.shape}")
    if shape is not None and arr.shape != shape:
        raise ValueError(f"{name} has shape {arr.shape}, expected {shape}")
    if arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ValueError(f"{name} must have at least one row and one column, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got NaN or inf entries")
    return arr


def check_vector(name: str, value: Any, length: int, what: str) -> FloatArray:
    """``value`` as a float64 ``(length,)`` vector without NaN; a scalar broadcasts."""
    arr = checks.real_array(name, value)
    if arr.ndim == 0:
        arr = np.full(length, float(arr))
    if arr.shape != (length,):
        raise ValueError(f"{name} has shape {arr.shape}, expected ({length},) {what}")
    if np.any(np.isnan(arr)):
        raise ValueError(f"{name} contains NaN")
    return arr


def check_bounds(u_min: Any, u_max: Any, m: int) -> tuple[FloatArray, FloatArray]:
    """Validate actuator bounds against ``m`` actuators; scalars broadcast."""
    lo = check_vector("u_min", u_min, m, f"to match the {m} columns of B")
    hi = check_vector("u_max", u_max, m, f"to match the {m} columns of B")
    bad = np.flatnonzero(lo > hi)
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"u_min must not exceed u_max: u_min[{i}] = {lo[i]:g} > u_max[{i}] = {hi[i]:g}"
        )
    if np.any(lo == np.inf) or np.any(hi == -np.inf):
        raise ValueError("u_min may not be +inf and u_max may not be -inf")
    return lo, hi


def weight_matrix(name: str, value: ArrayLike | None, size: int) -> FloatArray:
    """A weight given as None (identity), a scalar, a vector (diagonal) or a matrix."""
    if value is None:
        return np.eye(size)
    arr = checks.real_array(name, value)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.ndim == 1:
        if arr.shape != (size,):
            raise ValueError(
                f"{name} has shape {arr.shape}, expected ({size},) or ({size}, {size})"
            )
        if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
            raise ValueError(f"{name} must have finite positive diagonal entries, got {arr}")
        return np.diag(arr)
    if arr.shape != (size, size):
        raise ValueError(f"{name} has shape {arr.shape}, expected ({size},) or ({size}, {size})")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    if np.linalg.matrix_rank(arr) < size:
        raise ValueError(f"{name} must be nonsingular")
    return arr


def weight_vector(name: str, value: ArrayLike | None, size: int) -> FloatArray:
    """A diagonal weight given as None (ones), a scalar or a positive vector."""
    if value is None:
        return np.ones(size)
    arr = checks.real_array(name, value)
    if arr.ndim == 2:
        if arr.shape != (size, size) or np.any(arr != np.diag(np.diag(arr))):
            raise ValueError(
                f"{name} must be a diagonal ({size}, {size}) matrix or a ({size},) vector, "
                f"got shape {arr.shape}"
            )
        arr = np.diag(arr).copy()
    elif arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise ValueError(f"{name} has shape {arr.shape}, expected ({size},)")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"{name} must have finite positive entries, got {arr}")
    return arr


def preferred_control(u_pref: ArrayLike | None, m: int) -> FloatArray:
    """The preferred control ``u_pref`` as a finite ``(m,)`` vector; default zero."""
    if u_pref is None:
        return np.zeros(m)
    arr = check_vector("u_pref", u_pref, m, "(one per actuator)")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"u_pref must be finite, got {arr}")
    return arr


def check_demand(nu_d: ArrayLike, B: FloatArray) -> FloatArray:
    """``nu_d`` as a new float64 ``(n,)`` array for ``B`` of shape ``(n, m)``."""
    n = B.shape[0]
    if type(nu_d) is np.ndarray and nu_d.dtype == np.float64 and nu_d.shape == (n,):
        return nu_d.copy()  # the fast path; the result keeps its own copy
    arr = checks.real_array("nu_d", nu_d)
    if arr.shape != (n,):
        raise ValueError(
            f"nu_d has shape {arr.shape}, expected ({n},) to match B of shape {B.shape}"
        )
    return arr


def updated_bounds(
    lo: FloatArray,
    hi: FloatArray,
    u_min: OptionalArray,
    u_max: OptionalArray,
    check: Callable[[Any, Any], tuple[FloatArray, FloatArray]],
) -> tuple[FloatArray, FloatArray]:
    """The bounds ``(lo, hi)`` with ``u_min``/``u_max`` in their place (None keeps one),
    through ``check``; ``(lo, hi)`` themselves when neither is given."""
    if u_min is None and u_max is None:
        return lo, hi
    return check(lo if u_min is None else u_min, hi if u_max is None else u_max)
