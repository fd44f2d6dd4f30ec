"""Object-level inverse dynamics for the cooperating arms (dissertation §3.4.7, I-48).

The desired wrench on the carried box, the demand ``nu_d = h_c`` that the
allocator shares between the arms, is the box's inverse dynamics along the
desired trajectory:

    h_c = M_o [pddot_d; wdot_d] + G_o - h_ext,    G_o = [0, 0, M g, 0, 0, 0]^T,

with ``h_ext = 0`` and ``D_o = 0`` (Coriolis neglected [T]).  This is eq. (3.113)
with its sign corrected (I-48): as printed, (3.113) is the wrench the
object exerts on the arms.  The rotational inertia is taken about the desired
orientation, ``R_d I_o R_d^T`` (``0.03 I``, isotropic, so it does not matter).

The thesis law is pure feedforward: the object loop has no feedback, and the
tracking is closed one level down, where each arm's impedance-CLIK-PID stack
(inside :class:`~allocenvs.envs.coop_manipulators.CoopManipulatorsEnv`)
follows the desired end-effector trajectory displaced by its impedance
deviation.  The object-level impedance (3.102) is derived in the text but not
part of the control scheme of Fig. 3.11.  ``kp`` and ``kd`` add an optional
object-level PD on the pose error (not in the thesis; default 0):
``M_o [kp e_p + kd (pdot_d - v_c); kp e_o + kd (w_d - w_c)]``.

The controller reads only the env's observation, through its ``OBS_INDEX``:
the reference acceleration, orientation and angular acceleration and, for
the optional PD, the pose errors and the velocities.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from allocenvs.core.spatial import so3_exp
from allocenvs.envs.coop_manipulators import OBS_INDEX as IX

from ._policy import ClassicalPolicy

__all__ = ["ObjectInverseDynamicsController"]


class ObjectInverseDynamicsController(ClassicalPolicy):
    """Box inverse dynamics; output ``nu_d = h_c = [f; n]`` (N, N m, world frame).

    Parameters
    ----------
    mass : float
        ``M_o`` (kg), Table 4.19: 7.
    inertia : float or 3 x 3 array
        Inertia about the centre of mass in the object frame (kg m^2): 0.03 I.
    gravity : float
        m/s^2, along ``-z``.
    kp, kd : float
        Optional object-level PD gains (1/s^2, 1/s); 0 (the thesis law).
    """

    def __init__(
        self,
        mass: float = 7.0,
        inertia: float | NDArray[np.float64] = 0.03,
        gravity: float = 9.81,
        kp: float = 0.0,
        kd: float = 0.0,
    ) -> None:
        super().__init__()
        if not (math.isfinite(mass) and mass > 0):
            raise ValueError(f"mass must be a positive number, got {mass!r}")
        if not (math.isfinite(gravity) and gravity >= 0):
            raise ValueError(f"gravity must be a number >= 0, got {gravity!r}")
        for name, value in (("kp", kp), ("kd", kd)):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a non-negative number, got {value!r}")
        I_o = np.asarray(inertia, dtype=np.float64)
        if I_o.ndim == 0:
            I_o = float(I_o) * np.eye(3)
        if I_o.shape != (3, 3) or not np.all(np.isfinite(I_o)):
            raise ValueError(f"inertia must be a number or a 3 x 3 matrix, got shape {I_o.shape}")
        self.mass, self.gravity = float(mass), float(gravity)
        self.inertia = I_o
        self.kp, self.kd = float(kp), float(kd)

    def act(self, obs: NDArray[np.float64], state: None) -> NDArray[np.float64]:
        R_d = so3_exp(obs[IX["reference_orientation"]])
        lin = obs[IX["reference_acceleration"]].copy()
        ang = obs[IX["reference_angular_acceleration"]].copy()
        if self.kp or self.kd:
            lin += self.kp * obs[IX["position_error"]] + self.kd * (
                obs[IX["reference_rate"]] - obs[IX["velocity"]]
            )
            ang += self.kp * obs[IX["orientation_error"]] + self.kd * (
                obs[IX["reference_angular_velocity"]] - obs[IX["angular_velocity"]]
            )
        force = self.mass * lin + np.array([0.0, 0.0, self.mass * self.gravity])
        torque = R_d @ self.inertia @ R_d.T @ ang
        return np.concatenate([force, torque])
