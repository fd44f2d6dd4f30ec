"""Common machinery of every allocator: input checks, the result type, the lifecycle.

Every allocator solves some version of

    find u  with  u_min <= u <= u_max  and  B u as close to nu_d as its criterion allows,

with ``B`` of shape ``(n, m)`` (``n`` virtual controls, ``m`` actuators).  The
allocator owns ``B`` and the bounds, so that the per-step call takes only the
demand: ``allocator(nu_d) -> AllocationResult``.  ``update`` changes ``B`` or the
bounds between steps (time-varying effectiveness, rate windows, failures) and
keeps any warm-start state that is still meaningful; ``reset`` drops it.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._finish import finish, max_abs

FloatArray = NDArray[np.float64]

# Status strings shared by every method.  A control loop always needs a ``u``,
# so saturation or an iteration limit is reported here, never raised.
OPTIMAL = "optimal"  # the method's problem was solved (demand met or best effort)
MAX_ITER = "max_iter"  # iteration limit reached; u is the last feasible iterate
NO_SCALE = "no_scale"  # DCA: no positive scale of nu_d is attainable, u = 0
FAILED = "failed"  # numerical failure; u is a safe fallback inside the bounds
SATURATED = "saturated"  # unmanaged methods: the unconstrained answer was clipped
SUCCESS_STATUSES = frozenset({OPTIMAL, SATURATED})

#: Demands larger than this many times the attainable range are rejected: no
#: method is accurate there (floating point loses the attainable part), and a
#: physical control loop never asks for them unless it has already failed.
DEMAND_RANGE_LIMIT = 1e9
#: With unbounded actuators the attainable range is infinite; demands beyond
#: this magnitude are still rejected (squares of them overflow in every method).
DEMAND_ABS_LIMIT = 1e100


@dataclass(frozen=True, slots=True)
class AllocationResult:
    """The answer of one allocation.

    Attributes
    ----------
    u : ndarray, shape (m,)
        Actuator command, always within ``[u_min, u_max]``.
    nu : ndarray, shape (n,)
        Achieved virtual control ``B @ u``.
    nu_d : ndarray, shape (n,)
        The demand the allocator was given.
    vce : float
        Virtual control error ``||nu_d - B u||_2`` (eq. 2.56).
    de : float
        Direction error (eq. 2.57, zero cases of SPEC §1.3).
    status : str
        ``"optimal"``, ``"saturated"``, ``"max_iter"``, ``"no_scale"`` or ``"failed"``.
    iterations : int
        Solver iterations (0 for closed forms).
    """

    u: FloatArray
    nu: FloatArray
    nu_d: FloatArray
    vce: float
    de: float
    status: str
    iterations: int

    @property
    def success(self) -> bool:
        """True when the method solved its problem (``optimal`` or ``saturated``)."""
        return self.status in SUCCESS_STATUSES


# Every allocation builds one result, so its construction is on the hot path: the
# frozen dataclass's __init__ goes through object.__setattr__ field by field (about
# 0.8 us); setting the slots through their descriptors is the same, at half the cost.
_SLOT_SETTERS = tuple(
    AllocationResult.__dict__[name].__set__
    for name in ("u", "nu", "nu_d", "vce", "de", "status", "iterations")
)


def _result(
    u: FloatArray, nu: FloatArray, nu_d: FloatArray, vce: float, de: float, status: str, it: int
) -> AllocationResult:
    res = object.__new__(AllocationResult)
    s_u, s_nu, s_nu_d, s_vce, s_de, s_status, s_it = _SLOT_SETTERS
    s_u(res, u)
    s_nu(res, nu)
    s_nu_d(res, nu_d)
    s_vce(res, vce)
    s_de(res, de)
    s_status(res, status)
    s_it(res, it)
    return res


def _as_matrix(name: str, value: ArrayLike, shape: tuple[int, int] | None = None) -> FloatArray:
    arr = np.array(value, dtype=np.float64)
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array (n, m), got shape {arr.shape}")
    if shape is not None and arr.shape != shape:
        raise ValueError(f"{name} has shape {arr.shape}, expected {shape}")
    if arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ValueError(f"{name} must have at least one row and one column, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got NaN or inf entries")
    return arr


def _as_vector(name: str, value: ArrayLike, length: int, what: str) -> FloatArray:
    arr = np.array(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full(length, float(arr))
    if arr.shape != (length,):
        raise ValueError(f"{name} has shape {arr.shape}, expected ({length},) {what}")
    if np.any(np.isnan(arr)):
        raise ValueError(f"{name} contains NaN")
    return arr


def check_bounds(u_min: ArrayLike, u_max: ArrayLike, m: int) -> tuple[FloatArray, FloatArray]:
    """Validate actuator bounds against ``m`` actuators; scalars broadcast."""
    lo = _as_vector("u_min", u_min, m, f"to match the {m} columns of B")
    hi = _as_vector("u_max", u_max, m, f"to match the {m} columns of B")
    bad = np.flatnonzero(lo > hi)
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"u_min must not exceed u_max: u_min[{i}] = {lo[i]:g} > u_max[{i}] = {hi[i]:g}"
        )
    if np.any(lo == np.inf) or np.any(hi == -np.inf):
        raise ValueError("u_min may not be +inf and u_max may not be -inf")
    return lo, hi


def weight_matrix(name: str, value: ArrayLike | None, size: int) -> FloatArray:
    """A weight given as None (identity), a scalar, a vector (diagonal) or a matrix."""
    if value is None:
        return np.eye(size)
    arr = np.array(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.ndim == 1:
        if arr.shape != (size,):
            raise ValueError(
                f"{name} has shape {arr.shape}, expected ({size},) or ({size}, {size})"
            )
        if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
            raise ValueError(f"{name} must have finite positive diagonal entries, got {arr}")
        return np.diag(arr)
    if arr.shape != (size, size):
        raise ValueError(f"{name} has shape {arr.shape}, expected ({size},) or ({size}, {size})")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    if np.linalg.matrix_rank(arr) < size:
        raise ValueError(f"{name} must be nonsingular")
    return arr


def weight_vector(name: str, value: ArrayLike | None, size: int) -> FloatArray:
    """A diagonal weight given as None (ones), a scalar or a positive vector."""
    if value is None:
        return np.ones(size)
    arr = np.array(value, dtype=np.float64)
    if arr.ndim == 2:
        if arr.shape != (size, size) or np.any(arr != np.diag(np.diag(arr))):
            raise ValueError(
                f"{name} must be a diagonal ({size}, {size}) matrix or a ({size},) vector"
            )
        arr = np.diag(arr).copy()
    elif arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise ValueError(f"{name} has shape {arr.shape}, expected ({size},)")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"{name} must have finite positive entries, got {arr}")
    return arr


def preferred_control(u_pref: ArrayLike | None, m: int) -> FloatArray:
    """The preferred control ``u_pref`` as a finite ``(m,)`` vector; default zero."""
    if u_pref is None:
        return np.zeros(m)
    arr = _as_vector("u_pref", u_pref, m, "(one per actuator)")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"u_pref must be finite, got {arr}")
    return arr


def positive_scalar(name: str, value: float) -> float:
    val = float(value)
    if not (math.isfinite(val) and val > 0):
        raise ValueError(f"{name} must be a finite positive number, got {value!r}")
    return val


def positive_int(name: str, value: int) -> int:
    if isinstance(value, bool) or int(value) != value or int(value) < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


class Allocator(abc.ABC):
    """Base class of every allocator.

    Parameters
    ----------
    B : array_like, shape (n, m)
        Control effectiveness matrix, ``nu = B u``.
    u_min, u_max : array_like, shape (m,) or scalar
        Actuator bounds; ``u_min <= u_max``.  Equal bounds fix an actuator
        (a failure); ``-inf``/``inf`` are allowed where a method says so.

    Subclasses implement ``_solve(nu_d) -> (u, status, iterations)`` and take
    their options as keyword-only arguments, so an unknown option is a
    ``TypeError``.
    """

    name: ClassVar[str] = ""
    #: Whether the method needs finite bounds (LP, interior point, ...).
    requires_finite_bounds: ClassVar[bool] = True
    #: Unmanaged methods (their answer *is* the clipped one) report ``saturated``.
    clips: ClassVar[bool] = False

    def __init__(self, B: ArrayLike, u_min: ArrayLike, u_max: ArrayLike) -> None:
        self.B = _as_matrix("B", B)
        self.n, self.m = self.B.shape
        self.u_min, self.u_max = self._check_bounds(u_min, u_max)
        self._set_demand_limit()

    def _set_demand_limit(self) -> None:
        reach = np.maximum(np.abs(self.u_min), np.abs(self.u_max))
        with np.errstate(invalid="ignore"):  # 0 * inf: an unused unbounded actuator
            span = np.where(self.B != 0.0, np.abs(self.B) * reach, 0.0).sum(axis=1)
        limit = DEMAND_RANGE_LIMIT * (1.0 + float(np.max(span)))
        self._demand_limit = min(limit, DEMAND_ABS_LIMIT)

    # ----------------------------------------------------------------- lifecycle
    def __call__(self, nu_d: ArrayLike) -> AllocationResult:
        """Allocate the demand ``nu_d`` (shape ``(n,)``), after checking it."""
        return self.solve(self._check_demand(nu_d))

    def solve(self, nu_d: FloatArray) -> AllocationResult:
        """Allocate a demand the caller has already checked: float64, shape ``(n,)``, finite.

        The hot path for callers that validate once themselves (the env
        wrapper); anything else should call the allocator, which checks.
        """
        u, nu, vce, de, finite, clipped, status, iterations = self._solve_and_finish(nu_d)
        if not finite:
            u, status = self._fallback(), FAILED
            u, nu, vce, de, _, _ = finish(self.B, u, self.u_min, self.u_max, nu_d)
            self.reset()
        elif clipped and status == OPTIMAL and self.clips:
            status = SATURATED
        return _result(u, nu, nu_d, vce, de, status, iterations)

    def update(
        self,
        B: ArrayLike | None = None,
        u_min: ArrayLike | None = None,
        u_max: ArrayLike | None = None,
    ) -> None:
        """Change the effectiveness matrix and/or the bounds between calls.

        Shapes must stay the same.  Warm-start state is kept where it is still
        valid (it is projected onto the new bounds), so a rate window that
        moves every step costs nothing extra.
        """
        if B is not None:
            self.B = _as_matrix("B", B, (self.n, self.m))
        if u_min is not None or u_max is not None:
            lo = self.u_min if u_min is None else u_min
            hi = self.u_max if u_max is None else u_max
            self.u_min, self.u_max = self._check_bounds(lo, hi)
        self._set_demand_limit()
        self._on_update(B is not None, u_min is not None or u_max is not None)

    def reset(self) -> None:  # noqa: B027 - optional hook, most methods are stateless
        """Forget warm-start state, so the next call starts cold."""

    # ------------------------------------------------------------------ helpers
    def _check_bounds(self, u_min: ArrayLike, u_max: ArrayLike) -> tuple[FloatArray, FloatArray]:
        lo, hi = check_bounds(u_min, u_max, self.m)
        if self.requires_finite_bounds and not (
            np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))
        ):
            raise ValueError(f"the {self.name!r} allocator needs finite u_min and u_max")
        return lo, hi

    def _check_demand(self, nu_d: ArrayLike) -> FloatArray:
        arr = np.array(nu_d, dtype=np.float64)
        if arr.shape != (self.n,):
            raise ValueError(
                f"nu_d has shape {arr.shape}, expected ({self.n},) "
                f"to match B of shape {self.B.shape}"
            )
        size = max_abs(arr)  # inf if an entry is not finite
        if size > self._demand_limit:
            if not math.isfinite(size):
                raise ValueError(f"nu_d must be finite, got {arr}")
            raise ValueError(
                f"nu_d has an entry of magnitude {size:.3g}, beyond {self._demand_limit:.3g} "
                f"({DEMAND_RANGE_LIMIT:g} times the attainable range, at most "
                f"{DEMAND_ABS_LIMIT:g}): no allocator is accurate there; the demand is out "
                "of any physical scale"
            )
        return arr

    def _fallback(self) -> FloatArray:
        """A command inside the bounds, as close to zero as possible."""
        return np.clip(np.zeros(self.m), self.u_min, self.u_max)

    def _on_update(self, B_changed: bool, bounds_changed: bool) -> None:  # noqa: B027
        """Hook: recompute whatever depends on ``B`` or the bounds."""

    def _solve_and_finish(
        self, nu_d: FloatArray
    ) -> tuple[FloatArray, FloatArray, float, float, bool, bool, str, int]:
        """:meth:`_solve`, then the compiled clip and metrics; a method may fuse the two."""
        u, status, iterations = self._solve(nu_d)
        u, nu, vce, de, finite, clipped = finish(self.B, u, self.u_min, self.u_max, nu_d)
        return u, nu, vce, de, finite, clipped, status, iterations

    @abc.abstractmethod
    def _solve(self, nu_d: FloatArray) -> tuple[FloatArray, str, int]:
        """Return ``(u, status, iterations)``; ``u`` may be clipped afterwards."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}(n={self.n}, m={self.m})"

    def options(self) -> dict[str, Any]:
        """The method's options as given (for logs and result metadata)."""
        return dict(getattr(self, "_options", {}))
