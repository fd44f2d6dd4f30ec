"""allocenvs.allocation.cgi: the cascaded generalised (redistributed) pseudo-inverse.

Oracles: analytic cases worked by hand, and the passes of the module docstring
recomputed with numpy (tests/oracles.py ``cgi_reference``).
"""

from __future__ import annotations

import numpy as np
import pytest
from oracles import (
    cgi_reference,
)
from problems import (
    PROBLEMS,
)

from allocenvs.allocation import (
    ALLOCATORS,
    make_allocator,
)

ALL = sorted(ALLOCATORS)


def test_cgi_under_weights_analytic() -> None:
    """B = [1 1 1], nu_d = 3, Wu = diag(1, 2, 2): pinv gives u_j ~ 1/Wu_j^2, i.e. (2, .5, .5).

    With u_max_0 = 1.5 the first pass clips actuator 0 to 1.5 and the second
    shares the remaining 1.5 between the equally weighted others: (1.5, .75, .75).
    Unweighted, the first pass (1, 1, 1) would fit and be the answer.
    """
    B = np.array([[1.0, 1.0, 1.0]])
    lo, hi = np.full(3, -5.0), np.array([1.5, 5.0, 5.0])
    res = make_allocator("cgi", B, lo, hi, Wu=[1.0, 2.0, 2.0])(np.array([3.0]))
    np.testing.assert_allclose(res.u, [1.5, 0.75, 0.75], atol=1e-12)
    assert res.iterations == 2 and res.status == "optimal"
    # u_pref = (0, 0, 1): pass 1 is u_pref + W^-2 b (3 - b u_pref) / 1.5
    # = (0, 0, 1) + (4/3, 1/3, 1/3) fits; with u_max_0 = 1 (below) u_0 is clipped, and
    # pass 2 on {1, 2}: nu_r = 2, u = (0, 1) + (1/2, 1/2) (nu_r - 1) = (0.5, 1.5)
    hi[0] = 1.0
    res = make_allocator("cgi", B, lo, hi, Wu=[1.0, 2.0, 2.0], u_pref=[0.0, 0.0, 1.0])(
        np.array([3.0])
    )
    np.testing.assert_allclose(res.u, [1.0, 0.5, 1.5], atol=1e-12)


def test_cgi_matches_the_documented_passes_under_weights() -> None:
    """Random weights and preferred controls on the shared problems: the docstring's loop."""
    rng = np.random.default_rng(60)
    redistributed = 0
    for problem in PROBLEMS:
        if problem.name == "grasp":
            continue
        Wu = rng.uniform(0.3, 3.0, problem.m)
        u_pref = problem.interior_point(rng) * 0.3
        alloc = make_allocator("cgi", problem.B, problem.u_min, problem.u_max, Wu=Wu, u_pref=u_pref)
        for nu_d in problem.demands(rng, 8):
            res = alloc(nu_d)
            ref = cgi_reference(problem.B, problem.u_min, problem.u_max, nu_d, Wu, u_pref)
            scale = 1.0 + np.abs(problem.u_max).max()
            np.testing.assert_allclose(res.u, ref, atol=1e-9 * scale, err_msg=problem.name)
            redistributed += res.iterations > 1
    assert redistributed > 10  # the redistribution, not just the first pass, was compared


def test_cgi_redistributes_to_free_actuators() -> None:
    """CGI meets a demand that clipping misses when the free actuators can take it."""
    B = np.array([[1.0, 1.0, 1.0]])
    lo, hi = np.array([-1.0, -1.0, -1.0]), np.array([0.5, 2.0, 2.0])
    nu_d = np.array([3.0])  # pinv: u = 1 each -> actuator 0 clips to 0.5
    clipped = make_allocator("none", B, lo, hi)(nu_d)
    cgi = make_allocator("cgi", B, lo, hi)(nu_d)
    assert clipped.vce == pytest.approx(0.5)
    assert cgi.vce < 1e-12
    np.testing.assert_allclose(cgi.u, [0.5, 1.25, 1.25])
