"""The LP methods together (simplex, linf, dca; allocenvs.allocation._lp_common and _simplex).

Their column and row scaling: the same answer in any units, against HiGHS at unit scale.
"""

from __future__ import annotations

import numpy as np
import pytest
from oracles import (
    highs_dca_scale,
    highs_l1,
)
from problems import (
    Problem,
)

from allocenvs.allocation import (
    ALLOCATORS,
    make_allocator,
)

ALL = sorted(ALLOCATORS)


@pytest.mark.parametrize("k", [1e-11, 1.0, 1e11])
@pytest.mark.parametrize("zero_row", [0, 1, None])
@pytest.mark.parametrize("method", ["simplex", "linf", "dca"])
def test_lp_methods_with_a_zero_row_in_any_units(k: float, zero_row, method: str) -> None:
    """B = 1e-11 [[0,0,0],[1,.5,-.3],[.2,1,.4]], nu_d = B [.3,-.2,.1] is attainable.

    Before: simplex said optimal after 0 iterations with vce = 10 |nu_d|, linf
    vce = |nu_d| (exact at unit scale and without the zero row).
    """
    B = np.array([[0.0, 0.0, 0.0], [1.0, 0.5, -0.3], [0.2, 1.0, 0.4]])
    if zero_row is None:
        B[0] = [0.3, -0.7, 0.5]
    elif zero_row == 1:
        B = B[[1, 0, 2]]
    B = k * B
    nu_d = B @ np.array([0.3, -0.2, 0.1])
    res = make_allocator(method, B, -1, 1)(nu_d)
    assert res.status == "optimal" and res.attained
    assert res.vce <= 1e-9 * np.linalg.norm(nu_d)
    # an unattainable demand in the same units: the l1 optimum HiGHS finds at unit scale
    far = k * np.array([0.0, 3.0, -2.0])
    if method != "dca":
        r = make_allocator(method, B, -1, 1)(far)
        obj = float(np.abs(B @ r.u - far).sum()) / k
        assert obj == pytest.approx(highs_l1(B / k, -np.ones(3), np.ones(3), far / k), rel=1e-9)


@pytest.mark.parametrize(
    ("k_B", "k_u"), [(1e-4, 1.0), (1.0, 1e-4), (1e-6, 1e-6), (1e4, 1.0), (1e3, 1e3)]
)
def test_lp_methods_do_not_depend_on_units(k_B: float, k_u: float) -> None:
    """A change of units (B -> k_B B, u -> k_u u, nu -> k_B k_u nu) changes no LP answer.

    The oracle is HiGHS on the unit-scale problem; ours runs in the new units.
    """
    rng = np.random.default_rng(23)
    for _ in range(15):
        n, m = int(rng.integers(1, 5)), int(rng.integers(2, 8))
        B = rng.normal(size=(n, m))
        if rng.random() < 0.3 and n > 1:
            B[-1] = B[0] * rng.normal()  # rank-deficient
        lo, hi = -rng.uniform(0.2, 1, m), rng.uniform(0.2, 1, m)
        Wv = rng.uniform(0.5, 3, n)
        nu_d = B @ rng.uniform(lo, hi) * rng.choice([0.5, 1.0, 3.0])
        unit = Problem("unit", B, lo, hi, {})
        k = k_B * k_u
        Bk, lok, hik, nuk = B * k_B, lo * k_u, hi * k_u, nu_d * k
        res = make_allocator("simplex", Bk, lok, hik, Wv=Wv)(nuk)
        obj = float(Wv @ np.abs(Bk @ res.u - nuk)) / k
        ref = highs_l1(unit.B, unit.u_min, unit.u_max, nu_d, Wv)
        assert obj == pytest.approx(ref, abs=1e-8 * (1 + float(np.abs(nu_d).sum())))
        dca = make_allocator("dca", Bk, lok, hik)
        res = dca(nuk)
        a_ref = highs_dca_scale(unit.B, unit.u_min, unit.u_max, nu_d)
        assert res.extras["scale"] == pytest.approx(a_ref, rel=1e-7, abs=1e-9)
        if a_ref > 1e-9:
            np.testing.assert_allclose(
                res.nu / k, min(a_ref, 1.0) * nu_d, atol=1e-8 * (1 + np.abs(nu_d).max())
            )
        res = make_allocator("linf", Bk, lok, hik, Wv=Wv)(nuk)
        assert float(Wv @ np.abs(Bk @ res.u - nuk)) / k == pytest.approx(
            ref, abs=1e-8 * (1 + float(np.abs(nu_d).sum()))
        )
