"""The ROV's readings of the thesis (Tables 4.10-4.12), run, scored and compared (U-31).

Two things the text leaves open change the ROV's VCE by orders of magnitude:
the units of Table 4.9's PD gains (``gain_units``:
:mod:`allocenvs.agents.classical.rov_pd`) and the control period (1 ms or the
thesis' 0.05 s hold, D-01).  :func:`rov_readings` runs the four combinations
(:data:`READINGS`) with the dissertation's four allocators on the three
circles (thesis preset), each scored over two windows: from 0.45 s (D-10) and
over the steady laps (:mod:`allocenvs.agents.steady_laps`).  :func:`rov_experiments`
adds the text's other ROV runs (§4.3): PDIP with ``gamma = 10`` against the
preset's ``10^3`` (Figs. 4.14-4.16) and WLSAS with ``Wv = I`` (which the text
finds close to PDIP).  Allocation-free runs (Fig. 4.11) are the grid's ``none``.

:func:`readings_section` writes the report's section: per table the thesis'
numbers, each reading's, and the lap floor (:mod:`allocenvs.agents.lap_floor`),
then the reading closest "as a whole" by the rule :data:`RULE`, computed
here.  The claim tests at the end are appended to
:data:`allocenvs.agents.claims.CLAIMS`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from allocenvs.envs.rov import ROVEnv

from .result_rows import Row, failed, find, grid_run
from .runs import RunSpec
from .tabular import as_float, markdown_table
from .thesis import ALGORITHMS, TABLES

__all__ = [
    "READINGS",
    "RULE",
    "closest_reading",
    "readings_section",
    "rov_experiments",
    "rov_readings",
]

ROV = "ROV-Alloc-v0"
#: the readings: scenario name -> (gain units, control period s)
READINGS: dict[str, tuple[str, float]] = {
    "rov_reading_accel_1ms": ("acceleration", 1e-3),
    "rov_reading_force_1ms": ("force", 1e-3),
    "rov_reading_force_50ms": ("force", 0.05),
    "rov_reading_accel_50ms": ("acceleration", 0.05),
}
#: the windows a reading is scored over: label -> column suffix
WINDOWS = {"from 0.45 s": "", "steady laps": "_laps"}
ROV_TABLES = ("4.10", "4.11", "4.12")
_ALGS = ("dca", "simplex", "wls", "pdip")
#: the other experiments of §4.3: scenario -> (allocator, allocator options)
EXPERIMENTS: dict[str, tuple[str, dict[str, Any]]] = {
    "rov_pdip_gamma10": ("pdip", {"gamma": 10.0}),
    "rov_wls_identity_wv": ("wls", {"Wv": [1.0, 1.0, 1.0]}),
}
#: how "closest as a whole" is decided (the report prints it)
RULE = (
    "the reading and window with the smallest median |log10(ours / thesis)| over the 24 VCE "
    "cells of Tables 4.10-4.12 (max and avg, 4 algorithms x 3 tables); beside it the "
    "ranking agreement, the share of algorithm pairs (per table and column, thesis ties "
    "left out) that ours order as the thesis does"
)
QUICK_DURATION = 1.0


def rov_readings(quick: bool = False) -> list[RunSpec]:
    """Every reading x {DCA, Simplex, WLSAS, PDIP} x chi_d1..3, thesis preset (scenario
    ``rov_reading_*``); ``quick``: 1 s runs."""
    duration = QUICK_DURATION if quick else None
    return [
        RunSpec(
            ROV,
            "thesis",
            alg,
            k,
            scenario=name,
            duration=duration,
            env_kwargs={"gain_units": units, "control_dt": dt},
        )
        for name, (units, dt) in READINGS.items()
        for alg in _ALGS
        for k in (1, 2, 3)
    ]


def rov_experiments(quick: bool = False) -> list[RunSpec]:
    """PDIP with ``gamma = 10`` and WLSAS with ``Wv = I`` on chi_d1..3 (thesis preset)."""
    duration = QUICK_DURATION if quick else None
    return [
        RunSpec(
            ROV,
            "thesis",
            alg,
            k,
            scenario=name,
            duration=duration,
            env_kwargs={"allocator_kwargs": opts},
        )
        for name, (alg, opts) in EXPERIMENTS.items()
        for k in (1, 2, 3)
    ]


# ------------------------------------------------------------------ the rule
def _cells(rows: Sequence[Row], scenario: str, suffix: str) -> dict[tuple[str, str, int], float]:
    """Our VCE max/avg per (table, algorithm, column index) for one reading and window."""
    out = {}
    for number in ROV_TABLES:
        t = TABLES[number]
        for alg in t.rows:
            r = grid_run(rows, robot="ROV", preset="thesis", allocator=ALGORITHMS[alg],
                         trajectory=t.trajectory, scenario=scenario)  # fmt: skip
            for j, key in enumerate(("vce_max", "vce_mean")):
                out[number, alg, j] = as_float(r[key + suffix]) if r else math.nan
    return out


def _score(cells: dict[tuple[str, str, int], float]) -> tuple[float, float]:
    """(median |log10 ours/thesis|, share of pairs ordered as the thesis orders them)."""
    logs, agree = [], []
    for (number, alg, j), ours in cells.items():
        thesis = TABLES[number].rows[alg][j]
        if ours > 0 and math.isfinite(ours):
            logs.append(abs(math.log10(ours / thesis)))
    for number in ROV_TABLES:
        t = TABLES[number]
        for j in (0, 1):
            for a, b in itertools.combinations(t.rows, 2):
                ta, tb = t.rows[a][j], t.rows[b][j]
                oa, ob = cells[number, a, j], cells[number, b, j]
                if ta != tb and math.isfinite(oa) and math.isfinite(ob):
                    agree.append((ta - tb) * (oa - ob) > 0)
    median = float(np.median(logs)) if len(logs) == len(cells) else math.nan
    return median, (float(np.mean(agree)) if agree else math.nan)


def closest_reading(rows: Sequence[Row]) -> list[dict[str, Any]]:
    """Each reading x window scored by :data:`RULE`, the closest first (NaN scores last)."""
    out = []
    for name, (units, dt) in READINGS.items():
        for label, suffix in WINDOWS.items():
            median, agree = _score(_cells(rows, name, suffix))
            out.append({"reading": name.removeprefix("rov_reading_"), "gain units": units,
                        "control_dt (s)": dt, "window": label,
                        "median |log10 ours/thesis|": median,
                        "x (10^median)": 10**median if math.isfinite(median) else math.nan,
                        "ranking agreement": agree})  # fmt: skip
    return sorted(out, key=lambda r: (not math.isfinite(r["median |log10 ours/thesis|"]),
                                      r["median |log10 ours/thesis|"]))  # fmt: skip


def _chi1_ranking(rows: Sequence[Row], scenario: str, suffix: str) -> str:
    """Table 4.10's ranking: PDIP highest VCE, DCA = WLSAS lowest (avg)."""
    cells = {a: grid_run(rows, robot="ROV", preset="thesis", allocator=ALGORITHMS[a],
                         trajectory=1, scenario=scenario) for a in TABLES["4.10"].rows}  # fmt: skip
    if not all(cells.values()):
        return "not run"
    mx = {a: as_float(r[f"vce_max{suffix}"]) for a, r in cells.items() if r}
    mean = {a: as_float(r[f"vce_mean{suffix}"]) for a, r in cells.items() if r}
    top = max(mx, key=lambda a: mx[a])
    low = sorted(mean, key=lambda a: mean[a])[:2]
    return (f"highest VCE max: {top} (thesis PDIP); lowest two VCE avg: {', '.join(low)} "
            f"(thesis DCA = WLSAS)")  # fmt: skip


# ------------------------------------------------------------------ the report
def _floor(duration: float) -> tuple[dict[tuple[int, str], Any], dict[tuple[int, str], Any]]:
    from .lap_floor import lap_floor

    geometry = {(f.trajectory, f.criterion): f for f in lap_floor(duration=duration)}
    printed = {(f.trajectory, f.criterion): f
               for f in lap_floor((1,), duration=duration, B_variant="thesis_eq_4_4")}  # fmt: skip
    return geometry, printed


def readings_section(rows: Sequence[Row]) -> list[str]:
    """The report's section on the ROV readings (empty without their runs)."""
    mine = [r for r in rows if str(r["scenario"]).startswith("rov_reading_")]
    if not mine:
        return []
    duration = max(as_float(r["sim_s"]) for r in mine)
    geometry, printed = _floor(duration)
    adopted = (ROVEnv.PRESET_GAIN_UNITS["thesis"], 1e-3)
    out = [
        "## The ROV's readings (Tables 4.10-4.12, U-31)",
        "",
        "Thesis preset, each reading of the PD gains' units and of the control period run with "
        "the four algorithms, scored every 0.05 s from 0.45 s (D-10) and over the steady laps "
        "(from the end of the first lap, t >= 2 pi / 0.4 = 15.7 s).  The lap floor is the "
        "smallest VCE any allocator of a criterion can have with perfect tracking "
        "(nu_d = M chi_d'', geometry B, box [-10, 16] N; scipy's lsq_linear for l2, HiGHS for "
        "l1 and the DCA's scale; `agents/lap_floor.py`), over the same samples.  "
        f"The thesis preset runs the `{adopted[0]}` reading at {adopted[1] * 1e3:g} ms.",
        "",
    ]
    for number in ROV_TABLES:
        t = TABLES[number]
        k = t.trajectory
        table = []
        for alg, thesis in t.rows.items():
            cells: Row = {"algorithm": alg, "thesis VCE max / avg": f"{thesis[0]:.3g} / "
                          f"{thesis[1]:.3g}"}  # fmt: skip
            for name in READINGS:
                r = grid_run(rows, robot="ROV", preset="thesis", allocator=ALGORITHMS[alg],
                             trajectory=k, scenario=name)  # fmt: skip
                short = name.removeprefix("rov_reading_")
                for label, suffix in WINDOWS.items():
                    cells[f"{short} {label}"] = (
                        f"{as_float(r['vce_max' + suffix]):.3g} / "
                        f"{as_float(r['vce_mean' + suffix]):.3g}"
                        if r
                        else "not run"
                    )
            table.append(cells)
        floor_line = "; ".join(
            f"{crit} {geometry[k, crit].vce_max:.3g} / {geometry[k, crit].vce_mean:.3g} "
            f"(from 0.45 s), {geometry[k, crit].vce_max_laps:.3g} / "
            f"{geometry[k, crit].vce_mean_laps:.3g} (steady laps)"
            for crit in ("l2", "l1", "dca")
        )
        unreach = geometry[k, "l2"].unattainable
        out += [f"### Table {number}: chi_d{k}, VCE max / avg (N)", "",
                markdown_table(table, list(table[0])), "",
                f"Lap floor (max / mean, N): {floor_line}; the perfect-tracking demand is out "
                f"of reach at {unreach:.0%} of the steady-lap samples.", ""]  # fmt: skip
        if k == 1:
            p = printed[1, "l2"]
            out += [f"With the printed B of eq. 4.4 (I-15) the l2 floor on chi_d1 is "
                    f"{p.vce_max:.3g} / {p.vce_mean:.3g} N from 0.45 s and {p.vce_max_laps:.3g} "
                    f"/ {p.vce_mean_laps:.3g} N over the steady laps.", ""]  # fmt: skip
    ranked = closest_reading(rows)
    out += ["### Which reading comes closest", "", f"Rule: {RULE}.", "",
            markdown_table(ranked, list(ranked[0])), ""]  # fmt: skip
    best = ranked[0]
    if math.isfinite(best["median |log10 ours/thesis|"]):
        scenario = "rov_reading_" + best["reading"]
        suffix = WINDOWS[best["window"]]
        verdict = ("the thesis preset runs it" if (best["gain units"], best["control_dt (s)"])
                   == adopted else "the thesis preset runs another reading")  # fmt: skip
        out += [f"Closest: `{best['reading']}` scored over the {best['window']} "
                f"(median factor {best['x (10^median)']:.3g} from the thesis, ranking agreement "
                f"{best['ranking agreement']:.0%}); {verdict}.  Table 4.10's ranking there: "
                f"{_chi1_ranking(rows, scenario, suffix)}.", ""]  # fmt: skip
    out += _experiments_lines(rows)
    return out


def _experiments_lines(rows: Sequence[Row]) -> list[str]:
    out: list[str] = []
    table = []
    for name, (alg, opts) in EXPERIMENTS.items():
        for r in find(rows, robot="ROV", scenario=name):
            base = grid_run(rows, robot="ROV", preset="thesis", allocator=alg,
                            trajectory=r["trajectory"])  # fmt: skip
            peer = (grid_run(rows, robot="ROV", preset="thesis", allocator="pdip",
                             trajectory=r["trajectory"]) if alg == "wls" else base)  # fmt: skip
            for label, x in ((f"{alg} {opts}", r), (f"{alg} (preset)", base),
                             ("pdip (preset)", peer if alg == "wls" else None)):  # fmt: skip
                if x is None:
                    continue
                table.append({"run": label, "traj": r["trajectory"],
                              "effort mean": as_float(x["effort_mean"]),
                              "VCE mean": as_float(x["vce_mean"]),
                              "DE mean": as_float(x["de_mean"]),
                              "RMS position (m)": as_float(x["tracking_rmse"]),
                              "RMS yaw (rad)": as_float(x["psi_rmse"])})  # fmt: skip
    if table:
        out += ["### The other ROV runs of §4.3 (PDIP gamma = 10; WLSAS Wv = I)", "",
                "Thesis preset, scored from 0.45 s; effort = the largest |u_i| over its range, "
                "per sample.", "", markdown_table(table, list(table[0])), ""]  # fmt: skip
    return out


# ------------------------------------------------------------------ the claims
def no_allocation_claim(g: Any) -> Any:
    """Fig. 4.11: without allocation chi_d1 tracks, chi_d2 and chi_d3 do not."""
    from .claims import Finding

    runs = {k: g.get("ROV", "none", k) for k in (1, 2, 3)}
    if not all(runs.values()):
        return None
    oks, ev, against = [], [], []
    for k, r in runs.items():
        # chi_d1 "tracks" (not failed); chi_d2, chi_d3 "go unstable": lost (result_rows.FAILED)
        fails, lost = failed(r), bool(r["diverged"])
        ok = not fails if k == 1 else lost
        oks.append(ok)
        state = "lost" if lost else ("fails" if fails else "tracks")
        ev.append(f"chi_d{k}: RMS {as_float(r['tracking_rmse']):.3g} m ({state})")
        if not ok:
            against.append(f"chi_d{k} {state}")
    cases = ("chi_d1 tracks", "chi_d2 unstable", "chi_d3 unstable")
    return Finding(tuple(oks), "; ".join(ev), tuple(against), cases=cases)


def no_allocation_why_not(f: Any) -> str:
    return (f"ours: {', '.join(f.against)}; the loop runs at 1 ms (D-01), and the thesis "
            "plant keeps most of chi_d2 within reach")  # fmt: skip


def pdip_gamma_claim(g: Any) -> Any:
    """Figs. 4.14-4.16: gamma = 10 gives smaller thrusts and a worse yaw than 10^3."""
    from .claims import Finding

    oks, ev, against = [], [], []
    for k in (1, 2, 3):
        low = grid_run(g.rows, robot="ROV", allocator="pdip", trajectory=k,
                       scenario="rov_pdip_gamma10")  # fmt: skip
        high = g.get("ROV", "pdip", k)
        if low is None or high is None:
            return None
        e10, e3 = as_float(low["effort_mean"]), as_float(high["effort_mean"])
        y10, y3 = as_float(low["psi_rmse"]), as_float(high["psi_rmse"])
        oks += [e10 < e3, y10 > y3]
        ev.append(f"chi_d{k}: effort mean {e10:.3g} vs {e3:.3g}, yaw RMS {y10:.3g} vs "
                  f"{y3:.3g} rad")  # fmt: skip
        if not e10 < e3:
            against.append(f"chi_d{k} thrusts not smaller")
        if not y10 > y3:
            against.append(f"chi_d{k} yaw not worse")
    cases = tuple(f"chi_d{k} {what}" for k in (1, 2, 3) for what in ("thrusts smaller",
                                                                     "yaw worse"))  # fmt: skip
    return Finding(tuple(oks), "; ".join(ev), tuple(against), cases=cases)


#: "close to PDIP": VCE mean and DE mean within this share of PDIP's
CLOSE = 0.1


def wls_identity_claim(g: Any) -> Any:
    """§4.3: WLSAS with Wv = I behaves as PDIP (same VCE mean and DE mean within 10 %)."""
    from .claims import Finding

    oks, ev, against = [], [], []
    for k in (1, 2, 3):
        w = grid_run(g.rows, robot="ROV", allocator="wls", trajectory=k,
                     scenario="rov_wls_identity_wv")  # fmt: skip
        p = g.get("ROV", "pdip", k)
        if w is None or p is None:
            return None
        for key in ("vce_mean", "de_mean"):
            a, b = as_float(w[key]), as_float(p[key])
            ok = abs(a - b) <= CLOSE * abs(b)
            oks.append(ok)
            ev.append(f"chi_d{k} {key} {a:.3g} vs {b:.3g}")
            if not ok:
                against.append(f"chi_d{k} {key}")
    cases = tuple(f"chi_d{k} {key}" for k in (1, 2, 3) for key in ("vce_mean", "de_mean"))
    return Finding(tuple(oks), "; ".join(ev), tuple(against), cases=cases)
