"""Control allocation: map a demanded virtual control ``nu_d`` to actuator commands ``u``.

Every method here solves some version of

    find u in [u_min, u_max] with B u as close to nu_d as its criterion allows,

with ``B`` of shape ``(n, m)``.  Build one with :func:`make_allocator` and call
it with the demand::

    alloc = make_allocator("wls", B, u_min, u_max, gamma=1e6)
    res = alloc(nu_d)   # AllocationResult: u, nu, nu_d, vce, de, status, iterations,
                        # attained, extras

Registered methods (:data:`ALLOCATORS`): ``pinv`` (pseudo-inverse, clipped; the
dissertation's ``none``, still accepted as an alias, :data:`ALLOCATOR_ALIASES`),
``dca`` (direct allocation), ``simplex`` (l1 error LP), ``wls`` (active-set
weighted least squares), ``pdip`` (interior point), ``osqp`` (the same QP by
OSQP), ``sla`` (static load allocation), ``linf`` (l-infinity load
balancing), ``cgi`` (redistributed pseudo-inverse) and ``sequential``
(PX4-style prioritised desaturation).  Rate limits wrap any of them
(:class:`RateLimited`, what :func:`make_allocator` returns when given rate
limits); :class:`AllocatorLike` is what both have.

Statuses, the demand policy and each method's conditioning range: ``docs/allocation.md``.
This layer depends on numpy, scipy, numba and OSQP only (no gymnasium).
"""

from ._base import Allocator, AllocatorLike
from ._options import Option
from ._result import (
    DEMAND_ABS_LIMIT,
    DEMAND_RANGE_LIMIT,
    FAILED,
    MAX_ITER,
    NO_SCALE,
    OPTIMAL,
    SATURATED,
    STATUSES,
    SUCCESS_STATUSES,
    AllocationResult,
)
from .cgi import CGI
from .dca import DCA
from .linf import LInf
from .metrics import direction_error, vce_and_de, virtual_control_error
from .osqp_qp import OSQPAllocator
from .pdip import PDIP
from .pseudo_inverse import PseudoInverse, weighted_pseudo_inverse
from .rate_limit import RateLimited, rate_window
from .registry import (
    ALLOCATOR_ALIASES,
    ALLOCATORS,
    allocator_class,
    make_allocator,
    register_allocator,
)
from .sequential import SequentialDesaturation
from .simplex import Simplex
from .sla import (
    SLA,
    grasp_matrix,
    internal_moment,
    internal_wrench,
    load_sharing_closed_form,
    share_weights,
    virtual_centre_offset,
)
from .wls import WLS

__all__ = [
    "ALLOCATORS",
    "ALLOCATOR_ALIASES",
    "CGI",
    "DCA",
    "DEMAND_ABS_LIMIT",
    "DEMAND_RANGE_LIMIT",
    "FAILED",
    "MAX_ITER",
    "NO_SCALE",
    "OPTIMAL",
    "PDIP",
    "SATURATED",
    "SLA",
    "STATUSES",
    "SUCCESS_STATUSES",
    "WLS",
    "AllocationResult",
    "Allocator",
    "AllocatorLike",
    "LInf",
    "OSQPAllocator",
    "Option",
    "PseudoInverse",
    "RateLimited",
    "SequentialDesaturation",
    "Simplex",
    "allocator_class",
    "direction_error",
    "grasp_matrix",
    "internal_moment",
    "internal_wrench",
    "load_sharing_closed_form",
    "make_allocator",
    "rate_window",
    "register_allocator",
    "share_weights",
    "vce_and_de",
    "virtual_centre_offset",
    "virtual_control_error",
    "weighted_pseudo_inverse",
]
