"""Input files the command line refuses before reading: devices, FIFOs, directories,
missing and oversized files, each a one-line ``FILE: error: MESSAGE`` and exit 2."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from pkmcheck.cli.common import read_input
from pkmcheck.errors import InputFileError

REPO = Path(__file__).resolve().parents[2]
POCKET = str(REPO / "samples" / "pocket-mm.ngc")


def _pkmcheck(*args: str) -> subprocess.CompletedProcess[str]:
    # A device read whole would take all memory: a bound, so that a regression fails
    # here instead of taking the machine down (the address space of the test's process).
    return subprocess.run(
        [sys.executable, "-c",
         "import resource, sys; resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30));"
         "from pkmcheck.cli.main import run; sys.argv[0] = 'pkmcheck'; run()", *args],
        capture_output=True, text=True, timeout=60, check=False, cwd=REPO,
    )


@pytest.mark.parametrize("command", ["validate", "fit", "motions"])
@pytest.mark.parametrize(
    ("path", "what"),
    [("/dev/zero", "is a character device"), ("/tmp", "is a directory")],
)
def test_an_endless_or_unreadable_file_is_refused(command: str, path: str, what: str) -> None:
    proc = _pkmcheck(command, path)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr == (f"{path}: error: {what}; expected a regular file (a G-code "
                           "program saved to disk)\n")
    assert proc.stdout == ""


def test_a_fifo_nobody_writes_to_is_refused_at_once(tmp_path: Path) -> None:
    fifo = tmp_path / "program.ngc"
    os.mkfifo(fifo)
    proc = _pkmcheck("validate", str(fifo))  # it used to wait for a writer for ever
    assert proc.returncode == 2
    assert proc.stderr == (f"{fifo}: error: is a FIFO; expected a regular file (a G-code "
                           "program saved to disk)\n")


def test_a_missing_file_names_itself(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere.ngc"
    proc = _pkmcheck("validate", str(missing))
    assert proc.returncode == 2
    assert proc.stderr == f"{missing}: error: cannot read it: No such file or directory\n"


def test_a_tool_table_that_is_a_device_is_refused() -> None:
    proc = _pkmcheck("validate", POCKET, "--tools", "/dev/zero")
    assert proc.returncode == 2
    assert proc.stderr == ("/dev/zero: error: is a character device; expected a regular "
                           "file (a G-code program saved to disk)\n")


def test_a_file_over_the_bound_is_refused(tmp_path: Path) -> None:
    program = tmp_path / "big.ngc"
    program.write_bytes(b"G0 X1\n" * 100)
    assert read_input(str(program), max_bytes=600) == b"G0 X1\n" * 100
    with pytest.raises(InputFileError) as caught:
        read_input(str(program), max_bytes=599)
    assert str(caught.value) == f"{program}: holds more than 599 bytes, the most an input " \
        "file may have"
    assert caught.value.option == "FILE" and caught.value.path == str(program)
