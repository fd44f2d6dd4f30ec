"""Run an RL Zoo command with the allocenvs ids registered (for those without --gym-packages).

The same command as ``allocenvs zoo``, from a clone; its code, options and
usage are in :mod:`allocenvs.agents.cli.zoo`.
"""

from allocenvs.agents.cli.zoo import main

if __name__ == "__main__":
    raise SystemExit(main())
