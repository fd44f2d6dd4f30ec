"""A plant's cached RK4 stepper follows edits of the plant's source.

numba checks a cached function against its own source file only; the stepper's
code lives in ``allocenvs/core/integrate.py`` while the derivative compiled into
it lives in the plant module.  Two fresh processes share one cache directory:
the second, after the plant's ``_derivative`` changed sign, must integrate the
new derivative, not load the stepper compiled with the old one.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

PLANT = """
import numpy as np
from allocenvs.core.integrate import rk4_stepper
from allocenvs.core.jit import njit_cached


@njit_cached
def _derivative(s, w, p, ds):
    ds[0] = {sign} s[0]


_rk4 = rk4_stepper(__name__)
"""

RUN = (
    "import numpy as np, sys; sys.path.insert(0, sys.argv[1]); import fake_plant; "
    "print(float(fake_plant._rk4(np.ones(1), np.zeros(1), np.zeros(1), 0.1, 10)[0]))"
)


def _run(tmp_path: Path, sign: str) -> float:
    (tmp_path / "fake_plant.py").write_text(PLANT.format(sign=sign))
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    out = subprocess.run(
        [sys.executable, "-c", RUN, str(tmp_path)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        cwd=Path(__file__).resolve().parents[1],
    )
    return float(out.stdout.strip())


def test_stepper_is_recompiled_after_the_plant_changes(tmp_path: Path) -> None:
    grow = _run(tmp_path, "+")
    assert math.isclose(grow, math.exp(1.0), rel_tol=1e-6)  # ds = s over t = 1
    assert any((tmp_path / "cache").rglob("*.nbi"))  # the stepper was cached
    decay = _run(tmp_path, "-")
    assert math.isclose(decay, math.exp(-1.0), rel_tol=1e-6)  # ds = -s: the new derivative
