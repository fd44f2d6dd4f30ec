"""The allocator soak: many calls over random and degenerate problems, the contract on each.

:func:`soak_alloc` draws problems with zero rows and columns, near-parallel and
rank-one columns, ``m < n``, ``m = 1``, scales 1e-12..1e12 on ``B`` and on the
bounds, collapsed bounds, rate limits and ``update`` in mid-sequence, and runs
every registered allocator (SLA on grasp matrices) through a sequence of
demands: inside the attainable set (``B u*``), on its corners, beyond it, and
up to 1e300.  Each call is checked against numpy (the metrics' formulas):

* ``u`` finite and inside the call's bounds; ``nu == B u`` to rounding;
* ``vce == ||nu_d - B u||`` and ``de`` by eq. (2.57);
* ``attained`` is the documented test and the status agrees with it;
* a demand ``B u*`` with ``u*`` in the box is met by the exact methods (simplex,
  dca, linf) where no two actuators are near-parallel; inside their documented
  exact range (tolerance below its cap, ``conditioning.in_exact_range``) the QP
  methods solve their problem, whatever the demand, and meet ``B u*`` for ``u*``
  inside the box (docs/allocation.md).

The contract of one call is :func:`~allocenvs.allocation.contract.check_result`,
the attainability promises
:func:`~allocenvs.allocation.contract.attainability_violations` (the same
functions the contract tests use).  A required check that ran on too few calls
to mean anything (:func:`silent_gates`) is a violation too
(:func:`flag_silent_gates`).  ``scripts/soak.py`` runs it (and the env soak,
:mod:`allocenvs.agents.soak`) and prints the tallies.
"""

from __future__ import annotations

import os
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.spatial import grasp_matrix
from .contract import EXACT_METHODS, QP_METHODS, attainability_violations, check_result
from .registry import ALLOCATORS, make_allocator

__all__ = [
    "MIN_GATE_SHARE",
    "REQUIRED_GATES",
    "SoakResult",
    "Tally",
    "check",
    "flag_silent_gates",
    "random_problem",
    "rss_mib",
    "run_sequence",
    "silent_gates",
    "soak_alloc",
    "well_conditioned_problem",
]


def rss_mib() -> float:
    """Resident set size of this process in MiB (Linux /proc; peak RSS elsewhere)."""
    try:
        with open("/proc/self/statm") as fh:
            pages = int(fh.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, AttributeError):
        import resource

        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


@dataclass
class Tally:
    """What one method (or env case) did over a soak: calls, statuses, violations, times."""

    calls: int = 0
    statuses: Counter[str] = field(default_factory=Counter)
    violations: list[str] = field(default_factory=list)
    slowest_us: float = 0.0
    seconds: float = 0.0
    gates: Counter[str] = field(default_factory=Counter)


@dataclass
class SoakResult:
    """The tallies of one soak section and its resident memory after the warm-up."""

    tallies: dict[str, Tally]
    warm_rss_mib: float | None = None


def random_problem(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A random, often degenerate, unit-scale problem (B, u_min, u_max)."""
    n, m = int(rng.integers(1, 7)), int(rng.integers(1, 9))
    B = rng.normal(size=(n, m))
    kind = rng.choice(["none", "zero_row", "zero_col", "parallel", "rank1"])
    if kind == "zero_row":
        B[rng.integers(n)] = 0.0
    elif kind == "zero_col":
        B[:, rng.integers(m)] = 0.0
    elif kind == "parallel" and m > 1:
        i, j = rng.choice(m, 2, replace=False)
        B[:, j] = B[:, i] * (1 + 1e-9) + 1e-10
    elif kind == "rank1":
        B = np.outer(B[:, 0], rng.uniform(0.5, 2.0, m))
    lo = np.zeros(m) if rng.random() < 0.3 else -rng.uniform(0.1, 2.0, m)
    hi = lo + rng.uniform(0.1, 3.0, m)
    stuck = rng.random(m) < 0.15
    hi = np.where(stuck, lo, hi)
    return B, lo, hi


def well_conditioned_problem(
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A unit-scale problem inside the QP methods' documented exact range (with ``k_B`` 1..100).

    ``m >= n``, a diagonally dominant leading block (full row rank, singular
    values >= ~1: the QP tolerance below its cap), ranges within a factor 30.
    """
    n = int(rng.integers(1, 5))
    m = int(rng.integers(n, 7))
    B = rng.uniform(-1.0, 1.0, (n, m))
    B[:, :n] += 4.0 * np.eye(n)
    lo = np.zeros(m) if rng.random() < 0.3 else -rng.uniform(0.1, 2.0, m)
    return B, lo, lo + rng.uniform(0.1, 3.0, m)


def check(
    method: str, alloc: Any, res: Any, nu_d: np.ndarray, in_box: str,
    gates: Counter[str] | None = None,
) -> list[str]:  # fmt: skip
    """The contract of one call (``alloc``: the allocator whose data the call used).

    :func:`~allocenvs.allocation.contract.check_result`, then
    :func:`~allocenvs.allocation.contract.attainability_violations` (``in_box``:
    ``"interior"``/``"corner"`` for ``B u*`` with ``u*`` in the call's box, else
    ``""``).  ``gates`` (if given) counts how often each check ran.
    """
    gates = Counter() if gates is None else gates
    bad = check_result(alloc, res, nu_d)
    gates["contract"] += 1
    if bad:
        return bad
    return attainability_violations(method, alloc, res, in_box, gates)


def run_sequence(
    method: str,
    make: Callable[[], Any],
    demands: list[tuple[str, np.ndarray]],
    updates: dict[int, dict[str, np.ndarray]],
    tally: Tally,
) -> None:
    """Build an allocator with ``make`` and run ``demands`` through it, checking each call.

    ``updates[k]`` is applied before call ``k``; a demand's kind is kept for the
    attainability checks only while the box it came from holds (no update yet,
    no rate window).
    """
    try:
        alloc = make()
    except ValueError as exc:  # OSQP beyond floating point: said so at set-up
        if method != "osqp":
            tally.violations.append(f"set-up failed: {exc}")
        return
    clock = time.perf_counter
    for k, (in_box, nu_d) in enumerate(demands):
        if k in updates:
            alloc.update(**updates[k])
        t0 = clock()
        res = alloc(nu_d)
        dt = clock() - t0
        tally.seconds += dt
        tally.slowest_us = max(tally.slowest_us, dt * 1e6)
        tally.calls += 1
        tally.statuses[res.status] += 1
        inner = getattr(alloc, "inner", alloc)
        # demands built from u* are attainable only while the box they came from holds
        fresh = not hasattr(alloc, "inner") and not any(j <= k for j in updates)
        box_ok = in_box if fresh else ""
        for v in check(method, inner, res, nu_d, box_ok, tally.gates):
            tally.violations.append(f"{v} (B {inner.B.shape}, call {k})")


def soak_alloc(calls: int, seed: int = 0) -> SoakResult:
    """About ``calls`` allocations over all registered methods (see the module docstring)."""
    rng = np.random.default_rng(seed)
    methods = sorted(ALLOCATORS)
    tallies = {m: Tally() for m in methods}
    warm: float | None = None
    per_problem = 20
    problems = 0
    while sum(t.calls for t in tallies.values()) < calls:
        problems += 1
        if problems == 11:
            warm = rss_mib()
        if rng.random() < 0.3:  # the QP gates' range: kappa <= 1e12, tolerance below its cap
            B, lo, hi = well_conditioned_problem(rng)
            kB, ku = 10.0 ** rng.integers(0, 3), 10.0 ** rng.integers(-6, 7)
        else:
            B, lo, hi = random_problem(rng)
            kB, ku = 10.0 ** rng.integers(-12, 13), 10.0 ** rng.integers(-12, 13)
        m = B.shape[1]
        demands: list[tuple[str, np.ndarray]] = []
        for _ in range(per_problem):
            kind = rng.choice(["interior", "corner", "far", "huge"], p=[0.4, 0.2, 0.3, 0.1])
            t = rng.uniform(0.05, 0.95, m)
            u_star = lo + t * (hi - lo) if kind != "corner" else np.where(t > 0.5, hi, lo)
            nu = B @ u_star
            if kind == "far":
                nu = nu * rng.uniform(1.5, 10) + rng.normal(size=B.shape[0])
            nu = nu * kB * ku
            if kind == "huge":  # 1e10 x the range up to 1e300 (what the env passes for inf)
                size = max(float(np.abs(nu).max()), 1e-300)
                gain = min(10.0 ** rng.uniform(10, 300), 1e300 / size)
                nu = (nu + size * rng.normal(size=nu.size)) * gain
            demands.append((kind if kind in ("interior", "corner") else "", nu))
        updates: dict[int, dict[str, np.ndarray]] = {}
        if rng.random() < 0.5:
            k = int(rng.integers(1, per_problem))
            B2 = B.copy()
            B2[:, rng.integers(m)] *= rng.choice([0.0, 0.5, 2.0])
            lo2, hi2 = lo.copy(), hi.copy()
            j = rng.integers(m)
            lo2[j] = hi2[j] = float(np.clip(0.0, lo[j], hi[j]))  # an actuator stuck
            updates[k] = {"B": B2 * kB, "u_min": lo2 * ku, "u_max": hi2 * ku}
        rate = rng.random() < 0.3
        for method in methods:
            if method == "sla":
                continue
            opts = {"rate_min": -0.5 * ku, "rate_max": 0.5 * ku, "dt": 1.0} if rate else {}

            def make(
                method: str = method, opts: dict[str, Any] = opts,
                args: tuple[np.ndarray, ...] = (B * kB, lo * ku, hi * ku),
            ) -> Any:  # fmt: skip
                return make_allocator(method, *args, **opts)

            run_sequence(method, make, demands, updates, tallies[method])
        # SLA on a grasp matrix of 1-4 agents
        count = int(rng.integers(1, 5))
        G = grasp_matrix(rng.uniform(-0.5, 0.5, (count, 3)))
        shares = rng.dirichlet(np.ones(count))
        bound = rng.choice([np.inf, 5.0, 50.0]) * ku
        wrenches = [("", rng.normal(size=6) * 20 * ku) for _ in range(per_problem)]

        def make_sla(G: np.ndarray = G, shares: np.ndarray = shares, bound: float = bound) -> Any:
            return make_allocator("sla", G, -bound, bound, shares=shares)

        run_sequence("sla", make_sla, wrenches, {}, tallies["sla"])
    return SoakResult(tallies, warm)


#: (method, gate) that must have run on at least MIN_GATE_SHARE of the method's calls in an
#: allocator soak (measured: 8-25% of them, seeds 0 and 1, 3000 and 20000 calls)
MIN_GATE_SHARE = 0.03
REQUIRED_GATES = [
    *[(m, "exact_met") for m in EXACT_METHODS],
    *[(m, g) for m in QP_METHODS for g in ("qp_success", "qp_met")],
]


def silent_gates(tallies: dict[str, Tally]) -> list[tuple[str, str]]:
    """``(method, gate)`` of the required checks that ran on too few calls to mean anything.

    A gate whose condition is (almost) never true checks nothing.
    """
    return [
        (m, g)
        for m, g in REQUIRED_GATES
        if m in tallies and tallies[m].gates.get(g, 0) < MIN_GATE_SHARE * tallies[m].calls
    ]


def flag_silent_gates(tallies: dict[str, Tally]) -> None:
    """Add a violation to each method's tally for each of its :func:`silent_gates`."""
    for method, gate in silent_gates(tallies):
        t = tallies[method]
        t.violations.append(
            f"the {gate} check ran on {t.gates.get(gate, 0)} of {t.calls} calls "
            f"(at least {MIN_GATE_SHARE:.0%} expected)"
        )
