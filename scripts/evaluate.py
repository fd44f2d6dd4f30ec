"""Score a classical controller or a trained policy on a thesis trajectory: one row per episode.

The same command as ``allocenvs evaluate``, from a clone; its code, options and
usage are in :mod:`allocenvs.agents.cli.evaluate`.
"""

from allocenvs.agents.cli.evaluate import main

if __name__ == "__main__":
    raise SystemExit(main())
