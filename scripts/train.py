"""Train SB3 policies on allocenvs tasks, through an allocator or on the raw plant.

The same command as ``allocenvs train``, from a clone; its code, options and
usage are in :mod:`allocenvs.agents.cli.train`.
"""

from allocenvs.agents.cli.train import main

if __name__ == "__main__":
    raise SystemExit(main())
