"""``python -m allocenvs.agents.cli <subcommand> [options]``: the ``allocenvs`` command."""

from allocenvs.agents.cli import main

raise SystemExit(main())
