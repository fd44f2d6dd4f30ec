"""The quadrotor kernel against a separately written model integrated by scipy.

The reference right-hand side is written from the dissertation's model (§3.3:
eq. 3.50-3.56 with z up, I-28, I-29) as rigid-body mechanics, in a different form
from the plant's kernel: the rotor forces and their moments ``r_i x f_i e_3`` about
the centre for rotors at (-l, 0), (0, -l), (l, 0), (0, l) (I-27), the rotor drag
torques from the spin directions, the attitude as a rotation matrix from scipy
(``R = R_z(psi) R_y(theta) R_x(phi)``), Euler's equations
``I w_dot = -w x (I w) - w x h_r - h_r_dot + tau`` with the rotors' momentum
``h_r = I_r w_R e_3`` (the printed signs of (3.53)-(3.56) for
``gyro_signs="thesis"``, I-30), and the Euler rates by solving
``E(eta) eta_dot = w``.  It calls nothing of the package.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from zoh import held_trajectory

from allocenvs.plants import quadrotor

FloatArray = np.ndarray

# Table 4.13 (kappa_t, kappa_d: I-25, I-26; inertia "physical": I-31)
MASS, G, ARM, I_R = 0.89, 9.81, 0.152, 6.0e-5
K_T, K_D, K_M, TAU_M = 8.704e-5, 1.399e-5, 1.0, 0.02
U_MAX = 230.0**2
INERTIA = {
    "thesis": np.array([9.6e-3, 1.86e-3, 25.5e-3]),
    "physical": np.array([9.6e-3, 18.6e-3, 25.5e-3]),
}
ROTOR_XY = [(-ARM, 0.0), (0.0, -ARM), (ARM, 0.0), (0.0, ARM)]
SPIN = np.array([1.0, -1.0, 1.0, -1.0])  # rotors 1 and 3 about +z_b (I-27)
HOVER = MASS * G / (4.0 * K_T)

PHYSICS_DT = 1e-3  # the env's RK4 step
DURATION = 2.0


def make_rhs(
    inertia: str, gyro: str, rotor_lag: bool
) -> Callable[[FloatArray, FloatArray], FloatArray]:
    """``f(s, u)`` for the state ``[p, eta, p_dot, w, Omega]`` (Omega only with the rotor lag)."""
    inertia_diag = INERTIA[inertia]

    def rhs(s: FloatArray, u: FloatArray) -> FloatArray:
        phi, theta, psi = s[3:6]
        w = s[9:12]
        target = K_M * np.sqrt(np.clip(u, 0.0, U_MAX))
        if rotor_lag:
            omega = s[12:16]
            omega_dot = (target - omega) / TAU_M  # (3.55), Q_i = 0
        else:
            omega, omega_dot = target, np.zeros(4)
        lift = K_T * omega**2  # each rotor's thrust along z_b
        tau = np.zeros(3)
        for (x, y), f in zip(ROTOR_XY, lift, strict=True):
            tau += np.cross([x, y, 0.0], [0.0, 0.0, f])
        tau[2] += -K_D * SPIN @ omega**2  # drag torque opposes each rotor's spin
        R = Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()
        acc = R @ np.array([0.0, 0.0, lift.sum()]) / MASS - np.array([0.0, 0.0, G])
        w_r, w_r_dot = SPIN @ omega, SPIN @ omega_dot
        if gyro == "physical":
            h_r = np.array([0.0, 0.0, I_R * w_r])
            gyro_torque = -np.cross(w, h_r) - np.array([0.0, 0.0, I_R * w_r_dot])
        else:  # (3.53), (3.54) into (3.56) as printed
            gyro_torque = I_R * np.array([w[1] * w_r, w[0] * w_r, w_r_dot])
        w_dot = (-np.cross(w, inertia_diag * w) + gyro_torque + tau) / inertia_diag
        # body rates from Euler rates: w = E(eta) eta_dot for the ZYX convention
        E = np.array(
            [
                [1.0, 0.0, -math.sin(theta)],
                [0.0, math.cos(phi), math.sin(phi) * math.cos(theta)],
                [0.0, -math.sin(phi), math.cos(phi) * math.cos(theta)],
            ]
        )
        eta_dot = np.linalg.solve(E, w)
        parts = [s[6:9], eta_dot, acc, w_dot]
        return np.concatenate([*parts, omega_dot] if rotor_lag else parts)

    return rhs


CASES: dict[str, tuple[quadrotor.QuadrotorParams, dict[str, Any]]] = {
    "default": (
        quadrotor.QuadrotorParams(),
        {"inertia": "thesis", "gyro": "physical", "rotor_lag": True},
    ),
    "physical-inertia-thesis-gyro": (
        quadrotor.QuadrotorParams(inertia="physical", gyro_signs="thesis"),
        {"inertia": "physical", "gyro": "thesis", "rotor_lag": True},
    ),
    "no-rotor-lag": (
        quadrotor.QuadrotorParams(rotor_dynamics=False),
        {"inertia": "thesis", "gyro": "physical", "rotor_lag": False},
    ),
}

X0 = np.concatenate(
    [[0.2, -0.1, 1.0], [0.05, -0.04, 0.3], [0.1, 0.0, -0.2], [0.2, -0.1, 0.3], [160, 156, 159, 157]]
)


def held_command(t: float) -> FloatArray:
    return HOVER * np.array([1.002, 1.0, 0.9995, 1.001])


def varying_command(t: float) -> FloatArray:
    k = np.arange(4)
    return HOVER * (1.0 + 0.002 * np.sin((3.0 + 2.0 * k) * t + k))


def oracle(case: str, command: Callable[[float], FloatArray], hold: float) -> FloatArray:
    spec = CASES[case][1]
    rhs = make_rhs(**spec)
    n = 16 if spec["rotor_lag"] else 12
    # max_step keeps DOP853 well inside its stability region for the 20 ms rotor lag,
    # where its error estimate alone lets the rotor speeds drift by ~1e-7 rad/s
    return held_trajectory(rhs, X0[:n], command, hold, DURATION, max_step=0.05)


def package(case: str, command: Callable[[float], FloatArray], hold: float) -> FloatArray:
    params = CASES[case][0]
    n_sub = round(hold / PHYSICS_DT)
    states = [X0.copy()]
    for k in range(round(DURATION / hold)):
        states.append(quadrotor.step(states[-1], command(k * hold), hold, params, n_sub=n_sub))
    return np.array(states)


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize(
    ("command", "hold"),
    [(held_command, DURATION), (varying_command, 0.01)],
    ids=["held", "varying"],
)
def test_quadrotor_stepper_follows_the_independent_model(
    case: str, command: Callable[[float], FloatArray], hold: float
) -> None:
    """2 s at the env's 1 ms step, the command held for 2 s or changed every 10 ms.

    RK4's error is largest on the rotor lag (time constant 20 ms): per step it is
    ``(h / tau_m)^5 / 120`` of the speed's distance to its target, which adds up
    to at most about ``(h / tau_m)^4 / (120 e) |Delta Omega|`` = 5e-8 rad/s for the
    initial 2.4 rad/s; the tolerance on the rotor speeds is 2e-7.  The rigid-body
    states change on time scales of 0.1 s and more and stay within 1e-9 of the
    reference (whose own error, at rtol 1e-10, is about 1e-10); their tolerance
    is 1e-8.  A sign or factor error in any term moves them by 1e-4 or more.
    """
    ref = oracle(case, command, hold)
    got = package(case, command, hold)
    assert np.max(np.abs(ref[-1, :12] - ref[0, :12])) > 1.0  # the run went somewhere
    assert np.max(np.abs(ref[:, 4])) < 1.2  # pitch away from the Euler singularity
    np.testing.assert_allclose(got[:, :12], ref[:, :12], rtol=0.0, atol=1e-8)
    if ref.shape[1] == 16:
        np.testing.assert_allclose(got[:, 12:], ref[:, 12:], rtol=0.0, atol=2e-7)
    else:  # rotor speeds are outputs: those of the command held over the last step
        for k in range(1, got.shape[0]):
            target = np.sqrt(np.clip(command((k - 1) * hold), 0.0, U_MAX))
            np.testing.assert_allclose(got[k, 12:], target, rtol=1e-15)


@pytest.mark.parametrize(
    ("case", "steps"),
    [("default", (0.01, 0.005, 0.0025)), ("no-rotor-lag", (0.1, 0.05, 0.025))],
)
def test_quadrotor_stepper_is_fourth_order_against_the_independent_model(
    case: str, steps: tuple[float, ...]
) -> None:
    """Steps where RK4's error dominates the reference's: halving h divides it by ~16."""
    params = CASES[case][0]
    hold = 0.2
    ref = oracle(case, varying_command, hold)
    errors = []
    for h in steps:
        states = [X0.copy()]
        for k in range(round(DURATION / hold)):
            u = varying_command(k * hold)
            states.append(quadrotor.step(states[-1], u, hold, params, n_sub=round(hold / h)))
        errors.append(float(np.max(np.abs(np.array(states)[:, : ref.shape[1]] - ref))))
    ratios = errors[0] / errors[1], errors[1] / errors[2]
    assert errors[2] > 3e-9, errors  # 30 times the reference's error (about 1e-10)
    assert all(11.0 < q < 23.0 for q in ratios), (errors, ratios)


@pytest.mark.parametrize("case", list(CASES))
def test_quadrotor_dynamics_equal_the_independent_model(case: str) -> None:
    params, spec = CASES[case]
    rhs = make_rhs(**spec)
    rng = np.random.default_rng(13)
    for _ in range(20):
        x = np.concatenate(
            [
                rng.normal(size=3),
                rng.uniform(-1.2, 1.2, 3),
                rng.normal(size=6),
                rng.uniform(0, 230, 4),
            ]
        )
        u = rng.uniform(-5e3, 6e4, 4)  # some beyond the limits [0, 230^2]
        got = quadrotor.dynamics(x, u, params)
        expected = rhs(x if spec["rotor_lag"] else x[:12], u)
        np.testing.assert_allclose(got[: expected.shape[0]], expected, rtol=1e-11, atol=1e-11)
        if not spec["rotor_lag"]:
            np.testing.assert_array_equal(got[12:], 0.0)


def test_quadrotor_kernel_applies_the_effectiveness_matrix() -> None:
    """The plant applies ``effectiveness() @ Omega^2`` (the allocator's B) as thrust and torques.

    Level attitude, no body rate and ``I_r = 0``: ``M (z_ddot + g)`` is the thrust and
    ``I w_dot`` the torque, read from the kernel's derivative.
    """
    params = quadrotor.QuadrotorParams(rotor_inertia=0.0)
    B = quadrotor.effectiveness(params)
    inertia = np.array(params.inertia_diag)
    rng = np.random.default_rng(23)
    for _ in range(10):
        x = np.zeros(16)
        x[5] = rng.uniform(-3.0, 3.0)  # any heading
        x[12:] = rng.uniform(0.0, 230.0, 4)
        d = quadrotor.dynamics(x, np.zeros(4), params)
        applied = np.concatenate([[params.mass * (d[8] + params.g)], inertia * d[9:12]])
        np.testing.assert_allclose(applied, B @ x[12:] ** 2, rtol=1e-12, atol=1e-15)
