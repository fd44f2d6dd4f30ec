"""Gymnasium environments: one robot per module, allocation in the action path.

Importing :mod:`allocenvs` registers the ids (Gymnasium 1.x has no plugin
auto-registration; ``gym.make("allocenvs:Id-v0")`` imports it for you).
"""

from ._base import Preset, RobotEnv, attainable_box
from .faults import Fault, FaultSchedule
from .reference import ReferenceModel, ReferenceTable
from .registration import (
    ENV_IDS,
    RECOMMENDED_ALLOCATORS,
    allocators_for,
    env_class,
    make_alloc_env,
    register_envs,
)
from .wrappers import AllocationWrapper

__all__ = [
    "ENV_IDS",
    "RECOMMENDED_ALLOCATORS",
    "AllocationWrapper",
    "Fault",
    "FaultSchedule",
    "Preset",
    "ReferenceModel",
    "ReferenceTable",
    "RobotEnv",
    "allocators_for",
    "attainable_box",
    "env_class",
    "make_alloc_env",
    "register_envs",
]
