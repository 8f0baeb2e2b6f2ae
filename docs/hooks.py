"""MkDocs hook: the docstrings' Sphinx roles read as plain code in the rendered API pages.

The docstrings cross-reference with Sphinx roles (``:func:`name```, ``:math:`...```), which
Markdown renders as the role name glued to an inline code span; the role adds nothing to a
reader, so it is dropped and the code span kept.
"""

from __future__ import annotations

import re

ROLE = re.compile(r":(?:func|class|meth|mod|attr|data|math|obj|exc):(?=<code>)")


def on_page_content(html: str, **_: object) -> str:
    """Drop the role prefix in front of each inline code span of a rendered page."""
    return ROLE.sub("", html)
