"""The dissertation's classical controllers, each with SB3's ``predict`` interface.

Build one for an env with :func:`controller_for`: it reads the plant the env
simulates (the preset's parameters, the control period) so that the law
matches it, and it refuses an env whose action is not the virtual-control
demand the controller computes (the raw plant, a rescaled action space).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from allocenvs.envs import RobotEnv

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
    "check_demand_space",
    "controller_for",
]


def check_demand_space(env: Any) -> RobotEnv:
    """The env's :class:`RobotEnv`, if its action is the physical demand ``nu_d``; else an error.

    A classical controller outputs ``nu_d`` in physical units.  On the raw plant
    (``allocator=None``) the same numbers would be read as actuator commands,
    and behind ``RescaleAction`` as normalised ones; both run without an error
    and give a silently wrong score, so both are refused here.
    """
    base = getattr(env, "unwrapped", None)
    if not isinstance(base, RobotEnv):
        raise TypeError(f"env must be an allocenvs environment, got {type(env).__name__}")
    if base.allocator is None:
        raise ValueError(
            f"{type(base).__name__} is the raw plant (allocator=None): its action is the "
            "actuator command u, not the virtual control nu_d a classical controller computes; "
            "make the env with an allocator"
        )
    outer, inner = env.action_space, base.action_space
    same = (
        isinstance(outer, spaces.Box)
        and isinstance(inner, spaces.Box)
        and outer.shape == inner.shape
        and np.array_equal(outer.low, inner.low)
        and np.array_equal(outer.high, inner.high)
    )
    if not same:
        raise ValueError(
            "the env's action space is not the physical demand space of its allocator "
            f"(outer {outer}, inner {inner}): a wrapper such as RescaleAction changed it, and "
            "a classical controller's nu_d would be misread; drive the env without it"
        )
    return base


def controller_for(env: Any, **gains: Any) -> ClassicalPolicy:
    """The dissertation's controller for ``env``, with the law of the plant the env simulates.

    ``gains`` override the controller's gains (its constructor's names, e.g.
    ``K_P``/``K_D`` for the ROV, ``k_p``/``k_d`` for the quadrotor's outer loop,
    ``k_r``/``k_alpha``/``k_theta`` for the Roomba, ``kp``/``kd`` for the arms).
    """
    base = check_demand_space(env)
    from allocenvs.envs.coop_manipulators import CoopManipulatorsEnv
    from allocenvs.envs.diffdrive import DiffDriveEnv
    from allocenvs.envs.quadrotor import QuadrotorEnv
    from allocenvs.envs.rov import ROVEnv

    if isinstance(base, DiffDriveEnv):
        return AicardiController(**gains)
    if isinstance(base, ROVEnv):
        return ROVPDController(params=base.params, **gains)
    if isinstance(base, QuadrotorEnv):
        # the attitude-filter bandwidth comes from the observation, per episode
        return QuadrotorController(params=base.params, dt=base.control_dt, **gains)
    if isinstance(base, CoopManipulatorsEnv):
        op = base.object_params
        return ObjectInverseDynamicsController(
            mass=op.mass, inertia=np.array(op.inertia), gravity=op.gravity, **gains
        )
    raise ValueError(f"no classical controller for {type(base).__name__}")
