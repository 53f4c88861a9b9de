"""The README's examples, executed: every ``$ command`` of its ``console`` blocks.

``curl`` examples go to a real server (the README's ``http://127.0.0.1:8000`` is replaced
by the test server's address); ``pkmcheck`` examples run the command line. The output
must match the text shown under the command, where ``...`` stands for any text (the
README elides long numbers and notices with it), everything else verbatim.
"""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from dataclasses import dataclass

import pytest

from tests.service.conftest import REPO, Server

README_URL = "http://127.0.0.1:8000"


@dataclass(frozen=True)
class Example:
    """One ``$ command`` and the output the README shows for it."""

    command: str
    expected: str
    line: int


def examples() -> list[Example]:
    """Every example of the README's ``console`` blocks, in order."""
    text = (REPO / "README.md").read_text()
    found: list[Example] = []
    for block in re.finditer(r"^```console\n(.*?)^```", text, re.MULTILINE | re.DOTALL):
        first_line = text[: block.start()].count("\n") + 2
        current: list[str] | None = None
        command = ""
        start = 0
        for offset, line in enumerate(block.group(1).splitlines()):
            if line.startswith("$ "):
                if current is not None:
                    found.append(Example(command, "\n".join(current), start))
                command, current, start = line[2:], [], first_line + offset
            elif current is not None:
                current.append(line)
        if current is not None:
            found.append(Example(command, "\n".join(current), start))
    return found


def matches(expected: str, output: str) -> bool:
    """``output`` is ``expected`` with each ``...`` standing for any text."""
    pattern = ".*?".join(re.escape(part) for part in expected.strip().split("..."))
    return re.fullmatch(pattern, output.strip(), re.DOTALL) is not None


EXAMPLES = examples()


def test_the_readme_has_curl_and_cli_examples() -> None:
    commands = [e.command for e in EXAMPLES]
    assert sum(c.startswith("curl ") for c in commands) >= 10
    assert sum(c.startswith("pkmcheck validate ") for c in commands) >= 3
    # The set-up's curl answers a report.
    assert EXAMPLES[0].command.startswith("curl ") and '"ok":false' in EXAMPLES[0].expected


def test_the_first_set_up_command_installs_and_serves() -> None:
    text = (REPO / "README.md").read_text()
    setup = text.split("## Set-up", 1)[1]
    first = re.search(r"```sh\n(.*?)\n```", setup, re.DOTALL)
    assert first is not None
    assert first.group(1) == (
        "python3 -m venv .venv && .venv/bin/pip install -e . && .venv/bin/pkmcheck serve"
    )


def test_matches_is_strict() -> None:
    assert matches('{"ok":true,...}', '{"ok":true,"a":1}')
    assert not matches('{"ok":true,...}', '{"ok":false,"a":1}')
    assert not matches("a...c", "a b")


@pytest.mark.parametrize("example", EXAMPLES, ids=[f"README:{e.line}" for e in EXAMPLES])
def test_readme_example(example: Example, server: Server) -> None:
    argv = shlex.split(example.command)
    if argv[0] == "curl":
        assert README_URL in example.command, "examples talk to the README's address"
        argv = [a.replace(README_URL, server.url) for a in argv]
    elif argv[0] == "pkmcheck":
        argv = [sys.executable, "-m", "pkmcheck.cli", *argv[1:]]
    else:
        pytest.fail(f"README:{example.line}: unexpected command {argv[0]!r}")
    result = subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=60)
    output = result.stdout + result.stderr
    assert matches(example.expected, output), (
        f"README line {example.line}: {example.command}\n--- shown:\n{example.expected}\n"
        f"--- got:\n{output}"
    )
