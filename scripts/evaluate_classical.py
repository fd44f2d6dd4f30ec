"""Run the classical controllers over robot x allocator x trajectory and tabulate the scores.

The same command as ``allocenvs evaluate-classical``, from a clone; its code, options and
usage are in :mod:`allocenvs.agents.cli.evaluate_classical`.
"""

from allocenvs.agents.cli.evaluate_classical import main

if __name__ == "__main__":
    raise SystemExit(main())
