"""Numbers that do not fit a finite double, and non-finite results, are positioned errors.

A LinuxCNC line holds 252 characters, and no number of that many digits overflows a
double: in a file such a line is refused as too long first. The reader's own checks are
exercised here with the line limit lifted (and, in the last test, with it in place).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from pkmcheck.cli.main import main
from pkmcheck.errors import GcodeError
from pkmcheck.gcode import interpret
from pkmcheck.kinematics.machine import load_machine

MACHINE = load_machine("isotropic")
#: 1 followed by 309 zeros: more than DBL_MAX (about 1.8e308).
HUGE = "1" + "0" * 309
#: Every letter that opens a word in LinuxCNC's reader (E is refused on its own).
WORD_LETTERS = "abcdfghijklmnpqrstuvwxyz"


@pytest.fixture(autouse=True)
def _no_line_limit(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("pkmcheck.gcode.fast.LINE_BYTES_MAX", 10**9)


def first_error(program: str) -> tuple[int, int, str]:
    with pytest.raises(GcodeError) as info:
        interpret(program, MACHINE)
    d = info.value.diagnostics[0]
    return d.line, d.column, d.message


@pytest.mark.parametrize("letter", list(WORD_LETTERS + WORD_LETTERS.upper()))
def test_every_word_letter_refuses_an_overflowing_number(letter: str) -> None:
    # the huge word is the first of line 2, after a plain feed move
    line, col, msg = first_error(f"G21 G90 G1 F100\n{letter}{HUGE} X1\nM2\n")
    assert (line, col) == (2, 1)
    assert "does not fit a double" in msg


@pytest.mark.parametrize("letter", list("XYZF"))
def test_overflow_after_other_words_is_at_its_column(letter: str) -> None:
    line, col, msg = first_error(f"G21 G90\nG1 F100 X1 {letter}-{HUGE}\nM2\n")
    assert (line, col) == (2, 12)
    assert "does not fit a double" in msg


@pytest.mark.parametrize(("program", "line", "col"), [
    # fits in mm but not after G20's product by 25.4
    (f"G20 G1 F1\nX{HUGE[:-2]}\nM2\n", 2, 1),
    # an offset and a coordinate that each fit, their sum does not
    (f"G21 G10 L2 P1 X{HUGE[:-1]}\nG0 X{HUGE[:-1]}\nM2\n", 2, 4),
    (f"G21\nG92 X-{HUGE[:-1]}\nG0 X{HUGE[:-1]}\nM2\n", 3, 4),
    # an F that overflows in inches
    (f"G20\nG1 F{HUGE[:-2]} X1\nM2\n", 2, 4),
])
def test_non_finite_results_are_errors(program: str, line: int, col: int) -> None:
    got = first_error(program)
    assert got[:2] == (line, col), got
    assert "finite" in got[2]


@pytest.mark.parametrize(("block", "expected"), [
    ("G{n}", "not a G code"),
    ("M{n}", "unknown M code"),
    ("G81 Z-1 R1 L{n}", "repeats"),
    ("G2 X1 I0.5 P{n}", "too large"),
    ("G43 H{n}", ""),  # no tool table: zero length, with a notice
    ("G41 D{n}", ""),
    ("M61 Q{n}", ""),
    ("T{n}", ""),
    ("G4 P{n}", ""),
])
def test_huge_finite_codes_never_crash(block: str, expected: str) -> None:
    # 1e299 fits a double but no C int: the code or count is refused or accepted,
    # never an OverflowError
    program = "G21 G1 F100 X1\n" + block.format(n=HUGE[:-10]) + "\nM2\n"
    try:
        interpret(program, MACHINE)
    except GcodeError as exc:
        d = exc.diagnostics[0]
        assert d.line == 2 and expected in d.message, d
    else:
        assert expected == ""


def test_kelvin_sign_is_not_k() -> None:
    line, col, msg = first_error("G21 G1 F100\nX1 \u212a1\nM2\n")
    assert (line, col) == (2, 4)
    assert "U+212A" in msg and "ASCII" in msg
    # inside a comment anything goes
    assert len(interpret("(\u212a\u00e9)\nG0 X1\nM2\n", MACHINE).motions) == 1


def test_cli_exit_status_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    prog = tmp_path / "x.ngc"
    prog.write_text(f"G21 G90\nG1 F100 X{HUGE}\nM2\n")
    for command in ("motions", "validate"):
        assert main([command, str(prog)]) == 2
        err = capsys.readouterr().err
        assert f"{prog}:2:9: error:" in err and "does not fit a double" in err


def test_in_a_file_a_line_too_long_for_linuxcnc_is_refused_first(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.undo()  # LinuxCNC's limit again
    line, col, msg = first_error(f"G21 G90 G1 F100\nX{HUGE} Y1\nM2\n")
    assert (line, col) == (2, 253)
    assert "Command too long" in msg

