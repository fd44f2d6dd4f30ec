"""The rows of ``results.csv``: read back typed, looked up, judged tracking or failed.

One row per run of :func:`allocenvs.agents.reproduce.reproduce` (the columns of
:func:`allocenvs.agents.runs.run`).  The report (:mod:`allocenvs.agents.reproduction_report`) and
the claims (:mod:`allocenvs.agents.claims`) take rows as the runs make them or as
:func:`read_results` reads them back: numbers as numbers, ``diverged`` a bool.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .tabular import as_float, read_rows

__all__ = [
    "FAILED",
    "FAIL_RMSE",
    "RESULT_TYPES",
    "Row",
    "check_typed",
    "failed",
    "failure",
    "find",
    "grid_run",
    "read_results",
]

Row = dict[str, Any]

#: the columns of ``results.csv`` and their types; ``trajectory`` is a label (1, 2, 3)
RESULT_TYPES: dict[str, type] = {
    "robot": str,
    "preset": str,
    "allocator": str,
    "trajectory": str,
    "scenario": str,
    "vce_max": float,
    "vce_mean": float,
    "de_max": float,
    "de_mean": float,
    "tracking_rmse": float,
    "diverged": bool,
    "success": bool,
    "saturation_rate": float,
    "effort_max": float,
    "effort_mean": float,
    "final_error": float,
    "steps": int,
    "sim_s": float,
    "samples": int,
    "faults": str,
    "faults_known": bool,  # empty (None) for a run without faults
    "gains": str,
    "termination": str,
    "lost_s": float,  # when the robot was first lost, s (empty, None: never)
    "lift_1_mean": float,
    "lift_2_mean": float,
    "vce_rotor_max": float,  # VCE on the realised rotor thrust B Omega^2 (Quadrotor, else NaN)
    "vce_rotor_mean": float,
    # the per-step measures of agents/run_measures.py (NaN where they do not apply)
    "u_tv_rate": float,
    "u_tv_rate_late": float,
    "waypoints_reached": float,
    "waypoints_total": float,
    "share_1_mean": float,
    "share_1_cmd_mean": float,
    "fz_1_max": float,
    "fz_2_max": float,
    "internal_force_max": float,
    "internal_force_mean": float,
    "torque_max_1": float,
    "torque_max_2": float,
    "return": float,
    # the ROV's VCE/DE over its steady laps, from the end of the first (agents/steady_laps.py)
    "vce_max_laps": float,
    "vce_mean_laps": float,
    "de_max_laps": float,
    "de_mean_laps": float,
    "psi_rmse": float,  # the ROV's heading error, RMS over the scores' samples (rad)
    "wall_s": float,
}

#: a run "fails to track" when lost (the env's criterion) or when its RMS tracking error
#: exceeds this, in m: the size of the task itself (the ROV circle's radius is 2.1-2.8 m,
#: the quadrotor's path is 2 m wide, the Roomba's waypoints are 0.5-1 m apart)
FAIL_RMSE = {"DiffDrive": 1.0, "ROV": 2.0, "Quadrotor": 1.0, "CoopManipulators": 0.2}

#: the one definition of a failed run, for the tables' column and the claims alike
FAILED = (
    "A run is *lost* when the robot meets the env's divergence criterion at some step "
    "(checked after every step) or the env ends the episode for it; it *fails* when it is "
    "lost or when its RMS tracking error exceeds the size of the task (Roomba 1 m, ROV 2 m, "
    "quadrotor 1 m, the arms' box 0.2 m).  Every table's failure column and every claim "
    'about failing use this; a claim about instability ("diverges", "unstable") asks '
    "for *lost*."
)


def read_results(path: str | Path) -> list[Row]:
    """The rows of a ``results.csv``, typed by :data:`RESULT_TYPES`."""
    return read_rows(path, RESULT_TYPES)


def check_typed(rows: Sequence[Row], name: str = "rows") -> None:
    """Raise ``TypeError`` unless every row's ``diverged`` is a bool (rows not read as text)."""
    for r in rows:
        if not isinstance(r.get("diverged"), bool):
            raise TypeError(
                f"{name} must be typed (diverged a bool, as the runs make them or "
                f"read_results reads them), got diverged={r.get('diverged')!r}"
            )


def find(rows: Sequence[Row], **want: Any) -> list[Row]:
    """The rows whose columns equal ``want`` (compared as text: ``trajectory=1`` finds "1")."""
    return [r for r in rows if all(str(r.get(k)) == str(v) for k, v in want.items())]


def grid_run(rows: Sequence[Row], **want: Any) -> Row | None:
    """The first row matching ``want``, among the grid's unless ``want`` names a scenario."""
    found = find(rows, **want) if "scenario" in want else find(rows, scenario="grid", **want)
    return found[0] if found else None


def failed(r: Row) -> bool:
    """Lost, or not tracking (module constant :data:`FAIL_RMSE`)."""
    check_typed([r], "r")
    rmse = as_float(r["tracking_rmse"])
    return bool(r["diverged"]) or not (rmse <= FAIL_RMSE[str(r["robot"])])


def failure(r: Row) -> str:
    """Why ``r`` failed (:data:`FAILED`): ``"lost"``, ``"RMS 6.3 m > 2 m"``, or ``""``."""
    check_typed([r], "r")
    if bool(r["diverged"]):
        return "lost"
    rmse, limit = as_float(r["tracking_rmse"]), FAIL_RMSE[str(r["robot"])]
    return "" if rmse <= limit else f"RMS {rmse:.3g} m > {limit:g} m"
