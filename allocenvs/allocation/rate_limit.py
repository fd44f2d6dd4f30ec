"""Actuator rate limits as a moving box window around the previous command.

A rate limit ``rate_min <= du/dt <= rate_max`` over one control period ``dt``
becomes, for the next command, the box (Härkegård 2003; QCAT)

    max(u_min, u_prev + rate_min dt)  <=  u  <=  min(u_max, u_prev + rate_max dt).

:class:`RateLimited` wraps any allocator (it holds one; it is not a method
itself): before each call it moves the inner allocator's bounds to that window
(through ``update``, so warm starts stay valid), and after it remembers the
command.  If the window is empty because
the position bounds moved past the previous command faster than the rate
allows (an actuator failure, say), the position bounds win: the window
collapses onto the bound nearest the previous command.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..core import checks
from ._base import Allocator
from ._checks import OptionalArray, check_demand, check_vector, updated_bounds
from ._options import Configurable, Option, check_option_names
from ._result import AllocationResult, FloatArray

__all__ = ["RateLimited", "rate_window"]


def rate_window(
    u_prev: ArrayLike,
    u_min: ArrayLike,
    u_max: ArrayLike,
    rate_min: ArrayLike,
    rate_max: ArrayLike,
    dt: float,
) -> tuple[FloatArray, FloatArray]:
    """The box reachable from ``u_prev`` in ``dt`` within the position bounds."""
    up = np.asarray(u_prev, dtype=np.float64)
    lo_p = np.asarray(u_min, dtype=np.float64)
    hi_p = np.asarray(u_max, dtype=np.float64)
    lo = np.maximum(lo_p, up + np.asarray(rate_min, dtype=np.float64) * dt)
    hi = np.minimum(hi_p, up + np.asarray(rate_max, dtype=np.float64) * dt)
    empty = lo > hi
    if np.any(empty):
        target = np.clip(up, lo_p, hi_p)
        lo = np.where(empty, target, lo)
        hi = np.where(empty, target, hi)
    return lo, hi


def _rate(sign: float) -> Option[FloatArray]:
    def check(alloc: Any, name: str, value: Any) -> FloatArray:
        if value is None:
            raise TypeError(f"rate limits need rate_min, rate_max and dt; missing {name}")
        arr = check_vector(name, value, alloc.m, "(one per actuator)")
        if np.any(sign * arr < 0):
            raise ValueError(
                f"rate limits must satisfy rate_min <= 0 <= rate_max, got {name} = {arr}"
            )
        return arr

    return Option(None, check, f"Rate limit ({'upper' if sign > 0 else 'lower'}), u/s.",
                  "ArrayLike")  # fmt: skip


def _required(_a: Any, name: str, value: Any) -> float:
    if value is None:
        raise TypeError(f"rate limits need rate_min, rate_max and dt; missing {name}")
    return checks.positive(name, value)


def _u_init(alloc: Any, _name: str, value: Any) -> FloatArray | None:
    if value is None:
        return None
    arr = check_vector("u_init", value, alloc.m, "(one per actuator)")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"u_init must be finite, got {arr}")
    return arr


class RateLimited(Configurable):
    """Any allocator with actuator rate limits; see the module docstring.

    A wrapper, not an allocator method: it holds the inner allocator
    (:attr:`inner`) and the position bounds, and every call goes to the inner
    allocator's ``solve`` for the rate window of that call.  It has what
    :class:`~allocenvs.allocation.AllocatorLike` names.

    Parameters
    ----------
    inner : Allocator
        The allocator to wrap; its bounds at construction are the position bounds.
    rate_min, rate_max : array_like, shape (m,) or scalar
        Rate limits (units of ``u`` per second), ``rate_min <= 0 <= rate_max``.
    dt : float
        Control period in seconds.
    u_init : array_like, optional
        The command before the first call; default: the first call is limited
        by the position bounds only.

    Notes
    -----
    The demand policy, the tolerance of "met" and the statuses are the inner
    allocator's, for its current bounds (the rate window of the last call).
    """

    name: ClassVar[str] = "rate_limited"
    rate_min = _rate(-1.0)
    rate_max = _rate(1.0)
    dt = Option(None, _required, "Control period in seconds.", "float")
    u_init = Option(None, _u_init, "The command before the first call.", "ArrayLike | None")

    def __init__(self, inner: Allocator, **options: Any) -> None:
        if not isinstance(inner, Allocator):
            raise TypeError(f"inner must be an Allocator, got {type(inner).__name__}")
        check_option_names(type(self).__name__, options, self._option_names)
        self.inner = inner
        self.B: FloatArray = inner.B
        self.n, self.m = inner.n, inner.m
        # the position bounds: the inner allocator's, as its own checks accept them (a copy)
        self.u_min, self.u_max = inner._check_bounds(inner.u_min, inner.u_max)
        self._set_options(options)
        self._demand_limit = inner.demand_limit
        self.reset()

    def __call__(self, nu_d: ArrayLike) -> AllocationResult:
        """Allocate the demand ``nu_d`` (shape ``(n,)``), after checking it."""
        return self.solve(check_demand(nu_d, self.B))

    def reset(self) -> None:
        """Forget the previous command (back to ``u_init``) and the inner warm start.

        The inner allocator gets the position bounds back before its reset, so
        that its cold start is the one of a new allocator, not one computed from
        the last rate window.
        """
        self.u_prev: FloatArray | None = None if self.u_init is None else self.u_init.copy()
        if self.inner.u_min is not self.u_min or self.inner.u_max is not self.u_max:
            self.inner.update(u_min=self.u_min, u_max=self.u_max)
        self.inner.reset()

    @property
    def demand_limit(self) -> float:
        """The inner allocator's demand limit when it was wrapped or last updated here."""
        return self._demand_limit

    @property
    def attain_tolerance(self) -> tuple[float, float]:
        """The inner allocator's tolerance of "met" (for its current bounds)."""
        return self.inner.attain_tolerance

    def solve(self, nu_d: FloatArray) -> AllocationResult:
        """The inner allocator's answer for the rate window around the previous command."""
        if self.u_prev is None:
            lo, hi = self.u_min, self.u_max
        else:
            lo, hi = rate_window(
                self.u_prev, self.u_min, self.u_max, self.rate_min, self.rate_max, self.dt
            )
        self.inner.update(u_min=lo, u_max=hi)
        res = self.inner.solve(nu_d)
        self.u_prev = res.u.copy()
        return res

    def update(
        self, B: OptionalArray = None, u_min: OptionalArray = None, u_max: OptionalArray = None
    ) -> None:
        """Change ``B`` or the *position* bounds; the rate window follows.

        Both are checked as the inner allocator checks them (a method that
        needs finite bounds refuses infinite ones here, not at the next call),
        everything before anything changes, and the inner allocator's demand
        limit and tolerance follow the new ``B`` at once.
        """
        lo, hi = updated_bounds(self.u_min, self.u_max, u_min, u_max, self.inner._check_bounds)
        if B is not None:
            self.inner.update(B=B)
            self.B = self.inner.B
        self.u_min, self.u_max = lo, hi
        self._demand_limit = self.inner.demand_limit

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.inner!r}, dt={self.dt:g})"
