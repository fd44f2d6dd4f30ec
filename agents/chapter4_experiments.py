"""Chapter 4's experiments beyond its tables, and chapter 5's l-infinity question, from the runs.

Issue 18, sections 3 and 4: what the text reports that the tables do not show, run
and put in the report beside the tables.

* :func:`specs`: the runs (scenarios with the prefix ``roomba_``): the Roomba with
  the encoder dead reckoning (``pose="odometry"``, U-04) per allocator, and its l1
  LP solved by HiGHS' dual simplex and interior point (``lp_method``, U-14);
* :func:`arms_section`: the arms' force shares, internal force and joint torques
  per trajectory (Figs 4.32-4.33; the columns of :mod:`allocenvs.agents.run_measures`);
* :func:`waypoints_section`: the Roomba's waypoints reached per allocator;
* :func:`roomba_gaps_section`: the two Roomba gaps (DCA's VCE max, Simplex's DE
  mean) against the runs that test the explanations;
* :func:`linf_section`: the l-infinity question on the over-actuated robots (ROV,
  arms), with the oscillation measure ``u_tv_rate``;
* :func:`arm_figures`: the arms' forces over time and their growth with speed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import pairwise
from pathlib import Path
from typing import Any

from allocenvs.envs.reference import OMEGA_N

from .figures import _load  # a run's saved log
from .result_rows import Row, failed, find, grid_run
from .runs import RunSpec
from .tabular import as_float, markdown_table
from .thesis import TABLES

__all__ = [
    "LP_SCENARIOS",
    "ODOMETRY_SCENARIO",
    "arm_figures",
    "arms_section",
    "linf_section",
    "roomba_gaps_section",
    "specs",
    "waypoints_section",
]

ROOMBA = "DiffDrive-Alloc-v0"
ARMS = "CoopManipulators-Alloc-v0"
#: the Roomba with the dead-reckoned pose (U-04)
ODOMETRY_SCENARIO = "roomba_odometry"
#: the Roomba's l1 LP by another solver: scenario -> ``lp_method`` (U-14)
LP_SCENARIOS = {"roomba_lp_highs-ds": "highs-ds", "roomba_lp_highs-ipm": "highs-ipm"}
_DISSERTATION = ("dca", "simplex", "wls", "pdip")
#: the arms' columns compared between the presets
_ARM_COLUMNS = ("vce_mean", "share_1_mean", "share_1_cmd_mean", "fz_1_max", "fz_2_max",
                "internal_force_max", "internal_force_mean", "torque_max_1", "torque_max_2",
                "lift_1_mean", "lift_2_mean", "u_tv_rate")  # fmt: skip
#: the Roomba's tables (trajectory -> table number)
_ROOMBA_TABLES = {1: "4.4", 2: "4.5", 3: "4.6"}


def specs(robots: Sequence[str], duration: float | None) -> list[RunSpec]:
    """The module's runs for ``robots`` (``duration``: the quick horizon, or None)."""
    if ROOMBA not in robots:
        return []
    out = []
    for k in (1, 2, 3):
        for name in _DISSERTATION:
            out.append(RunSpec(ROOMBA, "thesis", name, k, scenario=ODOMETRY_SCENARIO,
                               duration=duration, env_kwargs={"pose": "odometry"}))  # fmt: skip
        for scenario, method in LP_SCENARIOS.items():
            out.append(RunSpec(ROOMBA, "thesis", "simplex", k, scenario=scenario,
                               duration=duration,
                               env_kwargs={"allocator_kwargs": {"lp_method": method}}))  # fmt: skip
    return out


def _f(v: Any, digits: int = 3) -> str:
    x = as_float(v)
    return "n/a" if math.isnan(x) else f"{x:.{digits}g}"


# ----------------------------------------------------------------------- arms
def _span(values: Sequence[float], digits: int) -> str:
    lo, hi = f"{min(values):.{digits}f}", f"{max(values):.{digits}f}"
    return lo if lo == hi else f"{lo}-{hi}"


def _same(a: Any, b: Any) -> bool:
    x, y = as_float(a), as_float(b)
    return x == y or (math.isnan(x) and math.isnan(y))


def arms_section(rows: Sequence[Row]) -> list[str]:
    """Figs 4.32-4.33 as a table: per trajectory, allocator and preset, the shares, the
    vertical forces, the internal force and the joint torques (from 1 s on, run_measures)."""
    arms = [r for r in rows if r["robot"] == "CoopManipulators"
            and r["scenario"] in ("grid", "linf")]  # fmt: skip
    if not arms:
        return []
    shown = sorted((r for r in arms if r["preset"] == "thesis"),
                   key=lambda r: (str(r["trajectory"]), r["allocator"]))  # fmt: skip
    table = [{"traj": r["trajectory"], "preset": r["preset"], "allocator": r["allocator"],
              "share cmd": _f(r["share_1_cmd_mean"]), "share measured": _f(r["share_1_mean"]),
              "f1z max": _f(r["fz_1_max"]), "f2z max": _f(r["fz_2_max"]),
              "abs hIx max": _f(r["internal_force_max"]), "hIx mean": _f(r["internal_force_mean"]),
              "tau1 max": _f(r["torque_max_1"]), "tau2 max": _f(r["torque_max_2"]),
              "lift 1/2 (cm)": f"{as_float(r['lift_1_mean']) * 100:.2f} / "
                               f"{as_float(r['lift_2_mean']) * 100:.2f}",
              "u TV (1/s)": _f(r["u_tv_rate"]), "ends": r["termination"] or "end"}
             for r in shown]  # fmt: skip
    if not table:
        return []
    out = ["### The arms' forces, internal force and joint torques (Figs 4.32-4.33)", "",
           "Thesis preset (the default preset's runs follow).  From 1 s on (the start "
           "transient of I-47 set aside, as Fig. 4.33 does): UR5_1's "
           "share of the vertical force `f_1,z / (f_1,z + f_2,z)`, commanded (`u`) and "
           "measured at the grasps; each end effector's largest vertical force on the box "
           "(N); the internal force `h_I,x` (eq. 3.94, N; positive squeezes); each arm's "
           "largest joint torque (N m); the mean impedance lift of each end effector "
           "(`lift_*_mean`, the claims' Fig. 4.31 measure); the command's total variation "
           "per second (agents/run_measures.py).", "",
           markdown_table(table, list(table[0])), ""]  # fmt: skip
    sla = {str(r["trajectory"]): r for r in arms
           if r["allocator"] == "sla" and r["preset"] == "thesis"}  # fmt: skip
    if sla:
        trajs = sorted(sla)
        peaks = ", ".join(f"t{k} {_f(sla[k]['fz_1_max'])} / {_f(sla[k]['torque_max_1'])} / "
                          f"{_f(sla[k]['internal_force_max'])}" for k in trajs)  # fmt: skip
        lifts = ", ".join(f"t{k} {as_float(sla[k]['lift_1_mean']) * 100:.2f} cm" for k in trajs)
        pairs = [(r, d) for r in arms if r["preset"] == "thesis" and r["scenario"] == "grid"
                 and (d := grid_run(rows, robot="CoopManipulators", preset="default",
                                    allocator=r["allocator"],
                                    trajectory=r["trajectory"]))]  # fmt: skip
        same = [r for r, d in pairs if all(_same(r[c], d[c]) for c in _ARM_COLUMNS)]
        grows = {label: all(as_float(sla[x][key]) < as_float(sla[y][key])
                            for x, y in pairwise(trajs))
                 for key, label in (("fz_1_max", "f_1,z max"), ("torque_max_1", "UR5_1's torque"),
                                    ("internal_force_max", "|h_I,x| max"))}  # fmt: skip
        up = [k for k, v in grows.items() if v]
        flat = [k for k, v in grows.items() if not v]
        cmd = [as_float(sla[k]["share_1_cmd_mean"]) for k in trajs]
        got = [as_float(sla[k]["share_1_mean"]) for k in trajs]
        ratios = [as_float(sla[k]["lift_1_mean"]) / as_float(sla[k]["lift_2_mean"]) for k in trajs]
        out += [f"With SLA (thesis preset), from trajectory 1 to 3 (f_1,z max / UR5_1's largest "
                f"torque / largest |h_I,x|: {peaks}): "
                f"{', '.join(up) or 'none of them'} grow with the speed at every step (§4.5: "
                f"they grow){'; not ' + ', '.join(flat) if flat else ''}.  The mean lift "
                f"({lifts}) cannot "
                "follow the speed: it is `K_d^-1` times the mean commanded force, and over "
                "whole periods of the harmonic reference the box's mean vertical acceleration is "
                "nearly zero, so the mean force is the weight's share whatever the speed.  The "
                "default preset's runs equal the thesis preset's in every column of the table (and "
                f"the VCE) on {len(same)} of {len(pairs)} allocator x trajectory pairs: the "
                "thesis preset drops the joint torque limits and the demand bounds, so where "
                f"they are equal neither binds.  UR5_1's commanded share is "
                f"{_span(cmd, 3)}, its measured share at the grasps {_span(got, 2)} "
                "(U-32).  The lift ratio UR5_1 / UR5_2 is "
                f"{_span(ratios, 3)}, the commanded ratio "
                f"{_span([c / (1 - c) for c in cmd], 3)}: the claim that the larger share "
                "deviates more (Fig. 4.31) holds by construction of the impedance, whatever the "
                "grasps carry.", ""]  # fmt: skip
    return out


# -------------------------------------------------------------------- Roomba
def _reached(r: Row) -> str:
    return f"{as_float(r['waypoints_reached']):.0f} / {as_float(r['waypoints_total']):.0f}"


def waypoints_section(rows: Sequence[Row]) -> list[str]:
    """The Roomba's waypoints reached per allocator and trajectory (thesis preset)."""
    grid = [r for r in rows if r["robot"] == "DiffDrive" and r["scenario"] == "grid"
            and r["preset"] == "thesis"]  # fmt: skip
    if not grid:
        return []
    trajs = sorted({str(r["trajectory"]) for r in grid})
    table = []
    for a in dict.fromkeys(r["allocator"] for r in grid):
        row: Row = {"allocator": a}
        for k in trajs:
            r = grid_run(grid, allocator=a, trajectory=k)
            row[f"t{k}"] = _reached(r) if r else "not run"
        table.append(row)
    return ["### The Roomba's waypoints reached (§4.2)", "",
            "Waypoints passed within epsilon = 0.1 m in the 50 s run, of the list's (U-02, U-30), "
            "thesis preset.  The text: Simplex visits every waypoint but the last (\"due to "
            "time restriction\").", "", markdown_table(table, list(table[0])), ""]  # fmt: skip


def roomba_gaps_section(rows: Sequence[Row]) -> list[str]:
    """DCA's VCE max and Simplex's DE mean on the Roomba: thesis, grid, and the runs that test
    the explanations (dead reckoning; another LP solver)."""
    odo = find(rows, robot="DiffDrive", scenario=ODOMETRY_SCENARIO)
    lp = [r for r in rows if r["robot"] == "DiffDrive" and r["scenario"] in LP_SCENARIOS]
    if not odo and not lp:
        return []
    table = []
    for k, number in _ROOMBA_TABLES.items():
        thesis = TABLES[number].rows
        row: Row = {"traj": k, "DCA VCE max thesis": thesis["DCA"][0],
                    "Simplex DE mean thesis": thesis["Simplex"][3]}  # fmt: skip
        g_dca = grid_run(rows, robot="DiffDrive", preset="thesis", allocator="dca", trajectory=k)
        g_sx = grid_run(rows, robot="DiffDrive", preset="thesis", allocator="simplex",
                        trajectory=k)  # fmt: skip
        o_dca = grid_run(odo, allocator="dca", trajectory=k, scenario=ODOMETRY_SCENARIO)
        o_sx = grid_run(odo, allocator="simplex", trajectory=k, scenario=ODOMETRY_SCENARIO)
        row["DCA VCE max (true pose)"] = _f(g_dca["vce_max"] if g_dca else math.nan)
        row["DCA VCE max (odometry)"] = _f(o_dca["vce_max"] if o_dca else math.nan)
        row["Simplex DE mean (ours)"] = _f(g_sx["de_mean"] if g_sx else math.nan)
        row["Simplex DE mean (odometry)"] = _f(o_sx["de_mean"] if o_sx else math.nan)
        for scenario, method in LP_SCENARIOS.items():
            r = grid_run(lp, trajectory=k, scenario=scenario)
            row[f"Simplex DE mean ({method})"] = _f(r["de_mean"] if r else math.nan)
        table.append(row)
    odo_rows = [{"allocator": r["allocator"], "traj": r["trajectory"],
                 "VCE max": _f(r["vce_max"]), "VCE mean": _f(r["vce_mean"]),
                 "DE mean": _f(r["de_mean"]),
                 "waypoints": _reached(r)} for r in odo]  # fmt: skip
    out = ["### The Roomba's two gaps, run (U-04, U-14)", "",
           "DCA's VCE max and Simplex's DE mean: the thesis' (Tables 4.4-4.6), ours with the "
           "true pose observed (the grid), with the encoder dead reckoning observed "
           f"(`pose=\"odometry\"`, scenario `{ODOMETRY_SCENARIO}`), and Simplex's l1 LP solved by "
           "HiGHS' dual simplex and interior point instead of our bounded simplex "
           f"(`lp_method`, scenarios {', '.join(f'`{s}`' for s in LP_SCENARIOS)}).", "",
           markdown_table(table, list(table[0])), ""]  # fmt: skip
    if odo_rows:
        out += [
            "Every dissertation allocator with the dead-reckoned pose:",
            "",
            markdown_table(odo_rows, list(odo_rows[0])),
            "",
        ]
    gaps = _gap_summary(rows, odo, lp)
    if gaps:
        out += [gaps, ""]
    return out


def _gap_summary(rows: Sequence[Row], odo: Sequence[Row], lp: Sequence[Row]) -> str:
    """The two gaps in words, from the numbers: how much of each the runs close."""
    parts = []
    gap_vce, d_vce = [], []
    for o in odo:
        g = grid_run(rows, robot="DiffDrive", preset="thesis", allocator="dca",
                     trajectory=o["trajectory"])  # fmt: skip
        k = int(o["trajectory"])
        if o["allocator"] == "dca" and g is not None and k in _ROOMBA_TABLES:
            thesis = TABLES[_ROOMBA_TABLES[k]].rows["DCA"][0]
            gap_vce.append(thesis - as_float(g["vce_max"]))
            d_vce.append(as_float(o["vce_max"]) - as_float(g["vce_max"]))
    if d_vce:
        share = max(abs(d) / abs(gap) for d, gap in zip(d_vce, gap_vce, strict=True))
        parts.append(f"Dead reckoning moves DCA's VCE max by at most {max(map(abs, d_vce)):.3g}, "
                     f"{share:.2%} of the gap to the thesis at most: this model adds whole "
                     "encoder counts (0.44 mm) and the chord of each arc to an ideal plant, and "
                     "no slip, encoder noise or wheel-speed lag.")  # fmt: skip
    gap_de, d_de = [], []
    for r in lp:
        g = grid_run(rows, robot="DiffDrive", preset="thesis", allocator="simplex",
                     trajectory=r["trajectory"])  # fmt: skip
        k = int(r["trajectory"])
        if g is not None and k in _ROOMBA_TABLES:
            gap_de.append(TABLES[_ROOMBA_TABLES[k]].rows["Simplex"][3] - as_float(g["de_mean"]))
            d_de.append(as_float(r["de_mean"]) - as_float(g["de_mean"]))
    if d_de:
        parts.append(f"HiGHS' dual simplex and interior point move Simplex's DE mean by at most "
                     f"{max(map(abs, d_de)):.2g} (the gap to the thesis: "
                     f"{min(gap_de):.2g} to {max(gap_de):.2g}).  With a square, invertible B and "
                     "Wv = 1 the l1 optimum is one point for every demand but a set of measure "
                     "zero (a vertex of the l1 diamond on an edge of the attainable "
                     "parallelogram, whose slopes differ from the diamond's), so a solver's "
                     "tie-break has nothing to choose.")  # fmt: skip
    return "  ".join(parts)


# --------------------------------------------------------------- l-infinity
def linf_section(rows: Sequence[Row]) -> list[str]:
    """Chapter 5's l-infinity question on the over-actuated robots, with the oscillation
    measure, and the square-B robots where l-infinity is the l1 LP."""
    lin = sorted((r for r in rows if r["allocator"] == "linf"
                  and r["scenario"] in ("grid", "linf")),
                 key=lambda r: (r["robot"], r["preset"] != "thesis",
                                str(r["trajectory"])))  # fmt: skip
    if not lin:
        return []
    peers = {"ROV": ("simplex",), "CoopManipulators": ("sla", "wls")}
    table = []
    for r in lin:
        robot, k, preset = r["robot"], r["trajectory"], r["preset"]
        if robot not in peers:
            continue
        for a in ("linf", *peers[robot]):
            p = r if a == "linf" else grid_run(rows, robot=robot, preset=preset, allocator=a,
                                               trajectory=k)  # fmt: skip
            if p is None:
                continue
            table.append({"robot": robot, "preset": preset, "traj": k, "allocator": a,
                          "VCE max": _f(p["vce_max"]), "VCE mean": _f(p["vce_mean"]),
                          "effort mean": _f(p["effort_mean"]), "effort max": _f(p["effort_max"]),
                          "u TV (1/s)": _f(p["u_tv_rate"]),
                          "u TV late (1/s)": _f(p["u_tv_rate_late"]),
                          "RMS error (m)": _f(p["tracking_rmse"]),
                          "fails": "yes" if failed(p) else "no"})  # fmt: skip
    out = ["### l-infinity allocation (§5.1): does it stop the l1 LP's vertex oscillation?", "",
           "The question is about Simplex's oscillation between vertices, which only a B with "
           "more columns than rows allows.  On the Roomba and the quadrotor B is square and "
           "invertible: the l1 optimum is one point, so `linf` returns Simplex's command "
           "exactly (docs/allocation.md) and their equal VCE there is structural.  On the ROV "
           "(4 thrusters, 3 axes) and the arms (12 wrench components, 6 axes) it can differ.  "
           "`u TV` is the command's total variation per second, each actuator in units of "
           "its reach (every control step, agents/run_measures.py), over the scored window; "
           "`u TV late` the same over its second half (the start-up transient left out); "
           "effort per step is the largest |u_j| over its reach.", ""]  # fmt: skip
    if table:
        out += [markdown_table(table, list(table[0])), ""]
    square = [(r, s) for r in lin if r["robot"] in ("DiffDrive", "Quadrotor")
              and (s := grid_run(rows, robot=r["robot"], preset=r["preset"], allocator="simplex",
                                 trajectory=r["trajectory"])) is not None]  # fmt: skip
    same = [r for r, s in square if abs(as_float(r["vce_mean"]) - as_float(s["vce_mean"]))
            <= 1e-9 * (1 + abs(as_float(s["vce_mean"])))]  # fmt: skip
    if square:
        out += [f"On the square-B robots `linf` and `simplex` give the same VCE mean on "
                f"{len(same)} of {len(square)} runs (structural, above).", ""]  # fmt: skip
    verdict = []
    for robot, preset in dict.fromkeys((t["robot"], t["preset"]) for t in table):
        mine = {str(t["traj"]): t for t in table if t["robot"] == robot
                and t["preset"] == preset and t["allocator"] == "linf"}  # fmt: skip
        for a in peers[robot]:
            theirs = {str(t["traj"]): t for t in table if t["robot"] == robot
                      and t["preset"] == preset and t["allocator"] == a}  # fmt: skip
            ks = sorted(set(mine) & set(theirs))
            if not ks:
                continue
            for col, when in (
                ("u TV (1/s)", "over the window"),
                ("u TV late (1/s)", "over its second half"),
            ):
                calmer = [k for k in ks if as_float(mine[k][col]) < as_float(theirs[k][col])]
                pairs = ", ".join(f"t{k} {mine[k][col]} vs {theirs[k][col]}" for k in ks)
                verdict.append(f"{robot} ({preset} preset), {when}: `linf` oscillates less "
                               f"than `{a}` on {len(calmer)} of {len(ks)} trajectories "
                               f"(u TV {pairs})")  # fmt: skip
    if verdict:
        out += ["; ".join(verdict) + ".", ""]
    return out


# -------------------------------------------------------------------- figures
def arm_figures(out: Path, rows: Sequence[Row]) -> list[str]:
    """``CoopManipulators_forces.png`` (Figs 4.32-4.33: SLA, thesis preset, per trajectory: each
    arm's vertical force measured and commanded, ``h_I,x``, each arm's largest joint torque)
    and ``CoopManipulators_growth.png`` (the peaks against the trajectory's speed, per
    allocator); the names of those drawn."""
    arms = [r for r in rows if r["robot"] == "CoopManipulators" and r["scenario"] == "grid"
            and r["preset"] == "thesis"]  # fmt: skip
    if not arms:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    names = []
    trajs = sorted({int(r["trajectory"]) for r in arms})
    logs = {k: _load(out, f"CoopManipulators_thesis_sla_t{k}_grid") for k in trajs}
    if any(lg is not None and "arm_t" in lg for lg in logs.values()):
        fig, axes = plt.subplots(3, len(trajs), figsize=(4 * len(trajs), 7), dpi=80,
                                 squeeze=False, sharex=True)  # fmt: skip
        for col, k in enumerate(trajs):
            lg = logs[k]
            if lg is None or "arm_t" not in lg:
                continue
            t = lg["arm_t"]
            ax = axes[0, col]
            for i, c in ((0, "b"), (1, "r")):
                ax.plot(t, lg["arm_fz"][:, i], c + "-", lw=0.8, label=f"UR5_{i + 1} measured")
                ax.plot(t, lg["arm_fz_cmd"][:, i], c + ":", lw=0.8, label=f"UR5_{i + 1} commanded")
            ax.set_title(f"trajectory {k}", fontsize=8)
            axes[1, col].plot(t, lg["arm_internal"], "k-", lw=0.8)
            for i, c in ((0, "b"), (1, "r")):
                axes[2, col].plot(t, lg["arm_torque_max"][:, i], c + "-", lw=0.8,
                                  label=f"UR5_{i + 1}")  # fmt: skip
            axes[2, col].set_xlabel("t (s)", fontsize=7)
        axes[0, 0].set_ylabel("f_z on the box (N)", fontsize=7)
        axes[1, 0].set_ylabel("h_I,x (N)", fontsize=7)
        axes[2, 0].set_ylabel("max |tau_j| (N m)", fontsize=7)
        axes[0, 0].legend(fontsize=6)
        axes[2, 0].legend(fontsize=6)
        for ax in axes.flat:
            ax.tick_params(labelsize=6)
            ax.grid(True, alpha=0.3)
        fig.suptitle("Two UR5 arms, SLA (thesis preset): forces, internal force, joint torques",
                     fontsize=9)  # fmt: skip
        fig.tight_layout()
        fig.savefig(fig_dir / "CoopManipulators_forces.png")
        plt.close(fig)
        names.append("CoopManipulators_forces.png")
    keys = (("fz_1_max", "f_1,z max (N)"), ("internal_force_max", "max |h_I,x| (N)"),
            ("torque_max_1", "UR5_1 max |tau| (N m)"))  # fmt: skip
    fig, axes = plt.subplots(1, len(keys), figsize=(11, 3.2), dpi=80)
    for ax, (key, label) in zip(axes, keys, strict=True):
        for a in dict.fromkeys(r["allocator"] for r in arms):
            pts = sorted((OMEGA_N[int(r["trajectory"])], as_float(r[key])) for r in arms
                         if r["allocator"] == a)  # fmt: skip
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", ms=3, lw=0.8, label=a)
        ax.set_xlabel("omega_n (rad/s)", fontsize=7)
        ax.set_ylabel(label, fontsize=7)
        ax.tick_params(labelsize=6)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=6)
    fig.suptitle("Two UR5 arms (thesis preset, from 1 s): peaks against the trajectory's speed",
                 fontsize=9)  # fmt: skip
    fig.tight_layout()
    fig.savefig(fig_dir / "CoopManipulators_growth.png")
    plt.close(fig)
    names.append("CoopManipulators_growth.png")
    return names
