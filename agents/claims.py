"""The qualitative claims of the dissertation's chapters 4 and 5, as a table, tested on our runs.

Each entry of :data:`CLAIMS` is a :class:`Claim`: the statement, where the
dissertation makes it, its test on the thesis-preset rows of the grid
(``results.csv``, :mod:`allocenvs.agents.result_rows`), and the explanation printed
when the rows do not bear it out in full (an id of ``docs/departures.md``).
:func:`check_claims` walks the table and gives a :class:`Verdict` per claim.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial

from . import quad_claims
from .result_rows import Row, check_typed, failed, find, grid_run
from .tabular import as_float

__all__ = ["CLAIMS", "VERDICTS", "Claim", "Finding", "GridRuns", "Verdict", "check_claims"]


@dataclass(frozen=True)
class Finding:
    """What a claim's test found: one verdict per case (``oks``), the numbers behind them,
    and the cases that went against the claim (for the explanation).

    ``cases`` names each case (``"t1"``, ``"Simplex keeps every run"``), so that a partial
    verdict can say which part holds.  ``core`` marks the cases that are the claim's
    substance (empty: all of them): where one of those fails, the claim is not reproduced,
    whatever the other cases say ("DCA fails on the third trajectory" is not reproduced
    when the third tracks, even though the first two track as claimed).
    """

    oks: tuple[bool, ...]
    evidence: str
    against: tuple[str, ...] = ()
    cases: tuple[str, ...] = ()
    core: tuple[bool, ...] = ()

    def labels(self) -> tuple[str, ...]:
        """The cases' names (``case 1``, ... where the test gave none)."""
        if len(self.cases) == len(self.oks):
            return self.cases
        return tuple(f"case {i + 1}" for i in range(len(self.oks)))

    def verdict(self) -> tuple[str, str]:
        """``(result, half)``: reproduced / partly reproduced / not reproduced, and for a
        partial verdict which cases hold and which do not (module :data:`VERDICTS`)."""
        oks = self.oks
        if oks and all(oks):
            return "reproduced", ""
        designated = len(self.core) == len(oks) and not all(self.core)
        core_holds = all(o for o, c in zip(oks, self.core, strict=True) if c) if designated \
            else True  # fmt: skip
        if not any(oks) or not core_holds:
            return "not reproduced", ""
        names = self.labels()
        held = ", ".join(n for n, o in zip(names, oks, strict=True) if o)
        missed = ", ".join(n for n, o in zip(names, oks, strict=True) if not o)
        return "partly reproduced", f"holds: {held}; not: {missed}"


class GridRuns:
    """The grid's rows a claim is tested on, looked up by robot, allocator and trajectory."""

    def __init__(self, rows: Sequence[Row]) -> None:
        self.rows = rows
        self.trajs = sorted({int(r["trajectory"]) for r in rows if r["scenario"] == "grid"})

    def get(self, robot: str, allocator: str, k: int, preset: str = "thesis") -> Row | None:
        """The grid run of ``robot`` through ``allocator`` on trajectory ``k`` (None if not run)."""
        return grid_run(self.rows, robot=robot, preset=preset, allocator=allocator, trajectory=k)

    def present(self, robot: str, *allocators: str) -> bool:
        """Whether every one of ``allocators`` ran on every trajectory (thesis preset)."""
        return all(self.get(robot, a, k) for a in allocators for k in self.trajs)

    def thesis(self, robot: str, allocator: str) -> list[Row]:
        """Every grid run of ``robot`` through ``allocator`` with the thesis preset."""
        return find(self.rows, scenario="grid", robot=robot, preset="thesis", allocator=allocator)


Test = Callable[[GridRuns], Finding | None]  # None: the rows lack the claim's runs


@dataclass(frozen=True)
class Claim:
    """One statement of chapters 4-5: its ``text``, its ``source`` in the dissertation
    (table, figure, section), its ``test`` on the rows, and ``why_not``: the explanation
    printed when the test does not hold in every case (text, or made from the finding)."""

    text: str
    source: str
    test: Test
    why_not: str | Callable[[Finding], str] = ""

    def explain(self, finding: Finding) -> str:
        """The explanation of ``finding``: empty where every case holds."""
        if all(finding.oks):
            return ""
        return self.why_not(finding) if callable(self.why_not) else self.why_not


@dataclass(frozen=True)
class Verdict:
    """A claim checked: ``result`` is reproduced, partly reproduced or not reproduced."""

    text: str
    where: str
    result: str
    evidence: str
    reason: str = ""
    half: str = ""  # for a partial verdict: which cases hold, which do not

    @property
    def shown(self) -> str:
        """The result as the report prints it (a partial one with its halves)."""
        return f"{self.result} ({self.half})" if self.half else self.result


# ---------------------------------------------------------------------- the tests
def _traj(g: GridRuns) -> tuple[str, ...]:
    """The cases of a per-trajectory claim: ``("t1", "t2", "t3")``."""
    return tuple(f"t{k}" for k in g.trajs)


def _dca_largest_vce(g: GridRuns) -> Finding | None:
    if not g.present("DiffDrive", "dca", "simplex", "wls", "pdip"):
        return None
    oks, ev = [], []
    for k in g.trajs:
        d = g.get("DiffDrive", "dca", k)
        assert d is not None
        top = max(as_float(r["vce_max"]) for a in ("simplex", "wls", "pdip")
                  if (r := g.get("DiffDrive", a, k)))  # fmt: skip
        oks.append(as_float(d["de_max"]) < 1e-9 and as_float(d["vce_max"]) > top)
        ev.append(f"t{k}: DCA DE max {as_float(d['de_max']):.0e}, VCE max "
                  f"{as_float(d['vce_max']):.2f} vs at most {top:.2f}")  # fmt: skip
    return Finding(tuple(oks), "; ".join(ev), cases=_traj(g))


def _simplex_largest_de(robot: str, g: GridRuns) -> Finding | None:
    if not g.present(robot, "simplex", "wls", "pdip"):
        return None
    oks, ev, lost = [], [], []
    for k in g.trajs:
        sx = g.get(robot, "simplex", k)
        assert sx is not None
        qp = {a: as_float(r["de_mean"]) for a in ("wls", "pdip") if (r := g.get(robot, a, k))}
        rival = max(qp, key=lambda a: qp[a])
        top = qp[rival]
        ok = as_float(sx["de_mean"]) > top
        oks.append(ok)
        ev.append(f"t{k}: Simplex DE mean {as_float(sx['de_mean']):.2f}, {rival} {top:.2f}")
        if not ok:
            lost.append(f"t{k} ({rival})")
    return Finding(tuple(oks), "; ".join(ev), tuple(lost), cases=_traj(g))


def _simplex_why_not(f: Finding) -> str:
    return (
        f"larger DE for {', '.join(f.against)}: with every thruster saturated PDIP "
        "(no weights, I-22) trades the direction for magnitude; the ROV's numbers "
        "are not the thesis' in magnitude (I-19) and its loop runs at 1 ms (D-01)"
    )


def _unmanaged_diverges(g: GridRuns) -> Finding | None:
    if not g.present("Quadrotor", "none"):
        return None
    # "leading it to instability" (§4.4, Fig. 4.22): the claim is that the vehicle is lost,
    # not only off its path, so the test asks for the divergence criterion
    res = [r for k in g.trajs if (r := g.get("Quadrotor", "none", k))]
    oks = [bool(r["diverged"]) for r in res]
    return Finding(tuple(oks), ", ".join(
        f"t{r['trajectory']}: " + (f"lost at {as_float(r['lost_s']):.2f} s" if r["diverged"]
                                   else f"not lost (RMS {as_float(r['tracking_rmse']):.3g} m)")
        for r in res), cases=_traj(g))  # fmt: skip


def _qp_fails_raw(allocator: str, g: GridRuns) -> Finding | None:
    if not g.present("Quadrotor", allocator):
        return None
    thesis = [r for k in g.trajs if (r := g.get("Quadrotor", allocator, k))]
    oks = [failed(r) for r in thesis]
    default = [r for k in g.trajs if (r := g.get("Quadrotor", allocator, k, "default"))]
    flies = sum(not failed(r) for r in default)
    evidence = (
        f"thesis preset (raw Omega^2): {sum(oks)}/{len(oks)} runs fail; "
        f"default preset (Wu = 1/u_max, I-33): {flies}/{len(default)} track"
    )
    return Finding(tuple(oks), evidence, cases=_traj(g))


def _dca_fails_third(robot: str, g: GridRuns) -> Finding | None:
    """Against the claim: ``t3`` where the third does not fail, else the earlier that do."""
    if 3 not in g.trajs or not g.present(robot, "dca"):
        return None
    dca = {k: r for k in g.trajs if (r := g.get(robot, "dca", k))}
    outcome = {k: failed(r) for k, r in dca.items()}
    oks = [outcome[3]] + [not outcome[k] for k in g.trajs if k != 3]
    against = ["t3"] if not outcome[3] else [f"t{k}" for k in g.trajs if k != 3 and outcome[k]]
    others = [k for k in g.trajs if k != 3]
    return Finding(tuple(oks), ", ".join(f"t{k}: RMS {as_float(dca[k]['tracking_rmse']):.3g} m"
                                         f"{' (fails)' if f else ''}"
                                         for k, f in outcome.items()), tuple(against),
                   cases=("t3 fails", *(f"t{k} tracks" for k in others)),
                   core=(True, *(False for _ in others)))  # fmt: skip


def _dca_third_why_not(f: Finding) -> str:
    if "t3" in f.against:
        return "it keeps flying: the tilt-compensated altitude law holds it (I-35, D-05)"
    return (
        f"it fails earlier too ({', '.join(f.against)}): keeping the direction, the DCA "
        "scales the whole PD demand down while the start is out of reach, so it "
        "lags the circle (D-01)"
    )


def _dca_third_why_not_quadrotor(f: Finding) -> str:
    if "t3" in f.against:
        return ("it keeps flying on trajectory 3; the thesis' DCA is lost there "
                "(VCE max 8.2e3), ours is not")  # fmt: skip
    return (
        f"it fails earlier too ({', '.join(f.against)}): with the altitude law as printed "
        "(3.60, the thesis preset, D-07) the height sags on every trajectory under every "
        "allocator (Simplex too) while x and y track, and DCA sags most on trajectory 3; "
        "under I-35's tilt-compensated law (scenario quad_tilt_compensated) DCA tracks all "
        "three"
    )


def _runs(rs: Sequence[Row]) -> str:
    return ", ".join(f"{r['robot']} {r['allocator']} t{r['trajectory']}" for r in rs) or "none"


def _only_simplex_stable(g: GridRuns) -> Finding | None:
    """§4.6 "capable of ... keeping it stable": a claim about instability, so it asks for the
    robot lost (result_rows.FAILED); the runs that fail without being lost are evidence."""
    vehicles = [v for v in ("DiffDrive", "ROV", "Quadrotor") if g.present(v, "simplex")]
    if not vehicles:
        return None
    algs = ("dca", "simplex", "wls", "pdip")
    runs = {a: [r for v in vehicles for r in g.thesis(v, a)] for a in algs}
    lost = {a: [r for r in rs if r["diverged"]] for a, rs in runs.items()}
    off = {a: [r for r in rs if failed(r) and not r["diverged"]] for a, rs in runs.items()}
    oks = [not lost["simplex"]] + [bool(lost[a]) for a in algs if a != "simplex"]
    evidence = "; ".join(f"{a} lost on {_runs(lost[a])}"
                         + (f" (fails without being lost on {_runs(off[a])})" if off[a] else "")
                         for a in algs)  # fmt: skip
    return Finding(tuple(oks), evidence,
                   cases=("Simplex never lost", *(f"{a} lost on one" for a in algs
                                                  if a != "simplex")),
                   core=(True, False, False, False))  # fmt: skip


def _larger_share_deviates(g: GridRuns) -> Finding | None:
    arms = g.thesis("CoopManipulators", "sla")
    if not arms:
        return None
    oks = [as_float(r["lift_1_mean"]) > as_float(r["lift_2_mean"]) for r in arms]
    return Finding(tuple(oks), "; ".join(
        f"t{r['trajectory']}: lift {as_float(r['lift_1_mean']) * 100:.1f} cm vs "
        f"{as_float(r['lift_2_mean']) * 100:.1f} cm" for r in arms),
        cases=tuple(f"t{r['trajectory']}" for r in arms))  # fmt: skip


def _simplex_misses_only_last(g: GridRuns) -> Finding | None:
    """Issue 18: Simplex reaches every Roomba waypoint but the last, per trajectory."""
    runs = {k: r for k in g.trajs if (r := g.get("DiffDrive", "simplex", k))}
    if not runs or any(math.isnan(as_float(r.get("waypoints_reached"))) for r in runs.values()):
        return None
    got = {k: (int(as_float(r["waypoints_reached"])), int(as_float(r["waypoints_total"])))
           for k, r in runs.items()}  # fmt: skip
    oks = [n == total - 1 for n, total in got.values()]
    against = [f"t{k} (misses {total - n})" for k, (n, total) in got.items() if n != total - 1]
    return Finding(tuple(oks), ", ".join(f"t{k}: {n} of {total}" for k, (n, total) in got.items()),
                   tuple(against), cases=tuple(f"t{k}" for k in got))  # fmt: skip


def _waypoints_why_not(f: Finding) -> str:
    return (
        f"{', '.join(f.against)}: the 50 s run (U-02) ends before more than the last; the "
        "report's waypoint table gives every allocator's count"
    )


def _sla_share_at_grasps(g: GridRuns) -> Finding | None:
    """Issue 18: the measured vertical force share of UR5_1 is SLA's 60 % (Fig. 4.32)."""
    arms = [r for r in g.thesis("CoopManipulators", "sla")
            if not math.isnan(as_float(r.get("share_1_mean")))]  # fmt: skip
    if not arms:
        return None
    oks = [abs(as_float(r["share_1_mean"]) - 0.6) <= 0.05 for r in arms]
    return Finding(tuple(oks), "; ".join(
        f"t{r['trajectory']}: measured {as_float(r['share_1_mean']):.2f}, commanded "
        f"{as_float(r['share_1_cmd_mean']):.2f}" for r in arms),
        cases=tuple(f"t{r['trajectory']}" for r in arms))  # fmt: skip


def _box_squeezed(g: GridRuns) -> Finding | None:
    """Issue 18: the box is squeezed after the initial instants (Fig. 4.33a): the mean internal
    force ``h_I,x`` from 1 s on is positive (a necessary condition; agents/run_measures.py)."""
    arms = [r for r in g.thesis("CoopManipulators", "sla")
            if not math.isnan(as_float(r.get("internal_force_mean")))]  # fmt: skip
    if not arms:
        return None
    oks = [as_float(r["internal_force_mean"]) > 0 for r in arms]
    return Finding(tuple(oks), "; ".join(
        f"t{r['trajectory']}: mean h_I,x {as_float(r['internal_force_mean']):.2f} N, largest "
        f"|h_I,x| {as_float(r['internal_force_max']):.2f} N" for r in arms),
        cases=tuple(f"t{r['trajectory']}" for r in arms))  # fmt: skip


# ---------------------------------------------------------------------- the table
#: the claims, in the report's order
CLAIMS: tuple[Claim, ...] = (
    Claim("DCA keeps DE = 0 but has the largest VCE on the Roomba", "§4.2, Tables 4.4-4.6",
          _dca_largest_vce, "the thesis' DCA maxima are a hardware transient (U-04)"),
    Claim("Simplex has the largest direction error (DiffDrive)", "Tables 4.4-4.6",
          partial(_simplex_largest_de, "DiffDrive"), _simplex_why_not),
    Claim("Simplex has the largest direction error (ROV)", "Tables 4.10-4.12",
          partial(_simplex_largest_de, "ROV"), _simplex_why_not),
    Claim("Unmanaged saturation (no allocation) diverges on the quadrotor", "§4.4",
          _unmanaged_diverges,
          "with the altitude law as printed (3.60, the thesis preset, D-07) no run diverges: "
          "the height sags under every allocator (Simplex and DCA too) while x and y track, "
          "so failing here is the law's, not the saturation's; under I-35's tilt-compensated "
          "law (scenario quad_tilt_compensated) no allocation tracks trajectory 1 and "
          "diverges on 2 and 3"),
    Claim("WLSAS fails on the quadrotor", "§4.4", partial(_qp_fails_raw, "wls"), "I-33"),
    Claim("PDIP fails on the quadrotor", "§4.4", partial(_qp_fails_raw, "pdip"), "I-33"),
    Claim("DCA fails on the ROV's third trajectory (and tracks the first two)",
          "§4.3, Table 4.12", partial(_dca_fails_third, "ROV"), _dca_third_why_not),
    Claim("DCA fails on the Quadrotor's third trajectory (and tracks the first two)",
          "§4.4, Table 4.17", partial(_dca_fails_third, "Quadrotor"),
          _dca_third_why_not_quadrotor),
    Claim("Only Simplex keeps every robot stable", "§4.6", _only_simplex_stable,
          "the DCA is never lost either: it fails the ROV's chi_d3 and, with the altitude law "
          "as printed (D-07), the quadrotor's three trajectories by its RMS error, as every "
          "allocator does there (the height sags, Simplex's too), but it stays stable; only "
          "the quadratic programs with the thesis' raw Omega^2 weights lose the quadrotor "
          "(I-33)"),
    Claim("The arm with the larger share (UR5_1, 60 %) deviates more", "§4.5, Fig. 4.31",
          _larger_share_deviates),
    # the quadrotor's runs beyond the grid (agents/quad_readings.py, scenarios quad_*)
    Claim("Simplex tracks all three quadrotor trajectories", "§4.4, Figs. 4.25-4.26",
          quad_claims.simplex_tracks, quad_claims.SIMPLEX_WHY_NOT),
    Claim("WLSAS fails on the quadrotor with each W_v of Fig. 4.27, and PDIP with "
          "gamma = 1e4", "§4.4, Figs. 4.27-4.28", quad_claims.thesis_qp_settings_fail,
          "I-33"),
    Claim("WLSAS with W_v = diag(50, 10, 10, 50) saturates the rotors more than with "
          "diag(5, 2, 2, 2) (trajectory 1)", "§4.4, Fig. 4.28", quad_claims.wv50_saturates_more),
    Claim("Simplex visits every Roomba waypoint except the last one", "§4.2",
          _simplex_misses_only_last, _waypoints_why_not),
    Claim("The end effectors' vertical forces on the box follow SLA's 60/40 sharing policy",
          "§4.5, Fig. 4.32", _sla_share_at_grasps,
          "the commands do (60 %), the forces at the grasps do not: the impedance lifts the two "
          "references by different heights, which the rigid box cannot follow, so the grasp "
          "springs carry the difference (U-32)"),
    Claim("The box is squeezed along the run, except the initial instants", "§4.5, Fig. 4.33a",
          _box_squeezed,
          "the mean internal force is negative (positive squeezes): the grasps pull the box "
          "apart by a few newtons, in the plant of U-23 and U-32"),
)  # fmt: skip


# the ROV's experiments of §4.3 beyond the tables (agents/rov_readings.py, U-31)
from . import rov_readings as _rov  # noqa: E402

CLAIMS += (
    Claim("Without allocation the ROV tracks chi_d1 and goes unstable on chi_d2 and chi_d3",
          "§4.3, Fig. 4.11", _rov.no_allocation_claim, _rov.no_allocation_why_not),
    Claim("ROV PDIP with gamma = 10 gives smaller thrusts and a worse yaw than gamma = 10^3",
          "§4.3, Figs. 4.14-4.16", _rov.pdip_gamma_claim,
          lambda f: f"against: {', '.join(f.against)}"),
    Claim("ROV WLSAS with identity Wv behaves as PDIP (VCE and DE means within 10 %)", "§4.3",
          _rov.wls_identity_claim, lambda f: f"apart: {', '.join(f.against)}"),
)  # fmt: skip


#: how a claim's cases make its verdict (the report's header states it)
VERDICTS = (
    "A claim is *reproduced* when every case of its test holds; *partly reproduced* when "
    "the cases that are its substance hold (for a claim with no such distinction: some "
    "cases hold) and others do not, the verdict naming which hold and which do not; "
    '*not reproduced* when none holds or one of its substantive cases fails ("DCA fails on '
    'the third trajectory" is not reproduced when the third tracks, however the first two '
    "do)."
)


def check_claims(rows: Sequence[Row], claims: Sequence[Claim] = CLAIMS) -> list[Verdict]:
    """Each claim whose runs are in ``rows`` (typed, :mod:`~allocenvs.agents.result_rows`),
    checked."""
    check_typed(rows)
    grid = GridRuns(rows)
    out = []
    for claim in claims:
        finding = claim.test(grid)
        if finding is None:
            continue
        result, half = finding.verdict()
        out.append(Verdict(claim.text, claim.source, result, finding.evidence,
                           claim.explain(finding), half))  # fmt: skip
    return out
