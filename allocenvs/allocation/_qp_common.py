"""What the three QP methods (wls, pdip, osqp) share: the tolerance of "met".

They solve

    min_u ||Wu (u - u_pref)||^2 + gamma ||Wv (B u - nu_d)||^2   s.t. the box,

so even an exact solver misses an attainable demand on purpose: without the
box, along the singular direction ``i`` of ``Wv B Wu^-1`` (singular value
``s_i``) the weighted error is ``1 / (1 + gamma s_i^2)`` of the demand.  An
attainable demand along ``i`` is at most ``s_i`` times the box's weighted
radius, about ``(s_i / s_max) R`` for the attainable range ``R``, so the miss
relative to ``R`` is at most

    max_i  (s_i / s_max) / (1 + gamma s_i^2),

times ``cond(Wv)`` for the change from the weighted to the Euclidean error.
The box changes which actuators are free at the optimum, so the ``s_i`` are
taken over all free actuators together and over each one alone (its weighted
column's norm: with the others at bounds, one actuator carries the rest).
Four times the largest term is the method's relative tolerance of "met",
capped at :data:`QP_RTOL_CAP`: past the cap the
weights, not the actuators, decide the answer (e.g. ``Wu = I`` on rotor speeds
squared of order 1e4), and "met" would mean nothing, so such a QP reports its
misses as ``saturated``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._result import FloatArray

#: Largest relative tolerance of "met" a QP method is given (see the module docstring).
QP_RTOL_CAP = 1e-3


def qp_attain_rtol(alloc: Any, Wu: FloatArray, numeric: float) -> float:
    """Relative tolerance of "met" for ``alloc``'s QP (``Wu`` as a matrix), at least ``numeric``.

    Only the actuators that can move count (``u_min < u_max``): a failed
    actuator held at a bound is part of the demand's offset, not of the
    trade-off.  ``alloc`` needs ``B``, ``Wv``, ``gamma`` and the bounds.
    """
    free = alloc.u_max > alloc.u_min
    if not np.any(free):
        return numeric
    Wu_inv = np.linalg.inv(Wu)[:, free]
    M = alloc.Wv @ alloc.B @ Wu_inv
    sv = np.linalg.svd(M, compute_uv=False)
    top = float(sv[0]) if sv.size else 0.0
    if not top > 0.0:
        return numeric
    # the singular values of the free actuators together, and of each alone: at the
    # optimum some actuators sit at a bound, and one left free alone sees only its
    # own column (whose norm can be far below the smallest singular value of all)
    sv = np.concatenate([sv, np.linalg.norm(M, axis=0)])
    sv = sv[sv > 1e-12 * top]
    trade = float(np.max((sv / top) / (1.0 + alloc.gamma * sv * sv)))
    cond_wv = float(np.linalg.cond(alloc.Wv))
    return max(numeric, min(QP_RTOL_CAP, 4.0 * cond_wv * trade))
