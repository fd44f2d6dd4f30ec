"""Where a QP allocator's answer is documented as exact (docs/allocation.md, "Conditioning ranges").

For ``min ||Wu (u - u_pref)||^2 + gamma ||Wv (B u - nu_d)||^2`` over the box:

* :func:`kappa` is ``gamma max_j ||Wv B_j||^2 / min_j Wu_jj^2`` over the free
  actuators (``u_min < u_max``): the error term's curvature over the control
  term's.  Up to :data:`KAPPA_EXACT` the QP methods meet an attainable demand
  and split it as BVLS does; beyond it the control term nears the rounding of
  the error term;
* :func:`columns_separated`: no two actuators' columns of ``B`` within 1e-6 rad
  of parallel, where the LP methods (simplex, dca, linf) meet every
  attainable demand (two nearer make their bases ill-conditioned, ~1e10, and
  their answers accurate to ~1e-5 of the range only);
* :func:`spans_resolvable`: the free actuators' weighted ranges
  ``|Wu_jj| (u_max_j - u_min_j)`` lie within :data:`SPAN_RATIO` of each other.
  PDIP's and OSQP's stopping rules are relative to the largest terms, so a
  range far below the others is below their tolerance; the active-set WLS has
  no such limit.

Use them to know whether a setup is in the range the tests and the soak hold
the methods to (``scripts/soak.py``, ``tests/test_allocation_contract.py``).
:data:`QP_RTOL_CAP` is the cap on a QP method's relative tolerance of "met"
(docs/allocation.md, "The tolerance of met"): a QP at its cap is decided by its
weights, not its actuators, so its misses of attainable demands are no failure.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._qp_common import QP_RTOL_CAP

__all__ = [
    "KAPPA_EXACT",
    "QP_RTOL_CAP",
    "SPAN_RATIO",
    "columns_separated",
    "in_exact_range",
    "kappa",
    "spans_resolvable",
]

#: the largest :func:`kappa` at which the QP methods' answers are documented as exact
KAPPA_EXACT = 1e12
#: the widest ratio of weighted actuator ranges PDIP and OSQP resolve
SPAN_RATIO = 1e4


def _free_and_Wu(alloc: Any) -> tuple[np.ndarray, np.ndarray]:
    free = np.asarray(alloc.u_max > alloc.u_min)
    Wu = alloc.Wu if alloc.Wu.ndim == 1 else np.diag(alloc.Wu)
    return free, np.abs(Wu)


def kappa(alloc: Any) -> float:
    """``gamma max_j ||Wv B_j||^2 / min_j Wu_jj^2`` over the free actuators (0 if none).

    ``alloc``: a QP allocator (``wls``, ``pdip``, ``osqp``: ``B``, ``Wv``, ``Wu``,
    ``gamma``, ``u_min``, ``u_max``)."""
    free, Wu = _free_and_Wu(alloc)
    if not free.any():
        return 0.0
    cols = np.sum((alloc.Wv @ alloc.B[:, free]) ** 2, axis=0)
    return float(alloc.gamma * cols.max() / np.min(Wu[free] ** 2))


def spans_resolvable(alloc: Any) -> bool:
    """The free actuators' ``|Wu_jj| (u_max_j - u_min_j)`` within :data:`SPAN_RATIO`."""
    free, Wu = _free_and_Wu(alloc)
    if not free.any():
        return True
    w = Wu[free] * (alloc.u_max - alloc.u_min)[free]
    return bool(w.max() <= SPAN_RATIO * w.min())


def columns_separated(B: np.ndarray) -> bool:
    """No two nonzero columns of ``B`` within 1e-6 rad of parallel (``|cos| < 1 - 5e-13``).

    Held actuators count too: their ``B u`` moves to the demand along their column.
    """
    B = np.asarray(B, dtype=np.float64)
    norms = np.linalg.norm(B, axis=0)
    C = B[:, norms > 0] / norms[norms > 0]
    cos = np.abs(C.T @ C) - np.eye(C.shape[1])
    return bool(np.all(cos < 1.0 - 5e-13))


def in_exact_range(method: str, alloc: Any) -> bool:
    """``method``'s answers on ``alloc``'s data are in its documented exact range."""
    return kappa(alloc) <= KAPPA_EXACT and (method == "wls" or spans_resolvable(alloc))
