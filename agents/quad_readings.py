"""The quadrotor's readings of §4.4 that the grid alone does not settle (issue 18, part 2).

* :class:`~allocenvs.agents.rotor_vce.RotorVCE`: the VCE on the thrust the rotors
  realise, ``||nu_d - B Omega^2||``
  (:attr:`~allocenvs.envs.quadrotor.QuadrotorEnv.rotor_thrust`; the rotors lag the
  command, U-16), sampled as the scores are; the ``vce_rotor_max`` and
  ``vce_rotor_mean`` columns of ``results.csv`` (NaN for the other robots).
* :func:`quadrotor_scenarios`: the runs the grid does not make (prefix ``quad_``):
  the thesis preset under I-35's tilt-compensated altitude law (the grid's thesis
  preset flies the printed law (3.60), D-07); WLSAS with the three ``W_v`` of
  Figs. 4.27-4.28 (I-40) and PDIP with ``gamma = 1e4``; the thesis plant with
  only the actuator weights changed to ``W_u = 1/u_max`` (I-33).
* :func:`readings_section` and :func:`weights_section`: the report's sections on
  them (``write_reproduction_report`` calls :func:`report_sections`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from .result_rows import Row, failed, find, grid_run
from .runs import RunSpec
from .tabular import as_float, markdown_table
from .thesis import ALGORITHMS, TABLES

__all__ = [
    "LAWS",
    "QUAD",
    "WV_FIG_4_27",
    "WeightRun",
    "closeness",
    "quadrotor_scenarios",
    "readings_section",
    "report_sections",
    "weight_runs",
    "weights_section",
]

QUAD = "Quadrotor-Alloc-v0"
#: the three W_v of Figs. 4.27-4.28 (the captions' diag(50, 10, 10, 50), I-40)
WV_FIG_4_27: dict[str, list[float]] = {
    "1_1_1_1": [1.0, 1.0, 1.0, 1.0],
    "5_2_2_2": [5.0, 2.0, 2.0, 2.0],
    "50_10_10_50": [50.0, 10.0, 10.0, 50.0],
}
#: the thesis' PDIP prioritisation factor on the quadrotor (Figs. 4.27-4.28)
PDIP_GAMMA = 1e4
#: the actuator weights of the default preset, 1/u_max (I-33)
WU_UNIT = [1.0 / 230.0**2] * 4
#: the scenario of the thesis preset under I-35's altitude law (no allocation, DCA, Simplex)
TILT = "quad_tilt_compensated"
#: the two altitude laws: the scenarios' prefix, the controller's gains, the report's name
LAWS: dict[str, tuple[str, dict[str, Any], str]] = {
    "thesis_literal": ("quad_", {}, "printed (3.60)"),
    "tilt_compensated": ("quad_tilt_", {"altitude_law": "tilt_compensated"}, "tilt-compensated"),
}


class WeightRun(NamedTuple):
    """What a WLSAS/PDIP scenario changes: the allocator, its options, the altitude law."""

    allocator: str
    options: dict[str, Any]
    law: str  # a key of LAWS
    what: str  # the method and its W_v or gamma, for the report
    unit_weights: bool  # W_u = 1/u_max instead of the thesis' I


def weight_runs() -> dict[str, WeightRun]:
    """The WLSAS/PDIP scenarios by name: the thesis' settings of Figs. 4.27-4.28 and the
    same with ``W_u = 1/u_max``, under each altitude law (a 2 x 2 design per setting)."""
    out: dict[str, WeightRun] = {}
    for law, (prefix, _, _) in LAWS.items():
        for unit in (False, True):
            wu = {"Wu": WU_UNIT} if unit else {}
            tag = "wu_" if unit else ""
            for label, wv in WV_FIG_4_27.items():
                what = "WLSAS, W_v = diag(" + ", ".join(f"{v:g}" for v in wv) + ")"
                out[f"{prefix}{tag}wv_{label}"] = WeightRun("wls", {"Wv": wv, **wu}, law, what,
                                                            unit)  # fmt: skip
            out[f"{prefix}{tag}pdip_gamma1e4"] = WeightRun(
                "pdip", {"gamma": PDIP_GAMMA, **wu}, law, f"PDIP, gamma = {PDIP_GAMMA:g}", unit
            )
    return out


# ---------------------------------------------------------------------- the runs
def quadrotor_scenarios(
    quick: bool = False, trajectories: Sequence[int] | None = None
) -> list[RunSpec]:
    """The quadrotor runs beyond the grid (module docstring), on ``trajectories``.

    ``quick`` shortens them to 1 s, as the grid's quick runs, and to trajectory 1
    unless ``trajectories`` are given (default: 1, 2, 3).
    """
    if trajectories is None:
        trajectories = (1,) if quick else (1, 2, 3)
    duration = 1.0 if quick else None
    specs: list[RunSpec] = []

    def add(allocator: str, scenario: str, **kw: Any) -> None:
        for k in trajectories:
            specs.append(RunSpec(QUAD, "thesis", allocator, k, scenario=scenario,
                                 duration=duration, **kw))  # fmt: skip

    for name in ("none", "dca", "simplex"):
        add(name, TILT, gains=LAWS["tilt_compensated"][1])
    for scenario, w in weight_runs().items():
        add(w.allocator, scenario, env_kwargs={"allocator_kwargs": w.options},
            gains=LAWS[w.law][1])  # fmt: skip
    return specs


# -------------------------------------------------------------------- the report
def closeness(ours: float, thesis: float) -> float:
    """``|log10(ours / thesis)|``: 0 where equal, 1 a factor of 10 either way (NaN if either
    is not a positive number)."""
    if not (ours > 0 and thesis > 0 and math.isfinite(ours) and math.isfinite(thesis)):
        return math.nan
    return abs(math.log10(ours / thesis))


#: the readings of tables 4.15-4.17: (name, the rows' scenario, VCE columns)
READINGS: tuple[tuple[str, str, str], ...] = (
    ("tilt-compensated law, VCE on the command", TILT, "vce"),
    ("tilt-compensated law, VCE on the rotors", TILT, "vce_rotor"),
    ("printed law (3.60), VCE on the command", "grid", "vce"),
    ("printed law (3.60), VCE on the rotors", "grid", "vce_rotor"),
)


def _reading_row(rows: Sequence[Row], scenario: str, allocator: str, k: int) -> Row | None:
    return grid_run(rows, robot="Quadrotor", preset="thesis", allocator=allocator, trajectory=k,
                    scenario=scenario)  # fmt: skip


def readings_section(rows: Sequence[Row]) -> list[str]:
    """Tables 4.15-4.17 under each reading, the thesis' VCE beside them, the closest named."""
    have = [n for n, t in TABLES.items() if t.robot == "Quadrotor"
            and _reading_row(rows, TILT, "dca", t.trajectory)]  # fmt: skip
    if not have:
        return []
    out = ["### Which reading of §4.4 brings tables 4.15-4.17 closer? (I-35, U-16)", "",
           "Four readings of the thesis preset: the altitude law as printed (3.60), which the "
           "grid's thesis preset flies (D-07), or tilt-compensated (I-35, scenario "
           f"`{TILT}`); the VCE on the command `B u` (eq. 2.56) or on the thrust the lagging "
           "rotors realise, `B Omega^2` from Omega(0) = 0 (U-16).  Distance of a reading = the "
           "mean of |log10(ours / thesis)| over the table's VCE max and VCE avg cells (DCA and "
           "Simplex); 0 is equal, 1 a factor of ten.  DE is the command's in every reading.",
           ""]  # fmt: skip
    totals: dict[str, list[float]] = {name: [] for name, _, _ in READINGS}
    for number in have:
        t = TABLES[number]
        table: list[Row] = []
        for alg, (vmax, vavg, dmax, davg) in t.rows.items():
            a = ALGORITHMS[alg]
            table.append({"reading": "thesis", "alg": alg, "VCE max": vmax, "VCE avg": vavg,
                          "DE max": dmax, "DE avg": davg, "distance": ""})  # fmt: skip
            for name, scen, col in READINGS:
                r = _reading_row(rows, scen, a, t.trajectory)
                if r is None:
                    continue
                m, v = as_float(r[f"{col}_max"]), as_float(r[f"{col}_mean"])
                d = [closeness(m, vmax), closeness(v, vavg)]
                totals[name] += d
                table.append({"reading": name, "alg": alg, "VCE max": m, "VCE avg": v,
                              "DE max": as_float(r["de_max"]), "DE avg": as_float(r["de_mean"]),
                              "distance": float(np.mean(d)),
                              "RMS (m)": as_float(r["tracking_rmse"]),
                              "fails": "yes" if failed(r) else "no"})  # fmt: skip
        out += [f"#### Table {number}: trajectory {t.trajectory}", "",
                markdown_table(table, ["alg", "reading", "VCE max", "VCE avg", "DE max",
                                       "DE avg", "distance", "RMS (m)", "fails"]),
                ""]  # fmt: skip
    scored = {n: float(np.mean(v)) for n, v in totals.items() if v and np.all(np.isfinite(v))}
    if scored:
        best = min(scored, key=lambda n: scored[n])
        listing = "; ".join(f"{n}: {d:.2f}" for n, d in sorted(scored.items(), key=lambda x: x[1]))
        out += [
            f"Mean distance over the tables' VCE cells: {listing}.  Closest: **{best}** "
            "(nothing tuned: each reading runs the thesis' gains and settings).",
            "",
        ]
    return out


def _weights_rows(rows: Sequence[Row]) -> list[Row]:
    runs = weight_runs()
    table = []
    for r in rows:
        w = runs.get(str(r["scenario"]))
        if r["robot"] != "Quadrotor" or w is None:
            continue
        lp = _reading_row(rows, "grid" if w.law == "thesis_literal" else TILT, "simplex",
                          int(r["trajectory"]))  # fmt: skip
        table.append({"allocator": w.what, "altitude law": LAWS[w.law][2],
                      "W_u": "1/u_max" if w.unit_weights else "I (thesis)",
                      "traj": r["trajectory"], "VCE max": as_float(r["vce_max"]),
                      "VCE mean": as_float(r["vce_mean"]),
                      "RMS (m)": as_float(r["tracking_rmse"]),
                      "saturated": as_float(r["saturation_rate"]),
                      "result": "fails" if failed(r) else "tracks",
                      "Simplex RMS, same law": as_float(lp["tracking_rmse"]) if lp else math.nan,
                      "_law": w.law, "_unit": w.unit_weights})  # fmt: skip
    laws = list(LAWS)
    return sorted(table, key=lambda t: (laws.index(t["_law"]), t["_unit"], t["allocator"],
                                        str(t["traj"])))  # fmt: skip


def weights_section(rows: Sequence[Row]) -> list[str]:
    """The thesis' WLSAS/PDIP settings (Figs. 4.27-4.28), and the thesis plant with only
    the actuator weights changed, under each altitude law."""
    table = _weights_rows(rows)
    if not table:
        return []
    cols = [k for k in table[0] if not k.startswith("_")]
    out = ["### WLSAS with the three W_v of Fig. 4.27, PDIP with gamma = 1e4, and the weights "
           "alone changed (§4.4, I-33, I-40)", "",
           "Thesis preset (printed inertia and gyroscopic signs, raw demand, no termination) "
           "with the thesis' W_u = I, then with W_u = 1/u_max (the default preset's weights, "
           "nothing else of it), each under the printed altitude law (the thesis preset's) "
           "and under I-35's tilt-compensated one; beside each, the LP (Simplex) on the same "
           "plant and law.", "",
           markdown_table(table, cols, {"saturated": lambda v: f"{as_float(v):.0%}"}),
           ""]  # fmt: skip
    parts = []
    for law, (_, _, name) in LAWS.items():
        for unit in (False, True):
            sel = [t for t in table if t["_law"] == law and t["_unit"] == unit]
            if sel:
                n = sum(t["result"] == "tracks" for t in sel)
                parts.append(f"{name} law, W_u = {'1/u_max' if unit else 'I'}: {n} of "
                             f"{len(sel)} track")  # fmt: skip
    lp = [t for t in table if t["_unit"] and math.isfinite(t["Simplex RMS, same law"])]
    near = [t for t in lp if abs(t["RMS (m)"] - t["Simplex RMS, same law"])
            <= 0.1 * t["Simplex RMS, same law"]]  # fmt: skip
    out += ["; ".join(parts) + f".  With W_u = 1/u_max, {len(near)} of {len(lp)} runs are "
            "within 10 % of the LP's RMS error on the same plant and law: what is left of "
            "the failure then is the altitude law's, not the weights'.", ""]  # fmt: skip
    return out


def report_sections(rows: Sequence[Row]) -> list[str]:
    """Both sections, for ``write_reproduction_report``."""
    return [*readings_section(rows), *weights_section(rows)]


def tilt_rows(rows: Sequence[Row], allocator: str) -> list[Row]:
    """The thesis-preset runs of ``allocator`` under the tilt-compensated law."""
    return find(rows, robot="Quadrotor", scenario=TILT, allocator=allocator)
