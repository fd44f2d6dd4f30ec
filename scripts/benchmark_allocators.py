"""Median time per solve of every allocator, beside the obvious reference solvers.

The same command as ``allocenvs benchmark``, from a clone; its code, options and
usage are in :mod:`allocenvs.agents.cli.benchmark`.
"""

from allocenvs.agents.cli.benchmark import main

if __name__ == "__main__":
    raise SystemExit(main())
