"""An independent UR5 model for the tests: standard-DH link-frame recursive Newton-Euler in numpy.

The package computes the arm with compiled world-frame recursions on a packed
parameter array (:mod:`allocenvs.plants.ur5`).  This module is a separate
formulation, read straight from :class:`~allocenvs.plants.ur5.UR5Params`:

* kinematics by products of 4 x 4 DH transforms
  ``Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha)``;
* :func:`rne`: Newton-Euler with every quantity of link ``i`` expressed in its
  own DH frame ``i`` (Corke's RTB ``rne_dh``; Siciliano et al. eq.
  7.107-7.111), gravity as the base acceleration ``+g z_world``;
* :func:`mass_matrix`: the kinetic-energy form ``sum m J_v^T J_v + J_w^T I_w J_w``
  from the centre-of-mass Jacobians (eq. 3.78-3.82);
* :func:`forward_dynamics`: ``M^-1 (tau - rne(q, qd, 0) - J^T h_f)`` by LAPACK.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from allocenvs.plants.ur5 import UR5Params

N = 6


def inertia_matrix(six: Sequence[float]) -> np.ndarray:
    ixx, iyy, izz, ixy, ixz, iyz = six
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=np.float64)


def dh(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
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


def link_transforms(q: np.ndarray, params: UR5Params) -> np.ndarray:
    """World poses of DH frames 0..6, (7, 4, 4)."""
    T = np.empty((N + 1, 4, 4))
    T[0] = np.eye(4)
    T[0, :3, :3] = np.array(params.base_rotation)
    T[0, :3, 3] = params.base_position
    for i in range(N):
        T[i + 1] = T[i] @ dh(
            q[i] + params.theta_offset[i], params.d[i], params.a[i], params.alpha[i]
        )
    return T


def forward_kinematics(q: np.ndarray, params: UR5Params) -> tuple[np.ndarray, np.ndarray]:
    T = link_transforms(q, params)[-1]
    return T[:3, 3].copy(), T[:3, :3].copy()


def com_positions(q: np.ndarray, params: UR5Params) -> np.ndarray:
    T = link_transforms(q, params)
    com = np.array(params.com)
    return np.array([T[i + 1, :3, :3] @ com[i] + T[i + 1, :3, 3] for i in range(N)])


def _jacobian_from(T: np.ndarray, point: np.ndarray, upto: int) -> np.ndarray:
    J = np.zeros((6, N))
    for j in range(upto):
        z = T[j, :3, 2]
        J[:3, j] = np.cross(z, point - T[j, :3, 3])
        J[3:, j] = z
    return J


def jacobian(q: np.ndarray, params: UR5Params) -> np.ndarray:
    T = link_transforms(q, params)
    return _jacobian_from(T, T[-1, :3, 3], N)


def rne(
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    params: UR5Params,
    gravity: bool = True,
    h_f: np.ndarray | None = None,
) -> np.ndarray:
    """``tau = M qdd + C qd + G + J^T h_f``, link-frame recursion; ``h_f`` on the surroundings."""
    tip = np.zeros(6) if h_f is None else np.asarray(h_f, dtype=np.float64)
    z0 = np.array([0.0, 0.0, 1.0])
    R_base = np.array(params.base_rotation)
    Rs = []
    pstar = []
    for i in range(N):
        T = dh(q[i] + params.theta_offset[i], params.d[i], params.a[i], params.alpha[i])
        Rs.append(T[:3, :3])
        sa, ca = math.sin(params.alpha[i]), math.cos(params.alpha[i])
        pstar.append(np.array([params.a[i], params.d[i] * sa, params.d[i] * ca]))
    com = np.array(params.com)
    inertia = [inertia_matrix(params.inertia[i]) for i in range(N)]

    w = np.zeros(3)
    wd = np.zeros(3)
    vd = R_base.T @ np.array([0.0, 0.0, params.gravity if gravity else 0.0])
    F = []
    Nm = []
    for i in range(N):
        Rt = Rs[i].T
        wd = Rt @ (wd + qdd[i] * z0 + qd[i] * np.cross(w, z0))  # uses w of link i-1
        w = Rt @ (w + qd[i] * z0)
        vd = Rt @ vd + np.cross(wd, pstar[i]) + np.cross(w, np.cross(w, pstar[i]))
        vc = vd + np.cross(wd, com[i]) + np.cross(w, np.cross(w, com[i]))
        F.append(params.mass[i] * vc)
        Nm.append(inertia[i] @ wd + np.cross(w, inertia[i] @ w))

    R06 = R_base @ np.linalg.multi_dot(Rs)
    f = R06.T @ tip[:3]
    nn = R06.T @ tip[3:]
    tau = np.empty(N)
    for i in reversed(range(N)):
        R_next = np.eye(3) if i == N - 1 else Rs[i + 1]
        nn = (
            R_next @ nn + np.cross(pstar[i], R_next @ f) + np.cross(pstar[i] + com[i], F[i]) + Nm[i]
        )
        f = R_next @ f + F[i]
        tau[i] = nn @ (Rs[i].T @ z0)
    return tau


def mass_matrix(q: np.ndarray, params: UR5Params) -> np.ndarray:
    T = link_transforms(q, params)
    M = np.zeros((N, N))
    for i in range(N):
        R = T[i + 1, :3, :3]
        c = R @ np.array(params.com[i]) + T[i + 1, :3, 3]
        J = _jacobian_from(T, c, i + 1)
        I_world = R @ inertia_matrix(params.inertia[i]) @ R.T
        M += params.mass[i] * J[:3].T @ J[:3] + J[3:].T @ I_world @ J[3:]
    return 0.5 * (M + M.T)


def forward_dynamics(
    q: np.ndarray, qd: np.ndarray, tau: np.ndarray, params: UR5Params, h_f: np.ndarray
) -> np.ndarray:
    rhs = tau - rne(q, qd, np.zeros(N), params, gravity=True) - jacobian(q, params).T @ h_f
    return np.linalg.solve(mass_matrix(q, params), rhs)


def potential_energy(q: np.ndarray, params: UR5Params) -> float:
    """``sum_i m_i g z_ci`` from the DH frames."""
    return float(params.gravity * np.dot(params.mass, com_positions(q, params)[:, 2]))


def jacobian_dot_qdot(q: np.ndarray, qd: np.ndarray, params: UR5Params) -> np.ndarray:
    """Flange ``[a; wdot]`` at ``qdd = 0`` by the forward velocity recursion on the DH frames."""
    T = link_transforms(q, params)
    w = np.zeros(3)
    wd = np.zeros(3)
    a = np.zeros(3)
    for i in range(N):
        z = T[i, :3, 2]
        wd = wd + qd[i] * np.cross(w, z)
        w = w + qd[i] * z
        r = T[i + 1, :3, 3] - T[i, :3, 3]
        a = a + np.cross(wd, r) + np.cross(w, np.cross(w, r))
    return np.concatenate([a, wd])
