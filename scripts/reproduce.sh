#!/usr/bin/env bash
# Set up a virtual environment (if missing) and run the main job: every benchmark
# and the classical controllers over robot x allocator x trajectory, into results/.
# (The chapter-4 reproduction with the dissertation's tables beside ours comes next.)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup_venv.sh
mkdir -p results
run() { echo "+ $*" >&2; .venv/bin/python "$@"; }
run scripts/benchmark_allocators.py --output results/benchmark_allocators
run scripts/benchmark_envs.py --output results/benchmark_envs
run scripts/evaluate_classical.py --output results/classical_default
run scripts/evaluate_classical.py --preset thesis --output results/classical_thesis
run scripts/evaluate_classical.py --env CoopManipulators-Alloc-v0 --allocator sla \
  --allocator wls --allocator osqp --allocator pdip --output results/classical_coop
echo "results written to results/" >&2
