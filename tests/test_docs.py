"""The README is a short user's guide and the documentation's links resolve.

The README stays readable in ten minutes (at most 320 lines) and opens with the two commands
that do everything; every relative link of the README and of the pages under ``docs/`` names a
file of the repository, so a moved or renamed page cannot leave a dead link behind (``make docs``
checks the same inside the built site, anchors included, but needs the ``docs`` extra).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
PAGES = sorted((ROOT / "docs").rglob("*.md"))

#: a Markdown inline link or image: [text](target) / ![alt](target "title")
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
#: a fenced code block's opening fence and its body
FENCE = re.compile(r"^```[^\n]*\n(.*?)^```", re.S | re.M)


def _without_code(text: str) -> str:
    """The Markdown text without fenced code blocks and inline code (links there are code)."""
    text = FENCE.sub("", text)
    return re.sub(r"`[^`\n]*`", "", text)


def relative_links(path: Path) -> list[str]:
    """Targets of the links in ``path`` that point into the repository (no URL, no bare anchor)."""
    out = []
    for target in LINK.findall(_without_code(path.read_text(encoding="utf-8"))):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
            continue  # http:, https:, mailto: ... and anchors within the page
        out.append(target)
    return out


def test_readme_is_short():
    n = len(README.read_text(encoding="utf-8").splitlines())
    assert n <= 320, f"README.md has {n} lines; reference material belongs under docs/"


def test_readme_first_code_block_is_the_two_commands():
    first = FENCE.search(README.read_text(encoding="utf-8"))
    assert first is not None, "README.md has no code block"
    lines = [ln.strip() for ln in first.group(1).splitlines() if ln.strip()]
    assert lines[:2] == ["make campaign", "make test"], lines


def test_the_link_checker_sees_links_and_skips_code_and_urls(tmp_path):
    page = tmp_path / "p.md"
    page.write_text("[a](x.md) ![b](img/y.png \"t\") [c](https://e.org/z.md) [d](#top)\n"
                    "`[e](in-code.md)`\n```\n[f](in-block.md)\n```\n[g](../z.md#sec)\n")
    assert relative_links(page) == ["x.md", "img/y.png", "../z.md#sec"]


@pytest.mark.parametrize("path", [README, *PAGES], ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_points_to_a_file(path):
    missing = []
    for target in relative_links(path):
        file = target.split("#", 1)[0]
        if file and not (path.parent / file).resolve().exists():
            missing.append(target)
    assert not missing, f"{path.relative_to(ROOT)}: links to missing files: {missing}"


@pytest.mark.parametrize("path", [README, *PAGES], ids=lambda p: str(p.relative_to(ROOT)))
def test_no_path_outside_the_repository(path):
    text = path.read_text(encoding="utf-8")
    found = re.findall(r"(?<![\w.~])/(?:work|tmp|home|root)/[\w./-]*", text)
    assert not found, f"{path.relative_to(ROOT)} names paths outside the repository: {found}"


def _nav_pages(node) -> list[str]:
    """Every page file named in an mkdocs ``nav`` entry (strings, lists, ``{title: page}``)."""
    if isinstance(node, str):
        return [node]
    if isinstance(node, list):
        return [p for item in node for p in _nav_pages(item)]
    if isinstance(node, dict):
        return [p for value in node.values() for p in _nav_pages(value)]
    return []


def test_every_docs_page_is_in_the_site_nav_and_every_nav_entry_exists():
    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))
    nav = _nav_pages(config["nav"])
    pages = {str(p.relative_to(ROOT / "docs")) for p in PAGES}
    assert sorted(pages - set(nav)) == [], "pages under docs/ missing from mkdocs.yml nav"
    assert sorted(set(nav) - pages) == [], "mkdocs.yml nav names pages that do not exist"


def test_the_scaling_table_is_the_one_its_script_makes_from_the_committed_runs():
    """docs/performance.md's 1-vs-2-rank table is generated (benchmarks/scaling_table.py from
    benchmarks/data/scaling_runs.csv), not typed: every cell, both sizes, both rank counts."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("scaling_table",
                                                  ROOT / "benchmarks" / "scaling_table.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    table = mod.table(ROOT / "benchmarks" / "data" / "scaling_runs.csv")
    assert table in (ROOT / "docs" / "performance.md").read_text()
    cells = {line.split("|")[1].strip() for line in table.splitlines()[2:]}
    assert cells == {"annular", "chute2d", "chute3d", "shear", "split_bottom"}
    assert len(table.splitlines()) == 2 + 2 * len(cells)
