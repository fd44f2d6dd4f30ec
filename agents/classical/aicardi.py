"""Lyapunov steering of Aicardi et al. (1995) for the differential drive (eq. 3.7, 3.15).

With the target waypoint at distance ``r``, direction ``theta`` (from the
inertial x axis, so the goal heading is 0, U-03) and bearing
``alpha = theta - psi`` seen from the robot (all in the observation of
:class:`~allocenvs.envs.diffdrive.DiffDriveEnv`, read through its ``OBS_INDEX``):

    v_d     = k_r r cos(alpha)
    omega_d = k_alpha alpha + k_r cos(alpha) sinc(alpha) (alpha + k_theta theta)

(eq. 3.15 with 3.7; ``sinc(a) = sin(a)/a``), which makes
``V = (r^2 + alpha^2 + k_theta theta^2)/2`` decrease (eq. 3.14-3.17; the
symbol mu of eq. 3.17 is ``k_theta``, I-05).  Gains of Table 4.3:
``k_r = 1``, ``k_alpha = 1``, ``k_theta = 0.5``.  Waypoint switching is the
env's task logic (U-02), so the controller is stateless.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from allocenvs.envs.diffdrive import OBS_INDEX

from ._policy import ClassicalPolicy

__all__ = ["AicardiController"]

_R = OBS_INDEX["distance"].start
_ALPHA = OBS_INDEX["alpha"].start
_THETA = OBS_INDEX["theta"].start


class AicardiController(ClassicalPolicy):
    """Aicardi's Lyapunov steering law; output ``nu_d = [v_d, omega_d]``."""

    def __init__(self, k_r: float = 1.0, k_alpha: float = 1.0, k_theta: float = 0.5) -> None:
        super().__init__()
        for name, value in (("k_r", k_r), ("k_alpha", k_alpha), ("k_theta", k_theta)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        self.k_r, self.k_alpha, self.k_theta = float(k_r), float(k_alpha), float(k_theta)

    def act(self, obs: NDArray[np.float64], state: None) -> NDArray[np.float64]:
        r, alpha, theta = obs[_R], obs[_ALPHA], obs[_THETA]
        sinc = np.sinc(alpha / np.pi)  # sin(a)/a with sinc(0) = 1
        v = self.k_r * r * math.cos(alpha)
        omega = self.k_alpha * alpha + self.k_r * math.cos(alpha) * sinc * (
            alpha + self.k_theta * theta
        )
        return np.array([v, omega])
