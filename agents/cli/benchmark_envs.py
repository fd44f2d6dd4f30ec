"""Steps per second of every environment id x allocator, and rendering's frames per second.

For each id the robot's classical controller drives trajectory 1 (so the
demands are the realistic ones, about as often saturated as in the
experiments), and only ``env.step`` is timed.  Reported per row: steps/s,
the real-time factor (simulated seconds per wall second, ``control_dt`` x
steps/s) and the allocation's share of the step time (the allocator's own
call, timed inside the env, over the whole step), and the time of a
``reset()`` (the median of ``RESETS``, each with trajectory 1) in milliseconds and
as a ratio to the same row's step.  A second table gives the
frames per second of ``render()`` in ``rgb_array`` mode, per id.

Usage (``python scripts/benchmark_envs.py`` in a clone takes the same options)::

    allocenvs benchmark-envs                 # full run
    allocenvs benchmark-envs --steps 300     # quick run
    allocenvs benchmark-envs --output results/bench_envs
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from allocenvs.agents.classical import controller_for
from allocenvs.agents.tabular import markdown_table, progress, write_results
from allocenvs.allocation import ALLOCATORS, AllocationResult, AllocatorLike
from allocenvs.envs import ENV_IDS, RobotEnv

VEHICLE_ALLOCATORS = [None, *[a for a in sorted(ALLOCATORS) if a != "sla"]]
ARM_ALLOCATORS = [None, "sla", "wls", "osqp", "pdip", "pinv"]


class TimedAllocator:
    """Wraps an allocator's ``solve`` (what the env calls) and adds up its wall time."""

    def __init__(self, inner: AllocatorLike) -> None:
        self.inner = inner
        self.seconds = 0.0

    def solve(self, nu_d: Any) -> AllocationResult:
        t0 = time.perf_counter()
        res = self.inner.solve(nu_d)
        self.seconds += time.perf_counter() - t0
        return res

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


#: resets timed per row (their median is reported)
RESETS = 11


def bench(env_id: str, allocator: str | None, steps: int) -> dict[str, Any]:
    """Time ``steps`` env steps (after a warm-up) with the classical controller's demands."""
    ref = gym.make(f"allocenvs:{env_id}", preset="thesis")  # the controller's env
    ctrl = controller_for(ref)
    env = gym.make(f"allocenvs:{env_id}", preset="thesis", allocator=allocator)
    base = env.unwrapped
    assert isinstance(base, RobotEnv)
    timed = None
    if base.allocator is not None:
        timed = TimedAllocator(base.allocator)
        base.allocator = timed  # duck-typed: solve/update/reset (the rest through __getattr__)
    # raw plant: send the pseudo-inverse of the demand (computed once, outside the timing)
    P = np.linalg.pinv(base.effectiveness_matrix())
    obs, _ = env.reset(seed=0, options={"trajectory": 1})
    ctrl.reset()
    spent, done = 0.0, 0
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
    rate = done / spent
    resets = []
    for _ in range(RESETS):
        t0 = time.perf_counter()
        env.reset(seed=0, options={"trajectory": 1})
        resets.append(time.perf_counter() - t0)
    reset_s = float(np.median(resets))
    return {
        "env": env_id,
        "allocator": allocator or "raw",
        "control_dt_s": float(base.control_dt),
        "steps_per_s": rate,
        "real_time_factor": rate * float(base.control_dt),
        "us_per_step": 1e6 / rate,
        "allocation_share": (timed.seconds / spent) if timed is not None else 0.0,
        "reset_ms": 1e3 * reset_s,
        "reset_in_steps": reset_s * rate,
    }


def bench_render(env_id: str, frames: int) -> dict[str, Any]:
    """Frames per second of ``render()`` (rgb_array), the artists moved each frame."""
    env = gym.make(f"allocenvs:{env_id}", render_mode="rgb_array")
    env.reset(seed=0)
    env.render()  # the figure is built on the first call
    spent = 0.0
    for _ in range(frames):
        env.step(env.action_space.sample())
        t0 = time.perf_counter()
        env.render()
        spent += time.perf_counter() - t0
    env.close()
    return {"env": env_id, "frames": frames, "frames_per_s": frames / spent}


STEP_COLUMNS = {
    "env": "env",
    "allocator": "allocator",
    "control_dt_s": "control_dt (s)",
    "steps_per_s": "steps/s",
    "us_per_step": "µs/step",
    "vs_raw": "steps/s vs the raw plant",
    "real_time_factor": "real-time factor",
    "allocation_share": "allocation share",
    "reset_ms": "reset (ms)",
    "reset_in_steps": "reset / step",
}
FORMATS = {
    "steps_per_s": lambda v: f"{v:.0f}",
    "us_per_step": lambda v: f"{v:.1f}",
    "real_time_factor": lambda v: f"{v:.1f}×",
    "vs_raw": lambda v: f"{v:.2f}×",
    "allocation_share": lambda v: f"{100 * v:.0f} %",
    "frames_per_s": lambda v: f"{v:.1f}",
    "control_dt_s": lambda v: f"{v:g}",
    "reset_ms": lambda v: f"{v:.2f}",
    "reset_in_steps": lambda v: f"{v:.0f}×",
}  # fmt: skip


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000, help="timed steps per row")
    parser.add_argument("--frames", type=int, default=50, help="timed frames per id")
    parser.add_argument("--env", action="append", choices=sorted(ENV_IDS), default=None,
                        help="only these ids (repeatable)")  # fmt: skip
    parser.add_argument("--output", type=Path, default=None, help="also write OUTPUT.csv/.md")
    args = parser.parse_args(argv)
    if args.steps < 10:
        parser.error("--steps must be at least 10")
    ids = args.env or list(ENV_IDS)
    cases = []
    for env_id in ids:
        arms = env_id == "CoopManipulators-Alloc-v0"
        steps = max(10, args.steps // 10) if arms else args.steps
        cases += [(env_id, a, steps) for a in (ARM_ALLOCATORS if arms else VEHICLE_ALLOCATORS)]
    rows = [bench(e, a, n) for e, a, n in progress(cases, desc="env benchmark")]
    raw = {r["env"]: r["steps_per_s"] for r in rows if r["allocator"] == "raw"}
    for r in rows:  # the reference of the same id, measured in the same run
        r["vs_raw"] = r["steps_per_s"] / raw[r["env"]]
    renders = [bench_render(e, max(2, args.frames)) for e in progress(ids, desc="render")]
    table = markdown_table(rows, STEP_COLUMNS, FORMATS)
    table += "\n\n" + markdown_table(renders, {"env": "env", "frames_per_s": "render frames/s"},
                                     FORMATS)  # fmt: skip
    print(table)
    if args.output is not None:
        write_results(rows, table, args.output)
        write_results(renders, table, args.output.with_name(args.output.name + "_render"))
    return 0
