"""PD with feedforward for the ROV LUMA, eq. (3.44) with the corrected output law (SPEC §4.6).

From the observation of :class:`~allocenvs.envs.rov.ROVEnv` (the pose ``eta``,
its rate ``eta_dot``, the body velocity ``nu_b``, the reference
``chi_d, chi_d_dot, chi_d_ddot`` and the errors ``e = chi_d - eta``,
``e_dot = chi_d_dot - eta_dot``), the inertial acceleration command is

    nu_bar = chi_d_ddot + K_P e + K_D e_dot                          (3.44)

with ``K_P = diag(30, 30, 30)`` and ``K_D = diag(60, 60, 95)`` (Table 4.9).
The demanded wrench ``nu_d = [f_x, f_y, tau_psi]`` is, per preset:

* ``"physical"`` (default; body-frame plant): exact feedback linearisation of
  ``eta_dot = J(psi) nu_b``, ``M nu_b_dot + C(nu_b) nu_b = tau``,

      nu_d = M (J(psi)^T nu_bar + Jdot(psi)^T eta_dot) + C(nu_b) nu_b,

  where ``Jdot^T eta_dot = r [v_s, -u_s, 0]``, so that ``eta_ddot = nu_bar``.
  The thesis' (3.46), ``M^-1 [nu_bar - C - G]``, is dimensionally wrong (I-18).
* ``"thesis"`` (inertial_literal plant, ``M chi_ddot = tau``): ``nu_d = M nu_bar``.

Either way, with ``tau = nu_d`` the error obeys ``e_ddot + K_D e_dot + K_P e = 0``
(3.45) in continuous time.  The heading error comes wrapped to (-pi, pi] from
the env, so the vehicle turns the short way; with the thesis' constant
``psi_r = 1`` rad and a start at 0 it never wraps.  The controller is
stateless.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from allocenvs.plants.rov import ROVParams

from ._policy import ClassicalPolicy

__all__ = ["ROVPDController"]

_FRAMES = {"physical": "body", "thesis": "inertial_literal"}


def _gains(name: str, value: ArrayLike) -> NDArray[np.float64]:
    arr = np.broadcast_to(np.asarray(value, dtype=np.float64), (3,)).copy()
    if not (np.all(np.isfinite(arr)) and np.all(arr > 0)):
        raise ValueError(f"{name} must be 3 positive numbers (a diagonal gain), got {arr}")
    return arr


class ROVPDController(ClassicalPolicy):
    """PD + feedforward for :class:`~allocenvs.envs.rov.ROVEnv`; output ``nu_d`` (N, N, N m).

    Parameters
    ----------
    preset : {"physical", "thesis"}, optional
        The output law (module docstring); it must match the env's preset.
        Default: inferred from ``params.frame``, else ``"physical"``.
    params : ROVParams, optional
        The mass parameters ``m11, m22, m33`` used by the law; default
        ``ROVParams.preset(preset)`` (the env's default masses).
    K_P, K_D : array_like, shape (3,) or scalar
        Diagonal gains for ``[x, y, psi]``; Table 4.9 by default.
    """

    def __init__(
        self,
        preset: str | None = None,
        params: ROVParams | None = None,
        K_P: ArrayLike = (30.0, 30.0, 30.0),
        K_D: ArrayLike = (60.0, 60.0, 95.0),
    ) -> None:
        super().__init__()
        if preset is None:
            preset = (
                "thesis"
                if params is not None and params.frame == "inertial_literal"
                else "physical"
            )
        if preset not in _FRAMES:
            raise ValueError(f"preset must be 'physical' or 'thesis', got {preset!r}")
        if params is None:
            params = ROVParams.preset(preset)
        elif params.frame != _FRAMES[preset]:
            raise ValueError(
                f"preset {preset!r} needs params.frame={_FRAMES[preset]!r}, got {params.frame!r}"
            )
        self.preset = preset
        self.params = params
        self.K_P = _gains("K_P", K_P)
        self.K_D = _gains("K_D", K_D)
        self._m = np.array([params.m11, params.m22, params.m33])

    def act(self, obs: NDArray[np.float64], state: None) -> NDArray[np.float64]:
        # layout of allocenvs.envs.rov.OBS_INDEX
        nu_bar = obs[15:18] + self.K_P * obs[18:21] + self.K_D * obs[21:24]
        m11, m22, m33 = self._m
        if self.preset == "thesis":
            return self._m * nu_bar
        c, s = math.cos(obs[2]), math.sin(obs[2])
        u_s, v_s, r = obs[6], obs[7], obs[8]
        # body-frame acceleration J^T nu_bar + Jdot^T eta_dot, Jdot^T eta_dot = r [v_s, -u_s, 0]
        a_u = c * nu_bar[0] + s * nu_bar[1] + r * v_s
        a_v = -s * nu_bar[0] + c * nu_bar[1] - r * u_s
        # plus C(nu_b) nu_b = [-m22 v_s r, m11 u_s r, (m22 - m11) u_s v_s] (SPEC §4.4)
        return np.array(
            [
                m11 * a_u - m22 * v_s * r,
                m22 * a_v + m11 * u_s * r,
                m33 * nu_bar[2] + (m22 - m11) * u_s * v_s,
            ]
        )
