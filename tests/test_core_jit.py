"""allocenvs.core.jit: the numba kernels compile and run where no cache can be written."""

from __future__ import annotations

import subprocess
import sys
import textwrap


def test_import_and_solve_without_any_cache_locator(tmp_path) -> None:
    """Read-only install: numba finds no cache location (only NUMBA_CACHE_DIR would do).

    Before core.jit's fallback, ``import allocenvs`` raised ``RuntimeError: cannot
    cache function ...: no locator available``.
    """
    code = textwrap.dedent(
        """
        import numba.core.caching as c
        c.CacheImpl._locator_classes = [
            k for k in c.CacheImpl._locator_classes if k.__name__ == "_UserProvidedCacheLocator"
        ]
        import numpy as np
        import allocenvs
        from allocenvs.allocation import make_allocator
        for name in ("wls", "pdip", "simplex", "dca", "pinv"):
            r = make_allocator(name, np.eye(2), -1, 1)(np.array([0.5, -0.25]))
            assert r.status == "optimal" and r.vce < 1e-4, (name, r)
        print("ok")
        """
    )
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "TMPDIR": str(tmp_path)}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().endswith("ok")


ROV_STEP = """
import sys
sys.path.insert(0, sys.argv[1])
import numpy as np
import allocenvs
from allocenvs.envs.rov import ROVEnv
assert allocenvs.__file__.startswith(sys.argv[1]), allocenvs.__file__
env = ROVEnv()  # the raw plant: the action is u
env.reset(seed=0)
for _ in range(20):
    obs = env.step(np.full(4, 10.0))[0]
print(repr(float(env.state[4])))  # sway velocity: linear in the thrust
"""


def _rov_step(root) -> float:
    import os

    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}  # in-tree cache
    out = subprocess.run([sys.executable, "-c", ROV_STEP, str(root)], env=env,
                         capture_output=True, text=True, check=True)  # fmt: skip
    return float(out.stdout.strip())


def test_an_env_kernel_follows_an_edit_of_the_plant_it_inlines(tmp_path) -> None:
    """numba checks a cached kernel against its own file; envs/rov.py's step kernel inlines
    plants/rov.py's.  After an edit of the plant (B doubled), a fresh process must run the
    edited plant through the env, not the env kernel cached with the old one."""
    import shutil
    from pathlib import Path

    src = Path(__file__).resolve().parents[1] / "allocenvs"
    shutil.copytree(src, tmp_path / "allocenvs", ignore=shutil.ignore_patterns("__pycache__"))
    before = _rov_step(tmp_path)
    assert list((tmp_path / "allocenvs" / "envs" / "__pycache__").glob("rov*.nbi"))  # cached
    plant = tmp_path / "allocenvs" / "plants" / "rov.py"
    text = plant.read_text()
    target = "return p[_P_B + N_INPUT * i + j]"
    assert target in text, "the edit's target moved: update this test"
    plant.write_text(text.replace(target, "return 2.0 * p[_P_B + N_INPUT * i + j]"))
    after = _rov_step(tmp_path)
    assert before != 0.0 and abs(after / before - 2.0) < 0.05  # twice the thrust, 20 ms on
