"""allocenvs: control allocation in the action path of robot simulations.

``import allocenvs`` registers the Gymnasium ids (``DiffDrive-Alloc-v0``,
``ROV-Alloc-v0``, ``Quadrotor-Alloc-v0``, ...); the env modules themselves are
imported only when an id is made.  The allocation layer,
:mod:`allocenvs.allocation`, uses no gymnasium.
"""

from .envs.registration import register_envs

__version__ = "0.1.0"

register_envs()
