"""Allocation in the action path: the action becomes the virtual control ``nu_d``.

:class:`AllocationWrapper` is a Gymnasium action wrapper around a
:class:`~allocenvs.envs._base.RobotEnv`.  Each step it hands the demand to an
allocator of :mod:`allocenvs.allocation`, sends the allocator's ``u`` to the
plant (which saturates it, a no-op for an allocator's feasible ``u``), and
puts the allocation into ``info``: ``nu_d`` (the demand as given, after
clipping to the action space), ``u``, ``nu = B u``, ``vce``, ``de``,
``saturated``, ``alloc_status`` and ``alloc_iterations``.

Action space: by default the box that bounds the attainable set
``{B u : u_min <= u <= u_max}`` per axis, widened by ``demand_margin`` (2 by
default, so that a policy can ask for more than the actuators can give and be
scored for it); ``demand_bounds`` sets it explicitly, and
``demand_bounds=None`` leaves it unbounded (the thesis experiments feed the
controller's raw demand, however large).  Demands outside the action space are
clipped to it, never passed on; NaN, inf or a wrong shape is a ``ValueError``.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from gymnasium import ActionWrapper, spaces
from numpy.typing import ArrayLike, NDArray

from ..allocation import Allocator, make_allocator
from ._base import FloatArray, RobotEnv
from ._fast import saturate

__all__ = ["AllocationWrapper", "attainable_box"]


def attainable_box(
    B: ArrayLike, u_min: ArrayLike, u_max: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Per-axis bounds of ``{B u : u_min <= u <= u_max}`` (interval arithmetic, exact per axis)."""
    B = np.asarray(B, dtype=np.float64)
    lo = np.asarray(u_min, dtype=np.float64)
    hi = np.asarray(u_max, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        a, b = B * lo, B * hi
    a = np.where(B == 0, 0.0, a)
    b = np.where(B == 0, 0.0, b)
    return np.minimum(a, b).sum(axis=1), np.maximum(a, b).sum(axis=1)


class AllocationWrapper(
    ActionWrapper[NDArray[np.float32], NDArray[np.float32], NDArray[np.float32]]
):
    """Make the action the virtual control and allocate it; see the module docstring.

    Parameters
    ----------
    env : gymnasium.Env
        An environment whose ``unwrapped`` is a :class:`RobotEnv`.
    allocator : str or Allocator
        A registry name (``"wls"``, ``"dca"``, ...; see
        :data:`allocenvs.allocation.ALLOCATORS`) or a ready allocator.
    allocator_kwargs : dict, optional
        Options for :func:`~allocenvs.allocation.make_allocator` (a ready
        allocator takes none here; its ``B`` and bounds must be the env's).
    demand_bounds : "attainable", tuple of arrays, or None
        The action space: the widened attainable box, explicit ``(low, high)``,
        or unbounded.
    demand_margin : float
        Widening factor of the attainable box about its centre.
    """

    def __init__(
        self,
        env: Any,
        allocator: str | Allocator,
        allocator_kwargs: dict[str, Any] | None = None,
        demand_bounds: Literal["attainable"] | tuple[ArrayLike, ArrayLike] | None = "attainable",
        demand_margin: float = 2.0,
    ) -> None:
        super().__init__(env)
        base = env.unwrapped
        if not isinstance(base, RobotEnv):
            raise TypeError(f"env must wrap an allocenvs RobotEnv, got {type(base).__name__}")
        self._base: RobotEnv = base
        base._external_allocation = True
        B = base.effectiveness_matrix()
        u_min, u_max = base.actuator_limits
        if isinstance(allocator, Allocator):
            if allocator_kwargs:
                raise TypeError(
                    "allocator_kwargs given with a ready allocator; set its options there"
                )
            # the plant saturates to its own limits: an allocator with other bounds or
            # another B would report a nu that the plant does not produce
            if allocator.B.shape != B.shape or not np.allclose(allocator.B, B, rtol=1e-12, atol=0):
                raise ValueError("allocator.B must equal the env's effectiveness_matrix()")
            if not (
                np.array_equal(allocator.u_min, u_min) and np.array_equal(allocator.u_max, u_max)
            ):
                raise ValueError("allocator.u_min/u_max must equal the env's actuator_limits")
            self.allocator = allocator
        else:
            self.allocator = make_allocator(allocator, B, u_min, u_max, **(allocator_kwargs or {}))
        n = B.shape[0]
        if demand_bounds is None:
            low, high = np.full(n, -np.inf), np.full(n, np.inf)
        elif isinstance(demand_bounds, str):
            if demand_bounds != "attainable":
                raise ValueError(
                    "demand_bounds must be 'attainable', (low, high) or None, "
                    f"got {demand_bounds!r}"
                )
            if not (np.isfinite(demand_margin) and demand_margin > 0):
                raise ValueError(f"demand_margin must be a positive number, got {demand_margin!r}")
            lo, hi = attainable_box(B, u_min, u_max)
            mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
            low, high = mid - demand_margin * half, mid + demand_margin * half
        else:
            low = np.broadcast_to(np.asarray(demand_bounds[0], dtype=np.float64), (n,))
            high = np.broadcast_to(np.asarray(demand_bounds[1], dtype=np.float64), (n,))
            if np.any(low > high):
                raise ValueError("demand_bounds must satisfy low <= high")
        self._low = low.astype(np.float64)
        self._high = high.astype(np.float64)
        self.action_space = spaces.Box(low=low.astype(np.float32), high=high.astype(np.float32),
                                       dtype=np.float32)  # fmt: skip

    def _demand(self, action: Any) -> FloatArray:
        nu_d = np.asarray(action, dtype=np.float64)
        if nu_d.shape != self._low.shape:
            raise ValueError(f"action (nu_d) has shape {nu_d.shape}, expected {self._low.shape}")
        clipped, _, finite = saturate(nu_d, self._low, self._high)
        if not finite:
            raise ValueError(f"action (nu_d) must be finite, got {nu_d}")
        return clipped

    def action(self, action: Any) -> NDArray[np.float32]:
        """The actuator command for the demand ``action`` (no plant step)."""
        return self.allocator(self._demand(action)).u.astype(np.float32)

    def step(self, action: Any) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        nu_d = self._demand(action)
        if self._base.time_varying_effectiveness:
            self.allocator.update(B=self._base.effectiveness_matrix())
        res = self.allocator.solve(nu_d)  # nu_d was checked and clipped above
        obs, reward, terminated, truncated, info = self.env.step(res.u)  # type: ignore[arg-type]
        info["nu_d"] = nu_d
        info["nu"] = res.nu
        info["vce"] = res.vce
        info["de"] = res.de
        info["alloc_status"] = res.status
        info["alloc_iterations"] = res.iterations
        return obs, float(reward), terminated, truncated, info

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        self.allocator.reset()
        obs, info = self.env.reset(seed=seed, options=options)
        info["alloc_status"] = "reset"
        return obs, info
