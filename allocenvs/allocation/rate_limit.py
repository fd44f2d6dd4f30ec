"""Actuator rate limits as a moving box window around the previous command.

A rate limit ``rate_min <= du/dt <= rate_max`` over one control period ``dt``
becomes, for the next command, the box (Härkegård 2003; QCAT)

    max(u_min, u_prev + rate_min dt)  <=  u  <=  min(u_max, u_prev + rate_max dt).

:class:`RateLimited` wraps any allocator: before each call it moves the inner
allocator's bounds to that window (through ``update``, so warm starts stay
valid), and after it remembers the command.  If the window is empty because
the position bounds moved past the previous command faster than the rate
allows (an actuator failure, say), the position bounds win: the window
collapses onto the bound nearest the previous command.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ._base import (
    AllocationResult,
    Allocator,
    FloatArray,
    _as_vector,
    check_bounds,
    positive_scalar,
)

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


class RateLimited(Allocator):
    """Any allocator with actuator rate limits; see the module docstring.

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
    """

    name: ClassVar[str] = "rate_limited"
    requires_finite_bounds: ClassVar[bool] = False

    def __init__(
        self,
        inner: Allocator,
        *,
        rate_min: ArrayLike,
        rate_max: ArrayLike,
        dt: float,
        u_init: ArrayLike | None = None,
    ) -> None:
        if not isinstance(inner, Allocator):
            raise TypeError(f"inner must be an Allocator, got {type(inner).__name__}")
        self.inner = inner
        super().__init__(inner.B, inner.u_min, inner.u_max)
        m = self.m
        self.rate_min = _as_vector("rate_min", rate_min, m, "(one per actuator)")
        self.rate_max = _as_vector("rate_max", rate_max, m, "(one per actuator)")
        if np.any(self.rate_min > 0) or np.any(self.rate_max < 0):
            raise ValueError("rate limits must satisfy rate_min <= 0 <= rate_max")
        self.dt = positive_scalar("dt", dt)
        self._u_init = (
            None if u_init is None else _as_vector("u_init", u_init, m, "(one per actuator)")
        )
        if self._u_init is not None and not np.all(np.isfinite(self._u_init)):
            raise ValueError(f"u_init must be finite, got {self._u_init}")
        self.reset()

    def reset(self) -> None:
        self.u_prev: FloatArray | None = None if self._u_init is None else self._u_init.copy()
        self.inner.reset()

    def solve(self, nu_d: FloatArray) -> AllocationResult:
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
        self,
        B: ArrayLike | None = None,
        u_min: ArrayLike | None = None,
        u_max: ArrayLike | None = None,
    ) -> None:
        """Change ``B`` or the *position* bounds; the rate window follows."""
        if u_min is not None or u_max is not None:
            lo = self.u_min if u_min is None else u_min
            hi = self.u_max if u_max is None else u_max
            self.u_min, self.u_max = check_bounds(lo, hi, self.m)
        if B is not None:
            self.inner.update(B=B)
            self.B = self.inner.B

    def _solve(self, nu_d: FloatArray) -> tuple[FloatArray, str, int]:  # pragma: no cover
        raise NotImplementedError("RateLimited delegates every call to its inner allocator")
