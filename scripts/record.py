"""Record a video of a classical controller or a trained policy on a task (our renderer).

The same command as ``allocenvs record``, from a clone; its code, options and
usage are in :mod:`allocenvs.agents.cli.record`.
"""

from allocenvs.agents.cli.record import main

if __name__ == "__main__":
    raise SystemExit(main())
