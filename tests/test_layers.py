"""Imports point downward only: core < allocation, plants < envs < agents < scripts.

Read from the source with ``ast`` (relative imports resolved), so a lazy import
inside a function counts as much as one at the top of a module.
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
    "agents": {"allocenvs"},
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
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    package = _module_name(path)
    if path.name != "__init__.py":
        package = package.rsplit(".", 1)[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                name = ".".join([*base, node.module] if node.module else base)
            else:
                name = node.module or ""
            out.add(name)
    return out


def _layer(module: str) -> str | None:
    for layer in sorted(ALLOWED, key=len, reverse=True):
        if module == layer or module.startswith(layer + "."):
            return layer
    return None


def _files() -> list[Path]:
    return sorted(
        p
        for top in ("allocenvs", "agents")
        for p in (ROOT / top).rglob("*.py")
        if "__pycache__" not in p.parts
    )


@pytest.mark.parametrize("path", _files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_point_downward(path: Path) -> None:
    module = _module_name(path)
    layer = _layer(module)
    imported = _imports(path)
    assert not any(m == "scripts" or m.startswith("scripts.") for m in imported), module
    if layer is None:  # allocenvs/__init__.py and other top-level glue
        assert not any(m.startswith("agents") for m in imported), module
        return
    first_party = {m for m in imported if m.split(".")[0] in ("allocenvs", "agents")}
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
