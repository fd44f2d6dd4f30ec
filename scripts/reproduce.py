"""Regenerate the dissertation's chapters 4 and 5: every table beside ours, its figures, its claims,
the open questions answered.  The project's main job.

The same command as ``allocenvs reproduce``, from a clone; its code, options and
usage are in :mod:`allocenvs.agents.cli.reproduce`.
"""

from allocenvs.agents.cli.reproduce import main

if __name__ == "__main__":
    raise SystemExit(main())
