#!/usr/bin/env bash
# Set up .venv (if missing) and run every check CI runs: ruff (lint and format),
# mypy, the documentation site's strict build (mkdocs.yml), and the test suite
# with branch coverage (pytest-cov; the floor is fail_under in pyproject.toml) and
# its per-package table.  Extra arguments go to pytest (add --no-cov to run a
# subset without the coverage floor).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup_venv.sh test
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/mypy
# the documentation site, built offline in strict mode: a warning (a broken link, a
# docstring griffe cannot parse, a page left out of the nav) fails it
# (its log only when it fails: --quiet would hide the warnings from strict mode too)
site_dir=$(mktemp -d)
if ! docs_log=$(NO_MKDOCS_2_WARNING=1 .venv/bin/mkdocs build --strict --site-dir "$site_dir" 2>&1); then
  printf '%s\n' "$docs_log" >&2
  rm -rf "$site_dir"
  exit 1
fi
rm -rf "$site_dir"
.venv/bin/python -m pytest --cov --cov-report= "$@"
if [ -f .coverage ]; then
  .venv/bin/python scripts/coverage_report.py
fi
