#!/usr/bin/env bash
# Mutation testing of the allocation core and the env step path with mutmut 3
# (outside CI; docs/mutation.md says what it mutates, what it does not, and the
# results).
#
#   scripts/mutation.sh [--ref REF] [--modules LIST] [--out DIR] [--budget S]
#                       [--tests LIST] [--jit on|off] [--report-only]
#
#   --ref REF      commit whose library AND tests are mutated/run (default: HEAD of
#                  this checkout); this script itself always comes from the checkout
#   --modules LIST comma-separated files under allocenvs/ (e.g.
#                  allocation/metrics.py,envs/faults.py), or "priority" (default) or
#                  "all" (every module of the issue's list)
#   --out DIR      results folder (default /tmp/allocenvs-mutation/<ref>-jit<on|off>);
#                  the throwaway copy lives in DIR/repo.  Rerunning with the same DIR
#                  resumes: a module whose mutants all have a verdict is not run again
#                  (delete DIR/repo to start over).  The module list is fixed when
#                  DIR/repo is made (the priority list and the modules of that call):
#                  a later call may name a subset of it, not more.
#   --budget S     wall seconds per module (SIGINT after S; the verdicts reached so far
#                  are kept, the rest stay "not checked"; default: none)
#   --tests LIST   space-separated test files (default: tests/test_alloc*.py
#                  tests/test_envs_common.py tests/test_envs_faults.py, those present)
#   --jit off      mutate the @njit_cached kernels too: the decorator lines are
#                  commented out in the copy and everything runs under
#                  NUMBA_DISABLE_JIT=1 (slow; use it for _finish.py, _simplex.py ...)
#   --report-only  only (re)write DIR/table.md, DIR/survivors.txt, DIR/results.json
#
# One mutation worker (--max-children 1), under nice -n 19.  mutmut is installed in
# its own venv ($MUTATION_VENV, default /tmp/allocenvs-mutvenv) that sees the
# project's .venv through a .pth path line (so the copy's allocenvs, not the
# editable install of this checkout, is the one imported).
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
REF=HEAD
MODULES=priority
OUT=""
BUDGET=""
TESTS=""
JIT=on
REPORT_ONLY=0
MUTMUT_VERSION=3.8.1
VENV="${MUTATION_VENV:-/tmp/allocenvs-mutvenv}"

PRIORITY="allocation/metrics.py allocation/_base.py allocation/_result.py allocation/_checks.py
allocation/_options.py allocation/_finish.py
allocation/pseudo_inverse.py allocation/registry.py allocation/rate_limit.py
allocation/cgi.py allocation/sequential.py allocation/wls.py envs/_base.py envs/faults.py"
ALL="$PRIORITY allocation/simplex.py allocation/_simplex.py allocation/_lp_common.py
allocation/linf.py allocation/dca.py allocation/pdip.py allocation/osqp_qp.py allocation/_osqp_data.py
allocation/conditioning.py allocation/sla.py envs/wrappers.py"

usage() { sed -n '2,32p' "$0" | sed 's/^# \{0,1\}//'; exit "${1:-0}"; }

while [ $# -gt 0 ]; do
  case "$1" in
    --ref) REF="$2"; shift 2 ;;
    --modules) MODULES="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --budget) BUDGET="$2"; shift 2 ;;
    --tests) TESTS="$2"; shift 2 ;;
    --jit) JIT="$2"; shift 2 ;;
    --report-only) REPORT_ONLY=1; shift ;;
    -h|--help) usage 0 ;;
    *) echo "unknown argument: $1" >&2; usage 2 ;;
  esac
done
case "$JIT" in on|off) ;; *) echo "--jit takes on or off" >&2; exit 2 ;; esac
case "$MODULES" in
  priority) MODULES="$PRIORITY" ;;
  all) MODULES="$ALL" ;;
  *) MODULES="${MODULES//,/ }" ;;
esac
read -r -a MODULE_LIST <<< "$(echo "$MODULES" | tr '\n' ' ')"
# the files mutated in a new DIR/repo: the priority list and the ones named (so that a
# loop of one-module calls on one DIR, as in docs/mutation.md, can start with any module)
# shellcheck disable=SC2086  # (PRIORITY splits into its words on purpose)
read -r -a MUTATE_LIST <<< "$(printf '%s\n' $PRIORITY "${MODULE_LIST[@]}" | sort -u | tr '\n' ' ')"

SHA="$(git -C "$ROOT" rev-parse --verify "$REF^{commit}")"
SHORT="$(git -C "$ROOT" rev-parse --short "$SHA")"
OUT="${OUT:-/tmp/allocenvs-mutation/$SHORT-jit$JIT}"
REPO="$OUT/repo"
mkdir -p "$OUT/logs"
OUT="$(cd "$OUT" && pwd)"
REPO="$OUT/repo"

# --- the venv with mutmut ---------------------------------------------------
if [ ! -x "$VENV/bin/mutmut" ]; then
  base="$("$ROOT/.venv/bin/python" -c 'import sys; print(sys.base_prefix)')"
  site="$("$ROOT/.venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
  nice -n 19 "$base/bin/python3" -m venv "$VENV"
  vsite="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
  echo "$site" > "$vsite/allocenvs-project-venv.pth"
  nice -n 19 "$VENV/bin/pip" install --quiet "mutmut==$MUTMUT_VERSION"
fi

# --- the throwaway copy -------------------------------------------------------
if [ ! -d "$REPO" ]; then
  git clone --quiet --no-checkout "$ROOT" "$REPO"
  git -C "$REPO" -c advice.detachedHead=false checkout --quiet "$SHA"
  for m in "${MUTATE_LIST[@]}"; do
    [ -f "$REPO/allocenvs/$m" ] || { echo "no such module at $SHORT: allocenvs/$m" >&2; exit 2; }
  done
  if [ -z "$TESTS" ]; then
    TESTS="$(cd "$REPO" && for t in tests/test_alloc*.py tests/test_envs_common.py \
      tests/test_envs_faults.py; do if [ -f "$t" ]; then printf '%s ' "$t"; fi; done)"
  fi
  if [ "$JIT" = off ]; then
    # comment the decorator out, so mutmut (which skips decorated functions) mutates
    # the kernels; NUMBA_DISABLE_JIT=1 below keeps every other kernel in Python too
    for m in "${MUTATE_LIST[@]}"; do
      sed -i 's/^\([[:space:]]*\)@njit_cached[[:space:]]*$/\1pass  # @njit_cached: off for mutation testing/' \
        "$REPO/allocenvs/$m"
    done
  fi
  # Hypothesis: the ci profile's budget, derandomized and without the example
  # database, so a verdict does not depend on the order mutants ran in
  cat > "$REPO/mutation_hypothesis.py" <<'PY'
"""pytest plugin (mutation testing only): a deterministic Hypothesis profile."""

from hypothesis import HealthCheck, settings

settings.register_profile(
    "mutation",
    max_examples=20,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
    database=None,
)


def pytest_configure(config):
    settings.load_profile("mutation")
PY
  {
    echo
    echo "[tool.mutmut]"
    echo 'source_paths = ["allocenvs"]'
    printf 'only_mutate = ['
    for m in "${MUTATE_LIST[@]}"; do printf '"allocenvs/%s", ' "$m"; done
    echo ']'
    # the tests may import the repo's other packages (agents/ at HEAD) and scripts
    printf 'also_copy = ["mutation_hypothesis.py", '
    for d in agents scripts; do if [ -d "$REPO/$d" ]; then printf '"%s", ' "$d"; fi; done
    echo ']'
    printf 'pytest_add_cli_args_test_selection = ['
    for t in $TESTS; do printf '"%s", ' "$t"; done
    echo ']'
    echo 'pytest_add_cli_args = ["-m", "not slow", "-p", "no:cacheprovider", "-p", "mutation_hypothesis"]'
  } >> "$REPO/pyproject.toml"
  echo "$JIT" > "$REPO/.mutation-jit"
  echo "$SHA" > "$REPO/.mutation-ref"
fi
if [ "$(cat "$REPO/.mutation-jit")" != "$JIT" ]; then
  echo "$REPO was made with --jit $(cat "$REPO/.mutation-jit"); use another --out" >&2
  exit 2
fi

export HYPOTHESIS_PROFILE=mutation
export PYTHONPATH="$REPO/mutants"  # subprocesses the tests start import the mutants too
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 NUMBA_NUM_THREADS=1
if [ "$JIT" = off ]; then export NUMBA_DISABLE_JIT=1; fi

report() {
  (cd "$REPO" && nice -n 19 "$VENV/bin/python" - "$OUT" "${MODULE_LIST[@]}" <<'PY'
import json, sys
from collections import Counter
from datetime import datetime, timezone
from pathlib import Path

from mutmut.mutation.diff_apply import get_diff_for_mutant
from mutmut.stats import status_by_exit_code

out = Path(sys.argv[1])
modules = sys.argv[2:]
ref = Path(".mutation-ref").read_text().strip()
jit = Path(".mutation-jit").read_text().strip()
rows, survivors, results = [], [], {}
for m in modules:
    path = Path("allocenvs") / m
    meta = Path("mutants") / (str(path) + ".meta")
    codes = json.loads(meta.read_text())["exit_code_by_key"] if meta.exists() else {}
    st = Counter(status_by_exit_code[c] for c in codes.values())
    killed, survived = st["killed"], st["survived"]
    other = sum(st.values()) - killed - survived - st["timeout"] - st["no tests"] - st["not checked"]
    rate = f"{100 * killed / (killed + survived):.1f}%" if killed + survived else "-"
    rows.append((str(path), len(codes), killed, survived, st["timeout"], st["no tests"],
                 st["not checked"], other, rate))
    results[str(path)] = {k: status_by_exit_code[c] for k, c in codes.items()}
    for key, code in sorted(codes.items()):
        if status_by_exit_code[code] in ("survived", "suspicious", "segfault"):
            try:
                diff = get_diff_for_mutant(key, path=path)
            except Exception as e:  # noqa: BLE001
                diff = f"(no diff: {e})"
            survivors.append(f"## {key}: {status_by_exit_code[code]}\n{diff}\n")
head = ("| module | mutants | killed | survived | timeout | no tests | not checked | other "
        "| kill rate |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|")
tot = [sum(r[i] for r in rows) for i in range(1, 8)]
lines = [head] + ["| " + " | ".join(str(x) for x in r) + " |" for r in rows]
rate = f"{100 * tot[1] / (tot[1] + tot[2]):.1f}%" if tot[1] + tot[2] else "-"
lines.append("| **total** | " + " | ".join(str(x) for x in tot) + f" | {rate} |")
when = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
text = (f"ref {ref[:7]}, jit {jit}, written {when}\n"
        "kill rate = killed / (killed + survived); 'other' = suspicious, segfault, skipped\n\n"
        + "\n".join(lines) + "\n")
(out / "table.md").write_text(text)
(out / "survivors.txt").write_text("\n".join(survivors))
(out / "results.json").write_text(json.dumps(results, indent=1, sort_keys=True))
print(text)
print(f"{len(survivors)} survivors with diffs: {out / 'survivors.txt'}")
PY
  )
}

if [ "$REPORT_ONLY" = 1 ]; then report; exit 0; fi

cd "$REPO"
mkdir -p mutants  # before python starts: a PYTHONPATH entry missing then is never searched
for m in "${MODULE_LIST[@]}"; do
  dotted="allocenvs.${m%.py}"; dotted="${dotted//\//.}"
  meta="mutants/allocenvs/$m.meta"
  if [ -f "$meta" ] && "$VENV/bin/python" - "$meta" <<'PY'
import json, sys
codes = json.load(open(sys.argv[1]))["exit_code_by_key"].values()
sys.exit(0 if all(c is not None for c in codes) else 1)
PY
  then
    echo "== $m: every mutant has a verdict, skipped (delete $REPO to start over)"
    continue
  fi
  log="$OUT/logs/${m//\//_}.log"
  echo "== $m ($(date -u +%H:%M:%S)) -> $log"
  start=$SECONDS
  cmd=(nice -n 19 "$VENV/bin/mutmut" run --max-children 1 "$dotted.*")
  if [ -n "$BUDGET" ]; then cmd=(timeout -s INT -k 120 "$BUDGET" "${cmd[@]}"); fi
  rc=0
  "${cmd[@]}" > "$log" 2>&1 || rc=$?
  echo "   rc $rc, $((SECONDS - start)) s"
  echo "$m rc=$rc wall_s=$((SECONDS - start))" >> "$OUT/logs/times.txt"
done
report
