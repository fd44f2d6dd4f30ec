"""The quadrotor's readings of §4.4 (issue 18): the literal altitude law of the thesis preset,
the VCE on the realised rotor thrust, the ``quad_*`` scenarios in the reproduction.

The oracles are physical: the printed law (3.60) and I-35's at a known state, the
rotor lag's first-order solution and the thrust law ``T = k_t sum Omega^2`` (3.51).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import allocenvs  # noqa: F401  (registers the ids)
from allocenvs.agents.classical import controller_for
from allocenvs.agents.quad_readings import closeness, quadrotor_scenarios
from allocenvs.agents.reproduce import reproduce
from allocenvs.agents.rotor_vce import RotorVCE
from allocenvs.agents.runs import RunSpec, run
from allocenvs.envs.quadrotor import OBS_INDEX, QuadrotorEnv

QUAD = "allocenvs:Quadrotor-Alloc-v0"


def _thrust_at(preset: str, phi: float, **gains: Any) -> float:
    """The controller's thrust demand hovering at the reference height with roll ``phi``."""
    env = gym.make(QUAD, preset=preset, allocator="dca")
    ctrl = controller_for(env, **gains)
    obs = np.zeros(33)
    obs[OBS_INDEX["position"].start + 2] = 1.0
    obs[OBS_INDEX["euler"].start] = phi
    obs[OBS_INDEX["reference"].start + 2] = 1.0  # z_d = z: no error, no acceleration
    obs[OBS_INDEX["k_att"]] = 30.0
    return float(ctrl.act(obs, ctrl.initial_state())[0])


@pytest.mark.parametrize("phi", [0.0, 0.4])
def test_thesis_preset_flies_the_printed_altitude_law(phi: float) -> None:
    """(3.60) as printed: T = z_d'' + 0.25 e_z + 0.4 e_z' + M g, no division by the tilt
    (D-07); the default preset and ``altitude_law="tilt_compensated"`` divide (I-35)."""
    p = QuadrotorEnv(preset="thesis").params
    weight = p.mass * p.g
    assert _thrust_at("thesis", phi) == pytest.approx(weight, rel=1e-12)
    tilted = weight / math.cos(phi)
    assert _thrust_at("default", phi) == pytest.approx(tilted, rel=1e-12)
    assert _thrust_at("thesis", phi, altitude_law="tilt_compensated") == pytest.approx(
        tilted, rel=1e-12
    )
    # RunSpec.gains reaches the controller: the two laws give different runs
    spec = RunSpec("Quadrotor-Alloc-v0", "thesis", "dca", 1, duration=0.3, log=False)
    other = RunSpec("Quadrotor-Alloc-v0", "thesis", "dca", 1, duration=0.3, log=False,
                    gains={"altitude_law": "tilt_compensated"})  # fmt: skip
    assert run(spec).row["final_error"] != run(other).row["final_error"]


def test_rotor_thrust_follows_the_first_order_lag_from_rest() -> None:
    """One held command from Omega(0) = 0: Omega(dt) = sqrt(u) (1 - exp(-dt/tau_m)) (3.55,
    K_m = 1), and the realised nu is (3.51) on those speeds, not B u."""
    env = QuadrotorEnv(preset="thesis")
    env.reset(seed=0)
    p = env.params
    u = np.array([1.0e4, 2.0e4, 3.0e4, 4.0e4])
    env.step(u)  # the raw plant: the action is u
    w = np.sqrt(u) * (1.0 - math.exp(-env.control_dt / p.tau_m))
    q = w * w
    kt, kd, lkt = p.kappa_t, p.kappa_d, p.arm_length * p.kappa_t
    expected = [kt * q.sum(), lkt * (q[3] - q[1]), lkt * (q[0] - q[2]),
                kd * (q[1] + q[3] - q[0] - q[2])]  # fmt: skip
    # RK4 (one 1 ms step) truncates exp(-x), x = dt/tau_m = 0.05, by about x^5/120: relative
    # to 1 - exp(-x) that is 5e-8 in Omega, twice that in Omega^2
    x = env.control_dt / p.tau_m
    rtol = 1.5 * 2 * (x**5 / 120) / (1.0 - math.exp(-x))
    np.testing.assert_allclose(env.rotor_thrust, expected, rtol=rtol, atol=0)
    assert rtol < 2e-7
    # the command's thrust is ~400x larger: the lag is what the realised VCE sees
    assert env.last_step.nu[0] > 100 * env.rotor_thrust[0]


def test_rotor_vce_equals_the_command_vce_without_rotor_lag() -> None:
    """With ``rotor_dynamics=False`` the rotors are at sqrt(u) at once, so B Omega^2 = B u and
    the two VCEs agree step by step and in the run's columns."""
    env = gym.make(QUAD, preset="thesis", allocator="simplex", rotor_dynamics=False)
    robot = env.unwrapped
    ctrl = controller_for(env)
    obs, _ = env.reset(seed=0)
    for _ in range(200):
        obs, _, _, _, info = env.step(ctrl.predict(obs)[0])
        vce_rotor = np.linalg.norm(info["nu_d"] - robot.rotor_thrust)
        assert vce_rotor == pytest.approx(info["vce"], rel=1e-9, abs=1e-9)
    row = run(RunSpec("Quadrotor-Alloc-v0", "thesis", "simplex", 1, duration=0.2, log=False,
                      env_kwargs={"rotor_dynamics": False})).row  # fmt: skip
    assert row["vce_rotor_max"] == pytest.approx(row["vce_max"], rel=1e-9)
    assert row["vce_rotor_mean"] == pytest.approx(row["vce_mean"], rel=1e-9)
    lagged = run(RunSpec("Quadrotor-Alloc-v0", "thesis", "simplex", 1, duration=0.2,
                         log=False)).row  # fmt: skip
    # from rest the first sample's realised thrust is ~0: its VCE is ~||nu_d(0)|| > M g
    assert lagged["vce_rotor_max"] > robot.params.mass * robot.params.g
    rov = run(RunSpec("ROV-Alloc-v0", "thesis", "dca", 1, duration=0.05, log=False)).row
    assert math.isnan(rov["vce_rotor_max"]) and math.isnan(rov["vce_rotor_mean"])
    with pytest.raises(TypeError, match="QuadrotorEnv"):
        RotorVCE(gym.make("allocenvs:ROV-Alloc-v0").unwrapped)  # type: ignore[arg-type]


def test_closeness_is_the_log_ratio() -> None:
    assert closeness(10.0, 1.0) == pytest.approx(1.0)
    assert closeness(1.0, 100.0) == pytest.approx(2.0)
    assert math.isnan(closeness(0.0, 1.0)) and math.isnan(closeness(math.nan, 1.0))


class _Recorder:
    """An executor that records the runs it is given and runs none."""

    workers = 1

    def __init__(self) -> None:
        self.specs: list[RunSpec] = []

    def map(self, fn: Any, tasks: list[RunSpec], desc: str = "") -> Any:
        self.specs = list(tasks)
        return iter(())


def test_the_quad_scenarios_run_in_quick_mode(tmp_path: Path) -> None:
    ex = _Recorder()
    with pytest.raises(ValueError, match="no rows"):  # nothing ran, so nothing to write
        reproduce(tmp_path, robots=("Quadrotor-Alloc-v0",), quick=True, executor=ex,
                  figures=False)  # fmt: skip
    quad = [s for s in ex.specs if s.scenario.startswith("quad_")]
    assert {s.scenario for s in quad} == {s.scenario for s in quadrotor_scenarios(quick=True)}
    assert len(quad) == len(quadrotor_scenarios(quick=True)) and all(
        s.duration == 1.0 for s in quad
    )
    assert {s.trajectory for s in quad} == {1} and len(quadrotor_scenarios()) == 3 * len(quad)
    wv = {s.scenario: s.env_options()["allocator_kwargs"] for s in quad if s.allocator == "wls"}
    assert wv["quad_wv_50_10_10_50"] == {"Wv": [50.0, 10.0, 10.0, 50.0]}
    assert wv["quad_wu_wv_5_2_2_2"]["Wu"] == [1.0 / 230.0**2] * 4
    assert all(s.preset == "thesis" for s in quad)
