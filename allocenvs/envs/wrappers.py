"""Allocation in the action path: the action becomes the virtual control ``nu_d``.

:class:`AllocationWrapper` is the one way an allocator of
:mod:`allocenvs.allocation` enters a :class:`~allocenvs.envs._base.RobotEnv`:
``gym.make`` applies it with the robot's recommended allocator unless
``allocator=None`` (:mod:`allocenvs.envs.registration`), and a bare env takes
one as ``AllocationWrapper(env, "wls")``.  The wrapper picks the allocator
(a registry name, among those that fit the robot,
:attr:`~allocenvs.envs._base.RobotEnv.ALLOCATORS`, with its options from the
env's preset, or a ready one) and the demand box, and hands both to the env;
the allocation then runs inside the env's own step, the one code path that
writes ``info`` (see :mod:`allocenvs.envs._base`).
``env.get_wrapper_attr("allocator")`` finds it through any stack of wrappers.

Action space: by default (``demand_bounds="preset"``) the env's preset decides:
the box that bounds the attainable set ``{B u : u_min <= u <= u_max}`` per
axis, widened by ``demand_margin`` (2, so that a policy can ask for more than
the actuators can give and be scored for it), or unbounded (the thesis preset
feeds the controller's raw demand, however large).  Demands outside the
action space are clipped to it, never passed on; NaN is a ``ValueError``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

import numpy as np
from gymnasium import Wrapper
from numpy.typing import NDArray

from ..allocation import (
    ALLOCATOR_ALIASES,
    ALLOCATORS,
    Allocator,
    AllocatorLike,
    RateLimited,
    make_allocator,
)
from ..core.checks import positive
from ._base import LOAD_SHARING_ALLOCATORS, DemandBounds, FloatArray, RobotEnv, attainable_box

__all__ = ["AllocationWrapper", "attainable_box", "check_allocator_fits"]


class AllocationWrapper(Wrapper[NDArray[np.float32], NDArray[np.float32], Any, Any]):
    """Put an allocator in the action path; see the module docstring.

    Parameters
    ----------
    env : gymnasium.Env
        An environment whose ``unwrapped`` is a :class:`RobotEnv` without an
        allocator (a second one is a ``ValueError``).
    allocator : str, Allocator or RateLimited
        A registry name (``"wls"``, ``"dca"``, ...; see
        :data:`allocenvs.allocation.ALLOCATORS`) that fits the robot (its
        ``ALLOCATORS``; another of the library's methods is a ``ValueError``),
        whose options start from the env's preset, or a ready allocator (an
        ``Allocator`` or a ``RateLimited`` one) whose ``B`` and bounds are the env's.
    allocator_kwargs : dict, optional
        Options for :func:`~allocenvs.allocation.make_allocator`, over the preset's.
    demand_bounds : "preset", "attainable", (low, high) or None
        The action space (module docstring): the preset's, the attainable box
        widened by ``demand_margin`` about its centre, explicit bounds, or unbounded.
    demand_margin : float
        Widening factor of the attainable box about its centre.
    """

    def __init__(
        self,
        env: Any,
        allocator: str | AllocatorLike,
        allocator_kwargs: Mapping[str, Any] | None = None,
        demand_bounds: DemandBounds | Literal["preset"] = "preset",
        demand_margin: float = 2.0,
    ) -> None:
        base = env.unwrapped
        if not isinstance(base, RobotEnv):
            raise TypeError(f"env must wrap an allocenvs RobotEnv, got {type(base).__name__}")
        if base.allocator is not None:
            raise ValueError(
                f"{type(base).__name__} already has an allocator "
                f"({type(base.allocator).__name__}); an AllocationWrapper on an env that "
                "already allocates would allocate twice"
            )
        super().__init__(env)
        B = base.effectiveness_matrix()
        u_min, u_max = base.actuator_limits
        alloc: AllocatorLike
        if isinstance(allocator, Allocator | RateLimited):
            if allocator_kwargs:
                raise TypeError(
                    "allocator_kwargs given with a ready allocator; set its options there"
                )
            if allocator.B.shape != B.shape or not np.allclose(allocator.B, B, rtol=1e-12, atol=0):
                raise ValueError("allocator.B must equal the env's effectiveness_matrix()")
            same = np.array_equal(allocator.u_min, u_min) and np.array_equal(allocator.u_max, u_max)
            if not same:
                raise ValueError("allocator.u_min/u_max must equal the env's actuator_limits")
            alloc = allocator
        elif isinstance(allocator, str):
            check_allocator_fits(type(base), allocator)
            opts = {**base.allocator_options(allocator), **dict(allocator_kwargs or {})}
            alloc = make_allocator(allocator, B, u_min, u_max, **opts)
        else:
            raise TypeError(
                f"allocator must be a registry name, an Allocator or None, got "
                f"{type(allocator).__name__}"
            )
        if isinstance(demand_bounds, str) and demand_bounds == "preset":
            demand_bounds = base.PRESETS[base.preset].demand_bounds
        low, high = _demand_box(B, u_min, u_max, demand_bounds, demand_margin)
        base._set_allocator(alloc, low, high)
        self._base = base
        if env is base and type(self).step is Wrapper.step:
            # the allocation runs inside the env's own step, so this wrapper adds nothing to
            # it: bound as an attribute of the instance, a step skips this wrapper's frame
            # (not where a subclass has a step of its own, nor over another wrapper)
            self.step = base.step  # type: ignore[method-assign]

    @property
    def allocator(self) -> AllocatorLike:
        """The allocator in the action path (the env's own)."""
        assert self._base.allocator is not None
        return self._base.allocator


def check_allocator_fits(env_cls: type[RobotEnv], allocator: str) -> None:
    """Raise ``ValueError`` if ``allocator``, one of the library's methods, does not fit the
    robot ``env_cls`` (its :attr:`~allocenvs.envs._base.RobotEnv.ALLOCATORS`).

    A name the registry does not know is left to :func:`~allocenvs.allocation.make_allocator`
    (whose error lists the names), and so is a method registered outside the library.
    """
    name = ALLOCATOR_ALIASES.get(allocator, allocator)
    cls = ALLOCATORS.get(name)
    if cls is None or not cls.__module__.startswith("allocenvs.allocation"):
        return
    if name in env_cls.ALLOCATORS:
        return
    why = ""
    if name in LOAD_SHARING_ALLOCATORS:
        why = (
            f"; {name} shares a load among agents (the two arms of "
            "CoopManipulators-Alloc-v0), and this robot is one agent"
        )
    raise ValueError(
        f"allocator {allocator!r} does not fit {env_cls.__name__}{why}; the allocators that "
        f"fit it: {', '.join(env_cls.ALLOCATORS)} (or None, the raw plant)"
    )


def _demand_box(
    B: FloatArray,
    u_min: FloatArray,
    u_max: FloatArray,
    demand_bounds: DemandBounds,
    margin: float,
) -> tuple[FloatArray, FloatArray]:
    """The action space with an allocator, ``(low, high)``; see the module docstring."""
    n = B.shape[0]
    if demand_bounds is None:
        return np.full(n, -np.inf), np.full(n, np.inf)
    if isinstance(demand_bounds, str):
        if demand_bounds != "attainable":
            raise ValueError(
                "demand_bounds must be 'attainable', 'preset', (low, high) or None, "
                f"got {demand_bounds!r}"
            )
        margin = positive("demand_margin", margin)
        lo, hi = attainable_box(B, u_min, u_max)
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        return mid - margin * half, mid + margin * half
    try:
        low_raw, high_raw = demand_bounds
    except (TypeError, ValueError):
        raise ValueError(
            f"demand_bounds must be 'attainable', (low, high) or None, got {demand_bounds!r}"
        ) from None
    low = np.broadcast_to(np.asarray(low_raw, dtype=np.float64), (n,)).copy()
    high = np.broadcast_to(np.asarray(high_raw, dtype=np.float64), (n,)).copy()
    if np.any(np.isnan(low)) or np.any(np.isnan(high)) or np.any(low > high):
        raise ValueError(f"demand_bounds must satisfy low <= high, got {low} and {high}")
    return low, high
