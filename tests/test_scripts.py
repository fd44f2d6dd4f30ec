"""The command-line scripts run end to end (short versions of the long runs)."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from scriptload import load

from allocenvs.allocation import ALLOCATORS


def test_benchmark_allocators_short_run(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    bench = load("benchmark_allocators")
    out = tmp_path / "bench"
    assert bench.main(["--samples", "60", "--output", str(out)]) == 0
    table = capsys.readouterr().out
    for name in ALLOCATORS:
        assert f"| {name} |" in table
    for ref in (
        "pinv+clip",
        "BVLS (lsq_linear)",
        "linprog HiGHS (l1 LP)",
        "raw OSQP condensed",
        "raw OSQP lifted",
    ):
        assert f"| {ref} |" in table
    with open(out.with_suffix(".csv")) as fh:
        rows = list(csv.DictReader(fh))
    assert {r["problem"] for r in rows} == {"quadrotor", "rov", "6x12"}
    assert all(float(r["median_us"]) > 0 for r in rows)
    assert out.with_suffix(".md").read_text().startswith("Median")


def test_benchmark_rejects_tiny_sample_counts() -> None:
    bench = load("benchmark_allocators")
    with pytest.raises(SystemExit):
        bench.main(["--samples", "3"])


def test_evaluate_classical_short_run(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    script = load("evaluate_classical")
    out = tmp_path / "classical"
    argv = ["--env", "DiffDrive-Alloc-v0", "--allocator", "wls", "--allocator", "simplex",
            "--trajectory", "1", "--max-steps", "20", "--output", str(out)]  # fmt: skip
    assert script.main(argv) == 0
    assert "| DiffDrive-Alloc-v0 | default | wls | 1 |" in capsys.readouterr().out
    with open(out.with_suffix(".csv")) as fh:
        rows = list(csv.DictReader(fh))
    assert [r["allocator"] for r in rows] == ["wls", "simplex"]
    assert all(int(r["steps"]) == 20 for r in rows)


def test_benchmark_envs_short_run(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    bench = load("benchmark_envs")
    out = tmp_path / "envs"
    argv = ["--steps", "20", "--frames", "2", "--env", "Quadrotor-Alloc-v0", "--env",
            "CoopManipulators-Alloc-v0", "--output", str(out), "--vector-steps", "30",
            "--vector-n", "2"]  # fmt: skip
    assert bench.main(argv) == 0
    table = capsys.readouterr().out
    # the vector-env table: the quadrotor's rows only (the ids asked for), at N = 2
    assert "| native robot-steps/s | SyncVectorEnv robot-steps/s | native / sync |" in table
    with open(out.with_name("envs_vector.csv")) as fh:
        vrows = list(csv.DictReader(fh))
    assert {(r["env_id"], r["control_dt"], r["N"]) for r in vrows} == {
        ("Quadrotor-Alloc-v0", "0.001", "2"),
        ("Quadrotor-Alloc-v0", "0.02", "2"),
    }
    for r in vrows:
        ratio = float(r["native steps/s"]) / float(r["sync steps/s"])
        assert float(r["native / sync"]) == pytest.approx(ratio, rel=0.06, abs=0.06)
    assert "| Quadrotor-Alloc-v0 | wls | 0.001 |" in table
    assert "| CoopManipulators-Alloc-v0 | sla |" in table
    with open(out.with_suffix(".csv")) as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        assert float(r["real_time_factor"]) > 0
        assert 0.0 <= float(r["allocation_share"]) < 1.0
        assert (r["allocator"] == "raw") == (float(r["allocation_share"]) == 0.0)
        # the reset as a ratio to the same row's step: its milliseconds over the step's
        ratio = float(r["reset_ms"]) * 1e-3 * float(r["steps_per_s"])
        assert float(r["reset_ms"]) > 0 and float(r["reset_in_steps"]) == pytest.approx(ratio)
    assert "| reset (ms) | reset / step |" in table
    assert "render frames/s" in table
    # the same-run numpy reference and the split of each step into its parts
    assert "| × numpy RK4 |" in table and "numpy RK4 reference (12-state rigid body" in table
    assert "| allocation (µs) | plant (µs) | rest (µs) |" in table
    for r in rows:
        assert float(r["vs_numpy_rk4"]) > 0
        assert float(r["plant_us"]) > 0 and float(r["rest_us"]) >= 0
        assert (r["allocator"] == "raw") == (float(r["alloc_us"]) == 0.0)
        parts = float(r["alloc_us"]) + float(r["plant_us"]) + float(r["rest_us"])
        assert parts == pytest.approx(float(r["us_per_step"])) or parts > float(r["us_per_step"])
    # the reference is a rigid body: at rest under its weight, in free fall without thrust
    import numpy as np

    from allocenvs.agents.cli import benchmark_envs as rk4

    x = np.zeros(12)
    hover = np.array([rk4.RK4_MASS * rk4.RK4_GRAVITY, 0.0, 0.0, 0.0])
    assert np.allclose(rk4.numpy_rk4_step(x, hover), x, atol=1e-15)
    for _ in range(1000):  # 1 s
        x = rk4.numpy_rk4_step(x, np.zeros(4))
    assert x[2] == pytest.approx(-0.5 * rk4.RK4_GRAVITY) and x[8] == pytest.approx(-rk4.RK4_GRAVITY)
    # only the rows asked for, steps/s the fastest of --repeats passes
    argv = ["--steps", "10", "--frames", "2", "--env", "ROV-Alloc-v0", "--allocator", "wls",
            "--repeats", "2", "--vector-steps", "0"]  # fmt: skip
    assert bench.main(argv) == 0
    table = capsys.readouterr().out
    assert "native / sync" not in table
    assert "| ROV-Alloc-v0 | wls |" in table and "| ROV-Alloc-v0 | raw |" not in table
