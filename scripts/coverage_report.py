"""Per-package coverage of the last test run (``.coverage``), as a markdown table.

Usage: ``python scripts/coverage_report.py [DATA_FILE]`` after a run of
``scripts/run_tests.sh`` (which measures coverage with pytest-cov).  Each row is
a folder of the tree (``allocenvs/allocation``, ``agents/rl``, ``scripts``...):
its statements and branches, and the share of both that the tests ran,
counted as coverage.py counts its total (covered lines plus covered branches
over all lines plus all branches).  The floor CI enforces is coverage.py's
``fail_under`` in ``pyproject.toml``, on the total.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

from coverage import Coverage
from coverage.exceptions import NoDataError

ROOT = Path(__file__).resolve().parents[1]


def package_rows(data_file: str) -> list[tuple[str, int, int, int, int]]:
    """``(package, statements, missed, branches, missed branches)`` per folder."""
    cov = Coverage(data_file=data_file)
    cov.load()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "coverage.json"
        cov.json_report(outfile=str(out))  # coverage.py's own per-file numbers
        files = json.loads(out.read_text())["files"]
    totals: dict[str, list[int]] = defaultdict(lambda: [0, 0, 0, 0])
    for path, entry in files.items():
        rel = Path(path).resolve().relative_to(ROOT)
        nums = entry["summary"]
        t = totals[str(rel.parent)]
        t[0] += nums["num_statements"]
        t[1] += nums["missing_lines"]
        t[2] += nums.get("num_branches", 0)
        t[3] += nums.get("missing_branches", 0)
    return [(pkg, *vals) for pkg, vals in sorted(totals.items())]  # type: ignore[misc]


def percent(stmts: int, missed: int, branches: int, missed_br: int) -> float:
    total = stmts + branches
    return 100.0 * (total - missed - missed_br) / total if total else 100.0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data_file", nargs="?", default=str(ROOT / ".coverage"))
    args = parser.parse_args(argv)
    try:
        rows = package_rows(args.data_file)
    except NoDataError:
        print(f"no coverage data in {args.data_file}: run scripts/run_tests.sh first")
        return 1
    print("| package | statements | branches | covered (lines + branches) |")
    print("|---|---:|---:|---:|")
    sums = [0, 0, 0, 0]
    for pkg, s, ms, b, mb in rows:
        print(f"| `{pkg}` | {s} | {b} | {percent(s, ms, b, mb):.1f} % |")
        sums = [a + x for a, x in zip(sums, (s, ms, b, mb), strict=True)]
    print(f"| **total** | {sums[0]} | {sums[2]} | {percent(*sums):.1f} % |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
