"""Long jobs survive (issue 19): atomic files, resumed runs, failed tasks reported, provenance.

* :func:`~allocenvs.agents.tabular.atomic_writer`: a write that raises leaves the
  old file and no temporary one;
* the reproduction interrupted after some runs and called again runs only the
  others, and its ``results.csv`` and report are those of an uninterrupted call
  (but for the timings); a stored row of another spec or code is run again;
* one run that raises: the others finish, their rows are kept, the job names the
  failed run and exits 1; the next call runs only that one;
* the git commit and dirty flag, checked in throwaway repositories.
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
import shutil
import subprocess
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import pytest
from scriptload import load

import allocenvs.agents.reproduce as reproduce_module
from allocenvs.agents.executor import LocalExecutor, TasksFailed
from allocenvs.agents.provenance import code_fingerprint, git_revision, provenance_line
from allocenvs.agents.reproduce import grid, reproduce
from allocenvs.agents.runs import RunResult, RunSpec, run
from allocenvs.agents.tabular import atomic_write_text, write_csv

#: a small quick grid: three runs of the Roomba, under a second each
SUBSET: dict[str, Any] = {
    "robots": ["DiffDrive-Alloc-v0"],
    "allocators": ["none", "wls", "dca"],
    "trajectories": [1],
    "presets": ["thesis"],
    "quick": True,
    "questions": False,
    "figures": False,
}


# ------------------------------------------------------------------ atomic files
def test_a_write_that_fails_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "t.csv"
    write_csv([{"a": 1, "b": "x"}], path)
    assert path.read_text().splitlines() == ["a,b", "1,x"]
    mode = path.stat().st_mode & 0o777
    umask = os.umask(0o022)
    os.umask(umask)
    assert mode == 0o666 & ~umask  # as open() would have made it, not mkstemp's 0600
    with pytest.raises(ValueError, match="dict contains fields not in fieldnames"):
        write_csv([{"a": 2, "b": "y"}, {"c": 3}], path)  # fails after the first row
    assert path.read_text().splitlines() == ["a,b", "1,x"]
    assert sorted(p.name for p in path.parent.iterdir()) == ["t.csv"]
    atomic_write_text(path, "new\n")
    assert path.read_text() == "new\n"


# ------------------------------------------------------------------ executors
class Counting:
    """An in-process executor that records what it ran and stops (as if killed) after ``stop``."""

    def __init__(self, stop: int | None = None) -> None:
        self.stop = stop
        self.ran: list[str] = []
        self.workers = 1

    def map(
        self, fn: Callable[[Any], Any], tasks: Sequence[Any], desc: str = ""
    ) -> Iterator[tuple[Any, Any]]:
        for task in tasks:
            if self.stop is not None and len(self.ran) == self.stop:
                raise KeyboardInterrupt  # the job dies here: nothing after this is written
            self.ran.append(task.label)
            yield task, fn(task)

    def close(self) -> None:
        pass


def _csv_without_wall(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        del r["wall_s"]
    return rows


def _report_without_timings(path: Path) -> str:
    text = path.read_text()
    text = re.sub(r"took \S+ s and all runs \S+ s", "took T", text)
    text = re.sub(r"  \d+ of the \d+ runs were kept from an earlier call[^\n]*", "", text)
    # the last column of the per-run tables is the wall time
    return re.sub(r"\| [^|\n]+ \|\n", "| wall |\n", text)


def test_an_interrupted_reproduction_resumes_without_redoing_runs(tmp_path: Path) -> None:
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    specs = grid(*(SUBSET[k] for k in ("robots", "allocators", "trajectories", "presets")),
                 quick=True)  # fmt: skip
    labels = sorted(s.label for s in specs)
    assert len(labels) == 3
    first = Counting()
    reproduce(whole, executor=first, **SUBSET)
    assert sorted(first.ran) == labels
    killed = Counting(stop=2)
    with pytest.raises(KeyboardInterrupt):
        reproduce(cut, executor=killed, **SUBSET)
    assert not (cut / "results.csv").exists()
    assert sorted(p.stem for p in (cut / "rows").glob("*.json")) == sorted(killed.ran)
    again = Counting()
    timings = reproduce(cut, executor=again, **SUBSET)
    assert again.ran == sorted(set(labels) - set(killed.ran))  # only the run not done
    assert timings["reused_runs"] == 2
    assert _csv_without_wall(cut / "results.csv") == _csv_without_wall(whole / "results.csv")
    # the reused rows' cells are the very cells: the CSV text, wall_s aside, is the same
    assert _report_without_timings(cut / "report.md") == _report_without_timings(
        whole / "report.md"
    )
    assert "2 of the 3 runs were kept from an earlier call" in (cut / "report.md").read_text()
    # a third call runs nothing; --fresh (fresh=True) runs everything again
    idle = Counting()
    reproduce(cut, executor=idle, **SUBSET)
    assert idle.ran == []
    fresh = Counting()
    reproduce(cut, executor=fresh, fresh=True, **SUBSET)
    assert sorted(fresh.ran) == labels


def test_rows_of_another_spec_or_code_or_without_their_log_are_run_again(tmp_path: Path) -> None:
    reproduce(tmp_path, executor=Counting(), **SUBSET)
    a, b, c = sorted((tmp_path / "rows").glob("*.json"))
    record = json.loads(a.read_text())
    record["spec"]["seed"] = 7  # another spec under the same label
    a.write_text(json.dumps(record))
    record = json.loads(b.read_text())
    record["code_sha256"] = "0" * 64  # made by other code
    b.write_text(json.dumps(record))
    (tmp_path / "logs" / f"{c.stem}.npz").unlink()  # its log lost
    again = Counting()
    reproduce(tmp_path, executor=again, **SUBSET)
    assert sorted(again.ran) == sorted(p.stem for p in (a, b, c))
    (tmp_path / "rows" / a.name).write_text('{"format": 1, "spec": ')  # a cut-off record
    once_more = Counting()
    reproduce(tmp_path, executor=once_more, **SUBSET)
    assert once_more.ran == [a.stem]


def _collect(workers: int) -> tuple[dict[float, float], TasksFailed]:
    ex = LocalExecutor(workers)
    got: dict[float, float] = {}
    with pytest.raises(TasksFailed) as info:
        for task, result in ex.map(math.sqrt, [4.0, -1.0, 9.0, 16.0]):
            got[task] = result
    ex.close()
    return got, info.value


@pytest.mark.parametrize("workers", [1, 2])
def test_the_other_tasks_finish_and_the_failed_one_is_named(workers: int) -> None:
    got, failed = _collect(workers)
    assert got == {4.0: 2.0, 9.0: 3.0, 16.0: 4.0}
    assert [f.task for f in failed.failures] == [-1.0] and failed.done == 3
    assert failed.failures[0].error == "ValueError: math domain error"
    assert "1 of 4 tasks failed (3 finished):\n  -1.0: ValueError: math domain error" == str(failed)


def test_a_run_that_raises_is_named_and_the_others_are_kept(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = "DiffDrive_thesis_wls_t1_grid"

    def flaky(spec: RunSpec) -> RunResult:
        if spec.label == bad:
            raise RuntimeError("a bug in one run")
        return run(spec)

    monkeypatch.setattr(reproduce_module, "run", flaky)
    argv = ["--out", str(tmp_path), "--quick", "--robots", "DiffDrive", "--allocators", "none",
            "wls", "dca", "--trajectories", "1", "--preset", "thesis", "--no-questions",
            "--no-figures", "--workers", "1"]  # fmt: skip
    assert load("reproduce").main(argv) == 1
    err = capsys.readouterr().err
    assert f"{bad}: RuntimeError: a bug in one run" in err and "1 of 3 tasks failed" in err
    assert sorted(p.stem for p in (tmp_path / "rows").glob("*.json")) == [
        "DiffDrive_thesis_dca_t1_grid",
        "DiffDrive_thesis_none_t1_grid",
    ]
    assert not (tmp_path / "results.csv").exists()  # no table with a run missing
    monkeypatch.setattr(reproduce_module, "run", run)  # the bug fixed: only that run again
    again = Counting()
    reproduce(tmp_path, executor=again, **SUBSET)
    assert again.ran == [bad]
    assert len(_csv_without_wall(tmp_path / "results.csv")) == 3


# ------------------------------------------------------------------ provenance
def _git(repo: Path, *args: str) -> str:
    done = subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True,
                          check=True)  # fmt: skip
    return done.stdout.strip()


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_git_revision_of_a_checkout_clean_dirty_and_untracked(tmp_path: Path) -> None:
    repo = tmp_path / "repo"
    repo.mkdir()
    _git(repo, "init", "-q")
    src = repo / "mod.py"
    src.write_text("x = 1\n")
    _git(repo, "add", "mod.py")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "one")
    head = _git(repo, "log", "-1", "--format=%H")
    assert re.fullmatch(r"[0-9a-f]{40}", head)
    assert git_revision(src) == {"git_commit": head, "git_dirty": False}
    (repo / "notes.txt").write_text("untracked files do not make it dirty\n")
    assert git_revision(src) == {"git_commit": head, "git_dirty": False}
    src.write_text("x = 2\n")
    assert git_revision(src) == {"git_commit": head, "git_dirty": True}
    assert provenance_line(git_revision(src)) == (
        f"Code revision: git `{head}` (with uncommitted changes)."
    )
    # a file the checkout does not track (a wheel inside someone's repository) is no revision
    assert git_revision(repo / "notes.txt") == {"git_commit": None, "git_dirty": None}


def test_git_revision_outside_a_checkout_or_without_git(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    loose = tmp_path / "loose.py"
    loose.write_text("")
    assert git_revision(loose) == {"git_commit": None, "git_dirty": None}
    monkeypatch.setattr(shutil, "which", lambda name: None)  # git missing
    assert git_revision() == {"git_commit": None, "git_dirty": None}
    assert provenance_line() == "Code revision: unknown (not run from a git checkout)."


def test_code_fingerprint_sees_every_byte_and_follows_links(tmp_path: Path) -> None:
    import hashlib

    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "a.py").write_text("a = 1\n")
    (pkg / "sub" / "b.yml").write_text("b: 2\n")
    (pkg / "__pycache__").mkdir()
    (pkg / "__pycache__" / "a.cpython.pyc").write_bytes(b"\0")
    expected = hashlib.sha256()  # by hand: length-prefixed path, then length-prefixed bytes
    for rel, data in ((b"a.py", b"a = 1\n"), (b"sub/b.yml", b"b: 2\n")):
        expected.update(len(rel).to_bytes(8, "little") + rel + len(data).to_bytes(8, "little"))
        expected.update(data)
    assert code_fingerprint(pkg) == expected.hexdigest()
    linked = tmp_path / "linked"
    linked.mkdir()
    (linked / "a.py").write_text("a = 1\n")
    os.symlink(pkg / "sub", linked / "sub")  # as allocenvs/agents -> ../agents in a checkout
    assert code_fingerprint(linked) == code_fingerprint(pkg)
    (pkg / "a.py").write_text("a = 2\n")
    assert code_fingerprint(pkg) != code_fingerprint(linked)
    with pytest.raises(ValueError, match="root must be a folder"):
        code_fingerprint(tmp_path / "none")


@pytest.mark.slow  # a local Ray takes ~10 s to start
def test_ray_runs_again_a_task_whose_worker_died_but_not_one_that_raised(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    from allocenvs.agents.executor import RAY_MAX_RETRIES, RayExecutor

    assert RAY_MAX_RETRIES >= 1

    def task(name: str) -> str:  # nested: Ray pickles it by value
        import os
        from pathlib import Path

        tries = Path(tmp_path) / f"{name}.tries"
        with open(tries, "a") as fh:
            fh.write("x")
        if name == "dies" and len(tries.read_text()) == 1:
            os._exit(1)  # the worker process dies mid-task, the first time only
        if name == "raises":
            raise ValueError("a bug")
        return f"{name} ok"

    ex = RayExecutor("local", num_cpus=1)
    got: dict[str, str] = {}
    try:
        with pytest.raises(TasksFailed) as info:
            for name, result in ex.map(task, ["dies", "raises", "fine"]):
                got[name] = result
    finally:
        ex.close()
    assert got == {"dies": "dies ok", "fine": "fine ok"}
    assert (tmp_path / "dies.tries").read_text() == "xx"  # run again after its worker died
    assert (tmp_path / "raises.tries").read_text() == "x"  # an exception is not retried
    assert [f.task for f in info.value.failures] == ["raises"]
    assert "ValueError" in info.value.failures[0].error and "a bug" in info.value.failures[0].error


def _die_once(marker: str) -> str:
    """A task whose worker process dies the first time it runs (a module function: spawn
    workers import it)."""
    path = Path(marker)
    if not path.exists():
        path.write_text("died")
        os._exit(1)
    return path.name


def test_the_tasks_of_a_dead_worker_run_again_in_a_new_pool(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ex = LocalExecutor(2)
    tasks = [str(tmp_path / f"{k}.marker") for k in range(3)]
    for t in tasks[1:]:
        Path(t).write_text("")  # these run normally; the first kills its worker once
    got = dict(ex.map(_die_once, tasks))
    ex.close()
    assert got == {t: Path(t).name for t in tasks}
    assert "a worker process died" in capsys.readouterr().err
    never = LocalExecutor(2, max_retries=0)  # no retries: the lost tasks are failures
    (tmp_path / "again.marker").unlink(missing_ok=True)
    with pytest.raises(TasksFailed, match="BrokenProcessPool"):
        list(never.map(_die_once, [str(tmp_path / "again.marker"), tasks[1]]))
    never.close()
    with pytest.raises(ValueError, match="max_retries must be a non-negative integer"):
        LocalExecutor(2, max_retries=-1)
