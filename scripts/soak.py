"""Soak test: many calls over random and degenerate problems, the contract checked on each.

The same command as ``allocenvs soak``, from a clone; its code, options and
usage are in :mod:`allocenvs.agents.cli.soak`.
"""

from allocenvs.agents.cli.soak import main

if __name__ == "__main__":
    raise SystemExit(main())
