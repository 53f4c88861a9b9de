"""G5.2/G5.3 NURBS blocks: read as LinuxCNC's ``convert_nurbs`` reads them, against rs274.

rs274 prints a NURBS as one ``NURBS_FEED(count, ...)`` on the G5.3 line, the number of
control points and no point: the differential tests compare, per block, that count and
line, the other motions' kinds and lines, and through ``(DEBUG,#5420 #5421 #5422)`` where
each block ended. pkmcheck makes ``count − order + 1`` rational cubic pieces of a block;
their curve is held to LinuxCNC's own evaluation of it (the points its preview
interpreter, the ``gcode`` module, feeds through: :mod:`tests.support.preview`), to the
NURBS definition (Cox-de Boor on LinuxCNC's knot vector) and to closed forms (a weighted
quadratic that is a circle). Programs rs274 rejects must be rejected on the same line.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pkmcheck.curves import curves_from_motions
from pkmcheck.errors import GcodeError
from pkmcheck.gcode import interpret
from pkmcheck.kinematics.machine import load_machine
from pkmcheck.nurbs import knot_vector, nurbs_pieces, nurbs_points
from tests.support.preview import preview_feeds, require_preview
from tests.support.rs274 import (
    check_against_rs274,
    feature_machine,
    feature_tools,
    require_rs274,
    run_rs274,
)

ISO = load_machine("isotropic")
DEBUG = "(DEBUG,#5420 #5421 #5422)\n"


def test_knot_vector_is_linuxcncs() -> None:
    # knot_vector_creator: k zeros, 1 .. n - k + 1, then n - k + 2 k times
    assert knot_vector(5, 3).tolist() == [0, 0, 0, 1, 2, 3, 3, 3]
    assert knot_vector(4, 4).tolist() == [0, 0, 0, 0, 1, 1, 1, 1]
    assert knot_vector(6, 4).tolist() == [0, 0, 0, 0, 1, 2, 3, 3, 3, 3]


def test_a_weighted_quadratic_is_a_circle() -> None:
    """Points (R, 0), (R, R), (0, R), weights 1, √2/2, 1 (order 3): the quarter circle of
    radius R around the origin, at every parameter of its one piece."""
    r = 20.0
    m = interpret(f"G21 F300\nG0 X{r} Y0\nG5.2 X{r} Y{r} P0.7071067811865476\n"
                  f"X0 Y{r} P1\nG5.3\nM2\n", ISO).motions
    assert m.kind.tolist() == [0, 3]
    assert m.weights is not None and np.all(np.isnan(m.weights[0]))
    s = np.linspace(0.0, 1.0, 1001)
    pts = curves_from_motions(m).points(np.ones(s.size, dtype=np.int64), s)
    np.testing.assert_allclose(np.hypot(pts[:, 0], pts[:, 1]), r, atol=1e-12)
    np.testing.assert_array_equal(m.end[1], [0.0, r, 0.0])
    # its length is the quarter circle's
    from pkmcheck.curves import path_lengths

    assert path_lengths(m)[1] == pytest.approx(np.pi * r / 2.0, abs=1e-9)


def test_pieces_are_the_nurbs_curve() -> None:
    """Order 4, six points with unequal weights: three pieces whose points are the
    NURBS's at knot parameters j + s, their lines those of their last control points."""
    text = ("G21 G90 F500\nG0 X1 Y1\nG5.2 X5 Y1 P2 L4\nX6 Y4 P0.5\nX3 Y7 P1\nX0 Y5 P3\n"
            "X1 Y2 P1\nG5.3\nG1 X0 Y0\nM2\n")
    m = interpret(text, ISO).motions
    assert m.kind.tolist() == [0, 3, 3, 3, 1]
    assert m.line.tolist() == [2, 5, 6, 7, 9]
    np.testing.assert_array_equal(m.start[2], m.end[1])
    np.testing.assert_array_equal(m.end[3], [1.0, 2.0, 0.0])
    pts = np.array([[1, 1], [5, 1], [6, 4], [3, 7], [0, 5], [1, 2]], dtype=np.float64)
    w = np.array([1, 2, 0.5, 1, 3, 1], dtype=np.float64)
    curves = curves_from_motions(m)
    s = np.linspace(0.0, 1.0, 257)
    for j in range(3):
        mine = curves.points(np.full(s.size, j + 1, dtype=np.int64), s)[:, :2]
        np.testing.assert_allclose(mine, nurbs_points(pts, w, 4, j + s), atol=1e-12)
    # equal weights: polynomial pieces, no weights stored at all
    plain = interpret(text.replace("P2", "P1").replace("P0.5", "P1").replace("P3", "P1"),
                      ISO).motions
    assert plain.weights is None and plain.control is not None


@settings(max_examples=60, deadline=None)
@given(order=st.sampled_from([3, 4]), extra=st.integers(0, 6), seed=st.integers(0, 2**32 - 1))
def test_pieces_property(order: int, extra: int, seed: int) -> None:
    """Any NURBS of order 3 or 4: its pieces are its curve (at knot parameters j + s),
    join end to start, begin and end at the first and last control points, and stay in
    the convex hull of the control points they depend on (positive weights)."""
    rng = np.random.default_rng(seed)
    count = order + extra
    pts = rng.uniform(-100.0, 100.0, (count, 2))
    w = 10 ** rng.uniform(-1.0, 1.0, count)
    pieces = nurbs_pieces(pts, w, order)
    assert pieces.points.shape == (count - order + 1, 4, 2)
    assert np.all(pieces.weights > 0)
    np.testing.assert_array_equal(pieces.points[0, 0], pts[0])
    np.testing.assert_array_equal(pieces.points[-1, 3], pts[-1])
    np.testing.assert_array_equal(pieces.points[1:, 0], pieces.points[:-1, 3])
    s = np.linspace(0.0, 1.0, 33)
    bern = np.stack([(1 - s) ** 3, 3 * s * (1 - s) ** 2, 3 * s**2 * (1 - s), s**3], axis=1)
    for j in range(pieces.last.size):
        wb = bern * pieces.weights[j]
        mine = (wb @ pieces.points[j]) / wb.sum(axis=1)[:, None]
        np.testing.assert_allclose(mine, nurbs_points(pts, w, order, j + s), atol=1e-9)
        # inside the bounding box of the control points it depends on
        near = pts[pieces.last[j] - order + 1 : pieces.last[j] + 1]
        assert np.all(mine >= near.min(axis=0) - 1e-9)
        assert np.all(mine <= near.max(axis=0) + 1e-9)


def test_an_unknown_code_inside_a_block_is_refused_and_the_block_goes_on() -> None:
    """A line of one unknown code changes nothing LinuxCNC's block holds: the block reads
    on and makes its curve, the line is refused with its position."""
    text = "G21 F100\nG5.2 X1 Y1 P1\nG13\nX2 Y0 P1\nG5.3\nM2\n"
    got = interpret(text, ISO, partial=True)
    assert [(d.line, d.column) for d in got.refused] == [(3, 1)]
    whole = interpret(text.replace("G13\n", "\n"), ISO)
    np.testing.assert_array_equal(got.motions.end, whole.motions.end)
    assert got.motions.kind.tolist() == [3]


def test_incremental_points_are_relative_to_the_block_start() -> None:
    # LinuxCNC's current point stays at the block's start until G5.3
    m = interpret("G21 G91 F100\nG0 X1 Y1\nG5.2 X1 Y1 P1 Z3\nX2 Y0 P1\nG5.3\nG1 X1\nM2\n",
                  ISO)
    assert m.motions.end[1].tolist() == [3.0, 1.0, 0.0]
    assert m.motions.end[2].tolist() == [4.0, 1.0, 0.0]
    assert any("Z word in a G5.2 block ignored" in n.message for n in m.notices)


#: (program, per NURBS block: control points, order)
NURBS_PROGRAMS: list[tuple[str, list[tuple[int, int]]]] = [
    ("G21 G17 G90 F600\nG0 X1 Y1\nG5.2 X5 Y1 P1 L4\nX5 Y5 P2\nX1 Y5 P1\nX3 Y8 P1\nG5.3\n"
     + DEBUG + "G1 X0 Y0\nM2\n", [(5, 4)]),
    # a G5 and a G1 before, two blocks, order 3 by default and L3 ignored, P on the
    # first line without X Y (the start's weight), a feed change inside
    ("G21 F300\nG1 X2 Y2\nG5 I1 J0 P0 Q1 X6 Y6\nG5.2 P2\nX8 Y4 P1\nX9 Y9 P.5 F200\n"
     "X12 Y7 P1\nG5.3\n" + DEBUG + "G5.2 X14 Y0 P3 L3\nX16 Y3 P1\nG5.3\n" + DEBUG + "M2\n",
     [(4, 3), (3, 3)]),
    # inch, incremental, a work offset and a rotation; G5.3 and a new block on one line
    # (G5.3 runs first, then the line's X Y start a block of order 3 again)
    ("G20 G91 F20\nG10 L2 P1 X3 Y-2 R15\nG0 X.5 Y.5\nG5.2 X1 Y0 P1 L4\nX1 Y1 P4\nX0 Y1 P1\n"
     "X.5 Y2 P1 G5.3\n" + DEBUG + "X1 Y1 P1\nX2 Y0 P2\nG5.3\n" + DEBUG + "G1 X1\nM2\n",
     [(4, 4), (4, 3)]),
    # a block left by G1 makes no motion; the next G5.2 starts again from the new point
    ("G21 F100\nG5.2 X1 Y1 P1\nX2 Y0 P1\nG1 X1\nG5.2 X5 Y5 P1\nX6 Y6 P1\nG5.3\n" + DEBUG
     + "M2\n", [(3, 3)]),
]


def _debug_ends(messages: list[tuple[int, str]]) -> np.ndarray:
    return np.array([[float(v) for v in text.split()] for _line, text in messages])


@pytest.mark.parametrize("case", range(len(NURBS_PROGRAMS)))
def test_nurbs_match_rs274(case: int) -> None:
    require_rs274()
    program, blocks = NURBS_PROGRAMS[case]
    data = program.encode()
    ref = run_rs274(data, feature_machine(), feature_tools())
    assert ref.error_line is None, ref.error_message
    mine = interpret(data, feature_machine(), feature_tools()).motions
    # rs274: one NURBS_FEED per block, its count of control points, on the G5.3 line
    lines = program.split("\n")
    g53 = [k + 1 for k, text in enumerate(lines) if "G5.3" in text]
    nurbs = [(t, ln) for k, t, ln in zip(ref.kind, ref.turns, ref.line, strict=True)
             if k == 3 and ln in g53]
    assert [t for t, _ in nurbs] == [count for count, _ in blocks]
    assert [ln for _, ln in nurbs] == g53[: len(blocks)]
    # pkmcheck: count - order + 1 pieces per block, every other motion as rs274's
    expanded: list[int] = []
    last: list[int] = []
    b = 0
    for k, ln in zip(ref.kind, ref.line, strict=True):
        if k == 3 and ln in g53:
            count, order = blocks[b]
            b += 1
            expanded += [3] * (count - order + 1)
            last.append(len(expanded) - 1)
        else:
            expanded.append(k)
    assert mine.kind.tolist() == expanded
    # the feed in force at G5.3 (a feed written inside the block included)
    feeds = [f for k, f, ln in zip(ref.kind, ref.feed, ref.line, strict=True)
             if k == 3 and ln in g53]
    np.testing.assert_allclose(mine.feed[last], feeds, rtol=1e-9)
    # where each block ended, in program coordinates and units
    ends = _debug_ends(ref.messages)
    assert ends.shape == (len(blocks), 3)
    unit = 25.4 if "G20" in program else 1.0
    d = mine.end[last] - mine.work_offset[last]
    th = np.radians(15.0 if "R15" in program else 0.0)
    back = np.stack([np.cos(th) * d[:, 0] + np.sin(th) * d[:, 1],
                     -np.sin(th) * d[:, 0] + np.cos(th) * d[:, 1], d[:, 2]], axis=1) / unit
    np.testing.assert_allclose(back, ends, atol=2e-6)


#: (program, block): G5.2 blocks of orders 3 and 4 with unequal weights, the G5.3 line
PREVIEW_PROGRAMS = [
    "G21 G90 F600\nG0 X1 Y1\nG5.2 X5 Y1 P1 L4\nX5 Y5 P2\nX1 Y5 P1\nX3 Y8 P1\nG5.3\nM2\n",
    "G21 G90 F300\nG1 X2 Y2\nG5.2 P2\nX8 Y4 P1\nX9 Y9 P.5\nX12 Y7 P4\nX13 Y1 P1\n"
    "X15 Y5 P.2\nG5.3\nM2\n",
]


@pytest.mark.parametrize("program", PREVIEW_PROGRAMS, ids=["order4", "order3"])
def test_nurbs_points_are_linuxcncs(program: str) -> None:
    """LinuxCNC's own evaluation of the curve (its preview interpreter's straight feeds
    through points at knot parameters u = i·u_max/div, accumulated as it accumulates
    them, on the G5.3 line) lies on pkmcheck's pieces at those parameters, to 1e-9 mm: the
    knot vector, the order, the weights and the decomposition are LinuxCNC's."""
    require_preview()
    moves = preview_feeds(program)
    mine = interpret(program, ISO).motions
    pieces = np.flatnonzero(mine.kind == 3)
    lines = program.split("\n")
    # the start point and one per X Y
    count = 1 + sum(1 for text in lines if text.startswith(("G5.2 X", "X")))
    order = 4 if "L4" in program else 3
    g53 = lines.index("G5.3") + 1
    feeds = np.array([(x, y) for kind, line, x, y, _z in moves if kind == "feed" and
                      line == g53])
    umax = count - order + 1
    div = count * 15
    u, us = 0.0, []
    while u + umax / div < umax:  # NURBS_FEED's loop, in the same doubles
        us.append(u + umax / div)
        u = u + umax / div
    assert feeds.shape == (len(us) + 1, 2)
    ua = np.array(us)
    j = np.minimum(np.floor(ua).astype(np.int64), umax - 1)
    pts = curves_from_motions(mine).points(pieces[j], ua - j)[:, :2]
    np.testing.assert_allclose(pts, feeds[:-1], atol=1e-9)
    np.testing.assert_allclose(mine.end[pieces[-1], :2], feeds[-1], atol=1e-12)


NURBS_ERRORS = [
    b"G21 F100\nG5.3\nM2\n",  # G5.3 without G5.2
    b"G21 F100\nG5.2 X1 Y1 P1\nX2 Y0 P1\nG1 X3\nG5.3\nM2\n",  # left by G1
    b"G21 F100\nG5.2 X1 Y1 P1\nX2 Y0 P1\nG5.3\nX4 Y4\nM2\n",  # no motion mode after
    b"G21 F100\nG5.2 X1 Y1 P1\nX2 Y0\nG5.3\nM2\n",  # no weight
    b"G21 F100\nG5.2 X1 Y1 P1 L5\nX2 Y0 P1\nX2 Y0 P1\nG5.3\nM2\n",  # fewer points than L
    b"G21 F100\nG5.2 X1 Y1 P1\nX2 Y0 P1\nG5.3 G1\nM2\n",  # another motion with G5.3
    b"G21\nG5.2 X1 Y1 P1\nX2 Y0 P1\nG5.3\nM2\n",  # no feed
    b"G21 F100\nG5.2 X1 Y1 P1\nX2 Y0 P1 I1\nG5.3\nM2\n",  # I
    b"G21 F100\nG5.2 X1 Y1 P1\nX3 P1\nG5.3\nM2\n",  # X without Y
    b"G21 F100\nG5.2 X1 Y1 P1\nZ3 P1\nG5.3\nM2\n",  # P without X Y after the first
    b"G21 F100\nG5.2 X1 Y1 P1 L4.7\nX2 Y0 P1\nX3 Y3 P1\nG5.3\nM2\n",  # L not whole
]


@pytest.mark.parametrize("program", NURBS_ERRORS, ids=range(len(NURBS_ERRORS)))
def test_nurbs_errors_on_rs274_line(program: bytes) -> None:
    require_rs274()
    assert check_against_rs274(program, feature_machine(), feature_tools(), "e.ngc") == \
        "rejected"


def _first(src: str) -> tuple[int, int, str]:
    with pytest.raises(GcodeError) as exc:
        interpret(src, ISO)
    d = exc.value.diagnostics[0]
    return d.line, d.column, d.message


def test_nurbs_error_messages_and_columns() -> None:
    assert _first("G21 F100\nG5.3\n") == (2, 1, "Cannot use G5.3 without G5.2 first")
    assert _first("G21 F100\nG5.2 X1 Y1 P1\nX2 Y0\nG5.3\n") == (
        3, 1, "Must specify positive weight P for every Control Point")
    assert _first("G21 F100\nG5.2 X1 Y1 P1\nX3 P1\n") == (
        3, 1, "You must specify both X and Y coordinates for Control Points")
    line, col, msg = _first("G21 F100\nG5.2 X1 Y1 P1\nX2 Y0 P1 L5\nX2 Y3 P1\nX4 Y4 P1\n"
                            "G5.3\n")
    assert (line, col) == (6, 1) and "order 3 and 4" in msg
    # pkmcheck's refusals where LinuxCNC's controller would not run the curve
    assert _first("G21 G18 F100\nG5.2 X1 Y1 P1\n")[2] == \
        "G5.2: NURBS must be in the XY plane (G17)"
    assert "inverse time" in _first("G21 G93 F1\nG5.2 X1 Y1 P1\n")[2]
    assert _first("G21 F100\nG41.1 D1\nG1 X5\nG5.2 X1 Y1 P1\n")[2] == \
        "G5.2: cannot convert a NURBS with cutter radius compensation"
    # a first point's X Y without P: weight -1 in LinuxCNC, refused at G5.3
    line, col, msg = _first("G21 F100\nG5.2 X1 Y1\nX2 Y0 P1\nG5.3\n")
    assert (line, col) == (4, 1) and "line 2 has weight -1" in msg
    line, col, msg = _first("G21 F100\nG5.2 X1 Y1 P1\nG92 X10\nX2 Y0 P1\nG5.3\n")
    assert line == 5 and "coordinate system or units changed" in msg


def test_refused_nurbs_line_keeps_the_motions_before() -> None:
    """A refused line of a NURBS block stops the run there (its block's points are lost
    with it): the motions before it are kept, the refusal reported with line and column."""
    got = interpret(b"G21 F100\nG1 X5 Y5\nG5.2 X6 Y6 P1\nX7 Y5\nG5.3\nG1 X0\nM2\n", ISO,
                    partial=True)
    assert [(d.line, d.column) for d in got.refused] == [(4, 1), (5, 1)][:len(got.refused)]
    assert got.refused[0].message == "Must specify positive weight P for every Control Point"
    assert got.motions.kind.tolist() == [1]
