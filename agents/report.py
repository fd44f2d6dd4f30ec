"""``report.md``: the dissertation's tables beside ours, its claims checked, chapter 5 answered.

Everything here is computed from the runs' rows (``results.csv``); the
dissertation's numbers come from :mod:`agents.thesis`.  A claim is marked
*reproduced* when the rows satisfy the test written next to it, else *not
reproduced*, with the reason (an id of ``docs/departures.md``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .tabular import markdown_table
from .thesis import ALGORITHMS, TABLES

__all__ = ["Claim", "check_claims", "write_report"]

Row = dict[str, Any]

#: a run "fails to track" when lost (the env's criterion) or when its RMS tracking error
#: exceeds this, in m: the size of the task itself (the ROV circle's radius is 2.1-2.8 m,
#: the quadrotor's path is 2 m wide, the Roomba's waypoints are 0.5-1 m apart)
FAIL_RMSE = {"DiffDrive": 1.0, "ROV": 2.0, "Quadrotor": 1.0, "CoopManipulators": 0.2}

_NAME = {v: k for k, v in ALGORITHMS.items()}


def typed(rows: Sequence[Row]) -> list[Row]:
    """Rows with numbers as floats and booleans as bools (``results.csv`` read back)."""
    out = []
    for r in rows:
        t: Row = {}
        for k, v in r.items():
            if isinstance(v, str):
                if v in ("True", "False"):
                    v = v == "True"
                elif k not in ("trajectory", "robot", "preset", "allocator", "scenario"):
                    try:
                        v = float(v)
                    except ValueError:
                        pass
            t[k] = v
        out.append(t)
    return out


def _num(x: Any) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def _true(x: Any) -> bool:
    return x is True or str(x).lower() in ("true", "yes", "1")


def _find(rows: Sequence[Row], **want: Any) -> list[Row]:
    out = []
    for r in rows:
        if all(str(r.get(k)) == str(v) for k, v in want.items()):
            out.append(r)
    return out


def _one(rows: Sequence[Row], **want: Any) -> Row | None:
    found = _find(rows, scenario="grid", **want) if "scenario" not in want else _find(rows, **want)
    return found[0] if found else None


def failed(r: Row) -> bool:
    """Lost, or not tracking (module constant :data:`FAIL_RMSE`)."""
    rmse = _num(r["tracking_rmse"])
    return _true(r["diverged"]) or not (rmse <= FAIL_RMSE[str(r["robot"])])


# --------------------------------------------------------------------- tables
def _table_section(rows: Sequence[Row], number: str) -> str:
    t = TABLES[number]
    lines = [f"### Table {number}: {t.robot}, trajectory {t.trajectory}", ""]
    out = []
    for alg, thesis in t.rows.items():
        r = _one(rows, robot=t.robot, preset="thesis", allocator=ALGORITHMS[alg],
                 trajectory=t.trajectory)  # fmt: skip
        cells: Row = {"alg": f"{alg} (`{ALGORITHMS[alg]}`)"}
        for (key, label), value in zip(
            (("vce_max", "VCE max"), ("vce_mean", "VCE avg"), ("de_max", "DE max"),
             ("de_mean", "DE avg")), thesis, strict=True,
        ):  # fmt: skip
            ours = _num(r[key]) if r else math.nan
            cells[label] = value
            cells[label + " ours"] = ours
            cells[label + " diff"] = ours - value
        cells["diverged"] = ("yes" if _true(r["diverged"]) else "no") if r else "not run"
        out.append(cells)
    cols = {"alg": "algorithm"}
    for label in ("VCE max", "VCE avg", "DE max", "DE avg"):
        cols.update({label: f"{label} (thesis)", label + " ours": "ours", label + " diff": "diff"})
    cols["diverged"] = "diverged (ours)"
    lines.append(markdown_table(out, cols))
    return "\n".join(lines)


def _all_allocators(rows: Sequence[Row], robot: str) -> str:
    grid = [r for r in rows if r["robot"] == robot and r["scenario"] == "grid"]
    cols = {"preset": "preset", "allocator": "allocator", "trajectory": "traj",
            "vce_max": "VCE max", "vce_mean": "VCE mean", "de_max": "DE max", "de_mean": "DE mean",
            "tracking_rmse": "RMS error (m)", "saturation_rate": "saturated",
            "diverged": "diverged", "wall_s": "wall (s)"}  # fmt: skip
    fmt: dict[str, Callable[[Any], str]] = {"saturation_rate": lambda v: f"{_num(v):.0%}"}
    return markdown_table(grid, cols, fmt)


# --------------------------------------------------------------------- claims
@dataclass
class Claim:
    """One qualitative statement of chapters 4-5, its test on our rows, and our reading."""

    text: str
    where: str
    result: str  # "reproduced", "partly reproduced", "not reproduced"
    evidence: str
    reason: str = ""


def _rows(rows: Sequence[Row], **want: Any) -> list[Row]:
    return _find(rows, scenario="grid", **want)


def _verdict(oks: Sequence[bool]) -> str:
    if oks and all(oks):
        return "reproduced"
    return "partly reproduced" if any(oks) else "not reproduced"


def _runs(rs: Sequence[Row]) -> str:
    return ", ".join(f"{r['robot']} {r['allocator']} t{r['trajectory']}" for r in rs) or "none"


def check_claims(rows: Sequence[Row]) -> list[Claim]:
    """Each claim of chapters 4 and 5, tested on the thesis-preset rows."""
    claims: list[Claim] = []
    trajs = sorted({int(r["trajectory"]) for r in rows if r["scenario"] == "grid"})

    def get(robot: str, allocator: str, k: int) -> Row | None:
        return _one(rows, robot=robot, preset="thesis", allocator=allocator, trajectory=k)

    def present(robot: str, *allocators: str) -> bool:
        return all(get(robot, a, k) for a in allocators for k in trajs)

    # 1. DCA: DE = 0 and the largest VCE on the Roomba
    if present("DiffDrive", "dca", "simplex", "wls", "pdip"):
        oks, ev = [], []
        for k in trajs:
            d = get("DiffDrive", "dca", k)
            assert d is not None
            top = max(_num(r["vce_max"]) for a in ("simplex", "wls", "pdip")
                      if (r := get("DiffDrive", a, k)))  # fmt: skip
            oks.append(_num(d["de_max"]) < 1e-9 and _num(d["vce_max"]) > top)
            ev.append(f"t{k}: DCA DE max {_num(d['de_max']):.0e}, VCE max "
                      f"{_num(d['vce_max']):.2f} vs at most {top:.2f}")  # fmt: skip
        claims.append(Claim(
            "DCA keeps DE = 0 but has the largest VCE on the Roomba", "§4.2, Tables 4.4-4.6",
            _verdict(oks), "; ".join(ev),
            "" if all(oks) else "the thesis' DCA maxima are a hardware transient (U-04)",
        ))  # fmt: skip

    # 2. Simplex has the largest DE (Roomba and ROV tables)
    for robot, where in (("DiffDrive", "Tables 4.4-4.6"), ("ROV", "Tables 4.10-4.12")):
        if not present(robot, "simplex", "wls", "pdip"):
            continue
        oks, ev, lost = [], [], []
        for k in trajs:
            sx = get(robot, "simplex", k)
            assert sx is not None
            qp = {a: _num(r["de_mean"]) for a in ("wls", "pdip") if (r := get(robot, a, k))}
            rival = max(qp, key=lambda a: qp[a])
            top = qp[rival]
            ok = _num(sx["de_mean"]) > top
            oks.append(ok)
            ev.append(f"t{k}: Simplex DE mean {_num(sx['de_mean']):.2f}, "
                      f"{rival} {top:.2f}")  # fmt: skip
            if not ok:
                lost.append(f"t{k} ({rival})")
        reason = ""
        if not all(oks):
            reason = (
                f"larger DE for {', '.join(lost)}: with every thruster saturated PDIP "
                "(no weights, I-22) trades the direction for magnitude; the ROV's numbers "
                "are not the thesis' in magnitude (I-19) and its loop runs at 1 ms (D-01)"
            )
        claims.append(Claim(f"Simplex has the largest direction error ({robot})", where,
                            _verdict(oks), "; ".join(ev), reason))  # fmt: skip

    # 3. Unmanaged saturation diverges on the quadrotor (all three trajectories)
    if present("Quadrotor", "none"):
        res = [get("Quadrotor", "none", k) for k in trajs]
        oks = [failed(r) for r in res if r]
        claims.append(Claim(
            "Unmanaged saturation (no allocation) diverges on the quadrotor", "§4.4",
            _verdict(oks), ", ".join(f"t{k}: {'fails' if f else 'tracks'}"
                                     for k, f in zip(trajs, oks, strict=True)),
            "" if all(oks) else "trajectory 1 saturates only briefly at the start, and the "
            "tilt-compensated altitude law (I-35) holds the height through it (U-15, D-05)",
        ))  # fmt: skip

    # 4. WLS and PDIP fail on the quadrotor in raw units; they fly when well posed
    for a in ("wls", "pdip"):
        if not present("Quadrotor", a):
            continue
        thesis = [r for k in trajs if (r := get("Quadrotor", a, k))]
        oks = [failed(r) for r in thesis]
        default = [r for k in trajs if (r := _one(rows, robot="Quadrotor", preset="default",
                                                  allocator=a, trajectory=k))]  # fmt: skip
        flies = sum(not failed(r) for r in default)
        claims.append(Claim(
            f"{_NAME.get(a, a)} fails on the quadrotor", "§4.4", _verdict(oks),
            f"thesis preset (raw Omega^2): {sum(oks)}/{len(oks)} runs fail; default preset "
            f"(Wu = 1/u_max, I-33): {flies}/{len(default)} track",
            "" if all(oks) else "I-33"))  # fmt: skip

    # 5. DCA fails on the ROV's third circle and the quadrotor's third trajectory, not before
    for robot, where in (("ROV", "§4.3, Table 4.12"), ("Quadrotor", "§4.4, Table 4.17")):
        if 3 not in trajs or not present(robot, "dca"):
            continue
        dca = {k: r for k in trajs if (r := get(robot, "dca", k))}
        outcome = {k: failed(r) for k, r in dca.items()}
        oks = [outcome[3]] + [not outcome[k] for k in trajs if k != 3]
        reason = ""
        if not outcome[3]:
            reason = "it keeps flying: the tilt-compensated altitude law holds it (I-35, D-05)"
        elif not all(oks):
            early = [f"t{k}" for k in trajs if k != 3 and outcome[k]]
            reason = (
                f"it fails earlier too ({', '.join(early)}): keeping the direction, the DCA "
                "scales the whole PD demand down while the start is out of reach, so it "
                "lags the circle (D-01)"
            )
        claims.append(Claim(
            f"DCA fails on the {robot}'s third trajectory (and tracks the first two)", where,
            _verdict(oks), ", ".join(f"t{k}: RMS {_num(dca[k]['tracking_rmse']):.3g} m"
                                     f"{' (fails)' if f else ''}" for k, f in outcome.items()),
            reason))  # fmt: skip

    # 6. Only simplex keeps every robot stable
    vehicles = [v for v in ("DiffDrive", "ROV", "Quadrotor") if present(v, "simplex")]
    if vehicles:
        algs = ("dca", "simplex", "wls", "pdip")
        fails = {a: [r for v in vehicles for r in _rows(rows, robot=v, preset="thesis",
                                                         allocator=a) if failed(r)]
                 for a in algs}  # fmt: skip
        oks = [not fails["simplex"]] + [bool(fails[a]) for a in algs if a != "simplex"]
        claims.append(Claim(
            "Only Simplex keeps every robot stable", "§4.6", _verdict(oks),
            "; ".join(f"{a} fails on {_runs(fails[a])}" for a in algs),
            "" if all(oks) else "on the ROV at 1 ms (D-01) the l1 LP saturates every thruster "
            "whenever the demand is out of reach and loses the faster circles, where PDIP "
            "(interior answers) keeps tracking; a run fails when lost or when its RMS error "
            "exceeds the task's size (FAIL_RMSE in agents/report.py)"))  # fmt: skip

    # 7. The arm with the larger share deviates more
    arms = _rows(rows, robot="CoopManipulators", preset="thesis", allocator="sla")
    if arms:
        oks = [_num(r["lift_1_mean"]) > _num(r["lift_2_mean"]) for r in arms]
        claims.append(Claim(
            "The arm with the larger share (UR5_1, 60 %) deviates more", "§4.5, Fig. 4.31",
            _verdict(oks),
            "; ".join(f"t{r['trajectory']}: lift {_num(r['lift_1_mean']) * 100:.1f} cm vs "
                      f"{_num(r['lift_2_mean']) * 100:.1f} cm" for r in arms)))  # fmt: skip
    return claims


# ------------------------------------------------------------ open questions
def _open_questions(rows: Sequence[Row]) -> list[str]:
    out: list[str] = []
    cols_fault = {"robot": "robot", "allocator": "allocator", "scenario": "allocator told?",
                  "vce_mean": "VCE mean after", "tracking_rmse": "RMS error after (m)",
                  "de_mean": "DE mean after", "diverged": "diverged"}  # fmt: skip

    # l-infinity
    lin = [r for r in rows if r["allocator"] == "linf" and r["preset"] == "thesis"
           and r["scenario"] in ("grid", "linf")]  # fmt: skip
    if lin:
        out += ["### l-infinity allocation on the four robots (§5.1)", "",
                "Actuator effort per sample = the largest |u_j| over its range max(|u_min|, "
                "|u_max|); its mean over the run (`effort_mean`) and the VCE mean, thesis "
                "preset, against the l1 LP and the QP/SLA on the same tasks.", ""]  # fmt: skip
        table = []
        for r in lin:
            robot, k = r["robot"], r["trajectory"]
            row: Row = {"robot": robot, "trajectory": k, "linf effort": _num(r["effort_mean"]),
                        "linf VCE mean": _num(r["vce_mean"])}  # fmt: skip
            for a in ("simplex", "wls", "sla"):
                p = _one(rows, robot=robot, preset="thesis", allocator=a, trajectory=k)
                if p is not None:
                    row[f"{a} effort"] = _num(p["effort_mean"])
                    row[f"{a} VCE mean"] = _num(p["vce_mean"])
            table.append(row)
        keys = list(dict.fromkeys(k for t in table for k in t))
        out += [markdown_table(table, keys), ""]
        peers = [t for t in table if "simplex effort" in t]
        lower = [t for t in peers if t["linf effort"] < t["simplex effort"] - 1e-9]
        same_vce = [t for t in peers if abs(t["linf VCE mean"] - t["simplex VCE mean"])
                    <= 1e-6 * (1 + abs(t["simplex VCE mean"]))]  # fmt: skip
        out += [f"l-infinity's mean effort is below the l1 LP's on {len(lower)} of {len(peers)} "
                f"runs, with the same VCE mean on {len(same_vce)} of them: among the l1-optimal "
                "commands it takes the one with the smallest peak, so where the demand is "
                "attainable it spreads the load at no cost in error; in closed loop the two "
                "can part ways (another command, another trajectory).", ""]  # fmt: skip

    # faults
    for robot, what in (("ROV", "thruster 1 dead from t = 20 s, chi_d1 (thesis preset)"),
                        ("Quadrotor", "rotor 1 at 50 % effectiveness from t = 2 s, trajectory 1 "
                                      "(default preset)")):  # fmt: skip
        f = [r for r in rows if r["robot"] == robot and str(r["scenario"]).startswith("fault")]
        if not f:
            continue
        shown = [{**r, "scenario": "yes" if r["scenario"] == "fault_known" else "no"} for r in f]
        out += [f"### Actuator fault on the {robot}: {what}", "",
                "Scores from the fault's time on (D-09).", "",
                markdown_table(shown, cols_fault), ""]  # fmt: skip
        gains = []
        for r in f:
            if r["scenario"] != "fault_known":
                continue
            u = _one(rows, robot=robot, allocator=r["allocator"], scenario="fault_unknown")
            if u is not None:
                gains.append((r["allocator"], _num(u["vce_mean"]), _num(r["vce_mean"])))
        if gains:
            better = [a for a, unk, kn in gains if kn < unk]
            out += [f"Telling the allocator lowers the VCE for {len(better)} of {len(gains)} "
                    f"methods ({', '.join(better) or 'none'}).", ""]  # fmt: skip

    # WLS / PDIP on the quadrotor: default vs thesis
    q = [r for r in rows if r["robot"] == "Quadrotor" and r["scenario"] == "grid"
         and r["allocator"] in ("wls", "pdip")]  # fmt: skip
    if q:
        out += ["### Do well-posed weights let WLS and PDIP fly the quadrotor? (§4.4, I-33)", "",
                markdown_table(q, {"preset": "preset", "allocator": "allocator",
                                   "trajectory": "traj", "vce_max": "VCE max",
                                   "vce_mean": "VCE mean", "tracking_rmse": "RMS error (m)",
                                   "diverged": "diverged"}), ""]  # fmt: skip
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
            base = _one(rows, robot=r["robot"], preset="thesis", allocator=r["allocator"],
                        trajectory=r["trajectory"])  # fmt: skip
            table.append({"robot": r["robot"], "allocator": r["allocator"],
                          "gains": r["scenario"].replace("gains_", ""),
                          "VCE mean": _num(r["vce_mean"]),
                          "VCE mean x1": _num(base["vce_mean"]) if base else math.nan,
                          "DE mean": _num(r["de_mean"]),
                          "DE mean x1": _num(base["de_mean"]) if base else math.nan,
                          "RMS error": _num(r["tracking_rmse"]),
                          "RMS x1": _num(base["tracking_rmse"]) if base else math.nan})  # fmt: skip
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
def write_report(out: Path, rows: Sequence[Row], timings: dict[str, Any], quick: bool) -> Path:
    """Write ``out/report.md``; return its path."""
    rows = typed(rows)
    lines = ["# Chapters 4 and 5 of the dissertation, regenerated", ""]
    if quick:
        lines += ["**Quick run** (`--quick`): short horizons, so the numbers are not the "
                  "dissertation's; the structure and the checks are.", ""]  # fmt: skip
    lines += [
        "Generated by `python scripts/reproduce.py` from the runs in `results.csv` "
        f"({timings['runs']} runs; the grid of {timings['grid_runs']} took "
        f"{timings['grid_s']:.1f} s and all runs {timings['all_runs_s']:.1f} s of wall time on "
        f"{timings['workers']} worker(s)).  The classical controllers of the dissertation drive "
        "every robot; `thesis` is the dissertation's literal setup (raw demand, diverged runs "
        "finish), `default` the well-posed one (docs/departures.md, D-07).  Ids such as I-19 "
        "are entries of docs/departures.md.  Metrics: maximum and mean over the samples "
        "(U-07); the ROV is scored every 0.05 s from 0.45 s on (D-01, D-10).  With the "
        "`default` preset the demand is first clipped to twice the attainable box (D-03), so "
        "its VCE is measured against the clipped demand and is much smaller than the thesis "
        "preset's, which feeds the controller's raw demand.",
        "",
        "## The dissertation's tables beside ours (thesis preset)",
        "",
        "Fidelity expected from the text: the Roomba quantitatively (a kinematic simulation of a "
        "hardware run, U-04); the ROV and the quadrotor qualitatively, because the tables' "
        "magnitudes cannot follow from the stated model (I-19; I-33, I-35, U-15-U-19).",
        "",
    ]
    for number in TABLES:
        t = TABLES[number]
        if _one(rows, robot=t.robot, preset="thesis", trajectory=t.trajectory) is None:
            continue
        lines += [_table_section(rows, number), ""]
    lines += ["## The claims of chapters 4 and 5", ""]
    claims = check_claims(rows)
    table = [{"claim": c.text, "where": c.where,
              "result": c.result,
              "evidence": c.evidence, "why not": c.reason} for c in claims]  # fmt: skip
    lines += [markdown_table(table, list(table[0])) if table else "(no runs)", ""]
    lines += ["## Chapter 5's open questions, answered with runs", "", *_open_questions(rows)]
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
    path.write_text("\n".join(lines))
    return path
