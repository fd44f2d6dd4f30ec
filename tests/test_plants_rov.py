"""The ROV kernel against a separately written model integrated by scipy, and energy laws.

The reference right-hand side below is written from the dissertation (Table 4.7,
eq. 3.39-3.40, 4.4, 4.7) in a different form from the plant's kernel: the
thruster wrench as a sum of 3-D moments ``R_i x f_i P_i``, the body-frame
dynamics as Kirchhoff's equations ``P_dot = P x w + F``, ``H_dot = H x w + P x v
+ T`` with the momenta ``P = M_lin v``, ``H = I w`` of the planar motion, and the
pose rate as a complex rotation ``(x + i y)_dot = e^{i psi} (u_s + i v_s)``.
It calls nothing of the package.  ``solve_ivp`` (DOP853, rtol 1e-10) integrates it
interval by interval under the same held commands as the package's RK4.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from zoh import held_trajectory

from allocenvs.plants import rov

FloatArray = np.ndarray

M_DIAG = np.array([46.0, 61.0, 30.5])  # eq. (4.7)
POSITIONS = [(0.2378, -0.2917), (0.2378, 0.2917), (-0.3667, -0.2128), (-0.3667, 0.2128)]
ANGLES = [math.pi / 4, 3 * math.pi / 4, math.pi / 4, 3 * math.pi / 4]  # Table 4.7 (I-16)
EQ_4_4 = np.array(
    [
        [0.7071, -0.7071, 0.7071, -0.7071],
        [0.7071, 0.7071, 0.7071, 0.7071],
        [0.3477, 0.3744, 0.4233, 0.4233],
    ]
)
F_MIN, F_MAX = -10.0, 16.0  # Table 4.9

PHYSICS_DT = 1e-3  # the env's RK4 step
HOLD = 0.05  # a held command's length in the time-varying runs (the thesis' logging period)
DURATION = 3.0


def thruster_wrench(u: FloatArray, printed: bool = False) -> FloatArray:
    """``[f_x, f_y, tau_psi]`` of the saturated thrusts: sum of forces and of their moments."""
    f = np.clip(u, F_MIN, F_MAX)
    if printed:
        return EQ_4_4 @ f
    force, moment = np.zeros(3), np.zeros(3)
    for (x, y), a, fi in zip(POSITIONS, ANGLES, f, strict=True):
        push = fi * np.array([math.cos(a), math.sin(a), 0.0])
        force += push
        moment += np.cross([x, y, 0.0], push)
    return np.array([force[0], force[1], moment[2]])


def body_rhs(s: FloatArray, tau: FloatArray) -> FloatArray:
    """Kirchhoff's equations of the planar body with diagonal ``M`` (no damping, U-09)."""
    u_s, v_s, r = s[3:]
    v, w = np.array([u_s, v_s, 0.0]), np.array([0.0, 0.0, r])
    P = np.array([M_DIAG[0] * u_s, M_DIAG[1] * v_s, 0.0])
    H = np.array([0.0, 0.0, M_DIAG[2] * r])
    P_dot = np.cross(P, w) + np.array([tau[0], tau[1], 0.0])
    H_dot = np.cross(H, w) + np.cross(P, v) + np.array([0.0, 0.0, tau[2]])
    planar = complex(u_s, v_s) * complex(math.cos(s[2]), math.sin(s[2]))
    return np.array(
        [
            planar.real,
            planar.imag,
            r,
            P_dot[0] / M_DIAG[0],
            P_dot[1] / M_DIAG[1],
            H_dot[2] / M_DIAG[2],
        ]
    )


def literal_rhs(s: FloatArray, tau: FloatArray) -> FloatArray:
    """(3.25) with C = 0: ``M chi_ddot = tau`` along the inertial axes (D-07)."""
    return np.concatenate([s[3:], tau / M_DIAG])


CASES = {
    "body": (rov.ROVParams(), body_rhs, False),
    "inertial_literal": (rov.ROVParams(frame="inertial_literal"), literal_rhs, False),
    "body-eq-4.4": (rov.ROVParams(B_variant="thesis_eq_4_4"), body_rhs, True),
}


def held_command(t: float) -> FloatArray:
    return np.array([12.0, -7.0, 20.0, -15.0])  # two beyond the limits


def varying_command(t: float) -> FloatArray:
    """Sinusoids through and beyond the limits, one frequency and phase per thruster."""
    k = np.arange(4)
    return 3.0 + 15.0 * np.sin((0.7 + 0.9 * k) * t + 1.3 * k)


def oracle(
    rhs: Callable[[FloatArray, FloatArray], FloatArray],
    printed: bool,
    x0: FloatArray,
    command: Callable[[float], FloatArray],
    hold: float,
) -> FloatArray:
    """The reference trajectory at the hold instants, the command held over each interval."""
    return held_trajectory(rhs, x0, lambda t: thruster_wrench(command(t), printed), hold, DURATION)


def package(
    params: rov.ROVParams, x0: FloatArray, command: Callable[[float], FloatArray], hold: float
) -> FloatArray:
    """The package's stepper as the env runs it: ``hold / PHYSICS_DT`` RK4 steps per command."""
    n_sub = round(hold / PHYSICS_DT)
    states = [np.array(x0, dtype=float)]
    for k in range(round(DURATION / hold)):
        states.append(rov.step(states[-1], command(k * hold), hold, params, n_sub=n_sub))
    return np.array(states)


X0 = np.array([0.3, -0.2, 1.1, 0.4, -0.25, 0.3])


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize(
    ("command", "hold"),
    [(held_command, DURATION), (varying_command, HOLD)],
    ids=["held", "varying"],
)
def test_rov_stepper_follows_the_independent_model(
    case: str, command: Callable[[float], FloatArray], hold: float
) -> None:
    """3 s at the env's 1 ms step.

    RK4's global error is about ``T h^4 |x^(5)|``; the fastest rates here are
    about 1 rad/s and 1 m/s^2 (|x^(5)| of order 1 or less), so with
    ``h = 1e-3`` it is near 1e-12, below the reference's own error (rtol 1e-10
    relative to states of order 1).  The tolerance 1e-8 leaves a factor 100 to
    that, and a sign or factor error in any term moves the states by 1e-3 or more.
    """
    params, rhs, printed = CASES[case]
    ref = oracle(rhs, printed, X0, command, hold)
    got = package(params, X0, command, hold)  # held: one call of 3000 sub-steps
    assert np.max(np.abs(ref[-1] - ref[0])) > 0.5  # the run went somewhere
    np.testing.assert_allclose(got, ref, rtol=0.0, atol=1e-8)


def _coarse_errors(case: str) -> list[float]:
    """Largest state error against the reference with 0.5 s holds of 2, 4 and 8 RK4 steps."""
    params, rhs, printed = CASES[case]
    ref = oracle(rhs, printed, X0, varying_command, 0.5)
    errors = []
    for n_sub in (2, 4, 8):
        states = [X0.copy()]
        for k in range(round(DURATION / 0.5)):
            states.append(rov.step(states[-1], varying_command(0.5 * k), 0.5, params, n_sub))
        errors.append(float(np.max(np.abs(np.array(states) - ref))))
    return errors


@pytest.mark.parametrize("case", ["body", "body-eq-4.4"])
def test_rov_stepper_is_fourth_order_against_the_independent_model(case: str) -> None:
    """Coarse steps, where RK4's error dominates the reference's: halving h divides it by ~16."""
    errors = _coarse_errors(case)
    ratios = errors[0] / errors[1], errors[1] / errors[2]
    assert errors[2] > 1e-8  # well above the reference's error, so the ratios are RK4's
    assert all(11.0 < q < 23.0 for q in ratios), (errors, ratios)


def test_rov_literal_model_is_integrated_exactly() -> None:
    """A held force gives a quadratic in time, which RK4 integrates exactly at any step."""
    assert max(_coarse_errors("inertial_literal")) < 1e-12


@pytest.mark.parametrize("case", list(CASES))
def test_rov_dynamics_and_pose_rate_equal_the_independent_model(case: str) -> None:
    params, rhs, printed = CASES[case]
    rng = np.random.default_rng(11)
    for _ in range(20):
        x = np.concatenate([rng.normal(size=2), rng.uniform(-4, 4, 1), rng.normal(size=3)])
        u = rng.uniform(-20.0, 25.0, 4)  # some beyond the limits
        expected = rhs(x, thruster_wrench(u, printed))
        np.testing.assert_allclose(rov.dynamics(x, u, params), expected, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(rov.pose_rate(x, params), expected[:3], rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("case", list(CASES))
def test_rov_kinetic_energy_rate_is_the_thrust_power(case: str) -> None:
    """``d/dt 1/2 v^T M v = v^T tau`` (the Coriolis terms do no work; no damping, U-09).

    ``v`` is ``nu_b`` in the body frame, ``chi_dot`` in the literal one; the
    thrust power is computed here from the geometry, the rate from the kernel.
    With zero thrust the energy rate is 0, minus the damping power of a model
    without damping.
    """
    params, _, printed = CASES[case]
    rng = np.random.default_rng(5)
    for _ in range(20):
        x = np.concatenate([rng.normal(size=3), 2.0 * rng.normal(size=3)])
        vel = x[3:]
        for u in (rng.uniform(-20.0, 25.0, 4), np.zeros(4)):
            rate = vel @ (M_DIAG * rov.dynamics(x, u, params)[3:])
            power = vel @ thruster_wrench(u, printed)
            assert rate == pytest.approx(power, abs=1e-11 * (1.0 + abs(power)))


def test_rov_energy_is_constant_without_thrust_and_follows_the_work_with_it() -> None:
    """Along the env's stepper: ``E(T) - E(0)`` equals the work of the thrust wrench."""
    params = rov.ROVParams()
    x = np.array([0.0, 0.0, 0.2, 0.5, -0.3, 0.4])
    energy0 = 0.5 * x[3:] @ (M_DIAG * x[3:])
    work, n = 0.0, round(DURATION / PHYSICS_DT)
    for k in range(n):
        u = varying_command(k * PHYSICS_DT) if k >= n // 2 else np.zeros(4)
        x_new = rov.step(x, u, PHYSICS_DT, params, n_sub=1)
        work += 0.5 * (x[3:] + x_new[3:]) @ thruster_wrench(u) * PHYSICS_DT  # trapezoid
        x = x_new
        if k == n // 2 - 1:  # end of the unforced half
            energy_half = 0.5 * x[3:] @ (M_DIAG * x[3:])
            assert energy_half == pytest.approx(energy0, rel=1e-12)
    energy = 0.5 * x[3:] @ (M_DIAG * x[3:])
    assert abs(energy - energy0) > 1.0  # the thrust did work
    # trapezoidal work: error O(dt^2) per unit time, about 1e-6 J here
    assert energy - energy0 == pytest.approx(work, abs=1e-5)


def test_rov_coriolis_matrix_is_kirchhoffs_momentum_terms() -> None:
    """``-C(nu_b) nu_b`` is ``[P x w, (P x v)_z]`` of the planar momenta, and ``C = -C^T``."""
    rng = np.random.default_rng(19)
    for _ in range(10):
        nu = rng.normal(size=3)
        C = rov.coriolis_matrix(nu)
        P = np.array([M_DIAG[0] * nu[0], M_DIAG[1] * nu[1], 0.0])
        v, w = np.array([nu[0], nu[1], 0.0]), np.array([0.0, 0.0, nu[2]])
        expected = np.array([np.cross(P, w)[0], np.cross(P, w)[1], np.cross(P, v)[2]])
        np.testing.assert_allclose(-C @ nu, expected, rtol=1e-14, atol=1e-14)
        np.testing.assert_array_equal(C, -C.T)
