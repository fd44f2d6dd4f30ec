"""The object carried by cooperating arms, its grasp contacts and grasp matrix (§3.4, Table 4.19).

Object (Table 4.19): a 7 kg cube, edge 0.2 m, body frame at the centre of mass,
state ``(p_c, R_c, [v_c; w_c])`` in the world frame (z up).  With ``h_i = [f_i;
n_i]`` the wrench end effector ``i`` exerts on the object at contact point
``g_i = p_c + R_c r_i``,

    M_o vdot_c = sum_i f_i - M_o g e_3,
    I_w wdot_c = sum_i (n_i + (R_c r_i) x f_i) - w_c x I_w w_c,   I_w = R_c I_o R_c^T,

i.e. ``[sum f; sum n + r x f] = G h`` with the grasp matrix (eq. 4.15, rotated)

    G = [[I, 0, I, 0], [(R_c r_1)^, I, (R_c r_2)^, I]]   (6 x 12).

The dissertation neglects the gyroscopic term; with its isotropic inertia
``0.03 I`` (kept although a uniform cube would have 0.0467, I-45) the term
is zero, so keeping it changes nothing by default and is right otherwise.

Contact (U-23): a bilateral 6-D spring-damper between the end
effector frame ``(p_e, R_e)`` and the grasp frame ``(g_i, R_c R_ci)``,

    f_i = k_pe (p_e - g_i) + k_de (pdot_e - gdot_i),    gdot_i = v_c + w_c x (R_c r_i),
    n_i = k_rot log(R_e (R_c R_ci)^T)^v + d_rot (w_e - w_c),

with ``k_pe = 1e4 N/m``, ``k_de = 25 N s/m`` (eq. 3.87) and ``k_rot = 50 N m/rad``,
``d_rot = 0.5 N m s/rad`` (not in the dissertation).  ``unilateral_normal=True``
applies the penalty form (3.88), ``max(0, .)``, to the normal component only,
the normal being the grasp frame's z axis ``R_c R_ci e_3`` (pointing into the
object: ``+x`` for contact 1 and ``-x`` for contact 2 at ``R_c = I``).

One implementation, two doors.  Compiled, unchecked, for the 1 kHz loop, on
the flat arrays of :func:`pack_object` and :func:`pack_contact`:
:func:`contact_kernel`, :func:`object_step_kernel` and :func:`coupled_step`,
one semi-implicit Euler step of N arms (see :mod:`allocenvs.plants.ur5`)
holding the object.  Checked functions that validate, pack and call those
kernels: :func:`contact_wrench`, :func:`object_dynamics`, :func:`object_step`;
and :func:`grasp_frames` (where the grasps are), :func:`payload_wrench_bounds`
(the per-arm wrench limits of a payload rating).

One unit, though past 400 lines: the object's and the contacts' parameters, the
checked public functions and the compiled kernels the env runs share one packed
layout (the offsets below), which splitting would spread over modules.

See also
--------
allocenvs.core.spatial.grasp_matrix : the grasp matrix ``G`` (eq. 4.15).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core.checks import array as _array
from ..core.checks import nonnegative as _nonnegative
from ..core.checks import positive as _positive
from ..core.checks import rotation as _rot
from ..core.checks import spd_matrix as _spd_matrix
from ..core.jit import njit_cached
from ..core.linalg import cholesky_solve
from ..core.spatial import so3_exp_kernel, so3_log_kernel
from ._params import to_tuple
from .ur5 import arm_terms

FloatArray = NDArray[np.float64]

__all__ = [
    "ContactParams",
    "ObjectParams",
    "contact_kernel",
    "contact_wrench",
    "coupled_step",
    "grasp_frames",
    "grasp_geometry",
    "object_dynamics",
    "object_step",
    "object_step_kernel",
    "pack_contact",
    "pack_object",
    "payload_wrench_bounds",
]

_HALF_PI = 0.5 * math.pi
_G0 = 9.81  # m/s^2, for the payload rating


def _rot_y(angle: float) -> tuple[tuple[float, float, float], ...]:
    c, s = math.cos(angle), math.sin(angle)
    return ((c, 0.0, s), (0.0, 1.0, 0.0), (-s, 0.0, c))


# ---------------------------------------------------------------------------
# Parameters
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ObjectParams:
    """The carried object and where it is held (defaults: Table 4.19, U-21, U-23).

    Attributes
    ----------
    mass : float
        ``M_o`` (kg); default 7.
    inertia : 3 x 3 nested tuple
        Inertia about the centre of mass in the object frame (kg m^2); default
        ``0.03 I`` (dissertation value, I-45).
    edge : float
        Cube edge ``l`` (m), 0.2; descriptive (contacts are given by ``r``).
    r : N x 3 nested tuple
        Virtual sticks, object centre to contact point ``i``, object frame (m);
        default ``r_1 = (-0.1, 0, 0)``, ``r_2 = (0.1, 0, 0)``.
    R_ci : N x 3 x 3 nested tuple
        Grasp-frame orientation in the object frame, ``R_e,i = R_c R_ci`` at rest;
        default ``R_y(+pi/2)`` and ``R_y(-pi/2)`` (tool z axis into the object).
    gravity : float
        Magnitude of gravity (m/s^2) along ``-z`` of the world.
    """

    mass: float = 7.0
    inertia: tuple[tuple[float, ...], ...] = (
        (0.03, 0.0, 0.0),
        (0.0, 0.03, 0.0),
        (0.0, 0.0, 0.03),
    )
    edge: float = 0.2
    r: tuple[tuple[float, ...], ...] = ((-0.1, 0.0, 0.0), (0.1, 0.0, 0.0))
    R_ci: tuple[tuple[tuple[float, ...], ...], ...] = (_rot_y(_HALF_PI), _rot_y(-_HALF_PI))
    gravity: float = 9.81

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass", _positive("ObjectParams.mass", self.mass))
        object.__setattr__(self, "edge", _positive("ObjectParams.edge", self.edge))
        object.__setattr__(self, "gravity", _nonnegative("ObjectParams.gravity", self.gravity))
        inertia = _spd_matrix("ObjectParams.inertia", self.inertia, 3)
        r = np.array(self.r, dtype=np.float64)
        if r.ndim != 2 or r.shape[1] != 3 or r.shape[0] < 1:
            raise ValueError(f"ObjectParams.r has shape {r.shape}, expected (N, 3)")
        r = _array("ObjectParams.r", r, r.shape)
        R_ci = _array("ObjectParams.R_ci", self.R_ci, (r.shape[0], 3, 3))
        for i, R in enumerate(R_ci):
            _rot(f"ObjectParams.R_ci[{i}]", R, tol=1e-9)
        object.__setattr__(self, "inertia", to_tuple(inertia))
        object.__setattr__(self, "r", to_tuple(r))
        object.__setattr__(self, "R_ci", to_tuple(R_ci))

    @property
    def n_contacts(self) -> int:
        """Number of grasp contacts ``N``."""
        return len(self.r)


@dataclass(frozen=True)
class ContactParams:
    """Grasp spring-damper (U-23).

    Attributes
    ----------
    k_pe, k_de : float
        Translational stiffness (N/m) and damping (N s/m); eq. 3.87: 1e4 and 25.
    k_rot, d_rot : float
        Rotational stiffness (N m/rad) and damping (N m s/rad); 50 and 0.5, a
        documented choice (not in the dissertation; it sets the internal torques).
    unilateral_normal : bool
        Apply ``max(0, .)`` to the normal force component (eq. 3.88); default False.
    """

    k_pe: float = 1.0e4
    k_de: float = 25.0
    k_rot: float = 50.0
    d_rot: float = 0.5
    unilateral_normal: bool = False

    def __post_init__(self) -> None:
        for name in ("k_pe", "k_de", "k_rot", "d_rot"):
            value = _nonnegative(f"ContactParams.{name}", getattr(self, name))
            object.__setattr__(self, name, value)
        if not isinstance(self.unilateral_normal, bool):
            raise TypeError(
                "ContactParams.unilateral_normal must be a bool, "
                f"got {type(self.unilateral_normal).__name__}"
            )


# ---------------------------------------------------------------------------
# Grasp geometry and contact
# ---------------------------------------------------------------------------


def _check_object(params: object) -> ObjectParams:
    if not isinstance(params, ObjectParams):
        raise TypeError(f"params must be an ObjectParams, got {type(params).__name__}")
    return params


def grasp_frames(
    p_c: ArrayLike, R_c: ArrayLike, params: ObjectParams
) -> tuple[FloatArray, FloatArray]:
    """World positions ``g_i = p_c + R_c r_i`` (N, 3) and rotations ``R_c R_ci`` (N, 3, 3)."""
    params = _check_object(params)
    p = _array("p_c", p_c, (3,))
    R = _rot("R_c", R_c)
    r = np.array(params.r)
    return p + r @ R.T, np.einsum("ij,njk->nik", R, np.array(params.R_ci))


def contact_wrench(
    p_e: ArrayLike,
    R_e: ArrayLike,
    twist_e: ArrayLike,
    p_c: ArrayLike,
    R_c: ArrayLike,
    twist_c: ArrayLike,
    r: ArrayLike,
    R_ci: ArrayLike,
    params: ContactParams | None = None,
) -> FloatArray:
    """Wrench ``h_f = [f; n]`` (6,) the end effector exerts on the object at the grasp point.

    See the module docstring for the model.  ``twist_e = [pdot_e; w_e]`` (e.g.
    ``J qd``) and ``twist_c = [v_c; w_c]`` are world-frame velocities; ``r`` (3,)
    and ``R_ci`` (3, 3) locate the grasp in the object frame.  The arm feels
    ``-h_f`` (eq. 3.85).  Computed by :func:`contact_kernel`.
    """
    cp = ContactParams() if params is None else params
    C = pack_contact(cp)
    args = (
        _array("p_e", p_e, (3,)),
        _rot("R_e", R_e),
        _array("twist_e", twist_e, (6,)),
        _array("p_c", p_c, (3,)),
        _rot("R_c", R_c),
        _array("twist_c", twist_c, (6,)),
        _array("r", r, (3,)),
        _rot("R_ci", R_ci),
    )
    return contact_kernel(*args, C)[0]


def _check_wrenches(h_f: ArrayLike, count: int) -> FloatArray:
    return _array("h_f", h_f, (count, 6))


def object_dynamics(
    R_c: ArrayLike, twist_c: ArrayLike, h_f: ArrayLike, params: ObjectParams
) -> FloatArray:
    """Object acceleration ``[vdot_c; wdot_c]`` (6,), world frame, under contact wrenches ``h_f``.

    ``h_f`` (N, 6): the wrench of end effector ``i`` on the object at contact
    ``i`` (rows in the order of ``params.r``).  See the module docstring; the
    rates are those :func:`object_step_kernel` integrates.
    """
    obj = pack_object(params)
    R = _rot("R_c", R_c)
    tw = _array("twist_c", twist_c, (6,))
    h = _check_wrenches(h_f, params.n_contacts)
    f_over_m, w_dot = _object_rates(R, tw, h, obj)
    f_over_m[2] -= obj[_OBJ_GRAVITY]
    return np.concatenate([f_over_m, w_dot])


def object_step(
    p_c: ArrayLike,
    R_c: ArrayLike,
    twist_c: ArrayLike,
    h_f: ArrayLike,
    dt: float,
    params: ObjectParams,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """One semi-implicit Euler step of the object: ``(p_c, R_c, twist_c)`` after ``dt``.

    Velocities first, ``twist <- twist + dt a``; then ``p_c <- p_c + dt v_c`` and
    ``R_c <- exp([w_c dt]^) R_c`` with the new velocities (:func:`object_step_kernel`,
    the object half of :func:`coupled_step`).
    """
    dt = _positive("dt", dt)
    obj = pack_object(params)
    p = _array("p_c", p_c, (3,))
    R = _rot("R_c", R_c)
    tw = _array("twist_c", twist_c, (6,))
    h = _check_wrenches(h_f, params.n_contacts)
    return object_step_kernel(p, R, tw, h, dt, obj)


def payload_wrench_bounds(payload: float = 5.0, lever_arm: float = 0.1) -> FloatArray:
    """Per-arm wrench bound ``[F, F, F, T, T, T]`` from a payload rating (D-04).

    ``F = payload g`` per force axis (N) and ``T = payload g lever_arm`` per torque
    axis (N m), ``g = 9.81``: the wrench the rated payload's weight exerts when its
    centre of mass sits ``lever_arm`` (m) from the flange.  ``payload`` in kg.
    """
    f = _positive("payload", payload) * _G0
    arm = _positive("lever_arm", lever_arm)
    return np.array([f, f, f, f * arm, f * arm, f * arm])


# ---------------------------------------------------------------------------
# Compiled kernels
# ---------------------------------------------------------------------------

# Object layout of :func:`pack_object`:
_OBJ_MASS = 0  # M_o (kg)
_OBJ_GRAVITY = 1  # g (m/s^2)
_OBJ_INERTIA = 2  # I_o, object frame, row-major (9)
_OBJ_HEAD = 11
# then per contact i, from _OBJ_HEAD + _OBJ_CONTACT i:
_CON_R = 0  # r_i (3)
_CON_R_CI = 3  # R_ci, row-major (9)
_OBJ_CONTACT = 12
# Contact layout of :func:`pack_contact`:
_K_PE = 0
_K_DE = 1
_K_ROT = 2
_D_ROT = 3
_UNILATERAL = 4  # 1.0 for the unilateral normal, else 0.0
_CONTACT_SIZE = 5


def pack_object(params: ObjectParams) -> FloatArray:
    """Flatten ``params`` for the kernels: ``[M_o, g, I_o (9), r_i (3), R_ci (9), ...]``."""
    params = _check_object(params)
    out = np.empty(_OBJ_HEAD + _OBJ_CONTACT * params.n_contacts)
    out[_OBJ_MASS] = params.mass
    out[_OBJ_GRAVITY] = params.gravity
    out[_OBJ_INERTIA : _OBJ_INERTIA + 9] = np.array(params.inertia).ravel()
    for i in range(params.n_contacts):
        k = _OBJ_HEAD + _OBJ_CONTACT * i
        out[k + _CON_R : k + _CON_R + 3] = params.r[i]
        out[k + _CON_R_CI : k + _CON_R_CI + 9] = np.array(params.R_ci[i]).ravel()
    return out


def pack_contact(params: ContactParams) -> FloatArray:
    """Flatten ``params`` for the kernels: ``[k_pe, k_de, k_rot, d_rot, unilateral (0/1)]``."""
    if not isinstance(params, ContactParams):
        raise TypeError(f"params must be a ContactParams, got {type(params).__name__}")
    out = np.empty(_CONTACT_SIZE)
    out[_K_PE] = params.k_pe
    out[_K_DE] = params.k_de
    out[_K_ROT] = params.k_rot
    out[_D_ROT] = params.d_rot
    out[_UNILATERAL] = float(params.unilateral_normal)
    return out


@njit_cached
def grasp_geometry(obj: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Compiled: contact ``k``'s stick ``r_k`` (3,) and grasp rotation ``R_ck`` (3, 3), copies."""
    base = _OBJ_HEAD + _OBJ_CONTACT * k
    r = obj[base + _CON_R : base + _CON_R + 3].copy()
    R_ci = obj[base + _CON_R_CI : base + _CON_R_CI + 9].copy().reshape(3, 3)
    return r, R_ci


@njit_cached
def contact_kernel(
    p_e: np.ndarray,
    R_e: np.ndarray,
    twist_e: np.ndarray,
    p_c: np.ndarray,
    R_c: np.ndarray,
    twist_c: np.ndarray,
    r: np.ndarray,
    R_ci: np.ndarray,
    C: np.ndarray,
) -> tuple[np.ndarray, bool]:
    """Compiled :func:`contact_wrench`; ``C`` is :func:`pack_contact`.  Also returns
    whether the unilateral clamp removed the normal force (then its damping is off too)."""
    rw = R_c @ r
    w_c = twist_c[3:]
    h = np.empty(6)
    g_dot = twist_c[:3] + np.cross(w_c, rw)
    f = C[_K_PE] * (p_e - p_c - rw) + C[_K_DE] * (twist_e[:3] - g_dot)
    R_g = R_c @ R_ci
    n = C[_K_ROT] * so3_log_kernel(R_e @ R_g.T) + C[_D_ROT] * (twist_e[3:] - w_c)
    clamped = False
    if C[_UNILATERAL] != 0.0:
        normal = R_g[:, 2].copy()
        f_n = f @ normal
        if f_n < 0.0:  # eq. 3.88: the grasp can push but not pull along its normal
            f = f - f_n * normal
            clamped = True
    h[:3] = f
    h[3:] = n
    return h, clamped


@njit_cached
def _object_rates(
    R_c: np.ndarray, twist_c: np.ndarray, h_f: np.ndarray, obj: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Contact force over mass ``sum f / M_o`` (3,) and ``wdot_c`` (3,), world frame.

    ``I_w wdot = sum (n_i + (R_c r_i) x f_i) - w x I_w w``; gravity is not in
    the first output (the step subtracts it separately).
    """
    force = np.zeros(3)
    moment = np.zeros(3)
    for k in range(h_f.shape[0]):
        base = _OBJ_HEAD + _OBJ_CONTACT * k
        rw = R_c @ obj[base + _CON_R : base + _CON_R + 3].copy()
        fk = h_f[k, :3].copy()
        force += fk
        moment += h_f[k, 3:] + np.cross(rw, fk)
    I_w = R_c @ obj[_OBJ_INERTIA : _OBJ_INERTIA + 9].copy().reshape(3, 3) @ R_c.T
    w = twist_c[3:].copy()
    # Cholesky (I_w is SPD): a non-finite state propagates instead of raising LinAlgError
    w_dot = cholesky_solve(I_w, moment - np.cross(w, I_w @ w))
    return force / obj[_OBJ_MASS], w_dot


@njit_cached
def object_step_kernel(
    p_c: np.ndarray,
    R_c: np.ndarray,
    twist_c: np.ndarray,
    h_f: np.ndarray,
    dt: float,
    obj: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Compiled :func:`object_step` (``obj``: :func:`pack_object`): the new ``(p_c, R_c, tw_c)``."""
    f_over_m, w_dot = _object_rates(R_c, twist_c, h_f, obj)
    tw_new = np.empty(6)
    tw_new[:3] = twist_c[:3] + dt * f_over_m
    tw_new[2] -= dt * obj[_OBJ_GRAVITY]
    tw_new[3:] = twist_c[3:] + dt * w_dot
    p_new = p_c + dt * tw_new[:3]
    R_new = so3_exp_kernel(dt * tw_new[3:]) @ R_c
    return p_new, R_new, tw_new


@njit_cached
def coupled_step(
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
    p_c: np.ndarray,
    R_c: np.ndarray,
    twist_c: np.ndarray,
    dt: float,
    arms: np.ndarray,
    obj: np.ndarray,
    contact: np.ndarray,
    implicit_damping: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Compiled semi-implicit Euler step of N arms holding the object, torques held over ``dt``.

    Inputs: ``q``, ``qd``, ``tau`` (N, 6); object ``p_c`` (3,), ``R_c`` (3, 3),
    ``twist_c`` (6,); ``arms`` (N, ur5.PACKED_SIZE) rows of :func:`ur5.pack`;
    ``obj`` = :func:`pack_object`; ``contact`` = :func:`pack_contact`.  Returns
    the new ``(q, qd, p_c, R_c, twist_c)`` and the contact wrenches ``h_f``
    (N, 6) at the start of the step (what a wrist force sensor reads).

    The grasp dampers are stiff for the light wrist (``d_rot / M_66 ~ 3800 1/s``
    against ``1/dt = 1000``), so the arm velocity update treats them implicitly:
    ``(M + dt J^T D J) (qd' - qd) = dt (tau - h - J^T h_f)``, with
    ``D = blkdiag(k_de I, d_rot I)`` (normal row dropped while a unilateral
    contact is clamped).  This is linearly-implicit Euler in the damping,
    first-order accurate like the rest of the step; the object, 60x heavier
    than the wrist, is explicit.  ``implicit_damping=False`` gives plain
    semi-implicit Euler (unstable at ``dt = 1 ms`` with the default dampers).
    """
    n_arms = q.shape[0]
    q_new = np.empty_like(q)
    qd_new = np.empty_like(qd)
    h_f = np.empty((n_arms, 6))
    k_de = contact[_K_DE]
    d_rot = contact[_D_ROT]
    for k in range(n_arms):
        p_e, R_e, J, M, h = arm_terms(q[k], qd[k], arms[k])
        r, R_ci = grasp_geometry(obj, k)
        hk, clamped = contact_kernel(p_e, R_e, J @ qd[k], p_c, R_c, twist_c, r, R_ci, contact)
        h_f[k] = hk
        # D J: damping of the contact with respect to the arm's joint speeds.
        DJ = np.empty((6, 6))
        DJ[:3] = k_de * J[:3]
        DJ[3:] = d_rot * J[3:]
        if clamped:
            normal = (R_c @ R_ci)[:, 2].copy()
            DJ[:3] -= np.outer(normal, normal @ DJ[:3])
        A = M + dt * (J.T @ DJ) if implicit_damping else M
        dqd = cholesky_solve(A, dt * (tau[k] - h - J.T @ hk))
        qd_new[k] = qd[k] + dqd
        q_new[k] = q[k] + dt * qd_new[k]

    p_new, R_new, tw_new = object_step_kernel(p_c, R_c, twist_c, h_f, dt, obj)
    return q_new, qd_new, p_new, R_new, tw_new, h_f
