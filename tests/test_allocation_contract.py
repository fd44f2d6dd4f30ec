"""The allocation contract, checked by Hypothesis on random and degenerate problems.

Every registered allocator (SLA with its own grasp-matrix strategy) on problems
with zero rows and columns, near-parallel columns, ``m < n``, ``m = 1``,
scales 1e-12..1e12 on ``B`` and on the bounds, collapsed and (where allowed)
infinite bounds, rate limits, and ``update`` in mid-sequence.  For every call,
whatever its status (``max_iter`` and ``failed`` included):

* the contract of one result, recomputed with numpy by
  :func:`allocenvs.allocation.contract.check_result`: ``u`` finite and within
  the bounds of the call, ``nu == B u``, ``vce`` and ``de`` by their formulas,
  ``attained`` the documented tolerance test, the status agreeing with it;
* after a ``failed`` answer the warm start is reset: the next call answers as
  a fresh allocator on the same data does (docs/allocation.md, "Statuses");
* independent oracles of attainability: a demand built as ``B u*`` with
  ``u*`` in the box is attainable (a fact, not a solver's opinion), so the
  exact methods (simplex, dca, linf) must report it ``optimal`` (where no two
  actuators are within 1e-6 rad of parallel), and the QP methods, inside their
  documented exact range (``conditioning.in_exact_range``, tolerance below its
  cap), must succeed on every call and meet it when ``u*`` is inside the box
  (docs/allocation.md, "The tolerance of met"); a demand whose l1 distance to
  the attainable set (HiGHS) exceeds the method's tolerance must not be
  reported met.

Each of these gates is counted per method (:class:`Gates`), and
``test_contract_gates`` runs a strategy of well-conditioned problems for which
every gate must fire a set number of times: a gate that silently stopped
running (a condition that is never true) fails the test.

The budget is Hypothesis' ``ci`` profile (see conftest.py); the slow-marked
version runs 400 examples (``pytest --run-slow``).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from oracles import l1_distance

from allocenvs.allocation import ALLOCATORS, make_allocator
from allocenvs.allocation.conditioning import QP_RTOL_CAP, in_exact_range
from allocenvs.allocation.contract import (
    EXACT_METHODS,
    QP_METHODS,
    attainability_violations,
    check_result,
)

METHODS = sorted(m for m in ALLOCATORS if m != "sla")
EXACT, QP = EXACT_METHODS, QP_METHODS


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


def _demand(
    draw: Any, kind: str, B: np.ndarray, lo: np.ndarray, hi: np.ndarray, far_shift: float
) -> np.ndarray:
    """A demand of ``kind``, in unit scale, from ``B u*`` with ``u*`` drawn in ``[lo, hi]``
    (finite bounds): ``interior`` / ``corner`` attainable, ``far`` scaled out of the
    attainable set and shifted off it by at least ``far_shift``, ``huge`` 1e10..1e280
    times it, ``zero``, ``random``."""
    n, m = B.shape
    t = np.array(draw(st.lists(_floats(0.05, 0.95), min_size=m, max_size=m)))
    u_star = lo + t * (hi - lo)
    if kind == "corner":
        u_star = np.where(t > 0.5, hi, lo)
    nu = B @ u_star
    if kind == "far":
        nu = nu * draw(_floats(1.5, 10)) + draw(_floats(far_shift, 3)) * np.ones(n)
    elif kind == "huge":
        nu = (nu + 1.0) * 10.0 ** draw(st.integers(10, 280))
    elif kind == "zero":
        nu = np.zeros(n)
    elif kind == "random":
        nu = np.array(draw(st.lists(_floats(-10, 10), min_size=n, max_size=n)))
    return np.asarray(nu)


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
        demands.append((kind, _demand(draw, kind, B, finite_lo, finite_hi, far_shift=0.1)))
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


@st.composite
def gate_cases(draw: Any) -> Case:
    """Well-conditioned problems, so that every gate of :func:`run_case` has work.

    ``m >= n`` with a diagonally dominant leading block (``B`` of full row rank,
    the attainable set has an interior), unit-order entries times ``k_B`` in
    1..100 (``kappa`` at most ~1e11 with the default ``gamma`` 1e6, below
    :data:`~allocenvs.allocation.conditioning.KAPPA_EXACT`, and every singular
    value large enough that the QP tolerance stays below its cap), actuator
    ranges within a factor 30 of each other (``spans_resolvable``), units
    ``k_u`` 1e-6..1e6 (the QPs' answers do not depend on them), no update and
    no rate limit (so that ``B u*`` stays attainable).  Each problem asks at
    least one interior demand (the QP and exact-method gates) and one far one
    (the l1-distance gate).
    """
    n = draw(st.integers(1, 4))
    m = draw(st.integers(n, 6))
    B = np.array(draw(st.lists(_floats(-1, 1), min_size=n * m, max_size=n * m))).reshape(n, m)
    B[:, :n] += 4.0 * np.eye(n) * draw(st.sampled_from([1.0, -1.0]))
    lo = -np.array(draw(st.lists(_floats(0.1, 2), min_size=m, max_size=m)))
    if draw(st.booleans()):  # rotors: u_min = 0
        lo = np.zeros(m)
    hi = lo + np.array(draw(st.lists(_floats(0.1, 3), min_size=m, max_size=m)))
    k_B = 10.0 ** draw(st.integers(0, 2))
    k_u = 10.0 ** draw(st.integers(-6, 6))
    kinds = [
        "interior",
        "far",
        *draw(st.lists(st.sampled_from(["interior", "corner", "far", "random"]), max_size=2)),
    ]
    demands = [(kind, _demand(draw, kind, B, lo, hi, far_shift=0.5)) for kind in kinds]
    return Case(B, lo, hi, k_B, k_u, demands, -1, {}, False)


#: the gates :func:`run_case` counts, per method
GATE_NAMES = ("contract", "exact_met", "qp_success", "qp_met", "not_met", "reset_after_failed")


class Gates(Counter[tuple[str, str]]):
    """How often each gate ran, per ``(method, gate)``."""

    def report(self) -> str:
        rows = sorted({m for m, _ in self})
        return "\n".join(
            f"{m:10s} " + " ".join(f"{g}={self[m, g]}" for g in GATE_NAMES) for m in rows
        )


def run_case(case: Case, method: str, gates: Gates | None = None) -> None:
    gates = Gates() if gates is None else gates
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
    failed_before = False
    for k, (kind, nu_unit) in enumerate(case.demands):
        updated = k == case.update_at
        if updated:
            upd = dict(case.update)
            if "B" in upd:
                unit_B = upd["B"]
                upd["B"] = upd["B"] * kB
            for key in ("u_min", "u_max"):
                if key in upd:
                    upd[key] = upd[key] * ku
            alloc.update(**upd)
        nu_d = nu_unit * (kB * ku)
        inner = getattr(alloc, "inner", alloc)
        fresh = None
        if failed_before and not updated and not case.rate:
            # docs/allocation.md: "failed" resets the warm start, so this call must
            # answer as a new allocator on the same data does (an independent one)
            fresh = make_allocator(method, inner.B, inner.u_min, inner.u_max, **inner.options())
        res = alloc(nu_d)
        B_now, lo_now, hi_now = inner.B, inner.u_min, inner.u_max  # the call's data
        bad = check_result(inner, res, nu_d, B_now, lo_now, hi_now)
        assert not bad, (method, res.status, bad)
        gates[method, "contract"] += 1
        if fresh is not None:
            ref = fresh(nu_d)
            assert res.status == ref.status and np.array_equal(res.u, ref.u), (method, res, ref)
            gates[method, "reset_after_failed"] += 1
        failed_before = res.status == "failed"
        finite = np.all(np.isfinite(lo_now)) and np.all(np.isfinite(hi_now))
        window = lo_now / ku, hi_now / ku
        before_update = case.update_at < 0 or k < case.update_at
        in_box = kind in ("interior", "corner") and finite and not case.rate and before_update
        # the attainability promises (contract.attainability_violations): an exact method
        # meets B u* with u* in the box; inside its documented exact range a QP method
        # solves its problem whatever the demand (OSQP's lifted form stalled at corner
        # demands until form="auto" asked the other form after max_iter, osqp_qp.py and
        # test_osqp_corner_demand_in_range; OSQP on a demand past its data limit is
        # failed, test_osqp_demand_past_its_data_limit) and meets interior B u*
        promise = kind if in_box or kind == "huge" else ""
        ran: Counter[str] = Counter()
        bad = attainability_violations(method, inner, res, promise, ran)
        assert not bad, (method, kind, res, bad)
        for gate, count in ran.items():
            gates[method, gate] += count
        if kind in ("far", "random") and finite:
            unit_dist = l1_distance(unit_B, *window, nu_unit)
            dist = np.nan if unit_dist is None else unit_dist * kB * ku
            tol_abs, tol_rel = inner.attain_tolerance
            tol = tol_abs + tol_rel * np.linalg.norm(nu_d)
            if dist > 2.0 * np.sqrt(len(nu_d)) * tol + 1e-6 * kB * ku:
                assert not res.attained and res.status != "optimal", (method, dist, res)
                gates[method, "not_met"] += 1


def run_examples(strategy: st.SearchStrategy[Case], **budget: Any) -> tuple[Gates, int]:
    """Run every method on the strategy's examples; the gates' counts and the examples run."""
    gates = Gates()
    examples = [0]

    @settings(**budget)
    @given(strategy)
    def inner(case: Case) -> None:
        examples[0] += 1
        for method in METHODS:
            run_case(case, method, gates)

    inner()
    return gates, examples[0]


def test_contract_gates() -> None:
    """Well-conditioned problems: each gate fires on most examples, for every method it names.

    Each example asks an interior demand (so each QP method's ``qp_met`` and
    each exact method's ``exact_met`` should fire once per example at least:
    half of that is asked, for near-parallel columns Hypothesis may draw) and a
    far one (``not_met``: for every method).  A gate below its count means its
    condition went false where it should hold: the check is not running.
    """
    gates, examples = run_examples(gate_cases())
    assert examples >= 10, examples
    # half the examples: a column of norm ~0.01 puts PDIP's tolerance at its cap
    # (gamma 1e4), and Hypothesis may draw near-parallel columns for the LP methods
    need = examples // 2
    low = [
        (m, g, gates[m, g])
        for m, g in [
            *[(m, "qp_met") for m in QP],
            *[(m, "qp_success") for m in QP],
            *[(m, "exact_met") for m in EXACT],
            *[(m, "not_met") for m in METHODS],
        ]
        if gates[m, g] < need
    ]
    assert not low, f"gates that ran fewer than {need} times in {examples} examples: {low}\n" + (
        gates.report()
    )


def test_osqp_corner_demand_in_range() -> None:
    """The smallest corner case: one actuator, kappa = 1e10 (range: 1e12).

    The demand is B u* with u* = u_min, attainable.  The lifted form (what
    form="auto" picks here) stops at max_iter; the condensed one solves it, and
    auto asks it after the lifted form's limit: the answer is BVLS's, met.
    """
    from oracles import bvls_qp

    B, lo, hi, nu_d = np.array([[100.0]]), np.array([-1.0]), np.array([-0.5]), np.array([-100.0])
    alloc = make_allocator("osqp", B, lo, hi)
    assert in_exact_range("osqp", alloc) and alloc._rtol < QP_RTOL_CAP
    assert alloc.qp_form == "lifted"
    assert make_allocator("osqp", B, lo, hi, form="lifted")(nu_d).status == "max_iter"
    res = alloc(nu_d)
    assert res.status == "optimal" and res.iterations > alloc.max_iter, res
    np.testing.assert_allclose(res.u, bvls_qp(B, lo, hi, nu_d, alloc.gamma), rtol=0, atol=1e-8)
    assert not check_result(alloc, res, nu_d)
    # the next call starts the lifted form afresh (its stalled iterate is no warm start)
    # and answers as the first did
    again = alloc(nu_d)
    assert again.status == "optimal" and again.iterations == res.iterations
    np.testing.assert_array_equal(again.u, res.u)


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
    bad = check_result(alloc, res, h_c, G, lo, -lo)
    assert not bad, bad
    # KKT of min sum ||h_i||^2 / beta_i s.t. G h = h_c, solved directly
    W = np.diag(np.repeat(1.0 / shares, 6))
    K = np.block([[2 * W, G.T], [G, np.zeros((6, 6))]])
    h = np.linalg.lstsq(K, np.r_[np.zeros(G.shape[1]), h_c], rcond=None)[0][: G.shape[1]]
    if np.all(np.abs(h) < bound * (1 - 1e-9)):
        np.testing.assert_allclose(res.u, h, atol=1e-9 * (np.abs(h).max() + 1e-300))
        assert res.status == "optimal"
    else:
        np.testing.assert_allclose(res.u, np.clip(h, lo, -lo), atol=1e-9 * np.abs(h).max())


def test_check_result_reports_each_kind_of_violation() -> None:
    """The checker itself bites: a correct result, then one field at a time made wrong."""
    import dataclasses

    alloc = make_allocator("wls", np.array([[1.0, 2.0]]), -np.ones(2), np.ones(2))
    nu_d = np.array([4.0])  # beyond reach: saturated, u at the upper bounds
    res = alloc(nu_d)
    assert res.status == "saturated" and not check_result(alloc, res, nu_d)
    wrong = {
        "u outside": {"u": np.array([1.5, 1.0])},
        "u not finite": {"u": np.array([np.nan, 1.0])},
        "nu": {"nu": res.nu + 1e-6},
        "vce": {"vce": res.vce * (1 + 1e-9)},
        "de": {"de": res.de + 1e-6},
        "attained": {"attained": True},
        "status": {"status": "optimal"},
        "unknown status": {"status": "converged"},
        "iterations": {"iterations": -1},
        "nu_d": {"nu_d": nu_d * 2},
    }
    for what, change in wrong.items():
        assert check_result(alloc, dataclasses.replace(res, **change), nu_d), what
