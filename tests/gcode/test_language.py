"""The RS274/NGC language (parameters, expressions, O-words) against rs274 and by hand."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pkmcheck.errors import GcodeError
from pkmcheck.gcode import interpret
from pkmcheck.kinematics.machine import MachineDescription, load_machine
from tests.support.rs274 import (
    PROGRAMS,
    check_against_rs274,
    feature_machine,
    feature_tools,
    require_rs274,
)

LANGUAGE = sorted((PROGRAMS / "language").glob("*.ngc"))
ISO = load_machine("isotropic")


def first_error(program: str, machine: MachineDescription = ISO, **kw: object) -> tuple[
        int, int, str]:
    with pytest.raises(GcodeError) as info:
        interpret(program, machine, **kw)  # type: ignore[arg-type]
    d = info.value.diagnostics[0]
    return d.line, d.column, d.message


def test_enough_language_programs() -> None:
    assert len(LANGUAGE) >= 39


@pytest.mark.parametrize("path", LANGUAGE, ids=lambda p: p.name)
def test_language_program_matches_rs274(path: Path) -> None:
    require_rs274()
    outcome = check_against_rs274(path.read_bytes(), feature_machine(), feature_tools(),
                                  path.name)
    assert outcome == "accepted"


LANGUAGE_ERRORS = [
    # each is rejected by rs274 and by pkmcheck on the same line
    b"G21 F100\nG1 X[1/0]\nM2\n",
    b"G21 F100\nG1 X[SQRT[-1]]\nM2\n",
    b"G21 F100\nG1 X[ACOS[2]]\nM2\n",
    b"G21 F100\nG1 X[ASIN[-1.5]]\nM2\n",
    b"G21 F100\nG1 X[LN[0]]\nM2\n",
    b"G21 F100\nG1 X[1+2\nM2\n",
    b"G21 F100\nG1 X[FOO[1]]\nM2\n",
    b"G21 F100\nG1 X[1 ? 2]\nM2\n",
    b"G21 F100\nG1 X#0\nM2\n",
    b"G21 F100\n#5602=1\nM2\n",
    b"G21 F100\nG1 X#<undefined>\nM2\n",
    b"G21 F100\n#5400=1\nM2\n",
    b"G21 F100\nG1 X[-2 ** 0.5]\nM2\n",
    b"G21 F100\no1 endwhile\nM2\n",
    b"G21 F100\no1 else\nM2\n",
    b"G21 F100\no<nosuch> call\nM2\n",
    b"G21 F100\no<r> sub\no<r> call\no<r> endsub\no<r> call\nM2\n",
    b"G21 F100\no1 call\no1 sub\nG1 X1\no1 endsub\nM2\n",
    b"G21 F100\n#1=0\no1 while [#1 LT 1]\n#1=[#1+1]\no1 endwhile\no1 while [0]\no1 endwhile\nM2\n",
    b"G21 F100\no1 if 1\no1 endif\nM2\n",
    b"G21 F100\no1 if [1] G1 X1\no1 endif\nM2\n",
    b"G21 F100\no1 return\nM2\n",
    b"G21 F100\n#1 5\nM2\n",
    b"G21 F100\nG1 X#1.5\nM2\n",
    b"G21 F100\no1 sub\no1 endsub\no1 call [1][2][3][4][5][6][7][8][9][10][11][12][13][14][15]"
    b"[16][17][18][19][20][21][22][23][24][25][26][27][28][29][30][31]\nM2\n",
    b"G21 F100\n#<_x>=1\nM2\n",
    b"G21 F100\no1 endsub\nM2\n",
    b"G21 F100\no1 sub\no2 sub\no2 endsub\no1 endsub\nM2\n",
    b"G21 F100\nG1 X[1 EQ]\nM2\n",
    b"G21 F100\nG1 X[ATAN[1]]\nM2\n",
    b"G21 F100\no1 repeat [2]\no1 endwhile\nM2\n",
    b"G21 F100\no1 while [1]\no1 endrepeat\nM2\n",
    b"G21 F100\nG1 X1 o1 if [1]\nM2\n",
    b"G21 F100\no1 foo\nM2\n",
    b"G21 F100\no1 break\nM2\n",
    b"G21 F100\nG1 X[2 MOD 0]\nM2\n",
    b"G21 F100\nG1 X[EXP[1000]]\nM2\n",
    b"G21 F100\n#1=[10**400]\nM2\n",
    b"G21 F100\n#1=3\no1 while [#1 GT 0]\nG1 X#1\n#1=[#1-1]\no1 endwhile\nG1 X[1/#1]\nM2\n",
    b"G21 F100\no<a> sub\nG1 X#<nope>\no<a> endsub\no<a> call\nM2\n",
    # a definition reads an undefined parameter without an error, its call does not
    b"G21 F100\no<a> sub\no<a> endsub [#<nope>]\no<a> call\nM2\n",
    b"G21 F100\no<a> sub\no<a> return [#<nope> + 1]\no<a> endsub\no<a> call\nM2\n",
    # ... and the rest of its expression is still read
    b"G21 F100\no<a> sub\no<a> endsub [1/0]\nM2\n",
    b"G21 F100\n#<_value> = 1\nM2\n",
    b"G21 F100\n#<_value_returned> = 1\nM2\n",
]


@pytest.mark.parametrize("program", LANGUAGE_ERRORS,
                         ids=lambda p: p.decode().split("\n")[1][:40])
def test_language_errors_on_rs274_line(program: bytes) -> None:
    require_rs274()
    outcome = check_against_rs274(program, feature_machine(), feature_tools(), "err.ngc")
    assert outcome == "rejected"


def test_error_messages_are_clear() -> None:
    assert first_error("G21 F1\nG1 X[1/0]\nM2\n") == (2, 7, "attempt to divide by zero")
    assert first_error("G21 F1\nG1 X[SQRT[-4]]\nM2\n")[1:] == (
        6, "square root of a negative number (-4)")
    assert first_error("G21 F1\n#<a> = [#<b> + 1]\nM2\n") == (
        2, 9, "named parameter #<b> not defined")
    line, col, msg = first_error("G21 F1\no1 while [1]\nG1 X1\no1 endwhile\nM2\n",
                                 max_motions=1000)
    assert (line, col) == (2, 1) and "more than 1,000 motions" in msg and "loop" in msg


def test_value_of_a_definition_reading_an_undefined_parameter_is_unknown() -> None:
    # LinuxCNC leaves that value unset (its memory's last contents): reading #<_value>
    # then is an error at its column, until the next endsub or return sets it
    program = ("G21 F1\no<a> sub\no<a> endsub [#<nope> + 2]\nG1 X#<_value_returned>\n"
               "G1 Y#<_value>\nM2\n")
    line, col, msg = first_error(program)
    assert (line, col) == (5, 5) and "#<_value> is not known here" in msg
    p = interpret("G21 F1\no<a> sub\no<a> endsub [#<nope>]\no<b> sub\no<b> endsub [6]\n"
                  "G1 X#<_value> Y#<_value_returned>\nM2\n", ISO)
    np.testing.assert_allclose(p.motions.end[0][:2] - p.motions.start[0][:2], [6.0, 1.0])


# --- predefined parameters, by hand (rs274 keeps them in inches) -------------------------

def test_predefined_offsets_seeded_from_the_machine() -> None:
    m = feature_machine()  # G54 (1.5, -2, 0.5), G55 (100, 50, -20), G28 (10, 20, 30)
    p = interpret("G21 F100\nG1 X#5221 Y#5242 Z#5163\nG1 X#5220 Y[#5161 + #5162]\nM2\n", m)
    # program point (1.5, 50, 30) in G54 -> machine + (1.5, -2, 0.5)
    np.testing.assert_allclose(p.motions.end[0], [3.0, 48.0, 30.5])
    np.testing.assert_allclose(p.motions.end[1], [1.0 + 1.5, 30.0 - 2.0, 30.5])


def test_writing_g55_parameters_changes_g55() -> None:
    m = feature_machine()
    p = interpret("G21 F100\n#5241 = 7\n#5242 = [#5242 + 1]\nG55\nG1 X0 Y0 Z0\nM2\n", m)
    np.testing.assert_allclose(p.motions.end[0], [7.0, 51.0, -20.0])
    # the system in force changes only when it is selected again (or at the end)
    p = interpret("G21 F100\nG54\n#5221 = 9\nG1 X0 Y0 Z0\nG55\nG54\nG1 X0 Y0 Z0\nM2\n", m)
    np.testing.assert_allclose(p.motions.end[0], [1.5, -2.0, 0.5])
    np.testing.assert_allclose(p.motions.end[1], [9.0, -2.0, 0.5])


def test_g28_and_g92_parameters() -> None:
    m = feature_machine()
    p = interpret("G21 F100\n#5161 = 1\n#5162 = 2\n#5163 = 3\nG28\nG92 X5\n"
                  "G1 Y#5211\nM2\n", m)
    np.testing.assert_allclose(p.motions.end[1], [1.0, 2.0, 3.0])
    # G92 X5 at machine X 1 in G54 (1.5): offset = 1 - 1.5 - 5 = -5.5
    np.testing.assert_allclose(p.motions.end[2], [1.0, -5.5 - 2.0, 3.0])


def test_tool_and_position_parameters() -> None:
    p = interpret("G21 F100\nT4 M6\nG43\nG1 X#5400 Y#5403 Z[#5410]\nG1 X[#5420 + 1]\nM2\n",
                  feature_machine(), feature_tools())
    # T4: Z offset 40, diameter 6; program = machine - G54 - tool
    np.testing.assert_allclose(p.motions.end[0], [4.0 + 1.5, 40.0 - 2.0, 6.0 + 0.5 + 40.0])
    np.testing.assert_allclose(p.motions.end[1], [6.5, 38.0, 46.5])


# --- subroutine files ---------------------------------------------------------------------

def test_subroutine_from_folder_and_sources(tmp_path: Path) -> None:
    (tmp_path / "Hole.ngc").write_text("(a library file)\no<hole> sub\nG0 X#1 Y#2\n"
                                       "G1 Z-1\nG0 Z1\no<hole> endsub\n")
    prog = "G21 F100\no<hole> call [1] [2]\no<hole> call [3] [4]\nM2\n"
    p = interpret(prog, ISO, subroutine_dirs=[tmp_path])
    assert len(p.motions) == 6
    np.testing.assert_allclose(p.motions.end[3], [3.0, 4.0, 1.0])
    assert p.motions.line.tolist() == [3, 4, 5, 3, 4, 5]  # lines of the subroutine file
    assert [p.motions.called_from(i) for i in (0, 3)] == [(2,), (3,)]
    q = interpret(prog, ISO, subroutine_sources={"hole.ngc": (tmp_path / "Hole.ngc")
                                                 .read_text()})
    np.testing.assert_array_equal(q.motions.end, p.motions.end)
    line, _col, msg = first_error(prog.replace("hole", "nothere"))
    assert line == 4 and "line 2" in msg


def test_called_from_lines() -> None:
    prog = ("G21 F100\no<a> sub\nG1 X#1\no<b> call\no<a> endsub\no<b> sub\nG1 Y1\n"
            "o<b> endsub\nG1 Z1\no<a> call [2]\nG1 Z2\nM2\n")
    p = interpret(prog, ISO)
    assert p.motions.line.tolist() == [9, 3, 7, 11]
    assert [p.motions.called_from(i) for i in range(4)] == [(), (10,), (10, 4), ()]
    plain = interpret("G21 G0 X1\nM2\n", ISO)
    assert plain.motions.call_site is None and plain.motions.called_from(0) == ()


# --- robustness: never a hang, never a traceback ------------------------------------------

@pytest.mark.parametrize(("program", "line", "what"), [
    ("G21 F100\no1 while [1]\no1 endwhile\nM2\n", 2, "executed lines"),
    ("G21 F100\n#1=0\no1 do\n#1=[#1+1]\no1 while [1]\nM2\n", 3, "executed lines"),
    ("G21 F100\no1 while [1]\nG1 X1\nG1 X0\no1 endwhile\nM2\n", 2, "motions"),
    ("G21 F100\no1 repeat [1000000000]\nG1 X1\no1 endrepeat\nM2\n", 2, "motions"),
])
def test_endless_loops_stop_at_the_loop(program: str, line: int, what: str) -> None:
    got = first_error(program, max_motions=5_000, max_lines=50_000)
    assert got[0] == line and what in got[2], got


def test_endless_recursion_and_huge_cycles() -> None:
    line, _col, msg = first_error("G21 F100\no<r> sub\no<r> call\no<r> endsub\no<r> call\n"
                                  "M2\n")
    assert line == 3 and "nested subroutine calls" in msg
    line, col, msg = first_error("G21 F100 G0 Z5\nG81 X1 Y1 Z-1 R1 L90000\nM2\n",
                                 max_motions=100_000)
    assert (line, col) == (2, 18) and "more than 100,000 motions" in msg


def test_deep_nesting_of_brackets_and_loops() -> None:
    depth = 123  # as deep as LinuxCNC's 252 characters a line hold
    p = interpret("G21 F100\nG1 X" + "[" * depth + "1" + "]" * depth + "\nM2\n", ISO)
    assert p.motions.end[0, 0] == 1.0
    with pytest.raises(GcodeError, match="Command too long"):
        interpret("G21 F100\nG1 X" + "[" * 124 + "1" + "]" * 124 + "\nM2\n", ISO)
    loops = "".join(f"o{k} if [1]\n" for k in range(50)) + "G1 X2\n" + "".join(
        f"o{k} endif\n" for k in reversed(range(50)))
    p = interpret("G21 F100\n" + loops + "M2\n", ISO)
    assert p.motions.end[0, 0] == 2.0


def test_cli_subroutines_option_and_called_from(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from pkmcheck.cli.main import main

    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / "hole.ngc").write_text("o<hole> sub\nG0 X#1\nG1 Z-1\no<hole> endsub\n")
    prog = tmp_path / "p.ngc"
    prog.write_text("G21 F100\no<hole> call [5]\nG93 G1 X15 F2\nM2\n")
    assert main(["motions", str(prog), "--subroutines", str(lib)]) == 0
    rows = [json.loads(r) for r in capsys.readouterr().out.splitlines()]
    assert [r.get("called_from") for r in rows] == [[2], [2], None]
    assert rows[2]["feed"] == pytest.approx(10 * 2)  # G93: 10 mm in 1/2 min
    assert main(["motions", str(prog)]) == 2
    assert "no file hole.ngc" in capsys.readouterr().err
    assert main(["validate", str(prog), "--subroutines", str(lib)]) == 0


def test_machine_description_tools() -> None:
    import json

    from pkmcheck.kinematics.machine import machine_from_mapping

    data = json.loads(ISO.model_dump_json())
    data["tools"] = [{"number": 3, "offset": [0, 0, 12.5], "diameter": 6}]
    machine = machine_from_mapping(data)
    p = interpret("G21 G43 H3\nG0 Z0\nM2\n", machine)
    assert p.motions.end[0].tolist() == [0.0, 0.0, 12.5]
    # a table given with the request wins over the machine's
    from pkmcheck.gcode import parse_tool_table

    p = interpret("G21 G43 H3\nG0 Z0\nM2\n", machine, parse_tool_table("T3 Z1\n"))
    assert p.motions.end[0].tolist() == [0.0, 0.0, 1.0]


_TOKENS = ["#1", "#2", "#<a>", "#<_b>", "=", "[", "]", "1", "2.5", "-", "+", "*", "/", "**",
           " MOD ", " EQ ", " LT ", " AND ", "SQRT", "ATAN", "EXISTS", "G1 ", "G0 ", "G2 ",
           "X", "Y", "Z", "F100 ", "I1 ", "R2 ", "P3 ", "L2 ", "G81 ", "o1 ", "o<s> ", "sub",
           "endsub", "call ", "while ", "endwhile", "do", "repeat ", "endrepeat", "if ",
           "else", "endif", "break", "continue", "return ", "(c)", ";x", "\n", "\n", "\n",
           "M2", "%", "\u212a", "\xff"]


@settings(max_examples=300, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.sampled_from(_TOKENS), max_size=60))
def test_any_language_text_gives_motions_or_positioned_errors(tokens: list[str]) -> None:
    text = "".join(tokens)
    try:
        p = interpret(text, ISO, max_motions=2_000, max_lines=5_000)
    except GcodeError as exc:
        n_lines = max(1, text.count("\n") + 1)
        for d in exc.diagnostics:
            assert 1 <= d.line <= n_lines and d.column >= 1 and d.message
    else:
        assert len(p.motions) <= 2_000 + 200
        assert np.isfinite(p.motions.end).all()


@pytest.mark.parametrize("value", [
    "[" * 600 + "1" + "]" * 600,  # the reader's own recursion
    "sin[" * 300 + "0" + "]" * 300,  # 300 nested calls: beyond Python's 200 brackets
    "[" + "#[" * 300 + "1" + "]" * 300 + "]",
])
def test_expressions_nested_beyond_what_python_reads_are_positioned_errors(value: str) -> None:
    # a LinuxCNC line (252 characters) never nests this deep; a line read directly, without
    # that limit, gets an error at its position, not a traceback
    from pkmcheck.gcode.expr import read_language_line
    from pkmcheck.gcode.state import BlockError

    with pytest.raises(BlockError, match="nested too deeply") as info:
        read_language_line("G0 X" + value)
    assert info.value.column >= 1


def test_the_compiled_expression_cache_is_bounded() -> None:
    # a long-lived service process reads program after program of distinct expressions:
    # the lambdas compiled for them are kept up to a bound, and each still computes its own
    from pkmcheck.gcode import expr

    program = "G21 G90 F100\n#1=2\n" + "".join(
        f"G1 X[#1*{k}+{k % 7}] Y[#1+{k}]\n" for k in range(6000)) + "M2\n"
    motions = interpret(program, ISO).motions
    assert len(expr._COMPILED) <= 4096  # not the 6,000 lines' lambdas and more
    k = np.arange(6000)
    np.testing.assert_array_equal(motions.end[:, 0], 2.0 * k + k % 7)
    np.testing.assert_array_equal(motions.end[:, 1], 2.0 + k)
