"""Two UR5 arms carrying a box (§3.4, §4.5): the classical stack, load sharing, allocators, API.

The classical stack is the object-level inverse dynamics of eq. (3.113) (I-48)
(:class:`ObjectInverseDynamicsController`) feeding the env's allocator, whose
per-arm wrench commands drive the impedance / CLIK / computed-torque stack
inside the env.  Bounds are justified next to each assertion; the figures they
guard are in the env's docstring.
"""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import allocenvs  # noqa: F401  (registers the ids)
from allocenvs.agents.classical.object_inverse_dynamics import ObjectInverseDynamicsController
from allocenvs.allocation import grasp_matrix, load_sharing_closed_form
from allocenvs.envs.coop_manipulators import CHI_C0, CoopManipulatorsEnv
from allocenvs.envs.reference import trajectory_416
from allocenvs.envs.registration import make_alloc_env

ENV_ID = "CoopManipulators-Alloc-v0"
SHARES = (0.6, 0.4)
WEIGHT = 7.0 * 9.81  # 68.67 N
K_D_TRANS = 500.0  # Table 4.20


def _run(steps: int = 1000, seed: int = 0, **kwargs: Any) -> dict[str, np.ndarray]:
    """Roll out the classical stack; stack the info keys the tests read."""
    kwargs.setdefault("allocator", "sla")
    if kwargs["allocator"] == "sla":
        kwargs.setdefault("allocator_kwargs", {"shares": SHARES})
    env = gym.make(ENV_ID, **kwargs)
    alloc = env.unwrapped.allocator
    ctl = ObjectInverseDynamicsController()
    obs, _ = env.reset(seed=seed)
    keys = ["time", "tracking_error", "object_pose_error", "contact_wrenches", "u", "nu", "nu_d",
            "impedance_deviation", "grasp_stretch", "internal_wrench", "internal_moment",
            "ee_positions", "joint_torques", "vce", "u_cmd", "saturated"]  # fmt: skip
    logs: dict[str, list[Any]] = {k: [] for k in [*keys, "B"]}
    ended = False
    for _ in range(steps):
        action, _ = ctl.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        for k in keys:
            logs[k].append(info[k])
        # the B the allocator answered with at this step (it is updated before each solve)
        logs["B"].append(alloc.B.copy() if alloc is not None else None)
        if terminated:
            ended = True
            break
        if truncated:
            break
    out = {k: np.asarray(v) for k, v in logs.items()}
    out["terminated"] = np.asarray(ended)
    base = env.unwrapped
    assert isinstance(base, CoopManipulatorsEnv)
    out["bounds"] = np.asarray(base.actuator_limits)
    out["allocator"] = alloc
    out["R_c"] = base.R_c.copy()
    env.close()
    return out


#: the SLA's weights: W^-1 = blkdiag(beta_i I) (eq. 3.116-3.119), as an actuator weight
#: Wu = 1/sqrt(beta_i) (so ||Wu h||^2 = sum_i ||h_i||^2 / beta_i); typed in, not the library's
WU_SHARES = np.repeat(1.0 / np.sqrt(SHARES), 6)


def sla_oracle(B: np.ndarray, h_c: np.ndarray) -> np.ndarray:
    """numpy: the minimum sum_i ||h_i||^2 / beta_i with G h = h_c (tests/oracles.py)."""
    from oracles import weighted_pinv

    return weighted_pinv(B, WU_SHARES) @ h_c


@pytest.fixture(scope="module")
def thesis_runs() -> dict[int, dict[str, np.ndarray]]:
    """The three thesis tasks, 10 s each, SLA with shares (0.6, 0.4)."""
    return {traj: _run(trajectory=traj) for traj in (1, 2, 3)}


# ---------------------------------------------------------------------------
# (1) the classical stack carries the box along all three trajectories
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("traj", [1, 2, 3])
def test_classical_stack_carries_the_box(thesis_runs: dict[int, Any], traj: int) -> None:
    run = thesis_runs[traj]
    assert not run["terminated"] and len(run["time"]) == 1000  # the full 10 s
    t = run["time"]
    err = run["object_pose_error"]
    settled = t > 2.0
    # Start: the I-47 mismatch, |p_d(0) - chi_c(0)| = 10.4 cm, is the largest error.
    p_d0 = trajectory_416(0.0, 1.0)[0]
    assert run["tracking_error"].max() <= np.linalg.norm(p_d0 - CHI_C0) + 1e-3
    # Settled: the position-based impedance lifts the end-effector references by
    # K_d^-1 h_i,z (8.2 and 5.5 cm), so the box rides above p_d by about their
    # mean, (41.1 + 27.5) / 2 / 500 = 6.9 cm, less the grasp sag (3.4 mm):
    # z error within 1 cm of -6.5 cm, x and y (no lift there) within 1 cm.
    lift = 0.5 * WEIGHT / K_D_TRANS - WEIGHT / 2e4
    np.testing.assert_allclose(err[settled, 2], -lift, atol=0.01)
    assert np.abs(err[settled, :2]).max() < 0.01
    rms = np.sqrt(np.mean(run["tracking_error"] ** 2))
    assert rms < lift + 0.01
    # Tilt: the unequal lifts (2.7 cm over the 0.2 m grip) tilt the box about y
    # (about 0.074 rad); about x and z it stays level.
    assert np.abs(err[settled, 4]).max() < 0.1
    assert np.abs(err[settled][:, [3, 5]]).max() < 0.02
    # Contact wrenches finite and of the impedance-shear size (EE 1 ~ 100 N up).
    h_f = run["contact_wrenches"]
    assert np.all(np.isfinite(h_f)) and np.abs(h_f).max() < 150.0
    # The grasp never separates: spring stretch ~ |h_f| / k_pe ~ 1 cm, well
    # inside the env's 5 cm grasp-loss distance.
    assert run["grasp_stretch"].max() < 0.015
    # Joint torques inside the UR5 limits without clipping being needed.
    assert np.abs(run["joint_torques"][..., :3]).max() < 150.0
    assert np.abs(run["joint_torques"][..., 3:]).max() < 28.0


def test_internal_wrench_figures(thesis_runs: dict[int, Any]) -> None:
    """Fig. 4.33: internal x force within +-6 N, internal theta torque ~ 7.7 N m, phi ~ 0."""
    for run in thesis_runs.values():
        h_i = run["internal_wrench"][run["time"] > 2.0]
        assert np.abs(h_i[:, 0]).max() < 6.0
        assert 6.0 < np.abs(h_i[:, 2]).max() < 9.0
        assert np.abs(h_i[:, 1]).max() < 0.1
        assert np.abs(h_i[:, 3]).max() < 1.0


# ---------------------------------------------------------------------------
# (2) the arm with the larger share is lifted more (Fig. 4.31)
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("traj", [1, 2, 3])
def test_upward_deviation_larger_for_larger_share(thesis_runs: dict[int, Any], traj: int) -> None:
    run = thesis_runs[traj]
    e = run["impedance_deviation"]
    t = run["time"]
    moving = t > 0.05  # the deviation starts at 0
    assert np.all(e[moving, 0, 2] > e[moving, 1, 2])
    # At steady state e_i,z = h_i,z / K_d and the SLA z forces split 0.599/0.401.
    ratio = e[t > 2.0, 0, 2] / e[t > 2.0, 1, 2]
    np.testing.assert_allclose(ratio, 41.137 / 27.533, rtol=0.01)
    # ... and the measured end effectors follow: UR5_1's is higher on average.
    ee = run["ee_positions"][t > 2.0]
    assert (ee[:, 0, 2] - ee[:, 1, 2]).mean() > 0.02


# ---------------------------------------------------------------------------
# (3) the load split of eq. (3.119)
# ---------------------------------------------------------------------------


def test_steady_hold_splits_the_weight_by_the_shares() -> None:
    run = _run(steps=300, trajectory="hold")
    h = run["u"][-1].reshape(2, 6)
    # Commanded: exactly the SLA split of eq. (3.119) (I-49) (the box is held still, so
    # h_c is its weight; G(R_c) with the settled tilt changes it by < 0.05 N).
    expected = load_sharing_closed_form(
        [0, 0, WEIGHT, 0, 0, 0], [[-0.1, 0, 0], [0.1, 0, 0]], SHARES
    )
    np.testing.assert_allclose(h[:, 2], [41.137, 27.533], atol=0.05)
    np.testing.assert_allclose(h, expected, atol=0.05)
    # The moment left by the virtual centre offset (3.121): Delta x f = (0, 1.373, 0).
    np.testing.assert_allclose(run["internal_moment"][-1], [0, 0.02 * WEIGHT, 0], atol=1e-2)
    # Measured: the box at rest is in equilibrium (Newton-Euler, the box alone): the contact
    # forces carry the weight (sum within 0.1 %) and their moments about its centre cancel
    # (each contact torque plus R_c r_i x f_i: within 0.01 N m of the 13 N m the torques
    # balance, what is left of the motion 3 s after the start) ...
    h_f = run["contact_wrenches"][-1]
    np.testing.assert_allclose(h_f[:, :3].sum(axis=0), [0, 0, WEIGHT], atol=1e-3 * WEIGHT)
    R_c = run["R_c"]
    arms = R_c @ np.array([[-0.1, 0, 0], [0.1, 0, 0]]).T
    moment = h_f[:, 3:].sum(axis=0) + np.cross(arms.T, h_f[:, :3]).sum(axis=0)
    np.testing.assert_allclose(moment, 0.0, atol=0.01)
    # ... but are not split 60/40: the scheme is a position-based impedance, so UR5_1's
    # reference is lifted delta = (41.137 - 27.533) / K_d = 2.7 cm more than UR5_2's.  A box
    # free to tilt would take delta up with no shear (a 60/40 split); the rotational grasp
    # springs (U-23) resist the tilt, so UR5_1 pushes up more than its 60 % and UR5_2 less
    # than its 40 %; and the shear is below k_pe delta (272 N), what the translational springs
    # would carry if the box did not tilt at all.
    delta = (h[0, 2] - h[1, 2]) / K_D_TRANS
    shear = h_f[0, 2] - h_f[1, 2]
    assert h_f[0, 2] > SHARES[0] * WEIGHT + 10.0 and h_f[1, 2] < SHARES[1] * WEIGHT - 10.0
    assert shear < 1e4 * delta


def test_sla_answers_are_the_weighted_pseudo_inverse(thesis_runs: dict[int, Any]) -> None:
    """Every 10th step of the thesis runs: the SLA's command is numpy's weighted
    pseudo-inverse of that step's G(R_c) (the minimum sum ||h_i||^2 / beta_i with G h = h_c,
    eq. 3.116-3.119) to 1e-9 of the demand -- a QP allocator (gamma = 1e6) misses it by
    ~1e-4 relative, another share split by newtons."""
    for traj, run in thesis_runs.items():
        for k in range(0, len(run["time"]), 10):
            scale = np.linalg.norm(run["nu_d"][k])
            ideal = sla_oracle(run["B"][k], run["nu_d"][k])
            np.testing.assert_allclose(
                run["u_cmd"][k], ideal, rtol=0, atol=1e-9 * scale, err_msg=f"t{traj} step {k}"
            )
        assert run["allocator"].name == "sla"
        np.testing.assert_array_equal(run["allocator"].shares, SHARES)


def test_internal_forces_grow_with_the_trajectory(thesis_runs: dict[int, Any]) -> None:
    """§4.5: the internal forces "increase as the trajectories become more demanding" (§5):
    the largest |h_I,x| after the 2 s start grows from trajectory 1 to 3, by at least 0.1 N
    each (a margin of ours; the thesis gives the ordering only, Fig. 4.33)."""
    peaks = [np.abs(thesis_runs[k]["internal_wrench"][thesis_runs[k]["time"] > 2.0, 0]).max()
             for k in (1, 2, 3)]  # fmt: skip
    assert peaks[0] + 0.1 < peaks[1] and peaks[1] + 0.1 < peaks[2], peaks


@pytest.mark.xfail(
    strict=True,
    reason="the box is stretched, not squeezed: h_I,x < 0 (-0.85 "
    "to -7.7 N) after the start on all three runs (docs/departures.md U-32; the "
    "reproduction's claim 'The box is squeezed' is not reproduced)",
)
def test_the_object_is_squeezed(thesis_runs: dict[int, Any]) -> None:
    """§4.5, Fig. 4.33 (a): "the object is squeezed along all the simulation, except for the
    initial instants" (``h_I,x > 0`` squeezes, the env's docstring)."""
    for run in thesis_runs.values():
        assert np.all(run["internal_wrench"][run["time"] > 0.5, 0] > 0)


def test_commanded_split_along_the_trajectory(thesis_runs: dict[int, Any]) -> None:
    """Over whole periods the desired acceleration averages out: mean split 41.1 / 27.5 N."""
    for traj, run in thesis_runs.items():
        u = run["u"]
        t = run["time"]
        period = 2 * np.pi / {1: 2 * np.pi / 5, 2: 2 * np.pi / 4, 3: 2 * np.pi / 3}[traj]
        whole = (t > 10.0 - 2 * period) & (t <= 10.0)
        np.testing.assert_allclose(u[whole][:, [2, 8]].mean(axis=0), [41.137, 27.533], atol=0.3)
        # SLA meets every demand: G h = h_c.
        np.testing.assert_allclose(run["nu"], run["nu_d"], atol=1e-9)


# ---------------------------------------------------------------------------
# (4) the QP allocators with the payload bounds
# ---------------------------------------------------------------------------


#: each QP's stopping rule against BVLS' optimal cost: WLS exact (active set), PDIP tol 1e-8
#: (the arms' preset), OSQP's eps_rel of its ADMM iterate before polishing (1e-4)
QP_RTOL = {"wls": 1e-6, "pdip": 1e-6, "osqp": 1e-4}


def _check_qp_run(run: dict[str, Any], name: str) -> int:
    """Every 10th step and every saturated one: the answer's QP cost is BVLS' optimum on that
    step's B(R_c), the bounds, and the documented weights (gamma = 1e6, Wv = I, Wu of the
    shares; tests/oracles.py).  Returns how many answers were at a bound."""
    from oracles import bvls_qp, qp_cost

    alloc = run["allocator"]
    assert alloc.name == name and alloc.gamma == 1e6
    lo, hi = run["bounds"]
    args = (1e6, None, WU_SHARES)
    sat = run["saturated"].any(axis=1)
    for k in np.flatnonzero(sat | (np.arange(len(sat)) % 10 == 0)):
        B, nu_d, u = run["B"][k], run["nu_d"][k], run["u_cmd"][k]
        best = qp_cost(bvls_qp(B, lo, hi, nu_d, *args), B, nu_d, *args)
        assert qp_cost(u, B, nu_d, *args) <= best * (1 + QP_RTOL[name]) + 1e-12, (name, k)
    return int(sat.sum())


@pytest.mark.parametrize("allocator", ["wls", "osqp", "pdip"])
def test_qp_allocators_share_the_load_within_payload_bounds(allocator: str) -> None:
    run = _run(steps=200, trajectory=1, allocator=allocator)
    lo, hi = run["bounds"]
    assert not run["terminated"]
    assert np.all(run["u"] >= lo - 1e-9) and np.all(run["u"] <= hi + 1e-9)
    assert _check_qp_run(run, allocator) == 0  # the 5 kg bounds are slack here
    # ... so Wu = share_weights(shares) gives the SLA split: numpy's weighted pseudo-inverse
    # at each step's G(R_c), within 0.05 N (the gamma = 1e6 penalty and the solvers' stops
    # leave < 1e-3 relative of the 41 N share)
    for k in range(0, 200, 10):
        np.testing.assert_allclose(run["u"][k], sla_oracle(run["B"][k], run["nu_d"][k]), atol=0.05)
    assert run["grasp_stretch"].max() < 0.015
    # A 4 kg rating (39.2 N) binds on UR5_1's 41.1 N share: the QP allocators
    # keep it at the bound and give the rest to UR5_2; the demand is still met.
    low = _run(steps=200, trajectory=1, allocator=allocator, payload=4.0)
    assert _check_qp_run(low, allocator) >= 100  # the bound binds on most steps
    lo, hi = low["bounds"]
    assert np.all(low["u"] >= lo - 1e-6) and np.all(low["u"] <= hi + 1e-6)
    f_max = 4.0 * 9.81
    settled = low["time"] > 1.0
    assert np.abs(low["u"][settled, 2] - f_max).max() < 0.5
    assert np.all(low["u"][settled, 8] > 27.533 + 1.0)
    assert low["vce"].max() < 0.1
    assert not low["terminated"] and low["grasp_stretch"].max() < 0.015


def test_sla_ignores_the_payload_rating() -> None:
    """D-04: the SLA stays unconstrained, as in the thesis: with a 4 kg rating (39.24 N) its
    answer is still the weighted pseudo-inverse (numpy), UR5_1's 41.1 N share clipped to the
    rating (the SLA module's docstring), and the shortfall shows in VCE (~1.9 N, more than
    1 N on every settled step; a QP allocator moves it to UR5_2, VCE < 0.1 above)."""
    run = _run(steps=200, trajectory=1, payload=4.0)
    assert run["allocator"].name == "sla"
    lo, hi = run["bounds"]
    f_max = 4.0 * 9.81
    settled = run["time"] > 1.0
    for k in np.flatnonzero(settled)[::10]:
        ideal = sla_oracle(run["B"][k], run["nu_d"][k])
        assert ideal[2] > f_max + 1.0
        np.testing.assert_allclose(run["u_cmd"][k], np.clip(ideal, lo, hi),
                                   atol=1e-9 * np.linalg.norm(run["nu_d"][k]))  # fmt: skip
    assert np.all(run["vce"][settled] > 1.0)


# ---------------------------------------------------------------------------
# (5) the env checkers
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("allocator", ["sla", "wls", "none", None])
def test_env_checkers(allocator: str | None) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # SB3: the action space is not normalised
        env = make_alloc_env(CoopManipulatorsEnv, allocator=allocator)
        gym_check_env(env, skip_render_check=True)
        sb3_check_env(make_alloc_env(CoopManipulatorsEnv, allocator=allocator), warn=True)


def test_effectiveness_is_the_grasp_matrix_at_the_measured_orientation() -> None:
    env = CoopManipulatorsEnv()
    env.reset(seed=0)
    for _ in range(50):
        env.step(np.array([0, 0, 41.1, 0, -0.8, 0, 0, 0, 27.5, 0, -0.5, 0]))
    np.testing.assert_allclose(
        env.effectiveness_matrix(), grasp_matrix([[-0.1, 0, 0], [0.1, 0, 0]], env.R_c), atol=1e-12
    )
    assert abs(env.R_c[0, 2]) > 1e-3  # tilted, so G differs from (4.15) at R_c = I


# ---------------------------------------------------------------------------
# (6) determinism, and the random task
# ---------------------------------------------------------------------------


def test_same_seed_and_actions_give_identical_observations() -> None:
    rng = np.random.default_rng(3)
    actions = rng.uniform(-1, 1, (60, 6)) * [5, 5, 5, 0.2, 0.2, 0.2] + [0, 0, WEIGHT, 0, 0, 0]
    traces = []
    for _ in range(2):
        env = gym.make(ENV_ID, allocator="sla", trajectory="random")
        obs, _ = env.reset(seed=11)
        trace = [obs]
        for a in actions:
            trace.append(env.step(a)[0])
        traces.append(np.array(trace))
    np.testing.assert_array_equal(traces[0], traces[1])
    other, _ = gym.make(ENV_ID, allocator="sla", trajectory="random").reset(seed=12)
    assert not np.array_equal(other, traces[0][0])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_task_is_carried(seed: int) -> None:
    run = _run(steps=300, seed=seed, trajectory="random")
    assert not run["terminated"]
    assert run["grasp_stretch"].max() < 0.02
    assert run["tracking_error"][-100:].max() < 0.12


def test_controller_is_the_object_inverse_dynamics() -> None:
    """h_c = M_o [pddot_d; wdot_d] + G_o (eq. 3.113, the I-48 sign), from the observation alone."""
    env = CoopManipulatorsEnv(trajectory=2)
    obs, _ = env.reset(seed=0)
    for _ in range(37):
        obs = env.step(np.zeros(12))[0]
    _, _, a_d = trajectory_416(env.time, 2 * np.pi / 4)
    h_c, _ = ObjectInverseDynamicsController().predict(obs)
    np.testing.assert_allclose(h_c, [*(7.0 * a_d + [0, 0, WEIGHT]), 0, 0, 0], rtol=1e-6)
    assert abs(h_c[2] - WEIGHT) > 1.0  # the acceleration term is there (about 2 N)
    batch, _ = ObjectInverseDynamicsController().predict(np.stack([obs, obs]))
    np.testing.assert_array_equal(batch[0], h_c)


def test_bad_arguments_name_themselves() -> None:
    with pytest.raises(ValueError, match="trajectory"):
        CoopManipulatorsEnv(trajectory=4)
    with pytest.raises(ValueError, match="shares"):
        CoopManipulatorsEnv(shares=(0.7, 0.4))
    with pytest.raises(ValueError, match="grasp"):
        CoopManipulatorsEnv(grasp="sticky")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="payload"):
        CoopManipulatorsEnv(payload=-1.0)
    with pytest.raises(ValueError, match="payload_lever_arm"):
        CoopManipulatorsEnv(payload_lever_arm=-0.1)


def test_options_change_the_plant() -> None:
    """Unilateral grasp, stiffer contact and no torque limit all still carry the box."""
    from allocenvs.plants.grasped_object import ContactParams

    for kwargs in (
        {"grasp": "unilateral"},
        {"contact": ContactParams(k_pe=2e4, k_rot=100.0)},
        {"torque_limit": False},
    ):
        run = _run(steps=200, trajectory=1, **kwargs)
        assert not run["terminated"], kwargs
        assert run["grasp_stretch"].max() < 0.015, kwargs


def test_sla_shares_reach_the_env_diagnostic() -> None:
    """``internal_moment`` is Delta x f_d with the allocator's own shares (eq. 3.121)."""
    env = gym.make("allocenvs:CoopManipulators-Alloc-v0", allocator_kwargs={"shares": (0.7, 0.3)})
    env.reset(seed=0)
    info = env.step(np.array([0.0, 0.0, 68.67, 0.0, 0.0, 0.0]))[4]
    R_c = env.unwrapped.R_c
    delta = R_c @ (0.7 * np.array([-0.1, 0, 0]) + 0.3 * np.array([0.1, 0, 0]))
    f_d = (env.unwrapped.effectiveness_matrix() @ info["u"])[:3]
    np.testing.assert_allclose(info["internal_moment"], np.cross(delta, f_d), atol=1e-12)


def test_a_blown_up_plant_terminates_and_stays_finite() -> None:
    """Reliability: opposite extreme wrenches tear the grasp apart (step ~474); the env ends the
    episode with a reason instead of raising, and a step after that is finite."""
    env = gym.make("allocenvs:CoopManipulators-Alloc-v0")
    env.reset(seed=4)
    a = env.action_space.high.copy()
    a[1::2] = env.action_space.low[1::2]
    for _ in range(1000):
        obs, reward, terminated, _, info = env.step(a)
        if terminated:
            break
    assert terminated and info["termination"] in ("non-finite state", "diverged")
    for _ in range(3):
        obs, reward, terminated, _, _ = env.unwrapped.step(a)
        assert np.all(np.isfinite(obs)) and np.isfinite(reward)


@pytest.mark.parametrize("seed", range(0, 200, 7))
def test_random_resets_never_fail(seed: int) -> None:
    """D-11: a random task whose start the arms cannot reach is drawn again."""
    env = CoopManipulatorsEnv(trajectory="random")
    for s in range(seed, seed + 7):
        _, info = env.reset(seed=s)
        assert info["grasp_stretch"].max() < 1e-9


def test_initial_joints_grasp_the_box_and_construction_keeps_them() -> None:
    """Q0 is the grasp IK at chi_c(0) (U-22) by the DH reference; the env's IK returns it as is."""
    import ur5_reference as ref

    from allocenvs.envs.coop_manipulators import BASES, Q0
    from allocenvs.plants.grasped_object import ObjectParams, grasp_frames
    from allocenvs.plants.ur5 import UR5Params

    g, R_g = grasp_frames(CHI_C0, np.eye(3), ObjectParams())
    for k, base in enumerate(BASES):
        p, R = ref.forward_kinematics(Q0[k], UR5Params(base_position=base))
        np.testing.assert_allclose(p, g[k], atol=1e-13)
        np.testing.assert_allclose(R, R_g[k], atol=1e-13)
    # the reproduction's numbers start from exactly these joints (bit for bit)
    np.testing.assert_array_equal(CoopManipulatorsEnv()._q0, Q0)
