"""Helpers for the plants' frozen parameter dataclasses (private to :mod:`allocenvs.plants`)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray


def to_tuple(arr: NDArray[np.float64]) -> Any:
    """``arr`` as nested tuples of Python floats (hashable, immutable dataclass fields)."""
    if arr.ndim == 1:
        return tuple(float(x) for x in arr)
    return tuple(to_tuple(row) for row in arr)
