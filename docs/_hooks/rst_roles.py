"""MkDocs hook: the docstrings' Sphinx roles (``:class:`~a.b.C```) as cross-references.

mkdocstrings renders docstrings as Markdown, where ``:func:`make_allocator``` comes out
as the text ``:func:`` before the code ``make_allocator``.  This hook turns each such
pair into an *optional* autorefs cross-reference (the role's target as identifier, shown
as Sphinx shows it: ``~a.b.C`` as ``C``), which mkdocs-autorefs links when the target is
documented on the site and leaves as plain code, without a warning, when it is not (an
object of another project); a name relative to its module is plain code.
"""

from __future__ import annotations

import html
import re
from typing import Any

ROLE_RE = re.compile(
    r":(?:py:)?(?:func|class|mod|meth|attr|data|exc|obj|const|type):"
    r"<code>(?P<target>[^<]+)</code>"
)


def _autoref(match: re.Match[str]) -> str:
    target = html.unescape(match["target"]).strip()
    short = target.startswith("~")
    identifier = target.lstrip("~")
    shown = identifier.rsplit(".", 1)[-1] if short else identifier
    if identifier.startswith(".") or "." not in identifier:
        # relative to its module: no identifier autorefs could look up (a bare name
        # would also match the pages' heading anchors), so plain code
        return f"<code>{html.escape(shown)}</code>"
    return (
        f'<autoref identifier="{html.escape(identifier)}" optional>'
        f"<code>{html.escape(shown)}</code></autoref>"
    )


def on_page_content(html_text: str, **kwargs: Any) -> str:
    """Rewrite the roles on every page (the API pages are where they occur)."""
    return ROLE_RE.sub(_autoref, html_text)
