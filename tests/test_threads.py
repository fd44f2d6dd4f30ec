"""One core per env process (issue 17): stepping with resets takes one core, not two.

The measurement runs in a fresh interpreter whose environment has none of the
variables that set BLAS threads (the defaults a user gets).  Process CPU time
over wall time cannot exceed 1 because of other processes' load (they can
only lower it), so the bound of 1.1 holds on a busy 2-core machine; above it,
a second thread of the env process was busy (without the limit of
:mod:`allocenvs.core.threads`, scipy's OpenBLAS workers spinning after
``scipy.linalg.expm``: in every ROV and quadrotor reset before the reference
models cached it, in a reset to new poles, the ``"random"`` task, since).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from allocenvs.core.threads import OPT_OUT_VAR, USER_THREAD_VARS, setup_threads

#: the variables removed from the child's environment
THREAD_VARS = (*USER_THREAD_VARS, "MKL_NUM_THREADS", "NUMBA_NUM_THREADS", OPT_OUT_VAR)
#: the bound on process CPU time over wall time
BOUND = 1.1
#: the bound on the CPU time of the process's other threads over wall time
OTHERS_BOUND = 0.05

CHILD = textwrap.dedent(
    """
    import json, sys, time, warnings
    warnings.filterwarnings("ignore")
    import numpy as np
    import gymnasium as gym
    from allocenvs.envs import ENV_IDS

    WALL = float(sys.argv[1])
    out = {}
    for env_id in ENV_IDS:
        env = gym.make(f"allocenvs:{env_id}")  # the id's default: its recommended allocator
        env.action_space.seed(0)
        rng = np.random.default_rng(0)
        low, high = env.action_space.low, env.action_space.high
        actions = rng.uniform(low, high, size=(1000, low.size)).astype(np.float32)
        env.reset(seed=0)
        for k in range(100):  # warm-up: kernels compiled or loaded, caches filled
            if any(env.step(actions[k])[2:4]):
                env.reset(seed=k)
        env.reset(seed=1)
        tasks = type(env.unwrapped).TASKS
        c0, m0, w0 = time.process_time(), time.thread_time(), time.perf_counter()
        n = resets = 0
        while time.perf_counter() - w0 < WALL or resets < 3:
            _, _, terminated, truncated, _ = env.step(actions[n % 1000])
            n += 1
            if terminated or truncated or n % 200 == 0:  # every task, "random" (new poles) too
                env.reset(seed=n, options={"trajectory": tasks[resets % len(tasks)]})
                resets += 1
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        main = time.thread_time() - m0
        out[env_id] = {"ratio": cpu / wall, "others": (cpu - main) / wall, "steps": n,
                       "resets": resets, "wall": wall}
        env.close()
    import threadpoolctl
    out["threadpools"] = threadpoolctl.threadpool_info()
    print(json.dumps(out))
    """
)


def _run_child(wall: float, **extra_env: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in THREAD_VARS}
    env.update(extra_env)
    proc = subprocess.run(
        [sys.executable, "-c", CHILD, str(wall)],
        env=env, capture_output=True, text=True, timeout=900, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_env_process_stays_on_one_core() -> None:
    out = _run_child(1.2)
    pools = out.pop("threadpools")
    over = {k: round(v["ratio"], 3) for k, v in out.items() if v["ratio"] > BOUND}
    assert not over, (
        f"process CPU time / wall time above {BOUND} while stepping (with resets): {over}; "
        f"all: { {k: round(v['ratio'], 3) for k, v in out.items()} }; thread pools: {pools}"
    )
    # under load the ratio stays near 1 even with a spinning thread (it takes the main
    # thread's core time); the CPU time of the threads other than the stepping one does not
    busy = {k: round(v["others"], 3) for k, v in out.items() if v["others"] > OTHERS_BOUND}
    assert not busy, (
        f"threads other than the stepping one took more than {OTHERS_BOUND} of the wall time: "
        f"{busy}; thread pools: {pools}"
    )
    for env_id, v in out.items():  # the resets are in the measured window
        assert v["resets"] >= 3, (env_id, v)
    scipy_own = [p for p in pools if "scipy.libs" in p["filepath"]]
    assert all(p["num_threads"] == 1 for p in scipy_own), pools


def test_opt_out_and_users_variables_leave_blas_alone() -> None:
    assert setup_threads({OPT_OUT_VAR: "keep"}) is None
    for var in USER_THREAD_VARS:
        assert setup_threads({var: "2"}) is None


@pytest.mark.parametrize("value", ["0", "-1", "two", "1.5"])
def test_bad_opt_out_value_is_an_error_naming_the_variable(value: str) -> None:
    with pytest.raises(ValueError, match=OPT_OUT_VAR):
        setup_threads({OPT_OUT_VAR: value})


def test_numpys_blas_is_left_alone() -> None:
    """Only scipy's bundled OpenBLAS is limited: numpy's (a user's ``@``) keeps its threads."""
    code = (
        "import threadpoolctl, json; before = threadpoolctl.threadpool_info(); import allocenvs; "
        "print(json.dumps([before, threadpoolctl.threadpool_info()]))"
    )
    env = {k: v for k, v in os.environ.items() if k not in THREAD_VARS}
    argv = [sys.executable, "-c", "import numpy, scipy.linalg; " + code]
    proc = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=300, check=True)
    before, after = json.loads(proc.stdout.strip().splitlines()[-1])
    threads = {p["filepath"]: p["num_threads"] for p in before}
    for pool in after:
        if "scipy.libs" in pool["filepath"]:
            assert pool["num_threads"] == 1, after
        else:
            assert pool["num_threads"] == threads[pool["filepath"]], (before, after)
