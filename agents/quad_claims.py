"""The tests of the quadrotor claims that read the ``quad_*`` runs (agents/quad_readings.py).

Each takes the :class:`~allocenvs.agents.claims.GridRuns` of the claims table and gives a
:class:`~allocenvs.agents.claims.Finding`, or None where the rows lack the runs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .quad_readings import TILT, weight_runs
from .result_rows import Row, failed, find
from .tabular import as_float

if TYPE_CHECKING:
    from .claims import Finding, GridRuns

__all__ = ["SIMPLEX_WHY_NOT", "simplex_tracks", "thesis_qp_settings_fail", "wv50_saturates_more"]

SIMPLEX_WHY_NOT = (
    "with the altitude law as printed (3.60, the thesis preset, D-07: gains 0.25 N/m and "
    "0.4 N s/m, no division by the tilt) the vertical thrust falls short while the vehicle "
    "tilts to follow x and y, and the height sags for the whole run (I-35)"
)


def _finding(
    oks: list[bool], evidence: str, against: tuple[str, ...] = (), cases: tuple[str, ...] = ()
) -> Finding:
    from .claims import Finding  # (claims imports this module)

    return Finding(tuple(oks), evidence, against, cases=cases)


def _rms(rows: list[Row]) -> str:
    return ", ".join(f"t{r['trajectory']}: RMS {as_float(r['tracking_rmse']):.3g} m"
                     f"{' (fails)' if failed(r) else ''}" for r in rows)  # fmt: skip


def simplex_tracks(g: GridRuns) -> Finding | None:
    """Every grid run of Simplex on the quadrotor tracks (thesis preset)."""
    if not g.present("Quadrotor", "simplex"):
        return None
    rows = [r for k in g.trajs if (r := g.get("Quadrotor", "simplex", k))]
    evidence = _rms(rows)
    tilt = find(g.rows, robot="Quadrotor", scenario=TILT, allocator="simplex")
    if tilt:
        evidence += f"; under I-35's tilt-compensated law ({TILT}): {_rms(tilt)}"
    return _finding([not failed(r) for r in rows], evidence,
                    cases=tuple(f"t{r['trajectory']}" for r in rows))  # fmt: skip


def _settings(g: GridRuns, law: str, unit: bool) -> dict[str, list[Row]]:
    out: dict[str, list[Row]] = {}
    for name, w in weight_runs().items():
        if w.law == law and w.unit_weights == unit:
            rows = find(g.rows, robot="Quadrotor", scenario=name)
            if rows:
                out[w.what] = rows
    return out


def thesis_qp_settings_fail(g: GridRuns) -> Finding | None:
    """Each WLSAS W_v of Fig. 4.27 and PDIP with gamma = 1e4 fail on the thesis preset; the
    evidence adds the same settings with W_u = 1/u_max under each altitude law."""
    thesis = _settings(g, "thesis_literal", False)
    if not thesis:
        return None
    oks = [failed(r) for rows in thesis.values() for r in rows]
    cases = tuple(f"{what} t{r['trajectory']}" for what, rows in thesis.items() for r in rows)
    parts = [f"{what}: {sum(map(failed, rows))}/{len(rows)} fail" for what, rows in thesis.items()]
    for law, name in (("thesis_literal", "the printed law"), ("tilt_compensated", "I-35's law")):
        unit = [r for rows in _settings(g, law, True).values() for r in rows]
        if unit:
            parts.append(f"with W_u = 1/u_max under {name}: "
                         f"{sum(not failed(r) for r in unit)}/{len(unit)} track")  # fmt: skip
    return _finding(oks, "; ".join(parts), cases=cases)


def wv50_saturates_more(g: GridRuns) -> Finding | None:
    """§4.4: diag(50, 10, 10, 50) saturates the rotors from 2.5 s on, diag(5, 2, 2, 2) only
    near the end: the first's saturated fraction is the larger on trajectory 1 (the figure's);
    the other trajectories are evidence only."""
    big = {int(r["trajectory"]): r for r in find(g.rows, robot="Quadrotor",
                                                 scenario="quad_wv_50_10_10_50")}  # fmt: skip
    small = {int(r["trajectory"]): r for r in find(g.rows, robot="Quadrotor",
                                                   scenario="quad_wv_5_2_2_2")}  # fmt: skip
    if 1 not in big or 1 not in small:
        return None

    def sat(r: Row) -> float:
        return as_float(r["saturation_rate"])

    evidence = "; ".join(f"t{k}: saturated {sat(big[k]):.0%} vs {sat(small[k]):.0%}"
                         for k in sorted(big) if k in small)  # fmt: skip
    return _finding([sat(big[1]) > sat(small[1])], evidence, cases=("t1",))
