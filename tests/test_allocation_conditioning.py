"""allocenvs.allocation.conditioning: kappa and the documented exact ranges, by hand."""

from __future__ import annotations

import numpy as np
import pytest

from allocenvs.allocation import (
    ALLOCATORS,
    make_allocator,
)

ALL = sorted(ALLOCATORS)


def test_conditioning_range_by_hand() -> None:
    """kappa = gamma max_j ||Wv B_j||^2 / min_j Wu_jj^2 over the free actuators (docs)."""
    from allocenvs.allocation.conditioning import in_exact_range, kappa, spans_resolvable

    B = np.array([[2.0, 0.0, 0.0], [0.0, 1.0, 5.0]])
    lo, hi = np.array([-1.0, -1.0, 0.3]), np.array([1.0, 1.0, 0.3])  # actuator 3 is fixed
    alloc = make_allocator("wls", B, lo, hi, gamma=10.0, Wu=[1.0, 0.5, 1e-9])
    assert kappa(alloc) == pytest.approx(10.0 * 4.0 / 0.25)  # the fixed column is left out
    assert spans_resolvable(alloc)
    tiny = make_allocator("pdip", B, lo, hi, gamma=10.0, Wu=[1.0, 1e-5, 1.0])
    assert not spans_resolvable(tiny) and not in_exact_range("pdip", tiny)
    assert in_exact_range("wls", make_allocator("wls", B, lo, hi, gamma=10.0, Wu=[1.0, 1e-5, 1.0]))
    assert not in_exact_range("wls", make_allocator("wls", B, lo, hi, gamma=1e13))
