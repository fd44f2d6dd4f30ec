"""The soak script's quick run (a few seconds): every allocator, the contract on every call."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_soak_quick_runs_clean() -> None:
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "soak.py"), "--quick", "--section", "alloc"],
        capture_output=True, text=True, timeout=600, cwd=ROOT,
    )  # fmt: skip
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "## soak: alloc" in out.stdout
    assert "resident memory" in out.stdout
    for name in ("pinv", "wls", "osqp", "sla", "dca"):
        assert f"| {name} |" in out.stdout
