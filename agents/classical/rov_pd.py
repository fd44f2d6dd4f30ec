"""PD with feedforward for the ROV LUMA, eq. (3.44) with the corrected output law (I-18).

From the observation of :class:`~allocenvs.envs.rov.ROVEnv` (read through its
``OBS_INDEX``: the pose ``eta``, the body velocity ``nu_b``, the reference
acceleration and the errors ``e = chi_d - eta``, ``e_dot = chi_d_dot - eta_dot``)
the inertial acceleration command is

    nu_bar = chi_d_ddot + K_P e + K_D e_dot                          (3.44)

with ``K_P = diag(30, 30, 30)`` and ``K_D = diag(60, 60, 95)`` (Table 4.9).
The demanded wrench ``nu_d = [f_x, f_y, tau_psi]`` depends on the plant's frame
(``params.frame``, set by the env's preset):

* ``"body"`` (the default preset): exact feedback linearisation of
  ``eta_dot = J(psi) nu_b``, ``M nu_b_dot + C(nu_b) nu_b = tau``,

      nu_d = M (J(psi)^T nu_bar + Jdot(psi)^T eta_dot) + C(nu_b) nu_b,

  where ``Jdot^T eta_dot = r [v_s, -u_s, 0]``, so that ``eta_ddot = nu_bar``.
  The thesis' (3.46), ``M^-1 [nu_bar - C - G]``, is dimensionally wrong (I-18).
* ``"inertial_literal"`` (the thesis preset, ``M chi_ddot = tau``): ``nu_d = M nu_bar``.

Either way, with ``tau = nu_d`` the error obeys ``e_ddot + K_D e_dot + K_P e = 0``
(3.45) in continuous time.  The controller is stateless.

Gain units (``gain_units``, U-31).  The text does not say whether Table 4.9's
``K_P``, ``K_D`` multiply the error before or after ``M``:

* ``"acceleration"`` (the law above): ``nu_bar`` is an acceleration, the gains
  are in 1/s^2 and 1/s, and ``M`` multiplies them (``nu_d = M (chi_d_ddot +
  K_P e + K_D e_dot)`` on the inertial plant);
* ``"force"``: the PD terms are forces added to the feedforward, as the
  altitude law (3.60) adds them to ``M g``: ``nu_d = M chi_d_ddot + K_P e +
  K_D e_dot`` on the inertial plant; on the body-frame plant the PD force acts
  along the inertial axes and is turned into the body frame,
  ``nu_d = M (J^T chi_d_ddot + Jdot^T eta_dot) + C(nu_b) nu_b + J^T (K_P e + K_D e_dot)``.
  The error then obeys ``M e_ddot + K_D e_dot + K_P e = 0``: per axis the poles
  of ``s^2 + (K_D/m) s + K_P/m``, slower and stable under a 0.05 s hold.

``gain_units=None`` takes the env's (``ROVEnv.gain_units``, set by its preset)
when the controller is built by :func:`~allocenvs.agents.classical.controller_for`,
and ``"acceleration"`` otherwise.
"""

from __future__ import annotations

import math
from typing import Any, Literal, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray

from allocenvs.envs.rov import OBS_INDEX
from allocenvs.plants.rov import ROVParams

from ._policy import ClassicalPolicy

__all__ = ["GAIN_UNITS", "GainUnits", "ROVPDController"]

GainUnits = Literal["acceleration", "force"]
#: the readings of Table 4.9's gains (module docstring)
GAIN_UNITS: tuple[str, ...] = get_args(GainUnits)

_ETA = OBS_INDEX["eta"]
_NU_B = OBS_INDEX["nu_b"]
_ACC = OBS_INDEX["reference_acceleration"]
_ERR = OBS_INDEX["error"]
_ERR_RATE = OBS_INDEX["error_rate"]


def _gains(name: str, value: ArrayLike) -> NDArray[np.float64]:
    arr = np.broadcast_to(np.asarray(value, dtype=np.float64), (3,)).copy()
    if not (np.all(np.isfinite(arr)) and np.all(arr > 0)):
        raise ValueError(f"{name} must be 3 positive numbers (a diagonal gain), got {arr}")
    return arr


class ROVPDController(ClassicalPolicy):
    """PD + feedforward for :class:`~allocenvs.envs.rov.ROVEnv`; output ``nu_d`` (N, N, N m).

    Parameters
    ----------
    params : ROVParams, optional
        The plant the law linearises: its masses and its ``frame`` (module
        docstring).  Default ``ROVParams()`` (the body-frame plant); build the
        controller with :func:`allocenvs.agents.classical.controller_for` to take the
        env's.
    K_P, K_D : array_like, shape (3,) or scalar
        Diagonal gains for ``[x, y, psi]``; Table 4.9 by default.
    gain_units : {"acceleration", "force"}, optional
        Whether ``M`` multiplies the PD terms (module docstring, U-31); None:
        ``"acceleration"``.

    Raises
    ------
    ValueError
        A gain that is not 3 positive numbers, or an unknown ``gain_units``.
    """

    def __init__(
        self,
        params: ROVParams | None = None,
        K_P: ArrayLike = (30.0, 30.0, 30.0),
        K_D: ArrayLike = (60.0, 60.0, 95.0),
        gain_units: GainUnits | None = None,
    ) -> None:
        super().__init__()
        params = ROVParams() if params is None else params
        if not isinstance(params, ROVParams):
            raise TypeError(f"params must be an ROVParams, got {type(params).__name__}")
        self.params = params
        self.inertial = params.frame == "inertial_literal"
        self.K_P = _gains("K_P", K_P)
        self.K_D = _gains("K_D", K_D)
        self._masses = (params.m11, params.m22, params.m33)
        units = "acceleration" if gain_units is None else gain_units
        if units not in GAIN_UNITS:
            raise ValueError(
                f"gain_units must be one of {', '.join(map(repr, GAIN_UNITS))} or None, "
                f"got {gain_units!r}"
            )
        self.gain_units: GainUnits = units
        self._force = units == "force"

    def act(self, obs: NDArray[np.float64], state: None) -> NDArray[np.float64]:
        # scalar float arithmetic: the same IEEE operations as the vector form, a few us
        # cheaper per call on 3-vectors (this runs every 1 ms step of the reproduction)
        o = obs.tolist()
        kp0, kp1, kp2 = self.K_P.tolist()
        kd0, kd1, kd2 = self.K_D.tolist()
        acc, err, rate = o[_ACC], o[_ERR], o[_ERR_RATE]
        if self._force:
            return self._act_force(o, acc, kp0 * err[0] + kd0 * rate[0],
                                   kp1 * err[1] + kd1 * rate[1],
                                   kp2 * err[2] + kd2 * rate[2])  # fmt: skip
        n0 = acc[0] + kp0 * err[0] + kd0 * rate[0]
        n1 = acc[1] + kp1 * err[1] + kd1 * rate[1]
        n2 = acc[2] + kp2 * err[2] + kd2 * rate[2]
        m11, m22, m33 = self._masses
        if self.inertial:
            return np.array([m11 * n0, m22 * n1, m33 * n2])
        psi = o[_ETA][2]
        c, s = math.cos(psi), math.sin(psi)
        u_s, v_s, r = o[_NU_B]
        # body-frame acceleration J^T nu_bar + Jdot^T eta_dot, Jdot^T eta_dot = r [v_s, -u_s, 0]
        a_u = c * n0 + s * n1 + r * v_s
        a_v = -s * n0 + c * n1 - r * u_s
        # plus C(nu_b) nu_b = [-m22 v_s r, m11 u_s r, (m22 - m11) u_s v_s] (allocenvs.plants.rov)
        return np.array(
            [
                m11 * a_u - m22 * v_s * r,
                m22 * a_v + m11 * u_s * r,
                m33 * n2 + (m22 - m11) * u_s * v_s,
            ]
        )

    def _act_force(self, o: Any, acc: Any, p0: float, p1: float, p2: float) -> NDArray[np.float64]:
        """``gain_units="force"``: the PD terms ``p`` are forces, added after ``M``."""
        m11, m22, m33 = self._masses
        if self.inertial:
            return np.array([m11 * acc[0] + p0, m22 * acc[1] + p1, m33 * acc[2] + p2])
        psi = o[_ETA][2]
        c, s = math.cos(psi), math.sin(psi)
        u_s, v_s, r = o[_NU_B]
        # feedforward as in the acceleration law, with nu_bar = chi_d_ddot alone ...
        a_u = c * acc[0] + s * acc[1] + r * v_s
        a_v = -s * acc[0] + c * acc[1] - r * u_s
        # ... plus the inertial PD force turned into the body frame, J^T [p0, p1, p2]
        return np.array(
            [
                m11 * a_u - m22 * v_s * r + c * p0 + s * p1,
                m22 * a_v + m11 * u_s * r - s * p0 + c * p1,
                m33 * acc[2] + (m22 - m11) * u_s * v_s + p2,
            ]
        )
