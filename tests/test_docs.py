"""The departures log (docs/departures.md) covers every id the repo cites, on its own.

Code, tests and docs cite a departure from the dissertation by id: ``I-nn``
(a correction), ``U-nn`` (a choice where the text is silent) or ``D-nn`` (a
choice of this library). Each cited id must have a ``### <id> <title>``
heading in docs/departures.md. The shipped code and README must not point at
material outside the repository, such as the team's working notes.

The documentation site (mkdocs.yml) lists every page under docs/ in its nav, and
README keeps the commands a first visit needs, with links that resolve.
"""

from __future__ import annotations

import re
from collections import defaultdict
from collections.abc import Iterator
from itertools import pairwise
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEPARTURES = ROOT / "docs" / "departures.md"

#: text files that are searched
SUFFIXES = frozenset({".py", ".md", ".sh", ".yaml", ".toml"})
#: directories that are never entered (besides any whose name starts with ".")
SKIP_DIRS = frozenset({"__pycache__", ".venv", "build", "dist"})

ID_RE = re.compile(r"\b[IUD]-\d{2}\b")
HEADING_RE = re.compile(r"^### ([IUD])-(\d{2})(?:[ \t]+(.*?))?[ \t]*$", re.MULTILINE)
OUTSIDE_RE = re.compile(r"\bSPEC\b|\.\./shared|shared/reference")

CITING = ("allocenvs", "agents", "scripts", "tests", "docs", "README.md")
SHIPPED = ("allocenvs", "agents", "scripts", "README.md")


def _skipped(path: Path) -> bool:
    rel = path.relative_to(ROOT).parts[:-1]
    return any(p in SKIP_DIRS or p.startswith(".") or p.endswith(".egg-info") for p in rel)


def text_files(*entries: str) -> Iterator[Path]:
    """The text files under the given top-level directories or files, sorted."""
    for entry in entries:
        top = ROOT / entry
        if top.is_file():
            if top.suffix in SUFFIXES:
                yield top
            continue
        if not top.is_dir():
            continue
        for path in sorted(top.rglob("*")):
            if path.is_file() and path.suffix in SUFFIXES and not _skipped(path):
                yield path


def hits(pattern: re.Pattern[str], path: Path) -> Iterator[tuple[int, str]]:
    """``(line number, match)`` for every match of ``pattern`` in ``path``."""
    text = path.read_text(encoding="utf-8", errors="replace")
    for lineno, line in enumerate(text.splitlines(), start=1):
        for m in pattern.finditer(line):
            yield lineno, m.group(0)


def headings() -> list[tuple[str, int, str]]:
    """``(family, number, title)`` of every ``### X-nn`` heading, in file order."""
    text = DEPARTURES.read_text(encoding="utf-8")
    return [(m[1], int(m[2]), m[3] or "") for m in HEADING_RE.finditer(text)]


def test_departures_file_exists() -> None:
    assert DEPARTURES.is_file(), f"{DEPARTURES.relative_to(ROOT)} is missing"
    assert headings(), "docs/departures.md has no '### I-nn/U-nn/D-nn' headings"


def test_every_cited_id_has_an_entry() -> None:
    documented = {f"{fam}-{num:02d}" for fam, num, _ in headings()}
    cited: dict[str, list[str]] = defaultdict(list)
    for path in text_files(*CITING):
        for lineno, ident in hits(ID_RE, path):
            cited[ident].append(f"{path.relative_to(ROOT)}:{lineno}")
    missing = {ident: where for ident, where in cited.items() if ident not in documented}
    assert not missing, "ids cited without a '### <id> <title>' entry in docs/departures.md:\n" + (
        "\n".join(f"  {ident}: {', '.join(where)}" for ident, where in sorted(missing.items()))
    )


def test_shipped_files_cite_nothing_outside_the_repo() -> None:
    found = [
        f"{path.relative_to(ROOT)}:{lineno}: {match!r}"
        for path in text_files(*SHIPPED)
        for lineno, match in hits(OUTSIDE_RE, path)
    ]
    assert not found, (
        "shipped files must cite the dissertation or docs/departures.md, not SPEC or "
        "../shared/reference:\n  " + "\n  ".join(found)
    )


def test_departure_ids_unique_ordered_and_titled() -> None:
    by_family: dict[str, list[int]] = defaultdict(list)
    untitled: list[str] = []
    for fam, num, title in headings():
        by_family[fam].append(num)
        if not title:
            untitled.append(f"{fam}-{num:02d}")
    problems: list[str] = []
    for fam, nums in sorted(by_family.items()):
        dups = sorted({n for n in nums if nums.count(n) > 1})
        if dups:
            problems.append(f"{fam}: duplicated " + ", ".join(f"{fam}-{n:02d}" for n in dups))
        disorder = [f"{fam}-{a:02d} before {fam}-{b:02d}" for a, b in pairwise(nums) if b < a]
        if disorder:
            problems.append(f"{fam}: out of order: " + "; ".join(disorder))
    if untitled:
        problems.append("headings without a title: " + ", ".join(untitled))
    assert not problems, "docs/departures.md:\n  " + "\n  ".join(problems)


# ------------------------------------------------------------------ the documentation site
MKDOCS = ROOT / "mkdocs.yml"
README = ROOT / "README.md"
#: the commands README must show as they are: the main job, the tests, the docs served locally
README_COMMANDS = (
    "bash scripts/reproduce.sh     # the main job",
    "bash scripts/run_tests.sh     # ruff, mypy and the test suite",
    ".venv/bin/mkdocs serve",
)
LINK_RE = re.compile(r"\]\(([^)\s]+)\)")


def nav_pages(node: object) -> Iterator[str]:
    """Every page path named in mkdocs.yml's ``nav`` (nested sections included)."""
    if isinstance(node, str):
        if not re.match(r"[a-z][a-z0-9+.-]*://", node):
            yield node
    elif isinstance(node, list):
        for item in node:
            yield from nav_pages(item)
    elif isinstance(node, dict):
        for value in node.values():
            yield from nav_pages(value)


def test_every_docs_page_is_in_the_nav() -> None:
    import yaml  # the rl and test extras have pyyaml

    config = yaml.safe_load(MKDOCS.read_text(encoding="utf-8"))
    docs_dir = ROOT / config.get("docs_dir", "docs")
    in_nav = set(nav_pages(config["nav"]))
    pages = {p.relative_to(docs_dir).as_posix() for p in docs_dir.rglob("*.md")}
    orphans = sorted(pages - in_nav)
    assert not orphans, "pages under docs/ that mkdocs.yml's nav does not list:\n  " + (
        "\n  ".join(orphans)
    )


def test_readme_keeps_the_commands() -> None:
    text = README.read_text(encoding="utf-8")
    missing = [c for c in README_COMMANDS if c not in text]
    assert not missing, "README.md lost the commands: " + ", ".join(map(repr, missing))


def test_readme_links_resolve() -> None:
    text = README.read_text(encoding="utf-8")
    broken = []
    for target in LINK_RE.findall(text):
        if re.match(r"[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
            continue
        path = target.split("#", 1)[0]
        if not (ROOT / path).exists():
            broken.append(target)
    assert not broken, "README.md links to files that do not exist: " + ", ".join(broken)
