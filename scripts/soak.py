"""Soak test: many calls over random and degenerate problems, the contract checked on each.

Sections (``--section``): ``alloc``, the allocators; ``env``, every env id x
allocator x preset (:func:`soak_env`); ``all`` runs both.  The allocator section
draws problems with zero rows and columns, near-parallel and rank-one columns,
``m < n``, ``m = 1``, scales 1e-12..1e12 on ``B`` and on the bounds, collapsed
bounds, rate limits and ``update`` in mid-sequence, and runs every registered
allocator (SLA on grasp matrices) through a sequence of demands: inside the
attainable set (``B u*``), on its corners, beyond it, and up to 1e300.  Each
call is checked against numpy (the metrics' formulas):

* ``u`` finite and inside the call's bounds; ``nu == B u`` to rounding;
* ``vce == ||nu_d - B u||`` and ``de`` by eq. (2.57);
* ``attained`` is the documented test and the status agrees with it;
* a demand ``B u*`` with ``u*`` in the box is met by the exact methods (simplex,
  dca, linf) where no two actuators are near-parallel; inside their documented
  exact range (tolerance below its cap, ``conditioning.in_exact_range``) the QP
  methods solve their problem, whatever the demand, and meet ``B u*`` for ``u*``
  inside the box (docs/allocation.md).

The contract of one call is :func:`allocenvs.allocation.contract.check_result`,
the attainability promises
:func:`allocenvs.allocation.contract.attainability_violations` (the same
functions the contract tests use).

It prints a table per method (calls, statuses, violations, slowest call) and
the process' resident memory at the start and the end, and exits 1 on any
violation.

Usage::

    python scripts/soak.py                 # 10^5+ allocator calls and env steps (minutes)
    python scripts/soak.py --quick         # a few seconds (CI)
    python scripts/soak.py --section alloc --calls 300000 --seed 3
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from allocenvs.allocation import ALLOCATORS, STATUSES, make_allocator
from allocenvs.allocation.contract import (
    EXACT_METHODS,
    QP_METHODS,
    attainability_violations,
    check_result,
)
from allocenvs.core.spatial import grasp_matrix

EXACT, QP = EXACT_METHODS, QP_METHODS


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
    calls: int = 0
    statuses: Counter[str] = field(default_factory=Counter)
    violations: list[str] = field(default_factory=list)
    slowest_us: float = 0.0
    seconds: float = 0.0
    gates: Counter[str] = field(default_factory=Counter)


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

    :func:`allocenvs.allocation.contract.check_result`, then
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


def _run(method: str, make: Callable[[], Any], demands: list[tuple[str, np.ndarray]],
         updates: dict[int, dict[str, np.ndarray]], tally: Tally) -> None:  # fmt: skip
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


#: resident memory after each section's warm-up (its first problems: kernels compiled)
WARM_RSS: dict[str, float] = {}


def soak_alloc(calls: int, seed: int = 0) -> dict[str, Tally]:
    """The allocator section: about ``calls`` allocations over all registered methods."""
    rng = np.random.default_rng(seed)
    methods = sorted(ALLOCATORS)
    tallies = {m: Tally() for m in methods}
    per_problem = 20
    problems = 0
    while sum(t.calls for t in tallies.values()) < calls:
        problems += 1
        if problems == 11:
            WARM_RSS["alloc"] = rss_mib()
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

            _run(method, make, demands, updates, tallies[method])
        # SLA on a grasp matrix of 1-4 agents
        count = int(rng.integers(1, 5))
        G = grasp_matrix(rng.uniform(-0.5, 0.5, (count, 3)))
        shares = rng.dirichlet(np.ones(count))
        bound = rng.choice([np.inf, 5.0, 50.0]) * ku
        wrenches = [("", rng.normal(size=6) * 20 * ku) for _ in range(per_problem)]

        def make_sla(G: np.ndarray = G, shares: np.ndarray = shares, bound: float = bound) -> Any:
            return make_allocator("sla", G, -bound, bound, shares=shares)

        _run("sla", make_sla, wrenches, {}, tallies["sla"])
    return tallies


def _env_demand(rng: np.random.Generator, space: Any) -> np.ndarray:
    """An action: inside the space, at its corners, far beyond it, or +-inf (the space allows
    whatever it contains: an unbounded one contains 1e300 and inf)."""
    lo, hi = space.low.astype(np.float64), space.high.astype(np.float64)
    kind = rng.choice(["inside", "corner", "huge", "inf"], p=[0.6, 0.2, 0.15, 0.05])
    finite = np.isfinite(lo) & np.isfinite(hi)
    lo_f, hi_f = np.where(finite, lo, 0.0), np.where(finite, hi, 0.0)  # inf - inf is NaN
    mid = np.where(finite, 0.5 * (lo_f + hi_f), 0.0)
    half = np.where(finite, 0.5 * (hi_f - lo_f), 10.0)
    if kind == "inside":
        a = mid + half * rng.uniform(-1, 1, lo.shape)
    elif kind == "corner":
        a = mid + half * rng.choice([-1.0, 1.0], lo.shape)
    elif kind == "huge":
        a = mid + half * rng.choice([-1.0, 1.0], lo.shape) * 10.0 ** rng.uniform(0, 300, lo.shape)
    else:
        a = np.where(rng.uniform(size=lo.shape) < 0.5, np.inf, -np.inf)
    return np.clip(a, lo, hi)  # what the space contains (inf where it is unbounded)


def soak_env(calls: int, seed: int = 0) -> dict[str, Tally]:
    """The env section: about ``calls`` env steps over every id x allocator x preset.

    Random and extreme actions, random tasks and resets, and actuator faults
    starting mid-episode (dead, stuck or at a fraction of their effectiveness,
    the allocator told or not).  Checked at every step: no exception, a finite
    observation and reward >= 0, ``u`` inside the plant's limits then,
    ``nu == B u`` with the plant's ``B`` and ``vce == ||nu_d - nu||``.
    """
    import gymnasium as gym

    import allocenvs  # noqa: F401 (registers the ids)
    from allocenvs.envs import ENV_IDS, RobotEnv

    rng = np.random.default_rng(seed)
    tallies: dict[str, Tally] = {}
    cases = []
    for env_id in ENV_IDS:
        names = sorted(ALLOCATORS) if env_id.startswith("Coop") else [
            a for a in sorted(ALLOCATORS) if a != "sla"]  # fmt: skip
        cases += [(env_id, a, p) for a in [None, *names] for p in ("default", "thesis")]
    per_case = max(20, calls // len(cases))
    for k, (env_id, name, preset) in enumerate(cases):
        label = f"{env_id.split('-Alloc')[0]}/{name or 'raw'}/{preset}"
        t = tallies.setdefault(label, Tally())
        env = gym.make(env_id, allocator=name, preset=preset, control_dt=0.01,
                       physics_dt=0.001 if not env_id.startswith("Diff") else 0.01)  # fmt: skip
        base = env.unwrapped
        assert isinstance(base, RobotEnv)
        n_u = base.actuator_limits[0].shape[0]
        steps = 0
        while steps < per_case:
            j = int(rng.integers(n_u))
            lo_j, hi_j = base.actuator_limits[0][j], base.actuator_limits[1][j]
            fault = rng.choice(["none", "dead", "stuck", "weak"])
            faults = []
            if fault != "none":
                at = float(rng.uniform(0.0, 0.2))
                value = float(np.clip(0.0, lo_j, hi_j)) if fault == "dead" else float(
                    rng.uniform(lo_j, hi_j))  # fmt: skip
                faults = [{"actuator": j, "time": at, "effectiveness": float(rng.uniform(0, 1))}
                          if fault == "weak" else
                          {"actuator": j, "time": at, "u_min": value, "u_max": value}]  # fmt: skip
            traj = [1, 2, 3, "random"][int(rng.integers(4))]
            options = {"trajectory": traj, "faults": faults, "faults_known": bool(rng.integers(2))}
            try:
                env.reset(seed=int(rng.integers(1 << 30)), options=options)
            except Exception as exc:
                t.violations.append(f"reset {options}: {type(exc).__name__}: {exc}")
                break
            for _ in range(int(rng.integers(5, 60))):
                action = _env_demand(rng, env.action_space)
                t0 = time.perf_counter()
                try:
                    obs, reward, terminated, truncated = base.step_without_info(action)
                except Exception as exc:
                    t.violations.append(f"step {action}: {type(exc).__name__}: {exc}")
                    break
                dt = time.perf_counter() - t0
                t.seconds += dt
                t.slowest_us = max(t.slowest_us, 1e6 * dt)
                t.calls += 1
                steps += 1
                r = base.last_step
                t.statuses[r.status] += 1
                lo, hi = base.plant_limits
                problems = []
                if not (np.all(np.isfinite(obs)) and np.isfinite(reward) and reward >= 0):
                    problems.append("non-finite observation or reward")
                if r.termination != "non-finite state":
                    if not (np.all(r.u >= lo) and np.all(r.u <= hi)):
                        problems.append(f"u {r.u} outside [{lo}, {hi}]")
                    nu = r.B @ r.u
                    scale = 1.0 + float(np.max(np.abs(r.B) @ np.abs(r.u)))
                    if not np.all(np.abs(nu - r.nu) <= 1e-9 * scale):
                        problems.append(f"nu {r.nu} != B u {nu}")
                    d = r.nu_d - r.nu
                    big = float(np.max(np.abs(d))) if d.size else 0.0
                    err = big * float(np.linalg.norm(d / big)) if big > 0 else 0.0
                    if not (err == r.vce or abs(err - r.vce) <= 1e-9 * (1.0 + err)):
                        problems.append(f"vce {r.vce} != {err}")
                if problems:
                    t.violations.append(f"{options}: {'; '.join(problems)}")
                if terminated or truncated:
                    break
        env.close()
        if k == 0:
            WARM_RSS["env"] = rss_mib()
    return tallies


def table(tallies: dict[str, Tally]) -> str:
    lines = [
        "| method | calls | " + " | ".join(STATUSES) + " | violations | mean µs | slowest µs |",
        "|" + "---|" * (len(STATUSES) + 5),
    ]
    for name, t in tallies.items():
        counts = " | ".join(str(t.statuses.get(s, 0)) for s in STATUSES)
        mean = 1e6 * t.seconds / max(t.calls, 1)
        lines.append(
            f"| {name} | {t.calls} | {counts} | {len(t.violations)} | {mean:.1f} | "
            f"{t.slowest_us:.0f} |"
        )
    gated = {name: t for name, t in tallies.items() if set(t.gates) - {"contract"}}
    if gated:
        names = ("contract", "exact_met", "qp_success", "qp_met")
        lines += ["", "checks run (gates):", "", "| method | " + " | ".join(names) + " |",
                  "|" + "---|" * (len(names) + 1)]  # fmt: skip
        lines += [
            f"| {name} | " + " | ".join(str(t.gates.get(g, 0)) for g in names) + " |"
            for name, t in gated.items()
        ]
    return "\n".join(lines)


#: (method, gate) that must have run on at least MIN_GATE_SHARE of the method's calls in an
#: allocator section (measured: 8-25% of them, seeds 0 and 1, 3000 and 20000 calls)
MIN_GATE_SHARE = 0.03
REQUIRED_GATES = [
    *[(m, "exact_met") for m in EXACT],
    *[(m, g) for m in QP for g in ("qp_success", "qp_met")],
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


SECTIONS: dict[str, Callable[[int, int], dict[str, Tally]]] = {
    "alloc": soak_alloc,
    "env": soak_env,
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--section", choices=[*SECTIONS, "all"], default="all")
    parser.add_argument("--quick", action="store_true", help="a short run for CI")
    parser.add_argument("--calls", type=int, default=None, help="allocator calls (default 1e5)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    calls = args.calls if args.calls is not None else (3000 if args.quick else 100_000)
    if calls < 1:
        parser.error("--calls must be positive")
    failed = False
    for name, run in SECTIONS.items():
        if args.section not in (name, "all"):
            continue
        rss0 = rss_mib()
        t0 = time.perf_counter()
        tallies = run(calls, args.seed)
        if name == "alloc":
            for method, gate in silent_gates(tallies):
                t = tallies[method]
                t.violations.append(
                    f"the {gate} check ran on {t.gates.get(gate, 0)} of {t.calls} calls "
                    f"(at least {MIN_GATE_SHARE:.0%} expected)"
                )
        wall = time.perf_counter() - t0
        rss1 = rss_mib()
        total = sum(t.calls for t in tallies.values())
        print(f"## soak: {name} ({total} calls, {wall:.1f} s, seed {args.seed})\n")
        print(table(tallies))
        warm = WARM_RSS.get(name)
        after = f", {warm:.1f} MiB after the warm-up (10 problems)" if warm is not None else ""
        print(f"\nresident memory: {rss0:.1f} MiB at the start{after}, {rss1:.1f} MiB at the end")
        for method, t in tallies.items():
            for v in t.violations[:5]:
                print(f"VIOLATION {method}: {v}", file=sys.stderr)
            failed = failed or bool(t.violations)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
