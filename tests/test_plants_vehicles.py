"""Vehicle plants: Roomba, ROV LUMA, quadrotor (§3.1-§3.3, §4.2-§4.4).

Every expected value comes from the thesis' printed numbers or from an analytic
solution (arcs, constant acceleration, exponential lag, conservation laws),
never from the plant code itself.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from allocenvs.agents.classical.quadrotor_backstepping import attitude_command
from allocenvs.plants import diffdrive, quadrotor, rov

FloatArray = np.ndarray


def rk4(f: Callable[[FloatArray], FloatArray], x: FloatArray, h: float, n: int = 1) -> FloatArray:
    """Classical RK4, written independently of the plants' kernels."""
    x = np.array(x, dtype=float)
    for _ in range(n):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def run(step: Callable[[FloatArray], FloatArray], x: FloatArray, n: int) -> FloatArray:
    for _ in range(n):
        x = step(x)
    return x


# ---------------------------------------------------------------------------------------------
# Roomba (eq. 3.6, 4.2)
# ---------------------------------------------------------------------------------------------


def test_t01_roomba_effectiveness_and_inverse() -> None:
    B = diffdrive.effectiveness()
    np.testing.assert_allclose(B, [[0.5, 0.5], [4.2553, -4.2553]], atol=1e-4)  # (4.2)
    B_inv = np.array([[1.0, 0.1175], [1.0, -0.1175]])  # (3.10)
    np.testing.assert_allclose(np.linalg.inv(B), B_inv, atol=1e-12)
    assert np.linalg.matrix_rank(B) == 2
    nu = np.array([0.13, -0.7])
    np.testing.assert_allclose(diffdrive.wheel_speeds(nu), B_inv @ nu, atol=1e-15)


@pytest.mark.parametrize(("v_r", "v_l"), [(0.15, 0.05), (-0.1, 0.2), (0.2, -0.2)])
def test_roomba_constant_wheel_speeds_follow_the_analytic_arc(v_r: float, v_l: float) -> None:
    r_d = 0.1175
    v, omega = 0.5 * (v_r + v_l), 0.5 * (v_r - v_l) / r_d
    x0 = np.array([1.0, -2.0, 0.3])
    dt, n = 0.1, 73
    t = n * dt
    x = run(lambda s: diffdrive.step(s, [v_r, v_l], dt), x0, n)
    # Circle of radius v/omega about the centre on the left of the initial heading.
    radius = v / omega
    centre = x0[:2] + radius * np.array([-math.sin(x0[2]), math.cos(x0[2])])
    psi = x0[2] + omega * t
    assert x[2] == pytest.approx(psi, abs=1e-12)
    np.testing.assert_allclose(
        x[:2], centre + radius * np.array([math.sin(psi), -math.cos(psi)]), atol=1e-12
    )
    assert np.hypot(*(x[:2] - centre)) == pytest.approx(abs(radius), abs=1e-12)


def test_roomba_equal_wheel_speeds_drive_straight() -> None:
    x0 = np.array([0.5, 0.25, -2.0])
    x = run(lambda s: diffdrive.step(s, [0.12, 0.12], 0.1), x0, 50)
    expected = x0 + np.array([0.12 * 5.0 * math.cos(-2.0), 0.12 * 5.0 * math.sin(-2.0), 0.0])
    np.testing.assert_allclose(x, expected, atol=1e-12)


def test_roomba_saturates_out_of_range_wheel_commands() -> None:
    params = diffdrive.DiffDriveParams()
    np.testing.assert_array_equal(params.u_min, [-0.2, -0.2])
    np.testing.assert_array_equal(params.u_max, [0.2, 0.2])
    x0 = np.array([0.0, 0.0, 0.4])
    np.testing.assert_array_equal(
        diffdrive.step(x0, [0.9, -3.0], 0.1), diffdrive.step(x0, [0.2, -0.2], 0.1)
    )
    np.testing.assert_array_equal(
        diffdrive.dynamics(x0, [0.9, 0.05]), diffdrive.dynamics(x0, [0.2, 0.05])
    )
    # Spinning in place at the limit: omega = 0.2 / r_d, no translation.
    x = diffdrive.step(x0, [5.0, -5.0], 0.1)
    np.testing.assert_allclose(x, [0.0, 0.0, 0.4 + 0.1 * 0.2 / 0.1175], atol=1e-15)


def test_roomba_step_agrees_with_integrated_dynamics() -> None:
    x0 = np.array([0.2, 0.1, 1.0])
    u = np.array([0.18, -0.07])
    expected = rk4(lambda s: diffdrive.dynamics(s, u), x0, 0.5 / 200, 200)
    np.testing.assert_allclose(diffdrive.step(x0, u, 0.5), expected, atol=1e-11)


def test_roomba_odometry_moves_along_the_chord_of_the_arc() -> None:
    """(3.11)-(3.12) with I-03: distance = mean wheel distance, direction = mid heading."""
    p = diffdrive.DiffDriveParams()
    counts_per_metre = p.c_b / (2 * math.pi * p.r_w)
    d_r, d_l = 0.03, 0.01
    pose0 = np.array([1.0, 2.0, 2.5])
    pose = diffdrive.odometry(pose0, d_r * counts_per_metre, d_l * counts_per_metre, p)
    dpsi = (d_r - d_l) / (2 * p.r_d)
    assert pose[2] == pytest.approx(pose0[2] + dpsi, abs=1e-14)
    disp = pose[:2] - pose0[:2]
    assert np.hypot(*disp) == pytest.approx(0.5 * (d_r + d_l), abs=1e-14)
    # The exact arc driven by those wheel distances moves along the same direction.
    arc = diffdrive.step(pose0, [d_r, d_l], 1.0)
    chord = arc[:2] - pose0[:2]
    assert math.atan2(disp[1], disp[0]) == pytest.approx(math.atan2(chord[1], chord[0]), abs=1e-12)
    # The printed (3.12) would move along the heading increment dpsi instead.
    assert abs(math.atan2(disp[1], disp[0]) - dpsi) > 1.0


# ---------------------------------------------------------------------------------------------
# ROV LUMA (eq. 3.39-3.40, Table 4.7)
# ---------------------------------------------------------------------------------------------


def test_t02_rov_geometric_effectiveness_from_table_4_7() -> None:
    positions = [(0.2378, -0.2917, 0), (0.2378, 0.2917, 0), (-0.3667, -0.2128, 0)]
    positions += [(-0.3667, 0.2128, 0)]
    c = math.cos(math.pi / 4)
    directions = [(c, c, 0), (-c, c, 0), (c, c, 0), (-c, c, 0)]
    columns = [[d[0], d[1], np.cross(r, d)[2]] for r, d in zip(positions, directions, strict=True)]
    B_table = np.array(columns).T
    B = rov.effectiveness()
    np.testing.assert_allclose(B, B_table, atol=1e-12)
    spec_b_geo = [
        [0.7071, -0.7071, 0.7071, -0.7071],
        [0.7071, 0.7071, 0.7071, 0.7071],
        [0.3744, 0.3744, -0.1088, -0.1088],
    ]
    np.testing.assert_allclose(B, spec_b_geo, atol=1e-4)
    assert np.linalg.matrix_rank(B) == 3
    # With the printed R_p2,y = 0.22917 (I-16) entry (3,2) becomes 0.3302 (I-15).
    printed = list(rov.ROVParams().thruster_positions)
    printed[1] = (0.2378, 0.22917)
    B_printed = rov.effectiveness(rov.ROVParams(thruster_positions=tuple(printed)))
    assert B_printed[2, 1] == pytest.approx(0.3302, abs=1e-4)


def test_t02_rov_thesis_effectiveness_is_eq_4_4() -> None:
    B = rov.effectiveness(rov.ROVParams(B_variant="thesis_eq_4_4"))
    eq_4_4 = [
        [0.7071, -0.7071, 0.7071, -0.7071],
        [0.7071, 0.7071, 0.7071, 0.7071],
        [0.3477, 0.3744, 0.4233, 0.4233],
    ]
    np.testing.assert_array_equal(B, eq_4_4)
    assert np.linalg.matrix_rank(B) == 3


def test_rov_parameters_and_limits() -> None:
    assert (rov.ROVParams().frame, rov.ROVParams().B_variant) == ("body", "geometry")
    with pytest.raises(ValueError, match="frame"):
        rov.ROVParams(frame="ned")  # type: ignore[arg-type]
    np.testing.assert_array_equal(rov.ROVParams().u_min, [-10.0] * 4)
    np.testing.assert_array_equal(rov.ROVParams().u_max, [16.0] * 4)


def _thrusts_for(tau: FloatArray, params: rov.ROVParams) -> FloatArray:
    """Thruster forces with B u = tau exactly, inside the limits."""
    B = rov.effectiveness(params)
    u = np.linalg.pinv(B) @ tau
    np.testing.assert_allclose(B @ u, tau, atol=1e-12)
    assert np.all(u > params.thrust_min) and np.all(u < params.thrust_max)
    return u


@pytest.mark.parametrize("frame", ["body", "inertial_literal"])
@pytest.mark.parametrize("axis", [0, 1])
def test_rov_constant_force_from_rest_accelerates_at_f_over_m(frame: str, axis: int) -> None:
    params = rov.ROVParams(frame=frame)  # type: ignore[arg-type]
    force, mass, t = 6.0, (46.0, 61.0)[axis], 2.0
    tau = np.zeros(3)
    tau[axis] = force
    u = _thrusts_for(tau, params)
    psi0 = 0.7
    x0 = np.array([0.5, -1.0, psi0, 0.0, 0.0, 0.0])
    x = run(lambda s: rov.step(s, u, 0.05, params), x0, 40)
    distance, speed = force * t**2 / (2 * mass), force * t / mass
    if frame == "body":  # pushed along the body axis, which keeps heading psi0
        body_axis = rov.rotation_matrix(psi0)[:2, axis]
        np.testing.assert_allclose(x[:2], x0[:2] + distance * body_axis, atol=1e-12)
    else:  # pushed along the inertial axis, whatever the heading
        np.testing.assert_allclose(x[:2], x0[:2] + distance * np.eye(2)[axis], atol=1e-12)
    expected_vel = np.zeros(3)
    expected_vel[axis] = speed
    np.testing.assert_allclose(x[3:], expected_vel, atol=1e-12)
    assert x[2] == pytest.approx(psi0, abs=1e-12)


def test_rov_constant_surge_and_yaw_rate_trace_a_circle() -> None:
    """Sway force m11 u_s r cancels the Coriolis term, so nu_b stays (u_s, 0, r)."""
    params = rov.ROVParams()
    u_s, r, psi0 = 0.6, 0.25, -0.4
    u = _thrusts_for(np.array([0.0, 46.0 * u_s * r, 0.0]), params)
    x0 = np.array([1.0, 2.0, psi0, u_s, 0.0, r])
    n, dt = 200, 0.05
    x = run(lambda s: rov.step(s, u, dt, params), x0, n)
    radius = u_s / r
    centre = x0[:2] + radius * np.array([-math.sin(psi0), math.cos(psi0)])
    psi = psi0 + r * n * dt
    assert np.hypot(*(x[:2] - centre)) == pytest.approx(radius, abs=1e-9)
    np.testing.assert_allclose(
        x[:2], centre + radius * np.array([math.sin(psi), -math.cos(psi)]), atol=1e-9
    )
    assert x[2] == pytest.approx(psi, abs=1e-12)
    np.testing.assert_allclose(x[3:], [u_s, 0.0, r], atol=1e-12)


def test_rov_body_model_conserves_kinetic_energy_without_input() -> None:
    params = rov.ROVParams()
    rng = np.random.default_rng(3)
    for _ in range(5):
        nu = rng.normal(size=3)
        C = rov.coriolis_matrix(nu, params)
        np.testing.assert_allclose(C, -C.T, atol=0.0)
    M = rov.mass_matrix(params)
    x0 = np.array([0.0, 0.0, 0.0, 0.5, -0.3, 0.4])
    x = run(lambda s: rov.step(s, np.zeros(4), 0.05, params), x0, 400)
    energy0, energy = 0.5 * x0[3:] @ M @ x0[3:], 0.5 * x[3:] @ M @ x[3:]
    assert abs(energy - energy0) < 1e-9 * energy0
    # The Coriolis terms really acted: the body velocity changed direction.
    assert np.linalg.norm(x[3:] - x0[3:]) > 0.1


@pytest.mark.parametrize(
    "params",
    [
        rov.ROVParams(),
        rov.ROVParams(frame="inertial_literal"),
        rov.ROVParams(B_variant="thesis_eq_4_4"),
    ],
    ids=["body", "inertial_literal", "body-eq-4.4"],
)
def test_rov_compiled_step_matches_rk4_of_dynamics(params: rov.ROVParams) -> None:
    x0 = np.array([0.3, -0.2, 1.1, 0.4, -0.25, 0.3])
    u = np.array([12.0, -7.0, 20.0, -15.0])  # two beyond the limits
    for n_sub in (1, 5):
        expected = rk4(lambda s: rov.dynamics(s, u, params), x0, 0.05 / n_sub, n_sub)
        got = rov.step(x0, u, 0.05, params, n_sub=n_sub)
        np.testing.assert_allclose(got, expected, rtol=1e-13, atol=1e-15)
    clipped = np.clip(u, params.u_min, params.u_max)
    np.testing.assert_array_equal(rov.dynamics(x0, u, params), rov.dynamics(x0, clipped, params))


# ---------------------------------------------------------------------------------------------
# Quadrotor (eq. 3.51-3.56, 4.10)
# ---------------------------------------------------------------------------------------------

EQ_4_10 = np.array(
    [
        [0.8704, 0.8704, 0.8704, 0.8704],
        [0, -0.1323, 0, 0.1323],
        [0.1323, 0, -0.1323, 0],
        [-0.1399, 0.1399, -0.1399, 0.1399],
    ]
)


def test_t03_quadrotor_effectiveness_is_1e_minus_4_eq_4_10() -> None:
    params = quadrotor.QuadrotorParams()
    B = quadrotor.effectiveness(params)
    np.testing.assert_allclose(1e4 * B, EQ_4_10, atol=1e-4)
    assert np.linalg.matrix_rank(B) == 4
    u_max = params.u_max
    np.testing.assert_array_equal(u_max, [52900.0] * 4)
    np.testing.assert_array_equal(params.u_min, [0.0] * 4)
    assert B[0, 0] * u_max[0] == pytest.approx(4.604, abs=5e-4)  # f_max (4.12)
    assert B[3, 1] * u_max[1] == pytest.approx(0.740, abs=5e-4)  # tau_max (4.12)
    assert np.linalg.cond(EQ_4_10) == pytest.approx(9.30, abs=5e-3)


def test_quadrotor_hover_command_holds_position() -> None:
    params = quadrotor.QuadrotorParams()
    u = quadrotor.hover_command(params)
    assert u == pytest.approx([25077.0] * 4, abs=0.5)  # M g / (4 k_t) = 25 077, Omega = 158.4
    x0 = np.zeros(16)
    x0[:3] = [0.3, -0.2, 1.0]
    x0[12:] = np.sqrt(u)
    assert x0[12] == pytest.approx(158.4, abs=0.05)
    x = run(lambda s: quadrotor.step(s, u, 0.001, params), x0, 2000)
    assert np.max(np.abs(x[:12] - x0[:12])) < 1e-9
    np.testing.assert_allclose(x[12:], x0[12:], atol=1e-12)


def _angular_momentum(x: FloatArray, params: quadrotor.QuadrotorParams) -> FloatArray:
    """Inertial angular momentum of body + rotors, R (I w + I_r w_R e_3)."""
    phi, theta, psi = x[3:6]
    R = Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()
    w_r = x[12] - x[13] + x[14] - x[15]
    h_body = np.array(params.inertia_diag) * x[9:12] + params.rotor_inertia * w_r * np.eye(3)[2]
    return R @ h_body


@pytest.mark.parametrize("inertia", ["thesis", "physical"])
def test_t09_torque_free_angular_momentum_is_conserved(inertia: str) -> None:
    """No thrust and no drag torque (kappa_t = kappa_d = 0), rotors spinning and accelerating."""
    u = np.array([100.0, 220.0, 50.0, 160.0]) ** 2

    def drift(gyro_signs: str) -> tuple[float, float]:
        params = quadrotor.QuadrotorParams(
            inertia=inertia,  # type: ignore[arg-type]
            kappa_t=0.0,
            kappa_d=0.0,
            gyro_signs=gyro_signs,  # type: ignore[arg-type]
        )
        x = np.zeros(16)
        x[3:6] = [0.1, -0.2, 0.3]
        x[9:12] = [0.4, -0.3, 0.6]
        x[12:] = [200.0, 150.0, 180.0, 120.0]
        L0 = _angular_momentum(x, params)
        worst = 0.0
        for _ in range(2000):
            x = quadrotor.step(x, u, 0.001, params)
            worst = max(worst, float(np.linalg.norm(_angular_momentum(x, params) - L0)))
        if gyro_signs == "physical":
            assert abs(x[4]) < 1.0  # pitch stayed away from the Euler singularity
        return worst, float(np.linalg.norm(L0))

    worst, size = drift("physical")
    assert worst < 1e-8
    worst_thesis, _ = drift("thesis")
    assert worst_thesis > 0.1 * size


@pytest.mark.parametrize("psi", [0.0, 0.4, -2.2, 3.0])
def test_t10_attitude_command_gives_g_phibar_and_g_thetabar(psi: float) -> None:
    phibar, thetabar = 0.7, -0.3
    phi, theta = attitude_command(phibar, thetabar, psi)
    # Small-angle form of (3.57) with T = M g: x_ddot = g (s_psi phi + c_psi theta), ...
    g = 9.81
    x_ddot = g * (math.sin(psi) * phi + math.cos(psi) * theta)
    y_ddot = g * (math.sin(psi) * theta - math.cos(psi) * phi)
    assert x_ddot == pytest.approx(g * phibar, abs=1e-12)
    assert y_ddot == pytest.approx(g * thetabar, abs=1e-12)
    # The plant agrees to first order in the tilt: scale the command by eps.
    params = quadrotor.QuadrotorParams()
    u = quadrotor.hover_command(params)
    eps = 1e-5
    x = np.zeros(16)
    x[3:6] = [eps * phi, eps * theta, psi]
    x[12:] = np.sqrt(u)
    acc = quadrotor.dynamics(x, u, params)[6:9]
    assert acc[0] / eps == pytest.approx(g * phibar, rel=1e-8)
    assert acc[1] / eps == pytest.approx(g * thetabar, rel=1e-8)
    assert abs(acc[2]) < 1e-8


def test_quadrotor_free_fall_and_ground() -> None:
    x0 = np.zeros(16)
    x0[:3] = [1.0, 2.0, 5.0]
    x = run(lambda s: quadrotor.step(s, np.zeros(4), 0.001), x0, 1000)
    np.testing.assert_allclose(x[:3], [1.0, 2.0, 5.0 - 9.81 / 2], atol=1e-11)
    assert x[8] == pytest.approx(-9.81, abs=1e-11)
    grounded = quadrotor.QuadrotorParams(ground=True)
    x0[2] = 1.0  # lands after sqrt(2/g) = 0.45 s
    x = run(lambda s: quadrotor.step(s, np.zeros(4), 0.001, grounded), x0, 1000)
    np.testing.assert_array_equal(x[2:3], [0.0])
    assert x[8] == 0.0
    np.testing.assert_array_equal(x[:2], [1.0, 2.0])


def test_quadrotor_rotor_lag_is_first_order() -> None:
    params = quadrotor.QuadrotorParams()
    u = np.array([1e4, 2e4, 3e4, 5.29e4])
    x = run(lambda s: quadrotor.step(s, u, 0.001, params), np.zeros(16), 60)
    expected = np.sqrt(u) * (1.0 - math.exp(-0.06 / 0.02))
    np.testing.assert_allclose(x[12:], expected, rtol=1e-8)
    instant = quadrotor.QuadrotorParams(rotor_dynamics=False)
    x = quadrotor.step(np.zeros(16), u, 0.001, instant)
    np.testing.assert_allclose(x[12:], np.sqrt(u), rtol=1e-15)


@pytest.mark.parametrize(
    "params",
    [
        quadrotor.QuadrotorParams(),
        quadrotor.QuadrotorParams(gyro_signs="thesis", inertia="physical"),
        quadrotor.QuadrotorParams(rotor_dynamics=False),
    ],
    ids=["default", "thesis-gyro-physical-inertia", "no-rotor-dynamics"],
)
def test_quadrotor_compiled_step_matches_rk4_of_dynamics(
    params: quadrotor.QuadrotorParams,
) -> None:
    rng = np.random.default_rng(7)
    u = np.array([-100.0, 3.0e4, 6.0e4, 1.5e4])  # two beyond the limits
    x0 = np.concatenate(
        [rng.normal(size=3), 0.3 * rng.normal(size=3), rng.normal(size=6), [150, 170, 130, 190]]
    )
    if not params.rotor_dynamics:
        x0[12:] = np.sqrt(np.clip(u, params.u_min, params.u_max))
    for n_sub in (1, 4):
        expected = rk4(lambda s: quadrotor.dynamics(s, u, params), x0, 0.002 / n_sub, n_sub)
        got = quadrotor.step(x0, u, 0.002, params, n_sub=n_sub)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-13)
    clipped = np.clip(u, params.u_min, params.u_max)
    np.testing.assert_array_equal(
        quadrotor.dynamics(x0, u, params), quadrotor.dynamics(x0, clipped, params)
    )


def test_quadrotor_parameter_options() -> None:
    assert quadrotor.QuadrotorParams().inertia_diag == (9.6e-3, 1.86e-3, 25.5e-3)
    assert quadrotor.QuadrotorParams(inertia="physical").inertia_diag == (9.6e-3, 18.6e-3, 25.5e-3)
    custom = quadrotor.QuadrotorParams(inertia=(1e-2, 1e-2, 2e-2))
    assert custom.inertia_diag == (1e-2, 1e-2, 2e-2)
    with pytest.raises(ValueError, match="inertia"):
        quadrotor.QuadrotorParams(inertia="round")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="gyro_signs"):
        quadrotor.QuadrotorParams(gyro_signs="ned")  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------
# Bad input (all plants)
# ---------------------------------------------------------------------------------------------

PLANTS = [
    pytest.param(diffdrive, 3, 2, id="diffdrive"),
    pytest.param(rov, 6, 4, id="rov"),
    pytest.param(quadrotor, 16, 4, id="quadrotor"),
]


@pytest.mark.parametrize(("module", "n_x", "n_u"), PLANTS)
@pytest.mark.parametrize("function", ["dynamics", "step"])
def test_bad_state_or_input_raises_value_error_naming_it(
    module: object, n_x: int, n_u: int, function: str
) -> None:
    call = getattr(module, function)
    args = (0.05,) if function == "step" else ()
    good_x, good_u = np.zeros(n_x), np.zeros(n_u)
    with pytest.raises(ValueError, match=rf"^x has shape \({n_x + 1},\), expected \({n_x},\)"):
        call(np.zeros(n_x + 1), good_u, *args)
    with pytest.raises(ValueError, match=r"^u has shape \(1, \d+\)"):
        call(good_x, np.zeros((1, n_u)), *args)
    bad_x = good_x.copy()
    bad_x[-1] = np.nan
    with pytest.raises(ValueError, match=r"^x must be finite"):
        call(bad_x, good_u, *args)
    bad_u = good_u.copy()
    bad_u[0] = np.inf
    with pytest.raises(ValueError, match=r"^u must be finite"):
        call(good_x, bad_u, *args)
    with pytest.raises(ValueError, match=r"^u must be an array of real numbers"):
        call(good_x, ["a"] * n_u, *args)
    if function == "step":
        with pytest.raises(ValueError, match=r"^dt must be"):
            call(good_x, good_u, -0.1)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: rov.ROVParams(m22=0.0), r"^m22 must be a positive finite number"),
        (lambda: rov.ROVParams(thrust_min=20.0), r"^thrust_min must be below thrust_max"),
        (lambda: rov.ROVParams(thruster_angles=(0.0,) * 3), r"^thruster_angles has shape \(3,\)"),
        (
            lambda: rov.ROVParams(thruster_positions=((0.0, math.inf),) * 4),
            r"^thruster_positions must be finite",
        ),
        (lambda: quadrotor.QuadrotorParams(tau_m=-0.02), r"^tau_m must be a positive finite"),
        (lambda: quadrotor.QuadrotorParams(kappa_t=-1.0), r"^kappa_t must be a finite number >= 0"),
        (lambda: quadrotor.QuadrotorParams(omega_max=-1.0), r"^omega_min must be below omega_max"),
        (
            lambda: quadrotor.QuadrotorParams(inertia=(1e-2, -1e-2, 2e-2)),
            r"^inertia must have 3 positive entries",
        ),
        (lambda: diffdrive.DiffDriveParams(r_d=math.nan), r"^r_d must be a positive finite"),
        (
            lambda: diffdrive.DiffDriveParams(wheel_speed_min=0.3),
            r"^wheel_speed_min must be below wheel_speed_max",
        ),
    ],
)
def test_bad_parameters_raise_value_error_naming_them(
    make: Callable[[], object], message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        make()
