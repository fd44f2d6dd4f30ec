"""The allocation contract, checked by Hypothesis on random and degenerate problems.

Every registered allocator (SLA with its own grasp-matrix strategy) on problems
with zero rows and columns, near-parallel columns, ``m < n``, ``m = 1``,
scales 1e-12..1e12 on ``B`` and on the bounds, collapsed and (where allowed)
infinite bounds, rate limits, and ``update`` in mid-sequence.  For every call:

* ``u`` finite and within the bounds of the call;
* ``nu == B u`` to rounding; ``vce == ||nu_d - B u||`` and ``de`` by the
  formula of eq. (2.57), both computed here with numpy;
* ``attained`` is the documented test (``vce <= tol_abs + tol_rel ||nu_d||``)
  and the status agrees with it (``optimal`` met, ``saturated`` not met);
* independent oracles of attainability: a demand built as ``B u*`` with
  ``u*`` in the box is attainable (a fact, not a solver's opinion), so the
  exact methods (simplex, dca, linf) must report it ``optimal`` (where no two
  actuators are within 1e-6 rad of parallel), and the QP methods, when they
  report success, must meet it when ``u*`` is inside the box and their
  tolerance is not at its cap (the documented ranges: docs/allocation.md); a demand
  whose l1 distance to the attainable set (HiGHS) exceeds the method's
  tolerance must not be reported met.

The budget is Hypothesis' ``ci`` profile (see conftest.py); the slow-marked
version runs 400 examples (``pytest --run-slow``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from allocenvs.allocation import ALLOCATORS, STATUSES, direction_error, make_allocator
from allocenvs.allocation._qp_common import QP_RTOL_CAP
from allocenvs.allocation.conditioning import in_exact_range

METHODS = sorted(m for m in ALLOCATORS if m != "sla")
EXACT = ("simplex", "dca", "linf")  # LP optimisers: an attainable demand is met exactly
QP = ("wls", "pdip", "osqp")


@dataclass
class Case:
    B: np.ndarray  # unit-scale effectiveness (before k_B)
    lo: np.ndarray  # unit-scale bounds (before k_u)
    hi: np.ndarray
    k_B: float
    k_u: float
    demands: list[tuple[str, np.ndarray]]  # (kind, unit-scale demand)
    update_at: int  # index of the call before which update() runs (-1: never)
    update: dict[str, np.ndarray]  # unit-scale update arguments
    rate: bool


def _floats(lo: float, hi: float) -> st.SearchStrategy[float]:
    # magnitudes below 1e-9 snap to 0: entries 1e-124 or subnormal bounds within one
    # problem are out of floating-point reason (HiGHS itself calls them a model
    # error); the units are spread by k_B and k_u instead
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False).map(
        lambda x: 0.0 if abs(x) < 1e-9 else x
    )


@st.composite
def cases(draw: Any, unbounded: bool = False) -> Case:
    n = draw(st.integers(1, 5))
    m = draw(st.integers(1, 7))
    B = np.array(draw(st.lists(_floats(-3, 3), min_size=n * m, max_size=n * m))).reshape(n, m)
    degenerate = draw(st.sampled_from(["none", "zero_row", "zero_col", "parallel", "rank1"]))
    if degenerate == "zero_row":
        B[draw(st.integers(0, n - 1))] = 0.0
    elif degenerate == "zero_col":
        B[:, draw(st.integers(0, m - 1))] = 0.0
    elif degenerate == "parallel" and m > 1:
        i, j = draw(st.integers(0, m - 1)), draw(st.integers(0, m - 1))
        # a near copy of a column (of a nonzero one: a copy of a zero column would be
        # a column of 1e-10, below the LP methods' pivot tolerance, docs/allocation.md)
        if np.any(B[:, i]):
            B[:, j] = B[:, i] * (1.0 + 1e-9) + 1e-10 * np.sign(B[:, i] + 0.5)
    elif degenerate == "rank1":
        B = np.outer(B[:, 0], np.r_[1.0, np.linspace(0.5, 2.0, m - 1)])
    lo = -np.array(draw(st.lists(_floats(0, 2), min_size=m, max_size=m)))
    width = np.array(draw(st.lists(_floats(0, 3), min_size=m, max_size=m)))
    if draw(st.booleans()):  # rotors: u_min = 0
        lo = np.zeros(m)
    hi = lo + width
    collapse = draw(st.lists(st.booleans(), min_size=m, max_size=m))
    hi = np.where(collapse, lo, hi)  # collapsed bounds: a failed actuator held at u_min
    if unbounded and draw(st.booleans()):
        j = draw(st.integers(0, m - 1))
        lo[j], hi[j] = -np.inf, np.inf
    k_B = 10.0 ** draw(st.integers(-12, 12))
    k_u = 10.0 ** draw(st.integers(-12, 12))
    finite_hi = np.where(np.isfinite(hi), hi, 1.0)
    finite_lo = np.where(np.isfinite(lo), lo, -1.0)
    demands = []
    for _ in range(draw(st.integers(2, 4))):
        kind = draw(st.sampled_from(["interior", "corner", "far", "huge", "zero", "random"]))
        t = np.array(draw(st.lists(_floats(0.05, 0.95), min_size=m, max_size=m)))
        u_star = finite_lo + t * (finite_hi - finite_lo)
        if kind == "corner":
            u_star = np.where(t > 0.5, finite_hi, finite_lo)
        nu = B @ u_star
        if kind == "far":
            nu = nu * draw(_floats(1.5, 10)) + draw(_floats(0.1, 3)) * np.ones(n)
        elif kind == "huge":
            nu = (nu + 1.0) * 10.0 ** draw(st.integers(10, 280))
        elif kind == "zero":
            nu = np.zeros(n)
        elif kind == "random":
            nu = np.array(draw(st.lists(_floats(-10, 10), min_size=n, max_size=n)))
        demands.append((kind, nu))
    update_at = draw(st.integers(-1, len(demands) - 1))
    what = draw(st.sampled_from(["B", "bounds", "both"]))
    update: dict[str, np.ndarray] = {}
    if what in ("B", "both"):
        B2 = B.copy()
        B2[:, draw(st.integers(0, m - 1))] *= draw(st.sampled_from([0.0, 0.5, 2.0]))
        update["B"] = B2
    if what in ("bounds", "both"):
        j = draw(st.integers(0, m - 1))
        lo2, hi2 = lo.copy(), hi.copy()
        lo2[j] = hi2[j] = float(np.clip(0.0, finite_lo[j], finite_hi[j]))  # stuck actuator
        update["u_min"], update["u_max"] = lo2, hi2
    return Case(B, lo, hi, k_B, k_u, demands, update_at, update, draw(st.booleans()))


def _l1_distance(B: np.ndarray, lo: np.ndarray, hi: np.ndarray, nu: np.ndarray) -> float | None:
    """HiGHS: the l1 distance from ``nu`` to ``{B u : lo <= u <= hi}`` (unit-scale data).

    ``None`` where HiGHS refuses the model (coefficients like 1e-124 are a "model
    error" to it): no oracle, no check.
    """
    n, m = B.shape
    res = linprog(
        np.r_[np.zeros(m), np.ones(n)],
        A_ub=np.block([[B, -np.eye(n)], [-B, -np.eye(n)]]), b_ub=np.r_[nu, -nu],
        bounds=[*[(None if not np.isfinite(a) else a, None if not np.isfinite(b) else b)
                  for a, b in zip(lo, hi, strict=True)], *[(0, None)] * n],
        method="highs",
    )  # fmt: skip
    return float(res.fun) if res.status == 0 else None


def well_separated(alloc: Any) -> bool:
    """No two actuators' columns of B within 1e-6 rad of parallel.

    The LP methods pivot on bases of B's columns; two near-parallel ones make a
    basis of condition ~1e10 and an answer off by up to ~1e-5 of the range
    (docs/allocation.md), reported as "saturated".
    """
    C = alloc.B  # held ones too: their B u moves to the demand, along their column
    norms = np.linalg.norm(C, axis=0)
    C = C[:, norms > 0] / norms[norms > 0]
    cos = np.abs(C.T @ C) - np.eye(C.shape[1])
    return bool(np.all(cos < 1.0 - 5e-13))


def check_result(method: str, alloc: Any, res: Any, nu_d: np.ndarray, B: np.ndarray,
                 lo: np.ndarray, hi: np.ndarray) -> None:  # fmt: skip
    """The contract of one call, against numpy (B, lo, hi: the data of the call)."""
    u = res.u
    assert res.status in STATUSES
    assert u.shape == (B.shape[1],) and np.all(np.isfinite(u))
    assert np.all(u >= lo) and np.all(u <= hi), (u, lo, hi)
    # nu = B u to rounding (our compiled sum against numpy's)
    scale = np.abs(B) @ np.abs(u)
    assert np.all(np.abs(res.nu - B @ u) <= 1e-12 * scale)
    s = max(float(np.abs(nu_d).max()), float(np.abs(res.nu).max()), 1e-300)
    vce = s * float(np.linalg.norm(nu_d / s - res.nu / s))  # scaled: no overflow at 1e300
    assert res.vce == pytest.approx(vce, rel=1e-12, abs=1e-300)
    if 1e-100 < s < 1e100:  # where numpy's plain norms neither overflow nor underflow
        assert res.de == pytest.approx(float(direction_error(nu_d, res.nu)), abs=1e-9)
    tol_abs, tol_rel = alloc.attain_tolerance
    nd = s * float(np.linalg.norm(nu_d / s))
    assert res.attained == (res.vce <= tol_abs + tol_rel * nd)
    if res.status == "optimal":
        assert res.attained
    if res.status == "saturated":
        assert not res.attained


def run_case(case: Case, method: str) -> None:
    kB, ku = case.k_B, case.k_u
    B, lo, hi = case.B * kB, case.lo * ku, case.hi * ku
    cls = ALLOCATORS[method]
    if cls.requires_finite_bounds and not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        with pytest.raises(ValueError, match="needs finite u_min and u_max"):
            make_allocator(method, B, lo, hi)
        return
    rate = {"rate_min": -0.5 * ku, "rate_max": 0.5 * ku, "dt": 1.0} if case.rate else {}
    try:
        alloc = make_allocator(method, B, lo, hi, **rate)
    except ValueError as exc:  # OSQP: data out of floating-point reach, said so
        assert method == "osqp" and "OSQP could not set up" in str(exc)
        return
    unit_B = case.B
    for k, (kind, nu_unit) in enumerate(case.demands):
        if k == case.update_at:
            upd = dict(case.update)
            if "B" in upd:
                unit_B = upd["B"]
                upd["B"] = upd["B"] * kB
            for key in ("u_min", "u_max"):
                if key in upd:
                    upd[key] = upd[key] * ku
            alloc.update(**upd)
        nu_d = nu_unit * (kB * ku)
        res = alloc(nu_d)
        inner = getattr(alloc, "inner", alloc)
        B_now, lo_now, hi_now = inner.B, inner.u_min, inner.u_max  # the call's data
        check_result(method, inner, res, nu_d, B_now, lo_now, hi_now)
        finite = np.all(np.isfinite(lo_now)) and np.all(np.isfinite(hi_now))
        window = lo_now / ku, hi_now / ku
        before_update = case.update_at < 0 or k < case.update_at
        in_box = kind in ("interior", "corner") and finite and not case.rate and before_update
        if in_box:
            # B u* with u* in the box: attainable (a fact); the exact methods meet it
            if method in EXACT and well_separated(inner):
                assert res.status == "optimal", (method, kind, res)
            # the QP trade-off estimate holds without the box: interior u* only
            if method in QP and kind == "interior" and inner._rtol < QP_RTOL_CAP and res.success:
                if in_exact_range(method, inner):
                    assert res.attained, (method, kind, res, inner._rtol)
        if kind in ("far", "random") and finite:
            unit_dist = _l1_distance(unit_B, *window, nu_unit)
            dist = np.nan if unit_dist is None else unit_dist * kB * ku
            tol_abs, tol_rel = inner.attain_tolerance
            tol = tol_abs + tol_rel * np.linalg.norm(nu_d)
            if dist > 2.0 * np.sqrt(len(nu_d)) * tol + 1e-6 * kB * ku:
                assert not res.attained and res.status != "optimal", (method, dist, res)


@given(cases())
def test_contract_every_method(case: Case) -> None:
    for method in METHODS:
        run_case(case, method)


@given(cases(unbounded=True))
def test_contract_with_unbounded_actuators(case: Case) -> None:
    for method in METHODS:
        run_case(case, method)


@pytest.mark.slow
@settings(max_examples=400)
@given(cases(unbounded=True))
def test_contract_long(case: Case) -> None:
    for method in METHODS:
        run_case(case, method)


# ---------------------------------------------------------------- SLA
@st.composite
def grasps(draw: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    from allocenvs.core.spatial import grasp_matrix

    count = draw(st.integers(1, 4))
    r = np.array(draw(st.lists(_floats(-0.5, 0.5), min_size=3 * count, max_size=3 * count)))
    G = grasp_matrix(r.reshape(count, 3))
    raw = np.array(draw(st.lists(_floats(0.05, 1.0), min_size=count, max_size=count)))
    shares = raw / raw.sum()
    k = 10.0 ** draw(st.integers(-6, 6))
    bound = draw(st.sampled_from([np.inf, 1.0, 50.0])) * k
    h = np.array(draw(st.lists(_floats(-20, 20), min_size=6, max_size=6))) * k
    return G, shares, np.full(6 * count, -bound), h, bound


@given(grasps())
def test_contract_sla(data) -> None:
    """SLA: G h = h_c whenever no bound clips; the KKT solution of its weighted problem."""
    G, shares, lo, h_c, bound = data
    alloc = make_allocator("sla", G, lo, -lo, shares=shares)
    res = alloc(h_c)
    check_result("sla", alloc, res, h_c, G, lo, -lo)
    # KKT of min sum ||h_i||^2 / beta_i s.t. G h = h_c, solved directly
    W = np.diag(np.repeat(1.0 / shares, 6))
    K = np.block([[2 * W, G.T], [G, np.zeros((6, 6))]])
    h = np.linalg.lstsq(K, np.r_[np.zeros(G.shape[1]), h_c], rcond=None)[0][: G.shape[1]]
    if np.all(np.abs(h) < bound * (1 - 1e-9)):
        np.testing.assert_allclose(res.u, h, atol=1e-9 * (np.abs(h).max() + 1e-300))
        assert res.status == "optimal"
    else:
        np.testing.assert_allclose(res.u, np.clip(h, lo, -lo), atol=1e-9 * np.abs(h).max())
