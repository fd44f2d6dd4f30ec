"""Soak test: many calls over random and degenerate problems, the contract checked on each.

Sections (``--section``): ``alloc``, the allocators
(:mod:`allocenvs.allocation.soak`: random and degenerate problems, scales
1e-12..1e12, collapsed bounds, rate limits, ``update`` in mid-sequence,
demands up to 1e300, every call checked against numpy by the contract
functions the contract tests use); ``env``, every env id x allocator x preset
(:func:`allocenvs.envs.soak.soak_env`); ``all`` runs both.

It prints a table per method (calls, statuses, violations, slowest call) and
the process' resident memory at the start and the end, and exits 1 on any
violation.

Usage (``python scripts/soak.py`` in a clone takes the same options)::

    allocenvs soak                 # 10^5+ allocator calls and env steps (minutes)
    allocenvs soak --quick         # a few seconds (CI)
    allocenvs soak --section alloc --calls 300000 --seed 3
"""

from __future__ import annotations

import argparse

from allocenvs.agents.soak import SECTIONS, soak


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    parser.add_argument("--section", choices=[*SECTIONS, "all"], default="all")
    parser.add_argument("--quick", action="store_true", help="a short run for CI")
    parser.add_argument("--calls", type=int, default=None, help="allocator calls (default 1e5)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    calls = args.calls if args.calls is not None else (3000 if args.quick else 100_000)
    if calls < 1:
        parser.error("--calls must be positive")
    return 1 if soak(args.section, calls, args.seed) else 0
