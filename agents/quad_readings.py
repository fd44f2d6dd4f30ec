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
from typing import Any

import numpy as np

from .result_rows import Row, failed, find, grid_run
from .runs import RunSpec
from .tabular import as_float, markdown_table
from .thesis import ALGORITHMS, TABLES

__all__ = [
    "QUAD",
    "WV_FIG_4_27",
    "closeness",
    "quadrotor_scenarios",
    "readings_section",
    "report_sections",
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
#: the scenario of the thesis preset under I-35's altitude law
TILT = "quad_tilt_compensated"


# ---------------------------------------------------------------------- the runs
def quadrotor_scenarios(
    quick: bool = False, trajectories: Sequence[int] = (1, 2, 3)
) -> list[RunSpec]:
    """The quadrotor runs beyond the grid (module docstring), on ``trajectories``.

    ``quick`` shortens them to 1 s, as the grid's quick runs.
    """
    duration = 1.0 if quick else None
    specs: list[RunSpec] = []

    def add(allocator: str, scenario: str, **kw: Any) -> None:
        for k in trajectories:
            specs.append(RunSpec(QUAD, "thesis", allocator, k, scenario=scenario,
                                 duration=duration, **kw))  # fmt: skip

    for name in ("none", "dca", "simplex"):
        add(name, TILT, gains={"altitude_law": "tilt_compensated"})
    for label, wv in WV_FIG_4_27.items():
        add("wls", f"quad_wv_{label}", env_kwargs={"allocator_kwargs": {"Wv": wv}})
        add("wls", f"quad_wu_wv_{label}",
            env_kwargs={"allocator_kwargs": {"Wv": wv, "Wu": WU_UNIT}})  # fmt: skip
    add("pdip", "quad_pdip_gamma1e4", env_kwargs={"allocator_kwargs": {"gamma": PDIP_GAMMA}})
    add("pdip", "quad_wu_pdip",
        env_kwargs={"allocator_kwargs": {"gamma": PDIP_GAMMA, "Wu": WU_UNIT}})  # fmt: skip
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
    table = []
    for r in rows:
        s = str(r["scenario"])
        if r["robot"] != "Quadrotor" or not (s.startswith("quad_wv") or s.startswith("quad_wu")
                                             or s == "quad_pdip_gamma1e4"):  # fmt: skip
            continue
        weights = "W_u = 1/u_max" if s.startswith("quad_wu") else "W_u = I (thesis)"
        what = (
            f"PDIP, gamma = {PDIP_GAMMA:g}"
            if "pdip" in s
            else "WLSAS, W_v = diag(" + s.rsplit("wv_", 1)[1].replace("_", ", ") + ")"
        )
        table.append({"allocator": what, "weights": weights, "traj": r["trajectory"],
                      "VCE max": as_float(r["vce_max"]), "VCE mean": as_float(r["vce_mean"]),
                      "RMS (m)": as_float(r["tracking_rmse"]),
                      "saturated": as_float(r["saturation_rate"]),
                      "result": "fails" if failed(r) else "tracks"})  # fmt: skip
    return table


def weights_section(rows: Sequence[Row]) -> list[str]:
    """The thesis' WLSAS/PDIP settings (Figs. 4.27-4.28), and the thesis plant with only
    the actuator weights changed."""
    table = _weights_rows(rows)
    if not table:
        return []
    raw = [t for t in table if t["weights"].endswith("(thesis)")]
    unit = [t for t in table if not t["weights"].endswith("(thesis)")]
    out = ["### WLSAS with the three W_v of Fig. 4.27, PDIP with gamma = 1e4, and the weights "
           "alone changed (§4.4, I-33, I-40)", "",
           "Thesis preset (printed inertia and gyroscopic signs, raw demand, no termination); "
           "the second half changes only W_u, from I to 1/u_max (the default preset's "
           "weights, nothing else of it).", "",
           markdown_table(table, list(table[0]),
                          {"saturated": lambda v: f"{as_float(v):.0%}"}), ""]  # fmt: skip
    n_raw = sum(t["result"] == "tracks" for t in raw)
    n_unit = sum(t["result"] == "tracks" for t in unit)
    out += [f"With the thesis' weights {n_raw} of {len(raw)} runs track; with W_u = 1/u_max and "
            f"every other setting the thesis' {n_unit} of {len(unit)} track.", ""]  # fmt: skip
    return out


def report_sections(rows: Sequence[Row]) -> list[str]:
    """Both sections, for ``write_reproduction_report``."""
    return [*readings_section(rows), *weights_section(rows)]


def tilt_rows(rows: Sequence[Row], allocator: str) -> list[Row]:
    """The thesis-preset runs of ``allocator`` under the tilt-compensated law."""
    return find(rows, robot="Quadrotor", scenario=TILT, allocator=allocator)
