"""The examples of the README and of docs/, executed: every ``$ command`` of their
``console`` blocks.

``curl`` examples go to a real server (the documents' ``http://127.0.0.1:8000`` is
replaced by the test server's address); ``pkmcheck`` examples run the command line. The
output must match the text shown under the command, where ``...`` stands for any text
(the documents elide long numbers and notices with it), everything else verbatim.
"""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.service.conftest import REPO, Server

DOC_URL = "http://127.0.0.1:8000"
README = REPO / "README.md"
DOCUMENTS = [README, *sorted((REPO / "docs").glob("*.md"))]


@dataclass(frozen=True)
class Example:
    """One ``$ command`` and the output a document shows for it."""

    document: str
    command: str
    expected: str
    line: int


def examples(path: Path, root: Path = REPO) -> list[Example]:
    """Every example of the ``console`` blocks of one document, in order."""
    text = path.read_text()
    name = str(path.relative_to(root))
    found: list[Example] = []
    for block in re.finditer(r"^```console\n(.*?)^```", text, re.MULTILINE | re.DOTALL):
        first_line = text[: block.start()].count("\n") + 2
        current: list[str] | None = None
        command = ""
        start = 0
        for offset, line in enumerate(block.group(1).splitlines()):
            if line.startswith("$ "):
                if current is not None:
                    found.append(Example(name, command, "\n".join(current), start))
                command, current, start = line[2:], [], first_line + offset
            elif current is not None:
                current.append(line)
        if current is not None:
            found.append(Example(name, command, "\n".join(current), start))
    return found


def matches(expected: str, output: str) -> bool:
    """``output`` is ``expected`` with each ``...`` standing for any text."""
    pattern = ".*?".join(re.escape(part) for part in expected.strip().split("..."))
    return re.fullmatch(pattern, output.strip(), re.DOTALL) is not None


EXAMPLES = [e for path in DOCUMENTS for e in examples(path)]


def test_the_documents_have_curl_and_cli_examples() -> None:
    commands = [e.command for e in EXAMPLES]
    assert sum(c.startswith("curl ") for c in commands) >= 10
    assert sum(c.startswith("pkmcheck validate ") for c in commands) >= 3
    readme = examples(README)
    # The README's first validation is a curl that answers a report, then the same
    # program on the command line.
    assert readme[0].command.startswith("curl ") and '"ok":false' in readme[0].expected
    assert any(e.command.startswith("pkmcheck validate ") for e in readme)


def test_examples_are_read_from_every_document_that_has_them(tmp_path: Path) -> None:
    doc = tmp_path / "docs" / "x.md"
    doc.parent.mkdir()
    doc.write_text("text\n\n```console\n$ pkmcheck a\nout\n...\n$ pkmcheck b\n```\n"
                   "```sh\n$ not an example\n```\n")
    found = [(e.document, e.command, e.expected, e.line) for e in examples(doc, tmp_path)]
    assert found == [
        ("docs/x.md", "pkmcheck a", "out\n...", 4), ("docs/x.md", "pkmcheck b", "", 7)
    ]
    names = {e.document for e in EXAMPLES}
    assert {"README.md", "docs/cli.md", "docs/api.md"} <= names, names


def test_the_readme_has_exactly_the_two_set_up_commands() -> None:
    text = README.read_text()
    assert text.index("## Set-up") < text.index("```sh")
    assert re.findall(r"^```sh\n(.*?)\n```", text, re.MULTILINE | re.DOTALL) == [
        "python3 -m venv .venv && .venv/bin/pip install -e . && .venv/bin/pkmcheck serve",
        "python3 -m venv .venv && .venv/bin/pip install -q -e '.[dev]'"
        " && .venv/bin/python -m pytest",
    ]


def test_matches_is_strict() -> None:
    assert matches('{"ok":true,...}', '{"ok":true,"a":1}')
    assert not matches('{"ok":true,...}', '{"ok":false,"a":1}')
    assert not matches("a...c", "a b")


@pytest.mark.parametrize("example", EXAMPLES, ids=[f"{e.document}:{e.line}" for e in EXAMPLES])
def test_documented_example(example: Example, server: Server) -> None:
    argv = shlex.split(example.command)
    if argv[0] == "curl":
        assert DOC_URL in example.command, "examples talk to the documents' address"
        argv = [a.replace(DOC_URL, server.url) for a in argv]
    elif argv[0] == "pkmcheck":
        argv = [sys.executable, "-m", "pkmcheck.cli", *argv[1:]]
    else:
        pytest.fail(f"{example.document}:{example.line}: unexpected command {argv[0]!r}")
    result = subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=60)
    output = result.stdout + result.stderr
    assert matches(example.expected, output), (
        f"{example.document} line {example.line}: {example.command}\n--- shown:\n"
        f"{example.expected}\n--- got:\n{output}"
    )
