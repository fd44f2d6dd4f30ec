"""The published fidelity summary: its rules on planted rows, and the README's block as the
kept rows of the last full run give it (so a quoted ratio cannot drift from the runs)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from allocenvs.agents.fidelity import (
    BEGIN,
    DATA,
    END,
    cell_matches,
    fidelity_summary,
    publish,
    published_block,
)
from allocenvs.agents.result_rows import read_results
from allocenvs.agents.thesis import TABLES

ROOT = Path(__file__).resolve().parents[1]


def test_a_cell_matches_within_a_fifth_or_near_a_printed_zero() -> None:
    assert cell_matches(1.19, 1.0) and cell_matches(0.81, 1.0) and not cell_matches(1.21, 1.0)
    assert cell_matches(-0.9, -1.0) and not cell_matches(0.9, -1.0)
    assert cell_matches(0.009, 0.0) and not cell_matches(0.011, 0.0)


def _row(alg: str, k: int, values: tuple[float, float, float, float], **more: object) -> dict:
    vmax, vavg, dmax, davg = values
    return {"robot": "ROV", "preset": "thesis", "allocator": alg, "trajectory": str(k),
            "scenario": "grid", "vce_max": vmax, "vce_mean": vavg, "de_max": dmax,
            "de_mean": davg, "tracking_rmse": 0.1, "diverged": False, **more}  # fmt: skip


def test_the_summary_counts_what_a_reader_counts_by_hand() -> None:
    """Table 4.10 printed back exactly, except DCA's VCE doubled and Simplex lost: 14 of 16
    cells match, ratios 1-2x, the ranking kept at the top (PDIP) and at the bottom
    (DCA and WLSAS tie in the thesis; WLSAS alone is ours)."""
    names = {"DCA": "dca", "Simplex": "simplex", "WLSAS": "wls", "PDIP": "pdip"}
    rows = []
    for alg, printed in TABLES["4.10"].rows.items():
        values = printed
        if alg == "DCA":
            values = (2 * printed[0], 2 * printed[1], printed[2], printed[3])
        rows.append(_row(names[alg], 1, values, diverged=alg == "Simplex"))
    text = fidelity_summary(rows)
    line = next(x for x in text.splitlines() if x.startswith("| Tables 4.10"))
    assert line == (
        "| Tables 4.10–4.12 | ROV | 14 of 16 | 1–2× | 1–2× | highest 1 of 1, lowest 1 of 1 | "
        "Simplex t1 (lost) |"
    )


def test_the_published_block_is_what_the_kept_rows_give() -> None:
    """README.md and docs/reproduction.md show the summary of docs/data/reproduction's rows."""
    expected = fidelity_summary(read_results(ROOT / DATA))
    for page in (ROOT / "README.md", ROOT / "docs" / "reproduction.md"):
        assert published_block(page.read_text(), str(page)) == expected, (
            f"{page.name}'s summary is not what {DATA} gives: run "
            "`python scripts/reproduce.py --publish .` (a full run) or fix the rows"
        )


def test_publish_rewrites_the_block_and_refuses_a_quick_run(tmp_path: Path) -> None:
    (tmp_path / "docs" / "figures").mkdir(parents=True)
    for page in ("README.md", "docs/reproduction.md"):
        (tmp_path / page).write_text(f"intro\n{BEGIN}\nold numbers\n{END}\nafter\n")
    run = tmp_path / "run"
    run.mkdir()
    shutil.copyfile(ROOT / DATA, run / "results.csv")
    written = publish(run / "results.csv", tmp_path)
    assert tmp_path / DATA in written
    text = (tmp_path / "README.md").read_text()
    assert text.startswith("intro\n") and text.endswith("\nafter\n") and "old numbers" not in text
    assert published_block(text) == fidelity_summary(read_results(ROOT / DATA))
    rows = (run / "results.csv").read_text().splitlines()
    sim = rows[0].split(",").index("sim_s")
    short = [rows[0]]
    for line in rows[1:]:
        cells = line.split(",")
        if cells[0] == "ROV" and cells[1] == "thesis" and '"' not in line:
            cells[sim] = "1.0"
        short.append(",".join(cells))
    (run / "results.csv").write_text("\n".join(short) + "\n")
    with pytest.raises(ValueError, match="full run"):
        publish(run / "results.csv", tmp_path)
    (tmp_path / "README.md").write_text("no markers\n")
    shutil.copyfile(ROOT / DATA, run / "results.csv")
    with pytest.raises(ValueError, match="fidelity markers"):
        publish(run / "results.csv", tmp_path)
