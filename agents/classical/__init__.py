"""The dissertation's classical controllers, each with SB3's ``predict`` interface."""

from ._policy import ClassicalPolicy
from .aicardi import AicardiController

__all__ = ["AicardiController", "ClassicalPolicy"]
