"""An independent rigid-body model of the carried object and its grasp contacts, for the tests.

The package computes the object in the world frame on packed arrays
(:mod:`allocenvs.plants.grasped_object`).  This module is written separately:
the net wrench and Euler's equations in the *body* frame,

    m a = sum_i f_i - m g e_3,
    I_b wdot_b = sum_i (R^T n_i + r_i x R^T f_i) - w_b x I_b w_b,   w_b = R^T w,

with ``wdot = R wdot_b`` (``Rdot w_b = R (w_b x w_b) = 0``), solved by LAPACK; the
contact spring-damper with scipy's rotation vector for the orientation error.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def acceleration(
    R: np.ndarray,
    twist: np.ndarray,
    h: np.ndarray,
    mass: float,
    inertia_body: np.ndarray,
    r: np.ndarray,
    gravity: float,
) -> np.ndarray:
    """``[a; wdot]`` (6,), world frame, under wrenches ``h`` (N, 6) at the sticks ``r`` (N, 3)."""
    f_world = h[:, :3].sum(axis=0)
    moment_b = np.zeros(3)
    for ri, hi in zip(r, h, strict=True):
        moment_b += R.T @ hi[3:] + np.cross(ri, R.T @ hi[:3])
    w_b = R.T @ twist[3:]
    wdot_b = np.linalg.solve(inertia_body, moment_b - np.cross(w_b, inertia_body @ w_b))
    a = f_world / mass - np.array([0.0, 0.0, gravity])
    return np.concatenate([a, R @ wdot_b])


def contact_wrench(
    p_e: np.ndarray,
    R_e: np.ndarray,
    twist_e: np.ndarray,
    p_c: np.ndarray,
    R_c: np.ndarray,
    twist_c: np.ndarray,
    r: np.ndarray,
    R_ci: np.ndarray,
    k_pe: float,
    k_de: float,
    k_rot: float,
    d_rot: float,
    unilateral: bool,
) -> np.ndarray:
    """``[f; n]`` the end effector exerts at the grasp point (U-23, eq. 3.87-3.88)."""
    rw = R_c @ r
    g_dot = twist_c[:3] + np.cross(twist_c[3:], rw)
    f = k_pe * (p_e - (p_c + rw)) + k_de * (twist_e[:3] - g_dot)
    R_g = R_c @ R_ci
    n = k_rot * Rotation.from_matrix(R_e @ R_g.T).as_rotvec() + d_rot * (twist_e[3:] - twist_c[3:])
    normal = R_g[:, 2]
    if unilateral and f @ normal < 0.0:
        f = f - (f @ normal) * normal
    return np.concatenate([f, n])
