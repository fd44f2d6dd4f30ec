"""The reproduction's rows stay what they were before the one runner (issue 15's move).

``tests/data/results_quick_e683dab.csv`` holds 17 rows of ``results.csv`` written
by ``python scripts/reproduce.py --quick`` at commit e683dab, the last commit
with three episode loops (``agents/runs.py`` stepping ``step_without_info``,
``agents/evaluation.py``, and SB3's loop over ``agents/rl/envs.py``): one or
more per robot, preset and scenario (faults told and not, gains, l-infinity
on the arms, a run that the env ends, runs that diverge).  The same runs now
must give the same row, to the last digit of every column but ``wall_s``
(columns added since then are not compared).  A change that moves a number on
purpose regenerates this file and says why in its commit.

The ROV's thesis preset has read Table 4.9's gains in force units since (U-31):
its rows are run with ``gain_units="acceleration"``, the law they were made with,
which must still give them to the last digit.

An episode the env ends early has been scored over its whole horizon since (its last
error held: ``allocenvs.agents.episode``, tested by hand in ``tests/test_episode.py``), so
the ``tracking_rmse`` of such a row (``termination`` set) is not compared; its other
columns are.
"""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import pytest

from allocenvs.agents.reproduce import grid, open_questions
from allocenvs.agents.runs import RunSpec, robot_name, run

DATA = Path(__file__).parent / "data" / "results_quick_e683dab.csv"
with open(DATA, newline="") as _fh:
    BEFORE = list(csv.DictReader(_fh))


def _key(robot: str, preset: str, allocator: str, trajectory: str, scenario: str) -> str:
    return "_".join((robot, preset, allocator, trajectory, scenario))


SPECS: dict[str, RunSpec] = {
    _key(robot_name(s.env_id), s.preset, s.allocator or "raw", str(s.trajectory), s.scenario): s
    for s in grid(quick=True) + open_questions(quick=True)
}


_ID_COLUMNS = ("robot", "preset", "allocator", "trajectory", "scenario")
IDS = [_key(*(r[c] for c in _ID_COLUMNS)) for r in BEFORE]


@pytest.mark.parametrize("before", BEFORE, ids=IDS)
def test_the_row_is_what_it_was(before: dict[str, str]) -> None:
    key = _key(before["robot"], before["preset"], before["allocator"], before["trajectory"],
               before["scenario"])  # fmt: skip
    spec = SPECS[key]
    if before["robot"] == "ROV" and before["preset"] == "thesis":  # the law of then (U-31)
        kw = {k: v for k, v in spec.env_kwargs}
        spec = dataclasses.replace(spec, env_kwargs={**kw, "gain_units": "acceleration"})
    row = run(spec).row
    now = {k: str(v) for k, v in row.items()}  # as csv.DictWriter writes them
    ignored = {"tracking_rmse"} if before["termination"] else set()  # the held error (above)
    changed = {k: (v, now.get(k)) for k, v in before.items()
               if k not in ignored and now.get(k) != v}  # fmt: skip
    assert not changed, changed


def test_the_sample_covers_what_matters() -> None:
    assert {r["robot"] for r in BEFORE} == {"DiffDrive", "ROV", "Quadrotor", "CoopManipulators"}
    assert {r["scenario"] for r in BEFORE} >= {"grid", "fault_known", "fault_unknown",
                                               "gains_x2", "gains_x0.5", "linf"}  # fmt: skip
    assert any(r["termination"] for r in BEFORE) and any(r["diverged"] == "True" for r in BEFORE)
    assert {r["preset"] for r in BEFORE} == {"thesis", "default"}
