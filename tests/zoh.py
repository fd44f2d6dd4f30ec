"""The plant tests' reference integration: scipy's ``solve_ivp`` under a zero-order hold.

The three vehicle tests each write their own right-hand side from the
equations; this module only integrates it the way the package's envs apply a
command: ``forcing(t_k)`` held over ``[t_k, t_k + hold)``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp


def held_trajectory(
    rhs: Callable[[np.ndarray, Any], np.ndarray],
    x0: np.ndarray,
    forcing: Callable[[float], Any],
    hold: float,
    duration: float,
    max_step: float = math.inf,
) -> np.ndarray:
    """States at ``t_k = k hold`` (``k = 0 .. duration / hold``), DOP853 at rtol 1e-10."""
    states = [np.array(x0, dtype=float)]
    for k in range(round(duration / hold)):
        w = forcing(k * hold)
        sol = solve_ivp(lambda t, s, w=w: rhs(s, w), (0.0, hold), states[-1],
                        method="DOP853", rtol=1e-10, atol=1e-12, max_step=max_step)  # fmt: skip
        assert sol.success, sol.message
        states.append(sol.y[:, -1])
    return np.array(states)
