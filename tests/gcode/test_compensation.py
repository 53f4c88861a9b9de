"""Cutter radius compensation by hand: the compensator alone, then through the interpreter.

Numbers are derived on paper (unit tool radius, axis-aligned corners); the agreement with
LinuxCNC on many more programs is ``test_compensation_rs274.py``.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pkmcheck.errors import GcodeError
from pkmcheck.gcode import MotionKind, interpret, parse_tool_table
from pkmcheck.gcode.compensation.compensator import (
    Compensated,
    Compensator,
    Programmed,
    Side,
    find_turn,
)
from pkmcheck.gcode.program import run
from pkmcheck.kinematics.machine import load_machine

LINE, ARC, RAPID = MotionKind.LINE, MotionKind.ARC, MotionKind.RAPID
ISO = load_machine("isotropic")
TOOLS = parse_tool_table("T1 P1 D2\nT2 P2 D6\n")


def line_to(x: float, y: float, tag: int, z: float = 0.0) -> Programmed[int]:
    return Programmed(LINE, (x, y, z), tag, 1, tag)


def arc_to(x: float, y: float, cx: float, cy: float, turn: int, tag: int,
           z: float = 0.0) -> Programmed[int]:
    return Programmed(ARC, (x, y, z), tag, 1, tag, (cx, cy), turn)


def simple(out: list[Compensated[int]]) -> list[tuple[object, ...]]:
    return [(c.kind, tuple(round(v, 9) + 0.0 for v in c.start[:2]),
             tuple(round(v, 9) + 0.0 for v in c.end[:2]), c.payload) for c in out]


def test_find_turn() -> None:
    assert find_turn(1, 0, 0, 0, 1, 0, 1) == pytest.approx(math.pi / 2)
    assert find_turn(1, 0, 0, 0, -1, 0, 1) == pytest.approx(-3 * math.pi / 2)
    assert find_turn(1, 0, 0, 0, 1, 1, 0) == pytest.approx(2 * math.pi)  # a full circle
    assert find_turn(1, 0, 0, 0, 3, 0, 1) == pytest.approx(math.pi / 2 + 4 * math.pi)
    assert find_turn(1, 0, 0, 0, 0, 0, 1) == 0.0


def test_entry_concave_and_convex_corners() -> None:
    """Tool right, radius 1: up the Y axis to the origin, right to (10, 0), up to (10, 10).

    The entry ends one radius right of (0, 0), at (1, 0); the corner at the origin is
    concave for a tool below the X axis: the entry is cut back to (1, -1), where x = 1
    meets y = -1. The corner at (10, 0) is convex: a quarter arc around it, counter-
    clockwise from (10, -1) to (11, 0), carried by the block after the corner.
    """
    c: Compensator[int] = Compensator(Side.RIGHT, 1.0, (0.0, -10.0, 0.0))
    assert c.move(line_to(0, 0, 1)) == []  # held back: its end depends on the next block
    out = c.move(line_to(10, 0, 2))
    assert simple(out) == [(LINE, (0.0, -10.0), (1.0, -1.0), 1)]
    out = c.move(line_to(10, 10, 3))
    assert simple(out) == [(LINE, (1.0, -1.0), (10.0, -1.0), 2),
                           (ARC, (10.0, -1.0), (11.0, 0.0), 3)]
    assert out[1].center == (10.0, 0.0) and out[1].turn == 1
    out = c.flush(4, 1)
    assert simple(out) == [(LINE, (11.0, 0.0), (11.0, 10.0), 3)]
    assert c.tool == (11.0, 10.0, 0.0)


def test_left_side_outside_square_gets_arcs_of_the_radius() -> None:
    """Clockwise around a square with the tool left: outside, four arcs of radius 1."""
    c: Compensator[int] = Compensator(Side.LEFT, 1.0, (-5.0, -10.0, 0.0))
    out: list[Compensated[int]] = []
    for k, (x, y) in enumerate([(-5, -5), (-5, 5), (5, 5), (5, -5), (-5, -5)]):
        out += c.move(line_to(x, y, k))
    out += c.flush(9, 1)
    arcs = [m for m in out if m.kind == ARC]
    assert len(arcs) == 3  # the entry corner at (-5, -5) is straight on (collinear)
    for a in arcs:
        assert math.hypot(a.start[0] - a.center[0], a.start[1] - a.center[1]) == \
            pytest.approx(1.0)
        assert math.hypot(a.end[0] - a.center[0], a.end[1] - a.center[1]) == \
            pytest.approx(1.0)
        assert a.turn == -1  # clockwise, like the path
    lines = [m for m in out if m.kind == LINE]
    # the sides run one radius outside: x = -6, y = 6, x = 6, y = -6
    assert [round(v, 9) for v in (lines[1].start[0], lines[2].start[1], lines[3].start[0],
                                  lines[4].start[1])] == [-6.0, 6.0, 6.0, -6.0]


@pytest.mark.parametrize(("side", "radius"), [(Side.LEFT, 9.0), (Side.RIGHT, 11.0)])
def test_compensated_arc_keeps_its_centre(side: Side, radius: float) -> None:
    """A counter-clockwise arc of radius 10: tool left is inside (9), right outside (11)."""
    c: Compensator[int] = Compensator(side, 1.0, (10.0, -10.0, 0.0))
    c.move(line_to(10, 0, 1))
    out = c.move(arc_to(0, 10, 0, 0, 1, 2, z=-3))
    out += c.flush(3, 1)
    arc = out[-1]
    assert arc.kind == ARC and arc.center == (0.0, 0.0) and arc.turn == 1
    assert math.hypot(*arc.end[:2]) == pytest.approx(radius)
    assert arc.end[2] == -3.0  # the helix part stays with the arc
    assert math.hypot(*arc.start[:2]) == pytest.approx(radius)


def test_plunge_is_held_back_and_moved_with_the_corner() -> None:
    """A Z move between two lines waits with the first; both end at the intersection."""
    c: Compensator[int] = Compensator(Side.LEFT, 1.0, (0.0, -10.0, 5.0))
    c.move(line_to(0, 0, 1, z=5))
    assert c.move(line_to(0, 0, 2, z=-2)) == []
    out = c.move(line_to(-10, 0, 3, z=-2))  # a left turn: concave for a left tool
    assert simple(out) == [(LINE, (0.0, -10.0), (-1.0, -1.0), 1),
                           (LINE, (-1.0, -1.0), (-1.0, -1.0), 2)]
    assert out[1].end[2] == -2.0


def test_rapid_convex_corner_is_a_traverse() -> None:
    c: Compensator[int] = Compensator(Side.RIGHT, 1.0, (0.0, -10.0, 0.0))
    c.move(Programmed(RAPID, (0.0, 0.0, 0.0), 1, 1, 1))
    out = c.move(Programmed(RAPID, (-10.0, 0.0, 0.0), 2, 1, 2))
    assert [m.kind for m in out] == [RAPID, RAPID]
    assert simple(out)[1] == (RAPID, (1.0, 0.0), (0.0, 1.0), 2)


def test_errors_carry_the_block_position() -> None:
    c: Compensator[int] = Compensator(Side.LEFT, 3.0, (0.0, 0.0, 0.0))
    with pytest.raises(GcodeError) as exc:
        c.move(Programmed(LINE, (2.0, 2.0, 0.0), 7, 4, 0))
    d = exc.value.diagnostics[0]
    assert (d.line, d.column) == (7, 4)
    assert "entry move is not greater than the tool radius" in d.message
    c = Compensator(Side.LEFT, 3.0, (0.0, -20.0, 0.0))
    c.move(line_to(0, 0, 1))
    with pytest.raises(GcodeError, match="Tool radius not less than arc radius"):
        c.move(arc_to(-4, 0, -2, 0, 1, 2))  # inside an arc of radius 2


def test_line_numbers_are_the_blocks_that_made_the_motions() -> None:
    """Through the interpreter: the corner arcs carry the next block's line."""
    prog = (b"G21 G90 F300\nT1 M6\nG0 X-5 Y-10\nG41 D1\nG1 X-5 Y-5\nG1 X-5 Y5\n"
            b"G1 X5 Y5\nG1 X5 Y-5\nG40\nG1 X0 Y-10\nM2\n")
    m = interpret(prog, ISO, TOOLS).motions
    assert m.kind.tolist() == [0, 1, 1, 2, 1, 2, 1, 1]
    assert m.line.tolist() == [3, 5, 6, 7, 7, 8, 8, 10]
    np.testing.assert_allclose(m.end[1, :2], [-6, -5], atol=1e-12)
    np.testing.assert_allclose(m.center[3, :2], [-5, 5], atol=1e-12)
    # the exit move starts where compensation left the tool, not at the programmed point
    np.testing.assert_allclose(m.start[-1, :2], [6, -5], atol=1e-12)
    np.testing.assert_allclose(m.start[1:], m.end[:-1], atol=1e-12)


def test_fast_path_after_g40_starts_from_the_compensated_point() -> None:
    tail = b"".join(b"G1 X%d Y-20\n" % k for k in range(40))
    prog = b"G21 G90 F300\nT2 M6\nG0 X-20 Y-20\nG42 D2\nG1 X0 Y0\nG1 X20 Y0\nG40\n" + tail \
        + b"M2\n"
    fast = run(prog, ISO, TOOLS, fast=True).motions
    slow = run(prog, ISO, TOOLS, fast=False).motions
    np.testing.assert_allclose(fast.start, slow.start, atol=1e-12)
    np.testing.assert_allclose(fast.end, slow.end, atol=1e-12)
    np.testing.assert_array_equal(fast.line, slow.line)
    exit_move = int(np.flatnonzero(fast.line == 8)[0])
    np.testing.assert_allclose(fast.start[exit_move, :2], [20, -3], atol=1e-12)


def test_no_tool_table_means_radius_zero_and_a_notice() -> None:
    prog = b"G21 G90 F300\nG0 X0 Y0\nG42 D8\nG1 X10 Y0\nG1 X10 Y10\nG40\nM2\n"
    p = interpret(prog, ISO)
    np.testing.assert_allclose(p.motions.end[:, :2], [[0, 0], [10, 0], [10, 10]])
    named = [n for n in p.notices if "tool 8" in n.message]
    assert [n.line for n in named] == [3]
    assert "no tool table" in named[0].message and "radius 0" in named[0].message
    assert not any("zero radius" in n.message for n in p.notices)  # said once, not twice
    with pytest.raises(GcodeError, match="Requested tool 8 not found in the tool table"):
        interpret(prog, ISO, TOOLS)


def test_zero_radius_compensation_still_forbids_mode_changes() -> None:
    with pytest.raises(GcodeError) as exc:
        interpret(b"G21\nG41 D0\nG43 H1\nM2\n", ISO, TOOLS)
    d = exc.value.diagnostics[0]
    assert (d.line, d.column) == (3, 1)
    assert d.message == "Cannot change tool offset with cutter radius compensation on"


def test_a_pause_lets_held_back_motions_go() -> None:
    """After M1 the concave corner cannot cut back the line before the pause."""
    base = b"G21 G90 F300\nT1 M6\nG0 X0 Y-10\nG41 D1\nG1 X0 Y0\n%sG1 X-10 Y0\nM2\n"
    paused = interpret(base % b"M1\n", ISO, TOOLS).motions
    plain = interpret(base % b"", ISO, TOOLS).motions
    np.testing.assert_allclose(plain.end[1, :2], [-1, -1], atol=1e-12)  # cut back
    np.testing.assert_allclose(paused.end[1, :2], [-1, 0], atol=1e-12)  # as it was


finite = st.floats(-1e3, 1e3, allow_nan=False)


@st.composite
def programmed_moves(draw: st.DrawFn) -> list[Programmed[int]]:
    moves: list[Programmed[int]] = []
    for k in range(draw(st.integers(1, 8))):
        kind = draw(st.sampled_from([LINE, RAPID, ARC]))
        # repeated points and zero-length moves on purpose
        end = draw(st.sampled_from([(0.0, 0.0), (1.0, 0.0)]) | st.tuples(finite, finite))
        z = draw(finite)
        if kind == ARC:
            center = draw(st.tuples(finite, finite))
            turn = draw(st.sampled_from([-2, -1, 1, 2]))
            moves.append(Programmed(kind, (*end, z), k, 1, k, center, turn))
        else:
            moves.append(Programmed(kind, (*end, z), k, 1, k))
    return moves


@settings(max_examples=300, deadline=None)
@given(moves=programmed_moves(), side=st.sampled_from([Side.LEFT, Side.RIGHT]),
       radius=st.floats(1e-6, 50), inch=st.booleans())
def test_any_moves_give_a_connected_path_or_a_positioned_error(
        moves: list[Programmed[int]], side: Side, radius: float, inch: bool) -> None:
    c: Compensator[int] = Compensator(side, radius, (0.0, 0.0, 0.0), inch=inch)
    out: list[Compensated[int]] = []
    errors = []
    try:
        for m in moves:
            out += c.move(m)
        out += c.flush(99, 1)
    except GcodeError as exc:
        errors = list(exc.diagnostics)
    if errors:
        assert errors[0].line in {m.line for m in moves} | {99}
        return
    assert len(out) >= len(moves)
    for a, b in itertools.pairwise(out):
        assert a.end == b.start
    assert out[0].start == (0.0, 0.0, 0.0)
    assert [m.payload for m in out] == sorted(m.payload for m in out)


SOUP = ["G0", "G1", "G2", "G3", "G40", "G41 D1", "G42 D2", "G41.1 D3", "G42.1 D-2", "G41",
        "G20", "G21", "G90", "G91", "G93", "G94", "G17", "G18", "M1", "M2", "T1 M6", "G53",
        "G43 H1", "G92 X0", "G81 R1 Z-1", "G80"]
NUMBER = st.one_of(st.integers(-30, 30).map(str), st.sampled_from(["1e308", "0.0001", "-0"]))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.lists(st.one_of(st.sampled_from(SOUP),
                                   st.tuples(st.sampled_from("XYZIJRFP"), NUMBER)
                                   .map("".join)), max_size=5).map(" ".join), max_size=25))
def test_compensation_word_soup(lines: list[str]) -> None:
    """Motions (finite, connected, the same on both paths) or errors with positions."""
    data = ("G21 F100\n" + "\n".join(lines) + "\nG1 X1 Y1\n" * 30).encode()
    errors = []
    try:
        a = run(data, ISO, TOOLS, fast=True)
    except GcodeError as exc:
        errors = [d.format() for d in exc.diagnostics]
    if errors:
        assert all(":0:" not in e and e.split(": error: ")[1] for e in errors)
        with pytest.raises(GcodeError) as again:
            run(data, ISO, TOOLS, fast=False)
        assert [d.format() for d in again.value.diagnostics] == errors
        return
    b = run(data, ISO, TOOLS, fast=False)
    m = a.motions
    assert np.all(np.isfinite(m.end))
    np.testing.assert_allclose(m.start[1:], m.end[:-1], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(m.end, b.motions.end, atol=1e-9)
    np.testing.assert_array_equal(m.line, b.motions.line)


@pytest.mark.parametrize(("inch", "gouges"), [(False, False), (True, True)])
def test_arc_cut_back_slack_is_in_program_units(inch: bool, gouges: bool) -> None:
    """interp_queue.cc: an arc may end up sweeping .0254 (mm) or .001 (inch) more than
    programmed; here it sweeps 0.01 rad more."""
    from pkmcheck.gcode.compensation.compensator import _Queued

    c: Compensator[int] = Compensator(Side.LEFT, 1.0, (1.0, 0.0, 0.0), inch=inch)
    c._enqueue(_Queued(ARC, [0.0, 1.0, 0.0], 1, center=(0.0, 0.0), turn=1,
                       sweep=math.pi / 2))
    c._set_endpoint(1.0, 0.0)
    a = math.pi / 2 + 0.01
    if gouges:
        with pytest.raises(GcodeError, match="Arc move in concave corner"):
            c._move_endpoint_and_flush(math.cos(a), math.sin(a), 5, 1)
    else:
        out = c._move_endpoint_and_flush(math.cos(a), math.sin(a), 5, 1)
        assert out[0].end[:2] == (math.cos(a), math.sin(a))


def test_held_back_motions_keep_the_call_that_made_them() -> None:
    """The side made in the first call is let go during the second: it still says it
    comes from the first call's line."""
    prog = (b"G21 G90 F300\nT1 M6\nG0 X-10 Y-10\nG41 D1\nG1 X0 Y0\no<side> sub\n"
            b"  G1 X#1 Y#2\no<side> endsub\no<side> call [20] [0]\no<side> call [20] [20]\n"
            b"G1 X0 Y20\nG40\nG1 X-10 Y30\nM2\n")
    m = interpret(prog, ISO, TOOLS).motions
    assert m.line.tolist() == [3, 5, 7, 7, 7, 11, 13]
    assert [m.called_from(i) for i in range(len(m))] == [(), (), (9,), (9,), (10,), (), ()]
    np.testing.assert_allclose(m.end[3, :2], [19, 1], atol=1e-12)  # cut back at the corner


def test_plunges_held_back_are_bounded(monkeypatch: pytest.MonkeyPatch) -> None:
    import pkmcheck.gcode.compensation.compensator as compensation

    monkeypatch.setattr(compensation, "MAX_HELD_BACK", 5)
    c: Compensator[int] = Compensator(Side.LEFT, 1.0, (0.0, -10.0, 0.0))
    c.move(line_to(0, 0, 1))
    for k in range(4):
        c.move(line_to(0, 0, 2 + k, z=-k))
    with pytest.raises(GcodeError) as exc:
        c.move(line_to(0, 0, 9, z=1))
    assert exc.value.diagnostics[0].line == 9
    assert "more than 5 motions" in exc.value.diagnostics[0].message


@pytest.mark.parametrize("fast", [True, False])
def test_a_gouge_is_reported_once_on_its_own_line(fast: bool) -> None:
    # found by an independent check: the concave corner of line 11 cannot be reached; the
    # compensator held that motion back, and handing it on at M2 reported the error again
    # on line 12 (and on 12 and 13 with the exit split over two lines). rs274 reports 11.
    tools = parse_tool_table("T2 P2 Z0 D5.08\n")
    head = ("G21 G90 G17 G94\nG0 X0 Y0 Z5\nF100\nT2 M6\nG41 D2\nG1 X30 Y0\n"
            "G3 X30 Y20 I0 J10\nG1 X10\nG2 X0 Y10 I0 J-10\nG1 Y0\n")
    for tail, lines in (("G40 G1 X-20\nM2\n", [11]), ("G40\nG1 X-20\nM2\n", None)):
        with pytest.raises(GcodeError) as info:
            run(head + tail, load_machine("isotropic"), tools, fast=fast)
        got = [d.line for d in info.value.diagnostics]
        assert len(got) == 1, info.value.diagnostics
        assert lines is None or got == lines
        assert "gouging" in info.value.diagnostics[0].message
