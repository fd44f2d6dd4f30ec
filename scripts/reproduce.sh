#!/usr/bin/env bash
# Set up a virtual environment (if missing) and run the main job.
# Until the chapter-4 experiments land, the main job is the allocator benchmark.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
# torch first, pinned: the CPU build on this machine (an unpinned torch, as
# stable-baselines3 asks for, would pull a multi-gigabyte CUDA build)
.venv/bin/python -m pip install -q torch==2.13.0
.venv/bin/python -m pip install -q -e .
mkdir -p results
.venv/bin/python scripts/benchmark_allocators.py --output results/benchmark_allocators "$@"
