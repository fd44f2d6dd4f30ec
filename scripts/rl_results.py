"""The RL results: is allocation in the action path worth it for PPO?  (docs/rl_results.md)

The same command as ``allocenvs rl-results``, from a clone; its code, options and
usage are in :mod:`allocenvs.agents.cli.rl_results`.
"""

from allocenvs.agents.cli.rl_results import main

if __name__ == "__main__":
    raise SystemExit(main())
