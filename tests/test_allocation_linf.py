"""allocenvs.allocation.linf: l-infinity load balancing after l1 error minimisation.

Oracle: HiGHS (tests/oracles.py ``highs_linf``) on the two stages exactly as the
module docstring states them, weights and preferred control included.
"""

from __future__ import annotations

import numpy as np
import pytest
from oracles import highs_linf
from problems import PROBLEMS, Problem

from allocenvs.allocation import make_allocator


@pytest.mark.parametrize("problem", PROBLEMS, ids=[p.name for p in PROBLEMS])
def test_linf_under_weights_reaches_both_highs_stages(problem: Problem) -> None:
    rng = np.random.default_rng(70)
    Wv = rng.uniform(0.5, 3.0, problem.n)
    Wu = rng.uniform(0.3, 3.0, problem.m)
    u_pref = problem.interior_point(rng) * 0.5
    alloc = make_allocator(
        "linf", problem.B, problem.u_min, problem.u_max, Wv=Wv, Wu=Wu, u_pref=u_pref
    )
    for nu_d in problem.demands(rng, 6):
        e_ref, t_ref = highs_linf(problem.B, problem.u_min, problem.u_max, nu_d, Wv, Wu, u_pref)
        res = alloc(nu_d)
        e = float(Wv @ np.abs(problem.B @ res.u - nu_d))
        t = float(np.max(Wu * np.abs(res.u - u_pref)))
        span = float(Wv @ (np.abs(problem.B) @ (problem.u_max - problem.u_min)))
        assert e == pytest.approx(e_ref, abs=1e-9 * (span + e_ref)), (e, e_ref)
        t_span = float(np.max(Wu * (problem.u_max - problem.u_min)))
        assert t == pytest.approx(t_ref, abs=1e-7 * t_span), (t, t_ref)
        assert res.status == ("optimal" if e_ref <= 1e-9 * span else "saturated")
