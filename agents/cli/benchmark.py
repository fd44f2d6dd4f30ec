"""Median time per solve of every allocator, beside the obvious reference solvers.

Problems: the quadrotor (4 x 4, u = Omega^2 in [0, 52900]), the ROV LUMA
(3 x 4, thrusts in [-10, 16] N) and a random 6 x 12 problem (bounds +-1)
(:mod:`allocenvs.agents.allocator_benchmark`).  Each runs a smooth stream of demands of
which about half are unattainable; the references, in the same run and on the
same demands, are a precomputed pseudo-inverse and clip, scipy's BVLS and
HiGHS, and raw OSQP on both forms of the allocation QP with the allocator's
data and settings (:mod:`allocenvs.allocation.benchmark` says which and how).
A second table gives the allocator's time over raw OSQP and each OSQP row's
largest relative cost error against BVLS.

Usage (``python scripts/benchmark_allocators.py`` in a clone takes the same options)::

    allocenvs benchmark                 # full run, Markdown to stdout
    allocenvs benchmark --samples 200   # quick run
    allocenvs benchmark --output results/bench
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from allocenvs.agents.allocator_benchmark import markdown, run
from allocenvs.agents.tabular import write_results


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=2000, help="demands per problem")
    parser.add_argument(
        "--output", type=Path, default=None, help="write OUTPUT.csv and OUTPUT.md as well"
    )
    args = parser.parse_args(argv)
    if args.samples < 50:
        parser.error("--samples must be at least 50")
    rows, fractions = run(args.samples)
    table = markdown(rows, fractions, args.samples)
    print(table)
    if args.output is not None:
        write_results(rows, table, args.output)
    for r in rows:
        if r["met"] == "NO":
            print(f"target missed: {r['solver']} on {r['problem']}: {r['ratio']:.3f} "
                  f"({r['target']})", file=sys.stderr)  # fmt: skip
    return 0
