"""Environment ids and the factory behind them.

``gym.make("allocenvs:Quadrotor-Alloc-v0", allocator="wls")`` calls
:func:`make_alloc_env` with the env class of that id: it builds the raw plant
and, when ``allocator`` is given, wraps it in
:class:`~allocenvs.envs.wrappers.AllocationWrapper`.  The allocator's options
start from the robot's named preset (SPEC §2.6; ``allocator_preset="default"``
is well posed, ``"thesis"`` keeps the dissertation's raw settings) and
``allocator_kwargs`` override them.
"""

from __future__ import annotations

import importlib
import inspect
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike

from ..allocation import Allocator
from ._base import RobotEnv
from .wrappers import AllocationWrapper

__all__ = ["ENV_IDS", "make_alloc_env", "register_envs"]

#: id -> (env class path, max_episode_steps)
ENV_IDS: dict[str, tuple[str, int]] = {
    "DiffDrive-Alloc-v0": ("allocenvs.envs.diffdrive:DiffDriveEnv", 500),
    "ROV-Alloc-v0": ("allocenvs.envs.rov:ROVEnv", 1200),
    "Quadrotor-Alloc-v0": ("allocenvs.envs.quadrotor:QuadrotorEnv", 10000),
    "CoopManipulators-Alloc-v0": ("allocenvs.envs.coop_manipulators:CoopManipulatorsEnv", 1000),
}


def _load(path: str) -> type[RobotEnv]:
    module, name = path.split(":")
    cls = getattr(importlib.import_module(module), name)
    if not (isinstance(cls, type) and issubclass(cls, RobotEnv)):
        raise TypeError(f"{path} is not a RobotEnv subclass")
    return cls


def allocator_options(
    env_cls: type[RobotEnv], allocator: str, preset: str, overrides: dict[str, Any] | None
) -> dict[str, Any]:
    """The preset's options for ``allocator`` on this robot, updated with ``overrides``."""
    presets: dict[str, dict[str, dict[str, Any]]] = getattr(env_cls, "ALLOCATOR_PRESETS", {})
    if preset not in presets and presets:
        raise ValueError(
            f"allocator_preset must be one of {sorted(presets)} for {env_cls.__name__}, "
            f"got {preset!r}"
        )
    return {**presets.get(preset, {}).get(allocator, {}), **(overrides or {})}


def _share_with_env(cls: type[RobotEnv], opts: dict[str, Any], env_kwargs: dict[str, Any]) -> None:
    """An env that takes ``shares`` (for its diagnostics) gets the allocator's."""
    if "shares" not in opts or "shares" not in inspect.signature(cls.__init__).parameters:
        return
    if "shares" in env_kwargs:
        if tuple(np.ravel(env_kwargs["shares"])) != tuple(np.ravel(opts["shares"])):
            raise ValueError(
                f"shares={env_kwargs['shares']!r} for the env but {opts['shares']!r} for the "
                "allocator; give them once, in allocator_kwargs"
            )
        return
    env_kwargs["shares"] = tuple(np.ravel(opts["shares"]))


def make_alloc_env(
    env_cls: str | type[RobotEnv],
    allocator: str | Allocator | None = None,
    allocator_kwargs: dict[str, Any] | None = None,
    allocator_preset: str = "default",
    demand_bounds: Literal["attainable"] | tuple[ArrayLike, ArrayLike] | None = "attainable",
    demand_margin: float = 2.0,
    **env_kwargs: Any,
) -> gym.Env[Any, Any]:
    """Build a robot env, with an allocator in the action path when ``allocator`` is given."""
    cls = _load(env_cls) if isinstance(env_cls, str) else env_cls
    if allocator is None:
        unused = [name for name, value, default in (
            ("allocator_kwargs", allocator_kwargs, None),
            ("allocator_preset", allocator_preset, "default"),
            ("demand_bounds", demand_bounds, "attainable"),
            ("demand_margin", demand_margin, 2.0),
        ) if value != default]  # fmt: skip
        if unused:
            raise TypeError(f"{', '.join(unused)} given without an allocator (the raw plant)")
        return cls(**env_kwargs)
    opts = allocator_kwargs
    if isinstance(allocator, str):
        opts = allocator_options(cls, allocator, allocator_preset, allocator_kwargs)
        _share_with_env(cls, opts, env_kwargs)
    env = cls(**env_kwargs)
    return AllocationWrapper(env, allocator, opts, demand_bounds=demand_bounds,
                             demand_margin=demand_margin)  # fmt: skip


def register_envs() -> None:
    """Register every id (idempotent)."""
    for env_id, (path, steps) in ENV_IDS.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="allocenvs.envs.registration:make_alloc_env",
            kwargs={"env_cls": path},
            max_episode_steps=steps,
        )
