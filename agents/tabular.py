"""Tables in and out: Markdown tables, the ``OUTPUT.csv`` + ``OUTPUT.md`` every script writes,
CSV files read back typed, and table cells.

* :func:`markdown_table`: one Markdown table writer for every script, cells by
  :func:`format_cell`;
* :func:`write_results`: the rows as CSV and a Markdown table beside them;
* :func:`read_rows`: a CSV written that way read back, each column as the type
  its table says (:data:`ColumnTypes`);
* :func:`as_float`: a cell as a number (NaN where it is none);
* :func:`atomic_write_text` / :func:`atomic_writer`: a file written whole or not at all
  (a temporary file in the same folder, then ``os.replace``), so a job killed
  mid-write never leaves a half-written CSV or report;
* :func:`progress`: the progress bar the long runs show (tqdm on standard error).
"""

from __future__ import annotations

import csv
import math
import os
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any, TypeVar

__all__ = [
    "ColumnTypes",
    "as_float",
    "atomic_write_text",
    "atomic_writer",
    "format_cell",
    "markdown_table",
    "progress",
    "read_rows",
    "write_csv",
    "write_results",
]

T = TypeVar("T")

#: column name -> the type its cells are read as: ``str``, ``float``, ``int`` or ``bool``
ColumnTypes = Mapping[str, type]

_BOOLS = {"True": True, "False": False}


def format_cell(value: Any, digits: int = 3) -> str:
    """A table cell: floats with ``digits`` significant digits, booleans as yes/no."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if math.isnan(value):
            return "—"
        return f"{value:.{digits}g}"
    return str(value)


def as_float(value: Any) -> float:
    """``value`` as a float; NaN where it is none (``None``, ``""``, a word)."""
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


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


@contextmanager
def atomic_writer(path: str | Path, newline: str | None = None) -> Iterator[IO[str]]:
    """A text file handle whose content replaces ``path`` only when the block ends cleanly.

    The text goes to a temporary file in ``path``'s folder (created if needed),
    flushed to disk, then moved onto ``path`` with :func:`os.replace`, which is
    atomic on POSIX: a reader (or the next call of a killed job) sees the old
    file or the new one, never a part.  If the block raises, ``path`` is left as
    it was and the temporary file is removed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", newline=newline) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _umask() -> int:
    """The process's umask (the mode ``open`` would give a new file), read without changing
    it where Linux shows it."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o022)  # elsewhere: set and restore at once
    os.umask(mask)
    return mask


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` whole or not at all (:func:`atomic_writer`)."""
    with atomic_writer(path) as fh:
        fh.write(text)


def write_csv(rows: Sequence[Mapping[str, Any]], path: Path) -> None:
    """``rows`` as CSV at ``path`` (the columns of the first row, in its order).

    Written atomically (:func:`atomic_writer`): a killed job leaves the old file or none.
    """
    if not rows:
        raise ValueError("no rows to write")
    with atomic_writer(path, newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def write_results(rows: Sequence[Mapping[str, Any]], table: str, output: Path) -> None:
    """Write ``rows`` to ``output.csv`` and the Markdown ``table`` to ``output.md`` (each
    atomically)."""
    write_csv(rows, output.with_suffix(".csv"))
    atomic_write_text(output.with_suffix(".md"), table + "\n")


def _cell(text: str, kind: type) -> Any:
    if kind is str:
        return text
    if text == "":  # how csv writes None
        return None
    if kind is bool:
        if text not in _BOOLS:
            raise ValueError(f"expected True or False, got {text!r}")
        return _BOOLS[text]
    if kind is int:
        return int(text)
    if kind is float:
        return float(text)  # "nan" and "inf" as written
    raise TypeError(f"column types are str, float, int or bool, got {kind!r}")


def read_rows(path: str | Path, types: ColumnTypes) -> list[dict[str, Any]]:
    """The rows of a CSV written by :func:`write_results` (or ``csv.DictWriter``), typed.

    Each column named in ``types`` is read as its type: ``str`` as written;
    ``float`` by ``float()`` (``nan``, ``inf`` included); ``int`` by ``int()``;
    ``bool`` from ``True`` / ``False``.  An empty cell of a ``float``, ``int`` or
    ``bool`` column is ``None`` (csv writes ``None`` as an empty cell).  Columns
    not in ``types`` stay strings.

    Raises:
        ValueError: the file lacks a column of ``types``, a line has more or fewer
            cells than the header, or a cell is not of its column's type (the
            message names the file, the line and the column).
    """
    path = Path(path)
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in types if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(f"{path} lacks the columns {missing} (types names them)")
        rows = []
        for line, raw in enumerate(reader, start=2):
            if None in raw or None in raw.values():
                raise ValueError(f"{path}, line {line}: not one cell per column of the header")
            row: dict[str, Any] = {}
            for key, text in raw.items():
                kind = types.get(key, str)
                try:
                    row[key] = _cell(text, kind)
                except ValueError as exc:
                    raise ValueError(
                        f"{path}, line {line}, column {key!r} ({kind.__name__}): {exc}"
                    ) from None
            rows.append(row)
    return rows


def progress(items: Iterable[T], total: int | None = None, desc: str = "") -> Iterator[T]:
    """``items`` with a tqdm progress bar on standard error (none when not a terminal)."""
    from tqdm import tqdm

    yield from tqdm(items, total=total, desc=desc, leave=False, dynamic_ncols=True, disable=None)
