#!/usr/bin/env bash
# Set up .venv (if missing) and run every check CI runs: ruff (lint and format),
# mypy, and the test suite.  Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup_venv.sh test
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/mypy
.venv/bin/python -m pytest "$@"
