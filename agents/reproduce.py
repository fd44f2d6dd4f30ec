"""The dissertation's chapters 4 and 5 regenerated: the grid, the open questions, the outputs.

:func:`reproduce` runs every robot x allocator x trajectory x preset with the
classical controllers (:func:`grid`), the runs that answer chapter 5's open
questions (:func:`open_questions`), through an :mod:`allocenvs.agents.executor`, and
writes into ``out``:

* ``results.csv``, one row per run (:mod:`allocenvs.agents.runs`);
* ``logs/<run>.npz``, each run's decimated log;
* ``rows/<run>.json``, each run's row as it finishes, with its spec and the code
  that made it (:func:`~allocenvs.agents.provenance.code_fingerprint`, the git
  commit): a later call into the same ``out`` (after a crash, a ``kill -9``, a
  job cut off) reuses every run whose row and log are there and whose spec and
  code match, and runs only the others (``fresh=True``: all again);
* ``report.md``, the dissertation's tables beside ours, its claims checked,
  the open questions answered (:mod:`allocenvs.agents.reproduction_report`);
* ``figures/*.png`` (:mod:`allocenvs.agents.figures`).

Every file is written whole or not at all (a temporary file, then ``os.replace``).
A run that raises does not stop the others: their rows are kept in ``rows/``,
and :func:`reproduce` raises :class:`~allocenvs.agents.executor.TasksFailed`
naming the failed runs, without ``results.csv`` and the report (a table with runs
missing would read as complete); the next call runs only what is missing.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .executor import Executor, LocalExecutor, TasksFailed
from .provenance import code_fingerprint, git_revision
from .runs import RunResult, RunSpec, run
from .tabular import atomic_write_text, write_csv

__all__ = [
    "GRID_ALLOCATORS",
    "ROBOTS",
    "grid",
    "open_questions",
    "reproduce",
]

ROBOTS = ("DiffDrive-Alloc-v0", "ROV-Alloc-v0", "Quadrotor-Alloc-v0", "CoopManipulators-Alloc-v0")
#: the dissertation's four, then the ones beyond it ("none" is the registry's alias of "pinv")
VEHICLE_ALLOCATORS = ("none", "dca", "simplex", "wls", "pdip", "osqp", "linf", "cgi", "sequential")
GRID_ALLOCATORS: dict[str, tuple[str, ...]] = {
    "DiffDrive-Alloc-v0": VEHICLE_ALLOCATORS,
    "ROV-Alloc-v0": VEHICLE_ALLOCATORS,
    "Quadrotor-Alloc-v0": VEHICLE_ALLOCATORS,
    "CoopManipulators-Alloc-v0": ("sla", "wls", "osqp", "pdip"),
}
PRESETS = ("thesis", "default")
#: --quick: short horizons (simulated seconds) that still run every code path
QUICK_DURATION = {
    "DiffDrive-Alloc-v0": 5.0,
    "ROV-Alloc-v0": 1.0,
    "Quadrotor-Alloc-v0": 1.0,
    "CoopManipulators-Alloc-v0": 0.3,
}
#: the open questions' fault times, s (full run, quick run)
ROV_FAULT = (20.0, 0.6)
ROTOR_LOSS = (2.0, 0.3)
GAIN_SCALES = (0.5, 2.0)
#: the scenario of a fault run's twin without the fault, scored over the same window
NO_FAULT = "no_fault_baseline"
#: the gains the sweep scales, per robot (the controllers' defaults, Tables 4.3, 4.9, 4.14)
BASE_GAINS: dict[str, dict[str, Any]] = {
    "DiffDrive-Alloc-v0": {"k_r": 1.0, "k_alpha": 1.0, "k_theta": 0.5},
    "ROV-Alloc-v0": {"K_P": [30.0, 30.0, 30.0], "K_D": [60.0, 60.0, 95.0]},
    "Quadrotor-Alloc-v0": {"k_p": 0.25, "k_d": 0.4},
}


def _duration(env_id: str, quick: bool) -> float | None:
    return QUICK_DURATION[env_id] if quick else None


def grid(
    robots: Sequence[str] = ROBOTS,
    allocators: Sequence[str] | None = None,
    trajectories: Sequence[int] = (1, 2, 3),
    presets: Sequence[str] = PRESETS,
    quick: bool = False,
) -> list[RunSpec]:
    """Every robot x allocator x trajectory x preset (``allocators`` filters each robot's list)."""
    specs = []
    for env_id in robots:
        names = [a for a in GRID_ALLOCATORS[env_id] if allocators is None or a in allocators]
        for preset in presets:
            for name in names:
                for traj in trajectories:
                    specs.append(RunSpec(env_id, preset, name, traj,
                                         duration=_duration(env_id, quick)))  # fmt: skip
    return specs


def _scaled(gains: dict[str, Any], s: float) -> dict[str, Any]:
    return {k: ([s * x for x in v] if isinstance(v, list) else s * v) for k, v in gains.items()}


def open_questions(robots: Sequence[str] = ROBOTS, quick: bool = False) -> list[RunSpec]:
    """The runs behind chapter 5's open questions (the report's last section).

    * l-infinity allocation on the four robots: ``linf`` is in every vehicle's grid;
      here the two arms get it too (thesis preset);
    * faults: an ROV thruster dies mid-circle (thruster 1 from 20 s, chi_d1, thesis
      preset) and a quadrotor rotor loses half its effectiveness (rotor 1 from 2 s,
      trajectory 1, default preset, so that the QP methods fly), per allocator, with
      the allocator told or not (D-09);
    * the high-level controller's gains x0.5 and x2 with the dissertation's four
      allocators on trajectory 1 (thesis preset);
    * the Roomba with the dead-reckoned pose and its l1 LP by HiGHS (scenarios
      ``roomba_*``, :func:`allocenvs.agents.chapter4_experiments.specs`).
    """
    specs: list[RunSpec] = []
    q = 1 if quick else 0
    if "CoopManipulators-Alloc-v0" in robots:
        for traj in (1, 2, 3):
            arms = "CoopManipulators-Alloc-v0"
            specs.append(RunSpec(arms, "thesis", "linf", traj, scenario="linf",
                                 duration=_duration(arms, quick)))  # fmt: skip
    if "ROV-Alloc-v0" in robots:
        t_f = ROV_FAULT[q]
        dead = [{"actuator": 0, "time": t_f, "u_min": 0.0, "u_max": 0.0}]
        for name in ("none", "dca", "simplex", "wls", "pdip", "linf"):
            # the same run without the fault, scored over the same window (the tracking loss)
            specs.append(RunSpec("ROV-Alloc-v0", "thesis", name, 1, scenario=NO_FAULT,
                                 duration=_duration("ROV-Alloc-v0", quick),
                                 metric_start=t_f))  # fmt: skip
            for known in (True, False):
                specs.append(RunSpec("ROV-Alloc-v0", "thesis", name, 1,
                                     scenario="fault_known" if known else "fault_unknown",
                                     duration=_duration("ROV-Alloc-v0", quick), faults=dead,
                                     faults_known=known, metric_start=t_f))  # fmt: skip
    if "Quadrotor-Alloc-v0" in robots:
        t_f = ROTOR_LOSS[q]
        loss = [{"actuator": 0, "time": t_f, "effectiveness": 0.5}]
        for name in VEHICLE_ALLOCATORS:
            specs.append(RunSpec("Quadrotor-Alloc-v0", "default", name, 1, scenario=NO_FAULT,
                                 duration=_duration("Quadrotor-Alloc-v0", quick),
                                 metric_start=t_f))  # fmt: skip
            for known in (True, False):
                specs.append(RunSpec("Quadrotor-Alloc-v0", "default", name, 1,
                                     scenario="fault_known" if known else "fault_unknown",
                                     duration=_duration("Quadrotor-Alloc-v0", quick), faults=loss,
                                     faults_known=known, metric_start=t_f))  # fmt: skip
    for env_id, gains in BASE_GAINS.items():
        if env_id not in robots:
            continue
        for s in GAIN_SCALES:
            for name in ("dca", "simplex", "wls", "pdip"):
                specs.append(RunSpec(env_id, "thesis", name, 1, scenario=f"gains_x{s:g}",
                                     duration=_duration(env_id, quick),
                                     gains=_scaled(gains, s)))  # fmt: skip
    # issue 18: the Roomba's gaps run (agents/chapter4_experiments.py)
    from .chapter4_experiments import specs as chapter4_specs

    specs += chapter4_specs(robots, _duration("DiffDrive-Alloc-v0", quick))
    return specs


def _order(spec: RunSpec) -> tuple[Any, ...]:
    names = GRID_ALLOCATORS[spec.env_id]
    rank = names.index(spec.allocator) if spec.allocator in names else len(names)
    return (ROBOTS.index(spec.env_id), spec.scenario != "grid", spec.scenario,
            PRESETS.index(spec.preset), rank, str(spec.trajectory))  # fmt: skip


#: the version of a ``rows/<run>.json`` record; a record of another version is not reused
ROW_FORMAT = 1


def _spec_record(spec: RunSpec) -> Any:
    """The spec as JSON gives it back (tuples as lists), to compare with a stored one."""
    return json.loads(json.dumps(dataclasses.asdict(spec)))


def _plain(value: Any) -> Any:
    """A row's cell for JSON: numpy scalars as Python ones (``str`` of both is the same)."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"a row cell of type {type(value).__name__} cannot be stored: {value!r}")


def _same(a: Any, b: Any) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a)
                      and math.isnan(b))  # fmt: skip


def _row_path(out: Path, spec: RunSpec) -> Path:
    return out / "rows" / f"{spec.label}.json"


def _log_path(out: Path, spec: RunSpec) -> Path:
    return out / "logs" / f"{spec.label}.npz"


def save_run(
    out: Path,
    spec: RunSpec,
    res: RunResult,
    code: str,
    revision: dict[str, str | bool | None] | None = None,
) -> None:
    """Keep a finished run: its log, then its row (with its spec and code), each atomically.

    The row is written last, so a row on disk means its log is complete.  It must
    come back from JSON as it went in (the CSV and report from reused rows are
    those of the runs); a cell that would not raises TypeError.  ``code`` is
    :func:`~allocenvs.agents.provenance.code_fingerprint`, ``revision``
    :func:`~allocenvs.agents.provenance.git_revision` (asked when None).
    """
    log = _log_path(out, spec)
    fd, tmp = tempfile.mkstemp(dir=log.parent, prefix=f".{log.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez_compressed(fh, **res.log)  # type: ignore[arg-type]
        os.chmod(tmp, 0o644)
        os.replace(tmp, log)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    record = {"format": ROW_FORMAT, "spec": _spec_record(spec), "code_sha256": code,
              **(git_revision() if revision is None else revision), "row": res.row}  # fmt: skip
    text = json.dumps(record, indent=1, default=_plain)
    back = json.loads(text)["row"]
    bad = [k for k, v in res.row.items() if not _same(_plain(v) if isinstance(v, np.generic)
                                                     else v, back[k])]  # fmt: skip
    if bad:
        raise TypeError(f"{spec.label}: the cells {bad} do not come back from JSON unchanged")
    atomic_write_text(_row_path(out, spec), text + "\n")


def saved_row(out: Path, spec: RunSpec, code: str) -> dict[str, Any] | None:
    """The row of ``spec`` an earlier call kept in ``out``, or None.

    None unless ``rows/<label>.json`` and ``logs/<label>.npz`` both exist and the
    record is of :data:`ROW_FORMAT`, of this very spec and of this ``code``
    (:func:`~allocenvs.agents.provenance.code_fingerprint`); an unreadable
    record counts as none.
    """
    path = _row_path(out, spec)
    if not (path.is_file() and _log_path(out, spec).is_file()):
        return None
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("format") != ROW_FORMAT:
        return None
    if record.get("spec") != _spec_record(spec) or record.get("code_sha256") != code:
        return None
    row = record.get("row")
    return row if isinstance(row, dict) else None


def reproduce(
    out: Path,
    robots: Sequence[str] = ROBOTS,
    allocators: Sequence[str] | None = None,
    trajectories: Sequence[int] = (1, 2, 3),
    presets: Sequence[str] = PRESETS,
    quick: bool = False,
    executor: Executor | None = None,
    questions: bool = True,
    figures: bool = True,
    fresh: bool = False,
) -> dict[str, Any]:
    """Run the grid (and the open questions), write every output; return the timings.

    Runs an earlier call into ``out`` finished (:func:`saved_row`) are reused, not
    run again, unless ``fresh``.  Raises
    :class:`~allocenvs.agents.executor.TasksFailed` after the other runs when
    runs raised (their rows kept; no ``results.csv`` or report then).
    """
    out = Path(out)
    (out / "logs").mkdir(parents=True, exist_ok=True)
    (out / "rows").mkdir(parents=True, exist_ok=True)
    if fresh:
        for old in (out / "rows").glob("*.json"):
            old.unlink()
    ex = executor if executor is not None else LocalExecutor()
    specs = grid(robots, allocators, trajectories, presets, quick)
    extra = open_questions(robots, quick) if questions else []
    if questions and "ROV-Alloc-v0" in robots and "thesis" in presets:  # readings (U-31)
        from .rov_readings import rov_experiments, rov_readings

        extra += rov_readings(quick) + rov_experiments(quick)
    if questions and "Quadrotor-Alloc-v0" in robots:  # §4.4's readings and settings (quad_*)
        from .quad_readings import quadrotor_scenarios

        extra += quadrotor_scenarios(quick, None if quick else trajectories)
    # the longest runs first, so that the workers finish together
    work = sorted(specs + extra, key=lambda s: -_cost(s))
    labels = [s.label for s in work]
    if len(set(labels)) != len(labels):  # each run's log and row are named by its label
        twice = sorted({x for x in labels if labels.count(x) > 1})
        raise ValueError(f"two runs share the labels {twice}: their files would collide")
    code, revision = code_fingerprint(), git_revision()
    results: dict[RunSpec, RunResult] = {}
    for spec in work:
        row = saved_row(out, spec, code)
        if row is not None:
            results[spec] = RunResult(row)
    todo = [s for s in work if s not in results]
    _stage(f"{len(work)} runs ({len(specs)} in the grid), workers: {getattr(ex, 'workers', 'ray')}"
           + (f"; {len(results)} kept from an earlier call in {out / 'rows'}, {len(todo)} to run"
              if results else ""))  # fmt: skip
    t0 = time.perf_counter()
    grid_done = 0.0
    n_grid = sum(s.scenario == "grid" for s in todo)
    failed: TasksFailed | None = None
    try:
        for spec, res in ex.map(run, todo, desc="runs"):
            save_run(out, spec, res, code, revision)
            res.log = {}
            results[spec] = res
            if spec.scenario == "grid":
                n_grid -= 1
                if n_grid == 0:
                    grid_done = time.perf_counter() - t0
    except TasksFailed as exc:
        failed = exc
    t_runs = time.perf_counter() - t0
    if failed is not None:
        _stage(f"{len(failed.failures)} runs failed; the rows of the {len(results)} others are in "
               f"{out / 'rows'} and the next call runs only what is missing")  # fmt: skip
        raise failed
    ordered = sorted(results, key=_order)
    rows = [results[s].row for s in ordered]
    write_csv(rows, out / "results.csv")
    _stage(f"runs done in {t_runs:.1f} s: {out / 'results.csv'}, {out / 'logs'}")
    timings = {"runs": len(rows), "grid_runs": len(specs), "grid_s": grid_done or t_runs,
               "all_runs_s": t_runs, "workers": getattr(ex, "workers", "ray"),
               "reused_runs": len(work) - len(todo), **revision,
               "code_sha256": code}  # fmt: skip
    if figures:
        from .figures import make_figures

        _stage("figures")
        t1 = time.perf_counter()
        make_figures(out, rows, ex, every=not quick)
        timings["figures_s"] = time.perf_counter() - t1
    from .reproduction_report import write_reproduction_report

    _stage("report")
    write_reproduction_report(out, rows, timings, quick=quick)
    return timings


def _stage(message: str) -> None:
    """One line per stage on standard error (the runs' progress bar shows on a terminal)."""
    print(f"reproduce: {message}", file=sys.stderr, flush=True)


_STEP = {  # (default duration s, control_dt s, relative cost of a step)
    "DiffDrive-Alloc-v0": (50.0, 0.1, 1.0),
    "ROV-Alloc-v0": (60.0, 1e-3, 1.0),
    "Quadrotor-Alloc-v0": (10.0, 1e-3, 1.0),
    "CoopManipulators-Alloc-v0": (10.0, 1e-2, 20.0),
}


def _cost(spec: RunSpec) -> float:
    """Rough cost of a run, for ordering: its steps times a per-robot and per-method step cost."""
    duration, dt, step = _STEP[spec.env_id]
    slow = {"osqp": 3.0, "cgi": 4.0, "linf": 2.5}.get(str(spec.allocator), 1.0)
    return (spec.duration or duration) / dt * step * slow
