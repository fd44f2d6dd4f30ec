"""Which code produced a result: the git commit of the package's checkout and whether it was dirty.

* :func:`git_revision` is what every long job records beside its outputs (an RL
  run's ``config.yaml``, the reproduction's ``timings.json`` and report header, the
  reproduction's per-run rows).  Outside a git checkout (an installed wheel, a
  source tree without ``.git``, no ``git`` on the ``PATH``) both values are
  ``None``; it never raises.
* :func:`code_fingerprint` is a hash of the package's own files as they are on
  disk: what a resumed job compares before it reuses a run of an earlier call
  (committing results, docs or tests does not change it; editing the code does,
  committed or not).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
from pathlib import Path

__all__ = ["code_fingerprint", "git_revision", "provenance_line"]

#: a file of the package's source: the checkout asked is the one that tracks it
_HERE = Path(__file__).resolve().parent / "__init__.py"


def _git(args: list[str], cwd: Path) -> str | None:
    exe = shutil.which("git")
    if exe is None:
        return None
    try:
        done = subprocess.run([exe, *args], cwd=cwd, capture_output=True, text=True, timeout=20,
                              check=False)  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout if done.returncode == 0 else None


def _revision(source: Path) -> tuple[str | None, bool | None]:
    cwd = source.parent
    # the file must be tracked by the repository git finds: a wheel installed into a
    # virtual environment that lies inside some other checkout is not that checkout's code
    if _git(["ls-files", "--error-unmatch", source.name], cwd) is None:
        return None, None
    head = _git(["rev-parse", "HEAD"], cwd)
    if head is None:
        return None, None
    top = _git(["rev-parse", "--show-toplevel"], cwd)
    status = _git(["status", "--porcelain", "--untracked-files=no"], Path(top.strip())) if top \
        else None  # fmt: skip
    return head.strip(), (None if status is None else bool(status.strip()))


def git_revision(source: str | Path | None = None) -> dict[str, str | bool | None]:
    """``{"git_commit": <HEAD's sha>, "git_dirty": <tracked files changed>}`` of the checkout.

    Parameters
    ----------
    source
        A file whose checkout is asked (default: this package's own source).

    Returns
    -------
    dict
        ``git_commit``: ``git rev-parse HEAD`` (40 hex digits), ``git_dirty``:
        whether ``git status --porcelain`` lists a changed tracked file (untracked
        files do not count).  Both ``None`` when ``source`` is not tracked in a git
        checkout or git is missing; ``git_dirty`` ``None`` when the status failed.
    """
    path = _HERE if source is None else Path(source).resolve()
    commit, dirty = _revision(path)
    return {"git_commit": commit, "git_dirty": dirty}


def provenance_line(revision: dict[str, str | bool | None] | None = None) -> str:
    """One sentence for a report's header: the commit and whether the tree was dirty."""
    rev = git_revision() if revision is None else revision
    commit = rev.get("git_commit")
    if not commit:
        return "Code revision: unknown (not run from a git checkout)."
    dirty = rev.get("git_dirty")
    state = {True: "with uncommitted changes", False: "clean tree", None: "tree state unknown"}
    return f"Code revision: git `{commit}` ({state[dirty]})."  # type: ignore[index]


def code_fingerprint(root: str | Path | None = None) -> str:
    """The SHA-256 of every file of the package (``allocenvs``, its ``agents`` included).

    Parameters
    ----------
    root
        The package folder (default: the installed or checked-out ``allocenvs``).

    Returns
    -------
    str
        64 hex digits over the sorted relative paths and the bytes of each file
        (``__pycache__`` and ``*.pyc`` left out); symbolic links are followed, so
        a checkout (``allocenvs/agents`` a link to ``agents/``) and a wheel of the
        same code give the same value.
    """
    if root is None:
        import allocenvs

        root = Path(allocenvs.__file__).parent
    base = Path(root)
    if not base.is_dir():
        raise ValueError(f"root must be a folder, got {str(base)!r}")
    files = []
    for folder, dirs, names in os.walk(base, followlinks=True):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        files += [Path(folder) / n for n in names if not n.endswith(".pyc")]
    digest = hashlib.sha256()
    for path in sorted(files, key=lambda p: p.relative_to(base).as_posix()):
        rel = path.relative_to(base).as_posix().encode()
        data = path.read_bytes()
        digest.update(len(rel).to_bytes(8, "little") + rel + len(data).to_bytes(8, "little"))
        digest.update(data)
    return digest.hexdigest()
