"""The VCE on the thrust the quadrotor's rotors realise, ``||nu_d - B Omega^2||`` (U-16).

:class:`RotorVCE` is an ``on_step`` hook of :func:`allocenvs.agents.episode.run_episode`;
:func:`allocenvs.agents.runs.run` gives its result as the ``vce_rotor_max`` and
``vce_rotor_mean`` columns of ``results.csv`` (NaN for the other robots).
"""

from __future__ import annotations

import math

import numpy as np

from allocenvs.envs import RobotEnv
from allocenvs.envs.quadrotor import QuadrotorEnv

from .metrics import MetricAccumulator

__all__ = ["RotorVCE"]


class RotorVCE:
    """Max and mean of ``||nu_d - B Omega^2||`` over a run's samples (an ``on_step`` hook).

    The samples are the scores' (:class:`~allocenvs.agents.metrics.MetricAccumulator`
    with the robot's ``METRIC_START``/``METRIC_INTERVAL``, or ``metric_start``).
    At sample ``k`` the demand ``nu_d`` of step ``k`` is compared with the thrust
    of the rotor speeds at the end of that step's hold.  A sample whose state is
    not finite makes the mean NaN (the rotors realise nothing one can measure).
    """

    def __init__(self, robot: QuadrotorEnv, metric_start: float | None = None) -> None:
        if not isinstance(robot, QuadrotorEnv):
            raise TypeError(f"robot must be a QuadrotorEnv, got {type(robot).__name__}")
        start = robot.METRIC_START if metric_start is None else metric_start
        self._acc = MetricAccumulator(robot.control_dt, start, robot.METRIC_INTERVAL)
        self.n = 0
        self.max = -math.inf
        self.sum = 0.0

    @classmethod
    def for_robot(cls, robot: RobotEnv, metric_start: float | None = None) -> RotorVCE | None:
        """The hook for a quadrotor, None for any other robot."""
        return cls(robot, metric_start) if isinstance(robot, QuadrotorEnv) else None

    def __call__(self, k: int, robot: RobotEnv) -> None:
        if not self._acc.is_sample(k):
            return
        assert isinstance(robot, QuadrotorEnv)
        v = float(np.linalg.norm(robot.last_step.nu_d - robot.rotor_thrust))
        self.n += 1
        self.sum += v
        if v > self.max:
            self.max = v

    def result(self) -> tuple[float, float]:
        """``(vce_rotor_max, vce_rotor_mean)``; NaN without samples."""
        if self.n == 0:
            return math.nan, math.nan
        return self.max, self.sum / self.n
