"""Steps per second of every environment id x allocator, and rendering's frames per second.

The same command as ``allocenvs benchmark-envs``, from a clone; its code, options and
usage are in :mod:`allocenvs.agents.cli.benchmark_envs`.
"""

from allocenvs.agents.cli.benchmark_envs import main

if __name__ == "__main__":
    raise SystemExit(main())
