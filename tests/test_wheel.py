"""The wheel: what ``pip install allocenvs`` gets, without a checkout, beside openai-agents.

The wheel and the sdist are built (``python -m build``: the sdist, then the wheel
from the sdist) from a copy of the checkout's files (tracked and untracked, not
ignored: no stale build folders or egg-info).  The wheel's file list is checked,
then the wheel is installed into a fresh venv outside the checkout together with
``openai-agents`` 0.24.0 (whose top-level package is ``agents``), and the console
command runs there from a folder outside the checkout: a narrow ``reproduce
--quick`` (the full one is slow-marked; test_reproduce runs it from the checkout),
a tiny ``train``, and an env step from a read-only install (numba's cache falls
back, allocenvs/core/jit.py).

The fresh venv is cheap: openai-agents and its dependencies are installed into it
from the package index, the wheel with ``--no-deps``; the wheel's own dependencies
(``allocenvs[rl]``'s: numpy, numba, torch, stable-baselines3, ...) are the project
venv's, seen through a ``.pth`` file that names a folder of links to exactly those
distributions (never the checkout's ``allocenvs`` or its editable-install finder,
which only a processed ``.pth`` would install).  Needs the package index (CI has it).
"""

from __future__ import annotations

import ast
import ctypes
import email.parser
import importlib.metadata as md
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import textwrap
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
OPENAI_AGENTS = "openai-agents==0.24.0"
#: the extras whose dependencies the fresh venv sees (train needs rl)
EXTRAS = ("rl",)
#: the narrow reproduction CI runs (a grid row of one robot, figures and report included)
NARROW = ["--robots", "DiffDrive", "--trajectories", "1", "--allocators", "pinv",
          "--no-questions", "--workers", "1"]  # fmt: skip
#: environment variables of the test process a child must not inherit
INHERITED_NOT = re.compile(r"COVERAGE_|PYTHONPATH$|PYTHONHOME$|PYTHONSTARTUP$|NUMBA_|VIRTUAL_ENV$")


def _version() -> str:
    """``allocenvs.__version__`` as the source says it, read as setuptools reads it."""
    tree = ast.parse((ROOT / "allocenvs" / "__init__.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__version__" for t in node.targets
        ):
            return str(ast.literal_eval(node.value))
    raise AssertionError("allocenvs/__init__.py assigns no __version__")


def _env(**extra: str) -> dict[str, str]:
    """The test process's environment without coverage's and Python's path settings."""
    env = {k: v for k, v in os.environ.items() if not INHERITED_NOT.match(k)}
    env.update(extra)
    return env


def _run(cmd: list[str | Path], **kwargs: Any) -> subprocess.CompletedProcess[str]:
    out = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kwargs)
    assert out.returncode == 0, (
        f"{' '.join(map(str, cmd))} exited {out.returncode}\n"
        f"stdout:\n{out.stdout[-3000:]}\nstderr:\n{out.stderr[-5000:]}"
    )
    return out


# ------------------------------------------------------------------ the build
def _source_files() -> list[str]:
    """The checkout's files that a clean clone of the working tree would have."""
    out = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT, capture_output=True, check=True,
    )  # fmt: skip
    return [n for n in out.stdout.decode().split("\0") if n and os.path.lexists(ROOT / n)]


def _copy_source(dest: Path) -> None:
    try:
        names = _source_files()
    except (OSError, subprocess.CalledProcessError):  # not a git checkout: its files
        shutil.copytree(ROOT, dest, symlinks=True, ignore=shutil.ignore_patterns(
            ".*", "build", "dist", "*.egg-info", "__pycache__", "results", "site",
        ))  # fmt: skip
        return
    for name in names:
        src, dst = ROOT / name, dest / name
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.is_symlink():
            os.symlink(os.readlink(src), dst)  # allocenvs/agents -> ../agents
        else:
            shutil.copy2(src, dst)


@pytest.fixture(scope="module")
def dists(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Path]:
    """The wheel and the sdist built from a copy of the checkout, and that copy."""
    src = tmp_path_factory.mktemp("src")
    _copy_source(src)
    out = tmp_path_factory.mktemp("dist")
    _run([sys.executable, "-m", "build", "--outdir", out, src], env=_env())
    (wheel,) = out.glob("allocenvs-*.whl")
    (sdist,) = out.glob("allocenvs-*.tar.gz")
    return wheel, sdist, src


def _package_modules(src: Path) -> set[str]:
    """``allocenvs/**/*.py`` of the source, through the link allocenvs/agents."""
    found = set()
    for folder, _, files in os.walk(src / "allocenvs", followlinks=True):
        rel = Path(folder).relative_to(src).as_posix()
        found |= {f"{rel}/{f}" for f in files if f.endswith(".py")}
    return found


def test_the_wheel_carries_the_package_and_its_data_and_nothing_else(
    dists: tuple[Path, Path, Path],
) -> None:
    wheel, _, src = dists
    version = _version()
    assert wheel.name == f"allocenvs-{version}-py3-none-any.whl"
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        info = f"allocenvs-{version}.dist-info"
        top_level = z.read(f"{info}/top_level.txt").decode()
        entry_points = z.read(f"{info}/entry_points.txt").decode()
        metadata = email.parser.Parser().parsestr(z.read(f"{info}/METADATA").decode())
    tops = {n.split("/", 1)[0] for n in names}
    assert tops == {"allocenvs", info}, f"top-level entries besides allocenvs: {sorted(tops)}"
    assert top_level.split() == ["allocenvs"]
    assert metadata["Version"] == version
    # every module of the package (agents/ through the link), no other Python file
    assert {n for n in names if n.endswith(".py")} == _package_modules(src)
    shipped = {p.name for p in (src / "agents" / "rl" / "hyperparams").glob("*.yml")}
    assert {"ppo.yml", "sac.yml", "td3.yml"} <= shipped
    hyperparams = {n.rsplit("/", 1)[1] for n in names
                   if n.startswith("allocenvs/agents/rl/hyperparams/")}  # fmt: skip
    assert hyperparams == shipped, "the RL Zoo files the training reads"
    assert "allocenvs/py.typed" in names
    assert re.search(r"^allocenvs = allocenvs\.agents\.cli:main$", entry_points, re.M), entry_points


def test_the_sdist_builds_the_wheel(dists: tuple[Path, Path, Path]) -> None:
    """``python -m build`` built the wheel from the sdist, so the sdist has what the
    wheel needs; it carries allocenvs/agents as plain files (no link, no top-level agents/),
    so it unpacks and builds where links do not exist."""
    import tarfile

    _, sdist, _ = dists
    assert sdist.name == f"allocenvs-{_version()}.tar.gz"
    with tarfile.open(sdist) as t:
        members = {m.name.split("/", 1)[1]: m for m in t.getmembers() if "/" in m.name}
    for needed in ("pyproject.toml", "README.md", "LICENSE", "allocenvs/__init__.py",
                   "allocenvs/py.typed", "allocenvs/agents/rl/hyperparams/ppo.yml"):  # fmt: skip
        assert needed in members, f"{needed} not in {sdist.name}"
    assert not [n for n, m in members.items() if m.issym() or m.islnk()]
    assert not [n for n in members if n.startswith("agents/")]


# ------------------------------------------------------------------ the fresh venv
def _requirements(
    reqs: list[str] | None, extras: frozenset[str]
) -> Iterator[tuple[str, frozenset[str]]]:
    """``(name, extras)`` of the requirements whose markers hold when ``extras`` are asked."""
    from packaging.requirements import Requirement

    for text in reqs or []:
        req = Requirement(text)
        if req.marker is None or any(req.marker.evaluate({"extra": e}) for e in {*extras, ""}):
            yield req.name, frozenset(req.extras)


def _closure(wheel: Path) -> list[md.Distribution]:
    """The project venv's distributions that ``allocenvs[EXTRAS]`` (the wheel's metadata)
    needs, transitively."""
    with zipfile.ZipFile(wheel) as z:
        meta_name = next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))
        meta = email.parser.Parser().parsestr(z.read(meta_name).decode())
    todo = list(_requirements(meta.get_all("Requires-Dist"), frozenset(EXTRAS)))
    seen: set[tuple[str, frozenset[str]]] = set()
    found: dict[str, md.Distribution] = {}
    while todo:
        name, extras = todo.pop()
        name = re.sub(r"[-_.]+", "-", name).lower()
        if (name, extras) in seen:
            continue
        seen.add((name, extras))
        try:
            dist = found.setdefault(name, md.distribution(name))
        except md.PackageNotFoundError:
            continue  # pip check (below) names what is missing
        todo += _requirements(dist.requires, extras)
    return list(found.values())


def _top_entries(dist: md.Distribution, site: Path) -> set[str]:
    """The entries of ``site`` that ``dist`` installed: its packages, modules, metadata."""
    entries = set()
    for f in dist.files or []:
        top = f.parts[0]
        if top in ("..", "__pycache__") or top.endswith(".pth"):
            continue
        if (site / top).exists():
            entries.add(top)
    return entries


def _link_dependencies(wheel: Path, links: Path) -> list[str]:
    """Links in ``links`` to the project venv's entries of the wheel's dependencies."""
    links.mkdir()
    sites = {Path(sysconfig.get_paths()[k]).resolve() for k in ("purelib", "platlib")}
    linked = []
    for dist in _closure(wheel):
        site = Path(str(dist.locate_file(""))).resolve()
        if site not in sites:
            continue  # outside the project venv (the base interpreter's)
        for entry in sorted(_top_entries(dist, site)):
            assert not entry.startswith(("allocenvs", "__editable__", "agents")), entry
            if not (links / entry).exists():
                (links / entry).symlink_to(site / entry)
                linked.append(entry)
    return linked


@pytest.fixture(scope="module")
def venv(dists: tuple[Path, Path, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh venv outside the checkout: openai-agents (from the index) and the wheel."""
    wheel = dists[0]
    root = tmp_path_factory.mktemp("venv")
    assert not root.resolve().is_relative_to(ROOT)
    venv = root / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv])
    python = venv / "bin" / "python"
    pip: list[str | Path] = [sys.executable, "-m", "pip", "--python", python, "install", "-q",
           "--disable-pip-version-check"]  # fmt: skip
    _run([*pip, OPENAI_AGENTS], env=_env())
    site = Path(_run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                     env=_env()).stdout.strip())  # fmt: skip
    linked = _link_dependencies(wheel, root / "deps")
    assert {"numpy", "numba", "torch", "stable_baselines3"} <= set(linked), linked
    (site / "allocenvs_test_deps.pth").write_text(f"{root / 'deps'}\n")
    _run([*pip, "--no-deps", wheel], env=_env())
    # the wheel's requirements and openai-agents' are met (other dists' quarrels are not ours)
    check = subprocess.run([sys.executable, "-m", "pip", "--python", python, "check"],
                           capture_output=True, text=True, env=_env())  # fmt: skip
    ours = [line for line in check.stdout.splitlines()
            if line.lower().startswith(("allocenvs ", "openai-agents "))]  # fmt: skip
    assert not ours, "\n".join(ours)
    return venv


@pytest.fixture
def outside(tmp_path: Path) -> Path:
    """A working folder outside the checkout, and a home of its own."""
    assert not tmp_path.resolve().is_relative_to(ROOT)
    (tmp_path / "home").mkdir()
    (tmp_path / "work").mkdir()
    return tmp_path


def _venv_env(venv: Path, outside: Path, **extra: str) -> dict[str, str]:
    """A minimal environment for the fresh venv's processes: no path settings inherited."""
    env = {"PATH": f"{venv / 'bin'}:/usr/bin:/bin", "HOME": str(outside / "home"),
           "TMPDIR": str(outside), "PYTHONNOUSERSITE": "1", "LC_ALL": "C.UTF-8",
           "MPLBACKEND": "Agg"}  # fmt: skip
    env.update(extra)
    return env


def _in_venv(venv: Path, outside: Path, code: str, **kwargs: Any) -> str:
    out = _run([venv / "bin" / "python", "-c", textwrap.dedent(code)],
               cwd=outside / "work", env=_venv_env(venv, outside), **kwargs)  # fmt: skip
    return out.stdout


def test_allocenvs_and_openai_agents_import_side_by_side(venv: Path, outside: Path) -> None:
    code = f"""
        import importlib.metadata, sys
        import agents
        assert hasattr(agents, "Agent"), agents.__file__  # openai-agents' package
        import allocenvs
        import allocenvs.agents.episode
        from allocenvs.agents.rl.config import HYPERPARAMS_DIR
        venv = {str(venv.resolve())!r}
        for mod in (agents, allocenvs, allocenvs.agents.episode):
            assert mod.__file__.startswith(venv), mod.__file__
        assert allocenvs.__version__ == importlib.metadata.version("allocenvs") == {_version()!r}
        assert sorted(p.name for p in HYPERPARAMS_DIR.glob("*.yml")) == [
            "ppo.yml", "sac.yml", "td3.yml"]
        checkout = {str(ROOT)!r}
        leaked = [m for m in list(sys.modules.values())
                  if (getattr(m, "__file__", None) or "").startswith(checkout + "/")]
        assert not leaked, leaked
        assert not any(p.startswith(checkout + "/") or p == checkout for p in sys.path), sys.path
        print("ok")
    """
    assert _in_venv(venv.resolve(), outside, code).strip() == "ok"


def _allocenvs(venv: Path, outside: Path, *args: str | Path) -> str:
    out = _run([venv / "bin" / "allocenvs", *args], cwd=outside / "work",
               env=_venv_env(venv, outside), timeout=600)  # fmt: skip
    return out.stdout + out.stderr


def test_the_console_command_reproduces_a_narrow_grid(venv: Path, outside: Path) -> None:
    assert _allocenvs(venv, outside, "--version").strip() == f"allocenvs {_version()}"
    out = outside / "q"
    _allocenvs(venv, outside, "reproduce", "--quick", "--out", out, *NARROW)
    for name in ("report.md", "results.csv", "timings.json", "figures/DiffDrive_summary.png"):
        assert (out / name).stat().st_size > 0, name
    assert list((out / "logs").glob("*.npz"))


@pytest.mark.slow
def test_the_console_command_reproduces_the_quick_job(venv: Path, outside: Path) -> None:
    out = outside / "q"
    _allocenvs(venv, outside, "reproduce", "--quick", "--out", out, "--workers", "2")
    for name in ("report.md", "results.csv", "timings.json"):
        assert (out / name).stat().st_size > 0, name
    assert len(list((out / "figures").glob("*_summary.png"))) == 4


def test_the_console_command_trains(venv: Path, outside: Path) -> None:
    out = outside / "run"
    _allocenvs(venv, outside, "train", "--env", "DiffDrive-Alloc-v0", "--allocator", "wls",
               "--timesteps", "512", "--out", out, "--no-progress")  # fmt: skip
    for name in ("model.zip", "config.yaml", "train.csv"):
        assert (out / name).stat().st_size > 0, name
    assert list((out / "monitor").glob("*.monitor.csv"))


# ------------------------------------------------------------------ a read-only install
#: capabilities by which root writes where the permissions say no (linux/capability.h)
CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH, CAP_FOWNER, CAP_SETPCAP = 1, 2, 3, 8
PR_CAPBSET_DROP = 24


def _has_capability(cap: int) -> bool:
    found = re.search(r"^CapEff:\s*([0-9a-f]+)", Path("/proc/self/status").read_text(), re.M)
    return found is not None and bool(int(found[1], 16) >> cap & 1)


def _drop_root_overrides() -> None:  # pragma: no cover (runs in the child before exec)
    """Root's child: no bypassing file permissions (the bounding set decides at exec)."""
    libc = ctypes.CDLL(None, use_errno=True)
    for cap in (CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH, CAP_FOWNER):
        if libc.prctl(PR_CAPBSET_DROP, cap, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


def test_a_read_only_install_steps_an_env(venv: Path, outside: Path) -> None:
    """The venv's allocenvs and the home read-only: numba has no cache location of its own,
    core.jit caches in a private folder under TMPDIR, and an env steps."""
    preexec = None
    if os.geteuid() == 0:
        if not sys.platform.startswith("linux") or not _has_capability(CAP_SETPCAP):
            pytest.skip("root without CAP_SETPCAP: nothing is read-only to this process")
        preexec = _drop_root_overrides
    venv = venv.resolve()
    package = Path(_in_venv(venv, outside, "import allocenvs; print(allocenvs.__file__)")
                   .strip()).parent  # fmt: skip
    assert package.is_relative_to(venv)
    before = sorted(p.relative_to(package) for p in package.rglob("*"))
    home = outside / "home"
    read_only = [home, package, *(p for p in package.rglob("*") if p.is_dir())]
    code = f"""
        import sys, tempfile
        import numpy as np
        import gymnasium as gym
        try:  # numba's test of a cache folder
            tempfile.TemporaryFile(dir={str(package)!r}).close()
        except PermissionError:
            pass
        else:
            sys.exit("the package folder is writable")
        env = gym.make("allocenvs:ROV-Alloc-v0")
        env.reset(seed=0)
        obs, *_ = env.step(np.zeros(env.action_space.shape, dtype=env.action_space.dtype))
        assert np.all(np.isfinite(obs)), obs
        print("ok")
    """
    for p in read_only:
        p.chmod(0o555)
    try:
        out = _run([venv / "bin" / "python", "-c", textwrap.dedent(code)], cwd=outside / "work",
                   env=_venv_env(venv, outside), preexec_fn=preexec)  # fmt: skip
    finally:
        for p in read_only:
            p.chmod(0o755)
    assert out.stdout.strip() == "ok"
    assert sorted(p.relative_to(package) for p in package.rglob("*")) == before
    cache = outside / f"allocenvs-numba-cache-{os.getuid()}"
    assert list(cache.rglob("*.nbi")), "core.jit's temporary cache holds the compiled kernels"
