#!/usr/bin/env bash
# The main job: set up .venv (if missing) and regenerate the dissertation's chapters 4 and 5
# (every table beside ours, the claims checked, the open questions answered, the figures)
# into results/ (report: results/report.md).  Extra arguments go to scripts/reproduce.py,
# e.g. --quick, --workers 1, --ray local.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup_venv.sh
.venv/bin/python scripts/reproduce.py --out results "$@"
