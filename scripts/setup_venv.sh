#!/usr/bin/env bash
# Create .venv if missing and install the project into it.
# Usage: bash scripts/setup_venv.sh [EXTRAS]   e.g. "test"
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
# torch first, pinned: the CPU build on this machine (an unpinned torch, as
# stable-baselines3 asks for, would pull a multi-gigabyte CUDA build)
.venv/bin/python -m pip install -q torch==2.13.0
if [ -n "${1:-}" ]; then
  .venv/bin/python -m pip install -q -e ".[$1]"
else
  .venv/bin/python -m pip install -q -e .
fi
