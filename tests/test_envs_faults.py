"""Actuator faults (allocenvs/envs/faults.py): the reset options ``faults`` / ``faults_known``,
what the plant then does, what the allocator is told, and ``info["faults"]``.

Every check is against something computed here: the plant's response to a command
scaled by hand on a healthy copy of the env, ``B diag(g) u`` with numpy, the limits
narrowed by hand, the documented error messages.
"""

from __future__ import annotations

import re
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from allocenvs.envs import ENV_IDS

IDS = list(ENV_IDS)


def make(env_id: str, allocator: str | None = "recommended", **kw: Any) -> gym.Env:
    if allocator == "recommended":
        return gym.make(f"allocenvs:{env_id}", **kw)
    return gym.make(f"allocenvs:{env_id}", allocator=allocator, **kw)


def _command(base: Any, rng: np.random.Generator) -> np.ndarray:
    """A command strictly inside the box, away from 0 and from the limits (20-80 % of it)."""
    lo, hi = base.actuator_limits
    return lo + rng.uniform(0.2, 0.8, lo.size) * (hi - lo)


# ------------------------------------------------------------- what the plant does
@pytest.mark.parametrize("env_id", IDS)
def test_loss_of_effectiveness_is_the_command_scaled_at_the_plant(env_id: str) -> None:
    """Effectiveness 0.5 on actuator j: ``nu = B diag(g) u`` and the plant moves exactly as a
    healthy plant does under ``diag(g) u`` (the command scaled by hand)."""
    rng = np.random.default_rng(1)
    faulty, healthy = make(env_id, None), make(env_id, None)
    n_u = faulty.unwrapped.actuator_limits[0].size
    j = 1
    g = np.ones(n_u)
    g[j] = 0.5
    faulty.reset(seed=0, options={"faults": [{"actuator": j, "effectiveness": 0.5}]})
    healthy.reset(seed=0)
    B = faulty.unwrapped.effectiveness_matrix().copy()
    np.testing.assert_array_equal(faulty.unwrapped.plant_effectiveness(), B * g)
    for _ in range(3):
        B = faulty.unwrapped.effectiveness_matrix().copy()  # the step's B (the arms': varies)
        u = _command(faulty.unwrapped, rng)
        obs_f, *_, info = faulty.step(u)
        obs_h, *_, info_h = healthy.step(g * u)
        np.testing.assert_array_equal(info["u"], u)  # the command applied is u itself ...
        np.testing.assert_allclose(info["nu"], B @ (g * u), rtol=1e-12, atol=1e-9)  # ... B g u
        np.testing.assert_allclose(obs_f, obs_h, rtol=1e-6, atol=1e-6)  # the plant got g u
        np.testing.assert_allclose(info_h["nu"], info["nu"], rtol=1e-12, atol=1e-9)
        # and it is not the healthy response to u: the fault changes the motion
        assert not np.allclose(info["nu"], B @ u, rtol=1e-6, atol=1e-6)
        # the step's record (what the reproduction logs as the plant's B): nu = (B diag(g)) u
        record = faulty.unwrapped.last_step
        np.testing.assert_allclose(record.B, B * g, rtol=1e-15, atol=0.0)
        assert info["alloc_status"] == "raw" and info["alloc_iterations"] == 0


@pytest.mark.parametrize("env_id", IDS)
def test_a_dead_actuator_is_zero_from_its_start_time_and_not_before(env_id: str) -> None:
    """``time`` > 0: the fault acts from the first control instant at or after it."""
    env = make(env_id, None)
    dt = env.unwrapped.control_dt
    j, t0 = 0, 2.5 * dt  # steps starting at 0, dt, 2 dt are healthy; from 3 dt, u_j = 0
    fault = {"actuator": j, "time": t0, "u_min": 0.0, "u_max": 0.0}
    _, info = env.reset(seed=0, options={"faults": [fault]})
    assert info["faults"] == []  # nothing active at t = 0
    lo, hi = env.unwrapped.actuator_limits
    rng = np.random.default_rng(2)
    for k in range(6):
        u = _command(env.unwrapped, rng)
        u[j] = lo[j] + 0.7 * (hi[j] - lo[j])  # != 0 on every env's box
        *_, info = env.step(u)
        start = k * dt
        if start + 1e-12 < t0:
            assert info["u"][j] == u[j], k
        else:
            assert info["u"][j] == 0.0, k
            np.testing.assert_array_equal(info["u"][1:], u[1:])  # the others are untouched
        # info["faults"] lists exactly the faults whose time has come (at info["time"])
        want = [] if info["time"] + 1e-12 < t0 else [
            {"actuator": j, "time": t0, "u_min": 0.0, "u_max": 0.0, "effectiveness": 1.0}
        ]  # fmt: skip
        assert info["faults"] == want, k


@pytest.mark.parametrize("env_id", IDS)
def test_faults_on_one_actuator_combine(env_id: str) -> None:
    """Narrowest limits, product of the scales (module docstring of envs/faults.py)."""
    env = make(env_id, None)
    dt = env.unwrapped.control_dt
    lo, hi = env.unwrapped.actuator_limits
    j = lo.size - 1  # faults a, b, c; actuator 0 has one of its own
    span = hi[j] - lo[j]
    at = lambda x: float(lo[j] + x * span)  # noqa: E731
    a = {"actuator": j, "time": 0.0, "u_min": at(0.3), "u_max": at(0.7), "effectiveness": 0.8}
    # from dt: b is looser than a on both sides (it must not widen a), c raises the lower limit
    b = {"actuator": j, "time": dt, "u_min": at(0.1), "u_max": at(0.9), "effectiveness": 0.5}
    c = {"actuator": j, "time": dt, "u_min": at(0.4), "u_max": None, "effectiveness": 1.0}
    other = {"actuator": 0, "time": 0.0, "u_min": None, "u_max": None, "effectiveness": 0.25}
    _, info = env.reset(seed=0, options={"faults": [c, b, a, other]})
    assert sorted(info["faults"], key=lambda f: f["actuator"]) == [other, a]
    want_lo, want_hi, g = lo.copy(), hi.copy(), np.ones(lo.size)
    want_lo[j], want_hi[j], g[j], g[0] = a["u_min"], a["u_max"], 0.8, 0.25
    np.testing.assert_array_equal(env.unwrapped.plant_limits[0], want_lo)
    np.testing.assert_array_equal(env.unwrapped.plant_limits[1], want_hi)
    np.testing.assert_allclose(env.unwrapped.plant_effectiveness(),
                               env.unwrapped.effectiveness_matrix() * g, rtol=1e-15)  # fmt: skip
    env.step((lo + hi) / 2)  # the step from 0 to dt: a (and other) only
    want_lo[j], want_hi[j], g[j] = c["u_min"], a["u_max"], 0.8 * 0.5 * 1.0
    for cmd, want in ((hi[j] + 1.0, a["u_max"]), (lo[j] - 1.0, c["u_min"])):
        B = env.unwrapped.effectiveness_matrix().copy()
        u = np.where(np.arange(lo.size) == j, cmd, (lo + hi) / 2)
        *_, info = env.step(u)  # from dt: a, b and c together
        assert info["u"][j] == want  # the narrowest limits: a's upper, c's lower
        np.testing.assert_array_equal(env.unwrapped.plant_limits[0], want_lo)
        np.testing.assert_array_equal(env.unwrapped.plant_limits[1], want_hi)
        np.testing.assert_allclose(info["nu"], B @ (g * info["u"]), rtol=1e-12, atol=1e-9)
        assert len(info["faults"]) == 4


# ------------------------------------------------------------ what the allocator is told
@pytest.mark.parametrize("env_id", IDS)
def test_the_allocator_sees_a_fault_only_when_it_is_known(env_id: str) -> None:
    """``faults_known=True``: the allocator gets ``B diag(g)`` and the narrowed limits, and meets
    a demand that the faulty plant can still produce; ``False``: it keeps the healthy ``B`` and
    limits, and the plant delivers ``B diag(g) u`` of its (healthy) answer, short of ``nu_d``."""
    lo, hi = make(env_id, None).unwrapped.actuator_limits
    j = 1
    g = np.ones(lo.size)
    g[j] = 0.5
    faults = [
        {"actuator": j, "effectiveness": 0.5},
        {"actuator": 0, "u_min": lo[0] + 0.1 * (hi[0] - lo[0]),
         "u_max": lo[0] + 0.9 * (hi[0] - lo[0])},
    ]  # fmt: skip
    want_lo, want_hi = lo.copy(), hi.copy()
    want_lo[0], want_hi[0] = faults[1]["u_min"], faults[1]["u_max"]
    for known in (True, False):
        env = make(env_id)
        env.reset(seed=0, options={"faults": faults, "faults_known": known})
        base, alloc = env.unwrapped, env.get_wrapper_attr("allocator")
        B = base.effectiveness_matrix().copy()
        # a demand the faulty plant can produce: B g u* with u* well inside the faulty box
        u_star = lo + np.linspace(0.4, 0.6, lo.size) * (hi - lo)
        nu_d = B @ (g * u_star)
        *_, info = env.step(nu_d)
        B_told = B  # the step's B (the arms' varies; the step told the allocator this one)
        if known:
            np.testing.assert_allclose(alloc.B, B_told * g, rtol=1e-15)
            np.testing.assert_array_equal(alloc.u_min, want_lo)
            np.testing.assert_array_equal(alloc.u_max, want_hi)
        else:
            np.testing.assert_allclose(alloc.B, B_told, rtol=1e-15)
            np.testing.assert_array_equal(alloc.u_min, lo)
            np.testing.assert_array_equal(alloc.u_max, hi)
        np.testing.assert_allclose(info["nu"], B @ (g * info["u"]), rtol=1e-12, atol=1e-9)
        assert info["vce"] == pytest.approx(np.linalg.norm(nu_d - B @ (g * info["u"])), abs=1e-9)
        tol_abs, tol_rel = alloc.attain_tolerance
        if known:  # met, to the allocator's documented tolerance (docs/allocation.md)
            assert info["vce"] <= tol_abs + tol_rel * np.linalg.norm(nu_d)
            assert info["alloc_status"] == "optimal"
        else:
            # the allocator met nu_d with the healthy B (nu_d = B (g u*) is attainable there), so
            # the plant falls short by exactly what the fault removed: (1 - g_j) B_j u_j
            short = B[:, j] * (1.0 - g[j]) * info["u"][j]
            np.testing.assert_allclose(nu_d - info["nu"], short,
                                       atol=tol_abs + tol_rel * np.linalg.norm(nu_d))  # fmt: skip
            assert info["vce"] > 100 * (tol_abs + tol_rel * np.linalg.norm(nu_d))
            assert info["alloc_status"] == "optimal"  # it believes it met the demand


# --------------------------------------------------------------------- reset clears
@pytest.mark.parametrize("env_id", IDS)
def test_a_reset_without_faults_clears_them(env_id: str) -> None:
    env = make(env_id)
    base, alloc = env.unwrapped, env.get_wrapper_attr("allocator")
    lo, hi = base.actuator_limits
    fault = {"actuator": 0, "u_min": 0.0, "u_max": 0.0, "effectiveness": 0.5}
    _, info = env.reset(seed=0, options={"faults": [fault]})
    assert len(info["faults"]) == 1 and alloc.u_max[0] == 0.0
    env.step(np.zeros(env.action_space.shape))
    _, info = env.reset(seed=0)
    assert "faults" not in info and not base.faults
    B = base.effectiveness_matrix()
    np.testing.assert_array_equal(base.plant_effectiveness(), B)
    got_lo, got_hi = base.plant_limits
    np.testing.assert_array_equal(got_lo, lo)
    np.testing.assert_array_equal(got_hi, hi)
    np.testing.assert_array_equal(alloc.B, B)
    np.testing.assert_array_equal(alloc.u_min, lo)
    np.testing.assert_array_equal(alloc.u_max, hi)
    # and the raw plant is whole again: a full command reaches actuator 0
    raw = make(env_id, None)
    raw.reset(seed=0, options={"faults": [fault]})
    raw.reset(seed=0)
    *_, info = raw.step(hi)
    assert info["u"][0] == hi[0] and "faults" not in info


# --------------------------------------------------------------------- parse errors
def _bad_specs(n_u: int, lo: float, hi: float) -> list[tuple[Any, dict[str, Any], type, str]]:
    """(faults, other options, error type, message regex) for actuator 0's box [lo, hi]."""
    mid = 0.5 * (lo + hi)
    q = re.escape
    return [
        ([{"actuator": 0, "tim": 1.0}], {}, TypeError, q("faults[0] has unknown keys ['tim']")),
        ([{"time": 1.0}], {}, ValueError, q("faults[0] needs an 'actuator' index")),
        ([{"actuator": 0}, {"actuator": n_u}], {}, ValueError,
         q(f"faults[1]['actuator'] must be an index in [0, {n_u}), got {n_u}")),
        ([{"actuator": -1}], {}, ValueError, q("faults[0]['actuator'] must be an index")),
        ([{"actuator": True}], {}, ValueError, q("faults[0]['actuator'] must be an index")),
        ([{"actuator": 1.0}], {}, ValueError, q("faults[0]['actuator'] must be an index")),
        ([{"actuator": 0, "u_min": lo - 1.0}], {}, ValueError,
         q("faults[0]['u_min'] = ") + ".*" + q("outside actuator 0's nominal limits")),
        ([{"actuator": 0, "u_max": hi + 1.0}], {}, ValueError,
         q("faults[0]['u_max'] = ") + ".*" + q("outside actuator 0's nominal limits")),
        ([{"actuator": 0, "u_min": mid + 0.1 * (hi - lo), "u_max": mid}], {}, ValueError,
         q("faults[0] has u_min ") + ".* > u_max"),
        ([{"actuator": 0, "effectiveness": 1.5}], {}, ValueError,
         q("faults[0]['effectiveness'] must be in [0, 1]")),
        ([{"actuator": 0, "effectiveness": -0.1}], {}, ValueError,
         q("faults[0]['effectiveness'] must be in [0, 1]")),
        ([{"actuator": 0, "time": "5"}], {}, TypeError, q("faults[0]['time'] must be a number")),
        ([{"actuator": 0, "u_max": None, "u_min": "0"}], {}, TypeError,
         q("faults[0]['u_min'] must be a number")),
        ([{"actuator": 0, "u_min": None, "u_max": "0"}], {}, TypeError,
         q("faults[0]['u_max'] must be a number")),
        ([{"actuator": 0, "effectiveness": True}], {}, TypeError,
         q("faults[0]['effectiveness'] must be a number")),
        ([{"actuator": 0, "time": float("nan")}], {}, ValueError,
         q("faults[0]['time'] must be finite")),
        ([{"actuator": 0, "time": -1.0}], {}, ValueError, q("faults[0]['time'] must be >= 0")),
        ([{"actuator": 0}], {"faults_known": "yes"}, TypeError,
         q("faults_known must be True or False")),
        (None, {"faults_known": 1}, TypeError, q("faults_known must be True or False")),
        ("actuator 0", {}, TypeError, q("faults must be a list of fault dicts, got str")),
        ([3], {}, TypeError, q("faults[0] must be a dict")),
        ([{"actuator": 0, "u_min": mid + 0.1 * (hi - lo)}, {"actuator": 0, "u_max": mid}], {},
         ValueError, q("faults on actuator 0 leave no command")),
    ]  # fmt: skip


@pytest.mark.parametrize("env_id", IDS)
def test_every_bad_fault_is_an_error_naming_it(env_id: str) -> None:
    env = make(env_id)
    lo, hi = env.unwrapped.actuator_limits
    for faults, options, error, message in _bad_specs(lo.size, float(lo[0]), float(hi[0])):
        with pytest.raises(error, match=message):
            env.reset(seed=0, options={"faults": faults, **options})
    # a bad reset leaves no fault behind: the next good one is healthy
    _, info = env.reset(seed=0)
    assert "faults" not in info


# ------------------------------------------------------- the spec's forms and its edges
@pytest.mark.parametrize("env_id", IDS)
def test_one_dict_or_a_fault_is_the_list_of_that_fault(env_id: str) -> None:
    """``faults`` may be one fault (a dict or a :class:`Fault`), as ``[that fault]``."""
    from allocenvs.envs.faults import Fault

    lo, hi = make(env_id, None).unwrapped.actuator_limits
    stuck = float(lo[0] + 0.25 * (hi[0] - lo[0]))
    want = [{"actuator": 0, "time": 0.0, "u_min": stuck, "u_max": stuck, "effectiveness": 0.5}]
    for spec in ({"actuator": 0, "u_min": stuck, "u_max": stuck, "effectiveness": 0.5},
                 Fault(0, u_min=stuck, u_max=stuck, effectiveness=0.5),
                 [Fault(0, 0.0, stuck, stuck, 0.5)]):  # fmt: skip
        env = make(env_id, None)
        _, info = env.reset(seed=0, options={"faults": spec})
        assert info["faults"] == want, spec
        *_, info = env.step(hi)
        assert info["u"][0] == stuck  # the plant holds actuator 0 where the fault says


@pytest.mark.parametrize("env_id", IDS)
def test_the_closed_ends_of_the_ranges_are_accepted(env_id: str) -> None:
    """``effectiveness`` in [0, 1] and ``u_min``/``u_max`` within the nominal limits are closed
    ranges (module docstring): effectiveness 0 removes actuator 1's column of ``B``, and an
    actuator stuck exactly at its nominal ``u_max`` (or ``u_min``) is a valid fault."""
    env = make(env_id, None)
    lo, hi = env.unwrapped.actuator_limits
    j = lo.size - 1  # the last actuator (DiffDrive's is actuator 1, with both faults)
    faults = [{"actuator": 1, "effectiveness": 0.0},
              {"actuator": 0, "u_min": float(hi[0]), "u_max": float(hi[0])},
              {"actuator": j, "u_min": float(lo[j]), "u_max": float(lo[j])}]  # fmt: skip
    env.reset(seed=0, options={"faults": faults})
    B = env.unwrapped.effectiveness_matrix().copy()
    g = np.ones(lo.size)
    g[1] = 0.0
    np.testing.assert_array_equal(env.unwrapped.plant_effectiveness(), B * g)
    mid = (lo + hi) / 2
    *_, info = env.step(mid)
    assert info["u"][0] == hi[0] and info["u"][j] == lo[j]
    np.testing.assert_allclose(info["nu"], B @ (g * info["u"]), rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("env_id", IDS)
def test_a_fault_at_exactly_a_step_time_acts_from_that_step(env_id: str) -> None:
    """A fault whose ``time`` is exactly ``3 dt`` (the env's own ``k * dt``) is active from the
    step that starts at ``3 dt``: steps 0-2 are healthy, step 3 has the actuator dead."""
    env = make(env_id, None)
    dt = env.unwrapped.control_dt
    lo, hi = env.unwrapped.actuator_limits
    t0 = 3 * dt
    env.reset(seed=0, options={"faults": [{"actuator": 0, "time": t0, "u_min": lo[0],
                                           "u_max": lo[0]}]})  # fmt: skip
    u = (lo + hi) / 2
    for k in range(5):
        *_, info = env.step(u)
        assert env.unwrapped.plant_limits[1][0] == (lo[0] if k >= 3 else hi[0]), k
        assert info["u"][0] == (lo[0] if k >= 3 else u[0]), k
        assert len(info["faults"]) == (1 if k >= 2 else 0), k  # at info["time"] = (k + 1) dt


def test_parse_default_and_faults_known_without_faults() -> None:
    """``faults_known`` is True by default (module docstring), also for ``FaultSchedule.parse``
    called without it, and the schedule keeps the value given even when it has no faults."""
    from allocenvs.envs.faults import FaultSchedule

    lo, hi = np.zeros(2), np.ones(2)
    assert FaultSchedule.parse([{"actuator": 0, "u_max": 0.5}], lo, hi).known is True
    assert FaultSchedule.parse(None, lo, hi).known is True
    env = make("DiffDrive-Alloc-v0")
    for known in (True, False):
        env.reset(seed=0, options={"faults_known": known})
        assert env.unwrapped.faults.known is known
