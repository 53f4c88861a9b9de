"""The path control mode (G61, G61.1, G64 P Q) and the dwells each motion is queued with.

rs274's canon output (``SET_MOTION_CONTROL_MODE``, ``SET_NAIVECAM_TOLERANCE``, ``DWELL``)
is compared with every differential test (tests/support/rs274.py); these tests hold the
values LinuxCNC's ``convert_control_mode`` gives by hand, the controller's start-up mode,
the fast path and the chunks a long program is handed out in.
"""

from __future__ import annotations

import numpy as np
import pytest

from pkmcheck.gcode import interpret
from pkmcheck.gcode.motions import Motions, PathControl
from pkmcheck.kinematics.machine import load_machine

ISO = load_machine("isotropic")
STOP, EXACT, G64 = PathControl.EXACT_STOP, PathControl.EXACT_PATH, PathControl.CONTINUOUS


def modes(m: Motions) -> list[tuple[int, float, float]]:
    mode, p, q = m.path_control()
    return [(int(a), round(float(b), 9), round(float(c), 9)) for a, b, c in zip(mode, p, q,
                                                                             strict=True)]


def test_modes_as_linuxcnc_reads_them() -> None:
    program = (b"G21 G1 X1 F100\n"          # the controller's start-up G64 P0.001 in
               b"G64 P0.01 Q0.02\nG1 X2\n"  # P and Q
               b"G61\nG1 X3\n"
               b"G61.1\nG1 X4\n"
               b"G20 G64 P0.001\nG1 X0.1\n"  # inches, Q takes P's value
               b"G64\nG1 X0.2\n"            # no P: 0, Q 0
               b"G21 G64 P-1 Q0.5\nG1 X3\n"  # a negative P is 0; Q as given
               b"M2\n")
    m = interpret(program, ISO).motions
    assert modes(m) == [(G64, 0.0254, 0.0), (G64, 0.01, 0.02), (EXACT, 0.0, 0.0),
                        (STOP, 0.0, 0.0), (G64, 0.0254, 0.0254), (G64, 0.0, 0.0),
                        (G64, 0.0, 0.5)]
    assert m.dwell is None and m.final_dwell == 0.0


def test_fast_path_runs_carry_the_mode() -> None:
    # long runs of plain lines go to the vectorised path: each run takes the mode in force
    run = b"".join(f"G1 X{k % 7} Y{k % 5}\n".encode() for k in range(300))
    m = interpret(b"G21 G90 F600\nG61.1\n" + run + b"G64 P0.05\n" + run + b"M2\n",
                  ISO).motions
    mode, p, _ = m.path_control()
    assert (mode[:300] == STOP).all() and (mode[300:] == G64).all()
    assert np.array_equal(p[300:], np.full(300, 0.05))
    # one mode throughout: a broadcast column, no memory per motion
    one = interpret(b"G21 G90 F600\n" + run + b"M2\n", ISO).motions
    assert one.path is not None and one.path.strides == (0,)


def test_dwells_before_motions_and_after_the_last() -> None:
    m = interpret(b"G21 F100\nG4 P0.5\nG1 X1\nG4 P1\nG4 P0.25\nG1 X2\nG1 X3\nG4 P2\nM2\n",
                  ISO).motions
    assert m.dwell is not None
    assert np.nan_to_num(m.dwell, nan=-1.0).tolist() == [0.5, 1.25, -1.0]  # NaN: none
    assert m.final_dwell == 2.0


def test_spindle_coolant_and_tool_commands_hold_the_queue() -> None:
    # the task waits for the motion before M3-M5, M6, M7-M9: 0 s, the queue runs dry
    m = interpret(b"G21 F100\nG1 X1\nM3 S1000\nG1 X2\nG1 X3\nM8 G1 X4\nT1 M6\nG1 X5\n"
                  b"M2\n", ISO).motions
    assert m.dwell is not None
    assert np.isnan(m.dwell).tolist() == [True, False, True, False, False]
    assert np.nan_to_num(m.dwell).tolist() == [0.0] * 5


@pytest.mark.parametrize(("between", "holds"), [
    ("S1200", True),                # SET_SPINDLE_SPEED: every S word, its value or not
    ("S1200 G1 X1.5", True),        # before the block's own motion
    ("(MSG, look)", True),          # MESSAGE: the operator display
    ("(DEBUG, at #5420)", True),    # #5599 is 1 at start: DEBUG is a message
    ("#5599 = 0\n(DEBUG, x)", False),
    ("(PRINT, x)", False),          # to the terminal only
    ("M64 P0", True), ("M65 P0", True), ("M66 P0 L0", True), ("M68 E0 Q1", True),
    ("M52 P1", True),               # adaptive feed
    ("M62 P0", False), ("M63 P0", False), ("M67 E0 Q1", False),  # with the next motion
    ("M50 P0", False), ("M53 P0", False),
    # the offsets: SET_G92_OFFSET, USE_TOOL_LENGTH_OFFSET, SET_G5X_OFFSET
    ("G92 X1", True), ("G92.1", True), ("G92.2", True), ("G52 X1", True),
    ("G43.1 Z1", True), ("G49", True),
    ("G55", True), ("G54", False),  # the system in force: nothing sent
    ("G10 L2 P1 X1", True), ("G10 L2 P0 X1", True), ("G10 L2 P3 X1", False),
    ("G10 L20 P1 X1", True),
])
def test_what_linuxcnc_s_task_waits_for_holds_the_queue(between: str, holds: bool) -> None:
    """The commands the task waits for the motion before (emcTaskCheckPreconditions):
    a hold (0 s) before the next motion; the others go on with the queue. The same from
    a file whose other lines the fast path reads."""
    text = f"G21 F100\nG1 X1\n{between}\nG1 X2\nG1 X3\nM2\n".encode()
    m = interpret(text, ISO).motions
    held = [] if m.dwell is None else np.flatnonzero(~np.isnan(m.dwell)).tolist()
    assert held == ([1] if holds else [])
    if holds:
        assert m.dwell is not None and float(np.nansum(m.dwell)) == 0.0
    fast = b"G21 F100\n" + b"".join(b"G1 X%d\n" % k for k in range(1, 200)) + \
        between.encode() + b"\n" + b"".join(b"G1 X%d\n" % k for k in range(200, 400)) + b"M2\n"
    m = interpret(fast, ISO).motions
    held = [] if m.dwell is None else np.flatnonzero(~np.isnan(m.dwell)).tolist()
    assert held == ([199] if holds else [])


@pytest.mark.parametrize(("between", "flushes"), [
    ("G64 P0.01 Q0.01", True),  # SET_MOTION_CONTROL_MODE: every G61, G61.1, G64 word
    ("G64", True), ("G61", True), ("G61.1", True),
    ("M48", True), ("M49", True), ("M50 P1", True), ("M51 P0", True), ("M53 P1", True),
    ("M62 P0", True), ("M63 P1", True), ("M67 E0 Q1", True),  # synchronised outputs
    ("(LOG,a line)", True),
    ("(LOGOPEN,f.txt)", False), ("(LOGCLOSE)", False), ("(PRINT, x)", False),
    ("(a comment)", False), ("M52 P1", False),  # a hold (the dwell column) instead
    ("G17", False), ("F100", False),  # the feed unchanged
])
def test_what_ends_g64_q_s_chain_without_a_hold(between: str, flushes: bool) -> None:
    """The canon calls that flush the chain of merged moves (``flush_segments``) while
    the queue runs on: the next motion's ``segment_flush``, from the general path and
    from a file the fast path reads, and in the chunks a long program is handed out in."""
    from pkmcheck.gcode.motions import concat_motions

    text = f"G21 F100 G64 P0.01 Q0.01\nG1 X1\n{between}\nG1 X2\nG1 X3\nM2\n".encode()
    m = interpret(text, ISO).motions
    assert m.segment_flush is not None  # the first line's G64
    assert np.flatnonzero(m.segment_flush).tolist() == ([0, 1] if flushes else [0])
    fast = b"G21 F100\n" + b"".join(b"G1 X%d\n" % k for k in range(1, 200)) + \
        between.encode() + b"\n" + b"".join(b"G1 X%d\n" % k for k in range(200, 400)) + b"M2\n"
    m = interpret(fast, ISO).motions
    flushed = [] if m.segment_flush is None else np.flatnonzero(m.segment_flush).tolist()
    assert flushed == ([199] if flushes else [])
    chunks: list[Motions] = []
    rest = interpret(fast, ISO, sink=chunks.append, chunk=64).motions  # after the last
    whole = concat_motions([*chunks, rest])
    assert len(chunks) > 2 and len(whole) == len(m)
    assert (np.array_equal(whole.segment_flush, m.segment_flush) if flushes
            else whole.segment_flush is None)


def test_a_probe_holds_the_queue_before_and_after_it() -> None:
    """The task waits for the motion before a probe, and the interpreter for the probe
    before it reads on: holds before the probe move and after it."""
    m = interpret(b"G21 F100\nG1 X1\nG38.2 Z-5\nG1 X2\nG1 X3\nM2\n", ISO).motions
    assert m.dwell is not None
    assert np.flatnonzero(~np.isnan(m.dwell)).tolist() == [1, 2]
    assert np.nansum(m.dwell) == 0.0


def test_canned_cycles_run_in_exact_path_and_dwell() -> None:
    # G82: the rise to R in the mode in force, then the cycle's moves in G61 with the
    # dwell at the bottom of each hole; G64 P0.1 again after it
    m = interpret(b"G21 G90 F100 G64 P0.1\nG0 Z-2\nG82 X1 Y1 Z-3 R1 P0.75 L2 G91\n"
                  b"G90 G1 X0\nM2\n", ISO).motions
    got = modes(m)
    assert got[0] == got[1] == (G64, 0.1, 0.1)  # the rapid, the rise to R
    assert all(g == (EXACT, 0.0, 0.0) for g in got[2:-1])
    assert got[-1] == (G64, 0.1, 0.1)
    assert m.dwell is not None
    bottoms = np.flatnonzero(m.dwell > 0)
    assert m.dwell[bottoms].tolist() == [0.75, 0.75]
    # each dwell comes after a feed to the bottom (G91: R at -2 + 1, the bottom 3 below)
    assert m.kind[bottoms - 1].tolist() == [1, 1]
    assert m.end[bottoms - 1, 2].tolist() == [-4.0, -4.0]


def test_chunks_carry_modes_and_dwells() -> None:
    run = b"".join(f"G1 X{k % 7}\n".encode() for k in range(50))
    program = (b"G21 F600 G61\n" + run + b"G4 P1\nG64 P0.2\n" + run + b"G4 P3\nM2\n")
    whole = interpret(program, ISO).motions
    parts: list[Motions] = []
    last = interpret(program, ISO, sink=parts.append, chunk=16)
    chunks = [*parts, last.motions]
    assert sum(len(c) for c in chunks) == len(whole) == 100
    assert np.concatenate([c.path_control()[0] for c in chunks]).tolist() == \
        whole.path_control()[0].tolist()
    dwell = np.concatenate([c.dwell if c.dwell is not None else np.full(len(c), np.nan)
                            for c in chunks])
    assert whole.dwell is not None
    assert np.nan_to_num(dwell, nan=-1).tolist() == np.nan_to_num(whole.dwell, nan=-1
                                                                  ).tolist()
    assert np.nan_to_num(whole.dwell, nan=-1).tolist() == [-1.0] * 50 + [1.0] + [-1.0] * 49
    assert chunks[-1].final_dwell == whole.final_dwell == 3.0


def test_mode_change_under_compensation_is_refused() -> None:
    from pkmcheck.errors import GcodeError
    from pkmcheck.gcode.tools import parse_tool_table

    tools = parse_tool_table("T1 P1 D2\n")
    with pytest.raises(GcodeError, match="control mode"):
        interpret(b"G21 F100 T1 M6\nG0 X-10\nG41 D1\nG61\nG1 X0\nM2\n", ISO, tools)
