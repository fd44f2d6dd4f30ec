"""Differential-drive robot (iRobot Roomba 621): unicycle kinematics (§3.1, §4.2).

State ``x = [x, y, psi]`` (inertial position in m, heading in rad), actuators
``u = [v_r, v_l]`` (right and left wheel speeds, m/s), virtual control
``nu = [v, omega]`` (forward speed, yaw rate):

    nu = B sat(u),   B = 1/2 [[1, 1], [1/r_d, -1/r_d]]                  (3.18), (4.2)
    x_dot = v cos(psi),   y_dot = v sin(psi),   psi_dot = omega          (3.6)

with ``r_d`` the half wheel distance and ``sat`` the clip to
``[u_min, u_max] = [-0.2, 0.2]`` m/s per wheel (the real actuator saturates, so
the plant clips whatever it is sent).  The inverse map is
``u = B^-1 nu = [[1, r_d], [1, -r_d]] nu`` (3.10).

Under a zero-order hold on ``u`` the speeds ``(v, omega)`` are constant over a
step, the path is a circular arc and :func:`step` integrates it exactly:

    psi_k+1 = psi_k + omega dt
    [x, y]_k+1 = [x, y]_k + v dt sinc(omega dt / 2) [cos, sin](psi_k + omega dt / 2)

which is the arc ``v/omega (sin(psi + omega dt) - sin psi)`` (U-04) rewritten
without the cancellation at small ``omega`` (and without the branch).

The compiled kernels share one map from the commands to ``(v, omega)``:
:func:`dynamics` evaluates the right-hand side (3.6) with it, and
:func:`step` (and the environment, through :func:`step_unchecked`) the exact
arc of that right-hand side under the held command.  The public functions check
their arguments and pass the packed parameters ``DiffDriveParams.as_array()``.

:func:`odometry` is the encoder dead reckoning of (3.11)-(3.12), with the pose
update along the mid-step heading instead of the heading increment (I-03).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core.checks import finite as _finite
from ..core.checks import ordered as _ordered
from ..core.checks import positive as _positive
from ..core.checks import vector as _vector
from ..core.jit import njit_cached
from ._params import state_and_command

__all__ = [
    "DiffDriveParams",
    "dynamics",
    "effectiveness",
    "odometry",
    "step",
    "step_unchecked",
    "wheel_speeds",
]

FloatArray = NDArray[np.float64]

N_STATE = 3
N_INPUT = 2

# Layout of DiffDriveParams.as_array().
_P_RD, _P_UMIN, _P_UMAX = 0, 1, 2
N_PACKED = 3


@dataclass(frozen=True)
class DiffDriveParams:
    """Roomba parameters (Tables 4.2-4.3).

    Attributes
    ----------
    r_d : float
        Half the distance between the wheels, m.
    r_w : float
        Wheel radius, m (odometry only).
    c_b : float
        Encoder counts per wheel revolution (odometry only).
    wheel_speed_min, wheel_speed_max : float
        Limits of each wheel speed, m/s (hardware 0.5 m/s, limited to 0.2 m/s in
        the thesis for odometry accuracy).
    """

    r_d: float = 0.1175
    r_w: float = 0.036
    c_b: float = 508.8
    wheel_speed_min: float = -0.2
    wheel_speed_max: float = 0.2
    _packed: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("r_d", "r_w", "c_b"):
            _positive(name, getattr(self, name))
        _ordered("wheel_speed_min", self.wheel_speed_min, "wheel_speed_max", self.wheel_speed_max)
        object.__setattr__(self, "_packed", self._pack())

    @property
    def u_min(self) -> FloatArray:
        """Lower actuator limits ``[v_r, v_l]``, m/s, shape (2,)."""
        return np.full(N_INPUT, self.wheel_speed_min)

    @property
    def u_max(self) -> FloatArray:
        """Upper actuator limits ``[v_r, v_l]``, m/s, shape (2,)."""
        return np.full(N_INPUT, self.wheel_speed_max)

    def as_array(self) -> FloatArray:
        """Packed float64 parameters ``p`` for the compiled kernel :func:`step_unchecked`.

        A fresh copy of the vector built at construction (layout in ``_pack``).
        """
        return self._packed.copy()

    def _pack(self) -> FloatArray:
        """``r_d`` and the wheel speed limits at the ``_P_*`` offsets."""
        p = np.empty(N_PACKED)
        p[_P_RD], p[_P_UMIN], p[_P_UMAX] = self.r_d, self.wheel_speed_min, self.wheel_speed_max
        return p


def effectiveness(params: DiffDriveParams | None = None) -> FloatArray:
    """Effectiveness matrix ``B`` (2 x 2) with ``[v, omega] = B [v_r, v_l]`` (eq. 4.2).

    Parameters
    ----------
    params : DiffDriveParams, optional
        Defaults to ``DiffDriveParams()``.

    Returns
    -------
    ndarray, shape (2, 2)
        ``1/2 [[1, 1], [1/r_d, -1/r_d]]``.
    """
    p = DiffDriveParams() if params is None else params
    return 0.5 * np.array([[1.0, 1.0], [1.0 / p.r_d, -1.0 / p.r_d]])


def wheel_speeds(nu: ArrayLike, params: DiffDriveParams | None = None) -> FloatArray:
    """Wheel speeds ``u = B^-1 nu`` for a virtual control ``nu = [v, omega]`` (eq. 3.10).

    Parameters
    ----------
    nu : array_like, shape (2,)
        Forward speed (m/s) and yaw rate (rad/s).
    params : DiffDriveParams, optional
        Defaults to ``DiffDriveParams()``.

    Returns
    -------
    ndarray, shape (2,)
        ``[v + r_d omega, v - r_d omega]``, not saturated.
    """
    p = DiffDriveParams() if params is None else params
    v, omega = _vector("nu", nu, N_INPUT)
    return np.array([v + p.r_d * omega, v - p.r_d * omega])


def dynamics(x: ArrayLike, u: ArrayLike, params: DiffDriveParams | None = None) -> FloatArray:
    """State derivative of the unicycle (eq. 3.6) driven by saturated wheel speeds.

    Parameters
    ----------
    x : array_like, shape (3,)
        ``[x, y, psi]``.
    u : array_like, shape (2,)
        Wheel speed commands ``[v_r, v_l]``; clipped to ``[u_min, u_max]``.
    params : DiffDriveParams, optional
        Defaults to ``DiffDriveParams()``.

    Returns
    -------
    ndarray, shape (3,)
        ``[v cos psi, v sin psi, omega]`` with ``[v, omega] = B sat(u)``.

    Raises
    ------
    ValueError
        If ``x`` or ``u`` has the wrong shape or a non-finite entry.
    """
    p = DiffDriveParams() if params is None else params
    x, u = state_and_command(x, u, N_STATE, N_INPUT)
    out = np.empty(N_STATE)
    _derivative(x, u, p._packed, out)
    return out


def step(
    x: ArrayLike, u: ArrayLike, dt: float, params: DiffDriveParams | None = None
) -> FloatArray:
    """Advance the pose by ``dt`` with ``u`` held constant, integrating the arc exactly.

    Validates its arguments, then calls the compiled kernel :func:`step_unchecked` ``(x,
    u, dt, params.as_array())``, which an environment may call directly with
    float64 arrays it has already checked.

    Parameters
    ----------
    x : array_like, shape (3,)
        ``[x, y, psi]`` at the start of the step.
    u : array_like, shape (2,)
        Wheel speed commands ``[v_r, v_l]``, clipped to the limits.
    dt : float
        Step length, s (> 0).
    params : DiffDriveParams, optional
        Defaults to ``DiffDriveParams()``.

    Returns
    -------
    ndarray, shape (3,)
        The pose after ``dt``.  The heading is not wrapped.
    """
    p = DiffDriveParams() if params is None else params
    x, u = state_and_command(x, u, N_STATE, N_INPUT)
    return step_unchecked(x, u, _positive("dt", dt), p._packed)


def odometry(
    pose: ArrayLike, beta_r: float, beta_l: float, params: DiffDriveParams | None = None
) -> FloatArray:
    """Dead-reckoning pose update from encoder count increments (eq. 3.11, 3.12 with I-03).

    .. math::

        \\Delta d = \\pi r_w (\\beta_r + \\beta_l) / c_b, \\qquad
        \\Delta\\psi = \\pi r_w (\\beta_r - \\beta_l) / (r_d c_b)

        x_{k+1} = x_k + \\Delta d \\cos(\\psi_k + \\Delta\\psi / 2), \\quad
        y_{k+1} = y_k + \\Delta d \\sin(\\psi_k + \\Delta\\psi / 2), \\quad
        \\psi_{k+1} = \\psi_k + \\Delta\\psi

    Parameters
    ----------
    pose : array_like, shape (3,)
        Estimated ``[x, y, psi]`` at sample ``k``.
    beta_r, beta_l : float
        Encoder counts of the right and left wheel since sample ``k`` (signed).
    params : DiffDriveParams, optional
        Defaults to ``DiffDriveParams()``.

    Returns
    -------
    ndarray, shape (3,)
        Estimated pose at sample ``k + 1``.
    """
    p = DiffDriveParams() if params is None else params
    x, y, psi = _vector("pose", pose, N_STATE)
    beta_r = _finite("beta_r", beta_r)
    beta_l = _finite("beta_l", beta_l)
    d = math.pi * p.r_w * (beta_r + beta_l) / p.c_b
    dpsi = math.pi * p.r_w * (beta_r - beta_l) / (p.r_d * p.c_b)
    # (3.12) prints cos(dpsi), sin(dpsi): the heading increment, not the heading (I-03).
    heading = psi + 0.5 * dpsi
    return np.array([x + d * math.cos(heading), y + d * math.sin(heading), psi + dpsi])


@njit_cached
def _speeds(u: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    """``(v, omega) = B sat(u)``."""
    v_r = min(max(u[0], p[_P_UMIN]), p[_P_UMAX])
    v_l = min(max(u[1], p[_P_UMIN]), p[_P_UMAX])
    return 0.5 * (v_r + v_l), 0.5 * (v_r - v_l) / p[_P_RD]


@njit_cached
def _derivative(s: np.ndarray, u: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """Write the state derivative (3.6) at ``s`` for the wheel commands ``u`` into ``out``."""
    v, omega = _speeds(u, p)
    out[0] = v * math.cos(s[2])
    out[1] = v * math.sin(s[2])
    out[2] = omega


@njit_cached
def step_unchecked(x: np.ndarray, u: np.ndarray, dt: float, p: np.ndarray) -> np.ndarray:
    """Exact-arc step; ``p = DiffDriveParams.as_array()``.

    The compiled kernel behind :func:`step`, for callers that have checked their
    float64 arrays themselves (an environment's hot path): no checks.
    """
    v, omega = _speeds(u, p)
    half = 0.5 * omega * dt
    sinc = 1.0 if abs(half) < 1e-12 else math.sin(half) / half
    chord = v * dt * sinc
    heading = x[2] + half
    out = np.empty(3)
    out[0] = x[0] + chord * math.cos(heading)
    out[1] = x[1] + chord * math.sin(heading)
    out[2] = x[2] + omega * dt
    return out
