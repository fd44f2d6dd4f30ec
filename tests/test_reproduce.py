"""The main job, ``scripts/reproduce.py --quick``, end to end, and what must hold at any horizon.

The quick run has short horizons, so its numbers are not the dissertation's;
what is checked here holds for any horizon: the outputs' structure, DCA's
direction error where the origin is inside the actuator box, every logged
command within its limits, ``vce = ||nu_d - B u||`` recomputed from the logs,
and a dead actuator held at its collapsed bound when the allocator is told.
"""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from scriptload import load

from allocenvs.agents.claims import check_claims
from allocenvs.agents.executor import LocalExecutor
from allocenvs.agents.reproduce import GRID_ALLOCATORS, ROV_FAULT, grid
from allocenvs.agents.reproduction_report import write_reproduction_report
from allocenvs.agents.result_rows import failure, read_results
from allocenvs.agents.runs import run
from allocenvs.agents.thesis import ALGORITHMS, TABLES

ROOT = Path(__file__).resolve().parents[1]
COLUMNS = ["robot", "preset", "allocator", "trajectory", "vce_max", "vce_mean", "de_max",
           "de_mean", "tracking_rmse", "diverged", "wall_s"]  # fmt: skip


def _script() -> ModuleType:
    return load("reproduce")


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int | BaseException]:
    """The quick job, run once for the module: its folder and its exit code (or its error).

    The fixture itself never fails: :func:`test_quick_job_completes` reports a
    failed run once, and the tests that read its outputs are skipped then, instead
    of each erroring on the same cause.
    """
    out = tmp_path_factory.mktemp("reproduce")
    try:
        outcome: int | BaseException = _script().main(
            ["--quick", "--out", str(out), "--workers", "2"]
        )
    except Exception as exc:  # reported by test_quick_job_completes
        outcome = exc
    return out, outcome


@pytest.fixture
def quick(quick_run: tuple[Path, int | BaseException]) -> Path:
    out, outcome = quick_run
    if outcome != 0:
        pytest.skip(f"the quick job did not complete ({outcome!r}): see test_quick_job_completes")
    return out


def test_quick_job_completes(quick_run: tuple[Path, int | BaseException]) -> None:
    _, outcome = quick_run
    if isinstance(outcome, BaseException):
        raise outcome
    assert outcome == 0


def _rows(out: Path) -> list[dict[str, str]]:
    with open(out / "results.csv") as fh:
        return list(csv.DictReader(fh))


def _log(out: Path, robot: str, preset: str, allocator: str, traj: int, scenario: str = "grid"):
    with np.load(out / "logs" / f"{robot}_{preset}_{allocator}_t{traj}_{scenario}.npz") as d:
        return {k: d[k] for k in d.files}


def test_outputs_have_the_contracted_structure(quick: Path) -> None:
    rows = _rows(quick)
    assert set(COLUMNS) <= set(rows[0])
    grid_rows = [r for r in rows if r["scenario"] == "grid"]
    expected = {(robot.split("-Alloc-")[0], p, a, str(k))
                for robot, names in GRID_ALLOCATORS.items() for a in names
                for p in ("thesis", "default") for k in (1, 2, 3)}  # fmt: skip
    assert {
        (r["robot"], r["preset"], r["allocator"], r["trajectory"]) for r in grid_rows
    } == expected
    for r in rows:
        assert r["diverged"] in ("True", "False")
        assert float(r["wall_s"]) > 0
    scenarios = {r["scenario"] for r in rows}
    assert {"linf", "fault_known", "fault_unknown", "gains_x0.5", "gains_x2"} <= scenarios
    report = (quick / "report.md").read_text()
    for number in TABLES:
        assert f"### Table {number}:" in report
    for phrase in ("DCA keeps DE = 0", "Simplex has the largest direction error",
                   "Unmanaged saturation", "fails on the quadrotor", "Only Simplex",
                   "larger share", "l-infinity", "Actuator fault on the ROV",
                   "Actuator fault on the Quadrotor", "well-posed weights", "gains"):  # fmt: skip
        assert phrase in report, phrase
    assert re.search(r"\| (reproduced|not reproduced) \|", report)
    for robot in ("DiffDrive", "ROV", "Quadrotor", "CoopManipulators"):
        assert (quick / "figures" / f"{robot}_summary.png").stat().st_size > 1000
        assert list((quick / "figures").glob(f"{robot}_paths_t*.png"))
        assert list((quick / "figures").glob(f"{robot}_*_virtual.png"))
        assert list((quick / "figures").glob(f"{robot}_*_actuators.png"))


def test_logs_obey_what_holds_at_any_horizon(quick: Path) -> None:
    checked = 0
    for path in sorted((quick / "logs").glob("*.npz")):
        with np.load(path) as d:
            log = {k: d[k] for k in d.files}
        u, lo, hi = log["u"], log["u_min"], log["u_max"]
        assert np.all(u >= lo) and np.all(u <= hi), path.name
        nu = np.einsum("kij,kj->ki", log["B"], u)
        np.testing.assert_allclose(nu, log["nu"], rtol=1e-9, atol=1e-9)
        vce = np.linalg.norm(log["nu_d"] - nu, axis=1)
        np.testing.assert_allclose(log["vce"], vce, rtol=1e-9, atol=1e-9 * (1 + vce.max()))
        checked += 1
    assert checked > 200


@pytest.mark.parametrize("robot", ["DiffDrive", "ROV"])
def test_dca_keeps_the_direction_where_the_origin_is_inside_the_box(
    quick: Path, robot: str
) -> None:
    """0 inside the box (the Roomba's and the ROV's thrusters): DE = 0 at every sample."""
    for preset in ("thesis", "default"):
        for k in (1, 2, 3):
            log = _log(quick, robot, preset, "dca", k)
            assert np.all(log["u_min"] < 0) and np.all(log["u_max"] > 0)
            assert log["de"].max() < 1e-9


def test_a_dead_thruster_is_held_at_its_collapsed_bound_when_the_allocator_knows(
    quick: Path,
) -> None:
    t_f = ROV_FAULT[1]  # the quick run's fault time
    for name in ("none", "dca", "simplex", "wls", "pdip", "linf"):
        known = _log(quick, "ROV", "thesis", name, 1, "fault_known")
        after = known["t"] >= t_f
        assert after.any() and np.all(known["u_max"][after, 0] == 0.0)
        # the allocator's own command is exactly the collapsed bound (not just clipped to it)
        np.testing.assert_array_equal(known["u"][after, 0], 0.0)
    unknown = _log(quick, "ROV", "thesis", "wls", 1, "fault_unknown")
    assert np.all(unknown["u"][unknown["t"] >= t_f, 0] == 0.0)  # the plant clips it anyway


def test_the_executors_give_identical_rows() -> None:
    """The same small grid in this process, in 2 processes and as local Ray tasks."""
    specs = grid(["DiffDrive-Alloc-v0", "Quadrotor-Alloc-v0"], ["wls", "dca"], [1], ["thesis"],
                 quick=True)  # fmt: skip

    def rows(executor: object) -> dict[str, dict[str, object]]:
        out = {}
        for spec, res in executor.map(run, specs):  # type: ignore[attr-defined]
            out[spec.label] = {k: ("nan" if isinstance(v, float) and math.isnan(v) else v)
                               for k, v in res.row.items() if k != "wall_s"}  # fmt: skip
        executor.close()  # type: ignore[attr-defined]
        return out

    serial = rows(LocalExecutor(1))
    assert rows(LocalExecutor(2)) == serial
    pytest.importorskip("ray")
    from allocenvs.agents.executor import RayExecutor

    assert rows(RayExecutor("local", num_cpus=2)) == serial


def test_thesis_numbers_are_the_tables_own() -> None:
    """allocenvs.agents.thesis against the verbatim quote of the tables (docs/thesis_tables.txt).

    Where the dissertation's text is at hand (``ALLOCENVS_DISSERTATION`` or the path next
    to the project), every quoted row is also found in it.
    """
    quoted: dict[str, dict[str, tuple[float, ...]]] = {}
    table = None
    lines = (ROOT / "docs" / "thesis_tables.txt").read_text().splitlines()
    for line in lines:
        m = re.match(r"Table (4\.\d+):", line)
        if m:
            table = m.group(1)
            quoted[table] = {}
        elif table and "\t" in line:
            name, *values = line.split("\t")
            quoted[table][name] = tuple(float(v) for v in values)
    assert set(quoted) == set(TABLES)
    for number, t in TABLES.items():
        assert set(t.rows) == set(quoted[number])
        for alg, values in t.rows.items():
            assert values == pytest.approx(quoted[number][alg], rel=1e-12), (number, alg)
            assert alg in ALGORITHMS
    assert TABLES["4.12"].rows["DCA"][0] == 1.30e3 and TABLES["4.17"].rows["Simplex"][1] == 0.13


def test_thesis_tables_are_quoted_verbatim_from_the_dissertation() -> None:
    """Every quoted row of docs/thesis_tables.txt is a line of the dissertation's text.

    The text is not part of the repository: it is read from ``ALLOCENVS_DISSERTATION``
    or from ``../shared/reference/dissertation.txt`` beside the checkout (where the
    project's CI has it).  Without it the test is skipped, and says so in the summary.
    """
    import os

    text = Path(os.environ.get("ALLOCENVS_DISSERTATION", ROOT.parent / "shared" / "reference" /
                               "dissertation.txt"))  # fmt: skip
    if not text.exists():
        pytest.skip(f"the dissertation's text is not at {text} (set ALLOCENVS_DISSERTATION)")
    body = text.read_text()
    lines = (ROOT / "docs" / "thesis_tables.txt").read_text().splitlines()
    quoted = [line for line in lines if "\t" in line or line.startswith("Table 4.")]
    assert sum(line.startswith("Table 4.") for line in quoted) == len(TABLES)
    for line in quoted:
        assert line in body, line


def test_quick_report_timings_are_recorded(quick: Path) -> None:
    import json

    timings = json.loads((quick / "timings.json").read_text())
    assert timings["workers"] == 2 and timings["grid_runs"] == 186
    assert all(math.isfinite(timings[k]) for k in ("grid_s", "all_runs_s", "total_s"))


def test_short_robot_names_and_the_registry_name_pinv_select_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`--robots ROV` is `ROV-Alloc-v0`; `--allocators pinv` is the grid's `none` (its alias);
    each stage says so on standard error as it starts, not only the last line."""
    argv = ["--quick", "--robots", "DiffDrive", "--allocators", "pinv", "dca",
            "--trajectories", "1", "--no-questions", "--no-figures", "--workers", "1",
            "--out", str(tmp_path)]  # fmt: skip
    assert _script().main(argv) == 0
    err = capsys.readouterr().err
    assert "reproduce: 4 runs (4 in the grid), workers: 1" in err
    assert "reproduce: runs done in" in err and "reproduce: report" in err
    rows = _rows(tmp_path)
    picked = {(r["robot"], r["allocator"]) for r in rows}
    assert picked == {("DiffDrive", "none"), ("DiffDrive", "dca")}
    for bad in (["--robots", "Roomba"], ["--workers", "0"]):
        with pytest.raises(SystemExit):
            _script().main([*bad, "--out", str(tmp_path)])


def test_help_says_the_whole_sentence(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        _script().main(["--help"])
    assert "the open questions answered. The project's main job." in capsys.readouterr().out


# --------------------------------------------------------------- report and claims
def test_the_report_from_results_csv_is_the_report_from_the_runs(
    quick: Path, tmp_path: Path
) -> None:
    """results.csv read back typed gives report.md byte for byte as the runs' own rows did."""
    import json

    (tmp_path / "figures").symlink_to(quick / "figures")
    rows = read_results(quick / "results.csv")
    assert all(type(r["diverged"]) is bool and type(r["vce_mean"]) is float for r in rows)
    timings = json.loads((quick / "timings.json").read_text())
    path = write_reproduction_report(tmp_path, rows, timings, quick=True)
    assert path.read_text() == (quick / "report.md").read_text()


def _run(robot: str, allocator: str, k: int, **scores: object) -> dict[str, object]:
    row: dict[str, object] = {"robot": robot, "preset": "thesis", "allocator": allocator,
                              "trajectory": k, "scenario": "grid", "vce_max": 1.0,
                              "vce_mean": 0.5, "de_max": 0.0, "de_mean": 0.0,
                              "tracking_rmse": 0.1, "diverged": False}  # fmt: skip
    return {**row, **scores}


def test_claims_on_rows_whose_answers_are_known() -> None:
    """The Roomba's claims on planted numbers, each verdict worked out by hand from them."""
    rows = [
        _run("DiffDrive", "dca", 1, vce_max=2.0), _run("DiffDrive", "dca", 2, vce_max=2.0,
                                                       de_max=1e-3, diverged=True),
        _run("DiffDrive", "simplex", 1, de_mean=0.3), _run("DiffDrive", "simplex", 2, de_mean=0.1),
        _run("DiffDrive", "wls", 1, vce_max=1.5, de_mean=0.1),
        _run("DiffDrive", "wls", 2, vce_max=1.5, de_mean=0.05),
        _run("DiffDrive", "pdip", 1, vce_max=0.5, de_mean=0.2),
        _run("DiffDrive", "pdip", 2, vce_max=0.5, de_mean=0.4),
    ]  # fmt: skip
    dca, simplex, stable = check_claims(rows)  # only the claims whose runs are there
    assert (dca.text, dca.where, dca.result) == (
        "DCA keeps DE = 0 but has the largest VCE on the Roomba", "§4.2, Tables 4.4-4.6",
        "partly reproduced")  # fmt: skip
    assert dca.evidence == ("t1: DCA DE max 0e+00, VCE max 2.00 vs at most 1.50; "
                            "t2: DCA DE max 1e-03, VCE max 2.00 vs at most 1.50")  # fmt: skip
    assert dca.reason == "the thesis' DCA maxima are a hardware transient (U-04)"
    assert (simplex.text, simplex.result) == (
        "Simplex has the largest direction error (DiffDrive)",
        "partly reproduced",
    )
    assert (
        simplex.evidence
        == "t1: Simplex DE mean 0.30, pdip 0.20; t2: Simplex DE mean 0.10, pdip 0.40"
    )
    assert simplex.reason.startswith("larger DE for t2 (pdip): with every thruster saturated")
    assert (stable.text, stable.result) == ("Only Simplex keeps every robot stable",
                                            "partly reproduced")  # fmt: skip
    assert stable.half == ("holds: Simplex never lost, dca lost on one; "
                           "not: wls lost on one, pdip lost on one")  # fmt: skip
    assert simplex.half == "holds: t1; not: t2" and dca.half == "holds: t1; not: t2"
    assert stable.evidence == ("dca lost on DiffDrive dca t2; simplex lost on none; "
                               "wls lost on none; pdip lost on none")  # fmt: skip
    rows[2]["de_mean"] = rows[3]["de_mean"] = 0.5  # now Simplex's DE is the largest on both
    assert check_claims(rows)[1].result == "reproduced" and check_claims(rows)[1].reason == ""
    rows[3]["tracking_rmse"] = 1.5  # Simplex on t2 off its task, but not lost: still stable
    assert failure(rows[3]) == "RMS 1.5 m > 1 m" and failure(rows[1]) == "lost"
    assert failure(rows[0]) == ""
    assert check_claims(rows)[2].result == "partly reproduced"
    assert "simplex lost on none (fails without being lost on DiffDrive simplex t2)" in (
        check_claims(rows)[2].evidence)  # fmt: skip
    rows[3]["diverged"] = True  # Simplex lost: "only Simplex" cannot hold
    assert check_claims(rows)[2].result == "not reproduced"
    rows[3]["tracking_rmse"], rows[3]["diverged"] = 0.1, False
    rows[4]["diverged"] = rows[7]["diverged"] = True  # WLS on t1 and PDIP on t2 lost as well
    stable = check_claims(rows)[2]
    assert (stable.result, stable.reason) == ("reproduced", "")
    assert stable.evidence == ("dca lost on DiffDrive dca t2; simplex lost on none; wls lost "
                               "on DiffDrive wls t1; pdip lost on DiffDrive pdip t2")  # fmt: skip


@pytest.mark.parametrize(
    ("rmse", "result", "reason"),
    [
        ((0.1, 0.2, 5.0), "reproduced", ""),
        # the third tracks: the claim's substance fails, however the first two do
        ((0.1, 0.2, 0.3), "not reproduced", "it keeps flying"),
        (
            (5.0, 0.2, 5.0),
            "partly reproduced",
            "it fails earlier too (t1): with the altitude law as printed",
        ),
        ((5.0, 5.0, 0.3), "not reproduced", "it keeps flying"),
    ],
)
def test_the_third_trajectory_claim_explains_which_way_it_fails(
    rmse: tuple[float, float, float], result: str, reason: str
) -> None:
    """DCA on the quadrotor: fails on 3 (RMS above 1 m), tracks 1 and 2, or which not; a
    partial verdict names the half that holds."""
    rows = [_run("Quadrotor", "dca", k + 1, tracking_rmse=e) for k, e in enumerate(rmse)]
    (verdict,) = check_claims(rows)
    assert (
        verdict.text == "DCA fails on the Quadrotor's third trajectory (and tracks the first two)"
    )
    assert verdict.where == "§4.4, Table 4.17" and verdict.result == result
    assert verdict.reason.startswith(reason)
    assert verdict.evidence.startswith(f"t1: RMS {rmse[0]:.3g} m")
    if result == "partly reproduced":
        assert verdict.half == "holds: t3 fails, t2 tracks; not: t1 tracks"
        assert verdict.shown == f"partly reproduced ({verdict.half})"
    else:
        assert verdict.half == "" and verdict.shown == result


def test_rows_read_as_text_are_refused(quick: Path, tmp_path: Path) -> None:
    """Rows straight from csv.DictReader ("False" is a true string) are not judged."""
    rows = _rows(quick)
    with pytest.raises(TypeError, match="rows must be typed"):
        check_claims(rows)
    with pytest.raises(TypeError, match="rows must be typed"):
        write_reproduction_report(tmp_path, rows, {}, quick=True)


def test_quick_run_has_the_rov_readings_and_their_section(quick: Path) -> None:
    """The ROV's readings (U-31) run in --quick: every reading x algorithm x circle, the
    steady-lap columns (NaN for the other robots, and for 1 s runs that end before the
    first lap), the report's section with the lap floor and the closest-reading rule."""
    from allocenvs.agents.rov_readings import EXPERIMENTS, READINGS

    rows = read_results(quick / "results.csv")
    have = {(r["scenario"], r["allocator"], r["trajectory"]) for r in rows
            if str(r["scenario"]).startswith("rov_")}  # fmt: skip
    want = {(n, a, str(k)) for n in READINGS for a in ("dca", "simplex", "wls", "pdip")
            for k in (1, 2, 3)}  # fmt: skip
    want |= {(n, a, str(k)) for n, (a, _) in EXPERIMENTS.items() for k in (1, 2, 3)}
    assert have == want
    for r in rows:
        assert math.isnan(r["vce_max_laps"])  # 1 s runs: the first lap takes 15.7 s
        assert math.isnan(r["psi_rmse"]) == (r["robot"] != "ROV")
    report = (quick / "report.md").read_text()
    for phrase in ("## The ROV's readings", "Lap floor (max / mean, N)",
                   "Which reading comes closest", "Without allocation the ROV", "gamma = 10",
                   "identity Wv"):  # fmt: skip
        assert phrase in report, phrase


def test_issue18_measures_scenarios_sections_and_figures_in_the_quick_run(quick: Path) -> None:
    """The roomba_ scenarios run, the per-step columns are filled where they apply, and the
    report's sections and the arms' figures are written (agents/chapter4_experiments.py)."""
    rows = _rows(quick)
    scenarios = {r["scenario"] for r in rows}
    assert {"roomba_odometry", "roomba_lp_highs-ds", "roomba_lp_highs-ipm"} <= scenarios
    for r in rows:
        assert (r["waypoints_total"] != "nan") == (r["robot"] == "DiffDrive"), r
        assert (r["share_1_mean"] != "nan") == (r["robot"] == "CoopManipulators"), r
        assert float(r["u_tv_rate"]) >= 0.0
    report = (quick / "report.md").read_text()
    for phrase in ("The arms' forces, internal force and joint torques", "waypoints reached",
                   "The Roomba's two gaps", "does it stop the l1 LP's vertex oscillation",
                   "Simplex visits every Roomba waypoint", "SLA's 60/40"):  # fmt: skip
        assert phrase in report, phrase
    for name in ("CoopManipulators_forces.png", "CoopManipulators_growth.png"):
        assert (quick / "figures" / name).stat().st_size > 1000
