"""Every link to a heading inside docs/ names a heading that exists, as mkdocs slugs it."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from markdown.extensions.toc import slugify

DOCS = Path(__file__).resolve().parents[2] / "docs"
LINK = re.compile(r"\]\(([\w./-]*\.md)?#([\w-]+)\)")
HEADING = re.compile(r"^#{1,6}\s+(.*?)\s*#*\s*$", re.MULTILINE)


def slug(heading: str) -> str:
    """The anchor mkdocs gives a heading: Python-Markdown's toc slugify, its default."""
    return str(slugify(heading, "-"))


def anchors(page: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.DOTALL)
    return {slug(re.sub(r"[`*_]", "", heading)) for heading in HEADING.findall(text)}


LINKS = [
    (page, target or page.name, anchor)
    for page in sorted(DOCS.glob("*.md"))
    for target, anchor in LINK.findall(page.read_text())
]


def test_the_slug_matches_mkdocs() -> None:
    assert slug("Round 7: training that holds its best") == "round-7-training-that-holds-its-best"
    assert slug("The limit, 100 benchmark episodes") == "the-limit-100-benchmark-episodes"


@pytest.mark.parametrize(("page", "target", "anchor"), LINKS, ids=[f"{p.name}->{t}#{a}" for p, t, a in LINKS])
def test_linked_heading_exists(page: Path, target: str, anchor: str) -> None:
    linked = (page.parent / target).resolve()
    assert linked.is_file(), f"{page.name} links to a missing page {target}"
    assert anchor in anchors(linked), f"{page.name} links to {target}#{anchor}, which has no such heading"
