"""Shared set-up of the LP-based allocators: column scaling and status mapping."""

from __future__ import annotations

import numpy as np

from . import _simplex
from ._base import FAILED, MAX_ITER, OPTIMAL, FloatArray


def column_scale(u_min: FloatArray, u_max: FloatArray) -> FloatArray:
    """Per-actuator scale ``max(|u_min|, |u_max|)`` so that scaled bounds lie in [-1, 1]."""
    s = np.maximum(np.abs(u_min), np.abs(u_max))
    return np.where(s > 0.0, s, 1.0)


def status_name(code: int) -> str:
    if code == _simplex.OPTIMAL:
        return OPTIMAL
    if code == _simplex.ITERATION_LIMIT:
        return MAX_ITER
    return FAILED
