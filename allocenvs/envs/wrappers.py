"""Allocation in the action path: the action becomes the virtual control ``nu_d``.

:class:`AllocationWrapper` attaches an allocator of :mod:`allocenvs.allocation`
to a :class:`~allocenvs.envs._base.RobotEnv` (``gym.make`` does this with the
robot's recommended allocator unless ``allocator=None``).  The allocation then
runs inside the env's own step, the one code path that writes ``info`` (see
:mod:`allocenvs.envs._base`); the wrapper is the handle that carries the
allocator and the demand box, so ``env.get_wrapper_attr("allocator")`` finds
it through any stack of wrappers.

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

from ..allocation import Allocator
from ._base import DemandBounds, RobotEnv, attainable_box

__all__ = ["AllocationWrapper", "attainable_box"]


class AllocationWrapper(Wrapper[NDArray[np.float32], NDArray[np.float32], Any, Any]):
    """Attach an allocator; see the module docstring.

    Parameters
    ----------
    env : gymnasium.Env
        An environment whose ``unwrapped`` is a :class:`RobotEnv` without an
        allocator (stacking a second one is a ``ValueError``).
    allocator : str or Allocator
        A registry name (``"wls"``, ``"dca"``, ...; see
        :data:`allocenvs.allocation.ALLOCATORS`), whose options start from the
        env's preset, or a ready allocator whose ``B`` and bounds are the env's.
    allocator_kwargs : dict, optional
        Options for :func:`~allocenvs.allocation.make_allocator`, over the preset's.
    demand_bounds : "preset", "attainable", (low, high) or None
        The action space (module docstring).
    demand_margin : float
        Widening factor of the attainable box about its centre.
    """

    def __init__(
        self,
        env: Any,
        allocator: str | Allocator,
        allocator_kwargs: Mapping[str, Any] | None = None,
        demand_bounds: DemandBounds | Literal["preset"] = "preset",
        demand_margin: float = 2.0,
    ) -> None:
        base = env.unwrapped
        if not isinstance(base, RobotEnv):
            raise TypeError(f"env must wrap an allocenvs RobotEnv, got {type(base).__name__}")
        super().__init__(env)
        base.attach_allocator(allocator, allocator_kwargs, demand_bounds, demand_margin)
        self._base = base

    @property
    def allocator(self) -> Allocator:
        """The allocator in the action path (the env's own)."""
        assert self._base.allocator is not None
        return self._base.allocator
