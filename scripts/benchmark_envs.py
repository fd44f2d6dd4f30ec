"""Steps per second of every environment id x allocator, in one process.

For each id the robot's classical controller drives trajectory 1 (so the
demands are the realistic ones, about as often saturated as in the
experiments), and only ``env.step`` is timed.  Reported per row: steps/s,
the real-time factor (simulated seconds per wall second, ``dt`` x steps/s)
and the allocation's share of the step time (the allocator's own call, timed
inside the wrapper, over the whole step).

Usage::

    python scripts/benchmark_envs.py                 # full run
    python scripts/benchmark_envs.py --steps 300     # quick run
    python scripts/benchmark_envs.py --output results/bench_envs
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from agents.classical import controller_for
from agents.reporting import write_results
from allocenvs.allocation import ALLOCATORS, AllocationResult, Allocator
from allocenvs.envs import ENV_IDS

VEHICLE_ALLOCATORS = [None, *[a for a in sorted(ALLOCATORS) if a != "sla"]]
ARM_ALLOCATORS = [None, "sla", "wls", "osqp", "pdip", "none"]


class TimedAllocator:
    """Wraps an allocator's ``solve`` (what the env wrapper calls) and adds up its wall time."""

    def __init__(self, inner: Allocator) -> None:
        self.inner = inner
        self.seconds = 0.0

    def solve(self, nu_d: Any) -> AllocationResult:
        t0 = time.perf_counter()
        res = self.inner.solve(nu_d)
        self.seconds += time.perf_counter() - t0
        return res

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


def bench(env_id: str, allocator: str | None, steps: int) -> dict[str, Any]:
    extra = {} if allocator is None else {"demand_bounds": None}  # the controller's raw demand
    env = gym.make(f"allocenvs:{env_id}", allocator=allocator, **extra)
    base = env.unwrapped
    timed = None
    if allocator is not None:
        timed = TimedAllocator(env.get_wrapper_attr("allocator"))
        env.set_wrapper_attr("allocator", timed)
    ctrl = controller_for(env_id, 1)
    obs, _ = env.reset(seed=0, options={"trajectory": 1})
    ctrl.reset()
    # raw plant: send the pseudo-inverse of the demand (computed once, outside the timing)
    P = np.linalg.pinv(base.effectiveness_matrix())  # type: ignore[attr-defined]
    spent = 0.0
    done = 0
    warmup = min(100, steps)  # compiled kernels and caches settle first, untimed
    for k in range(warmup + steps):
        demand, _ = ctrl.predict(obs)
        action = P @ demand if allocator is None else demand
        t0 = time.perf_counter()
        obs, _, terminated, truncated, _ = env.step(action)
        if k >= warmup:
            spent += time.perf_counter() - t0
            done += 1
        elif k == warmup - 1 and timed is not None:
            timed.seconds = 0.0
        if terminated or truncated:
            obs, _ = env.reset(seed=0, options={"trajectory": 1})
            ctrl.reset()
    dt = float(base.dt)  # type: ignore[attr-defined]
    rate = done / spent
    share = (timed.seconds / spent) if timed is not None else 0.0
    return {
        "env": env_id,
        "allocator": allocator or "raw",
        "dt_s": dt,
        "steps_per_s": rate,
        "real_time_factor": rate * dt,
        "us_per_step": 1e6 / rate,
        "allocation_share": share,
    }


def markdown(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| env | allocator | dt (s) | steps/s | µs/step | real-time factor | allocation share |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['env']} | {r['allocator']} | {r['dt_s']:g} | {r['steps_per_s']:.0f} | "
            f"{r['us_per_step']:.1f} | {r['real_time_factor']:.1f}× | "
            f"{100 * r['allocation_share']:.0f} % |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000, help="timed steps per row")
    parser.add_argument("--env", action="append", choices=sorted(ENV_IDS), default=None,
                        help="only these ids (repeatable)")  # fmt: skip
    parser.add_argument("--output", type=Path, default=None, help="also write OUTPUT.csv/.md")
    args = parser.parse_args(argv)
    if args.steps < 10:
        parser.error("--steps must be at least 10")
    rows = []
    for env_id in args.env or list(ENV_IDS):
        allocs = ARM_ALLOCATORS if env_id == "CoopManipulators-Alloc-v0" else VEHICLE_ALLOCATORS
        steps = max(10, args.steps // 10) if env_id == "CoopManipulators-Alloc-v0" else args.steps
        for allocator in allocs:
            rows.append(bench(env_id, allocator, steps))
            print(f"  {env_id} {allocator or 'raw'}: done", file=sys.stderr, flush=True)
    table = markdown(rows)
    print(table)
    if args.output is not None:
        write_results(rows, table, args.output)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
