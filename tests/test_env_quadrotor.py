"""QuadrotorEnv and its backstepping controller: tracking, the dissertation's allocator findings.

Closed-loop runs are 10 s at 1 kHz (10 000 steps, the thesis run) with the raw
controller demand (``demand_bounds=None``, as in the thesis); a run that
diverges ends early (``terminate_on_divergence``), which is both the assertion
and the saving.  Bounds are set from the dynamics, not from our own output:
see each test.
"""

from __future__ import annotations

import functools
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import lsq_linear

import allocenvs  # noqa: F401  (registers the ids)
from allocenvs.agents.classical import controller_for
from allocenvs.agents.classical.quadrotor_backstepping import QuadrotorController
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
    qp_rtol: float | None = None,
    **gains: Any,
) -> dict[str, np.ndarray | bool | int]:
    """Run the controller on the env; return the per-step metrics and how the episode ended.

    With ``qp_rtol``, every 10th saturated step's answer and every 100th step's is checked
    against BVLS on the allocator's own problem (its B, bounds, gamma, Wv, Wu, u_pref;
    tests/oracles.py): its QP cost within ``qp_rtol`` of the optimum.
    """
    env = gym.make("allocenvs:Quadrotor-Alloc-v0", allocator=allocator, preset=preset,
                   demand_bounds=None, trajectory=trajectory, params=params,
                   terminate_on_divergence=True)  # fmt: skip
    alloc = env.unwrapped.allocator
    ctrl = controller_for(env, **gains)
    obs, _ = env.reset(seed=seed)
    vce, de, err, zero, n_sat, checked = [], [], [], 0, 0, 0
    terminated = False
    for k in range(steps):
        action, _ = ctrl.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        vce.append(info["vce"])
        de.append(info["de"])
        err.append(info["tracking_error"])
        zero += int(not np.any(info["u"]))
        n_sat += bool(np.any(info["saturated"]))
        if qp_rtol is not None and (k % 100 == 0 or (info["saturated"].any() and n_sat % 10 == 1)):
            checked += 1
            _check_qp_step(alloc, info["nu_d"], info["u_cmd"], qp_rtol)
        if terminated or truncated:
            break
    return {"vce": np.array(vce), "de": np.array(de), "err": np.array(err),
            "terminated": terminated, "u_zero": zero, "checked": checked,
            "saturated": n_sat}  # fmt: skip


def _check_qp_step(alloc: Any, nu_d: np.ndarray, u: np.ndarray, rtol: float) -> None:
    """The answer's QP cost is BVLS' optimum of the allocator's own problem, within ``rtol``."""
    from oracles import bvls_qp, qp_cost

    args = (alloc.gamma, alloc.Wv, alloc.Wu, alloc.u_pref)
    best = qp_cost(bvls_qp(alloc.B, alloc.u_min, alloc.u_max, nu_d, *args), alloc.B, nu_d, *args)
    assert qp_cost(u, alloc.B, nu_d, *args) <= best * (1 + rtol) + 1e-12, (alloc.name, nu_d)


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


# Tables 4.15-4.17 (docs/thesis_tables.txt): VCE max, VCE avg, DE max, DE avg
THESIS = {
    ("dca", 1): (42.66, 4.73, 1.0, 1.6e-2), ("simplex", 1): (7.52, 3.19, 0.38, 7.5e-3),
    ("dca", 2): (50.18, 6.88, 1.0, 1.2e-2), ("simplex", 2): (15.15, 3.19, 0.48, 8.4e-3),
    ("dca", 3): (8.2e3, 2.5e3, 1.0, 5.0e-2), ("simplex", 3): (26.19, 0.13, 0.54, 7.5e-3),
}  # fmt: skip
#: the LP's weights, U-12 ("Quadrotor LP W_v = 1_4"), the thesis preset's
WV_LP = np.ones(4)
#: agents/result_rows.py FAIL_RMSE: a run whose RMS error exceeds half the 2 m path has not tracked
LOST = 1.0


def _check_lp_step(B: np.ndarray, lo: np.ndarray, hi: np.ndarray, Wv: np.ndarray,
                   nu_d: np.ndarray, u: np.ndarray, k: int) -> None:  # fmt: skip
    """Simplex's answer solves its LP: its weighted l1 error is HiGHS' optimum, and its VCE
    lies between the l2 distance to the attainable set (BVLS; no allocator does better) and
    the l1 optimum (||r||_2 <= ||r||_1 with Wv = 1)."""
    from oracles import highs_l1

    best = highs_l1(B, lo, hi, nu_d, Wv)
    r = nu_d - B @ u
    assert np.abs(Wv * r).sum() <= best * (1 + 1e-6) + 1e-9, k
    dist2 = float(np.linalg.norm(nu_d - B @ lsq_linear(B, nu_d, (lo, hi), method="bvls").x))
    assert dist2 * (1 - 1e-6) - 1e-9 <= np.linalg.norm(r) <= best * (1 + 1e-6) + 1e-9, k


def _check_dca_step(B: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                    nu_d: np.ndarray, u: np.ndarray, k: int) -> None:  # fmt: skip
    """DCA's answer is the HiGHS scale (I-07): ``B u = min(a*, 1) nu_d``; ``u = 0`` if a* = 0."""
    from oracles import highs_dca_scale

    a = min(highs_dca_scale(B, lo, hi, nu_d), 1.0)
    np.testing.assert_allclose(B @ u, a * nu_d, rtol=0, atol=1e-6 * np.linalg.norm(nu_d),
                               err_msg=str(k))  # fmt: skip
    if a == 0.0:
        assert not np.any(u), k


@functools.cache
def table_run(allocator: str, trajectory: int) -> dict[str, Any]:
    """:func:`closed_loop` on the thesis preset, each answer checked against an independent
    solver of the named method's problem (tests/oracles.py): every 5th saturated step, the
    step of the largest VCE and, for the DCA, every null-vector step.  A swapped allocator
    fails here (the DCA's answer is not l1-optimal, the LP's is not collinear with nu_d)."""
    env = gym.make("allocenvs:Quadrotor-Alloc-v0", allocator=allocator, preset="thesis",
                   demand_bounds=None, trajectory=trajectory,
                   terminate_on_divergence=True)  # fmt: skip
    base = env.unwrapped
    alloc = base.allocator
    assert alloc.name == allocator
    B, lo, hi = alloc.B, alloc.u_min, alloc.u_max
    np.testing.assert_array_equal(B, base.effectiveness_matrix())  # constant on the quadrotor
    np.testing.assert_array_equal([lo, hi], base.actuator_limits)
    ctrl = controller_for(env)
    obs, _ = env.reset(seed=0)
    nu_d, u, vce, de, err, sat, xy = [], [], [], [], [], [], []
    terminated = False
    for _ in range(STEPS):
        obs, _, terminated, truncated, info = env.step(ctrl.predict(obs)[0])
        xy.append(np.hypot(*(info["reference"][:2] - info["state"][:2])))
        nu_d.append(info["nu_d"])
        u.append(info["u_cmd"])
        vce.append(info["vce"])
        de.append(info["de"])
        err.append(info["tracking_error"])
        sat.append(bool(np.any(info["saturated"])))
        if terminated or truncated:
            break
    logs = {"nu_d": nu_d, "u": u, "vce": vce, "de": de, "err": err, "sat": sat, "xy": xy}
    run: dict[str, Any] = {k: np.array(v) for k, v in logs.items()}
    run["terminated"] = terminated
    steps = set(np.flatnonzero(run["sat"])[::5]) | {int(np.argmax(run["vce"]))}
    if allocator == "dca":
        steps |= set(np.flatnonzero(run["de"] > 0.5))
    for k in sorted(steps):
        if allocator == "simplex":
            _check_lp_step(B, lo, hi, WV_LP, run["nu_d"][k], run["u"][k], k)
        else:
            _check_dca_step(B, lo, hi, run["nu_d"][k], run["u"][k], k)
    run["checked"] = len(steps)
    return run


@pytest.mark.parametrize("trajectory", [1, 2, 3])
def test_thesis_tables_4_15_to_4_17(trajectory: int) -> None:
    """Tables 4.15-4.17, per allocator, and the orderings between DCA and Simplex they show.

    Our magnitudes are lower than the tables' (docs/reproduction.md, "What it reproduces"): the
    printed averages are doubtful (3.19 twice, then 0.13 for the hardest trajectory, I-38)
    and no departure accounts for the rest, so the table values are *ceilings* here, not
    targets; the floor is what no allocator can beat, the l2 distance to the attainable set
    (BVLS, :func:`_check_lp_step`), and each step is checked against the method's own
    problem (:func:`table_run`).  What the tables do fix is asserted: DCA's DE max is 1 (the
    null vector, U-05), and DCA is worse than Simplex on every column, by margins below the
    tables' smallest ratio (VCE max 3.3x, VCE avg 1.48x, DE avg 1.43x).
    """
    lp, dca = table_run("simplex", trajectory), table_run("dca", trajectory)
    for name, run in (("simplex", lp), ("dca", dca)):
        vmax, _, dmax, _ = THESIS[(name, trajectory)]
        assert not run["terminated"] and len(run["vce"]) == STEPS, name
        assert run["checked"] >= 8, name  # the saturated steps are where the methods differ
        assert run["vce"].max() <= vmax, name
        assert run["de"].max() <= dmax + 1e-12, name
        # §4.4: Simplex tracks all three; DCA trajectories 1 and 2.  Under the printed altitude
        # law (3.60) of the thesis preset (D-07) x and y track (on trajectory 3 the thesis' DCA
        # is lost and ours is not), while the height sags for the whole run (I-35; the RMS of
        # the 3-D error is 1.1-2.3 m, agents/quad_claims.py)
        assert rms(run["xy"]) < LOST, name
    # DCA: direction kept or the null vector (§4.4 "DCA", U-05); DE max = 1 as printed;
    # "initially the propellers do not rotate"
    keeps = dca["de"] < 1e-9
    null = ~np.any(dca["u"], axis=1)
    assert np.all(keeps | null)
    np.testing.assert_allclose(dca["de"][null], 1.0, rtol=0, atol=1e-12)
    assert null[0] and dca["de"].max() == pytest.approx(1.0, abs=1e-12)
    # Simplex: "tends to present DE at every control loop" -- not a direction-keeping answer
    assert lp["de"].max() > 0.01
    # the tables' ranking, with margins below their smallest ratios
    assert dca["vce"].max() > 1.5 * lp["vce"].max()
    assert dca["vce"].mean() > 1.3 * lp["vce"].mean()
    assert dca["de"].mean() > 1.3 * lp["de"].mean()
    # "the vehicle could track ... properly, even for the trajectory 3, where the DCA is not
    # able": the LP tracks better (10 % margin), and on trajectory 1 within 0.07 m in x and y,
    # as well as the unsaturated loop after its transient (0.08 m, test_unbounded_actuators_...)
    assert rms(dca["err"]) > 1.1 * rms(lp["err"])
    if trajectory == 1:
        assert rms(lp["xy"]) < 0.07


def test_the_tables_grow_with_the_trajectory() -> None:
    """Tables 4.15-4.17: Simplex's VCE max and DE max and DCA's VCE max grow from trajectory
    1 to 3; the tables' smallest step is 12.5 % (Simplex DE max 0.48 -> 0.54), so each step
    must be at least 10 % (the runs are cached from test_thesis_tables_4_15_to_4_17)."""
    for name, col in (("simplex", "vce"), ("simplex", "de"), ("dca", "vce")):
        peaks = [table_run(name, k)[col].max() for k in (1, 2, 3)]
        assert peaks[1] > 1.1 * peaks[0] and peaks[2] > 1.1 * peaks[1], (name, col, peaks)


@pytest.mark.parametrize("trajectory", [2, 3])
def test_unmanaged_saturation_diverges_on_trajectories_2_and_3(trajectory: int) -> None:
    """The thesis' finding, on its plant (Table 4.13's inertia, the printed gyroscopic signs),
    under I-35's tilt-compensated altitude law; under the printed law (the thesis preset's,
    D-07) the vehicle sags instead, as every allocator's does (agents/claims.py)."""
    run = closed_loop(trajectory, "none", preset="thesis", altitude_law="tilt_compensated")
    assert run["terminated"] and len(run["err"]) < STEPS


@pytest.mark.parametrize("allocator", ["wls", "pdip"])
def test_qp_allocators_fail_in_raw_units_and_track_when_normalised(allocator: str) -> None:
    """I-33: with Wu = I on u = Omega^2, ||u||^2 (~2.5e9 at hover) swamps the demand term.

    The thesis' "not able to handle saturation": the vehicle falls.  With
    ``Wu = 1/u_max`` (the default preset) the same solver tracks like the LP.
    """
    # The answers (every 100th, and every 10th saturated) are BVLS' optimum of the allocator's
    # own QP (the thesis' PDIP stops at tol 1e-4, Table 4.3 / U-13: 1e-3 of the optimal cost;
    # else 1e-6), so the fall is the problem's (I-33), not the solver's: in raw units the
    # optimum is an interior, too-small u.  The weights are the documented ones (U-12, D-07).
    env = gym.make("allocenvs:Quadrotor-Alloc-v0", allocator=allocator, preset="thesis")
    alloc = env.unwrapped.allocator
    assert alloc.name == allocator
    assert alloc.gamma == {"wls": 1e6, "pdip": 1e4}[allocator]
    np.testing.assert_array_equal(np.diag(np.atleast_2d(alloc.Wu)) if np.ndim(alloc.Wu) == 2
                                  else alloc.Wu, 1.0)  # fmt: skip
    rtol = 1e-3 if allocator == "pdip" else 1e-6
    failed = closed_loop(1, allocator, preset="thesis", qp_rtol=rtol)
    assert failed["terminated"] and len(failed["err"]) < STEPS
    assert failed["checked"] >= 5
    assert (
        failed["vce"].min() > plant.QuadrotorParams().mass * 9.81
    )  # shortfall > weight, every step
    tracked = closed_loop(1, allocator, preset="default", qp_rtol=1e-6)
    assert not tracked["terminated"] and tracked["checked"] >= 5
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
