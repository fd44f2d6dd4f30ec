"""PD position loop and integral backstepping attitude control for the quadrotor (§3.3).

Reads only the observation of :class:`~allocenvs.envs.quadrotor.QuadrotorEnv`
(state, the reference ``chi_d, chi_d_dot, chi_d_ddot`` of x, y, z, psi and the
bandwidth ``k_att`` of the attitude filters) and returns the virtual-control
demand ``nu_d = [T, tau_phi, tau_theta, tau_psi]`` (N, N m).

Outer loop, eq. (3.61) with ``k_p = 0.25``, ``k_d = 0.4`` (Table 4.14)::

    phibar   = k_p (x_d - x) + k_d (x_d_dot - x_dot) + x_d_ddot / g
    thetabar = k_p (y_d - y) + k_d (y_d_dot - y_dot) + y_d_ddot / g

rotated to roll and pitch commands with the corrected (3.62) (I-34),
``phi_raw = s_psi phibar - c_psi thetabar``, ``theta_raw = c_psi phibar + s_psi thetabar``,
which are filtered by the second-order reference model with ``k_f1 = k_f2 = k_att``
(30, 40, 50; §4.4) into ``(phi_d, phi_d_dot, phi_d_ddot)`` and
``(theta_d, ...)``; the filters read their input of the same step (U-08).

Altitude (I-35; (3.60) adds a force to an acceleration and gives no gains)::

    T = M (g + z_d_ddot + k_pz (z_d - z) + k_dz (z_d_dot - z_dot)) / (c_phi c_theta)

with ``k_pz = 0.25 g``, ``k_dz = 0.4 g`` (U-15), or ``altitude_law="thesis_literal"``:
``T = z_d_ddot + 0.25 e_z + 0.4 e_z_dot + M g``, (3.60) as printed, which
:func:`~allocenvs.agents.classical.controller_for` gives the thesis preset (D-07).

Attitude, integral backstepping (3.63)-(3.68) per channel ``(a, w_a, k_A, k_B, k_C)``:
roll ``(phi, w_x, k1, k2, k3)``, pitch ``(theta, w_y, k4, k5, k6)``,
yaw ``(psi, w_z, k7, k8, k9)``::

    e_A = a_d - a,    ebar_A = sum e_A dt  (forward Euler, after use)
    e_B = a_d_dot + k_A e_A + k_B ebar_A - w_a
    tau = I_aa (e_A (1 - k_A^2 + k_B) + e_B (k_C + k_A) - k_A k_B ebar_A + a_d_ddot) - Cor_a - Gyr_a

(``k2 ebar_2`` read as ``k2 ebar_1``, ``u_2`` as ``nu_d,2`` and ``w_x w_y`` as ``w_y w_z``: I-36;
Euler rates taken as body rates, I-37), with Table 4.14's gains ``k1..k9 = 20, 0, 20,
20, 0, 20, 5.5, 0.1, 4``.  ``Cor`` are the rigid-body terms ``(I_yy - I_zz) w_y w_z``,
``(I_zz - I_xx) w_z w_x``, ``(I_xx - I_yy) w_x w_y``; ``Gyr`` the rotor terms of the plant,
``-I_r w_y w_R`` and ``+I_r w_x w_R`` with the physical signs (``+``, ``+`` with
``gyro_signs="thesis"``; I-30), ``w_R = O1 - O2 + O3 - O4`` from the observed rotor speeds,
and 0 for yaw (``w_R_dot`` is not measured, U-18).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from allocenvs.envs import ReferenceModel
from allocenvs.envs.quadrotor import OBS_INDEX
from allocenvs.plants.quadrotor import QuadrotorParams

from ._policy import ClassicalPolicy

__all__ = ["TABLE_4_14", "QuadrotorController", "attitude_command"]

#: integral-backstepping gains k1..k9 of Table 4.14 (roll k1-k3, pitch k4-k6, yaw k7-k9)
TABLE_4_14: tuple[float, ...] = (20.0, 0.0, 20.0, 20.0, 0.0, 20.0, 5.5, 0.1, 4.0)

_N_OBS = max(sl.stop for sl in OBS_INDEX.values())
_STATE = slice(0, OBS_INDEX["rotor_speeds"].stop)  # position .. rotor speeds (16)
_REF = slice(OBS_INDEX["reference"].start, OBS_INDEX["reference_acceleration"].stop)  # 12
_K_ATT = OBS_INDEX["k_att"].start


def attitude_command(phibar: float, thetabar: float, psi: float) -> tuple[float, float]:
    """Roll and pitch commands from the outer-loop outputs (I-34).

    .. math::

        \\phi_{raw} = \\sin\\psi \\, \\bar\\phi - \\cos\\psi \\, \\bar\\theta, \\qquad
        \\theta_{raw} = \\cos\\psi \\, \\bar\\phi + \\sin\\psi \\, \\bar\\theta

    With thrust ``M g`` and small angles the translational dynamics then give
    ``x_ddot = g phibar`` and ``y_ddot = g thetabar`` for any heading ``psi``.
    (3.62) as printed multiplies by the current angles instead (I-34).

    Parameters
    ----------
    phibar, thetabar : float
        Outer-loop outputs of the x and y channels (3.61), rad.
    psi : float
        Current yaw angle, rad.

    Returns
    -------
    (phi_raw, theta_raw) : tuple of float
        Unfiltered roll and pitch commands, rad.
    """
    c, s = math.cos(psi), math.sin(psi)
    return s * phibar - c * thetabar, c * phibar + s * thetabar


@dataclass
class _State:
    """One environment's controller state: the phi/theta filters and the attitude integrals."""

    filters: ReferenceModel | None = None
    ebar: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    r: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))


class QuadrotorController(ClassicalPolicy):
    """PD position loop and integral backstepping; output ``[T, tau_phi, tau_theta, tau_psi]``.

    Parameters
    ----------
    params : QuadrotorParams, optional
        The controller's model (mass, inertia, rotor inertia, gravity, gyroscopic
        signs); pass the env's ``params`` when it is not the default.
    dt : float
        Control period, s (the env's ``control_dt``); integrates the attitude
        errors and the filters.
    k_p, k_d : float
        Outer-loop gains (3.61), Table 4.14.
    gains : sequence of 9 floats
        ``k1..k9`` of the backstepping, Table 4.14.
    altitude_law : {"tilt_compensated", "thesis_literal"}
        I-35 (the class default) or (3.60) as printed (the thesis preset's, D-07).
    k_pz, k_dz : float, optional
        Altitude gains; default ``0.25 g``, ``0.4 g`` (tilt_compensated) or
        ``0.25``, ``0.4`` (thesis_literal).
    attitude_bandwidth : float, optional
        ``k_f1 = k_f2`` of the phi/theta filters; default: read ``k_att`` from the
        observation at the first step of each episode (30, 40, 50 for the
        thesis trajectories).
    tilt_limit : float, optional
        Clip ``phi_raw`` and ``theta_raw`` to this many rad (off by default, U-17).
    min_tilt_cos : float, optional
        Lower bound of ``c_phi c_theta`` in the altitude law (D-05).  None
        (default) divides by the tilt as the law is written (I-35), with only
        a guard against dividing by zero: the demand grows without bound as
        the vehicle tips over, and the allocator decides what is left of it.
    """

    def __init__(
        self,
        params: QuadrotorParams | None = None,
        dt: float = 1e-3,
        k_p: float = 0.25,
        k_d: float = 0.4,
        gains: tuple[float, ...] = TABLE_4_14,
        altitude_law: Literal["tilt_compensated", "thesis_literal"] = "tilt_compensated",
        k_pz: float | None = None,
        k_dz: float | None = None,
        attitude_bandwidth: float | None = None,
        tilt_limit: float | None = None,
        min_tilt_cos: float | None = None,
    ) -> None:
        super().__init__()
        self.params = QuadrotorParams() if params is None else params
        for name, value in (("dt", dt), ("k_p", k_p), ("k_d", k_d)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        g = np.asarray(gains, dtype=np.float64)
        if g.shape != (9,) or not np.all(np.isfinite(g)):
            raise ValueError(f"gains must be 9 finite numbers k1..k9, got {gains!r}")
        if altitude_law not in ("tilt_compensated", "thesis_literal"):
            raise ValueError(
                f"altitude_law must be 'tilt_compensated' or 'thesis_literal', got {altitude_law!r}"
            )
        if attitude_bandwidth is not None and not attitude_bandwidth > 0:
            raise ValueError(f"attitude_bandwidth must be positive, got {attitude_bandwidth!r}")
        if tilt_limit is not None and not tilt_limit > 0:
            raise ValueError(f"tilt_limit must be positive, got {tilt_limit!r}")
        if min_tilt_cos is not None and not 0 < min_tilt_cos <= 1:
            raise ValueError(f"min_tilt_cos must lie in (0, 1] or be None, got {min_tilt_cos!r}")
        self.dt, self.k_p, self.k_d = float(dt), float(k_p), float(k_d)
        self.gains = tuple(float(v) for v in g)
        self.altitude_law = altitude_law
        grav = self.params.g
        literal = altitude_law == "thesis_literal"
        self.k_pz = float(k_pz) if k_pz is not None else (0.25 if literal else 0.25 * grav)
        self.k_dz = float(k_dz) if k_dz is not None else (0.4 if literal else 0.4 * grav)
        self.attitude_bandwidth = attitude_bandwidth
        self.tilt_limit = tilt_limit
        self.min_tilt_cos = min_tilt_cos
        self._inertia = self.params.inertia_diag
        s_roll, s_pitch = (1.0, 1.0) if self.params.gyro_signs == "thesis" else (-1.0, 1.0)
        self._gyro = (s_roll * self.params.rotor_inertia, s_pitch * self.params.rotor_inertia)

    def initial_state(self) -> _State:
        return _State()

    def act(self, obs: NDArray[np.float64], state: _State) -> NDArray[np.float64]:
        if obs.shape != (_N_OBS,):
            raise ValueError(
                f"observation has shape {obs.shape}, expected ({_N_OBS},) (QuadrotorEnv's layout)"
            )
        x, y, z, phi, theta, psi, vx, vy, vz, wx, wy, wz, o1, o2, o3, o4 = obs[_STATE].tolist()
        xd, yd, zd, psid, vxd, vyd, vzd, wpsid, axd, ayd, azd, apsid = obs[_REF].tolist()
        if state.filters is None:
            k_att = self.attitude_bandwidth or float(obs[_K_ATT])
            if not k_att > 0:
                raise ValueError(f"attitude filter bandwidth must be positive, got {k_att!r}")
            state.filters = ReferenceModel([k_att] * 2, [k_att] * 2, self.dt)  # at rest at 0
        g = self.params.g

        # outer position loop (3.61) and the attitude-command rotation (I-34)
        phibar = self.k_p * (xd - x) + self.k_d * (vxd - vx) + axd / g
        thetabar = self.k_p * (yd - y) + self.k_d * (vyd - vy) + ayd / g
        phi_raw, theta_raw = attitude_command(phibar, thetabar, psi)
        if self.tilt_limit is not None:
            lim = self.tilt_limit
            phi_raw, theta_raw = min(max(phi_raw, -lim), lim), min(max(theta_raw, -lim), lim)
        r = state.r
        r[0], r[1] = phi_raw, theta_raw
        phi_d, theta_d, phi_d_dot, theta_d_dot, phi_d_ddot, theta_d_ddot = state.filters.step(
            r
        ).tolist()

        # altitude (I-35), or (3.60) as printed
        m = self.params.mass
        ez, ez_dot = zd - z, vzd - vz
        if self.altitude_law == "thesis_literal":
            thrust = azd + self.k_pz * ez + self.k_dz * ez_dot + m * g
        else:
            tilt = math.cos(phi) * math.cos(theta)
            if self.min_tilt_cos is not None:
                tilt = max(tilt, self.min_tilt_cos)
            elif abs(tilt) < 1e-9:  # on its side: keep the demand finite (D-05)
                tilt = math.copysign(1e-9, tilt)
            thrust = m * (g + azd + self.k_pz * ez + self.k_dz * ez_dot) / tilt

        # integral backstepping (3.63)-(3.68), typos fixed (I-36)
        ixx, iyy, izz = self._inertia
        w_r = o1 - o2 + o3 - o4
        k = self.gains
        ebar = state.ebar
        tau_phi = ixx * self._alpha(phi_d - phi, phi_d_dot, phi_d_ddot, wx, ebar[0], k[0:3])
        tau_theta = iyy * self._alpha(theta_d - theta, theta_d_dot, theta_d_ddot, wy, ebar[1],
                                      k[3:6])  # fmt: skip
        tau_psi = izz * self._alpha(psid - psi, wpsid, apsid, wz, ebar[2], k[6:9])
        tau_phi -= (iyy - izz) * wy * wz + self._gyro[0] * wy * w_r
        tau_theta -= (izz - ixx) * wz * wx + self._gyro[1] * wx * w_r
        tau_psi -= (ixx - iyy) * wx * wy  # yaw rotor term I_r w_R_dot not compensated (U-18)
        # forward Euler for the integrals, after their use in this step's law
        ebar[0] += self.dt * (phi_d - phi)
        ebar[1] += self.dt * (theta_d - theta)
        ebar[2] += self.dt * (psid - psi)
        return np.array([thrust, tau_phi, tau_theta, tau_psi])

    @staticmethod
    def _alpha(
        e_a: float, a_d_dot: float, a_d_ddot: float, w: float, ebar: float, k: tuple[float, ...]
    ) -> float:
        """Desired angular acceleration of one channel, the bracket of (3.66)-(3.68)."""
        k_a, k_b, k_c = k
        e_b = a_d_dot + k_a * e_a + k_b * ebar - w
        return e_a * (1.0 - k_a * k_a + k_b) + e_b * (k_c + k_a) - k_a * k_b * ebar + a_d_ddot
