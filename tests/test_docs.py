"""The documentation the repository carries: links into docs/design.md resolve, and no
code or user-facing text cites documents a reader of the repository does not have."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DESIGN = ROOT / "docs" / "design.md"


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def _texts() -> list[Path]:
    files = [ROOT / "README.md", DESIGN]
    for folder in ("src", "service"):
        files += [p for p in (ROOT / folder).rglob("*") if p.suffix in (".py", ".html", ".js")]
    return files


def test_links_into_the_design_page_resolve() -> None:
    anchors = {
        _slug(m.group(1)) for m in re.finditer(r"^#+ (.+)$", DESIGN.read_text(), re.M)
    }
    assert {"mechanism", "checks", "nothing-hides-between-samples", "architecture"} <= anchors
    links = []
    for path in _texts():
        text = path.read_text(encoding="utf-8")
        links += [(path.name, a) for a in re.findall(r"design\.md#([\w-]+)", text)]
        links += [(path.name, a) for a in re.findall(r"\]\(#([\w-]+)\)", text)
                  if path == DESIGN]
    assert links, "the README links the design page"
    missing = [(name, a) for name, a in links if a not in anchors]
    assert not missing, missing
    # the named sections cited in code ("docs/design.md, Useful zone") exist too
    cited = set()
    for path in _texts():
        cited |= set(re.findall(r"docs/design\.md, ([A-Z][a-z]+(?: [a-z]+)*)", path.read_text()))
    assert cited and not {c for c in cited if _slug(c) not in anchors}, cited


def test_no_citation_of_documents_outside_the_repository() -> None:
    pattern = re.compile(r"DESIGN(\.md| ?§)|\bISSUE \d|\([Ii]ssue \d+\)")
    found = [
        f"{path.relative_to(ROOT)}:{n}"
        for path in _texts()
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if pattern.search(line)
    ]
    assert not found, found
