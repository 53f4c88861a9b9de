"""A program with refused lines, interpreted with ``partial``: each refused line is one
error, the motions before it are made, and those after it too when the line changed
nothing (a single unknown G or M code); any other refused line stops the interpretation
there. Motions are compared with the same program with the bad line blanked (the line
numbers stay), itself compared with LinuxCNC's rs274 on the corpus."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pkmcheck.errors import BudgetError, GcodeError
from pkmcheck.gcode import interpret
from pkmcheck.gcode.motions import InterpretedProgram, Motions
from pkmcheck.gcode.program import run
from pkmcheck.kinematics.machine import load_machine
from tests.support.rs274 import (
    CORPUS,
    check_against_rs274,
    corpus_files,
    corpus_tools,
    require_rs274,
    run_rs274,
)

ISO = load_machine("isotropic")

#: A small mill program: feed moves and an arc in G17 (I, J), lines 1-9.
BODY = [
    "G21 G90 G17",
    "G0 X0 Y0 Z5",
    "G1 Z-1 F300",
    "G1 X10",
    "G1 Y10",
    "G2 X20 Y0 I5 J-5",
    "G1 X25 Y5",
    "G0 Z5",
    "M2",
]


def text(lines: list[str]) -> str:
    return "\n".join(lines) + "\n"


def with_line(at: int, bad: str, *, replace: bool = False) -> list[str]:
    """BODY with ``bad`` as line ``at`` (1-based): inserted, or replacing that line."""
    lines = list(BODY)
    if replace:
        lines[at - 1] = bad
    else:
        lines.insert(at - 1, bad)
    return lines


def same_motions(a: Motions, b: Motions) -> None:
    assert len(a) == len(b)
    for name in ("kind", "start", "end", "center", "line", "feed", "plane", "direction"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def partial(program: str | bytes, **kw: object) -> InterpretedProgram:
    return interpret(program, ISO, partial=True, **kw)  # type: ignore[arg-type]


@pytest.mark.parametrize("at", [1, 4, 9], ids=["start", "middle", "end"])
@pytest.mark.parametrize(("bad", "message"), [
    ("G13", "unknown G code G13"),
    ("N40 M123 (a user M code)", "user M code M123 is not supported"),
    ("M250", "unknown M code M250"),
])
def test_an_unknown_code_alone_is_refused_and_the_rest_is_made(at: int, bad: str,
                                                               message: str) -> None:
    got = partial(text(with_line(at, bad)))
    assert [(d.line, d.message) for d in got.refused] == [(at, message)]
    assert got.stopped_at == 0
    blank = interpret(text(with_line(at, "")), ISO)
    same_motions(got.motions, blank.motions)
    assert len(got.motions) == 7


@pytest.mark.parametrize("at", [1, 4, 9], ids=["start", "middle", "end"])
@pytest.mark.parametrize("bad", ["G1 X50 E2", "G13 X4", "G1 X2 $", "G18 G8", "F-5",
                                 "#1 = [1 / 0]", "T1 M250"])
def test_a_refused_line_whose_effect_is_unknown_stops_there(at: int, bad: str) -> None:
    lines = with_line(at, bad)
    if at == 1:
        # nothing before it: nothing to check, the error alone
        with pytest.raises(GcodeError) as err:
            partial(text(lines))
        assert [d.line for d in err.value.diagnostics] == [1]
        return
    got = partial(text(lines))
    assert [d.line for d in got.refused] == [at]
    assert got.stopped_at == at
    before = interpret(text(lines[: at - 1]), ISO)  # the lines before it, no M2
    same_motions(got.motions, before.motions)
    # no notice about the end of a program that was not read to its end
    assert not any("M2" in n.message for n in got.notices)


def test_several_refused_lines_each_an_error_and_the_rest_made() -> None:
    lines = with_line(4, "G13")
    lines.insert(6, "M199")
    lines.insert(8, "G14.5")
    got = partial(text(lines))
    assert [(d.line, d.column) for d in got.refused] == [(4, 1), (7, 1), (9, 1)]
    assert got.stopped_at == 0
    blank = ["" if k in (3, 6, 8) else t for k, t in enumerate(lines)]
    same_motions(got.motions, interpret(text(blank), ISO).motions)


def test_g8_is_one_error_not_one_per_arc() -> None:
    # the corpus's lathe program: its arcs use K (XZ plane); the refused "G18 G8" line
    # would have set that plane, so nothing after it is interpreted: one error
    corpus_files()
    data = (CORPUS / "linuxcnc__lathe_pawn.ngc").read_bytes()
    with pytest.raises(GcodeError) as err:
        interpret(data, ISO)
    assert len(err.value.diagnostics) == 23  # without partial: the G8, then 22 K words
    with pytest.raises(GcodeError) as err:
        partial(data)
    assert [(d.line, d.column, d.message) for d in err.value.diagnostics] == [
        (3, 5, "G8 lathe radius mode: this machine is a mill")]
    # after motions: one error, the motions before it, and the stop
    lines = [*BODY[:4], "G8", "G18 G2 X5 Z-1 K-1", "G2 X0 Z0 K1", "M2"]
    got = partial(text(lines))
    assert [(d.line, d.message) for d in got.refused] == [
        (5, "G8 lathe radius mode: this machine is a mill")]
    assert got.stopped_at == 5
    assert len(got.motions) == 3


def test_fast_and_general_paths_agree() -> None:
    body = ["G21 G90", "G0 X0 Y0 Z1", "G1 F500 Z-1"]
    body += [f"G1 X{k * 0.5:.1f} Y{(k % 7) * 0.25:.2f}" for k in range(200)]
    for at, bad in ((60, "G13"), (150, "G1 X3 Q7 E1")):
        lines = [*body[:at - 1], bad, *body[at - 1:], "M2"]
        fast = run(text(lines), ISO, None, partial=True)
        general = run(text(lines), ISO, None, fast=False, partial=True)
        same_motions(fast.motions, general.motions)
        assert fast.refused == general.refused
        assert fast.stopped_at == general.stopped_at


def test_a_refused_line_in_a_loop_stops_there() -> None:
    program = text(["G21 G90 G0 X0 Y0 Z1", "G1 X1 F100", "#1 = 0", "o1 while [#1 lt 3]",
                    "G1 X[#1 + 2]", "G13", "#1 = [#1 + 1]", "o1 endwhile", "M2"])
    got = partial(program)
    assert [d.line for d in got.refused] == [6]
    assert got.stopped_at == 6
    assert got.motions.line.tolist() == [1, 2, 5]


def test_a_program_beyond_its_bound_is_refused_whole() -> None:
    program = text(["G0 X0 Y0 Z1", "G13", "o1 while [1]", "G1 X1 F100", "G1 X0",
                    "o1 endwhile", "M2"])
    with pytest.raises(BudgetError) as err:
        partial(program, max_lines=1000)
    assert err.value.diagnostics[0].line == 2  # the refused line, then the bound
    assert err.value.bound == "max_lines"


def test_without_partial_every_error_is_raised_as_before() -> None:
    with pytest.raises(GcodeError) as err:
        interpret(text(with_line(4, "G13")), ISO)
    assert [(d.line, d.message) for d in err.value.diagnostics] == [(4, "unknown G code G13")]


def test_an_unknown_code_in_a_corpus_program_against_rs274() -> None:
    """An unknown G code in the middle of a real program: the motions before and after
    it are those rs274 makes of the program with that line blanked."""
    corpus_files()
    require_rs274()
    path: Path = CORPUS / "camotics__vcarve.ngc"
    lines = path.read_bytes().split(b"\n")
    at = len(lines) // 2  # 1-based line number of the bad line
    bad = [*lines[: at - 1], b"G13", *lines[at:]]
    blank = [*lines[: at - 1], b"", *lines[at:]]
    assert check_against_rs274(b"\n".join(blank), ISO, corpus_tools(), path.name) == "accepted"
    got = partial(b"\n".join(bad), tools=corpus_tools())
    assert [(d.line, d.column, d.message) for d in got.refused] == [
        (at, 1, "unknown G code G13")]
    ref = run_rs274(b"\n".join(blank), ISO, corpus_tools())
    r = ref.arrays()
    m = got.motions
    assert len(m) == r["kind"].shape[0]
    assert (m.line < at).any() and (m.line > at).any()  # motions on both sides
    np.testing.assert_array_equal(m.kind, r["kind"])
    np.testing.assert_array_equal(m.line, r["line"])
    assert np.all(np.abs(m.end - r["end"]).max(axis=1) <= r["tolerance"])
    same_motions(m, interpret(b"\n".join(blank), ISO, corpus_tools()).motions)


def test_a_call_of_a_missing_subroutine_stops_at_the_call() -> None:
    got = partial(text(["G0 X0 Y0 Z1", "G1 X1 F100", "o<nothere> call", "G1 X5", "M2"]))
    assert [d.line for d in got.refused] == [5]  # found at the end of the file
    assert "o<nothere> called at line 3" in got.refused[0].message
    assert got.stopped_at == 3  # the lines after the call were skipped looking for it
    assert got.motions.line.tolist() == [1, 2]


def test_the_motion_compensation_holds_back_is_let_go_at_a_stop() -> None:
    from pkmcheck.gcode import parse_tool_table

    tools = parse_tool_table("T1 P1 D2 Z0\n")
    lines = ["G21 G90 T1 M6", "G0 X0 Y0 Z1", "G41 D1", "G1 X10 F100", "G1 Y10",
             "G1 X20 E1", "G1 Y0", "G40", "M2"]
    got = partial(text(lines), tools=tools)
    assert got.stopped_at == 6
    # line 5's motion waits for the next block's; at the stop it goes as at an M2
    assert got.motions.line.tolist() == [2, 4, 5]
    ended = interpret(text([*lines[:5], "M2"]), ISO, tools)
    same_motions(got.motions, ended.motions)
