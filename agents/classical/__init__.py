"""The dissertation's classical controllers, each with SB3's ``predict`` interface."""

from __future__ import annotations

from typing import Any

from ._policy import ClassicalPolicy
from .aicardi import AicardiController
from .object_inverse_dynamics import ObjectInverseDynamicsController
from .quadrotor_backstepping import QuadrotorController
from .rov_pd import ROVPDController

__all__ = [
    "AicardiController",
    "ClassicalPolicy",
    "ObjectInverseDynamicsController",
    "QuadrotorController",
    "ROVPDController",
    "controller_for",
]


def controller_for(env_id: str, trajectory: Any = 1) -> ClassicalPolicy:
    """The dissertation's controller for the robot behind ``env_id``, with its default gains."""
    if env_id == "DiffDrive-Alloc-v0":
        return AicardiController()
    if env_id == "ROV-Alloc-v0":
        return ROVPDController()
    if env_id == "Quadrotor-Alloc-v0":
        return QuadrotorController()  # reads its attitude-filter bandwidth from the observation
    if env_id == "CoopManipulators-Alloc-v0":
        return ObjectInverseDynamicsController()
    raise ValueError(f"no classical controller for {env_id!r}")
