"""Helpers the plants share (private to :mod:`allocenvs.plants`).

Their frozen parameter dataclasses' fields, and the checks of a state and a
command before a public function hands them to a compiled kernel.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core.checks import vector


def state_and_command(
    x: ArrayLike, u: ArrayLike, n_state: int, n_input: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``x`` and ``u`` as finite float64 vectors of ``n_state`` and ``n_input`` entries.

    Raises ``ValueError`` naming ``x`` or ``u`` otherwise.
    """
    return vector("x", x, n_state), vector("u", u, n_input)


def to_tuple(arr: NDArray[np.float64]) -> Any:
    """``arr`` as nested tuples of Python floats (hashable, immutable dataclass fields)."""
    if arr.ndim == 1:
        return tuple(float(x) for x in arr)
    return tuple(to_tuple(row) for row in arr)
