"""Writing results the way every script does: ``OUTPUT.csv`` (rows) and ``OUTPUT.md`` (a table)."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["write_results"]


def write_results(rows: Sequence[dict[str, Any]], table: str, output: Path) -> None:
    """Write ``rows`` to ``output.csv`` and the Markdown ``table`` to ``output.md``."""
    if not rows:
        raise ValueError("no rows to write")
    output.parent.mkdir(parents=True, exist_ok=True)
    with open(output.with_suffix(".csv"), "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    output.with_suffix(".md").write_text(table + "\n")
