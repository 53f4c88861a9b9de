"""Unit tests of the interpreter: values, modes, offsets, errors, notices, tool tables."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pkmcheck.errors import GcodeError, ToolTableError
from pkmcheck.gcode import MotionKind, interpret, parse_tool_table
from pkmcheck.gcode.program import run
from pkmcheck.kinematics.machine import MachineDescription, load_machine

ISO = load_machine("isotropic")


def machine_with(**fields: object) -> MachineDescription:
    data = ISO.model_dump()
    data.update(fields)
    return MachineDescription.model_validate(data)


def errors_of(program: str | bytes, **kw: object) -> list[tuple[int, int, str]]:
    with pytest.raises(GcodeError) as exc:
        interpret(program, ISO, **kw)  # type: ignore[arg-type]
    return [(d.line, d.column, d.message) for d in exc.value.diagnostics]


@pytest.mark.parametrize("fast", [True, False])
def test_straight_moves_and_feeds(fast: bool) -> None:
    p = run(b"G21 G90\nG0 X10 Y5\nG1 X20 F100\nY7 Z-1\nM2\n", ISO, None, fast=fast)
    m = p.motions
    assert m.kind.tolist() == [MotionKind.RAPID, MotionKind.LINE, MotionKind.LINE]
    np.testing.assert_array_equal(m.start[0], [0, 0, 0])
    np.testing.assert_array_equal(m.end, [[10, 5, 0], [20, 5, 0], [20, 7, -1]])
    np.testing.assert_array_equal(m.start[1:], m.end[:-1])
    assert math.isnan(m.feed[0])
    assert m.feed[1:].tolist() == [100.0, 100.0]
    assert m.line.tolist() == [2, 3, 4]


@pytest.mark.parametrize("fast", [True, False])
def test_inch_and_incremental(fast: bool) -> None:
    p = run(b"G20 G91 F10\nG1 X1 Y2\nX1\nG90 G21 X0\nM2\n", ISO, None, fast=fast)
    m = p.motions
    np.testing.assert_allclose(m.end, [[25.4, 50.8, 0], [50.8, 50.8, 0], [0, 50.8, 0]])
    assert m.feed[0] == pytest.approx(10.0)  # F10 read before G20 takes effect (LinuxCNC)
    assert p.units == "inch"


def test_feed_after_g20_is_read_in_inches() -> None:
    m = interpret(b"G20\nG1 X1 F10\nM2\n", ISO).motions
    assert m.feed[0] == pytest.approx(254.0)


@pytest.mark.parametrize("fast", [True, False])
def test_arcs_ijk_and_r(fast: bool) -> None:
    prog = b"G21 G17 F100\nG0 X10\nG3 X0 Y10 I-10 J0\nG2 X10 Y0 R-10\nM2\n"
    m = run(prog, ISO, None, fast=fast).motions
    assert m.kind.tolist() == [0, 2, 2]
    np.testing.assert_allclose(m.center[1], [0, 0, 0], atol=1e-12)
    assert m.direction.tolist() == [0, 1, -1]
    # R-10 (negative: the long way) from (0,10) to (10,0) clockwise: centre at (10, 10)
    np.testing.assert_allclose(m.center[2], [10, 10, 0], atol=1e-9)


def test_helix_turns_and_planes() -> None:
    prog = b"G21 F100\nG0 X10\nG3 X10 Y0 I-10 Z-5 P3\nG18 G2 X0 Z5 I-10 K0\nM2\n"
    m = interpret(prog, ISO).motions
    assert m.turns.tolist() == [0, 2, 0]
    assert m.plane.tolist()[1:] == [0, 1]
    np.testing.assert_allclose(m.end[1], [10, 0, -5])
    np.testing.assert_allclose(m.center[1], [0, 0, 0])
    # G18: centre's Y (normal) is the start's Y
    np.testing.assert_allclose(m.center[2], [0, 0, -5])


def test_arc_radius_tolerance_is_linuxcnc_2_9() -> None:
    ok = b"G21 F100\nG1 X200\nG2 X100 Y100.05 I-100\nM2\n"  # 0.05 mm off, 0.05 %
    assert len(interpret(ok, ISO).motions) == 2
    errs = errors_of(b"G21 F100\nG1 X20\nG2 X10 Y10.0285 I-10\nM2\n")
    assert errs[0][0] == 3
    msg = errs[0][2]
    assert "start=(X20.0000, Y0.0000)" in msg and "centre=(X10.0000, Y0.0000)" in msg
    assert "r1=10.0000 r2=10.0285" in msg and "abs_err=0.0285" in msg


def test_offsets_g92_g53_and_work_offset_column() -> None:
    machine = machine_with(work_offsets={"G54": (1.0, 2.0, 3.0), "G55": (10.0, 0.0, 0.0)})
    prog = b"G21\nG0 X1\nG92 X0\nG0 X1\nG55 G0 Y1\nG53 G0 X0\nG92.1\nG0 X0\nM2\n"
    m = interpret(prog, machine).motions
    # G55 keeps the machine position: Y moves, X stays at 3
    np.testing.assert_allclose(m.end[:, 0], [2.0, 3.0, 3.0, 0.0, 10.0])
    np.testing.assert_allclose(m.work_offset[0], [1, 2, 3])
    np.testing.assert_allclose(m.work_offset[1], [2, 2, 3])  # G54 + G92 (X +1)
    np.testing.assert_allclose(m.end - m.work_offset, [[1, -2, -3], [1, -2, -3], [-8, 1, 0],
                                                        [-11, 1, 0], [0, 1, 0]])


def test_initial_position_and_home() -> None:
    machine = machine_with(initial_position=(5.0, 6.0, 7.0),
                           stored_positions={"G28": (1.0, 2.0, 3.0), "G30": (0.0, 0.0, 0.0)})
    m = interpret(b"G21\nG28 X10\nM2\n", machine).motions
    np.testing.assert_allclose(m.start[0], [5, 6, 7])
    np.testing.assert_allclose(m.end, [[10, 6, 7], [1, 6, 7]])


def test_tool_length_offsets() -> None:
    tools = parse_tool_table("T1 P1 Z10 ;ten\nT2 Z-2.5 D6\n")
    m = interpret(b"G21\nG43 H1\nG0 Z0\nG43.1 Z1\nG0 Z0\nG49 G0 Z0\nM2\n", ISO, tools).motions
    np.testing.assert_allclose(m.end[:, 2], [10, 1, 0])
    assert errors_of(b"G21\nG43 H3\nM2\n", tools=tools)[0][:2] == (2, 5)
    # without a table: zero length, and a notice naming the tool and the line
    p = interpret(b"G21\nG43 H1\nG0 Z0\nM2\n", ISO)
    assert p.motions.end[0, 2] == 0.0
    assert any(n.line == 2 and "tool 1" in n.message and "no tool table" in n.message
               for n in p.notices)


def test_canned_cycle_g81_g99() -> None:
    m = interpret(b"G21 F100\nG0 Z10\nG99 G81 X1 Y1 Z-2 R2\nX2\nG80\nM2\n", ISO).motions
    assert m.kind.tolist() == [0, 0, 0, 1, 0, 0, 1, 0]
    np.testing.assert_allclose(m.end[1:4], [[1, 1, 10], [1, 1, 2], [1, 1, -2]])
    np.testing.assert_allclose(m.end[-1], [2, 1, 2])


def test_all_errors_reported_with_positions() -> None:
    errs = errors_of("G21 F100\nG1 X#<nope>\nG1 X#0\nG1 X[1/0]\nG41 D4\nG33 X1 K1\nG76 X1\n"
                     "G5 X1\nG7\nG1 X1 (open\n", tools=parse_tool_table("T4 D6\n"))
    assert errs == [
        (2, 5, "named parameter #<nope> not defined"),
        (3, 5, "parameter number 0 out of range (1 to 5601)"),
        (4, 7, "attempt to divide by zero"),
        (6, 1, "spindle not turning in G33 (give M3 or M4 first)"),
        (7, 1, "G76 lathe cycle (threading): this machine is a mill"),
        (8, 1, "G5: cannot convert a spline with cutter radius compensation"),
        (9, 1, "G7 lathe diameter mode: this machine is a mill"),
        (10, 7, "comment opened here is not closed on this line"),
    ]


def test_error_cap_and_format() -> None:
    with pytest.raises(GcodeError) as exc:
        interpret("#1=[1/0]\n" * 500, ISO, name="part.nc")
    assert len(exc.value.diagnostics) == 100
    assert exc.value.diagnostics[0].format() == \
        "part.nc:1:6: error: attempt to divide by zero"


def test_feed_move_before_f_is_an_error() -> None:
    assert errors_of(b"G21\nG1 X1\nM2\n")[0][:2] == (2, 1)
    assert errors_of(b"G21 G93 F10\nG1 X1\nM2\n")[0][:2] == (2, 1)


def test_notices_and_program_end() -> None:
    p = interpret(b"G21 S1000 M3\nG0 X1\nM8\nG64 P0.01\nM2\nG0 X5\n", ISO)
    text = " | ".join(f"{n.line}:{n.message}" for n in p.notices)
    # what the answer assumed first, the words outside the motion model last, in one line
    assert [n.line for n in p.notices] == [4, 6, 1]
    assert text.startswith("4:G61/G64")
    assert "6:lines after the end" in text
    assert text.endswith("1:read but not part of the motion model, nothing to check: "
                         "M3 (spindle) line 1, S (spindle speed) line 1, M8 (coolant) line 3")
    assert len(p.motions) == 1
    p2 = interpret(b"G0 X1\n", ISO)
    assert any("no M2 or M30" in n.message for n in p2.notices)


def test_percent_delimited_program() -> None:
    p = interpret(b"%\nG21 G0 X1\n%\nG0 X2\n", ISO)
    assert p.motions.end[:, 0].tolist() == [1.0]


@pytest.mark.parametrize("ending", [b"\n", b"\r\n", b"\r\r\n", b"\r"])
def test_line_ends(ending: bytes) -> None:
    prog = ending.join([b"G21 F100", b"G1 X1", b"G1 X2 (c)", b"M2"]) + ending
    m = interpret(prog, ISO).motions
    assert m.line.tolist() == [2, 3]
    assert m.end[:, 0].tolist() == [1.0, 2.0]


def test_empty_and_binary_inputs() -> None:
    assert len(interpret(b"", ISO).motions) == 0
    errs = errors_of(b"G0 X1\n\xff\xfe\x00G1\n")
    assert errs[0][:2] == (2, 1)


def test_tool_table_parsing() -> None:
    t = parse_tool_table("; header\nT1 P1 Z1.5 D6.0 ;first\n t2 p5 x0.5 z-2\n")
    assert t.get(1) is not None and t.get(1).offset == (0.0, 0.0, 1.5)  # type: ignore[union-attr]
    assert t.get(1).diameter == 6.0 and t.get(1).comment == "first"  # type: ignore[union-attr]
    assert t.get(2).pocket == 5 and t.get(2).offset == (0.5, 0.0, -2.0)  # type: ignore[union-attr]
    with pytest.raises(ToolTableError) as exc:
        parse_tool_table("T1 Z1\nT1 Z2\nP3 Z1\nT4 K9\n")
    assert [(d.line, d.column) for d in exc.value.diagnostics] == [(2, 1), (3, 1), (4, 4)]


def test_polar_end_points_by_hand() -> None:
    p = interpret("G21 F100\nG0 @10 ^30\nG1 ^120\nG91 G1 @-4\nG1 ^-90 Z1\n"
                  "G90 G81 @2 ^180 R3 Z-1\nM2\n", ISO)
    s3 = math.sqrt(3.0)
    ends = p.motions.end
    np.testing.assert_allclose(ends[0], [5 * s3, 5.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(ends[1], [-5.0, 5 * s3, 0.0], atol=1e-12)
    np.testing.assert_allclose(ends[2], [-3.0, 3 * s3, 0.0], atol=1e-12)
    np.testing.assert_allclose(ends[3], [3 * s3, 3.0, 1.0], atol=1e-12)  # 120 - 90 = 30
    # the cycle: up to R, over the hole at (-2, 0), down to Z-1, back to R
    np.testing.assert_allclose(ends[4:], [[3 * s3, 3, 3], [-2, 0, 3], [-2, 0, -1],
                                          [-2, 0, 3]], atol=1e-12)


@pytest.mark.parametrize(("program", "where", "says"), [
    ("G0 X1 @3", (2, 4), "and an X word"),
    ("G18\nG0 @1", (3, 4), "only be used in the G17 plane"),
    ("G0 @1", (2, 4), "without an angle (^) at the origin"),
    ("G91 G0 X0 ^30", (2, 8), "and an X word"),
    ("G91 G0 ^30", (2, 8), "(G91) polar motion from the origin"),
    ("G92 @1", (2, 5), "can only be used for motion"),
    ("G53 G0 @1 ^2", (2, 8), "cannot be used with G53"),
])
def test_polar_errors_name_the_word(program: str, where: tuple[int, int], says: str) -> None:
    (line, col, message), *_ = errors_of(f"G21 F100\n{program}\nM2\n")
    assert (line, col) == where and says in message, message


def test_m72_restores_the_saved_modes_by_hand() -> None:
    # F comes back with one decimal (LinuxCNC's "F%.1f"), in the restored units
    p = interpret("G21 F123.45\nM70\nG20 G91\nG1 X1 F2\nM72\nG1 X10\nM2\n", ISO)
    m = p.motions
    np.testing.assert_allclose(m.end[:, 0], [25.4, 10.0])
    assert m.feed.tolist() == [2 * 25.4, 123.5]
    # ... and only when it differs (rs274 2.9): an unchanged feed keeps its digits
    p = interpret("G21 F123.45\nM70\nG91\nM72\nG1 X10\nM2\n", ISO)
    assert p.motions.feed.tolist() == [123.45]
    # M73 in a call restores on return, M70 does not, M71 stops the restore
    calls = ("o<s> sub\nM7{}\nG91{}\nG1 X1\no<s> endsub\nG21 F100\nG0 X5\n"
             "o<s> call\nG1 X1\nM2\n")
    assert interpret(calls.format(3, ""), ISO).motions.end[-1, 0] == 1.0
    assert interpret(calls.format(0, ""), ISO).motions.end[-1, 0] == 7.0
    assert interpret(calls.format(3, "\nM71"), ISO).motions.end[-1, 0] == 7.0


def test_m72_without_a_saved_state_is_an_error() -> None:
    message = "no saved modal state to restore at this call level"
    for program, where in (("G21\nM72\nM2\n", (2, 1)), ("G21\nM70\nM71\nG0 X1 M72\nM2\n", (4, 7)),
                           ("G21\nM70\no<s> sub\nM72\no<s> endsub\no<s> call\nM2\n", (4, 1))):
        (line, col, msg), *_ = errors_of(program)
        assert (line, col) == where and message in msg, (program, msg)
    # the restore runs G-code: the plane comes back before G40 does, refused under G41
    tools = parse_tool_table("T4 P4 Z1 D6\n")
    with pytest.raises(GcodeError) as exc:
        interpret("G21 F10\nT4 M6\nG18\nM70\nG17\nG41\nM72\nM2\n", ISO, tools)
    d = exc.value.diagnostics[0]
    assert (d.line, d.column) == (7, 1) and d.message == (
        "restoring the saved modal state ('G18 G40') failed: Cannot change planes with "
        "cutter radius compensation on")


@pytest.mark.parametrize(("program", "col", "message"), [
    ("G7", 1, "G7 lathe diameter mode: this machine is a mill"),
    ("G0 X1 G8", 7, "G8 lathe radius mode: this machine is a mill"),
    ("G70 P1 Q2", 1, "G70 lathe cycle (finishing): this machine is a mill"),
    ("G71 P1 Q2 D1", 1, "G71 lathe cycle (roughing): this machine is a mill"),
    ("G71.1 P1 Q2", 1, "G71.1 lathe cycle (roughing): this machine is a mill"),
    ("G71.2 P1 Q2", 1, "G71.2 lathe cycle (roughing): this machine is a mill"),
    ("G72 P1 Q2", 1, "G72 lathe cycle (facing): this machine is a mill"),
    ("G72.1 P1 Q2", 1, "G72.1 lathe cycle (facing): this machine is a mill"),
    ("G72.2 P1 Q2", 1, "G72.2 lathe cycle (facing): this machine is a mill"),
    ("G76 P1 Z-1 I1 J1 K1", 1, "G76 lathe cycle (threading): this machine is a mill"),
    ("G[70 + 1] P1 Q2", 1, "G71 lathe cycle (roughing): this machine is a mill"),
    ("G0 X1 A10", 7, "no A axis on this machine (it has X, Y and Z)"),
    ("G1 F10 B2", 8, "no B axis on this machine (it has X, Y and Z)"),
    ("G0 C#1", 4, "no C axis on this machine (it has X, Y and Z)"),
    ("G0 U1", 4, "no U axis on this machine (it has X, Y and Z)"),
    ("G0 Y2 v1", 7, "no V axis on this machine (it has X, Y and Z)"),
    ("G0 W[1 + 2]", 4, "no W axis on this machine (it has X, Y and Z)"),
])
def test_lathe_codes_and_missing_axes_say_why(program: str, col: int, message: str) -> None:
    assert errors_of(f"G21\n{program}\nM2\n") == [(2, col, message)]


def test_probe_moves_by_hand() -> None:
    p = interpret("G21 F50\nG0 X1 Y2 Z5\nG38.2 Z-3\nG1 X#5061 Y#5062 Z[#5063 + #5070]\n"
                  "G20 G38.3 X1\nG0 Z[#5063 + 1]\nM2\n", ISO)
    m = p.motions
    # the probe is a feed move all the way to its target; the program goes on from there
    assert m.kind.tolist() == [0, 1, 1, 1, 0]
    np.testing.assert_allclose(m.start[1], [1, 2, 5])
    np.testing.assert_allclose(m.end[1], [1, 2, -3])
    assert m.feed[1] == 50.0
    np.testing.assert_allclose(m.end[2], [1, 2, -2])  # #5061-#5063 the target, #5070 = 1
    np.testing.assert_allclose(m.end[3], [25.4, 2, -2])
    np.testing.assert_allclose(m.end[4], [25.4, 2, -2 + 25.4])  # #5063 in inches
    assert any(n.line == 3 and "G38.2 probe move" in n.message
               and "depends on contact" in n.message for n in p.notices)
    # G38.x is a motion mode: axis words alone probe again
    m = interpret("G21 F50\nG38.3 Z-1\nZ-2\nM2\n", ISO).motions
    assert m.kind.tolist() == [1, 1] and m.end[1, 2] == -2.0
    # in inverse time a probe has no speed (rs274 reads it without F): refused
    assert errors_of("G21 F50\nG93\nG38.2 Z-1 F5\nM2\n")[0][:2] == (3, 1)


def test_spindle_synchronised_moves_by_hand() -> None:
    p = interpret("G21 M3 S400\nG0 X1 Z5\nG33 Z-5 K2\nG33.1 Z-9 K1 I3\nG0 Z5\n"
                  "G20 G33.1 Z0 K0.1 I0.5\nM2\n", ISO)
    m = p.motions
    assert m.kind.tolist() == [0, 1, 1, 1, 0, 1, 1]
    assert m.feed[1:4].tolist() == [800.0, 400.0, 1200.0]  # K S, and I S K on the way out
    np.testing.assert_allclose(m.end[2], [1, 0, -9])
    np.testing.assert_allclose(m.end[3], [1, 0, -5])  # back where the tap began
    np.testing.assert_allclose(m.feed[5:], [0.1 * 25.4 * 400] * 2)  # I below 1 counts as 1
    assert any("G33 spindle-synchronised move" in n.message for n in p.notices)
    # no speed, no move: refused (rs274 accepts S0, where the move never advances)
    assert errors_of("G21 M3\nG33 Z-1 K1\nM2\n")[0][:2] == (2, 1)
    assert "cutter radius compensation" in errors_of(
        "G21 M3 S100 F100\nG41.1 D2 G1 X10\nG33 X20 K1\nM2\n")[0][2]
