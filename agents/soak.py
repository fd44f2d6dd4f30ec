"""The soak run: the allocator soak, the env soak, and their report.

Sections: ``alloc``, the allocators (:func:`allocenvs.allocation.soak.soak_alloc`);
``env``, every env id x allocator x preset (:func:`soak_env`).  :func:`soak` runs
the chosen ones and prints, per section, a table per method or env case (calls,
statuses, violations, mean and slowest call), the checks each method ran, and
the process' resident memory at the start, after the warm-up and at the end;
the first violations of each go to standard error.  ``scripts/soak.py`` is its
command line.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any, TextIO

import numpy as np

from allocenvs.allocation import ALLOCATORS, STATUSES
from allocenvs.allocation.soak import SoakResult, Tally, flag_silent_gates, rss_mib, soak_alloc

from .tabular import markdown_table

__all__ = ["SECTIONS", "soak", "soak_env", "table"]


def _env_demand(rng: np.random.Generator, space: Any) -> np.ndarray:
    """An action: inside the space, at its corners, far beyond it, or +-inf (the space allows
    whatever it contains: an unbounded one contains 1e300 and inf)."""
    lo, hi = space.low.astype(np.float64), space.high.astype(np.float64)
    kind = rng.choice(["inside", "corner", "huge", "inf"], p=[0.6, 0.2, 0.15, 0.05])
    finite = np.isfinite(lo) & np.isfinite(hi)
    lo_f, hi_f = np.where(finite, lo, 0.0), np.where(finite, hi, 0.0)  # inf - inf is NaN
    mid = np.where(finite, 0.5 * (lo_f + hi_f), 0.0)
    half = np.where(finite, 0.5 * (hi_f - lo_f), 10.0)
    if kind == "inside":
        a = mid + half * rng.uniform(-1, 1, lo.shape)
    elif kind == "corner":
        a = mid + half * rng.choice([-1.0, 1.0], lo.shape)
    elif kind == "huge":
        a = mid + half * rng.choice([-1.0, 1.0], lo.shape) * 10.0 ** rng.uniform(0, 300, lo.shape)
    else:
        a = np.where(rng.uniform(size=lo.shape) < 0.5, np.inf, -np.inf)
    return np.clip(a, lo, hi)  # what the space contains (inf where it is unbounded)


def soak_env(calls: int, seed: int = 0) -> SoakResult:
    """About ``calls`` env steps over every id x allocator x preset.

    Random and extreme actions, random tasks and resets, and actuator faults
    starting mid-episode (dead, stuck or at a fraction of their effectiveness,
    the allocator told or not).  Checked at every step: no exception, a finite
    observation and reward >= 0, ``u`` inside the plant's limits then,
    ``nu == B u`` with the plant's ``B`` and ``vce == ||nu_d - nu||``.
    """
    import gymnasium as gym

    import allocenvs  # noqa: F401 (registers the ids)
    from allocenvs.envs import ENV_IDS, RobotEnv

    rng = np.random.default_rng(seed)
    tallies: dict[str, Tally] = {}
    warm: float | None = None
    cases = []
    for env_id in ENV_IDS:
        names = sorted(ALLOCATORS) if env_id.startswith("Coop") else [
            a for a in sorted(ALLOCATORS) if a != "sla"]  # fmt: skip
        cases += [(env_id, a, p) for a in [None, *names] for p in ("default", "thesis")]
    per_case = max(20, calls // len(cases))
    for k, (env_id, name, preset) in enumerate(cases):
        label = f"{env_id.split('-Alloc')[0]}/{name or 'raw'}/{preset}"
        t = tallies.setdefault(label, Tally())
        env = gym.make(env_id, allocator=name, preset=preset, control_dt=0.01,
                       physics_dt=0.001 if not env_id.startswith("Diff") else 0.01)  # fmt: skip
        base = env.unwrapped
        assert isinstance(base, RobotEnv)
        n_u = base.actuator_limits[0].shape[0]
        steps = 0
        while steps < per_case:
            j = int(rng.integers(n_u))
            lo_j, hi_j = base.actuator_limits[0][j], base.actuator_limits[1][j]
            fault = rng.choice(["none", "dead", "stuck", "weak"])
            faults = []
            if fault != "none":
                at = float(rng.uniform(0.0, 0.2))
                value = float(np.clip(0.0, lo_j, hi_j)) if fault == "dead" else float(
                    rng.uniform(lo_j, hi_j))  # fmt: skip
                faults = [{"actuator": j, "time": at, "effectiveness": float(rng.uniform(0, 1))}
                          if fault == "weak" else
                          {"actuator": j, "time": at, "u_min": value, "u_max": value}]  # fmt: skip
            traj = [1, 2, 3, "random"][int(rng.integers(4))]
            options = {"trajectory": traj, "faults": faults, "faults_known": bool(rng.integers(2))}
            try:
                env.reset(seed=int(rng.integers(1 << 30)), options=options)
            except Exception as exc:
                t.violations.append(f"reset {options}: {type(exc).__name__}: {exc}")
                break
            for _ in range(int(rng.integers(5, 60))):
                action = _env_demand(rng, env.action_space)
                t0 = time.perf_counter()
                try:
                    obs, reward, terminated, truncated = base.step_without_info(action)
                except Exception as exc:
                    t.violations.append(f"step {action}: {type(exc).__name__}: {exc}")
                    break
                dt = time.perf_counter() - t0
                t.seconds += dt
                t.slowest_us = max(t.slowest_us, 1e6 * dt)
                t.calls += 1
                steps += 1
                r = base.last_step
                t.statuses[r.status] += 1
                problems = _step_problems(base, obs, reward, r)
                if problems:
                    t.violations.append(f"{options}: {'; '.join(problems)}")
                if terminated or truncated:
                    break
        env.close()
        if k == 0:
            warm = rss_mib()
    return SoakResult(tallies, warm)


def _step_problems(base: Any, obs: np.ndarray, reward: float, r: Any) -> list[str]:
    """What is wrong with one env step (``r``: its ``last_step`` record)."""
    lo, hi = base.plant_limits
    problems = []
    if not (np.all(np.isfinite(obs)) and np.isfinite(reward) and reward >= 0):
        problems.append("non-finite observation or reward")
    if r.termination != "non-finite state":
        if not (np.all(r.u >= lo) and np.all(r.u <= hi)):
            problems.append(f"u {r.u} outside [{lo}, {hi}]")
        nu = r.B @ r.u
        scale = 1.0 + float(np.max(np.abs(r.B) @ np.abs(r.u)))
        if not np.all(np.abs(nu - r.nu) <= 1e-9 * scale):
            problems.append(f"nu {r.nu} != B u {nu}")
        d = r.nu_d - r.nu
        big = float(np.max(np.abs(d))) if d.size else 0.0
        err = big * float(np.linalg.norm(d / big)) if big > 0 else 0.0
        if not (err == r.vce or abs(err - r.vce) <= 1e-9 * (1.0 + err)):
            problems.append(f"vce {r.vce} != {err}")
    return problems


#: the checks of the allocator soak, as the columns of its second table
GATES = ("contract", "exact_met", "qp_success", "qp_met")


def table(tallies: dict[str, Tally]) -> str:
    """The tallies as a Markdown table, and the checks each method ran if any were gated."""
    rows = [
        {"method": name, "calls": t.calls, **{s: t.statuses.get(s, 0) for s in STATUSES},
         "violations": len(t.violations), "mean_us": 1e6 * t.seconds / max(t.calls, 1),
         "slowest_us": t.slowest_us}
        for name, t in tallies.items()
    ]  # fmt: skip
    columns = {
        "method": "method", "calls": "calls", **{s: s for s in STATUSES},
        "violations": "violations", "mean_us": "mean µs", "slowest_us": "slowest µs",
    }  # fmt: skip
    formats = {"mean_us": lambda v: f"{v:.1f}", "slowest_us": lambda v: f"{v:.0f}"}
    out = markdown_table(rows, columns, formats)
    gated = {name: t for name, t in tallies.items() if set(t.gates) - {"contract"}}
    if gated:
        gate_rows = [{"method": name, **{g: t.gates.get(g, 0) for g in GATES}}
                     for name, t in gated.items()]  # fmt: skip
        out += "\n\nchecks run (gates):\n\n" + markdown_table(gate_rows, ["method", *GATES])
    return out


SECTIONS: dict[str, Callable[[int, int], SoakResult]] = {
    "alloc": soak_alloc,
    "env": soak_env,
}


def soak(
    section: str, calls: int, seed: int = 0, out: TextIO | None = None, err: TextIO | None = None
) -> bool:
    """Run ``section`` (a key of :data:`SECTIONS`, or ``"all"``) and print its report.

    The report goes to ``out`` (default standard output), the first five
    violations of each method to ``err`` (default standard error).  Returns
    whether any call violated the contract (or a required check ran too rarely).
    """
    if section not in (*SECTIONS, "all"):
        raise ValueError(f"section must be one of {[*SECTIONS, 'all']}, got {section!r}")
    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    failed = False
    for name, run in SECTIONS.items():
        if section not in (name, "all"):
            continue
        rss0 = rss_mib()
        t0 = time.perf_counter()
        result = run(calls, seed)
        tallies = result.tallies
        if name == "alloc":
            flag_silent_gates(tallies)
        wall = time.perf_counter() - t0
        rss1 = rss_mib()
        total = sum(t.calls for t in tallies.values())
        print(f"## soak: {name} ({total} calls, {wall:.1f} s, seed {seed})\n", file=out)
        print(table(tallies), file=out)
        warm = result.warm_rss_mib
        after = f", {warm:.1f} MiB after the warm-up (10 problems)" if warm is not None else ""
        print(
            f"\nresident memory: {rss0:.1f} MiB at the start{after}, {rss1:.1f} MiB at the end",
            file=out,
        )
        for method, t in tallies.items():
            for v in t.violations[:5]:
                print(f"VIOLATION {method}: {v}", file=err)
            failed = failed or bool(t.violations)
    return failed
