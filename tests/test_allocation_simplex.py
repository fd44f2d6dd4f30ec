"""allocenvs.allocation.simplex: the l1 error LP.

Oracle: HiGHS (tests/oracles.py ``highs_l1``) and feasible samples.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from oracles import (
    highs_l1,
)
from problems import (
    PROBLEMS,
    Problem,
    box_problems,
    build,
)

from allocenvs.allocation import (
    ALLOCATORS,
    make_allocator,
)

ALL = sorted(ALLOCATORS)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(box_problems())
def test_property_simplex_error_never_above_any_feasible_point(data) -> None:
    """The l1 optimum is no worse than any sampled feasible command (weak optimality)."""
    B, lo, hi, nu = data
    res = make_allocator("simplex", B, lo, hi)(nu)
    err = np.abs(B @ res.u - nu).sum()
    rng = np.random.default_rng(0)
    samples = rng.uniform(lo, hi, size=(200, B.shape[1]))
    assert err <= np.abs(samples @ B.T - nu).sum(axis=1).min() + 1e-9


@pytest.mark.parametrize("problem", PROBLEMS, ids=[p.name for p in PROBLEMS])
def test_simplex_reaches_highs_l1_optimum(problem: Problem) -> None:
    rng = np.random.default_rng(6)
    Wv = rng.uniform(0.5, 3.0, problem.n)
    alloc = build("simplex", problem, Wv=Wv)
    for nu_d in problem.demands(rng, 16):
        ref = highs_l1(problem.B, problem.u_min, problem.u_max, nu_d, Wv)
        res = alloc(nu_d)
        obj = float(Wv @ np.abs(problem.B @ res.u - nu_d))
        assert obj == pytest.approx(ref, abs=1e-9 * (1 + abs(ref))), (obj, ref)
        assert res.success
        # HiGHS' optimum is zero exactly when the demand is attainable
        assert res.attained == (ref <= 1e-9 * (1 + float(np.abs(nu_d).sum())))
