"""The ROV LUMA task and its PD + feedforward controller (§3.2, §4.3; eq. 3.44, 4.8)."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from allocenvs.agents.classical import controller_for
from allocenvs.agents.classical.rov_pd import ROVPDController
from allocenvs.envs import attainable_box
from allocenvs.envs.rov import OBS_INDEX, TRAJECTORIES, ROVEnv
from allocenvs.plants import rov as plant

PRESETS = ("default", "thesis")


def _params(preset: str, **changes: Any) -> plant.ROVParams:
    """The env's preset plant (``Preset.plant``) with ``changes``."""
    return plant.ROVParams(**{**ROVEnv.PRESETS[preset].plant, **changes})


def _run(allocator: str, preset: str, trajectory: int, seconds: float = 60.0,
         gain_units: str = "acceleration", **kw: Any):  # fmt: skip
    """Closed loop over ``seconds``; per step: time, position error, psi error, VCE, scale, sat.

    The PD's gains in ``gain_units`` (the tests below are about the acceleration-units law,
    whose error obeys e'' + K_D e' + K_P e = 0; the thesis preset's own are force units, U-31).
    """
    env = gym.make("allocenvs:ROV-Alloc-v0", allocator=allocator, demand_bounds=None,
                   preset=preset, terminate_on_divergence=False, duration=seconds,
                   **kw)  # fmt: skip
    ctrl = controller_for(env, gain_units=gain_units)
    base = env.unwrapped
    obs, _ = base.reset(seed=0, options={"trajectory": trajectory})
    rows = []
    truncated = terminated = False
    while not (terminated or truncated):
        nu_d = ctrl.act(obs.astype(np.float64), None)
        obs, _, terminated, truncated, info = base.step(nu_d)
        scale = float(np.linalg.norm(info["nu"])) / max(float(np.linalg.norm(info["nu_d"])), 1e-12)
        rows.append((info["time"], info["tracking_error"], info["psi_error"], info["vce"], scale,
                     float(np.any(info["saturated"]))))  # fmt: skip
    return np.array(rows)


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


# ------------------------------------------------------------------ the task
@pytest.mark.parametrize("trajectory", [1, 2, 3])
def test_reference_converges_to_the_filtered_circle(trajectory: int) -> None:
    """chi_d tends to the steady response of H(s) = k1 k2/((s + k1)(s + k2)) to eq. (4.8).

    The circle A_n (cos 0.4t, sin 0.4t) enters held over each step, which is the sinusoid
    delayed by dt/2 (plus harmonics near 2 pi/dt that H attenuates to ~1e-3), so the
    steady chi_d is A_n |H(j0.4)| cos(0.4 (t - dt/2) + arg H(j0.4)); the transient decays as
    exp(-3t), nothing left after 20 s.  Without the half-step delay the error is 2e-2 m.
    """
    env = ROVEnv(trajectory=trajectory, control_dt=0.05, physics_dt=0.01)
    _, info = env.reset(seed=0)
    a_n, w, dt = TRAJECTORIES[trajectory], 0.4, env.dt
    # reference model from rest at 0: chi_d_ddot(0) = k1 k2 r(0) (18 A_n in x)
    np.testing.assert_allclose(info["reference_acceleration"], [18 * a_n, 0.0, 0.5], rtol=1e-12)
    H = 18.0 / ((1j * w) ** 2 + 9.0 * (1j * w) + 18.0)
    for k in range(1, 1200):
        *_, info = env.step(np.zeros(4))
        t = k * dt
        if t < 20.0:
            continue
        z = a_n * H * np.exp(1j * w * (t - dt / 2))
        want = np.array([z.real, z.imag])
        np.testing.assert_allclose(info["reference"][:2], want, atol=3e-3)
        # the rate also carries the hold's sawtooth ripple (~k1 k2 A_n w dt^2 / 4 = 2e-3)
        np.testing.assert_allclose(info["reference_rate"][:2], w * np.array([-z.imag, z.real]),
                                   atol=6e-3)  # fmt: skip
        # chi_d_ddot, read just after r steps (U-08), is not the smooth -w^2 chi_d: it
        # carries the jump k1 k2 (r_k - r_(k-1)); check it against (3.43) itself
        want_dd = -9.0 * info["reference_rate"][:2] + 18.0 * (
            info["reference_input"][:2] - info["reference"][:2]
        )
        np.testing.assert_allclose(info["reference_acceleration"][:2], want_dd, atol=1e-9)
        assert info["reference"][2] == pytest.approx(1.0, abs=1e-3)
    # psi: Table 4.9's poles (1, 0.5) from rest at 0 under the constant psi_r = 1 (a step, so
    # the hold is exact): psi_d(t) = 1 - (k1 e^(-k2 t) - k2 e^(-k1 t)) / (k1 - k2), analytic
    env.reset(seed=0)
    for k in range(1, 100):
        *_, info = env.step(np.zeros(4))
        t = k * dt
        want = 1.0 - (1.0 * math.exp(-0.5 * t) - 0.5 * math.exp(-1.0 * t)) / 0.5
        assert info["reference"][2] == pytest.approx(want, abs=1e-9), t


@pytest.mark.parametrize("preset", PRESETS)
def test_effectiveness_is_the_thruster_geometry(preset: str) -> None:
    """B's column i is thruster i's unit force and its moment r_i x d_i about the centre, from
    the positions and angles of the plant parameters (Table 4.7), computed here; and the plant
    responds to it: from rest, one thruster accelerates the body as M^-1 B e_i f."""
    env = ROVEnv(preset=preset)
    p = env.params
    cols = []
    for (x, y), a in zip(p.thruster_positions, p.thruster_angles, strict=True):
        d = np.array([math.cos(a), math.sin(a), 0.0])
        cols.append([d[0], d[1], np.cross([x, y, 0.0], d)[2]])
    np.testing.assert_allclose(env.effectiveness_matrix(), np.array(cols).T, rtol=1e-12,
                               atol=1e-15)  # fmt: skip
    M = np.diag([p.m11, p.m22, p.m33])
    for i in range(4):
        env.reset(seed=0)
        u = np.zeros(4)
        u[i] = 10.0
        *_, info = env.step(u)  # 1 ms from rest: drag and Coriolis are O(dt) there
        acc = info["eta_dot"] / env.dt  # psi = 0: body and inertial axes agree
        np.testing.assert_allclose(acc, np.linalg.solve(M, np.array(cols[i]) * 10.0),
                                   rtol=2e-2, atol=1e-6)  # fmt: skip


@pytest.mark.parametrize("preset", PRESETS)
def test_observation_layout_matches_info_and_plant(preset: str) -> None:
    env = ROVEnv(preset=preset, trajectory="random")
    obs, info = env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(30):
        obs, _, _, _, info = env.step(rng.uniform(-10, 16, 4).astype(np.float32))
    x = info["state"]
    params = _params(preset)
    eta_dot = plant.pose_rate(x, params)
    o = obs.astype(np.float64)
    np.testing.assert_allclose(o[OBS_INDEX["eta"]][:2], x[:2], rtol=1e-6)
    assert o[2] == pytest.approx(math.remainder(x[2], 2 * math.pi), abs=1e-6)
    np.testing.assert_allclose(o[OBS_INDEX["eta_dot"]], eta_dot, rtol=1e-5, atol=1e-7)
    nu_b = plant.rotation_matrix(x[2]).T @ eta_dot
    np.testing.assert_allclose(o[OBS_INDEX["nu_b"]], nu_b, rtol=1e-5, atol=1e-7)
    if preset == "default":
        np.testing.assert_allclose(nu_b, x[3:], atol=1e-12)
    np.testing.assert_allclose(o[OBS_INDEX["reference"]], info["reference"], rtol=1e-6)
    np.testing.assert_allclose(o[OBS_INDEX["reference_rate"]], info["reference_rate"], rtol=1e-6)
    np.testing.assert_allclose(
        o[OBS_INDEX["reference_acceleration"]], info["reference_acceleration"], rtol=1e-6
    )
    err = info["reference"] - x[:3]
    err[2] = math.remainder(err[2], 2 * math.pi)
    np.testing.assert_allclose(o[OBS_INDEX["error"]], err, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(o[OBS_INDEX["error_rate"]], info["reference_rate"] - eta_dot,
                               rtol=1e-5, atol=1e-6)  # fmt: skip
    assert info["tracking_error"] == pytest.approx(math.hypot(*err[:2]))
    assert info["psi_error"] == pytest.approx(err[2])
    expected = env.dt * math.exp(-(err[0] ** 2 + err[1] ** 2) - err[2] ** 2)
    assert info["reward_terms"]["tracking"] == pytest.approx(expected, rel=1e-5)


def test_reset_is_deterministic_and_random_tasks_differ() -> None:
    env = ROVEnv(trajectory="random")
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    c, _ = env.reset(seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    # the reference model starts at rest at the random pose; psi_r is within half a turn
    _, info = env.reset(seed=8)
    np.testing.assert_allclose(info["reference"], info["state"][:3])
    assert abs(info["reference_input"][2] - info["state"][2]) <= math.pi


def test_arguments_are_checked() -> None:
    with pytest.raises(ValueError, match="trajectory"):
        ROVEnv(trajectory=4)
    with pytest.raises(ValueError, match="preset"):
        ROVEnv(preset="physical")
    # params with B_variant: the override replaces that field of params (the plant rule of
    # allocenvs.envs._base), the other fields stay params'
    env = ROVEnv(B_variant="thesis_eq_4_4", params=plant.ROVParams(m11=50.0))
    assert env.params.B_variant == "thesis_eq_4_4" and env.params.m11 == 50.0
    np.testing.assert_allclose(env.effectiveness_matrix(), plant.B_THESIS_EQ_4_4)
    with pytest.raises(TypeError, match="params must be a ROVParams"):
        ROVEnv(params={"frame": "body"})
    env = ROVEnv(preset="thesis", B_variant="thesis_eq_4_4")
    np.testing.assert_allclose(env.effectiveness_matrix(), plant.B_THESIS_EQ_4_4)
    assert env.params.frame == "inertial_literal"


def test_thesis_allocator_preset_is_table_4_9() -> None:
    wls = gym.make("allocenvs:ROV-Alloc-v0", allocator="wls", preset="thesis")
    alloc = wls.get_wrapper_attr("allocator")
    np.testing.assert_allclose(alloc.Wv, np.diag([10.0, 10.0, 25.0]))
    np.testing.assert_allclose(alloc.Wu, np.eye(4))
    assert alloc.gamma == 1e3
    pdip = gym.make("allocenvs:ROV-Alloc-v0", allocator="pdip", preset="thesis")
    alloc = pdip.get_wrapper_attr("allocator")
    assert alloc.gamma == 1e3 and alloc.tol == 1e-4


# ------------------------------------------------------------ the controller
@pytest.mark.parametrize("preset", PRESETS)
def test_output_law_linearises_exactly(preset: str) -> None:
    """With tau = nu_d the plant's eta_ddot equals nu_bar (eq. 3.44, I-18).

    eta_ddot is taken independently, by differentiating the plant's pose rate along
    its own dynamics (central difference).
    """
    params = _params(preset)
    ctrl = ROVPDController(params)
    B = plant.effectiveness(params)
    big = _params(preset, thrust_min=-1e9, thrust_max=1e9)
    rng = np.random.default_rng(1)
    for _ in range(20):
        x = rng.normal(size=6)
        eta_dot = plant.pose_rate(x, params)
        obs = np.zeros(24)
        obs[0:3] = x[:3]
        obs[3:6] = eta_dot
        obs[6:9] = plant.rotation_matrix(x[2]).T @ eta_dot
        obs[15:24] = rng.normal(size=9)
        nu_bar = obs[15:18] + ctrl.K_P * obs[18:21] + ctrl.K_D * obs[21:24]
        nu_d = ctrl.act(obs, None)
        u = np.linalg.pinv(B) @ nu_d
        h = 1e-6
        xp = x + h * plant.dynamics(x, u, big)
        xm = x - h * plant.dynamics(x, u, big)
        eta_ddot = (plant.pose_rate(xp, big) - plant.pose_rate(xm, big)) / (2 * h)
        np.testing.assert_allclose(eta_ddot, nu_bar, rtol=1e-6, atol=1e-6)


def test_sampled_pd_is_unstable_at_the_thesis_period_and_stable_at_1_ms() -> None:
    """K_D dt > 2: held at 0.05 s the PD overshoots; run at the physics rate it is stable (D-01).

    Independent answer: the sampled double integrator x+ = x + dt v + dt^2/2 a,
    v+ = v + dt a under a = -K_P x - K_D v has spectral radius 2.0 (x, y) and 3.7
    (psi) at dt = 0.05, and below 1 at dt = 0.001.
    """

    def radius(kp: float, kd: float, dt: float) -> float:
        A = np.array([[1 - kp * dt**2 / 2, dt - kd * dt**2 / 2], [-kp * dt, 1 - kd * dt]])
        return float(max(abs(np.linalg.eigvals(A))))

    assert radius(30, 60, 0.05) > 1.9 and radius(30, 95, 0.05) > 3.5
    assert radius(30, 60, 0.001) < 1 and radius(30, 95, 0.001) < 1
    big = _params("default", thrust_min=-1e9, thrust_max=1e9)
    env = gym.make("allocenvs:ROV-Alloc-v0", allocator="pinv", demand_bounds=None, params=big,
                   control_dt=0.05, physics_dt=0.01)  # fmt: skip
    ctrl = controller_for(env)
    obs, _ = env.reset(seed=0)
    for k in range(100):  # noqa: B007 (k is read after the loop)
        obs, _, terminated, _, _ = env.step(ctrl.predict(obs)[0])
        if terminated:
            break
    assert terminated and k < 60
    rows = _run("pinv", "default", 1, seconds=5.0, params=big)
    assert len(rows) == 5000 and rows[:, 1].max() < 0.01  # 1 ms: it tracks


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("trajectory", [1, 2, 3])
def test_unbounded_thrusters_track_closely(preset: str, trajectory: int) -> None:
    """Ideal actuators at 1 ms: near-exact tracking.

    The feedback linearisation makes the error obey e'' + K_D e' + K_P e = 0 from
    e(0) = e'(0) = 0, so it stays zero in continuous time.  What is left is the hold of
    the feedforward: within a step the filter runs with r held, so chi_d has the jerk
    -k1 k2 chi_d_dot that a held chi_d_ddot misses, an acceleration error of
    k1 k2 |chi_d_dot| dt / 2, so the steady error is about
    k1 k2 A_n w |H(jw)| dt / (2 |K_P - w^2 + j w K_D|) (0.26 mm for A_n = 2.8, dt = 1 ms),
    and the start's kick, which the slow error pole (-0.51 1/s) carries for a few seconds.
    """
    big = _params(preset, thrust_min=-1e9, thrust_max=1e9)
    rows = _run("pinv", preset, trajectory, seconds=30.0, params=big)
    t, e, epsi = rows[:, 0], rows[:, 1], rows[:, 2]
    assert len(t) == 30000
    w, dt, a_n = 0.4, 1e-3, TRAJECTORIES[trajectory]
    H = 18.0 / ((1j * w) ** 2 + 9.0 * (1j * w) + 18.0)
    e_hold = 18.0 * a_n * w * abs(H) * dt / (2 * abs(30.0 - w**2 + 1j * w * 60.0))
    assert _rms(e[t > 5]) < 1e-3
    assert _rms(e[t > 20]) < 1.2 * e_hold
    assert _rms(epsi[t > 5]) < 1e-4


# ------------------------------------------- real limits, trajectory 1 (thesis plant)
def test_unallocated_run_on_chi_d1_tracks_but_saturates_where_the_circle_is_unattainable() -> None:
    """§4.3 says the vehicle tracks chi_d1 without allocation and without saturating.  At 1 ms
    it tracks (a few cm), but it cannot avoid saturation, for two reasons checked here
    independently of the simulation:

    * the reference model's start: from rest it demands chi_d_ddot(0) = 18 A_n = 37.8 m/s^2,
      M chi_d_ddot = 1.7 kN in x, and still more than the attainable f_x after 1 s;
    * the circle itself: its steady wrench (M A_n w^2 along the radius, no yaw moment) lies
      outside the attainable set on part of every lap (HiGHS: no u in [-10, 16]^4 with
      B u = that wrench), e.g. 20 N of -y force needs the four thrusters near -10 N, where
      the moment cannot be balanced.
    """
    from scipy.optimize import linprog

    env = ROVEnv(preset="thesis")
    B, (lo_u, hi_u) = env.effectiveness_matrix(), env.actuator_limits
    _, hi = attainable_box(B, lo_u, hi_u)
    m = np.array([46.0, 61.0])
    start = m * np.abs(env.reset(seed=0)[1]["reference_acceleration"][:2])
    assert start[0] * np.exp(-3.0) > hi[0]  # (the feedforward decays no faster than e^-3t)
    theta = np.linspace(0, 2 * np.pi, 72, endpoint=False)
    a = TRAJECTORIES[1] * 0.4**2
    unattainable = 0
    for th in theta:
        wrench = np.array([-m[0] * a * np.cos(th), -m[1] * a * np.sin(th), 0.0])
        res = linprog(np.zeros(4), A_eq=B, b_eq=wrench, bounds=list(zip(lo_u, hi_u, strict=True)))
        unattainable += res.status == 2
    assert 0.1 < unattainable / theta.size < 0.9
    rows = _run("pinv", "thesis", 1, seconds=40.0)
    t, e, sat = rows[:, 0], rows[:, 1], rows[:, 5]
    assert sat[t < 1].mean() == 1.0
    assert 0.1 < sat[t > 20].mean() < 0.9
    assert _rms(e[t > 20]) < 0.05


def _unattainable_fraction(B: Any, lo: Any, hi: Any, radius: float, body: bool) -> float:
    """The share of a steady lap of the thesis circle whose wrench no ``u`` in the box gives."""
    from scipy.optimize import linprog

    m11, m22, m33 = 46.0, 61.0, 30.5
    w, psi = 0.4, 1.0
    c, s = math.cos(psi), math.sin(psi)
    J = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out = 0
    theta = np.linspace(0, 2 * np.pi, 120, endpoint=False)
    for th in theta:
        acc = -(w**2) * radius * np.array([math.cos(th), math.sin(th), 0.0])
        vel = w * radius * np.array([-math.sin(th), math.cos(th), 0.0])
        if body:  # heading held at psi_r, r = 0: M J^T a plus the Munk moment (m22 - m11) u v
            u_s, v_s, _ = J.T @ vel
            wrench = np.diag([m11, m22, m33]) @ (J.T @ acc)
            wrench[2] += (m22 - m11) * u_s * v_s
        else:
            wrench = np.array([m11, m22, m33]) * acc
        res = linprog(np.zeros(4), A_eq=B, b_eq=wrench, bounds=list(zip(lo, hi, strict=True)))
        out += res.status == 2
    return out / theta.size


def test_the_larger_circles_are_out_of_reach_on_much_of_each_lap_more_so_in_the_body_frame() -> (
    None
):
    """Why the classical controller loses chi_d2 and chi_d3 on the default (body-frame) plant
    (docs/departures.md, D-01), checked with HiGHS apart from the simulation: the steady
    wrench of the circle is unattainable on a large share of each lap, and the body frame's
    Munk moment ((m22 - m11) u v, absent from the thesis' inertial plant) makes it worse."""
    env = ROVEnv()
    B, (lo, hi) = env.effectiveness_matrix(), env.actuator_limits
    shares = {
        (k, body): _unattainable_fraction(B, lo, hi, TRAJECTORIES[k], body)
        for k in (1, 2, 3)
        for body in (False, True)
    }
    for body in (False, True):
        assert 0.0 < shares[1, body] < shares[2, body] < shares[3, body]
    for k in (2, 3):
        assert shares[k, True] > shares[k, False] + 0.1
    assert shares[3, True] > 0.5


@pytest.mark.parametrize("allocator", ["wls", "simplex", "pdip"])
def test_allocators_track_chi_d1_with_real_limits(allocator: str) -> None:
    """The allocators the thesis reports tracking chi_d1 do, on the thesis plant at 1 ms.

    Where the circle is unattainable (test above) each gives up something else: WLS, with
    the yaw weighted most (eq. 4.9), the position a little; the LP, which weighs every axis
    alike, the heading.  Bounds: 5 cm of position, 0.1 rad of heading, after 20 s.
    """
    rows = _run(allocator, "thesis", 1, seconds=40.0)
    t, e, epsi = rows[:, 0], rows[:, 1], rows[:, 2]
    assert _rms(e[t > 20]) < 0.05
    assert _rms(epsi[t > 20]) < 0.1


def test_dca_keeps_the_direction_and_lags_chi_d1() -> None:
    """The DCA scales the whole demand down to what is attainable, so while the start's demand
    is far out of reach every axis gets the same small fraction of its PD: it is the slowest
    to converge (thesis: it tracks chi_d1 smoothly).  Compared with WLS on the same run.
    """
    dca = _run("dca", "thesis", 1, seconds=30.0)
    wls = _run("wls", "thesis", 1, seconds=30.0)
    t = dca[:, 0]
    assert _rms(dca[t > 10, 1]) > 5 * _rms(wls[t > 10, 1])
    assert np.median(dca[t > 10, 4]) < 0.5  # the demand stays mostly out of reach
