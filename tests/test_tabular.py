"""allocenvs.agents.tabular: a CSV written by the package's writer read back typed, by column.

The rows carry the values that a string reader gets wrong: NaN and infinities, ``None``
(written as an empty cell), empty strings, booleans, ints beside floats, a float
that prints like an int, and text with a comma.  Each is compared with the value
put in (NaN by ``math.isnan``), not with another reading of the file.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from allocenvs.agents.tabular import as_float, read_rows, write_results

TYPES = {"name": str, "x": float, "n": int, "ok": bool, "note": str}


def _write(tmp_path: Path, rows: list[dict[str, object]]) -> Path:
    write_results(rows, "(table)", tmp_path / "out")
    return tmp_path / "out.csv"


def test_every_awkward_value_comes_back_as_written(tmp_path: Path) -> None:
    rows: list[dict[str, object]] = [
        {"name": "a", "x": 1.5, "n": 3, "ok": True, "note": "", "extra": 7},
        {"name": "", "x": math.nan, "n": -2, "ok": False, "note": "x=1, y=2", "extra": ""},
        {"name": "1", "x": 2.0, "n": 0, "ok": None, "note": "True", "extra": 2.5},
        {"name": "c", "x": None, "n": None, "ok": True, "note": "nan", "extra": None},
        {"name": "d", "x": -math.inf, "n": 10**12, "ok": False, "note": "3", "extra": True},
        {"name": "e", "x": 1e-300, "n": 1, "ok": True, "note": " ", "extra": "a"},
    ]
    got = read_rows(_write(tmp_path, rows), TYPES)
    assert len(got) == len(rows)
    for want, have in zip(rows, got, strict=True):
        assert list(have) == list(want)  # the file's columns, in its order
        assert have["name"] == want["name"] and type(have["name"]) is str
        assert have["note"] == want["note"] and type(have["note"]) is str
        if want["x"] is None:
            assert have["x"] is None
        elif math.isnan(float(want["x"])):  # type: ignore[arg-type]
            assert isinstance(have["x"], float) and math.isnan(have["x"])
        else:
            assert have["x"] == want["x"] and type(have["x"]) is float
        assert have["n"] == want["n"] and type(have["n"]) is type(want["n"])
        assert have["ok"] is want["ok"]
        # a column the table does not name stays what csv wrote: text
        assert have["extra"] == ("" if want["extra"] is None else str(want["extra"]))
    assert type(got[2]["x"]) is float and got[2]["x"] == 2.0  # "2.0", not the int 2
    assert got[4]["x"] == -math.inf


@pytest.mark.parametrize(
    ("column", "value", "kind"),
    [
        ("n", "3.5", "int"),
        ("n", "three", "int"),
        ("ok", "true", "bool"),
        ("ok", "1", "bool"),
        ("x", "1,5", "float"),
    ],
)
def test_a_cell_not_of_its_type_is_an_error_naming_line_and_column(
    tmp_path: Path, column: str, value: str, kind: str
) -> None:
    row = {"name": "a", "x": "1", "n": "1", "ok": "True", "note": ""}
    bad = {**row, column: value}
    path = _write(tmp_path, [row, row, bad])
    with pytest.raises(ValueError, match=rf"line 4, column '{column}' \({kind}\)"):
        read_rows(path, TYPES)


def test_a_missing_column_or_a_ragged_line_is_an_error(tmp_path: Path) -> None:
    path = _write(tmp_path, [{"name": "a", "x": 1.0}])
    with pytest.raises(ValueError, match=r"lacks the columns \['n', 'ok', 'note'\]"):
        read_rows(path, TYPES)
    path.write_text("name,x\na,1.0\nb,2.0,3\nc\n")
    with pytest.raises(ValueError, match="line 3: not one cell per column"):
        read_rows(path, {"name": str, "x": float})
    path.write_text("name,x\nc\n")
    with pytest.raises(ValueError, match="line 2: not one cell per column"):
        read_rows(path, {"name": str, "x": float})


def test_as_float_reads_numbers_and_gives_nan_for_none() -> None:
    assert as_float("2.5") == 2.5 and as_float(3) == 3.0 and as_float(True) == 1.0
    assert as_float("-inf") == -math.inf
    for missing in (None, "", "n/a", "nan", math.nan):
        assert math.isnan(as_float(missing))
