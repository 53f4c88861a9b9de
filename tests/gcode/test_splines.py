"""G5 and G5.1 splines: read as LinuxCNC's ``convert_spline`` reads them, against ``rs274``.

rs274 prints a spline as ``NURBS_FEED(order, ...)`` without its points, so the programs
here print where each spline ended with ``(DEBUG,#5420 #5421 #5422)``: the differential
tests compare kinds, lines, feeds, the order (4 for G5, 3 for G5.1) and those end points;
the control points are held to LinuxCNC's rule (start + IJ, end + PQ, the previous G5's
−PQ when I and J are left out) and G5.1's raised cubic to the quadratic it stands for.
Programs rs274 rejects must be rejected on the same line.
"""

from __future__ import annotations

import numpy as np
import pytest

from pkmcheck.errors import GcodeError
from pkmcheck.gcode import MotionKind, interpret
from pkmcheck.kinematics.machine import load_machine
from pkmcheck.validate import validate_program
from tests.support.rs274 import (
    check_against_rs274,
    feature_machine,
    feature_tools,
    require_rs274,
    run_rs274,
)

ISO = load_machine("isotropic")
DEBUG = "(DEBUG,#5420 #5421 #5422)\n"

#: (program, the spline orders rs274 prints): every spline followed by a DEBUG of its end
SPLINE_PROGRAMS: list[tuple[str, list[int]]] = [
    ("G21 G17 G90 F600\nG0 X1 Y2\nG5 I0 J3 P0 Q-3 X10 Y10\n" + DEBUG
     + "G5 P0 Q-3 X20 Y20\n" + DEBUG + "G5.1 I1 J1 X30 Y0\n" + DEBUG + "M2\n", [4, 4, 3]),
    # incremental ends, inch units, a work offset, a G1 between two G5 without I J
    ("G20 G17 G91 F20\nG10 L2 P1 X3 Y-2\nG5 I.5 J.5 P-.25 Q.75 X2 Y1\n" + DEBUG
     + "G1 X1\nG5 P.5 Q.5 X1 Y-1\n" + DEBUG + "G90 G5.1 I-1 J0 X0 Y0\n" + DEBUG + "M2\n",
     [4, 4, 3]),
    # a rotated coordinate system: the curve turns with it
    ("G21 G17 F300\nG10 L2 P1 X5 Y5 R30\nG0 X0 Y0\nG5 I2 J0 P0 Q2 X4 Y4\n" + DEBUG
     + "G5.1 I-1 J3 X0 Y8\n" + DEBUG + "G1 X0 Y0\nM2\n", [4, 3]),
    # a spline that ends where it starts, and one in G20 after G21 (I J P Q in inches)
    ("G21 F100\nG0 X2 Y2\nG5 I0 J0 P0 Q0 X2 Y2\n" + DEBUG + "G20\nG5 I.1 J.2 P.1 Q.1 X.5"
     " Y.5\n" + DEBUG + "M2\n", [4, 4]),
]


def _debug_ends(messages: list[tuple[int, str]]) -> np.ndarray:
    return np.array([[float(v) for v in text.split()] for _line, text in messages])


@pytest.mark.parametrize("program", [p for p, _ in SPLINE_PROGRAMS], ids=range(4))
def test_splines_match_rs274(program: str) -> None:
    require_rs274()
    data = program.encode()
    assert check_against_rs274(data, feature_machine(), feature_tools(), "g5.ngc") == \
        "accepted"
    ref = run_rs274(data, feature_machine(), feature_tools())
    orders = dict(SPLINE_PROGRAMS)[program]
    r = ref.arrays()
    assert [t for k, t in zip(ref.kind, ref.turns, strict=True) if k == 3] == orders
    mine = interpret(data, feature_machine(), feature_tools()).motions
    np.testing.assert_array_equal(mine.kind, r["kind"])
    # rs274's DEBUG prints #5420-#5422 in program units and coordinates
    ends_ref = _debug_ends(ref.messages)
    assert ends_ref.shape == (len(orders), 3)
    k = np.flatnonzero(mine.kind == MotionKind.SPLINE)
    # every spline's machine end, back in program coordinates and units
    units = np.array([1.0 / u for u in r["unit_mm"][k]])[:, None]
    rot_free = "R30" not in program
    if rot_free:
        prog_end = (mine.end[k] - mine.work_offset[k]) * units
        np.testing.assert_allclose(prog_end, ends_ref, atol=2e-6)
    else:
        th = np.radians(30.0)
        d = mine.end[k, :2] - mine.work_offset[k, :2]
        back = np.stack([np.cos(th) * d[:, 0] + np.sin(th) * d[:, 1],
                         -np.sin(th) * d[:, 0] + np.cos(th) * d[:, 1]], axis=1)
        np.testing.assert_allclose(back, ends_ref[:, :2], atol=2e-6)


SPLINE_ERRORS = [
    b"G21 F100\nG5 I1 J2 P-1 Q1 X3 Y4 Z7\nM2\n",  # Z
    b"G21 G18 F100\nG5 I1 J2 P-1 Q1 X3 Z4\nM2\n",  # not XY
    b"G21\nG5 I1 J2 P-1 Q1 X3 Y4\nM2\n",  # no feed
    b"G21 F100\nG5 I1 P-1 Q1 X3 Y4\nM2\n",  # I without J
    b"G21 F100\nG5 I1 J1 X3 Y4\nM2\n",  # no P Q
    b"G21 F100\nG5.1 I1 X3 Y4\nM2\n",  # G5.1 without J
    b"G21 F100\nG5.1 I1 J1 P1 X3 Y4\nM2\n",  # P with G5.1
    b"G21 F100\nG5 I1 J0 P1 Q1\nM2\n",  # no axis
    b"G21 F100\nG5 I1 J0 P1 Q1 X3 Y3\nX4 Y2\nM2\n",  # G5 sets no motion mode
    b"G21 F100\nG41.1 D1\nG1 X5 Y0\nG5 I1 J0 P1 Q1 X8 Y3\nM2\n",  # compensation
    b"G21 F100\nG5 I1 J0 K1 P1 Q1 X3 Y3\nM2\n",  # K
]


@pytest.mark.parametrize("program", SPLINE_ERRORS, ids=lambda p: p.decode().split("\n")[1])
def test_spline_errors_on_rs274_line(program: bytes) -> None:
    require_rs274()
    assert check_against_rs274(program, feature_machine(), feature_tools(), "e.ngc") == \
        "rejected"


def test_spline_error_messages() -> None:
    def first(src: str) -> str:
        with pytest.raises(GcodeError) as exc:
            interpret(src, ISO)
        return exc.value.diagnostics[0].message

    assert first("G21 F100\nG5 I1 J2 P-1 Q1 X3 Y4 Z7\n") == \
        "G5: splines may not have motion in Z"
    assert first("G21 G18 F100\nG5 I1 J2 P-1 Q1 X3 Z4\n") == \
        "G5: splines must be in the XY plane (G17)"
    assert first("G21 F100\nG5 I1 J1 X3 Y4\n") == "must specify both P and Q with G5"
    assert first("G21 F100\nG5.1 I1 X3 Y4\n") == "must specify both I and J with G5.1"
    # LinuxCNC gives a spline in G93 no rate of its own: refused, not guessed
    assert "inverse time" in first("G21 G93\nG5 I1 J0 P1 Q1 X3 Y3 F2\n")


def test_control_points_follow_linuxcnc() -> None:
    m = interpret("G21 F600\nG0 X1 Y2 Z3\nG5 I0 J3 P0 Q-3 X10 Y10\nG5 P-1 Q2 X20 Y20\n"
                  "G5.1 I1 J-4 X30 Y0\nM2\n", ISO).motions
    assert m.kind.tolist() == [0, 3, 3, 3]
    assert m.control is not None
    np.testing.assert_array_equal(m.start[1], [1, 2, 3])
    np.testing.assert_array_equal(m.center[1], [1, 5, 3])  # start + (I, J)
    np.testing.assert_array_equal(m.control[1], [10, 7, 3])  # end + (P, Q)
    np.testing.assert_array_equal(m.end[1], [10, 10, 3])  # Z not moved
    # without I J: start − the previous G5's (P, Q), so the curves join tangentially
    np.testing.assert_array_equal(m.center[2], [10, 13, 3])
    np.testing.assert_array_equal(m.control[2], [19, 22, 3])
    t_in = m.end[1] - m.control[1]
    t_out = m.center[2] - m.start[2]
    np.testing.assert_array_equal(t_in, t_out)
    # G5.1: the quadratic (S, S + IJ, E) as a cubic, the same point at every parameter
    s, q, e = m.start[3], m.start[3] + [1, -4, 0], m.end[3]
    u = np.linspace(0.0, 1.0, 101)[:, None]
    quad = (1 - u) ** 2 * s + 2 * u * (1 - u) * q + u**2 * e
    c0, c1, c2, c3 = m.start[3], m.center[3], m.control[3], m.end[3]
    cubic = (1 - u) ** 3 * c0 + 3 * u * (1 - u) ** 2 * c1 + 3 * u**2 * (1 - u) * c2 + u**3 * c3
    np.testing.assert_allclose(cubic, quad, atol=1e-12)
    assert np.all(np.isnan(m.control[0]))  # not a spline


def test_spline_length_and_feed() -> None:
    from pkmcheck.curves import path_lengths

    # a straight "spline" (control points on the segment, evenly): length is exact
    m = interpret("G21 F250\nG5 I1 J0 P-1 Q0 X3 Y0\nG5.1 I0 J2 X0 Y4\nM2\n", ISO).motions
    length = path_lengths(m)
    assert length[0] == pytest.approx(3.0, abs=1e-12)
    # the parabola from (3,0) via (3,2) to (0,4): its closed-form arc length
    dense = np.linspace(0.0, 1.0, 200_001)[:, None]
    pts = (1 - dense) ** 2 * [3, 0] + 2 * dense * (1 - dense) * [3, 2] + dense**2 * [0, 4]
    assert length[1] == pytest.approx(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum(),
                                      abs=1e-6)
    np.testing.assert_array_equal(m.feed, [250.0, 250.0])


def test_validation_checks_splines() -> None:
    """A spline well inside the isotropic machine's zone is valid; one that leaves the
    table is reported at its line (the certification itself: tests/validate)."""
    ok = validate_program(interpret("G21 F600\nG1 X1\nG5 I0 J3 P0 Q-3 X10 Y10\nM2\n", ISO),
                          ISO)
    assert ok.ok and ok.program.motions == 2
    far = validate_program(interpret("G21 F600\nG1 X1\nG5 I0 J3000 P0 Q-3 X10 Y10\nM2\n",
                                     ISO), ISO)
    assert not far.ok
    assert {v.line for v in far.violations if v.severity == "error"} == {3}
