"""Universal Robots UR5 (CB3) arm: standard-DH kinematics and rigid-body dynamics (§3.4).

The arm obeys (eq. 3.85)

    M(q) qdd + C(q, qd) qd + G(q) = tau - J(q)^T h_f,

where ``h_f = [f; n]`` is the wrench the flange exerts on the carried object
(force; torque about the flange origin; world frame), ``J`` the geometric
Jacobian of the flange in the world frame, ``[v; w] = J qd`` (eq. 3.73-3.77).
Friction and motor inertia are neglected, as in the dissertation.

Kinematics use the *standard* DH link transform (I-41; the dissertation
prints Craig's modified form 3.72, which with Table 4.18 gives a wrong robot)

    T_{i-1,i} = Rot_z(theta_i + offset_i) Trans_z(d_i) Trans_x(a_i) Rot_x(alpha_i).

Link masses, centres of mass and inertias (U-20, Universal Robots' ROS 2
description ``config/ur5/physical_parameters.yaml``) are expressed in the
standard DH link frames.  Gravity is ``g = 9.81`` along ``-z`` of the world,
implemented in Newton-Euler as a base acceleration ``+g z``.

One implementation, two doors:

* compiled kernels on the flat array of :func:`pack`, with no input checks, for
  the 1 kHz loop: :func:`arm_terms` (flange pose, ``J``, ``M`` by composite
  rigid bodies, ``h = C qd + G`` by world-frame Newton-Euler),
  :func:`arm_kinematics` (pose, ``J``, ``Jdot qd``), :func:`arm_qdd`,
  :func:`arm_inverse_dynamics` (Newton-Euler with any ``qdd``, gravity on or
  off, a tip wrench) and :func:`arm_mass_matrix`;
* checked functions that validate their arguments, pack the parameters and call
  those kernels: :func:`forward_kinematics`, :func:`link_transforms`,
  :func:`com_positions`, :func:`jacobian`, :func:`jacobian_dot_qdot`,
  :func:`rne`, :func:`mass_matrix`, :func:`coriolis_vector`,
  :func:`gravity_vector`, :func:`forward_dynamics` and
  :func:`inverse_kinematics` (Newton's method on the flange pose).

See also
--------
allocenvs.plants.grasped_object : the carried object, the grasp contacts and a
    compiled step of the arms-plus-object system.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core.checks import choice as _choice
from ..core.checks import count as _count
from ..core.checks import positive as _positive
from ..core.checks import rotation as _rotation
from ..core.checks import vector as _vector
from ..core.jit import njit_cached
from ..core.linalg import cholesky_solve
from ..core.spatial import so3_log_kernel
from ._params import to_tuple

FloatArray = NDArray[np.float64]

__all__ = [
    "PACKED_SIZE",
    "UR5Params",
    "arm_inverse_dynamics",
    "arm_kinematics",
    "arm_mass_matrix",
    "arm_qdd",
    "arm_terms",
    "com_positions",
    "coriolis_vector",
    "forward_dynamics",
    "forward_kinematics",
    "gravity_vector",
    "inverse_kinematics",
    "jacobian",
    "jacobian_dot_qdot",
    "link_transforms",
    "mass_matrix",
    "pack",
    "rne",
]

N_JOINTS = 6
_PI = math.pi


def _identity3() -> tuple[tuple[float, float, float], ...]:
    return ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


@dataclass(frozen=True)
class UR5Params:
    """Parameters of one UR5 (defaults: Table 4.18, U-20).

    Attributes
    ----------
    a, d, alpha, theta_offset : tuple of 6 float
        Standard DH table (m, m, rad, rad); Universal Robots' published CB3 set.
    mass : tuple of 6 float
        Link masses (kg), Table 4.18 (forearm 2.33 kg).
    com : tuple of 6 (x, y, z)
        Centre of mass of link ``i`` in DH frame ``i`` (m).
    inertia : tuple of 6 (ixx, iyy, izz, ixy, ixz, iyz)
        Inertia about the centre of mass, in DH frame ``i`` (kg m^2).  The
        forearm tensor is the yaml's, generated with 2.275 kg (U-20).
    gravity : float
        Magnitude of gravity (m/s^2), acting along ``-z`` of the world.
    base_position : (x, y, z)
        Position of DH frame 0 in the world (m).
    base_rotation : 3 x 3 nested tuple
        Rotation from DH frame 0 to the world (rows); must be orthonormal.
    tau_max : tuple of 6 float
        Joint torque limits (N m): UR5 technical specification / URDF effort
        limits (``ur_description``, ``joint_limits.yaml``): 150 N m for the
        base, shoulder and elbow (size-3 joints), 28 N m for the wrists.  The
        dissertation's simulation has no torque limits; these are informative.
    q_min, q_max : tuple of 6 float
        Joint position limits (rad): +-2 pi on every joint (UR5 specification,
        "+-360 deg"), as in the URDF.
    qd_max : tuple of 6 float
        Joint speed limits (rad/s): 180 deg/s on every joint (UR5 specification).
    """

    a: tuple[float, ...] = (0.0, -0.425, -0.39225, 0.0, 0.0, 0.0)
    d: tuple[float, ...] = (0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823)
    alpha: tuple[float, ...] = (_PI / 2, 0.0, 0.0, _PI / 2, -_PI / 2, 0.0)
    theta_offset: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    mass: tuple[float, ...] = (3.7, 8.393, 2.33, 1.219, 1.219, 0.1879)
    com: tuple[tuple[float, ...], ...] = (
        (0.0, -0.02561, 0.00193),
        (0.2125, 0.0, 0.11336),
        (0.15, 0.0, 0.0265),
        (0.0, -0.0018, 0.01634),
        (0.0, 0.0018, 0.01634),
        (0.0, 0.0, -0.001159),
    )
    inertia: tuple[tuple[float, ...], ...] = (
        (0.014972, 0.010406, 0.014972, 0.0, 0.0, 0.0),
        (0.015107, 0.133886, 0.133886, 0.0, 0.0, 0.0),
        (0.004095, 0.031217, 0.031217, 0.0, 0.0, 0.0),
        (0.002014, 0.002194, 0.002014, 0.0, 0.0, 0.0),
        (0.001831, 0.002194, 0.001831, 0.0, 0.0, 0.0),
        (8.0625e-5, 8.0625e-5, 1.32117e-4, 0.0, 0.0, 0.0),
    )
    gravity: float = 9.81
    base_position: tuple[float, ...] = (0.0, 0.0, 0.0)
    base_rotation: tuple[tuple[float, ...], ...] = field(default_factory=_identity3)
    tau_max: tuple[float, ...] = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
    q_min: tuple[float, ...] = (-2 * _PI,) * 6
    q_max: tuple[float, ...] = (2 * _PI,) * 6
    qd_max: tuple[float, ...] = (_PI,) * 6

    def __post_init__(self) -> None:
        shapes: dict[str, tuple[int, ...]] = {
            "a": (6,),
            "d": (6,),
            "alpha": (6,),
            "theta_offset": (6,),
            "mass": (6,),
            "com": (6, 3),
            "inertia": (6, 6),
            "base_position": (3,),
            "base_rotation": (3, 3),
            "tau_max": (6,),
            "q_min": (6,),
            "q_max": (6,),
            "qd_max": (6,),
        }
        for name, shape in shapes.items():
            arr = np.array(getattr(self, name), dtype=np.float64)
            if arr.shape != shape:
                raise ValueError(f"UR5Params.{name} has shape {arr.shape}, expected {shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"UR5Params.{name} must be finite, got {arr.tolist()}")
            object.__setattr__(self, name, to_tuple(arr))
        if not (math.isfinite(self.gravity) and self.gravity >= 0.0):
            raise ValueError(f"UR5Params.gravity must be finite and >= 0, got {self.gravity}")
        if min(self.mass) <= 0.0:
            raise ValueError(f"UR5Params.mass must be positive, got {self.mass}")
        for i in range(6):
            eig = np.linalg.eigvalsh(_inertia_matrix(self.inertia[i]))
            if eig[0] < 0.0:
                raise ValueError(
                    f"UR5Params.inertia[{i}] is not positive semi-definite "
                    f"(eigenvalues {eig.tolist()})"
                )
        R = np.array(self.base_rotation)
        if np.abs(R.T @ R - np.eye(3)).max() > 1e-9 or np.linalg.det(R) < 0.0:
            raise ValueError(f"UR5Params.base_rotation must be a rotation matrix, got {R.tolist()}")
        if any(lo >= hi for lo, hi in zip(self.q_min, self.q_max, strict=True)):
            raise ValueError(
                f"UR5Params.q_min must be below q_max, got {self.q_min} and {self.q_max}"
            )


def _inertia_matrix(six: Sequence[float]) -> FloatArray:
    ixx, iyy, izz, ixy, ixz, iyz = six
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=np.float64)


# ---------------------------------------------------------------------------
# Input checks
# ---------------------------------------------------------------------------


def _check_params(params: object) -> UR5Params:
    if not isinstance(params, UR5Params):
        raise TypeError(f"params must be a UR5Params, got {type(params).__name__}")
    return params


# ---------------------------------------------------------------------------
# Checked functions: validate, pack, call the compiled kernels
# ---------------------------------------------------------------------------


def link_transforms(q: ArrayLike, params: UR5Params) -> FloatArray:
    """World poses of DH frames 0..6, shape ``(7, 4, 4)``; ``[0]`` is the base, ``[6]`` the flange.

    Frame ``i`` is attached to link ``i``; its z axis is the axis of joint ``i + 1``.
    """
    P = pack(params)
    Rw, ow = _frames(_vector("q", q, N_JOINTS), P)
    T = np.zeros((N_JOINTS + 1, 4, 4))
    T[:, :3, :3] = Rw
    T[:, :3, 3] = ow
    T[:, 3, 3] = 1.0
    return T


def forward_kinematics(q: ArrayLike, params: UR5Params) -> tuple[FloatArray, FloatArray]:
    """Flange (DH frame 6) position ``p`` (3,) and rotation ``R`` (3, 3) in the world frame."""
    P = pack(params)
    Rw, ow = _frames(_vector("q", q, N_JOINTS), P)
    return ow[N_JOINTS].copy(), Rw[N_JOINTS].copy()


def com_positions(q: ArrayLike, params: UR5Params) -> FloatArray:
    """World positions of the six link centres of mass, shape ``(6, 3)``."""
    P = pack(params)
    Rw, ow = _frames(_vector("q", q, N_JOINTS), P)
    return _com_inertia_world(Rw, ow, P)[1]


def jacobian(q: ArrayLike, params: UR5Params) -> FloatArray:
    """Geometric Jacobian of the flange, world frame, ``[linear; angular]`` (6 x 6).

    Column ``i`` is ``[z_{i-1} x (p_e - p_{i-1}); z_{i-1}]`` (eq. 3.73-3.77, revolute).
    """
    P = pack(params)
    Rw, ow = _frames(_vector("q", q, N_JOINTS), P)
    return _jacobian_k(Rw, ow)


def jacobian_dot_qdot(
    q: ArrayLike, qd: ArrayLike, params: UR5Params, method: str = "analytic"
) -> FloatArray:
    """The bias acceleration ``Jdot(q, qd) qd`` of the flange, world frame (6,).

    ``method="analytic"`` (default) returns the flange acceleration ``[a; wdot]``
    at ``qdd = 0`` from the Newton-Euler forward recursion (:func:`arm_kinematics`),
    which is exactly ``J qdd + Jdot qd`` at ``qdd = 0``.  ``method="finite_difference"``
    is U-26's §6.1's ``(J(q + delta qd) - J(q)) qd / delta`` with ``delta = 1e-6``.
    """
    P = pack(params)
    q = _vector("q", q, N_JOINTS)
    qd = _vector("qd", qd, N_JOINTS)
    _choice("method", method, ("analytic", "finite_difference"))
    if method == "finite_difference":
        delta = 1e-6
        J0 = _jacobian_k(*_frames(q, P))
        J1 = _jacobian_k(*_frames(q + delta * qd, P))
        return np.asarray((J1 - J0) @ qd / delta, dtype=np.float64)
    return arm_kinematics(q, qd, P)[3]


def rne(
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    params: UR5Params,
    gravity: bool = True,
    h_f: ArrayLike | None = None,
) -> FloatArray:
    """Joint torques ``tau = M qdd + C qd + G + J^T h_f`` by recursive Newton-Euler (6,).

    World-frame recursion (:func:`arm_inverse_dynamics`).  Gravity enters as
    the base acceleration ``+g z_world``; ``gravity=False`` drops it.  ``h_f``
    (6,) is the wrench the flange exerts on its surroundings (world frame,
    torque about the flange origin); default zero.
    """
    P = pack(params)
    q = _vector("q", q, N_JOINTS)
    qd = _vector("qd", qd, N_JOINTS)
    qdd = _vector("qdd", qdd, N_JOINTS)
    tip = np.zeros(6) if h_f is None else _vector("h_f", h_f, 6)
    return arm_inverse_dynamics(q, qd, qdd, P, bool(gravity), tip)


def mass_matrix(q: ArrayLike, params: UR5Params) -> FloatArray:
    """Joint-space inertia ``M(q)`` (6 x 6), symmetric positive definite (:func:`arm_mass_matrix`).

    Composite rigid bodies: column ``i`` is the torque on joints ``0..i`` needed
    to turn links ``i..5`` rigidly about the axis of joint ``i`` at unit rate
    (the kinetic-energy form of eq. 3.78-3.82 with the I-42 corrections).
    """
    P = pack(params)
    return arm_mass_matrix(_vector("q", q, N_JOINTS), P)


def coriolis_vector(q: ArrayLike, qd: ArrayLike, params: UR5Params) -> FloatArray:
    """Coriolis and centrifugal torques ``C(q, qd) qd`` (6,)."""
    return rne(q, qd, np.zeros(N_JOINTS), params, gravity=False)


def gravity_vector(q: ArrayLike, params: UR5Params) -> FloatArray:
    """Gravity torques ``G(q)`` (6,), the gradient of ``sum_i m_i g z_{c,i}``."""
    return rne(q, np.zeros(N_JOINTS), np.zeros(N_JOINTS), params, gravity=True)


def forward_dynamics(
    q: ArrayLike,
    qd: ArrayLike,
    tau: ArrayLike,
    params: UR5Params,
    h_f: ArrayLike | None = None,
) -> FloatArray:
    """Joint accelerations ``qdd = M^-1 (tau - C qd - G - J^T h_f)`` (eq. 3.85).

    ``h_f`` (6,) is the wrench ``[f; n]`` the flange exerts on the object, world
    frame, torque about the flange origin; default zero (free arm).  The
    kernels of the simulation: :func:`arm_terms`, then :func:`arm_qdd`.
    """
    P = pack(params)
    q = _vector("q", q, N_JOINTS)
    qd = _vector("qd", qd, N_JOINTS)
    tau = _vector("tau", tau, N_JOINTS)
    tip = np.zeros(6) if h_f is None else _vector("h_f", h_f, 6)
    _, _, J, M, h = arm_terms(q, qd, P)
    return arm_qdd(M, h, J, tau, tip)


def inverse_kinematics(
    p: ArrayLike,
    R: ArrayLike,
    params: UR5Params,
    q0: ArrayLike,
    tol: float = 1e-10,
    max_iter: int = 50,
) -> FloatArray:
    """Joint angles (6,) that put the flange at position ``p`` with rotation ``R``.

    Newton's method on the pose error ``[p - p_e(q); log(R R_e(q)^T)]`` with the
    geometric Jacobian, from ``q0`` (which picks the branch: shoulder, elbow,
    wrist); it stops when every error component is below ``1e-13`` or after
    ``max_iter`` steps.  Raises ``ValueError`` when the final error exceeds
    ``tol`` (m, rad): the pose is out of reach from ``q0``'s branch.
    """
    P = pack(params)
    p_t = _vector("p", p, 3)
    R_t = _rotation("R", R)
    q = _vector("q0", q0, N_JOINTS)
    tol = _positive("tol", tol)
    max_iter = _count("max_iter", max_iter)
    zero = np.zeros(N_JOINTS)

    def error(q: FloatArray) -> tuple[FloatArray, FloatArray]:
        p_e, R_e, J, _ = arm_kinematics(q, zero, P)
        return np.concatenate([p_t - p_e, so3_log_kernel(R_t @ R_e.T)]), J

    for _ in range(max_iter):
        err, J = error(q)
        if np.abs(err).max() < 1e-13:
            break
        q = q + np.linalg.solve(J, err)
    err = error(q)[0]
    residual = float(np.abs(err).max())
    if not residual <= tol:
        raise ValueError(
            f"inverse_kinematics: no joint angles from q0 reach p = {p_t.tolist()} "
            f"(residual {residual:.2e} m/rad after {max_iter} Newton steps, tol {tol:g})"
        )
    return q


# ---------------------------------------------------------------------------
# Compiled kernels
# ---------------------------------------------------------------------------

# Layout of the flat parameter array of :func:`pack`: per link, from ``_LINK * i``,
_A = 0  # a (m)
_D = 1  # d (m)
_ALPHA = 2  # alpha (rad)
_OFFSET = 3  # theta offset (rad)
_MASS = 4  # m (kg)
_COM = 5  # centre of mass in DH frame i (3)
_INERTIA = 8  # inertia about the centre of mass in frame i (3 x 3, row-major)
_LINK = 17
# then, after the links,
_BASE_P = N_JOINTS * _LINK  # base position (3)
_BASE_R = _BASE_P + 3  # base rotation, row-major (9)
_GRAV = _BASE_R + 9  # base acceleration that stands for gravity, world frame (3)
PACKED_SIZE = _GRAV + 3


def pack(params: UR5Params) -> FloatArray:
    """Flatten ``params`` into the float64 array the compiled kernels read (``PACKED_SIZE``,).

    Per link ``i`` (17 numbers from ``17 i``): ``a, d, alpha, theta_offset, m,
    com (3), inertia (3 x 3, row-major)``; then the base position (3), the base
    rotation (9, row-major) and the gravity base acceleration ``(0, 0, g)`` (3).
    """
    params = _check_params(params)
    out = np.empty(PACKED_SIZE)
    for i in range(N_JOINTS):
        k = i * _LINK
        out[k + _A] = params.a[i]
        out[k + _D] = params.d[i]
        out[k + _ALPHA] = params.alpha[i]
        out[k + _OFFSET] = params.theta_offset[i]
        out[k + _MASS] = params.mass[i]
        out[k + _COM : k + _COM + 3] = params.com[i]
        out[k + _INERTIA : k + _INERTIA + 9] = _inertia_matrix(params.inertia[i]).ravel()
    out[_BASE_P : _BASE_P + 3] = params.base_position
    out[_BASE_R : _BASE_R + 9] = np.array(params.base_rotation).ravel()
    out[_GRAV : _GRAV + 3] = (0.0, 0.0, params.gravity)
    return out


# 3-vectors in the kernels are tuples: numba keeps them on the stack, where a
# small array would cost a heap allocation per operation.
Vec3 = tuple[float, float, float]


@njit_cached(inline="always")
def _cross(a: Vec3, b: Vec3) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit_cached(inline="always")
def _add(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit_cached(inline="always")
def _sub(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit_cached(inline="always")
def _scale(s: float, a: Vec3) -> Vec3:
    return (s * a[0], s * a[1], s * a[2])


@njit_cached(inline="always")
def _dot(a: Vec3, b: Vec3) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit_cached(inline="always")
def _row(x: np.ndarray, i: int) -> Vec3:
    return (x[i, 0], x[i, 1], x[i, 2])


@njit_cached(inline="always")
def _zaxis(Rw: np.ndarray, i: int) -> Vec3:
    return (Rw[i, 0, 2], Rw[i, 1, 2], Rw[i, 2, 2])


@njit_cached(inline="always")
def _matvec(A: np.ndarray, i: int, v: Vec3) -> Vec3:
    return (
        A[i, 0, 0] * v[0] + A[i, 0, 1] * v[1] + A[i, 0, 2] * v[2],
        A[i, 1, 0] * v[0] + A[i, 1, 1] * v[1] + A[i, 1, 2] * v[2],
        A[i, 2, 0] * v[0] + A[i, 2, 1] * v[1] + A[i, 2, 2] * v[2],
    )


@njit_cached
def _frames(q: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World rotations (7, 3, 3) and origins (7, 3) of DH frames 0..6."""
    Rw = np.empty((N_JOINTS + 1, 3, 3))
    ow = np.empty((N_JOINTS + 1, 3))
    for r in range(3):
        ow[0, r] = P[_BASE_P + r]
        for c in range(3):
            Rw[0, r, c] = P[_BASE_R + 3 * r + c]
    for i in range(N_JOINTS):
        k = i * _LINK
        a = P[k + _A]
        d = P[k + _D]
        ct = math.cos(q[i] + P[k + _OFFSET])
        st = math.sin(q[i] + P[k + _OFFSET])
        ca = math.cos(P[k + _ALPHA])
        sa = math.sin(P[k + _ALPHA])
        # Standard DH: columns of the link rotation, and the link offset.
        A0 = (ct, st, 0.0)
        A1 = (-st * ca, ct * ca, sa)
        A2 = (st * sa, -ct * sa, ca)
        off = (a * ct, a * st, d)
        for r in range(3):
            R0 = Rw[i, r, 0]
            R1 = Rw[i, r, 1]
            R2 = Rw[i, r, 2]
            Rw[i + 1, r, 0] = R0 * A0[0] + R1 * A0[1] + R2 * A0[2]
            Rw[i + 1, r, 1] = R0 * A1[0] + R1 * A1[1] + R2 * A1[2]
            Rw[i + 1, r, 2] = R0 * A2[0] + R1 * A2[1] + R2 * A2[2]
            ow[i + 1, r] = ow[i, r] + R0 * off[0] + R1 * off[1] + R2 * off[2]
    return Rw, ow


@njit_cached
def _jacobian_k(Rw: np.ndarray, ow: np.ndarray) -> np.ndarray:
    J = np.empty((6, N_JOINTS))
    pe = _row(ow, N_JOINTS)
    for j in range(N_JOINTS):
        z = _zaxis(Rw, j)
        lin = _cross(z, _sub(pe, _row(ow, j)))
        for r in range(3):
            J[r, j] = lin[r]
            J[3 + r, j] = z[r]
    return J


@njit_cached
def _com_inertia_world(
    Rw: np.ndarray, ow: np.ndarray, P: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Masses (6,), world centres of mass (6, 3), world inertias about them (6, 3, 3)."""
    m = np.empty(N_JOINTS)
    c = np.empty((N_JOINTS, 3))
    Iw = np.empty((N_JOINTS, 3, 3))
    RI = np.empty((3, 3))
    for i in range(N_JOINTS):
        k = i * _LINK
        m[i] = P[k + _MASS]
        for r in range(3):
            c[i, r] = (
                ow[i + 1, r]
                + Rw[i + 1, r, 0] * P[k + _COM]
                + Rw[i + 1, r, 1] * P[k + _COM + 1]
                + Rw[i + 1, r, 2] * P[k + _COM + 2]
            )
            for s in range(3):  # (R I)[r, s], I's rows 0, 1, 2 at _INERTIA + 0, 3, 6
                RI[r, s] = (
                    Rw[i + 1, r, 0] * P[k + _INERTIA + s]
                    + Rw[i + 1, r, 1] * P[k + _INERTIA + 3 + s]
                    + Rw[i + 1, r, 2] * P[k + _INERTIA + 6 + s]
                )
        for r in range(3):
            for s in range(3):
                Iw[i, r, s] = (
                    RI[r, 0] * Rw[i + 1, s, 0]
                    + RI[r, 1] * Rw[i + 1, s, 1]
                    + RI[r, 2] * Rw[i + 1, s, 2]
                )
    return m, c, Iw


@njit_cached(inline="always")
def _gravity(P: np.ndarray) -> Vec3:
    return (P[_GRAV], P[_GRAV + 1], P[_GRAV + 2])


@njit_cached
def _newton_euler_world(
    qd: np.ndarray,
    qdd: np.ndarray,
    g: Vec3,
    f_tip: Vec3,
    n_tip: Vec3,
    Rw: np.ndarray,
    ow: np.ndarray,
    m: np.ndarray,
    c: np.ndarray,
    Iw: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """World-frame recursive Newton-Euler: joint torques and the flange acceleration.

    Returns ``tau = M qdd + C qd + G + J^T h_tip`` (6,) and the flange
    acceleration ``[a; wdot]`` relative to the base acceleration ``g`` (6,),
    which at ``qdd = 0`` is ``Jdot qd``.  ``g`` is the base acceleration that
    stands for gravity (world frame; zero drops gravity); ``f_tip``, ``n_tip``
    the wrench the flange exerts on its surroundings (torque about the flange
    origin).
    """
    w = (0.0, 0.0, 0.0)
    wd = (0.0, 0.0, 0.0)
    ao = g  # acceleration of the origin, gravity as a base acceleration
    F = np.empty((N_JOINTS, 3))
    Nm = np.empty((N_JOINTS, 3))
    for i in range(N_JOINTS):
        z = _zaxis(Rw, i)
        wd = _add(_add(wd, _scale(qdd[i], z)), _scale(qd[i], _cross(w, z)))
        w = _add(w, _scale(qd[i], z))
        r = _sub(_row(ow, i + 1), _row(ow, i))
        ao = _add(ao, _add(_cross(wd, r), _cross(w, _cross(w, r))))
        s = _sub(_row(c, i), _row(ow, i + 1))
        ac = _add(ao, _add(_cross(wd, s), _cross(w, _cross(w, s))))
        Nn = _add(_matvec(Iw, i, wd), _cross(w, _matvec(Iw, i, w)))
        for r_ in range(3):
            F[i, r_] = m[i] * ac[r_]
            Nm[i, r_] = Nn[r_]
    jdqd = np.empty(6)
    for r_ in range(3):
        jdqd[r_] = ao[r_] - g[r_]
        jdqd[3 + r_] = wd[r_]
    f = f_tip
    n = n_tip  # moment about the origin of frame i + 1, then of frame i
    h = np.empty(N_JOINTS)
    for i in range(N_JOINTS - 1, -1, -1):
        oi = _row(ow, i)
        Fi = _row(F, i)
        n = _add(
            _add(n, _cross(_sub(_row(ow, i + 1), oi), f)),
            _add(_cross(_sub(_row(c, i), oi), Fi), _row(Nm, i)),
        )
        f = _add(f, Fi)
        h[i] = _dot(n, _zaxis(Rw, i))
    return h, jdqd


@njit_cached
def _crba_world(
    Rw: np.ndarray, ow: np.ndarray, m: np.ndarray, c: np.ndarray, Iw: np.ndarray
) -> np.ndarray:
    """Composite-rigid-body mass matrix, world frame."""
    M = np.empty((N_JOINTS, N_JOINTS))
    mc = 0.0
    cc = (0.0, 0.0, 0.0)
    Ic = np.zeros((3, 3))  # composite inertia of links i..5 about their centre of mass cc
    for i in range(N_JOINTS - 1, -1, -1):
        ci = _row(c, i)
        m_new = mc + m[i]
        c_new = _scale(1.0 / m_new, _add(_scale(mc, cc), _scale(m[i], ci)))
        d1 = _sub(cc, c_new)
        d2 = _sub(ci, c_new)
        diag = mc * _dot(d1, d1) + m[i] * _dot(d2, d2)  # parallel-axis shifts
        for r in range(3):
            for s in range(3):
                Ic[r, s] += Iw[i, r, s] - mc * d1[r] * d1[s] - m[i] * d2[r] * d2[s]
            Ic[r, r] += diag
        mc = m_new
        cc = c_new
        # Links i..5 turning rigidly about the axis of joint i (z of frame i, through o_i).
        z = _zaxis(Rw, i)
        Fz = _scale(mc, _cross(z, _sub(cc, _row(ow, i))))
        Nz = (
            Ic[0, 0] * z[0] + Ic[0, 1] * z[1] + Ic[0, 2] * z[2],
            Ic[1, 0] * z[0] + Ic[1, 1] * z[1] + Ic[1, 2] * z[2],
            Ic[2, 0] * z[0] + Ic[2, 1] * z[1] + Ic[2, 2] * z[2],
        )
        for j in range(i + 1):
            nj = _add(Nz, _cross(_sub(cc, _row(ow, j)), Fz))
            M[j, i] = _dot(nj, _zaxis(Rw, j))
            M[i, j] = M[j, i]
    return M


@njit_cached
def arm_terms(
    q: np.ndarray, qd: np.ndarray, P: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Compiled: flange ``p`` (3,), ``R`` (3, 3), ``J`` (6, 6), ``M`` (6, 6), ``h = C qd + G`` (6,).

    ``P`` is :func:`pack` of the parameters.  No input checks: float64, C-contiguous,
    finite arrays of the right shapes are the caller's business.
    """
    Rw, ow = _frames(q, P)
    m, c, Iw = _com_inertia_world(Rw, ow, P)
    zero = (0.0, 0.0, 0.0)
    h, _ = _newton_euler_world(qd, np.zeros(N_JOINTS), _gravity(P), zero, zero, Rw, ow, m, c, Iw)
    M = _crba_world(Rw, ow, m, c, Iw)
    return ow[N_JOINTS].copy(), Rw[N_JOINTS].copy(), _jacobian_k(Rw, ow), M, h


@njit_cached
def arm_kinematics(
    q: np.ndarray, qd: np.ndarray, P: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Compiled: flange ``p`` (3,), ``R`` (3, 3), ``J`` (6, 6) and ``Jdot qd`` (6,), for CLIK."""
    Rw, ow = _frames(q, P)
    m, c, Iw = _com_inertia_world(Rw, ow, P)
    zero = (0.0, 0.0, 0.0)
    _, jdqd = _newton_euler_world(qd, np.zeros(N_JOINTS), _gravity(P), zero, zero, Rw, ow, m, c, Iw)
    return ow[N_JOINTS].copy(), Rw[N_JOINTS].copy(), _jacobian_k(Rw, ow), jdqd


@njit_cached
def arm_qdd(
    M: np.ndarray, h: np.ndarray, J: np.ndarray, tau: np.ndarray, h_f: np.ndarray
) -> np.ndarray:
    """Compiled: ``qdd = M^-1 (tau - h - J^T h_f)`` from the outputs of :func:`arm_terms`."""
    return cholesky_solve(M, tau - h - J.T @ h_f)


@njit_cached
def arm_inverse_dynamics(
    q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, P: np.ndarray, gravity: bool, h_f: np.ndarray
) -> np.ndarray:
    """Compiled: ``tau = M qdd + C qd + G + J^T h_f`` (6,) by world-frame Newton-Euler.

    ``gravity=False`` drops ``G``; ``h_f`` (6,) is the wrench the flange exerts
    on its surroundings (world frame, torque about the flange origin).  The
    recursion :func:`arm_terms` runs at ``qdd = 0``, ``h_f = 0``.  No input checks.
    """
    Rw, ow = _frames(q, P)
    m, c, Iw = _com_inertia_world(Rw, ow, P)
    g = _gravity(P) if gravity else (0.0, 0.0, 0.0)
    f_tip = (h_f[0], h_f[1], h_f[2])
    n_tip = (h_f[3], h_f[4], h_f[5])
    tau, _ = _newton_euler_world(qd, qdd, g, f_tip, n_tip, Rw, ow, m, c, Iw)
    return tau


@njit_cached
def arm_mass_matrix(q: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Compiled: the composite-rigid-body ``M(q)`` (6 x 6) of :func:`arm_terms`; no input checks."""
    Rw, ow = _frames(q, P)
    m, c, Iw = _com_inertia_world(Rw, ow, P)
    return _crba_world(Rw, ow, m, c, Iw)
