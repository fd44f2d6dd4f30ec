#!/usr/bin/env bash
# Set up .venv (if missing) and run every check CI runs: ruff (lint and format),
# mypy, and the test suite with branch coverage (pytest-cov; the floor is
# fail_under in pyproject.toml) and its per-package table.  Extra arguments go to
# pytest (add --no-cov to run a subset without the coverage floor).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup_venv.sh test
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/mypy
.venv/bin/python -m pytest --cov --cov-report= "$@"
if [ -f .coverage ]; then
  .venv/bin/python scripts/coverage_report.py
fi
