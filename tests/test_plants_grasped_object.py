"""The carried object and its grasp contacts against an independent rigid body (U-23, Table 4.19).

``rigid_body_reference`` writes the Newton-Euler equations in the body frame
and the contact spring-damper with scipy's rotation vector; the package's
kernels work in the world frame on packed arrays.  Beyond the comparison, the
laws of a free rigid body: with no wrench, linear momentum is constant (or
changes by ``-m g t``), angular momentum about the centre and kinetic energy
are constant, along a tight ``solve_ivp`` trajectory of the kernel's rates.
"""

from __future__ import annotations

import numpy as np
import pytest
import rigid_body_reference as rb
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from allocenvs.plants import grasped_object as go

# A lopsided body: full (non-diagonal) inertia, three contacts, not the thesis cube.
_A = np.array([[0.4, 0.1, -0.05], [0.1, 0.25, 0.02], [-0.05, 0.02, 0.1]])
LOPSIDED = go.ObjectParams(
    mass=3.2,
    inertia=tuple(map(tuple, _A)),
    r=((-0.1, 0.02, 0.0), (0.12, -0.03, 0.05), (0.0, 0.1, -0.08)),
    R_ci=tuple(
        tuple(map(tuple, Rotation.from_rotvec(v).as_matrix()))
        for v in ([0.0, 1.5, 0.0], [0.3, -1.4, 0.2], [-1.2, 0.1, 0.4])
    ),
    gravity=9.81,
)
BODIES = pytest.mark.parametrize(
    "params", [go.ObjectParams(), LOPSIDED], ids=["thesis_cube", "lopsided"]
)


def _draw(seed: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    p = rng.normal(size=3)
    R = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
    tw = rng.normal(size=6) * [0.5, 0.5, 0.5, 3.0, 3.0, 3.0]
    h = rng.normal(size=(n, 6)) * [20, 20, 20, 2, 2, 2]
    return p, R, tw, h


@BODIES
@pytest.mark.parametrize("seed", range(5))
def test_object_dynamics_matches_body_frame_reference(params: go.ObjectParams, seed: int) -> None:
    _, R, tw, h = _draw(seed, params.n_contacts)
    expected = rb.acceleration(
        R, tw, h, params.mass, np.array(params.inertia), np.array(params.r), params.gravity
    )
    np.testing.assert_allclose(go.object_dynamics(R, tw, h, params), expected, atol=1e-11)


@BODIES
@pytest.mark.parametrize("seed", range(3))
def test_object_step_is_semi_implicit_euler_of_the_reference(
    params: go.ObjectParams, seed: int
) -> None:
    p, R, tw, h = _draw(seed, params.n_contacts)
    dt = 1e-3
    acc = rb.acceleration(
        R, tw, h, params.mass, np.array(params.inertia), np.array(params.r), params.gravity
    )
    tw_ref = tw + dt * acc
    p_new, R_new, tw_new = go.object_step(p, R, tw, h, dt, params)
    np.testing.assert_allclose(tw_new, tw_ref, atol=1e-13)
    np.testing.assert_allclose(p_new, p + dt * tw_ref[:3], atol=1e-14)
    R_ref = Rotation.from_rotvec(dt * tw_ref[3:]).as_matrix() @ R
    np.testing.assert_allclose(R_new, R_ref, atol=1e-14)


@pytest.mark.parametrize("unilateral", [False, True])
def test_contact_wrench_matches_reference(unilateral: bool) -> None:
    clamped = 0
    for seed in range(12):
        rng = np.random.default_rng(seed + 100)
        cp = go.ContactParams(
            k_pe=rng.uniform(1e3, 2e4),
            k_de=rng.uniform(1.0, 50.0),
            k_rot=rng.uniform(5.0, 100.0),
            d_rot=rng.uniform(0.1, 2.0),
            unilateral_normal=unilateral,
        )
        p_c, R_c, tw_c, _ = _draw(seed, 1)
        k = seed % 3
        r, R_ci = np.array(LOPSIDED.r[k]), np.array(LOPSIDED.R_ci[k])
        # the end effector a few mm and mrad off its grasp frame, moving
        p_e = p_c + R_c @ r + rng.normal(scale=3e-3, size=3)
        R_e = Rotation.from_rotvec(rng.normal(scale=0.02, size=3)).as_matrix() @ R_c @ R_ci
        tw_e = rng.normal(size=6) * 0.1
        got = go.contact_wrench(p_e, R_e, tw_e, p_c, R_c, tw_c, r, R_ci, cp)
        gains = (cp.k_pe, cp.k_de, cp.k_rot, cp.d_rot, unilateral)
        want = rb.contact_wrench(p_e, R_e, tw_e, p_c, R_c, tw_c, r, R_ci, *gains)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-10)
        bilateral = rb.contact_wrench(p_e, R_e, tw_e, p_c, R_c, tw_c, r, R_ci, *gains[:4], False)
        clamped += int(not np.allclose(want, bilateral))
    # both branches of the unilateral clamp were exercised (pulling and pressing draws)
    assert (0 < clamped < 12) if unilateral else clamped == 0


def _free_flight(params: go.ObjectParams, tw0: np.ndarray, seconds: float) -> np.ndarray:
    """solve_ivp of (p, quaternion, v, w) with the package's rates and no contact wrench.

    Rows: 41 times; columns ``p (3), R (9, row-major), v (3), w (3)``.  The
    orientation integrates as a quaternion (scalar last), ``qdot = 1/2 (0, w) q``,
    normalised where it is read, so the rates always see a rotation matrix.
    """
    zero = np.zeros((params.n_contacts, 6))

    def rhs(_t: float, x: np.ndarray) -> np.ndarray:
        quat = x[3:7] / np.linalg.norm(x[3:7])
        R = Rotation.from_quat(quat).as_matrix()
        tw = x[7:]
        w, v, s = tw[3:], quat[:3], quat[3]
        qdot = 0.5 * np.concatenate([s * w + np.cross(w, v), [-w @ v]])
        return np.concatenate([tw[:3], qdot, go.object_dynamics(R, tw, zero, params)])

    x0 = np.concatenate([np.zeros(3), [0.0, 0.0, 0.0, 1.0], tw0])
    t_eval = np.linspace(0.0, seconds, 41)
    sol = solve_ivp(rhs, (0.0, seconds), x0, method="DOP853", rtol=1e-10, atol=1e-12, t_eval=t_eval)
    assert sol.success
    out = []
    for x in sol.y.T:
        R = Rotation.from_quat(x[3:7] / np.linalg.norm(x[3:7])).as_matrix()
        out.append(np.concatenate([x[:3], R.ravel(), x[7:]]))
    return np.array(out)


@pytest.mark.parametrize("gravity", [0.0, 9.81])
def test_free_rigid_body_momentum_laws(gravity: float) -> None:
    """No wrench: m v changes by -m g t e_3; L = R I_b R^T w and the spin energy are constant."""
    params = go.ObjectParams(
        mass=LOPSIDED.mass, inertia=LOPSIDED.inertia, r=LOPSIDED.r, R_ci=LOPSIDED.R_ci,
        gravity=gravity,
    )  # fmt: skip
    tw0 = np.array([0.3, -0.2, 1.0, 2.0, -1.0, 3.0])  # a tumbling, not a steady, spin
    seconds = 2.0
    x = _free_flight(params, tw0, seconds)
    t = np.linspace(0.0, seconds, 41)
    I_b = np.array(params.inertia)
    g = np.array([0.0, 0.0, gravity])
    L0 = I_b @ tw0[3:]
    e0 = 0.5 * tw0[3:] @ I_b @ tw0[3:]
    w_moved = 0.0
    for ti, xi in zip(t, x, strict=True):
        R, v, w = xi[3:12].reshape(3, 3), xi[12:15], xi[15:]
        np.testing.assert_allclose(params.mass * v, params.mass * (tw0[:3] - g * ti), atol=1e-9)
        np.testing.assert_allclose(xi[:3], tw0[:3] * ti - 0.5 * g * ti**2, atol=1e-9)
        np.testing.assert_allclose(R @ I_b @ R.T @ w, L0, atol=1e-8)
        assert 0.5 * w @ (R @ I_b @ R.T) @ w == pytest.approx(e0, rel=1e-9)
        w_moved = max(w_moved, float(np.abs(w - tw0[3:]).max()))
    assert w_moved > 0.5  # the angular velocity really precesses (Euler's equations bite)


def test_semi_implicit_step_conserves_linear_momentum_exactly_without_gravity() -> None:
    params = go.ObjectParams(gravity=0.0)
    p, R, tw = np.zeros(3), np.eye(3), np.array([0.3, -0.2, 1.0, 0.5, -1.0, 0.2])
    for _ in range(200):
        p, R, tw = go.object_step(p, R, tw, np.zeros((2, 6)), 1e-3, params)
    np.testing.assert_array_equal(tw[:3], [0.3, -0.2, 1.0])
    np.testing.assert_allclose(p, 0.2 * np.array([0.3, -0.2, 1.0]), atol=1e-14)
