"""UR5 arm and grasped-object physics (§3.4; I-41, U-20..U-23).

Every check compares against an answer obtained another way: Universal Robots'
published zero pose, finite differences of the kinematics, energy, a second
Newton-Euler implementation (``ur5_reference``: standard-DH link-frame
recursion in numpy, against the package's compiled world-frame kernels),
scipy's rotations, direct force summation.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
import rigid_body_reference as rb
import ur5_reference as ref
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from allocenvs.core import spatial
from allocenvs.plants import grasped_object as go
from allocenvs.plants import ur5

G0 = 9.81
RNG_SEEDS = [0, 1, 2]

# U-22: the initial grasp configuration (IK, elbow-up).
Q1_0 = np.array([-2.937187, -1.901989, 1.686201, 0.215788, 1.775202, -1.570796])
Q2_0 = np.array([-1.042769, -1.901989, 1.686201, 0.215788, 0.528027, 1.570796])
P_C0 = np.array([0.0, 0.1566, 0.4804])

DEFAULT = ur5.UR5Params()
# A base that is translated and tilted, so that world-frame code paths that
# silently assume an identity base would fail.
TILTED = ur5.UR5Params(
    base_position=(0.4, -0.2, 0.3),
    base_rotation=tuple(map(tuple, Rotation.from_rotvec([0.3, -0.5, 0.2]).as_matrix())),
)
PARAMS = pytest.mark.parametrize("params", [DEFAULT, TILTED], ids=["identity_base", "tilted_base"])


def _state(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-math.pi, math.pi, 6), rng.uniform(-1.5, 1.5, 6), rng.uniform(-3, 3, 6)


def _potential(q: np.ndarray, params: ur5.UR5Params) -> float:
    """Sum of m_i g z_ci from the DH frames of the reference, independently of Newton-Euler."""
    return ref.potential_energy(q, params)


def _kinetic_from_com(q: np.ndarray, qd: np.ndarray, params: ur5.UR5Params) -> float:
    """Sum of 1/2 m v_c^2 + 1/2 w^T I_w w, velocities by central differences of the FK."""
    eps = 1e-6
    Tp = ref.link_transforms(q + eps * qd, params)
    Tm = ref.link_transforms(q - eps * qd, params)
    T = ref.link_transforms(q, params)
    cp = ref.com_positions(q + eps * qd, params)
    cm = ref.com_positions(q - eps * qd, params)
    ke = 0.0
    for i in range(6):
        v = (cp[i] - cm[i]) / (2 * eps)
        Rp, Rm, R = Tp[i + 1, :3, :3], Tm[i + 1, :3, :3], T[i + 1, :3, :3]
        w = Rotation.from_matrix(Rp @ Rm.T).as_rotvec() / (2 * eps)
        ixx, iyy, izz, ixy, ixz, iyz = params.inertia[i]
        I_body = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        ke += 0.5 * params.mass[i] * v @ v + 0.5 * w @ (R @ I_body @ R.T) @ w
    return ke


# ---------------------------------------------------------------------------
# Kinematics (Table 4.18, I-41)
# ---------------------------------------------------------------------------


def test_zero_pose_is_universal_robots_published_pose() -> None:
    """Standard DH at q = 0 gives UR's published (-0.81725, -0.19145, -0.005491) m (I-41)."""
    p, R = ur5.forward_kinematics(np.zeros(6), DEFAULT)
    np.testing.assert_allclose(p, [-0.81725, -0.19145, -0.005491], atol=1e-5)
    # Flange orientation at zero: x_6 = -x_0, y_6 = z_0, z_6 = y_0... by hand from the table:
    # alpha = (pi/2, 0, 0, pi/2, -pi/2, 0) gives R = Rx(pi/2) Rx(pi/2) Rx(-pi/2) = Rx(pi/2).
    np.testing.assert_allclose(R, Rotation.from_rotvec([math.pi / 2, 0, 0]).as_matrix(), atol=1e-12)


def test_base_pose_moves_the_flange_rigidly() -> None:
    q = _state(3)[0]
    p0, R0 = ur5.forward_kinematics(q, DEFAULT)
    p, R = ur5.forward_kinematics(q, TILTED)
    Rb = np.array(TILTED.base_rotation)
    np.testing.assert_allclose(p, Rb @ p0 + np.array(TILTED.base_position), atol=1e-12)
    np.testing.assert_allclose(R, Rb @ R0, atol=1e-12)


@PARAMS
@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_jacobian_is_derivative_of_forward_kinematics(params: ur5.UR5Params, seed: int) -> None:
    q = _state(seed)[0]
    J = ur5.jacobian(q, params)
    eps = 1e-6
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = eps
        pp, Rp = ur5.forward_kinematics(q + dq, params)
        pm, Rm = ur5.forward_kinematics(q - dq, params)
        np.testing.assert_allclose(J[:3, j], (pp - pm) / (2 * eps), atol=1e-8)
        w = Rotation.from_matrix(Rp @ Rm.T).as_rotvec() / (2 * eps)
        np.testing.assert_allclose(J[3:, j], w, atol=1e-8)


@PARAMS
@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_jacobian_dot_qdot_is_flange_acceleration(params: ur5.UR5Params, seed: int) -> None:
    """Along q(t) = q + t qd (qdd = 0): d/dt [v; w] = Jdot qd; and the finite difference of U-26."""
    q, qd, _ = _state(seed)
    jdqd = ur5.jacobian_dot_qdot(q, qd, params)
    eps = 1e-4
    pp = ur5.forward_kinematics(q + eps * qd, params)[0]
    p0 = ur5.forward_kinematics(q, params)[0]
    pm = ur5.forward_kinematics(q - eps * qd, params)[0]
    np.testing.assert_allclose(jdqd[:3], (pp - 2 * p0 + pm) / eps**2, atol=1e-5)
    wp = ur5.jacobian(q + eps * qd, params)[3:] @ qd
    wm = ur5.jacobian(q - eps * qd, params)[3:] @ qd
    np.testing.assert_allclose(jdqd[3:], (wp - wm) / (2 * eps), atol=1e-6)
    fd = ur5.jacobian_dot_qdot(q, qd, params, method="finite_difference")
    np.testing.assert_allclose(jdqd, fd, atol=1e-4)


# ---------------------------------------------------------------------------
# Dynamics (U-20)
# ---------------------------------------------------------------------------


@PARAMS
@pytest.mark.parametrize("seed", range(6))
def test_mass_matrix_symmetric_positive_definite(params: ur5.UR5Params, seed: int) -> None:
    M = ur5.mass_matrix(_state(seed)[0], params)
    np.testing.assert_array_equal(M, M.T)
    assert np.linalg.eigvalsh(M)[0] > 5e-5  # min eigenvalue ~ 1e-4 (wrist 3)


@PARAMS
@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_kinetic_energy_equals_sum_over_links(params: ur5.UR5Params, seed: int) -> None:
    q, qd, _ = _state(seed)
    ke = 0.5 * qd @ ur5.mass_matrix(q, params) @ qd
    assert ke == pytest.approx(_kinetic_from_com(q, qd, params), rel=1e-7)


@PARAMS
@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_gravity_vector_is_gradient_of_potential(params: ur5.UR5Params, seed: int) -> None:
    q = _state(seed)[0]
    eps = 1e-6
    grad = np.array(
        [
            (_potential(q + eps * e, params) - _potential(q - eps * e, params)) / (2 * eps)
            for e in np.eye(6)
        ]
    )
    np.testing.assert_allclose(ur5.gravity_vector(q, params), grad, atol=1e-7)


@PARAMS
@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_mass_matrix_equals_rne_of_unit_accelerations(params: ur5.UR5Params, seed: int) -> None:
    q = _state(seed)[0]
    cols = [ur5.rne(q, np.zeros(6), e, params, gravity=False) for e in np.eye(6)]
    np.testing.assert_allclose(ur5.mass_matrix(q, params), np.column_stack(cols), atol=1e-12)


@PARAMS
@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_rne_tip_wrench_is_jacobian_transpose(params: ur5.UR5Params, seed: int) -> None:
    q = _state(seed)[0]
    h_f = np.random.default_rng(seed).normal(size=6) * [10, 10, 10, 1, 1, 1]
    tau = ur5.rne(q, np.zeros(6), np.zeros(6), params, gravity=False, h_f=h_f)
    np.testing.assert_allclose(tau, ur5.jacobian(q, params).T @ h_f, atol=1e-12)


@PARAMS
@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_power_balance(params: ur5.UR5Params, seed: int) -> None:
    """d(KE + PE)/dt = qd^T tau - (J qd)^T h_f along the motion from forward_dynamics."""
    q, qd, _ = _state(seed)
    rng = np.random.default_rng(seed + 10)
    tau = rng.normal(size=6) * 5
    h_f = rng.normal(size=6) * [10, 10, 10, 1, 1, 1]
    qdd = ur5.forward_dynamics(q, qd, tau, params, h_f=h_f)

    def energy(qq: np.ndarray, vv: np.ndarray) -> float:
        return 0.5 * vv @ ur5.mass_matrix(qq, params) @ vv + _potential(qq, params)

    eps = 1e-6
    de_dt = (energy(q + eps * qd, qd + eps * qdd) - energy(q - eps * qd, qd - eps * qdd)) / (
        2 * eps
    )
    power = qd @ tau - (ur5.jacobian(q, params) @ qd) @ h_f
    assert de_dt == pytest.approx(power, abs=1e-6 * (1 + abs(power)))
    # and forward dynamics inverts Newton-Euler
    np.testing.assert_allclose(ur5.rne(q, qd, qdd, params, h_f=h_f), tau, atol=1e-10)


@PARAMS
def test_free_motion_conserves_energy(params: ur5.UR5Params) -> None:
    """tau = 0, gravity on, RK4 at 0.2 ms for 1 s: total energy drifts by < 1e-7 J."""
    arm = ur5.pack(params)

    def f(x: np.ndarray) -> np.ndarray:
        q, qd = x[:6], x[6:]
        _, _, J, M, h = ur5.arm_terms(q, qd, arm)
        return np.concatenate([qd, ur5.arm_qdd(M, h, J, np.zeros(6), np.zeros(6))])

    def energy(x: np.ndarray) -> float:
        return 0.5 * x[6:] @ ur5.mass_matrix(x[:6], params) @ x[6:] + _potential(x[:6], params)

    x = np.concatenate([Q1_0, 0.5 * np.ones(6)])
    e0 = energy(x)
    dt = 2e-4
    for _ in range(5000):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    moved = np.abs(x[:6] - Q1_0).max()
    assert moved > 0.5  # the arm really fell and swung
    assert abs(energy(x) - e0) < 1e-7  # RK4 truncation; measured 6e-11 and 2e-8 J


# ---------------------------------------------------------------------------
# The compiled kernels agree with the independent DH reference (ur5_reference)
# ---------------------------------------------------------------------------


@PARAMS
@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_compiled_arm_terms_agree(params: ur5.UR5Params, seed: int) -> None:
    q, qd, _ = _state(seed)
    arm = ur5.pack(params)
    p, R, J, M, h = ur5.arm_terms(q, qd, arm)
    p_ref, R_ref = ref.forward_kinematics(q, params)
    np.testing.assert_allclose(p, p_ref, atol=1e-13)
    np.testing.assert_allclose(R, R_ref, atol=1e-13)
    np.testing.assert_allclose(J, ref.jacobian(q, params), atol=1e-13)
    np.testing.assert_allclose(M, ref.mass_matrix(q, params), atol=1e-12)
    np.testing.assert_allclose(h, ref.rne(q, qd, np.zeros(6), params), atol=1e-11)
    p2, R2, J2, jdqd = ur5.arm_kinematics(q, qd, arm)
    np.testing.assert_array_equal(p2, p)
    np.testing.assert_array_equal(R2, R)
    np.testing.assert_array_equal(J2, J)
    np.testing.assert_allclose(jdqd, ref.jacobian_dot_qdot(q, qd, params), atol=1e-12)
    tau = np.random.default_rng(seed).normal(size=6)
    h_f = np.random.default_rng(seed + 1).normal(size=6)
    np.testing.assert_allclose(
        ur5.arm_qdd(M, h, J, tau, h_f),
        ref.forward_dynamics(q, qd, tau, params, h_f),
        rtol=1e-9,
        atol=1e-9,
    )


@PARAMS
@pytest.mark.parametrize("seed", range(5))
def test_kernel_newton_euler_matches_dh_reference(params: ur5.UR5Params, seed: int) -> None:
    """The world-frame kernel behind rne/mass_matrix/... against the link-frame DH recursion."""
    q, qd, qdd = _state(seed)
    h_f = np.random.default_rng(seed + 20).normal(size=6) * [10, 10, 10, 1, 1, 1]
    for gravity in (True, False):
        np.testing.assert_allclose(
            ur5.rne(q, qd, qdd, params, gravity=gravity, h_f=h_f),
            ref.rne(q, qd, qdd, params, gravity=gravity, h_f=h_f),
            atol=1e-11,
        )
    np.testing.assert_allclose(ur5.mass_matrix(q, params), ref.mass_matrix(q, params), atol=1e-12)
    np.testing.assert_allclose(
        ur5.link_transforms(q, params), ref.link_transforms(q, params), atol=1e-13
    )
    np.testing.assert_allclose(
        ur5.com_positions(q, params), ref.com_positions(q, params), atol=1e-13
    )
    np.testing.assert_allclose(ur5.jacobian(q, params), ref.jacobian(q, params), atol=1e-13)
    np.testing.assert_allclose(
        ur5.jacobian_dot_qdot(q, qd, params), ref.jacobian_dot_qdot(q, qd, params), atol=1e-12
    )
    np.testing.assert_allclose(
        ur5.forward_dynamics(q, qd, qdd, params, h_f=h_f),
        ref.forward_dynamics(q, qd, qdd, params, h_f),
        rtol=1e-9,
        atol=1e-9,
    )


def _christoffel(q: np.ndarray, qd: np.ndarray, params: ur5.UR5Params) -> np.ndarray:
    """C(q, qd) by the Christoffel symbols of the kernel's M (central differences)."""
    eps = 1e-6
    dM = np.empty((6, 6, 6))  # dM[k] = dM / dq_k
    for k in range(6):
        e = np.zeros(6)
        e[k] = eps
        dM[k] = (ur5.mass_matrix(q + e, params) - ur5.mass_matrix(q - e, params)) / (2 * eps)
    # C_ij = sum_k 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) qd_k
    return 0.5 * (
        np.einsum("kij,k->ij", dM, qd)
        + np.einsum("jik,k->ij", dM, qd)
        - np.einsum("ijk,k->ij", dM, qd)
    )


@PARAMS
@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_passivity_mdot_minus_2c_is_skew(params: ur5.UR5Params, seed: int) -> None:
    """qd^T (Mdot - 2C) qd = 0 with the kernel's C qd; Mdot - 2C skew for the Christoffel C."""
    q, qd, _ = _state(seed)
    eps = 1e-6
    Mdot = (ur5.mass_matrix(q + eps * qd, params) - ur5.mass_matrix(q - eps * qd, params)) / (
        2 * eps
    )
    c_qd = ur5.coriolis_vector(q, qd, params)
    scale = abs(qd @ Mdot @ qd) + 1.0
    assert abs(qd @ Mdot @ qd - 2.0 * qd @ c_qd) < 1e-7 * scale
    C = _christoffel(q, qd, params)
    np.testing.assert_allclose(C @ qd, c_qd, atol=1e-7)  # the kernel's Coriolis, another way
    S = Mdot - 2.0 * C
    np.testing.assert_allclose(S, -S.T, atol=1e-7)


@PARAMS
def test_energy_conserved_along_solve_ivp_trajectory(params: ur5.UR5Params) -> None:
    """tau = 0, no friction: 0.5 qd^T M qd + sum m g z_c is constant along the kernel's qdd."""
    arm = ur5.pack(params)
    zero = np.zeros(6)

    def rhs(_t: float, x: np.ndarray) -> np.ndarray:
        q, qd = x[:6], x[6:]
        _, _, J, M, h = ur5.arm_terms(q, qd, arm)
        return np.concatenate([qd, ur5.arm_qdd(M, h, J, zero, zero)])

    def energy(x: np.ndarray) -> float:
        q, qd = x[:6], x[6:]
        return 0.5 * qd @ ref.mass_matrix(q, params) @ qd + ref.potential_energy(q, params)

    x0 = np.concatenate([Q1_0, 0.5 * np.ones(6)])
    sol = solve_ivp(
        rhs, (0.0, 1.0), x0, method="DOP853", rtol=1e-10, atol=1e-10, dense_output=False
    )
    assert sol.success
    assert np.abs(sol.y[:6, -1] - Q1_0).max() > 0.5  # it fell and swung
    e = np.array([energy(x) for x in sol.y.T])
    # measured 5e-10 and 8e-9 J (identity, tilted base) while the kinetic energy swings 16, 89 J
    assert np.abs(e - e[0]).max() < 1e-7


@PARAMS
@pytest.mark.parametrize("seed", range(5))
def test_inverse_kinematics_inverts_forward_kinematics(params: ur5.UR5Params, seed: int) -> None:
    rng = np.random.default_rng(seed + 30)
    q = rng.uniform(-math.pi, math.pi, 6)
    p, R = ref.forward_kinematics(q, params)
    q_ik = ur5.inverse_kinematics(p, R, params, q + rng.normal(scale=0.05, size=6))
    p_ik, R_ik = ref.forward_kinematics(q_ik, params)
    np.testing.assert_allclose(p_ik, p, atol=1e-12)
    np.testing.assert_allclose(R_ik, R, atol=1e-12)
    with pytest.raises(ValueError, match="no joint angles"):
        ur5.inverse_kinematics(
            p + np.array([3.0, 0.0, 0.0]), R, params, q
        )  # 3 m further: out of reach


# ---------------------------------------------------------------------------
# SO(3) helpers
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "w",
    [
        [0.0, 0.0, 0.0],
        [1e-10, -2e-10, 3e-11],
        [0.3, -0.2, 0.9],
        [0.0, 0.0, math.pi - 1e-9],
        [2.0, -1.0, 0.5],
        list(math.pi * np.array([1.0, 2.0, -2.0]) / 3.0),
    ],
)
def test_so3_exp_log_against_scipy(w: list[float]) -> None:
    R = spatial.so3_exp(w)
    np.testing.assert_allclose(R, Rotation.from_rotvec(w).as_matrix(), atol=1e-12)
    back = spatial.so3_log(R)
    np.testing.assert_allclose(spatial.so3_exp(back), R, atol=1e-12)
    assert np.linalg.norm(back) <= math.pi + 1e-12
    if np.linalg.norm(w) < math.pi - 1e-6:
        np.testing.assert_allclose(back, w, atol=1e-9)


def test_skew_is_cross_product() -> None:
    a, b = np.array([0.3, -1.2, 2.0]), np.array([-0.7, 0.4, 1.1])
    np.testing.assert_allclose(spatial.skew(a) @ b, np.cross(a, b), atol=1e-15)


# ---------------------------------------------------------------------------
# Object, contact, grasp matrix (Table 4.19, U-23, eq. 4.15)
# ---------------------------------------------------------------------------

OBJ = go.ObjectParams()
CONTACT = go.ContactParams()


def _object_pose(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return (
        rng.normal(size=3),
        Rotation.from_rotvec(rng.normal(size=3)).as_matrix(),
        rng.normal(size=6),
    )


def test_object_free_fall() -> None:
    """Zero contact wrenches: semi-implicit Euler of p'' = -g e3 from rest, and constant spin."""
    p0, R0 = np.array([0.0, 0.1, 0.5]), Rotation.from_rotvec([0.1, 0.2, 0.3]).as_matrix()
    v0 = np.array([0.2, -0.1, 1.0])
    w0 = np.array([0.0, 0.4, -0.3])
    acc = go.object_dynamics(R0, np.concatenate([v0, w0]), np.zeros((2, 6)), OBJ)
    np.testing.assert_allclose(acc, [0, 0, -G0, 0, 0, 0], atol=1e-15)
    p, R, tw = p0, R0, np.concatenate([v0, w0])
    dt, n = 1e-3, 500
    for _ in range(n):
        p, R, tw = go.object_step(p, R, tw, np.zeros((2, 6)), dt, OBJ)
    t = n * dt
    # semi-implicit Euler: p_n = p0 + v0 t - g dt^2 n (n + 1) / 2 exactly
    np.testing.assert_allclose(
        p, p0 + v0 * t - np.array([0, 0, G0 * dt**2 * n * (n + 1) / 2]), atol=1e-12
    )
    np.testing.assert_allclose(p, p0 + v0 * t - np.array([0, 0, 0.5 * G0 * t**2]), atol=G0 * dt * t)
    np.testing.assert_allclose(R, Rotation.from_rotvec(w0 * t).as_matrix() @ R0, atol=1e-12)


@pytest.mark.parametrize("seed", RNG_SEEDS)
@pytest.mark.parametrize("unilateral", [False, True])
def test_contact_wrench_zero_at_matched_grasp(seed: int, unilateral: bool) -> None:
    p_c, R_c, tw_c = _object_pose(seed)
    g, R_g = go.grasp_frames(p_c, R_c, OBJ)
    params = go.ContactParams(unilateral_normal=unilateral)
    for i in range(2):
        rw = R_c @ np.array(OBJ.r[i])
        tw_e = np.concatenate([tw_c[:3] + np.cross(tw_c[3:], rw), tw_c[3:]])
        h = go.contact_wrench(g[i], R_g[i], tw_e, p_c, R_c, tw_c, OBJ.r[i], OBJ.R_ci[i], params)
        np.testing.assert_allclose(h, 0.0, atol=1e-12)


def test_contact_spring_and_damper_signs() -> None:
    """The spring pulls the object towards the end effector; the damper resists relative speed."""
    p_c, R_c, still = np.zeros(3), np.eye(3), np.zeros(6)
    g, R_g = go.grasp_frames(p_c, R_c, OBJ)
    # EE 1 is 2 mm above its grasp point: the object is pulled up with k_pe * 2 mm.
    h = go.contact_wrench(
        g[0] + [0, 0, 2e-3], R_g[0], still, p_c, R_c, still, OBJ.r[0], OBJ.R_ci[0]
    )
    np.testing.assert_allclose(h, [0, 0, 20.0, 0, 0, 0], atol=1e-12)
    # EE 2 turned by 0.01 rad about world z: torque +k_rot * 0.01 about z.
    R_e = Rotation.from_rotvec([0, 0, 0.01]).as_matrix() @ R_g[1]
    h = go.contact_wrench(g[1], R_e, still, p_c, R_c, still, OBJ.r[1], OBJ.R_ci[1])
    np.testing.assert_allclose(h, [0, 0, 0, 0, 0, 0.5], atol=1e-12)
    # EE 1 moving at 0.1 m/s along y, turning at 1 rad/s about x.
    tw_e = np.array([0, 0.1, 0, 1.0, 0, 0])
    h = go.contact_wrench(g[0], R_g[0], tw_e, p_c, R_c, still, OBJ.r[0], OBJ.R_ci[0])
    np.testing.assert_allclose(h, [0, 2.5, 0, 0.5, 0, 0], atol=1e-12)


def test_unilateral_contact_cannot_pull() -> None:
    p_c, R_c, still = np.zeros(3), np.eye(3), np.zeros(6)
    g, R_g = go.grasp_frames(p_c, R_c, OBJ)
    np.testing.assert_allclose(R_g[:, :, 2], [[1, 0, 0], [-1, 0, 0]], atol=1e-15)  # normals
    uni = go.ContactParams(unilateral_normal=True)
    # EE 1 backs off 1 mm (-x) and lifts 1 mm: normal pull removed, shear kept.
    h = go.contact_wrench(
        g[0] + [-1e-3, 0, 1e-3], R_g[0], still, p_c, R_c, still, OBJ.r[0], OBJ.R_ci[0], uni
    )
    np.testing.assert_allclose(h, [0, 0, 10.0, 0, 0, 0], atol=1e-12)
    # Pressing in 1 mm: identical to the bilateral model.
    args = (g[0] + [1e-3, 0, 1e-3], R_g[0], still, p_c, R_c, still, OBJ.r[0], OBJ.R_ci[0])
    np.testing.assert_allclose(go.contact_wrench(*args, uni), go.contact_wrench(*args), atol=0)
    np.testing.assert_allclose(go.contact_wrench(*args), [10.0, 0, 10.0, 0, 0, 0], atol=1e-12)


@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_grasp_matrix_sums_contact_wrenches(seed: int) -> None:
    _, R_c, _ = _object_pose(seed)
    h = np.random.default_rng(seed).normal(size=(2, 6))
    G = spatial.grasp_matrix(OBJ.r, R_c)
    force = h[:, :3].sum(axis=0)
    moment = sum(h[i, 3:] + np.cross(R_c @ np.array(OBJ.r[i]), h[i, :3]) for i in range(2))
    np.testing.assert_allclose(G @ h.ravel(), np.concatenate([force, moment]), atol=1e-14)
    assert np.linalg.matrix_rank(G) == 6
    from allocenvs.allocation.sla import grasp_matrix as sla_grasp_matrix

    np.testing.assert_allclose(G, sla_grasp_matrix(OBJ.r, R_c), atol=0)


def test_object_angular_response() -> None:
    """One contact pushing along y at r_1 = (-0.1, 0, 0) plus a torque: I wdot = n + r x f."""
    h = np.zeros((2, 6))
    h[0] = [0, 3.0, 0, 0.1, 0, 0]
    acc = go.object_dynamics(np.eye(3), np.zeros(6), h, OBJ)
    np.testing.assert_allclose(acc, [0, 3 / 7, -G0, 0.1 / 0.03, 0, -0.3 / 0.03], atol=1e-12)


# ---------------------------------------------------------------------------
# The compiled coupled step
# ---------------------------------------------------------------------------

ARM1 = ur5.UR5Params(base_position=(-0.4, 0.0, 0.0))
ARM2 = ur5.UR5Params(base_position=(0.4, 0.0, 0.0))
ARMS = np.stack([ur5.pack(ARM1), ur5.pack(ARM2)])


def test_initial_configuration_grasps_the_object() -> None:
    """U-22: the initial joint angles put both flanges on their grasp frames."""
    g, R_g = go.grasp_frames(P_C0, np.eye(3), OBJ)
    for i, (q, arm) in enumerate([(Q1_0, ARM1), (Q2_0, ARM2)]):
        p, R = ur5.forward_kinematics(q, arm)
        np.testing.assert_allclose(p, g[i], atol=1e-6)
        np.testing.assert_allclose(R, R_g[i], atol=1e-6)


@pytest.mark.parametrize("unilateral", [False, True])
def test_coupled_step_explicit_agrees_with_pure_functions(unilateral: bool) -> None:
    rng = np.random.default_rng(7)
    q = np.stack([Q1_0, Q2_0]) + rng.normal(scale=0.01, size=(2, 6))
    qd = rng.normal(scale=0.1, size=(2, 6))
    tau = rng.normal(scale=5.0, size=(2, 6))
    p_c, R_c = (
        P_C0 + np.array([0.0, 0.0, 0.002]),
        Rotation.from_rotvec([0.01, -0.02, 0.0]).as_matrix(),
    )
    tw_c = rng.normal(scale=0.05, size=6)
    cp = go.ContactParams(unilateral_normal=unilateral)
    dt = 1e-3
    out = go.coupled_step(
        q, qd, tau, p_c, R_c, tw_c, dt, ARMS, go.pack_object(OBJ), go.pack_contact(cp), False
    )
    # the independent references: DH arm (ur5_reference), body-frame rigid body and contact
    h_f = np.empty((2, 6))
    gains = (cp.k_pe, cp.k_de, cp.k_rot, cp.d_rot, cp.unilateral_normal)
    for k, arm in enumerate([ARM1, ARM2]):
        p_e, R_e = ref.forward_kinematics(q[k], arm)
        tw_e = ref.jacobian(q[k], arm) @ qd[k]
        r_k, R_ck = np.array(OBJ.r[k]), np.array(OBJ.R_ci[k])
        h_f[k] = rb.contact_wrench(p_e, R_e, tw_e, p_c, R_c, tw_c, r_k, R_ck, *gains)
        qd_new = qd[k] + dt * ref.forward_dynamics(q[k], qd[k], tau[k], arm, h_f[k])
        np.testing.assert_allclose(out[1][k], qd_new, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(out[0][k], q[k] + dt * qd_new, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(out[5], h_f, atol=1e-10)
    acc = rb.acceleration(R_c, tw_c, h_f, OBJ.mass, np.array(OBJ.inertia), np.array(OBJ.r), G0)
    tw = tw_c + dt * acc
    p = p_c + dt * tw[:3]
    R = Rotation.from_rotvec(dt * tw[3:]).as_matrix() @ R_c
    np.testing.assert_allclose(out[2], p, atol=1e-13)
    np.testing.assert_allclose(out[3], R, atol=1e-13)
    np.testing.assert_allclose(out[4], tw, atol=1e-11)


def _hold(implicit: bool, seconds: float, dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray, bool]:
    """Both arms hold their initial joints (CT-PD of eq. 3.109 with contact compensation, U-25)."""
    K_P = np.diag([233, 233, 150, 25, 17, 0.4])
    K_D = np.diag([0.77, 1.55, 1, 0.33, 0.17, 0.06])
    q_ref = np.stack([Q1_0, Q2_0])
    q, qd = q_ref.copy(), np.zeros((2, 6))
    p, R, tw, h_f = P_C0.copy(), np.eye(3), np.zeros(6), np.zeros((2, 6))
    obj, contact = go.pack_object(OBJ), go.pack_contact(CONTACT)
    tau = np.empty((2, 6))
    for _ in range(round(seconds / dt)):
        for k in range(2):
            _, _, J, _, h = ur5.arm_terms(q[k], qd[k], ARMS[k])
            tau[k] = h + K_P @ (q_ref[k] - q[k]) - K_D @ qd[k] + J.T @ h_f[k]
        q, qd, p, R, tw, h_f = go.coupled_step(
            q, qd, tau, p, R, tw, dt, ARMS, obj, contact, implicit
        )
        if not (np.all(np.isfinite(qd)) and np.abs(qd).max() < 1e3):
            return p, h_f, False
    return p, h_f, True


def test_held_object_sags_onto_the_grasp_springs() -> None:
    """U-23: the springs start unstretched; the object settles M g / (2 k_pe) lower."""
    p, h_f, ok = _hold(implicit=True, seconds=3.0)
    assert ok
    sag = OBJ.mass * G0 / (2 * CONTACT.k_pe)  # 3.43 mm; a slow arm mode is still ringing
    np.testing.assert_allclose(p, P_C0 - [0, 0, sag], atol=1e-4)
    np.testing.assert_allclose(h_f[:, 2], 0.5 * OBJ.mass * G0, rtol=1e-2)


def test_implicit_damping_converges_to_the_explicit_step() -> None:
    """At dt = 0.1 ms both updates are stable and agree (the implicit term is O(dt))."""
    p_imp, _, ok_imp = _hold(implicit=True, seconds=0.5, dt=1e-4)
    p_exp, _, ok_exp = _hold(implicit=False, seconds=0.5, dt=1e-4)
    assert ok_imp and ok_exp
    assert abs(p_imp[2] - P_C0[2]) > 1e-3  # it sagged
    np.testing.assert_allclose(p_imp, p_exp, atol=2e-6)


def test_explicit_grasp_damping_is_unstable_at_1ms() -> None:
    """Why coupled_step treats the grasp dampers implicitly (d_rot / M_66 ~ 3800 1/s)."""
    assert not _hold(implicit=False, seconds=0.2)[2]


# ---------------------------------------------------------------------------
# Bad input
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: ur5.forward_kinematics(np.zeros(5), DEFAULT), "q"),
        (lambda: ur5.jacobian([0, 0, 0, np.nan, 0, 0], DEFAULT), "q"),
        (lambda: ur5.jacobian_dot_qdot(np.zeros(6), np.zeros((6, 1)), DEFAULT), "qd"),
        (lambda: ur5.rne(np.zeros(6), np.zeros(6), np.full(6, np.inf), DEFAULT), "qdd"),
        (lambda: ur5.rne(np.zeros(6), np.zeros(6), np.zeros(6), DEFAULT, h_f=np.zeros(3)), "h_f"),
        (lambda: ur5.mass_matrix(np.zeros(7), DEFAULT), "q"),
        (lambda: ur5.forward_dynamics(np.zeros(6), np.zeros(6), np.zeros(2), DEFAULT), "tau"),
        (
            lambda: ur5.forward_dynamics(
                np.zeros(6), np.zeros(6), np.zeros(6), DEFAULT, h_f=[np.nan] * 6
            ),
            "h_f",
        ),
        (
            lambda: ur5.jacobian_dot_qdot(np.zeros(6), np.zeros(6), DEFAULT, method="euler"),
            "method",
        ),
        (lambda: ur5.inverse_kinematics([np.nan, 0, 0], np.eye(3), DEFAULT, np.zeros(6)), "p"),
        (lambda: ur5.inverse_kinematics(np.zeros(3), np.ones((3, 3)), DEFAULT, np.zeros(6)), "R"),
        (lambda: ur5.inverse_kinematics(np.zeros(3), np.eye(3), DEFAULT, np.zeros(5)), "q0"),
        (
            lambda: ur5.inverse_kinematics(np.zeros(3), np.eye(3), DEFAULT, np.zeros(6), tol=0.0),
            "tol",
        ),
        (lambda: ur5.UR5Params(mass=(1.0,) * 5), "mass"),
        (lambda: ur5.UR5Params(base_rotation=((1, 0, 0), (0, 1, 0), (0, 0, 2))), "base_rotation"),
        (lambda: spatial.grasp_matrix(np.zeros((2, 2))), "r"),
        (lambda: spatial.grasp_matrix(OBJ.r, np.zeros((3, 3))), "R_c"),
        (lambda: spatial.so3_log(np.eye(2)), "R"),
        (lambda: spatial.so3_exp([np.nan, 0, 0]), "w"),
        (
            lambda: go.contact_wrench(
                [np.nan, 0, 0],
                np.eye(3),
                np.zeros(6),
                np.zeros(3),
                np.eye(3),
                np.zeros(6),
                OBJ.r[0],
                OBJ.R_ci[0],
            ),
            "p_e",
        ),
        (
            lambda: go.contact_wrench(
                np.zeros(3),
                np.eye(3),
                np.zeros(3),
                np.zeros(3),
                np.eye(3),
                np.zeros(6),
                OBJ.r[0],
                OBJ.R_ci[0],
            ),
            "twist_e",
        ),
        (lambda: go.object_dynamics(np.eye(3), np.zeros(6), np.zeros((3, 6)), OBJ), "h_f"),
        (
            lambda: go.object_step(
                np.zeros(3), np.eye(3), np.zeros(6), np.zeros((2, 6)), -1e-3, OBJ
            ),
            "dt",
        ),
        (lambda: go.ObjectParams(inertia=((1, 0, 0), (0, -1, 0), (0, 0, 1))), "inertia"),
        (lambda: go.ContactParams(k_pe=-1.0), "k_pe"),
    ],
)
def test_bad_input_names_the_argument(call: Callable[[], object], name: str) -> None:
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        call()


def test_wrong_params_type_is_type_error() -> None:
    with pytest.raises(TypeError, match="UR5Params"):
        ur5.forward_kinematics(np.zeros(6), go.ObjectParams())  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="ObjectParams"):
        go.object_dynamics(np.eye(3), np.zeros(6), np.zeros((2, 6)), DEFAULT)  # type: ignore[arg-type]
