"""The soak script's quick run (a few seconds): every allocator, the contract on every call."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_soak_quick_runs_clean() -> None:
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "soak.py"), "--quick", "--section", "alloc"],
        capture_output=True, text=True, timeout=600, cwd=ROOT,
    )  # fmt: skip
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "## soak: alloc" in out.stdout
    assert "resident memory" in out.stdout
    assert "checks run (gates)" in out.stdout  # each gate ran on its share of calls (exit 0)
    for name in ("pinv", "wls", "osqp", "sla", "dca"):
        assert f"| {name} |" in out.stdout


def test_soak_env_quick_runs_clean() -> None:
    """Every id x allocator x preset under random and extreme actions, faults and resets;
    no RuntimeWarning on the way (one from the soak's own action draw was printed before)."""
    out = subprocess.run(
        [sys.executable, "-W", "error::RuntimeWarning", str(ROOT / "scripts" / "soak.py"),
         "--section", "env", "--calls", "1500"],
        capture_output=True, text=True, timeout=600, cwd=ROOT,
    )  # fmt: skip
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "## soak: env" in out.stdout
    for label in ("ROV/wls/thesis", "Quadrotor/raw/default", "CoopManipulators/sla/default"):
        assert f"| {label} |" in out.stdout


def test_an_unbounded_action_space_never_raises_on_what_it_contains() -> None:
    """Reliability: with the thesis preset (unbounded demand) 1e300 and inf are answered."""
    import gymnasium as gym
    import numpy as np

    for env_id in ("DiffDrive-Alloc-v0", "ROV-Alloc-v0", "Quadrotor-Alloc-v0"):
        for name in ("linf", "wls", "dca", "simplex", "pdip", "osqp", "pinv"):
            env = gym.make(f"allocenvs:{env_id}", allocator=name, preset="thesis")
            env.reset(seed=0)
            n = env.action_space.shape[0]
            assert np.all(np.isinf(env.action_space.high))  # the space contains all of these
            for demand in (np.full(n, 1e300), np.full(n, -np.inf), np.full(n, 3e10)):
                info = env.step(demand)[4]
                lo, hi = env.unwrapped.plant_limits
                assert np.all(info["u"] >= lo) and np.all(info["u"] <= hi)
                assert np.isfinite(info["vce"]) and info["alloc_status"] != "optimal"


def test_soak_table_is_the_documented_markdown() -> None:
    """The report's table, from a hand-made tally, line by line (written out by hand)."""
    from collections import Counter

    from allocenvs.agents.soak import table
    from allocenvs.allocation.soak import Tally

    gates = Counter({"contract": 4, "qp_met": 2})
    t = Tally(calls=4, statuses=Counter({"optimal": 3, "failed": 1}), violations=["x"],
              slowest_us=12.6, seconds=20e-6, gates=gates)  # fmt: skip
    plain = Tally(calls=1, statuses=Counter({"saturated": 1}), seconds=1e-6, slowest_us=1.0)
    assert table({"wls": t, "pinv": plain}).splitlines() == [
        "| method | calls | optimal | saturated | max_iter | no_scale | failed | violations "
        "| mean µs | slowest µs |",
        "|---|---|---|---|---|---|---|---|---|---|",
        "| wls | 4 | 3 | 0 | 0 | 0 | 1 | 1 | 5.0 | 13 |",
        "| pinv | 1 | 0 | 1 | 0 | 0 | 0 | 0 | 1.0 | 1 |",
        "",
        "checks run (gates):",
        "",
        "| method | contract | exact_met | qp_success | qp_met |",
        "|---|---|---|---|---|",
        "| wls | 4 | 0 | 0 | 2 |",
    ]
    assert "checks run" not in table({"pinv": plain})
