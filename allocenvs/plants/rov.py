"""ROV LUMA, planar 3-DOF (x, y, psi) with four horizontal thrusters (§3.2, §4.3).

Actuators ``u = [f_1, f_2, f_3, f_4]`` (thruster forces, N, each in
``[-10, 16]``), virtual control ``nu = [f_x, f_y, tau_psi] = B sat(u)``.  Roll,
pitch and depth are not simulated and the vertical thruster is ignored.

Effectiveness (I-15, I-16).  Thruster ``i`` sits at ``R_i = (x_i, y_i)`` in the
body frame and pushes along ``P_i = (cos a_i, sin a_i)``; by (3.39)-(3.40) its
column of ``B`` is ``[P_i,x, P_i,y, (R_i x P_i)_z]``.  The default
``B_variant="geometry"`` builds ``B`` from Table 4.7 (with R_p2,y = 0.2917,
I-16); ``B_variant="thesis_eq_4_4"`` returns the printed (4.4), whose third row
cannot be derived from the table (I-15).

Dynamics, ``M = diag(m11, m22, m33) = diag(46, 61, 30.5)`` (M_RB + M_A):

* ``frame="body"`` (default; Fossen's planar model, I-17).  State
  ``x = [x, y, psi, u_s, v_s, r]``: inertial pose and body-frame surge, sway
  and yaw-rate velocities ``nu_b``.

      eta_dot = J(psi) nu_b,      J(psi) = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
      M nu_b_dot + C(nu_b) nu_b = tau,   tau = B sat(u)
      C(nu_b) = [[0, 0, -m22 v_s], [0, 0, m11 u_s], [m22 v_s, -m11 u_s, 0]]

  ``C`` is skew-symmetric, so with ``tau = 0`` the kinetic energy
  ``1/2 nu_b^T M nu_b`` is conserved.

* ``frame="inertial_literal"`` (the literal (3.25) with C = 0, used by
  the env's ``preset="thesis"``, D-07).  State ``x = [x, y, psi, x_dot, y_dot,
  psi_dot]``: inertial pose and its time derivative; the thruster wrench acts
  along the inertial axes whatever the heading:

      M chi_ddot = B sat(u)

Damping, restoring forces and the umbilical are neglected (U-09).

One compiled right-hand side, ``_derivative``, is the model: :func:`dynamics`
and :func:`pose_rate` evaluate it, and :func:`step` (and the environment, through
:func:`step_unchecked`) integrates it with RK4, ``n_sub`` sub-steps per call,
under a zero-order hold on ``u`` (U-28).  The public functions check their
arguments and pass the packed parameters ``ROVParams.as_array()`` to the kernels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core.checks import array as _array
from ..core.checks import choice as _choice
from ..core.checks import count as _count
from ..core.checks import ordered as _ordered
from ..core.checks import positive as _positive
from ..core.checks import vector as _vector
from ..core.integrate import rk4_stepper
from ..core.jit import njit_cached
from ._params import state_and_command

__all__ = [
    "B_THESIS_EQ_4_4",
    "ROVParams",
    "coriolis_matrix",
    "dynamics",
    "effectiveness",
    "mass_matrix",
    "pose_rate",
    "rotation_matrix",
    "step",
    "step_unchecked",
]

FloatArray = NDArray[np.float64]
Frame = Literal["body", "inertial_literal"]
BVariant = Literal["geometry", "thesis_eq_4_4"]

N_STATE = 6
N_INPUT = 4
N_VIRTUAL = 3

#: Eq. (4.4) as printed; its third row does not follow from Table 4.7 (I-15).
B_THESIS_EQ_4_4 = np.array(
    [
        [0.7071, -0.7071, 0.7071, -0.7071],
        [0.7071, 0.7071, 0.7071, 0.7071],
        [0.3477, 0.3744, 0.4233, 0.4233],
    ]
)
B_THESIS_EQ_4_4.setflags(write=False)

_FRAMES = ("body", "inertial_literal")
_B_VARIANTS = ("geometry", "thesis_eq_4_4")

# Layout of ROVParams.as_array(): the masses, the thrust limits, the frame flag
# (1.0 for "inertial_literal") and B row-major from _P_B on (entry (i, j) by _b_entry).
_P_M11, _P_M22, _P_M33, _P_UMIN, _P_UMAX, _P_INERTIAL, _P_B = 0, 1, 2, 3, 4, 5, 6
N_PACKED = _P_B + N_VIRTUAL * N_INPUT


@dataclass(frozen=True)
class ROVParams:
    """ROV LUMA parameters (Tables 4.7-4.9, eq. 4.7).

    Attributes
    ----------
    m11, m22, m33 : float
        Diagonal of ``M = M_RB + M_A`` for surge (kg), sway (kg), yaw (kg m^2).
    thruster_positions : tuple of 4 (x, y) pairs
        Thruster positions ``R_pi`` in the body frame, m (Table 4.7).
    thruster_angles : tuple of 4 floats
        Thrust directions ``P_i = (cos a_i, sin a_i)``, rad (Table 4.7).
    thrust_min, thrust_max : float
        Limits of each thruster force, N.
    frame : {"body", "inertial_literal"}
        Dynamics model and state layout (module docstring).
    B_variant : {"geometry", "thesis_eq_4_4"}
        Effectiveness from the thruster geometry, or the printed eq. (4.4).

    See Also
    --------
    allocenvs.envs.rov.ROVEnv.PRESETS : the env's presets set ``frame`` ("default":
        the body frame; "thesis": ``"inertial_literal"``, U-09, D-07).
    """

    m11: float = 46.0
    m22: float = 61.0
    m33: float = 30.5
    thruster_positions: tuple[tuple[float, float], ...] = (
        (0.2378, -0.2917),
        # Table 4.7 prints 0.22917; the symmetry with R_p1 and (4.4) give 0.2917 (I-16).
        (0.2378, 0.2917),
        (-0.3667, -0.2128),
        (-0.3667, 0.2128),
    )
    thruster_angles: tuple[float, ...] = (
        math.pi / 4,
        3 * math.pi / 4,
        math.pi / 4,
        3 * math.pi / 4,
    )
    thrust_min: float = -10.0
    thrust_max: float = 16.0
    frame: Frame = "body"
    B_variant: BVariant = "geometry"
    _packed: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("m11", "m22", "m33"):
            _positive(name, getattr(self, name))
        _array("thruster_positions", self.thruster_positions, (N_INPUT, 2))
        _vector("thruster_angles", self.thruster_angles, N_INPUT)
        _ordered("thrust_min", self.thrust_min, "thrust_max", self.thrust_max)
        _choice("frame", self.frame, _FRAMES)
        _choice("B_variant", self.B_variant, _B_VARIANTS)
        object.__setattr__(self, "_packed", self._pack())

    @property
    def u_min(self) -> FloatArray:
        """Lower thruster limits, N, shape (4,)."""
        return np.full(N_INPUT, self.thrust_min)

    @property
    def u_max(self) -> FloatArray:
        """Upper thruster limits, N, shape (4,)."""
        return np.full(N_INPUT, self.thrust_max)

    def as_array(self) -> FloatArray:
        """Packed float64 parameters ``p`` for the compiled kernel :func:`step_unchecked`.

        A fresh copy of the vector built at construction (layout in ``_pack``).
        """
        return self._packed.copy()

    def _pack(self) -> FloatArray:
        """The masses, thrust limits, frame flag and ``B`` at the ``_P_*`` offsets."""
        p = np.empty(N_PACKED)
        p[_P_M11], p[_P_M22], p[_P_M33] = self.m11, self.m22, self.m33
        p[_P_UMIN], p[_P_UMAX] = self.thrust_min, self.thrust_max
        p[_P_INERTIAL] = float(self.frame == "inertial_literal")
        p[_P_B:] = effectiveness(self).ravel()
        return p


def effectiveness(params: ROVParams | None = None) -> FloatArray:
    """Effectiveness matrix ``B`` (3 x 4) with ``[f_x, f_y, tau_psi] = B u``.

    Parameters
    ----------
    params : ROVParams, optional
        Defaults to ``ROVParams()``.  ``params.B_variant`` picks the geometric
        matrix (3.39)-(3.40), column ``i`` = ``[cos a_i, sin a_i,
        x_i sin a_i - y_i cos a_i]``, or the printed eq. (4.4).

    Returns
    -------
    ndarray, shape (3, 4)
        A new array (safe to modify).
    """
    p = ROVParams() if params is None else params
    if p.B_variant == "thesis_eq_4_4":
        return B_THESIS_EQ_4_4.copy()
    positions = np.asarray(p.thruster_positions, dtype=np.float64)
    angles = np.asarray(p.thruster_angles, dtype=np.float64)
    px, py = np.cos(angles), np.sin(angles)
    torque = positions[:, 0] * py - positions[:, 1] * px
    return np.vstack([px, py, torque])


def mass_matrix(params: ROVParams | None = None) -> FloatArray:
    """``M = diag(m11, m22, m33)``, shape (3, 3)."""
    p = ROVParams() if params is None else params
    return np.diag([p.m11, p.m22, p.m33])


def rotation_matrix(psi: float) -> FloatArray:
    """Body-to-inertial rotation ``J(psi)`` of the planar pose, shape (3, 3)."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def coriolis_matrix(nu_b: ArrayLike, params: ROVParams | None = None) -> FloatArray:
    """Coriolis-centripetal matrix ``C(nu_b)`` (rigid body + added mass, x_G = y_G = 0).

    Parameters
    ----------
    nu_b : array_like, shape (3,)
        Body velocity ``[u_s, v_s, r]``.
    params : ROVParams, optional
        Defaults to ``ROVParams()``.

    Returns
    -------
    ndarray, shape (3, 3)
        ``[[0, 0, -m22 v_s], [0, 0, m11 u_s], [m22 v_s, -m11 u_s, 0]]``, so that
        ``C nu_b = [-m22 v_s r, m11 u_s r, (m22 - m11) u_s v_s]`` (I-17), the
        product that :func:`dynamics` evaluates in expanded form.
    """
    p = ROVParams() if params is None else params
    u_s, v_s, _ = _vector("nu_b", nu_b, N_VIRTUAL)
    return np.array(
        [
            [0.0, 0.0, -p.m22 * v_s],
            [0.0, 0.0, p.m11 * u_s],
            [p.m22 * v_s, -p.m11 * u_s, 0.0],
        ]
    )


def pose_rate(x: ArrayLike, params: ROVParams | None = None) -> FloatArray:
    """Inertial pose rate ``eta_dot = [x_dot, y_dot, psi_dot]`` of a state ``x``.

    ``J(psi) nu_b`` for ``frame="body"``, ``x[3:6]`` for ``"inertial_literal"``.
    """
    p = ROVParams() if params is None else params
    rate = np.empty(N_STATE)
    _derivative(_vector("x", x, N_STATE), np.zeros(N_VIRTUAL), p._packed, rate)
    return rate[:3].copy()


def dynamics(x: ArrayLike, u: ArrayLike, params: ROVParams | None = None) -> FloatArray:
    """State derivative of the ROV for thruster commands ``u`` (saturated by the plant).

    Parameters
    ----------
    x : array_like, shape (6,)
        ``[x, y, psi, u_s, v_s, r]`` for ``frame="body"``;
        ``[x, y, psi, x_dot, y_dot, psi_dot]`` for ``frame="inertial_literal"``.
    u : array_like, shape (4,)
        Thruster forces, N; clipped to ``[u_min, u_max]``.
    params : ROVParams, optional
        Defaults to ``ROVParams()``.

    Returns
    -------
    ndarray, shape (6,)
        ``[J nu_b, M^-1 (tau - C(nu_b) nu_b)]`` (body) or ``[chi_dot, M^-1 tau]``
        (inertial_literal), with ``tau = B sat(u)``.

    Raises
    ------
    ValueError
        If ``x`` or ``u`` has the wrong shape or a non-finite entry.
    """
    p = ROVParams() if params is None else params
    x, u = state_and_command(x, u, N_STATE, N_INPUT)
    return _rate(x, u, p._packed)


def step(
    x: ArrayLike,
    u: ArrayLike,
    dt: float = 0.05,
    params: ROVParams | None = None,
    n_sub: int = 5,
) -> FloatArray:
    """Advance the state by ``dt`` with ``u`` held: RK4 with ``n_sub`` sub-steps.

    Validates its arguments, then calls the compiled kernel
    :func:`step_unchecked` ``(x, u, dt, params.as_array(), n_sub)``; an environment may
    call the kernel directly with float64 arrays it has checked, keeping the
    packed parameters from one ``as_array()`` call.

    Parameters
    ----------
    x : array_like, shape (6,)
        State (layout per ``params.frame``, see :func:`dynamics`).
    u : array_like, shape (4,)
        Thruster forces, N; clipped to the limits.
    dt : float, default 0.05
        Step length, s.
    params : ROVParams, optional
        Defaults to ``ROVParams()``.
    n_sub : int, default 5
        RK4 sub-steps per call.

    Returns
    -------
    ndarray, shape (6,)
        The state after ``dt``.  The heading is not wrapped.
    """
    p = ROVParams() if params is None else params
    x, u = state_and_command(x, u, N_STATE, N_INPUT)
    return step_unchecked(x, u, _positive("dt", dt), p._packed, _count("n_sub", n_sub))


@njit_cached
def _b_entry(p: np.ndarray, i: int, j: int) -> float:
    """Entry ``(i, j)`` of ``B`` in the packed parameters."""
    return p[_P_B + N_INPUT * i + j]


@njit_cached
def _derivative(s: np.ndarray, tau: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """Write the state derivative at ``s`` for the wrench ``tau`` into ``out``."""
    m11, m22, m33 = p[_P_M11], p[_P_M22], p[_P_M33]
    if p[_P_INERTIAL] != 0.0:
        out[0] = s[3]
        out[1] = s[4]
        out[2] = s[5]
        out[3] = tau[0] / m11
        out[4] = tau[1] / m22
        out[5] = tau[2] / m33
        return
    c = math.cos(s[2])
    sn = math.sin(s[2])
    u_s, v_s, r = s[3], s[4], s[5]
    out[0] = c * u_s - sn * v_s
    out[1] = sn * u_s + c * v_s
    out[2] = r
    out[3] = (tau[0] + m22 * v_s * r) / m11
    out[4] = (tau[1] - m11 * u_s * r) / m22
    out[5] = (tau[2] - (m22 - m11) * u_s * v_s) / m33


_rk4 = rk4_stepper(__name__)  # RK4 under ZOH with this module's _derivative


@njit_cached
def _wrench(u: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``tau = B sat(u)`` from the packed parameters."""
    tau = np.zeros(N_VIRTUAL)
    for j in range(N_INPUT):
        f = min(max(u[j], p[_P_UMIN]), p[_P_UMAX])
        for i in range(N_VIRTUAL):
            tau[i] += _b_entry(p, i, j) * f
    return tau


@njit_cached
def _rate(x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The state derivative at ``x`` for the commands ``u`` (a new array)."""
    out = np.empty(N_STATE)
    _derivative(x, _wrench(u, p), p, out)
    return out


@njit_cached
def step_unchecked(
    x: np.ndarray, u: np.ndarray, dt: float, p: np.ndarray, n_sub: int
) -> np.ndarray:
    """RK4 with ``n_sub`` sub-steps under ZOH; ``p = ROVParams.as_array()``.

    :func:`step` without its checks, for an env's hot path (float64 arrays it checked).
    """
    return _rk4(x, _wrench(u, p), p, dt / n_sub, n_sub)
