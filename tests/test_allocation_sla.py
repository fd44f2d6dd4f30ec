"""allocenvs.allocation.sla: static load allocation over a grasp matrix.

Oracles: the dissertation's worked example (eq. 3.119), the KKT system of
``min sum ||h_i||^2 / beta_i s.t. G h = h_c`` solved with numpy, the closed form.
"""

from __future__ import annotations

import numpy as np
import pytest
from oracles import (
    weighted_pinv,
)
from problems import (
    build,
    grasp,
    quadrotor,
    rov,
)

from allocenvs.allocation import (
    ALLOCATORS,
    grasp_matrix,
    internal_moment,
    internal_wrench,
    load_sharing_closed_form,
    make_allocator,
    virtual_centre_offset,
)

ALL = sorted(ALLOCATORS)


R = np.array([[-0.1, 0.0, 0.0], [0.1, 0.0, 0.0]])


def test_sla_weight_support_example() -> None:
    """Eq. (3.119): h_c = (0, 0, 68.67, 0, 0, 0) with shares 0.6/0.4."""
    G = grasp_matrix(R)
    alloc = make_allocator("sla", G, -np.inf, np.inf, shares=(0.6, 0.4))
    h = alloc(np.array([0, 0, 68.67, 0, 0, 0])).u.reshape(2, 6)
    np.testing.assert_allclose(h[0], [0, 0, 41.137, 0, -0.816, 0], atol=1e-3)
    np.testing.assert_allclose(h[1], [0, 0, 27.533, 0, -0.544, 0], atol=1e-3)
    np.testing.assert_allclose(virtual_centre_offset(R, (0.6, 0.4)), [-0.02, 0, 0], atol=1e-15)
    np.testing.assert_allclose(internal_moment(R, (0.6, 0.4), [0, 0, 68.67]), [0, 1.3734, 0])


def test_sla_equals_closed_form_and_kkt_solution() -> None:
    rng = np.random.default_rng(15)
    for _ in range(20):
        r = rng.normal(size=(3, 3)) * 0.2
        beta = rng.dirichlet(np.ones(3))
        R_c = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        G = grasp_matrix(r @ R_c.T)  # contact points in the world frame
        h_c = rng.normal(size=6) * 10
        h = make_allocator("sla", G, -np.inf, np.inf, shares=beta)(h_c).u
        np.testing.assert_allclose(G @ h, h_c, atol=1e-10)
        # KKT of min sum ||h_i||^2 / beta_i s.t. G h = h_c, solved directly
        W = np.diag(np.repeat(1.0 / beta, 6))
        K = np.block([[2 * W, G.T], [G, np.zeros((6, 6))]])
        sol = np.linalg.solve(K, np.concatenate([np.zeros(18), h_c]))
        np.testing.assert_allclose(h, sol[:18], atol=1e-9)
        np.testing.assert_allclose(
            h.reshape(3, 6), load_sharing_closed_form(h_c, r @ R_c.T, beta), atol=1e-9
        )
        # the load-sharing answer has no internal part... only when shares are equal;
        # in general its internal wrench is what the projector says it is
        hi = internal_wrench(G, h)
        np.testing.assert_allclose(G @ hi, 0.0, atol=1e-9)


def test_sla_maps_of_spec() -> None:
    G = grasp_matrix(R)
    alloc = make_allocator("sla", G, -np.inf, np.inf, shares=(0.6, 0.4))
    S = np.column_stack([alloc(e).u for e in np.eye(6)])
    S1 = S[:6]
    assert S1[1, 1] == pytest.approx(0.599049, abs=1e-6)
    assert S1[1, 5] == pytest.approx(-0.047544, abs=1e-6)
    assert S1[4, 2] == pytest.approx(-0.011886, abs=1e-6)
    assert S1[4, 4] == pytest.approx(0.594295, abs=1e-6)


def test_sla_needs_a_grasp_matrix_and_is_the_pseudo_inverse_for_one_agent() -> None:
    """What tests/problems.py's ``applicable`` assumes of the library, checked on it.

    SLA's columns come in blocks of ``agent_dim`` (default ``n``): ROV's 3 x 4 B is
    refused, naming the sizes; a square B is one agent carrying everything,
    which is the plain pseudo-inverse (numpy), clipped.
    """
    p, q = rov(), quadrotor()
    with pytest.raises(ValueError, match="B has 4 columns, not a multiple of agent_dim = 3"):
        make_allocator("sla", p.B, p.u_min, p.u_max)
    one = make_allocator("sla", q.B, -np.inf, np.inf)
    nu_d = np.array([8.0, 0.05, -0.02, 0.3])
    np.testing.assert_allclose(one(nu_d).u, weighted_pinv(q.B) @ nu_d, rtol=1e-9)
    # agent_dim splits the columns instead: the ROV's 4 thrusters as 2 agents of 2
    two = make_allocator("sla", p.B, p.u_min, p.u_max, agent_dim=2, shares=(0.75, 0.25))
    Wu = np.repeat(1.0 / np.sqrt([0.75, 0.25]), 2)  # min sum ||h_i||^2 / beta_i
    nu_d = np.array([3.0, 4.0, 0.5])
    np.testing.assert_allclose(two(nu_d).u, weighted_pinv(p.B, Wu) @ nu_d, atol=1e-10)


def test_sla_with_an_empty_grasp_matrix() -> None:
    with pytest.raises(ValueError, match=r"B must have at least one row and one column"):
        make_allocator("sla", np.zeros((0, 12)), -1, 1)


def test_sla_meets_any_demand_inside_bounds() -> None:

    p = grasp()
    alloc = build("sla", p)
    rng = np.random.default_rng(2)
    for _ in range(20):
        h_c = rng.normal(size=6) * [10, 10, 40, 1, 1, 1]
        res = alloc(h_c)
        assert res.vce < 1e-10
        assert res.status == "optimal"
