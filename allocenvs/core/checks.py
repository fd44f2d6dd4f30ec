"""Argument checks shared by every layer: each error names the argument and what was expected.

Arrays go through :func:`real_array`, which refuses what numpy would otherwise
accept silently or with a message that does not say which argument was wrong:
strings, dictionaries and sets, ragged nested lists, complex numbers (numpy
would drop the imaginary part), booleans and objects.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "array",
    "choice",
    "count",
    "finite",
    "nonnegative",
    "ordered",
    "positive",
    "positive_vector",
    "real_array",
    "rotation",
    "spd_matrix",
    "vector",
]

FloatArray = NDArray[np.float64]

_REAL_KINDS = frozenset("iuf")


def real_array(name: str, value: Any) -> FloatArray:
    """``value`` as a float64 array (a new one), or an error naming ``name``.

    Raises ``TypeError`` for strings, bytes, mappings, sets and ``None``, and
    ``ValueError`` for ragged sequences and for complex, boolean or object data.
    """
    if value is None or isinstance(value, (str, bytes, dict, set, frozenset)):
        raise TypeError(f"{name} must be an array of real numbers, got {type(value).__name__}")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nested sequences, odd objects
        raise ValueError(
            f"{name} must be an array of real numbers, got {value!r} ({exc})"
        ) from None
    if raw.dtype.kind not in _REAL_KINDS:
        what = {"c": "complex", "b": "boolean", "U": "string", "S": "bytes"}.get(
            raw.dtype.kind, f"{raw.dtype} (e.g. ragged or mixed)"
        )
        raise ValueError(f"{name} must be an array of real numbers, got {what} data: {value!r}")
    return np.array(raw, dtype=np.float64)


def array(name: str, value: ArrayLike, shape: tuple[int, ...]) -> FloatArray:
    """``value`` as a finite float64 array of ``shape``, or ValueError naming it."""
    arr = real_array(name, value)
    if arr.shape != shape:
        raise ValueError(f"{name} has shape {arr.shape}, expected {shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def vector(name: str, value: ArrayLike, length: int) -> FloatArray:
    """``value`` as a finite, contiguous float64 vector of ``length`` entries."""
    arr = real_array(name, value)
    if arr.shape != (length,):
        raise ValueError(f"{name} has shape {arr.shape}, expected ({length},)")
    # The sum is a cheap screen (NaN and inf propagate); only a non-finite sum pays for isfinite.
    if not math.isfinite(arr.sum()) and not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {arr}")
    return arr


def rotation(name: str, value: ArrayLike, tol: float = 1e-6) -> FloatArray:
    """``value`` as a 3 x 3 rotation matrix (orthonormal within ``tol``, det +1)."""
    R = array(name, value, (3, 3))
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > tol or np.linalg.det(R) < 0.0:
        raise ValueError(f"{name} must be a rotation matrix (|R^T R - I| = {err:.3g})")
    return R


def _number(name: str, value: Any) -> float:
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in _REAL_KINDS:
        return float(value)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__} {value!r}")
    if isinstance(value, complex | np.complexfloating):
        raise TypeError(f"{name} must be a real number, got complex {value!r}")
    return float(value)


def finite(name: str, value: float) -> float:
    """``value`` as a finite float, or an error naming it."""
    out = _number(name, value)
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return out


def positive(name: str, value: float) -> float:
    """``value`` as a positive finite float, or an error naming it."""
    out = _number(name, value)
    if not (math.isfinite(out) and out > 0.0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return out


def nonnegative(name: str, value: float) -> float:
    """``value`` as a finite float ``>= 0``, or an error naming it."""
    out = _number(name, value)
    if not (math.isfinite(out) and out >= 0.0):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return out


def count(name: str, value: int) -> int:
    """``value`` as a positive int (an integral float such as ``5.0`` is accepted)."""
    out = _number(name, value)
    if not (math.isfinite(out) and out == int(out) and out >= 1):
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(out)


def choice(name: str, value: Any, options: Sequence[Any]) -> Any:
    """``value`` if it is one of ``options``, else ValueError listing them."""
    if value not in options:
        raise ValueError(f"{name} must be one of {list(options)}, got {value!r}")
    return value


def ordered(lo_name: str, lo: float, hi_name: str, hi: float) -> tuple[float, float]:
    """``(lo, hi)`` as finite floats with ``lo < hi``, or an error naming both."""
    lo_f, hi_f = finite(lo_name, lo), finite(hi_name, hi)
    if not lo_f < hi_f:
        raise ValueError(f"{lo_name} must be below {hi_name}, got {lo!r} and {hi!r}")
    return lo_f, hi_f


def positive_vector(name: str, value: ArrayLike, length: int) -> FloatArray:
    """``value`` as a vector (see :func:`vector`) whose entries are all positive."""
    arr = vector(name, value, length)
    if not np.all(arr > 0.0):
        raise ValueError(f"{name} must have {length} positive entries, got {arr.tolist()}")
    return arr


def spd_matrix(name: str, value: ArrayLike, size: int, tol: float = 1e-12) -> FloatArray:
    """``value`` as a ``size x size`` symmetric (within ``tol``) positive definite matrix."""
    A = array(name, value, (size, size))
    if np.abs(A - A.T).max() > tol or np.linalg.eigvalsh(A)[0] <= 0.0:
        raise ValueError(f"{name} must be symmetric positive definite, got {A.tolist()}")
    return A
