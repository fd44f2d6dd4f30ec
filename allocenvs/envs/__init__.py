"""Gymnasium environments: one robot per module, allocation in the action path.

Importing :mod:`allocenvs` registers the ids (Gymnasium 1.x has no plugin
auto-registration; ``gym.make("allocenvs:Id-v0")`` imports it for you).
"""

from ._base import RobotEnv
from .reference import ReferenceModel
from .registration import ENV_IDS, make_alloc_env, register_envs
from .wrappers import AllocationWrapper, attainable_box

__all__ = [
    "ENV_IDS",
    "AllocationWrapper",
    "ReferenceModel",
    "RobotEnv",
    "attainable_box",
    "make_alloc_env",
    "register_envs",
]
