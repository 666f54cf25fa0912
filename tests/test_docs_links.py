"""Every relative link in README.md and docs/*.md resolves, and the README links every docs page.

A link resolves when its path (relative to the file that holds it) names a file or folder of the
repository and, where it has a ``#fragment``, the target markdown file has a heading whose GitHub
anchor is that fragment. Links inside fenced code blocks and absolute URLs are not checked.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
FENCE = re.compile(r"^\s*(```|~~~)")


def prose(text: str) -> str:
    """The text outside fenced code blocks."""
    out, inside = [], False
    for line in text.splitlines():
        if FENCE.match(line):
            inside = not inside
            continue
        if not inside:
            out.append(line)
    return "\n".join(out)


def anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"`|\*|_", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    return {
        anchor(m.group(1))
        for m in re.finditer(r"^#{1,6}\s+(.+?)\s*#*\s*$", prose(page.read_text("utf-8")), re.M)
    }


def relative_links(page: Path) -> list[str]:
    return [
        t
        for t in LINK.findall(prose(page.read_text("utf-8")))
        if not re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", t)
    ]


def broken_links(page: Path, root: Path = ROOT) -> list[str]:
    bad = []
    for target in relative_links(page):
        path, _, fragment = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.exists() or root not in (dest, *dest.parents):
            bad.append(f"{target} (no such file)")
        elif fragment and dest.suffix == ".md" and fragment not in anchors(dest):
            bad.append(f"{target} (no heading #{fragment})")
    return bad


def test_anchor_and_link_parsing() -> None:
    assert anchor("Time against grasp size, the paper's Fig. 8") == (
        "time-against-grasp-size-the-papers-fig-8"
    )
    assert anchor("`icr-opt regions` in brief") == "icr-opt-regions-in-brief"
    text = "[a](x.md) ![b](y.png) [c](https://e.org) [d](#top)\n```\n[e](z.md)\n```\n"
    assert LINK.findall(prose(text)) == ["x.md", "y.png", "https://e.org", "#top"]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(page: Path) -> None:
    assert not broken_links(page), broken_links(page)


def test_broken_link_is_caught(tmp_path: Path) -> None:
    page = tmp_path / "p.md"
    (tmp_path / "q.md").write_text("# Only heading\n")
    page.write_text("[x](missing.md) [y](q.md#only-heading) [z](q.md#other) [w](#here)\n# Here\n")
    assert broken_links(page, tmp_path) == [
        "missing.md (no such file)",
        "q.md#other (no heading #other)",
    ]


def test_readme_links_every_docs_page() -> None:
    linked = {(ROOT / t.partition("#")[0]).resolve() for t in relative_links(ROOT / "README.md")}
    missing = [p.name for p in PAGES[1:] if p.resolve() not in linked]
    assert not missing, f"docs pages the README does not link: {missing}"
