"""Writing results the way every script does: ``OUTPUT.csv`` (rows) and ``OUTPUT.md`` (a table).

One Markdown table writer for every script (:func:`markdown_table`), one
CSV + Markdown writer (:func:`write_results`), and the progress bar the long
runs show (:func:`progress`, tqdm on standard error).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

__all__ = ["format_cell", "markdown_table", "progress", "write_results"]

T = TypeVar("T")


def format_cell(value: Any, digits: int = 3) -> str:
    """A table cell: floats with ``digits`` significant digits, booleans as yes/no."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if math.isnan(value):
            return "—"
        return f"{value:.{digits}g}"
    return str(value)


def markdown_table(
    rows: Sequence[Mapping[str, Any]],
    columns: Sequence[str] | Mapping[str, str],
    formats: Mapping[str, Callable[[Any], str]] | None = None,
) -> str:
    """A Markdown table of ``rows``; ``columns`` are keys, or ``{key: header}``."""
    headers = dict(columns) if isinstance(columns, Mapping) else {c: c for c in columns}
    fmt = dict(formats or {})
    lines = ["| " + " | ".join(headers.values()) + " |", "|" + "---|" * len(headers)]
    for r in rows:
        cells = [fmt.get(k, format_cell)(r.get(k, "")) for k in headers]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_results(rows: Sequence[Mapping[str, Any]], table: str, output: Path) -> None:
    """Write ``rows`` to ``output.csv`` and the Markdown ``table`` to ``output.md``."""
    if not rows:
        raise ValueError("no rows to write")
    output.parent.mkdir(parents=True, exist_ok=True)
    with open(output.with_suffix(".csv"), "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    output.with_suffix(".md").write_text(table + "\n")


def progress(items: Iterable[T], total: int | None = None, desc: str = "") -> Iterator[T]:
    """``items`` with a tqdm progress bar on standard error (none when not a terminal)."""
    from tqdm import tqdm

    yield from tqdm(items, total=total, desc=desc, leave=False, dynamic_ncols=True, disable=None)
