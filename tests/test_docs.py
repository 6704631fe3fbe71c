"""The documentation: a short README, links that resolve, no path outside the repository.

The README is the front page (at most 200 lines); the rest lives in ``docs/``. Every relative
Markdown link of the README and of ``docs/*.md`` (inline links and images) must point at a file
of the repository, and an ``#anchor`` on a Markdown file must name one of its headings (GitHub's
slugs). Neither may mention a path outside the repository (``../shared/...``, ``/work/...``).
"""

from __future__ import annotations

import re
from pathlib import Path
from urllib.parse import unquote

import pytest

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
DOCS = REPO / "docs"
MAX_README_LINES = 200

#: Inline links and images: ``[text](target)`` / ``![alt](target "title")``.
LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
#: Paths outside the repository that a user does not have.
OUTSIDE = re.compile(r"\.\./shared\b|(?<![\w.])/work/")
FENCE = re.compile(r"^\s*(```|~~~)")


def doc_files() -> list[Path]:
    return [README, *sorted(DOCS.glob("**/*.md"))]


def _ids(paths: list[Path]) -> list[str]:
    return [p.relative_to(REPO).as_posix() for p in paths]


def strip_code(text: str) -> str:
    """The text without fenced code blocks and inline code spans (links there are not links)."""
    out, fenced = [], False
    for line in text.splitlines():
        if FENCE.match(line):
            fenced = not fenced
            continue
        if not fenced:
            out.append(re.sub(r"`[^`]*`", "", line))
    return "\n".join(out)


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"`([^`]*)`", r"\1", heading.strip()).lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    """Every heading anchor of a Markdown file (repeated headings get ``-1``, ``-2`` ...)."""
    seen: dict[str, int] = {}
    out: set[str] = set()
    fenced = False
    for line in path.read_text(encoding="utf-8").splitlines():
        if FENCE.match(line):
            fenced = not fenced
            continue
        m = re.match(r"#{1,6}\s+(.*?)\s*#*\s*$", line)
        if fenced or not m:
            continue
        base = slug(m.group(1))
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f"{base}-{n}")
    return out


def relative_links(path: Path) -> list[str]:
    targets = LINK.findall(strip_code(path.read_text(encoding="utf-8")))
    return [t for t in targets if not re.match(r"[a-zA-Z][a-zA-Z0-9+.-]*:", t)]


def test_readme_is_a_front_page() -> None:
    lines = README.read_text(encoding="utf-8").splitlines()
    assert len(lines) <= MAX_README_LINES, f"README.md has {len(lines)} lines"


def test_docs_have_an_index_that_lists_every_page() -> None:
    index = DOCS / "index.md"
    assert index.is_file()
    listed = {(DOCS / t.split("#")[0]).resolve() for t in relative_links(index)}
    pages = {p.resolve() for p in DOCS.glob("*.md") if p.name != "index.md"}
    assert pages <= listed, f"not in docs/index.md: {sorted(p.name for p in pages - listed)}"


def test_readme_links_every_docs_page() -> None:
    listed = {(REPO / t.split("#")[0]).resolve() for t in relative_links(README)}
    pages = {p.resolve() for p in DOCS.glob("*.md")}
    assert pages <= listed, f"not linked from README.md: {sorted(p.name for p in pages - listed)}"


@pytest.mark.parametrize("path", doc_files(), ids=_ids(doc_files()))
def test_relative_links_resolve(path: Path) -> None:
    broken = []
    for target in relative_links(path):
        file_part, _, anchor = unquote(target).partition("#")
        dest = (path.parent / file_part).resolve() if file_part else path.resolve()
        if not dest.is_relative_to(REPO):
            broken.append(f"{target}: outside the repository")
        elif not dest.is_file():
            broken.append(f"{target}: no such file")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            broken.append(f"{target}: no heading #{anchor} in {dest.relative_to(REPO)}")
    assert not broken, f"{path.relative_to(REPO)}: " + "; ".join(broken)


@pytest.mark.parametrize("path", doc_files(), ids=_ids(doc_files()))
def test_no_path_outside_the_repository(path: Path) -> None:
    hits = [
        f"line {i}: {line.strip()}"
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if OUTSIDE.search(line)
    ]
    assert not hits, f"{path.relative_to(REPO)} names a path outside the repository: {hits}"
