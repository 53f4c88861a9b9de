"""The documentation the repository carries: every relative link of the README and of
docs/ resolves to a file and, with a ``#anchor``, to one of its headings; code that cites
a section of docs/design.md names one that exists; and no code or user-facing text cites
documents a reader of the repository does not have."""

from __future__ import annotations

import re
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
DESIGN = DOCS / "design.md"
DOCUMENTS = [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]
FENCE = re.compile(r"^```.*?^```", re.MULTILINE | re.DOTALL)
LINK = re.compile(r"\]\(([^)\s]+)\)")


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def anchors(text: str) -> set[str]:
    """The anchors GitHub gives the headings of a Markdown text (a repeated heading gets
    ``-1``, ``-2``...; a ``#`` line inside a code block is no heading)."""
    seen: Counter[str] = Counter()
    found = set()
    for match in re.finditer(r"^#+ (.+)$", FENCE.sub("", text), re.MULTILINE):
        slug = _slug(match.group(1))
        found.add(slug if not seen[slug] else f"{slug}-{seen[slug]}")
        seen[slug] += 1
    return found


def broken_links(path: Path) -> list[str]:
    """The relative links of a Markdown file (outside code blocks) that do not resolve."""
    broken = []
    for target in LINK.findall(FENCE.sub("", path.read_text(encoding="utf-8"))):
        if re.match(r"[a-z]+:", target):
            continue  # http:, https:, mailto:
        name, _, anchor = target.partition("#")
        linked = (path.parent / name).resolve() if name else path
        missing = not linked.exists()
        if missing or (anchor and anchor not in anchors(linked.read_text(encoding="utf-8"))):
            broken.append(target)
    return broken


def _texts() -> list[Path]:
    files = list(DOCUMENTS)
    for folder in ("src", "service"):
        files += [p for p in (ROOT / folder).rglob("*") if p.suffix in (".py", ".html", ".js")]
    return files


def test_anchors_follow_github() -> None:
    text = "# A b\n## `pkmcheck fit FILE`\n```sh\n# not a heading\n```\n## A b\n## Ρ, λ: x\n"
    assert anchors(text) == {"a-b", "pkmcheck-fit-file", "a-b-1", "ρ-λ-x"}


def test_broken_links_are_found(tmp_path: Path) -> None:
    (tmp_path / "b.md").write_text("# Here\n")
    doc = tmp_path / "a.md"
    doc.write_text(
        "[ok](b.md) [ok](b.md#here) [ok](#top) [web](https://x.org/#y)\n# Top\n"
        "[no file](c.md) [no anchor](b.md#there) [no local](#bottom)\n"
        "```\n[in code](d.md)\n```\n"
    )
    assert broken_links(doc) == ["c.md", "b.md#there", "#bottom"]


@pytest.mark.parametrize("path", DOCUMENTS, ids=[p.name for p in DOCUMENTS])
def test_relative_links_resolve(path: Path) -> None:
    assert not broken_links(path)


def test_the_readme_links_every_document() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    linked = {(ROOT / t.partition("#")[0]).resolve() for t in LINK.findall(readme)}
    assert set(DOCUMENTS[1:]) <= linked


def test_sections_cited_in_code_exist() -> None:
    design = anchors(DESIGN.read_text(encoding="utf-8"))
    assert {"mechanism", "checks", "nothing-hides-between-samples", "architecture"} <= design
    # the named sections cited in code and tests ("docs/design.md, Useful zone") exist
    code = [p for p in _texts() if p.suffix != ".md"] + list((ROOT / "tests").rglob("*.py"))
    cited = set()
    for path in code:
        text = path.read_text(encoding="utf-8")
        cited |= set(re.findall(r"docs/(\w+\.md), ([A-Z][a-z]+(?: [a-z]+)*)", text))
    assert {name for name, _ in cited} >= {"design.md", "api.md"}, cited
    missing = {
        (name, section) for name, section in cited
        if not (DOCS / name).exists()
        or _slug(section) not in anchors((DOCS / name).read_text(encoding="utf-8"))
    }
    assert not missing, missing


def test_no_citation_of_documents_outside_the_repository() -> None:
    pattern = re.compile(r"DESIGN(\.md| ?§)|\bISSUE \d|\([Ii]ssue \d+\)|\b[Ii]ssue #?\d")
    found = [
        f"{path.relative_to(ROOT)}:{n}"
        for path in _texts()
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if pattern.search(line)
    ]
    assert not found, found


def contents_missing(text: str) -> list[str]:
    """The ``##`` headings a document's "Contents:" line does not link."""
    contents = re.search(r"^Contents: (.*?)\n\n", text, re.MULTILINE | re.DOTALL)
    linked = set(re.findall(r"\]\(#([\w-]+)\)", contents.group(1))) if contents else set()
    headings = re.findall(r"^## (.+)$", FENCE.sub("", text), re.MULTILINE)
    return [h for h in headings if _slug(h) not in linked]


def test_the_readme_is_a_quick_start_with_contents() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) < 100
    assert "\nContents: " in text and not contents_missing(text)
    assert contents_missing("Contents: [A](#a)\n\n## A\n## B\n") == ["B"]


@pytest.mark.parametrize("path", DOCUMENTS[1:], ids=[p.name for p in DOCUMENTS[1:]])
def test_a_page_s_contents_list_every_section(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    if "\nContents: " in text:
        assert not contents_missing(text)


def documented_options(command: str) -> set[str]:
    """The options the option table of ``command``'s section of docs/cli.md lists."""
    text = (DOCS / "cli.md").read_text(encoding="utf-8")
    section = text.split(f"\n## {command}\n", 1)[1].split("\n## ", 1)[0]
    cells = re.findall(r"^\| (`--.*?) \|", section, re.MULTILINE)
    return {option for cell in cells for option in re.findall(r"`(--[a-z-]+)", cell)}


@pytest.mark.parametrize("command", ["validate", "fit", "optimize"])
def test_option_tables_list_every_option(command: str) -> None:
    help_text = subprocess.run(
        [sys.executable, "-m", "pkmcheck.cli", command, "--help"],
        capture_output=True, text=True, check=True, cwd=ROOT,
    ).stdout
    options = set(re.findall(r"^ {2}(?:-\w, )?(--[a-z-]+)", help_text, re.MULTILINE))
    assert "--machine" in options
    assert documented_options(command) == options - {"--help"}


def test_the_benchmarks_table_lists_every_benchmark() -> None:
    text = (DOCS / "performance.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| `(bench_\w+\.py)` \|", text, re.MULTILINE)
    assert len(rows) == len(set(rows))
    assert set(rows) == {p.name for p in (ROOT / "benchmarks").glob("bench_*.py")}


def test_the_architecture_names_every_module() -> None:
    # design.md's layout is the layout as it is: every package of the library and of the
    # service, and every module and compiled source in them, is named in its block
    text = DESIGN.read_text(encoding="utf-8")
    section = text[text.index("## Architecture"):]
    block = FENCE.search(section)
    assert block is not None
    words = set(re.findall(r"[\w.]+", block.group(0)))
    missing = []
    for root in (ROOT / "src" / "pkmcheck", ROOT / "service"):
        for path in sorted(root.rglob("*")):
            if "static" in path.parts or "__pycache__" in path.parts:
                continue
            if path.is_dir():
                if (path / "__init__.py").exists() and f"{path.name}/" not in block.group(0):
                    missing.append(str(path.relative_to(ROOT)))
            elif path.suffix in (".py", ".c", ".h") and not path.stem.startswith("__"):
                named = path.stem in words or path.name in words
                if not named:
                    missing.append(str(path.relative_to(ROOT)))
    assert missing == []
