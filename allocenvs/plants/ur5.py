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

Two implementations of every dynamic quantity, so that each checks the other:

* readable, checked pure functions (numpy): :func:`forward_kinematics`,
  :func:`link_transforms`, :func:`jacobian`, :func:`jacobian_dot_qdot`,
  :func:`rne` (link-frame recursion, the form of Corke's RTB ``rne_dh`` and
  Siciliano et al. eq. 7.107-7.111), :func:`mass_matrix` (from the centre-of-mass
  Jacobians, the kinetic-energy form of eq. 3.78-3.80 with the I-42 typos fixed),
  :func:`coriolis_vector`, :func:`gravity_vector`, :func:`forward_dynamics`;
* compiled kernels on the flat array of :func:`pack` for the 1 kHz loop, with no
  input checks: :func:`arm_terms` (world-frame Newton-Euler for ``h = C qd + G``,
  composite rigid bodies for ``M``), :func:`arm_kinematics`, :func:`arm_qdd`.

See also
--------
allocenvs.plants.grasped_object : the carried object, the grasp contacts and a
    compiled step of the arms-plus-object system.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core.checks import vector as _vector
from ..core.jit import njit_cached
from ..core.linalg import cholesky_solve

FloatArray = NDArray[np.float64]

__all__ = [
    "PACKED_SIZE",
    "UR5Params",
    "arm_kinematics",
    "arm_qdd",
    "arm_terms",
    "com_positions",
    "coriolis_vector",
    "forward_dynamics",
    "forward_kinematics",
    "gravity_vector",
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
            object.__setattr__(self, name, _to_tuple(arr))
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


def _to_tuple(arr: FloatArray) -> Any:
    if arr.ndim == 1:
        return tuple(float(x) for x in arr)
    return tuple(_to_tuple(row) for row in arr)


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
# Readable pure functions
# ---------------------------------------------------------------------------


def _dh(theta: float, d: float, a: float, alpha: float) -> FloatArray:
    """Standard DH link transform Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha)."""
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def _base(params: UR5Params) -> FloatArray:
    T = np.eye(4)
    T[:3, :3] = np.array(params.base_rotation)
    T[:3, 3] = params.base_position
    return T


def _link_transforms(q: FloatArray, params: UR5Params) -> FloatArray:
    T = np.empty((N_JOINTS + 1, 4, 4))
    T[0] = _base(params)
    for i in range(N_JOINTS):
        Ti = _dh(q[i] + params.theta_offset[i], params.d[i], params.a[i], params.alpha[i])
        T[i + 1] = T[i] @ Ti
    return T


def link_transforms(q: ArrayLike, params: UR5Params) -> FloatArray:
    """World poses of DH frames 0..6, shape ``(7, 4, 4)``; ``[0]`` is the base, ``[6]`` the flange.

    Frame ``i`` is attached to link ``i``; its z axis is the axis of joint ``i + 1``.
    """
    params = _check_params(params)
    return _link_transforms(_vector("q", q, N_JOINTS), params)


def forward_kinematics(q: ArrayLike, params: UR5Params) -> tuple[FloatArray, FloatArray]:
    """Flange (DH frame 6) position ``p`` (3,) and rotation ``R`` (3, 3) in the world frame."""
    T = link_transforms(q, params)[-1]
    return T[:3, 3].copy(), T[:3, :3].copy()


def com_positions(q: ArrayLike, params: UR5Params) -> FloatArray:
    """World positions of the six link centres of mass, shape ``(6, 3)``."""
    T = link_transforms(q, params)
    com = np.array(params.com)
    return np.array([T[i + 1, :3, :3] @ com[i] + T[i + 1, :3, 3] for i in range(N_JOINTS)])


def _jacobian_from(T: FloatArray, point: FloatArray, upto: int) -> FloatArray:
    """Geometric Jacobian of a point on link ``upto`` (columns beyond it are zero)."""
    J = np.zeros((6, N_JOINTS))
    for j in range(upto):
        z = T[j, :3, 2]
        J[:3, j] = np.cross(z, point - T[j, :3, 3])
        J[3:, j] = z
    return J


def jacobian(q: ArrayLike, params: UR5Params) -> FloatArray:
    """Geometric Jacobian of the flange, world frame, ``[linear; angular]`` (6 x 6).

    Column ``i`` is ``[z_{i-1} x (p_e - p_{i-1}); z_{i-1}]`` (eq. 3.73-3.77, revolute).
    """
    T = link_transforms(q, params)
    return _jacobian_from(T, T[-1, :3, 3], N_JOINTS)


def jacobian_dot_qdot(
    q: ArrayLike, qd: ArrayLike, params: UR5Params, method: str = "analytic"
) -> FloatArray:
    """The bias acceleration ``Jdot(q, qd) qd`` of the flange, world frame (6,).

    ``method="analytic"`` (default) returns the flange acceleration ``[a; wdot]``
    at ``qdd = 0`` from the Newton-Euler forward recursion, which is exactly
    ``J qdd + Jdot qd`` at ``qdd = 0``.  ``method="finite_difference"`` is U-26's
    §6.1's ``(J(q + delta qd) - J(q)) qd / delta`` with ``delta = 1e-6``.
    """
    params = _check_params(params)
    q = _vector("q", q, N_JOINTS)
    qd = _vector("qd", qd, N_JOINTS)
    if method == "finite_difference":
        delta = 1e-6
        return (jacobian(q + delta * qd, params) - jacobian(q, params)) @ qd / delta
    if method != "analytic":
        raise ValueError(f"method must be 'analytic' or 'finite_difference', got {method!r}")
    T = _link_transforms(q, params)
    w = np.zeros(3)
    wd = np.zeros(3)
    a = np.zeros(3)
    for i in range(N_JOINTS):
        z = T[i, :3, 2]
        wd = wd + qd[i] * np.cross(w, z)
        w = w + qd[i] * z
        r = T[i + 1, :3, 3] - T[i, :3, 3]
        a = a + np.cross(wd, r) + np.cross(w, np.cross(w, r))
    return np.concatenate([a, wd])


def rne(
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    params: UR5Params,
    gravity: bool = True,
    h_f: ArrayLike | None = None,
) -> FloatArray:
    """Joint torques ``tau = M qdd + C qd + G + J^T h_f`` by recursive Newton-Euler (6,).

    Standard-DH, link-frame recursion (Corke RTB ``rne_dh``; Siciliano et al.
    eq. 7.107-7.111).  Quantities of link ``i`` are expressed in frame ``i``:
    ``p*_i = [a_i, d_i sin alpha_i, d_i cos alpha_i]`` is origin ``i`` seen from
    origin ``i-1``, ``r_i`` the centre of mass.  Gravity enters as the base
    acceleration ``+g z_world``; ``gravity=False`` drops it.  ``h_f`` (6,) is the
    wrench the flange exerts on its surroundings (world frame, torque about the
    flange origin); default zero.
    """
    params = _check_params(params)
    q = _vector("q", q, N_JOINTS)
    qd = _vector("qd", qd, N_JOINTS)
    qdd = _vector("qdd", qdd, N_JOINTS)
    tip = np.zeros(6) if h_f is None else _vector("h_f", h_f, 6)
    z0 = np.array([0.0, 0.0, 1.0])
    R_base = np.array(params.base_rotation)
    Rs = []
    pstar = []
    for i in range(N_JOINTS):
        T = _dh(q[i] + params.theta_offset[i], params.d[i], params.a[i], params.alpha[i])
        Rs.append(T[:3, :3])
        sa, ca = math.sin(params.alpha[i]), math.cos(params.alpha[i])
        pstar.append(np.array([params.a[i], params.d[i] * sa, params.d[i] * ca]))
    com = np.array(params.com)
    inertia = [_inertia_matrix(params.inertia[i]) for i in range(N_JOINTS)]

    w = np.zeros(3)
    wd = np.zeros(3)
    vd = R_base.T @ np.array([0.0, 0.0, params.gravity if gravity else 0.0])
    F = []
    N = []
    for i in range(N_JOINTS):
        Rt = Rs[i].T
        wd = Rt @ (wd + qdd[i] * z0 + qd[i] * np.cross(w, z0))  # uses w of link i-1
        w = Rt @ (w + qd[i] * z0)
        vd = Rt @ vd + np.cross(wd, pstar[i]) + np.cross(w, np.cross(w, pstar[i]))
        vc = vd + np.cross(wd, com[i]) + np.cross(w, np.cross(w, com[i]))
        F.append(params.mass[i] * vc)
        N.append(inertia[i] @ wd + np.cross(w, inertia[i] @ w))

    # The tip wrench in frame 6; link n+1 is "the surroundings".
    R06 = R_base @ np.linalg.multi_dot(Rs)
    f = R06.T @ tip[:3]
    nn = R06.T @ tip[3:]
    tau = np.empty(N_JOINTS)
    for i in reversed(range(N_JOINTS)):
        R_next = np.eye(3) if i == N_JOINTS - 1 else Rs[i + 1]
        # Moment about origin i-1 (Corke: R (nn + (R^T p*) x f) = R nn + p* x R f).
        nn = R_next @ nn + np.cross(pstar[i], R_next @ f) + np.cross(pstar[i] + com[i], F[i]) + N[i]
        f = R_next @ f + F[i]
        tau[i] = nn @ (Rs[i].T @ z0)
    return tau


def mass_matrix(q: ArrayLike, params: UR5Params) -> FloatArray:
    """Joint-space inertia ``M(q)`` (6 x 6), symmetric positive definite.

    .. math:: M = \\sum_i m_i J_{v,i}^T J_{v,i} + J_{w,i}^T R_i I_i R_i^T J_{w,i}

    with ``J_{v,i}``, ``J_{w,i}`` the world-frame Jacobians of the centre of mass
    of link ``i`` (eq. 3.78-3.82 with the I-42 corrections: no extra 1/2 in
    3.78, ``R_i I_i R_i^T`` in 3.80).
    """
    params = _check_params(params)
    T = _link_transforms(_vector("q", q, N_JOINTS), params)
    M = np.zeros((N_JOINTS, N_JOINTS))
    for i in range(N_JOINTS):
        R = T[i + 1, :3, :3]
        c = R @ np.array(params.com[i]) + T[i + 1, :3, 3]
        J = _jacobian_from(T, c, i + 1)
        I_world = R @ _inertia_matrix(params.inertia[i]) @ R.T
        M += params.mass[i] * J[:3].T @ J[:3] + J[3:].T @ I_world @ J[3:]
    return 0.5 * (M + M.T)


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
    frame, torque about the flange origin; default zero (free arm).
    """
    params = _check_params(params)
    q = _vector("q", q, N_JOINTS)
    qd = _vector("qd", qd, N_JOINTS)
    tau = _vector("tau", tau, N_JOINTS)
    rhs = tau - rne(q, qd, np.zeros(N_JOINTS), params, gravity=True)
    if h_f is not None:
        rhs = rhs - jacobian(q, params).T @ _vector("h_f", h_f, 6)
    return np.asarray(np.linalg.solve(mass_matrix(q, params), rhs), dtype=np.float64)


# ---------------------------------------------------------------------------
# Compiled kernels
# ---------------------------------------------------------------------------

# Layout of the flat parameter array of :func:`pack`.
_LINK = 17  # a, d, alpha, offset, m, com (3), inertia about the com in frame i (3 x 3)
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
        out[k : k + 5] = (
            params.a[i],
            params.d[i],
            params.alpha[i],
            params.theta_offset[i],
            params.mass[i],
        )
        out[k + 5 : k + 8] = params.com[i]
        out[k + 8 : k + 17] = _inertia_matrix(params.inertia[i]).ravel()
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
        a = P[k]
        d = P[k + 1]
        ct = math.cos(q[i] + P[k + 3])
        st = math.sin(q[i] + P[k + 3])
        ca = math.cos(P[k + 2])
        sa = math.sin(P[k + 2])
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
        m[i] = P[k + 4]
        for r in range(3):
            c[i, r] = (
                ow[i + 1, r]
                + Rw[i + 1, r, 0] * P[k + 5]
                + Rw[i + 1, r, 1] * P[k + 6]
                + Rw[i + 1, r, 2] * P[k + 7]
            )
            for s in range(3):
                RI[r, s] = (
                    Rw[i + 1, r, 0] * P[k + 8 + s]
                    + Rw[i + 1, r, 1] * P[k + 11 + s]
                    + Rw[i + 1, r, 2] * P[k + 14 + s]
                )
        for r in range(3):
            for s in range(3):
                Iw[i, r, s] = (
                    RI[r, 0] * Rw[i + 1, s, 0]
                    + RI[r, 1] * Rw[i + 1, s, 1]
                    + RI[r, 2] * Rw[i + 1, s, 2]
                )
    return m, c, Iw


@njit_cached
def _newton_euler_world(
    qd: np.ndarray,
    Rw: np.ndarray,
    ow: np.ndarray,
    m: np.ndarray,
    c: np.ndarray,
    Iw: np.ndarray,
    P: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """World-frame Newton-Euler at ``qdd = 0``: torques ``C qd + G`` and flange ``Jdot qd``."""
    g = (P[_GRAV], P[_GRAV + 1], P[_GRAV + 2])
    w = (0.0, 0.0, 0.0)
    wd = (0.0, 0.0, 0.0)
    ao = g  # acceleration of the origin, gravity as a base acceleration
    F = np.empty((N_JOINTS, 3))
    Nm = np.empty((N_JOINTS, 3))
    for i in range(N_JOINTS):
        z = _zaxis(Rw, i)
        wd = _add(wd, _scale(qd[i], _cross(w, z)))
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
    f = (0.0, 0.0, 0.0)
    n = (0.0, 0.0, 0.0)  # moment about the origin of frame i + 1, then of frame i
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
    h, _ = _newton_euler_world(qd, Rw, ow, m, c, Iw, P)
    M = _crba_world(Rw, ow, m, c, Iw)
    return ow[N_JOINTS].copy(), Rw[N_JOINTS].copy(), _jacobian_k(Rw, ow), M, h


@njit_cached
def arm_kinematics(
    q: np.ndarray, qd: np.ndarray, P: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Compiled: flange ``p`` (3,), ``R`` (3, 3), ``J`` (6, 6) and ``Jdot qd`` (6,), for CLIK."""
    Rw, ow = _frames(q, P)
    m, c, Iw = _com_inertia_world(Rw, ow, P)
    _, jdqd = _newton_euler_world(qd, Rw, ow, m, c, Iw, P)
    return ow[N_JOINTS].copy(), Rw[N_JOINTS].copy(), _jacobian_k(Rw, ow), jdqd


@njit_cached
def arm_qdd(
    M: np.ndarray, h: np.ndarray, J: np.ndarray, tau: np.ndarray, h_f: np.ndarray
) -> np.ndarray:
    """Compiled: ``qdd = M^-1 (tau - h - J^T h_f)`` from the outputs of :func:`arm_terms`."""
    return cholesky_solve(M, tau - h - J.T @ h_f)
