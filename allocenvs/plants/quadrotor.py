"""Quadrotor in "+" configuration, z up (I-29), ZYX Euler angles (§3.3, §4.4).

State (16)::

    x = [x, y, z, phi, theta, psi, x_dot, y_dot, z_dot, w_x, w_y, w_z, Omega_1..Omega_4]

inertial position and velocity (m, m/s; z up), Euler angles with
``R = R_z(psi) R_y(theta) R_x(phi)`` (body to inertial), body angular rates
``w`` (rad/s) and rotor speeds ``Omega_i`` (rad/s).  Actuators
``u = [Omega_1^2, ..., Omega_4^2]`` (rad^2/s^2, each in ``[0, 230^2]``), virtual
control ``nu = [T, tau_phi, tau_theta, tau_psi] = B u`` with (3.51), (4.10)::

    B = [[k_t, k_t, k_t, k_t], [0, -l k_t, 0, l k_t], [l k_t, 0, -l k_t, 0], [-k_d, k_d, -k_d, k_d]]

i.e. ``B_phys = 1e-4 B_4.10`` (the printed (4.10) dropped MATLAB's "1.0e-04 x",
I-24) with ``k_t = 8.704e-5`` (I-25) and ``k_d = 1.399e-5`` (I-26).  Rotor 1
sits at (-l, 0), 2 at (0, -l), 3 at (l, 0), 4 at (0, l); rotors 1 and 3 spin
about +z_b, 2 and 4 about -z_b (I-27), so ``w_R = O_1 - O_2 + O_3 - O_4``.

Dynamics, with ``T`` and ``tau`` from the actual rotor speeds (``nu = B Omega^2``)::

    M x_ddot = (s_psi s_phi + c_psi s_theta c_phi) T                 (3.56), z up
    M y_ddot = (s_psi s_theta c_phi - c_psi s_phi) T
    M z_ddot = c_theta c_phi T - M g                                  (c_theta, not c_psi: I-28)
    I_xx w_x_dot = (I_yy - I_zz) w_y w_z - I_r w_y w_R + tau_phi      (signs: I-30)
    I_yy w_y_dot = (I_zz - I_xx) w_z w_x + I_r w_x w_R + tau_theta
    I_zz w_z_dot = (I_xx - I_yy) w_x w_y - I_r w_R_dot + tau_psi
    eta_dot = R_r(eta)^-1 w,  R_r^-1 = [[1, s_phi t_theta, c_phi t_theta],
                                        [0, c_phi, -s_phi], [0, s_phi/c_theta, c_phi/c_theta]]
    Omega_i_dot = (-Omega_i + K_m sqrt(sat(u_i))) / tau_m             (3.55), Q_i = 0 (I-32)

The gyroscopic terms are ``-w x h - h_dot`` with ``h = I_r w_R e_3``, so the total
angular momentum ``R (I w + I_r w_R e_3)`` is conserved without external torque;
``gyro_signs="thesis"`` uses the printed +, +, + (3.53), (3.56), which does not.

With ``rotor_dynamics=False`` the rotors follow the command at once,
``Omega = K_m sqrt(sat(u))`` (the ``tau_m -> 0`` limit; ``= sqrt(u)`` for the
default ``K_m = 1``, thesis Remark 1.2).  The state keeps its 16 entries: the
rotor entries are then outputs, not states: :func:`dynamics` ignores them and
returns zero derivatives for them, and :func:`step` overwrites them with the
speeds in effect over the step.  The speed jumps at the sample instants are
not fed into the yaw equation (no impulsive ``I_r w_R_dot``).

One compiled right-hand side, ``_derivative``, is the model: :func:`dynamics`
evaluates it and :func:`step` (and the environment, through
:func:`step_unchecked`) integrates it with RK4 under a zero-order hold on ``u``
(default one 1 ms step, U-28); the public functions check their arguments and
pass the packed parameters ``QuadrotorParams.as_array()`` to the kernels.
``ground=True`` adds a crude floor: after each sub-step ``z`` is clamped to
``>= 0`` and a downward ``z_dot`` to 0 (no friction, no tipping);
:func:`dynamics` is always the free-flight field.

One unit, though past 400 lines: the parameters, the checked public functions and
the compiled model they and the env share read the same packed layout, and a
quarter of the file is this docstring and the parameters' documentation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core.checks import choice as _choice
from ..core.checks import count as _count
from ..core.checks import nonnegative as _nonnegative
from ..core.checks import ordered as _ordered
from ..core.checks import positive as _positive
from ..core.checks import positive_vector as _positive_vector
from ..core.integrate import rk4_stepper
from ..core.jit import njit_cached
from ._params import state_and_command

__all__ = [
    "INERTIA_PHYSICAL",
    "INERTIA_THESIS",
    "QuadrotorParams",
    "dynamics",
    "effectiveness",
    "hover_command",
    "rotation_matrix",
    "step",
    "step_unchecked",
]

FloatArray = NDArray[np.float64]
GyroSigns = Literal["physical", "thesis"]

N_STATE = 16
N_INPUT = 4

#: Table 4.13 as printed; violates I_xx + I_yy >= I_zz (I-31), kept for replication.
INERTIA_THESIS = (9.6e-3, 1.86e-3, 25.5e-3)
#: Physically possible reading of Table 4.13 (I-31).
INERTIA_PHYSICAL = (9.6e-3, 18.6e-3, 25.5e-3)

_INERTIAS = {"thesis": INERTIA_THESIS, "physical": INERTIA_PHYSICAL}
# Signs of the roll, pitch and yaw gyroscopic terms I_r w_y w_R, I_r w_x w_R, I_r w_R_dot.
_GYRO_SIGNS = {"physical": (-1.0, 1.0, -1.0), "thesis": (1.0, 1.0, 1.0)}

# Layout of QuadrotorParams.as_array().
_P_MASS, _P_IXX, _P_IYY, _P_IZZ, _P_IR, _P_ARM, _P_KT, _P_KD = 0, 1, 2, 3, 4, 5, 6, 7
_P_KM, _P_TAU, _P_UMIN, _P_UMAX, _P_G, _P_ROTOR = 8, 9, 10, 11, 12, 13
_P_SROLL, _P_SPITCH, _P_SYAW, _P_GROUND = 14, 15, 16, 17
# First rotor speed in the state.
_S_OMEGA = 12


@dataclass(frozen=True)
class QuadrotorParams:
    """Quadrotor parameters (Table 4.13 with the corrections I-25, I-26, I-31).

    Attributes
    ----------
    mass : float
        Vehicle mass M, kg.
    inertia : {"thesis", "physical"} or (I_xx, I_yy, I_zz)
        Body inertia diagonal, kg m^2: ``"thesis"`` diag(9.6, 1.86, 25.5)e-3
        (as printed), ``"physical"`` diag(9.6, 18.6, 25.5)e-3 (I-31), or the
        three numbers.
    rotor_inertia : float
        Rotor inertia I_r, kg m^2.
    arm_length : float
        Rotor distance from the centre l, m.
    kappa_t : float
        Thrust coefficient, N s^2/rad^2 (8.704e-5, I-25).
    kappa_d : float
        Drag-torque coefficient, N m s^2/rad^2 (1.399e-5, I-26).
    K_m, tau_m : float
        Rotor speed-loop gain and time constant, s (3.55).
    omega_min, omega_max : float
        Rotor speed limits, rad/s; ``u`` lies in ``[omega_min^2, omega_max^2]``.
    g : float
        Gravity, m/s^2.
    rotor_dynamics : bool
        First-order rotor lag (default) or instantaneous rotor speeds.
    gyro_signs : {"physical", "thesis"}
        Signs of the gyroscopic terms (I-30).
    ground : bool
        Clamp ``z >= 0`` in :func:`step` (off by default: free fall allowed).
    """

    mass: float = 0.89
    inertia: Literal["thesis", "physical"] | tuple[float, float, float] = "thesis"
    rotor_inertia: float = 6.0e-5
    arm_length: float = 0.152
    kappa_t: float = 8.704e-5
    kappa_d: float = 1.399e-5
    K_m: float = 1.0
    tau_m: float = 0.02
    omega_min: float = 0.0
    omega_max: float = 230.0
    g: float = 9.81
    rotor_dynamics: bool = True
    gyro_signs: GyroSigns = "physical"
    ground: bool = False
    _packed: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("mass", "arm_length", "K_m", "tau_m"):
            _positive(name, getattr(self, name))
        # Zero is allowed: kappa_t = kappa_d = 0 gives a torque-free body (the momentum test).
        for name in ("rotor_inertia", "kappa_t", "kappa_d", "omega_min", "g"):
            _nonnegative(name, getattr(self, name))
        _ordered("omega_min", self.omega_min, "omega_max", self.omega_max)
        if isinstance(self.inertia, str):
            _choice("inertia", self.inertia, list(_INERTIAS))
        else:  # (I_xx, I_yy, I_zz)
            _positive_vector("inertia", self.inertia, 3)
        _choice("gyro_signs", self.gyro_signs, list(_GYRO_SIGNS))
        object.__setattr__(self, "_packed", self._pack())

    @property
    def inertia_diag(self) -> tuple[float, float, float]:
        """``(I_xx, I_yy, I_zz)``, kg m^2."""
        if isinstance(self.inertia, str):
            return _INERTIAS[self.inertia]
        i_xx, i_yy, i_zz = (float(v) for v in self.inertia)
        return (i_xx, i_yy, i_zz)

    @property
    def u_min(self) -> FloatArray:
        """Lower actuator limits ``omega_min^2``, rad^2/s^2, shape (4,)."""
        return np.full(N_INPUT, self.omega_min**2)

    @property
    def u_max(self) -> FloatArray:
        """Upper actuator limits ``omega_max^2`` (52 900), rad^2/s^2, shape (4,)."""
        return np.full(N_INPUT, self.omega_max**2)

    def as_array(self) -> FloatArray:
        """Packed float64 parameters ``p`` for the compiled kernel :func:`step_unchecked`.

        A fresh copy of the vector built at construction (layout in ``_pack``).
        """
        return self._packed.copy()

    def _pack(self) -> FloatArray:
        """mass, I_xx, I_yy, I_zz, I_r, l, kappa_t, kappa_d, K_m, tau_m, u_min, u_max,
        g, rotor-dynamics flag, the gyroscopic signs (roll, pitch, yaw), ground flag.
        """
        return np.array(
            [
                self.mass,
                *self.inertia_diag,
                self.rotor_inertia,
                self.arm_length,
                self.kappa_t,
                self.kappa_d,
                self.K_m,
                self.tau_m,
                self.omega_min**2,
                self.omega_max**2,
                self.g,
                float(self.rotor_dynamics),
                *_GYRO_SIGNS[self.gyro_signs],
                float(self.ground),
            ]
        )


def effectiveness(params: QuadrotorParams | None = None) -> FloatArray:
    """Effectiveness matrix ``B`` (4 x 4) with ``[T, tau_phi, tau_theta, tau_psi] = B u``.

    Parameters
    ----------
    params : QuadrotorParams, optional
        Defaults to ``QuadrotorParams()``.

    Returns
    -------
    ndarray, shape (4, 4)
        Eq. (3.51); with the defaults, ``1e-4`` times the printed (4.10).
    """
    p = QuadrotorParams() if params is None else params
    kt, kd, lkt = p.kappa_t, p.kappa_d, p.arm_length * p.kappa_t
    return np.array(
        [
            [kt, kt, kt, kt],
            [0.0, -lkt, 0.0, lkt],
            [lkt, 0.0, -lkt, 0.0],
            [-kd, kd, -kd, kd],
        ]
    )


def hover_command(params: QuadrotorParams | None = None) -> FloatArray:
    """Per-rotor command ``u = M g / (4 kappa_t)`` that balances gravity (25 077 rad^2/s^2).

    Returns
    -------
    ndarray, shape (4,)
        The hover command for every rotor (hover speed ``sqrt(u)`` = 158.4 rad/s).
        Like ``B``, it takes ``Omega^2 = u`` in steady state, i.e. ``K_m = 1``.
    """
    p = QuadrotorParams() if params is None else params
    if p.kappa_t <= 0.0:
        raise ValueError("kappa_t must be positive for a hover command, got 0")
    return np.full(N_INPUT, p.mass * p.g / (4.0 * p.kappa_t))


def rotation_matrix(phi: float, theta: float, psi: float) -> FloatArray:
    """Body-to-inertial rotation ``R = R_z(psi) R_y(theta) R_x(phi)``, shape (3, 3)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
            [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
            [-st, ct * sf, ct * cf],
        ]
    )


def dynamics(x: ArrayLike, u: ArrayLike, params: QuadrotorParams | None = None) -> FloatArray:
    """State derivative of the quadrotor (free flight) for rotor commands ``u``.

    Parameters
    ----------
    x : array_like, shape (16,)
        ``[x, y, z, phi, theta, psi, x_dot, y_dot, z_dot, w_x, w_y, w_z,
        Omega_1, ..., Omega_4]``.
    u : array_like, shape (4,)
        Commands ``Omega_i^2``, rad^2/s^2; clipped to ``[u_min, u_max]``.
    params : QuadrotorParams, optional
        Defaults to ``QuadrotorParams()``.

    Returns
    -------
    ndarray, shape (16,)
        The derivative of the module docstring.  With ``rotor_dynamics=False``
        the rotor speeds are ``K_m sqrt(sat(u))`` and their derivatives 0.

    Raises
    ------
    ValueError
        If ``x`` or ``u`` has the wrong shape or a non-finite entry.
    """
    p = QuadrotorParams() if params is None else params
    x, u = state_and_command(x, u, N_STATE, N_INPUT)
    return _rate(x, u, p._packed)


def step(
    x: ArrayLike,
    u: ArrayLike,
    dt: float = 0.001,
    params: QuadrotorParams | None = None,
    n_sub: int = 1,
) -> FloatArray:
    """Advance the state by ``dt`` with ``u`` held: RK4 with ``n_sub`` sub-steps.

    Validates its arguments (a few microseconds), then calls the compiled
    kernel :func:`step_unchecked` ``(x, u, dt, params.as_array(), n_sub)``.  The 1 kHz
    environment loop should call the kernel directly with float64 arrays it
    has checked and the packed parameters built once (about a microsecond).

    Parameters
    ----------
    x : array_like, shape (16,)
        State (see :func:`dynamics`).
    u : array_like, shape (4,)
        Commands ``Omega_i^2``, rad^2/s^2; clipped to the limits.
    dt : float, default 0.001
        Step length, s.
    params : QuadrotorParams, optional
        Defaults to ``QuadrotorParams()``.
    n_sub : int, default 1
        RK4 sub-steps per call.

    Returns
    -------
    ndarray, shape (16,)
        The state after ``dt``.  Angles are not wrapped.
    """
    p = QuadrotorParams() if params is None else params
    x, u = state_and_command(x, u, N_STATE, N_INPUT)
    return step_unchecked(x, u, _positive("dt", dt), p._packed, _count("n_sub", n_sub))


@njit_cached
def _derivative(s: np.ndarray, cmd: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """Write the state derivative at ``s`` into ``out``; ``cmd`` = K_m sqrt(sat(u))."""
    if p[_P_ROTOR] != 0.0:
        inv_tau = 1.0 / p[_P_TAU]
        o1, o2, o3, o4 = s[_S_OMEGA], s[_S_OMEGA + 1], s[_S_OMEGA + 2], s[_S_OMEGA + 3]
        d1 = (cmd[0] - o1) * inv_tau
        d2 = (cmd[1] - o2) * inv_tau
        d3 = (cmd[2] - o3) * inv_tau
        d4 = (cmd[3] - o4) * inv_tau
    else:
        o1, o2, o3, o4 = cmd[0], cmd[1], cmd[2], cmd[3]
        d1 = d2 = d3 = d4 = 0.0
    q1, q2, q3, q4 = o1 * o1, o2 * o2, o3 * o3, o4 * o4
    kt, kd, lkt = p[_P_KT], p[_P_KD], p[_P_ARM] * p[_P_KT]
    thrust = kt * (q1 + q2 + q3 + q4)
    tau_phi = lkt * (q4 - q2)
    tau_theta = lkt * (q1 - q3)
    tau_psi = kd * (q2 + q4 - q1 - q3)
    w_r = o1 - o2 + o3 - o4
    w_r_dot = d1 - d2 + d3 - d4

    sf, cf = math.sin(s[3]), math.cos(s[3])
    st, ct = math.sin(s[4]), math.cos(s[4])
    sp, cp = math.sin(s[5]), math.cos(s[5])
    wx, wy, wz = s[9], s[10], s[11]
    ixx, iyy, izz, ir = p[_P_IXX], p[_P_IYY], p[_P_IZZ], p[_P_IR]

    out[0] = s[6]
    out[1] = s[7]
    out[2] = s[8]
    out[3] = wx + (sf * wy + cf * wz) * st / ct
    out[4] = cf * wy - sf * wz
    out[5] = (sf * wy + cf * wz) / ct
    a = thrust / p[_P_MASS]
    out[6] = (sp * sf + cp * st * cf) * a
    out[7] = (sp * st * cf - cp * sf) * a
    out[8] = ct * cf * a - p[_P_G]
    out[9] = ((iyy - izz) * wy * wz + p[_P_SROLL] * ir * wy * w_r + tau_phi) / ixx
    out[10] = ((izz - ixx) * wz * wx + p[_P_SPITCH] * ir * wx * w_r + tau_theta) / iyy
    out[11] = ((ixx - iyy) * wx * wy + p[_P_SYAW] * ir * w_r_dot + tau_psi) / izz
    out[_S_OMEGA] = d1
    out[_S_OMEGA + 1] = d2
    out[_S_OMEGA + 2] = d3
    out[_S_OMEGA + 3] = d4


_rk4 = rk4_stepper(__name__)  # RK4 under ZOH with this module's _derivative


@njit_cached
def _command(u: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Commanded rotor speeds ``K_m sqrt(sat(u))``."""
    cmd = np.empty(N_INPUT)
    for j in range(N_INPUT):
        cmd[j] = p[_P_KM] * math.sqrt(min(max(u[j], p[_P_UMIN]), p[_P_UMAX]))
    return cmd


@njit_cached
def _rate(x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The free-flight state derivative at ``x`` for the commands ``u`` (a new array)."""
    out = np.empty(N_STATE)
    _derivative(x, _command(u, p), p, out)
    return out


@njit_cached
def step_unchecked(
    x: np.ndarray, u: np.ndarray, dt: float, p: np.ndarray, n_sub: int
) -> np.ndarray:
    """RK4 with ``n_sub`` sub-steps under ZOH; ``p = QuadrotorParams.as_array()``.

    :func:`step` without its checks, for the 1 kHz env loop (float64 arrays it checked).
    """
    cmd = _command(u, p)
    h = dt / n_sub
    if p[_P_GROUND] != 0.0:
        s = x
        for _ in range(n_sub):
            s = _rk4(s, cmd, p, h, 1)
            if s[2] < 0.0:
                s[2] = 0.0
                s[8] = max(s[8], 0.0)
    else:
        s = _rk4(x, cmd, p, h, n_sub)
    if p[_P_ROTOR] == 0.0:
        for j in range(N_INPUT):
            s[_S_OMEGA + j] = cmd[j]
    return s
