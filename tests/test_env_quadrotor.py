"""QuadrotorEnv and its backstepping controller: tracking, the dissertation's allocator findings.

Closed-loop runs are 10 s at 1 kHz (10 000 steps, the thesis run) with the raw
controller demand (``demand_bounds=None``, as in the thesis); a run that
diverges ends early (``terminate_on_divergence``), which is both the assertion
and the saving.  Bounds are set from the dynamics, not from our own output:
see each test.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from scipy.linalg import expm

import allocenvs  # noqa: F401  (registers the ids)
from agents.classical import controller_for
from agents.classical.quadrotor_backstepping import QuadrotorController
from allocenvs.envs.quadrotor import OBS_INDEX, QuadrotorEnv
from allocenvs.plants import quadrotor as plant

REF = slice(OBS_INDEX["reference"].start, OBS_INDEX["reference_acceleration"].stop)


def filtered(r: np.ndarray, k: float, dt: float) -> np.ndarray:
    """Independent oracle for eq. (3.41)-(3.43) at k1 = k2 = k: exact ZOH, read before each step."""
    A = np.array([[-2 * k, 1.0, 0.0], [-k * k, 0.0, k * k], [0.0, 0.0, 0.0]])
    E = expm(A * dt)
    x = np.zeros((r.shape[1], 2))
    out = np.empty((r.shape[0], 3 * r.shape[1]))
    for j, rj in enumerate(r):
        d1 = -2 * k * x[:, 0] + x[:, 1]
        out[j] = np.concatenate([x[:, 0], d1, -2 * k * d1 + k * k * (rj - x[:, 0])])
        x = x @ E[:2, :2].T + np.outer(rj, E[:2, 2])
    return out


STEPS = 10_000  # 10 s at 1 kHz
TRANSIENT = 2_000  # the first 2 s: the reference model starts at rest, ẍ_d(0) = k^2


def closed_loop(
    trajectory: int | str = 1,
    allocator: str | None = "none",
    preset: str = "default",
    params: plant.QuadrotorParams | None = None,
    steps: int = STEPS,
    seed: int = 0,
) -> dict[str, np.ndarray | bool | int]:
    """Run the controller on the env; return the per-step metrics and how the episode ended."""
    env = gym.make("allocenvs:Quadrotor-Alloc-v0", allocator=allocator, preset=preset,
                   demand_bounds=None, trajectory=trajectory, params=params,
                   terminate_on_divergence=True)  # fmt: skip
    ctrl = controller_for(env)
    obs, _ = env.reset(seed=seed)
    vce, de, err, zero = [], [], [], 0
    terminated = False
    for _ in range(steps):
        action, _ = ctrl.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        vce.append(info["vce"])
        de.append(info["de"])
        err.append(info["tracking_error"])
        zero += int(not np.any(info["u"]))
        if terminated or truncated:
            break
    return {"vce": np.array(vce), "de": np.array(de), "err": np.array(err),
            "terminated": terminated, "u_zero": zero}  # fmt: skip


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2)))


# ---------------------------------------------------------------- tracking
@pytest.mark.parametrize("trajectory", [1, 2, 3])
def test_unbounded_actuators_track_every_trajectory(trajectory: int) -> None:
    """With rotor speeds up to 1e4 rad/s (u_max = 1e8) the loop tracks all three references.

    Only ``Omega^2 >= 0`` remains as a limit (physical).  The outer PD loop
    (k_p = 0.25, k_d = 0.4 with ẍ = g phibar: poles -0.78 and -3.14) carries
    the feedforward ẍ_d/g through the 30-50 rad/s attitude filters and the
    inner loop, whose lag leaves a few centimetres of error on the moving
    reference: 0.08 m after the 2 s transient is 4 % of the 2 m path and
    fails for a loop without feedforward or with a wrong sign.
    """
    run = closed_loop(trajectory, "none", params=plant.QuadrotorParams(omega_max=1e4))
    assert not run["terminated"] and len(run["err"]) == STEPS
    assert rms(run["err"][TRANSIENT:]) < 0.08
    assert run["err"][TRANSIENT:].max() < 0.15


def test_lp_tracks_trajectory_1_with_the_real_limits() -> None:
    """The LP is robust (§4.4): rms 0.05 m, well below the 0.1 m of unmanaged saturation.

    0.07 m: the LP keeps the demanded direction within DE 0.1 while saturated,
    so it tracks at least as well as the unsaturated loop after its transient.
    """
    run = closed_loop(1, "simplex", preset="thesis")
    assert not run["terminated"]
    assert rms(run["err"]) < 0.07
    assert run["vce"].max() < 2.0  # thesis 7.52 (its average 3.19 is not reached; docstring)
    assert run["de"].max() < 0.15


def test_dca_returns_the_null_vector_so_de_max_is_one() -> None:
    """u_min = 0 is on the boundary: any negative entry of B^-1 nu_d gives a = 0, u = 0 (§2.1)."""
    run = closed_loop(1, "dca", preset="thesis")
    assert run["u_zero"] > 0
    assert run["de"].max() == pytest.approx(1.0, abs=1e-12)  # Tables 4.15-4.17: DE max = 1
    assert not run["terminated"]  # and it survives (thesis: it does on trajectories 1 and 2)


@pytest.mark.parametrize("trajectory", [2, 3])
def test_unmanaged_saturation_diverges_on_trajectories_2_and_3(trajectory: int) -> None:
    """The thesis' finding, on its plant (Table 4.13's inertia, the printed gyroscopic signs)."""
    run = closed_loop(trajectory, "none", preset="thesis")
    assert run["terminated"] and len(run["err"]) < STEPS


@pytest.mark.parametrize("allocator", ["wls", "pdip"])
def test_qp_allocators_fail_in_raw_units_and_track_when_normalised(allocator: str) -> None:
    """I-33: with Wu = I on u = Omega^2, ||u||^2 (~2.5e9 at hover) swamps the demand term.

    The thesis' "not able to handle saturation": the vehicle falls.  With
    ``Wu = 1/u_max`` (the default preset) the same solver tracks like the LP.
    """
    failed = closed_loop(1, allocator, preset="thesis")
    assert failed["terminated"] and len(failed["err"]) < STEPS
    assert (
        failed["vce"].min() > plant.QuadrotorParams().mass * 9.81
    )  # shortfall > weight, every step
    tracked = closed_loop(1, allocator, preset="default")
    assert not tracked["terminated"]
    assert rms(tracked["err"]) < 0.07


# ------------------------------------------------------------------ plant
@pytest.mark.parametrize("rotor_dynamics", [True, False])
def test_hover_command_from_hover_state_stays_put(rotor_dynamics: bool) -> None:
    env = QuadrotorEnv(rotor_dynamics=rotor_dynamics)
    u = plant.hover_command(env.params)
    x0 = np.zeros(16)
    x0[2] = 1.0
    x0[12:] = np.sqrt(u)
    obs, _ = env.reset(seed=0, options={"initial_state": x0})
    np.testing.assert_array_equal(obs[:16], x0.astype(np.float32))
    for _ in range(1000):
        _, _, terminated, _, info = env.step(u)
    assert not terminated
    np.testing.assert_allclose(info["state"][:12], x0[:12], atol=1e-9)
    np.testing.assert_allclose(info["state"][12:], x0[12:], rtol=1e-12)
    assert info["nu"][0] == pytest.approx(env.params.mass * env.params.g, rel=1e-12)


def test_physics_sub_steps_hold_the_command() -> None:
    env = QuadrotorEnv(control_dt=4e-3, physics_dt=1e-3)
    env.reset(seed=0)
    u = np.array([30000.0, 20000.0, 26000.0, 24000.0])
    info = env.step(u)[4]
    expected = plant.step(np.zeros(16), u, 4e-3, env.params, n_sub=4)
    np.testing.assert_array_equal(info["state"], expected)
    with pytest.raises(ValueError, match="physics_dt must divide control_dt"):
        QuadrotorEnv(control_dt=1e-3, physics_dt=3e-4)


def test_plant_options_reach_the_params() -> None:
    env = QuadrotorEnv(rotor_dynamics=False, inertia="physical", gyro_signs="thesis")
    p = env.params
    assert (p.rotor_dynamics, p.inertia, p.gyro_signs) == (False, "physical", "thesis")
    np.testing.assert_allclose(1e4 * env.effectiveness_matrix()[0], 0.8704)
    np.testing.assert_allclose(env.actuator_limits[1], 52900.0)


# -------------------------------------------------------------- reference
@pytest.mark.parametrize(("trajectory", "k"), [(1, 3.0), (2, 4.0), (3, 5.0)])
def test_reference_is_eq_4_14_through_the_reference_model(trajectory: int, k: float) -> None:
    env = QuadrotorEnv(trajectory=trajectory)
    obs, info = env.reset(seed=0)
    assert obs[OBS_INDEX["k_att"]] == info["attitude_filter_bandwidth"] == 10 * k
    t = np.arange(300) * env.dt
    r = np.column_stack([np.cos(2 * np.pi * t / 3), np.sin(np.pi * t / 3), 1 + 0 * t, 0 * t])
    expected = filtered(r, k, env.dt)
    u = plant.hover_command()
    for j in range(300):
        row = expected[j]
        d = row[:4]
        np.testing.assert_allclose(obs[REF], row.astype(np.float32), rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(info["reference"], d, rtol=1e-12, atol=1e-14)
        state = info["state"]
        np.testing.assert_allclose(obs[28:32], (d - state[[0, 1, 2, 5]]), atol=1e-6)
        obs, _, _, _, info = env.step(u)
    assert env.observation_space.shape[0] == 33


def test_reference_table_extends_past_the_first_chunk() -> None:
    """The table is computed in chunks; the filter state carries over the seam."""
    n = 10_050
    t = np.arange(n) * 1e-3
    r = np.column_stack([np.cos(2 * np.pi * t / 3), np.sin(np.pi * t / 3), np.ones(n), 0 * t])
    expected = filtered(r, 3.0, 1e-3)
    env = QuadrotorEnv(terminate_on_divergence=False, duration=20.0)
    obs, _ = env.reset(seed=0)
    u = np.zeros(4)
    for j in range(n - 1):
        obs = env.step(u)[0]
        if j >= 9_990:
            np.testing.assert_allclose(obs[REF], expected[j + 1], rtol=1e-6, atol=1e-6)


def test_random_references_are_seeded_and_tracked() -> None:
    a = QuadrotorEnv(trajectory="random")
    b = QuadrotorEnv(trajectory="random")
    oa, ia = a.reset(seed=3)
    ob, _ = b.reset(seed=3)
    np.testing.assert_array_equal(oa, ob)
    assert ia["reference"] == pytest.approx(ia["state"][[0, 1, 2, 5]])  # filters start at chi(0)
    run = closed_loop("random", "wls", steps=3000, seed=3)
    assert not run["terminated"] and rms(run["err"]) < 0.1


def test_reward_terms_and_divergence_limits() -> None:
    env = QuadrotorEnv()
    env.reset(seed=0)
    obs, reward, _, _, info = env.step(np.zeros(4))
    terms = info["reward_terms"]
    assert set(terms) == {"tracking"}
    e_psi = obs[OBS_INDEX["error"]][3]
    expected = env.dt * np.exp(-(info["tracking_error"] ** 2) - 0.1 * e_psi**2)
    assert reward == pytest.approx(expected) and 0 < reward <= env.dt
    x0 = np.zeros(16)
    x0[4] = 1.6  # pitch past pi/2
    env.reset(seed=0, options={"initial_state": x0})
    assert env.step(np.zeros(4))[2]
    lenient = QuadrotorEnv(terminate_on_divergence=False)
    assert QuadrotorEnv(preset="thesis").terminate_on_divergence is False
    lenient.reset(seed=0, options={"initial_state": x0})
    assert not lenient.step(np.zeros(4))[2]
    with pytest.raises(TypeError, match="unknown reset options"):
        env.reset(options={"trajectroy": 2})


def test_controller_keeps_one_state_per_env_and_resets_on_episode_start() -> None:
    env = QuadrotorEnv()
    obs, _ = env.reset(seed=0)
    ctrl = QuadrotorController()
    batch = np.stack([obs, obs])
    first, _ = ctrl.predict(batch, episode_start=np.array([True, True]))
    np.testing.assert_array_equal(first[0], first[1])
    for _ in range(50):
        ctrl.predict(batch)
    again, _ = ctrl.predict(batch, episode_start=np.array([True, False]))
    np.testing.assert_array_equal(again[0], first[0])
    assert not np.array_equal(again[1], first[1])  # the filters and integrals moved on
    with pytest.raises(ValueError, match="layout"):
        ctrl.predict(obs[:20])
