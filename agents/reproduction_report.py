"""``report.md``: the dissertation's tables beside ours, its claims checked, chapter 5 answered.

Everything here is computed from the runs' rows (``results.csv``, typed:
:mod:`allocenvs.agents.result_rows`); the dissertation's numbers come from
:mod:`allocenvs.agents.thesis`, its claims and their tests from :mod:`allocenvs.agents.claims`.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .chapter4_experiments import (
    arms_section,
    linf_section,
    roomba_gaps_section,
    waypoints_section,
)
from .claims import VERDICTS, check_claims
from .fidelity import fidelity_summary
from .provenance import provenance_line
from .reproduce import NO_FAULT
from .result_rows import FAIL_RMSE, FAILED, Row, check_typed, failed, failure, grid_run
from .tabular import as_float, atomic_write_text, markdown_table
from .thesis import ALGORITHMS, TABLES

__all__ = ["write_reproduction_report"]


# --------------------------------------------------------------------- tables
def _table_section(rows: Sequence[Row], number: str) -> str:
    t = TABLES[number]
    lines = [f"### Table {number}: {t.robot}, trajectory {t.trajectory}", ""]
    out = []
    for alg, thesis in t.rows.items():
        r = grid_run(rows, robot=t.robot, preset="thesis", allocator=ALGORITHMS[alg],
                     trajectory=t.trajectory)  # fmt: skip
        cells: Row = {"alg": f"{alg} (`{ALGORITHMS[alg]}`)"}
        for (key, label), value in zip(
            (("vce_max", "VCE max"), ("vce_mean", "VCE avg"), ("de_max", "DE max"),
             ("de_mean", "DE avg")), thesis, strict=True,
        ):  # fmt: skip
            ours = as_float(r[key]) if r else math.nan
            cells[label] = value
            cells[label + " ours"] = ours
            cells[label + " diff"] = ours - value
        cells["failed"] = (failure(r) or "no") if r else "not run"
        if t.robot == "Quadrotor":  # the VCE on the realised rotor thrust B Omega^2 (U-16)
            cells["rotor max"] = as_float(r.get("vce_rotor_max")) if r else math.nan
            cells["rotor avg"] = as_float(r.get("vce_rotor_mean")) if r else math.nan
        out.append(cells)
    cols = {"alg": "algorithm"}
    for label in ("VCE max", "VCE avg", "DE max", "DE avg"):
        cols.update({label: f"{label} (thesis)", label + " ours": "ours", label + " diff": "diff"})
    cols["failed"] = "failed (ours)"
    if t.robot == "Quadrotor":
        cols.update({"rotor max": "VCE max on B Omega^2 (ours)",
                     "rotor avg": "VCE avg on B Omega^2 (ours)"})  # fmt: skip
    lines.append(markdown_table(out, cols))
    return "\n".join(lines)


def _all_allocators(rows: Sequence[Row], robot: str) -> str:
    grid = [{**r, "failed": failure(r) or "no"} for r in rows
            if r["robot"] == robot and r["scenario"] == "grid"]  # fmt: skip
    cols = {"preset": "preset", "allocator": "allocator", "trajectory": "traj",
            "vce_max": "VCE max", "vce_mean": "VCE mean", "de_max": "DE max", "de_mean": "DE mean",
            "tracking_rmse": "RMS error (m)", "saturation_rate": "saturated",
            "failed": "failed", "wall_s": "wall (s)"}  # fmt: skip
    fmt: dict[str, Callable[[Any], str]] = {"saturation_rate": lambda v: f"{as_float(v):.0%}"}
    return markdown_table(grid, cols, fmt)


# ------------------------------------------------------------ open questions
def _fault_time(r: Row) -> float:
    """The earliest fault time of ``r`` (its ``faults`` column, as :mod:`~.runs` writes it)."""
    times = [float(ast.literal_eval(f)["time"]) for f in str(r["faults"]).split("; ") if f]
    return min(times) if times else math.nan


def _fault_window(r: Row) -> str:
    """The time a fault run is scored over: from the fault to the end (``ended`` if cut)."""
    end = f"{as_float(r['sim_s']):.2f}"
    cut = " (ended)" if r["termination"] else ""
    return f"{_fault_time(r):g}-{end}{cut}"


def _without_fault(rows: Sequence[Row], r: Row, key: str) -> float:
    """``key`` of the fault run ``r``'s twin without the fault (same window; NaN if not run)."""
    twin = grid_run(rows, robot=r["robot"], preset=r["preset"], allocator=r["allocator"],
                    trajectory=r["trajectory"], scenario=NO_FAULT)  # fmt: skip
    return as_float(twin[key]) if twin else math.nan


def _fault_summary(f: Sequence[Row]) -> list[str]:
    """What the fault runs say: who keeps tracking, who is lost although the allocator knew."""
    out = []
    for told, name in ((True, "told"), (False, "not told")):
        runs = [r for r in f if (r["scenario"] == "fault_known") == told]
        if not runs:
            continue
        keep = [str(r["allocator"]) for r in runs if not failed(r)]
        off = [str(r["allocator"]) for r in runs
               if not as_float(r["final_error"]) <= FAIL_RMSE[str(r["robot"])]]  # fmt: skip
        out.append(f"Allocator {name}: {len(keep)} of {len(runs)} keep tracking after the fault "
                   f"({', '.join(keep) or 'none'}); {len(off)} end farther from the reference "
                   f"than the task's size ({', '.join(off) or 'none'}).")  # fmt: skip
    lost = [r for r in f if r["scenario"] == "fault_known" and r["diverged"]]
    if lost:
        out.append("Lost even though the allocator knew the fault: " + ", ".join(
            f"{r['allocator']} at {as_float(r['lost_s']):.2f} s" for r in lost) + ".")  # fmt: skip
    return [" ".join(out)] if out else []


def _open_questions(rows: Sequence[Row]) -> list[str]:
    out: list[str] = []
    cols_fault = {"robot": "robot", "allocator": "allocator", "scenario": "allocator told?",
                  "vce_mean": "VCE mean after", "tracking_rmse": "RMS error after (m)",
                  "rmse_without": "RMS without the fault (m)",
                  "window": "scored window (s)", "de_mean": "DE mean after",
                  "final_error": "final error (m)", "failed": "failed after the fault",
                  "lost_s": "lost at (s)"}  # fmt: skip

    # l-infinity (agents/chapter4_experiments.py)
    out += linf_section(rows)

    # faults
    for robot, what in (("ROV", "thruster 1 dead from t = {t:g} s, chi_d1 (thesis preset)"),
                        ("Quadrotor", "rotor 1 at 50 % effectiveness from t = {t:g} s, "
                                      "trajectory 1 (default preset)")):  # fmt: skip
        f = [r for r in rows if r["robot"] == robot and str(r["scenario"]).startswith("fault")]
        if not f:
            continue
        what = what.format(t=_fault_time(f[0]))
        shown = [
            {
                **r,
                "scenario": "yes" if r["scenario"] == "fault_known" else "no",
                "window": _fault_window(r),
                "failed": failure(r) or "no",
                "lost_s": as_float(r["lost_s"]),
                "rmse_without": _without_fault(rows, r, "tracking_rmse"),
            }
            for r in f
        ]
        out += [f"### Actuator fault on the {robot}: {what}", "",
                "Scores from the fault's time on (D-09), to the end of the run, beside the "
                "same run without the fault over the same window (the tracking the fault "
                "costs); a window "
                "marked *ended* is where the env ended the episode (the robot lost): its RMS "
                "holds the last tracking error to the window's end, its other scores cover "
                "the time before.", "",
                markdown_table(shown, cols_fault), "", *_fault_summary(f), ""]  # fmt: skip
        gains = []
        for r in f:
            if r["scenario"] != "fault_known":
                continue
            u = grid_run(rows, robot=robot, allocator=r["allocator"], scenario="fault_unknown")
            if u is not None:
                gains.append((r["allocator"], as_float(u["vce_mean"]), as_float(r["vce_mean"])))
        if gains:
            better = [a for a, unk, kn in gains if kn < unk]
            out += [f"Telling the allocator lowers the VCE for {len(better)} of {len(gains)} "
                    f"methods ({', '.join(better) or 'none'}).", ""]  # fmt: skip

    # WLS / PDIP on the quadrotor: default vs thesis
    q = [r for r in rows if r["robot"] == "Quadrotor" and r["scenario"] == "grid"
         and r["allocator"] in ("wls", "pdip")]  # fmt: skip
    if q:
        out += ["### Do well-posed weights let WLS and PDIP fly the quadrotor? (§4.4, I-33)", "",
                "The two presets differ in more than the weights (the default preset also has "
                "the physical inertia and gyroscopic signs, demand clipping, termination and "
                "I-35's altitude law), so this table does not isolate them: the section "
                "\"WLSAS with the three W_v of Fig. 4.27, ... and the weights alone changed\" "
                "below changes W_u alone, on the thesis plant, under each altitude law.", "",
                markdown_table([{**r, "failed": failure(r) or "no"} for r in q],
                               {"preset": "preset", "allocator": "allocator",
                                "trajectory": "traj", "vce_max": "VCE max",
                                "vce_mean": "VCE mean", "tracking_rmse": "RMS error (m)",
                                "failed": "failed"}), ""]  # fmt: skip
        fly = [r for r in q if r["preset"] == "default" and not failed(r)]
        fall = [r for r in q if r["preset"] == "thesis" and failed(r)]
        out += [f"With the thesis' raw Omega^2 units {len(fall)} of "
                f"{sum(r['preset'] == 'thesis' for r in q)} runs fail; with actuators weighted by "
                f"1/u_max (the default preset) {len(fly)} of "
                f"{sum(r['preset'] == 'default' for r in q)} track.", ""]  # fmt: skip

    # gains
    g = [r for r in rows if str(r["scenario"]).startswith("gains")]
    if g:
        table = []
        for r in g:
            base = grid_run(rows, robot=r["robot"], preset="thesis", allocator=r["allocator"],
                            trajectory=r["trajectory"]) or {}  # fmt: skip
            table.append({"robot": r["robot"], "allocator": r["allocator"],
                          "gains": r["scenario"].replace("gains_", ""),
                          "VCE mean": as_float(r["vce_mean"]),
                          "VCE mean x1": as_float(base.get("vce_mean")),
                          "DE mean": as_float(r["de_mean"]),
                          "DE mean x1": as_float(base.get("de_mean")),
                          "RMS error": as_float(r["tracking_rmse"]),
                          "RMS x1": as_float(base.get("tracking_rmse"))})  # fmt: skip
        out += ["### How the high-level controller's gains change each allocator's VCE/DE (§5.1)",
                "", "Every gain of the controller scaled by 0.5 and 2 (trajectory 1, thesis "
                "preset), against the dissertation's gains (x1).", "",
                markdown_table(table, list(table[0])), ""]  # fmt: skip
        up = [t for t in table if t["gains"] == "x2" and t["VCE mean"] > t["VCE mean x1"]]
        n2 = sum(t["gains"] == "x2" for t in table)
        out += [f"Doubling the gains raises the VCE mean in {len(up)} of {n2} cases: stiffer "
                "control asks for more than the actuators give.", ""]  # fmt: skip
    return out


# ----------------------------------------------------------------------- all
def write_reproduction_report(
    out: Path, rows: Sequence[Row], timings: dict[str, Any], quick: bool
) -> Path:
    """Write ``out/report.md`` from ``rows`` (as the runs make them or
    :func:`~allocenvs.agents.result_rows.read_results` reads them); return its path.

    Raises:
        TypeError: ``rows`` read as text (``diverged`` not a bool).
    """
    check_typed(rows)
    lines = ["# Chapters 4 and 5 of the dissertation, regenerated", ""]
    if quick:
        lines += ["**Quick run** (`--quick`): short horizons, so the numbers are not the "
                  "dissertation's; the structure and the checks are.", ""]  # fmt: skip
    if "git_commit" in timings:  # the code that made the runs (reproduce()'s timings)
        reused = timings.get("reused_runs") or 0
        lines += [provenance_line(timings) + (f"  {reused} of the {timings['runs']} runs were "
                  "kept from an earlier call into the same folder (`rows/`, the same spec and "
                  "code)." if reused else ""), ""]  # fmt: skip
    lines += [
        "Generated by `python scripts/reproduce.py` from the runs in `results.csv` "
        f"({timings['runs']} runs; the grid of {timings['grid_runs']} took "
        f"{timings['grid_s']:.1f} s and all runs {timings['all_runs_s']:.1f} s of wall time on "
        f"{timings['workers']} worker(s)).  The classical controllers of the dissertation drive "
        "every robot; `thesis` is the dissertation's literal setup (raw demand, diverged runs "
        "finish, the quadrotor's altitude law as printed, I-35), `default` the well-posed one "
        "(docs/departures.md, D-07).  Ids such as I-19 "
        "are entries of docs/departures.md.  Metrics: maximum and mean over the samples "
        "(U-07); a run the env ends early (the default preset's termination) is scored "
        "over its whole horizon, its last tracking error held for the RMS, never the RMS of "
        "its short life; the ROV is scored every 0.05 s from 0.45 s on (D-01, D-10), and over its "
        "steady laps in its own section (U-31).  With the `default` preset the demand is first "
        "clipped to twice the attainable box (D-03), so "
        "its VCE is measured against the clipped demand and is much smaller than the thesis "
        "preset's, which feeds the controller's raw demand.",
        "",
        FAILED + "  " + VERDICTS,
        "",
        "## Summary",
        "",
        "How close each group of tables comes (rules: `allocenvs.agents.fidelity`).",
        "",
        fidelity_summary(rows),
        "",
        "## The dissertation's tables beside ours (thesis preset)",
        "",
        "Fidelity expected from the text: the Roomba quantitatively (a kinematic simulation of a "
        "hardware run, U-04); the ROV within a few times over its steady laps, not from 0.45 s, "
        "where no allocator can reach the tables (I-19, U-31: the section on the ROV's "
        "readings); the quadrotor qualitatively (I-33, I-35, U-15-U-19).",
        "",
    ]
    for number in TABLES:
        t = TABLES[number]
        if grid_run(rows, robot=t.robot, preset="thesis", trajectory=t.trajectory) is None:
            continue
        lines += [_table_section(rows, number), ""]
    from .rov_readings import readings_section  # the ROV's readings and lap floor (U-31)

    lines += readings_section(rows)
    lines += ["## The claims of chapters 4 and 5", ""]
    verdicts = check_claims(rows)
    table = [{"claim": v.text, "where": v.where, "result": v.shown, "evidence": v.evidence,
              "why not": v.reason} for v in verdicts]  # fmt: skip
    lines += [markdown_table(table, list(table[0])) if table else "(no runs)", ""]
    lines += ["## Chapter 5's open questions, answered with runs", "", *_open_questions(rows)]
    from .quad_readings import report_sections  # the quadrotor's readings of §4.4 (quad_*)

    lines += report_sections(rows)
    extra = [*arms_section(rows), *waypoints_section(rows), *roomba_gaps_section(rows)]
    if extra:
        lines += ["## Chapter 4's experiments beyond its tables", "", *extra]
    lines += ["## Every run of the grid", ""]
    for robot in dict.fromkeys(r["robot"] for r in rows):
        lines += [f"### {robot}", "", _all_allocators(rows, robot), ""]
        if (out / "figures" / f"{robot}_summary.png").exists():
            lines += [f"![{robot}](figures/{robot}_summary.png)", ""]
    figs = sorted(p.name for p in (out / "figures").glob("*.png")) if (out / "figures").exists() \
        else []  # fmt: skip
    if figs:
        lines += ["## Figures", "", "In `figures/`: " + ", ".join(f"`{f}`" for f in figs), ""]
    path = out / "report.md"
    atomic_write_text(path, "\n".join(lines))
    return path
