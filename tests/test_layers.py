"""Imports point downward only: core < allocation, plants < envs < agents < scripts.

The repository's ``agents/`` folder is imported as ``allocenvs.agents`` (the
link ``allocenvs/agents``; the name ``agents`` belongs to other distributions,
docs/installing.md), so its modules are named so here, and nothing imports a
top-level ``agents``.

Read from the source with ``ast`` (relative imports resolved), so a lazy import
inside a function counts as much as one at the top of a module.  A private
(underscore) module or name of ``allocenvs`` is for its own package: a script
or an ``agents`` module never imports one, and an ``allocenvs`` package never
imports another one's (tests may).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: layer -> the first-party packages it may import (itself always allowed)
ALLOWED: dict[str, set[str]] = {
    "allocenvs.core": set(),
    "allocenvs.allocation": {"allocenvs.core"},
    "allocenvs.plants": {"allocenvs.core"},
    "allocenvs.envs": {"allocenvs.core", "allocenvs.allocation", "allocenvs.plants"},
    "allocenvs.agents": {"allocenvs"},
    "scripts": {"allocenvs"},
}
#: third-party packages a layer must not use
FORBIDDEN_THIRD_PARTY = {
    "allocenvs.core": {"gymnasium", "torch", "stable_baselines3"},
    "allocenvs.allocation": {"gymnasium", "torch", "stable_baselines3"},
    "allocenvs.plants": {"gymnasium", "torch", "stable_baselines3"},
    "allocenvs.envs": {"torch", "stable_baselines3"},
}


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[0] == "agents":  # the folder's import name
        parts = ["allocenvs", *parts]
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _targets(source: str, module: str, is_package: bool) -> tuple[set[str], set[str]]:
    """``(modules, names)`` that the source of ``module`` imports, relative ones resolved.

    ``modules`` are the modules named by ``import m`` and ``from m import ...``;
    ``names`` are ``m.x`` for each ``x`` of a ``from m import x`` (a submodule
    or a name of ``m``).
    """
    tree = ast.parse(source)
    package = module if is_package else module.rsplit(".", 1)[0]
    modules: set[str] = set()
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            modules.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                name = ".".join([*base, node.module] if node.module else base)
            else:
                name = node.module or ""
            modules.add(name)
            names.update(f"{name}.{alias.name}" for alias in node.names)
    return modules, names


def _imports(path: Path) -> set[str]:
    return _targets(path.read_text(), _module_name(path), path.name == "__init__.py")[0]


def _is_private(part: str) -> bool:
    return part.startswith("_") and not (part.startswith("__") and part.endswith("__"))


def _private_violations(source: str, module: str, is_package: bool) -> list[str]:
    """The private ``allocenvs`` modules and names ``module`` may not import.

    A script, an ``agents`` module or ``allocenvs``'s top-level glue may import
    none; an ``allocenvs`` layer package only its own.
    """
    modules, names = _targets(source, module, is_package)
    own = _layer(module)
    bad = []
    for target in sorted(modules | names):
        parts = target.split(".")
        if parts[0] != "allocenvs" or not any(_is_private(p) for p in parts[1:]):
            continue
        if own is not None and own.startswith("allocenvs.") and _layer(target) == own:
            continue  # a package's private modules are its own to use
        bad.append(target)
    return bad


def _layer(module: str) -> str | None:
    for layer in sorted(ALLOWED, key=len, reverse=True):
        if module == layer or module.startswith(layer + "."):
            return layer
    return None


def _files() -> list[Path]:
    return sorted(
        p
        for top in ("allocenvs", "agents", "scripts")
        for p in (ROOT / top).rglob("*.py")
        if "__pycache__" not in p.parts and not p.is_relative_to(ROOT / "allocenvs" / "agents")
    )


@pytest.mark.parametrize("path", _files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_point_downward(path: Path) -> None:
    module = _module_name(path)
    layer = _layer(module)
    imported = _imports(path)
    if layer != "scripts":
        assert not any(m == "scripts" or m.startswith("scripts.") for m in imported), module
    top_agents = sorted(m for m in imported if m == "agents" or m.startswith("agents."))
    assert not top_agents, f"{module} imports {top_agents}: the import name is allocenvs.agents"
    if layer is None:  # allocenvs/__init__.py and other top-level glue
        assert not any(m.startswith("allocenvs.agents") for m in imported), module
        return
    first_party = {m for m in imported if m.split(".")[0] == "allocenvs"}
    allowed = ALLOWED[layer] | {layer}
    bad = sorted(
        m for m in first_party if not any(m == a or m.startswith(a + ".") for a in allowed)
    )
    assert not bad, f"{module} ({layer}) imports {bad}; it may import {sorted(allowed)}"
    third = {m.split(".")[0] for m in imported} & FORBIDDEN_THIRD_PARTY.get(layer, set())
    assert not third, f"{module} ({layer}) uses {sorted(third)}"


def test_the_checker_sees_relative_imports() -> None:
    """The rule above can fail: the env base imports the allocation layer relatively."""
    imported = _imports(ROOT / "allocenvs" / "envs" / "_base.py")
    assert "allocenvs.allocation" in imported and "allocenvs.core.checks" in imported


@pytest.mark.parametrize("path", _files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_private_module_of_another_package(path: Path) -> None:
    module = _module_name(path)
    bad = _private_violations(path.read_text(), module, path.name == "__init__.py")
    assert not bad, (
        f"{module} imports private {bad}: import the public name instead "
        "(allocenvs.allocation, allocenvs.core, allocenvs.envs, allocenvs.plants)"
    )


@pytest.mark.parametrize(
    ("module", "is_package", "source", "expected"),
    [
        ("scripts.x", False, "from allocenvs.allocation import _qp_common",
         ["allocenvs.allocation._qp_common"]),
        ("scripts.x", False, "import allocenvs.envs._base as b", ["allocenvs.envs._base"]),
        ("allocenvs.agents.x", False, "from allocenvs.envs._base import RobotEnv",
         ["allocenvs.envs._base", "allocenvs.envs._base.RobotEnv"]),
        ("allocenvs.agents.rl.x", False,
         "from allocenvs.allocation.pseudo_inverse import _pinv_weighted",
         ["allocenvs.allocation.pseudo_inverse._pinv_weighted"]),
        ("allocenvs.envs.x", False, "from ..allocation._base import Allocator",
         ["allocenvs.allocation._base", "allocenvs.allocation._base.Allocator"]),
        ("allocenvs", True, "from .envs import _base", ["allocenvs.envs._base"]),
        ("allocenvs.envs.x", False, "from ._base import RobotEnv", []),
        ("allocenvs.allocation.x", False, "from . import _simplex", []),
        ("allocenvs.allocation", True, "from ._base import Allocator", []),
        ("scripts.x", False, "from allocenvs.core.jit import njit_cached", []),
        ("scripts.x", False, "from allocenvs import __version__", []),
        ("allocenvs.agents.x", False,
         "from allocenvs.agents.classical._policy import ClassicalPolicy", []),
    ],
)  # fmt: skip
def test_the_checker_sees_private_imports(
    module: str, is_package: bool, source: str, expected: list[str]
) -> None:
    """The private-import rule can fail, and lets a package use its own private modules."""
    assert _private_violations(source, module, is_package) == expected
