"""The soak run: the allocator soak, the env soak, and their report.

Sections: ``alloc``, the allocators (:func:`allocenvs.allocation.soak.soak_alloc`);
``env``, every env id x allocator x preset (:func:`allocenvs.envs.soak.soak_env`).
:func:`soak` runs the chosen ones and prints, per section, a table per method or env case (calls,
statuses, violations, mean and slowest call), the checks each method ran, and
the process' resident memory at the start, after the warm-up and at the end;
the first violations of each go to standard error.  ``scripts/soak.py`` is its
command line.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

from allocenvs.allocation import STATUSES
from allocenvs.allocation.soak import SoakResult, Tally, flag_silent_gates, rss_mib, soak_alloc
from allocenvs.envs.soak import soak_env

from .tabular import markdown_table

__all__ = ["SECTIONS", "soak", "table"]


#: the checks of the allocator soak, as the columns of its second table
GATES = ("contract", "exact_met", "qp_success", "qp_met")


def table(tallies: dict[str, Tally]) -> str:
    """The tallies as a Markdown table, and the checks each method ran if any were gated."""
    rows = [
        {"method": name, "calls": t.calls, **{s: t.statuses.get(s, 0) for s in STATUSES},
         "violations": len(t.violations), "mean_us": 1e6 * t.seconds / max(t.calls, 1),
         "slowest_us": t.slowest_us}
        for name, t in tallies.items()
    ]  # fmt: skip
    columns = {
        "method": "method", "calls": "calls", **{s: s for s in STATUSES},
        "violations": "violations", "mean_us": "mean µs", "slowest_us": "slowest µs",
    }  # fmt: skip
    formats = {"mean_us": lambda v: f"{v:.1f}", "slowest_us": lambda v: f"{v:.0f}"}
    out = markdown_table(rows, columns, formats)
    gated = {name: t for name, t in tallies.items() if set(t.gates) - {"contract"}}
    if gated:
        gate_rows = [{"method": name, **{g: t.gates.get(g, 0) for g in GATES}}
                     for name, t in gated.items()]  # fmt: skip
        out += "\n\nchecks run (gates):\n\n" + markdown_table(gate_rows, ["method", *GATES])
    return out


SECTIONS: dict[str, Callable[[int, int], SoakResult]] = {
    "alloc": soak_alloc,
    "env": soak_env,
}


def soak(
    section: str, calls: int, seed: int = 0, out: TextIO | None = None, err: TextIO | None = None
) -> bool:
    """Run ``section`` (a key of :data:`SECTIONS`, or ``"all"``) and print its report.

    The report goes to ``out`` (default standard output), the first five
    violations of each method to ``err`` (default standard error).  Returns
    whether any call violated the contract (or a required check ran too rarely).
    """
    if section not in (*SECTIONS, "all"):
        raise ValueError(f"section must be one of {[*SECTIONS, 'all']}, got {section!r}")
    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    failed = False
    for name, run in SECTIONS.items():
        if section not in (name, "all"):
            continue
        rss0 = rss_mib()
        t0 = time.perf_counter()
        result = run(calls, seed)
        tallies = result.tallies
        if name == "alloc":
            flag_silent_gates(tallies)
        wall = time.perf_counter() - t0
        rss1 = rss_mib()
        total = sum(t.calls for t in tallies.values())
        print(f"## soak: {name} ({total} calls, {wall:.1f} s, seed {seed})\n", file=out)
        print(table(tallies), file=out)
        warm = result.warm_rss_mib
        after = f", {warm:.1f} MiB after the warm-up (10 problems)" if warm is not None else ""
        print(
            f"\nresident memory: {rss0:.1f} MiB at the start{after}, {rss1:.1f} MiB at the end",
            file=out,
        )
        for method, t in tallies.items():
            for v in t.violations[:5]:
                print(f"VIOLATION {method}: {v}", file=err)
            failed = failed or bool(t.violations)
    return failed
