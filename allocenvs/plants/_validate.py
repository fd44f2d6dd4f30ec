"""Argument checks shared by the plants' public (non-compiled) functions."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def vector(name: str, value: ArrayLike, length: int) -> FloatArray:
    """``value`` as a finite float64 vector of ``length`` entries, or ValueError naming it."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a vector of {length} numbers, got {value!r}") from exc
    if arr.shape != (length,):
        raise ValueError(f"{name} has shape {arr.shape}, expected ({length},)")
    # The sum is a cheap screen (NaN and inf propagate); only a non-finite sum pays for isfinite.
    if not math.isfinite(arr.sum()) and not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {arr}")
    return np.ascontiguousarray(arr)


def finite(name: str, value: float) -> float:
    """``value`` as a finite float, or ValueError naming it."""
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return out


def positive(name: str, value: float) -> float:
    """``value`` as a positive finite float, or ValueError naming it."""
    out = float(value)
    if not (math.isfinite(out) and out > 0.0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return out


def count(name: str, value: int) -> int:
    """``value`` as a positive int, or ValueError naming it."""
    if isinstance(value, bool) or int(value) != value or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)
