"""What one allocation answers: the statuses, the demand limits and :class:`AllocationResult`.

The bottom of the allocation package (numpy only): every method's answer is
an :class:`AllocationResult` whose ``status`` is one of :data:`STATUSES`, built
by :class:`~allocenvs.allocation.Allocator` through :func:`_result` (the hot
path's constructor).  The demand limits say which demands are solved as given;
the demand policy that applies them is :class:`~allocenvs.allocation.Allocator`'s.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

# ----------------------------------------------------------------- statuses
# A control loop always needs a ``u``, so saturation, an iteration limit or a
# numerical failure is reported here, never raised.  The table of what each means
# for every method is in docs/allocation.md.
OPTIMAL = "optimal"  # the method solved its problem and the demand was met
SATURATED = "saturated"  # the method solved its problem; the demand was not met
MAX_ITER = "max_iter"  # iteration limit reached; u is the last (feasible) iterate
NO_SCALE = "no_scale"  # DCA: no positive scale of nu_d is attainable; u = 0 (projected)
FAILED = "failed"  # numerical failure; u is a safe command inside the bounds
STATUSES = (OPTIMAL, SATURATED, MAX_ITER, NO_SCALE, FAILED)
SUCCESS_STATUSES = frozenset({OPTIMAL, SATURATED})

#: Demands beyond this many times the attainable range are solved at their own
#: direction, scaled down to this limit: beyond it the answer no longer depends
#: on the magnitude to floating-point accuracy, and the squares inside the QP
#: methods would overflow.
DEMAND_RANGE_LIMIT = 1e9
#: With an unbounded actuator the attainable range is infinite; the limit is
#: then this magnitude (its square, 1e200, still fits a float64 with room).
DEMAND_ABS_LIMIT = 1e100

#: The empty ``extras`` mapping every result without per-method outputs shares.
NO_EXTRAS: Mapping[str, Any] = MappingProxyType({})


@dataclass(frozen=True, slots=True)
class AllocationResult:
    """The answer of one allocation.

    Attributes
    ----------
    u : ndarray, shape (m,)
        Actuator command, always within ``[u_min, u_max]`` and finite.
    nu : ndarray, shape (n,)
        Achieved virtual control ``B @ u``.
    nu_d : ndarray, shape (n,)
        The demand as given (also when it was beyond the demand limit).
    vce : float
        Virtual control error ``||nu_d - B u||_2`` (eq. 2.56).
    de : float
        Direction error (eq. 2.57, zero cases of U-06).
    status : str
        ``"optimal"`` (problem solved, demand met), ``"saturated"`` (problem
        solved, demand not met), ``"max_iter"``, ``"no_scale"`` or ``"failed"``.
    iterations : int
        Solver iterations (0 for closed forms).
    attained : bool
        Whether the demand was met: ``vce`` within the method's tolerance
        (:attr:`Allocator.attain_tolerance`), whatever the status.
    extras : Mapping[str, Any]
        Per-method outputs of this call (e.g. DCA's ``"scale"``); empty for most.
    """

    u: FloatArray
    nu: FloatArray
    nu_d: FloatArray
    vce: float
    de: float
    status: str
    iterations: int
    attained: bool
    extras: Mapping[str, Any]

    @property
    def success(self) -> bool:
        """True when the method solved its problem (``optimal`` or ``saturated``)."""
        return self.status in SUCCESS_STATUSES


# Every allocation builds one result, so its construction is on the hot path: the
# frozen dataclass's __init__ goes through object.__setattr__ field by field; setting
# the slots through their descriptors is the same, at half the cost.
_SLOT_SETTERS = tuple(
    AllocationResult.__dict__[name].__set__
    for name in ("u", "nu", "nu_d", "vce", "de", "status", "iterations", "attained", "extras")
)


def _result(
    u: FloatArray,
    nu: FloatArray,
    nu_d: FloatArray,
    vce: float,
    de: float,
    status: str,
    it: int,
    attained: bool,
    extras: Mapping[str, Any],
) -> AllocationResult:
    res = object.__new__(AllocationResult)
    s_u, s_nu, s_nu_d, s_vce, s_de, s_status, s_it, s_att, s_ex = _SLOT_SETTERS
    s_u(res, u)
    s_nu(res, nu)
    s_nu_d(res, nu_d)
    s_vce(res, vce)
    s_de(res, de)
    s_status(res, status)
    s_it(res, it)
    s_att(res, attained)
    s_ex(res, extras)
    return res
