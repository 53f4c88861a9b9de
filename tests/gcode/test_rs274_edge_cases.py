"""Edge cases of LinuxCNC's semantics, each a small program, against rs274.

Each case is a small program aimed at an edge of LinuxCNC's semantics: modal-group
interactions, canned cycles (G91 with L, G98/G99 with R below the start, pecks that do
not divide the depth, G87/G88), arcs at the radius tolerances in mm and inch, units and
offsets switching, G52/G92 family, G10, G28/G30, tool length offsets, and the lexical
corners (signs, comments, '%', block delete). Every case goes through the shared
comparison of :mod:`tests.support.rs274` (same motions as rs274, or the first
error on rs274's line). The same CI rule applies: without rs274, fail in CI, skip locally.
"""

from __future__ import annotations

import pytest

from pkmcheck.errors import GcodeError
from pkmcheck.gcode import interpret
from pkmcheck.gcode.program import run
from tests.support import rs274
from tests.support.rs274 import (
    check_against_rs274,
    feature_machine,
    feature_tools,
    require_rs274,
)

#: (id, program, expected outcome: "accepted" or "rejected")
CASES: list[tuple[str, str, str]] = [
    # --- modal groups -------------------------------------------------------------------
    ("g80-with-g0-g1", "G21 F100\nG0 G80 X1 Y1\nG1 G80 X2\nG80 G1 X3\nM2\n", "accepted"),
    ("motion-word-alone", "G21 F100\nG0 X1\nG1\nG0\nM2\n", "accepted"),
    ("g2-alone", "G21 F100\nG1 X1\nG2\nM2\n", "rejected"),
    ("cycle-word-alone", "G21 F100\nG81 X1 Y1 Z-1 R1\nG81\nM2\n", "rejected"),
    ("g0-after-cycle-alone", "G21 F100\nG81 X1 Y1 Z-1 R1\nG0\nM2\n", "accepted"),
    ("r-alone-in-cycle", "G21 F100\nG81 X1 Y1 Z-1 R1\nR3\nM2\n", "rejected"),
    ("g0-with-g28", "G21 F100\nG0 G28\nM2\n", "rejected"),
    ("g80-with-g28", "G21 F100\nG0 X1\nG80 G28\nM2\n", "accepted"),
    ("g80-with-g92", "G21 F100\nG0 X1\nG80 G92 X0\nG0 X1\nM2\n", "accepted"),
    ("g80-with-g43.1-axes", "G21 F100\nG0 X1\nG80 G43.1 Z1\nM2\n", "rejected"),
    ("g1-with-g43.1", "G21 F100\nG1 G43.1 Z1\nG1 X1\nM2\n", "accepted"),
    ("g43.1-then-motion-word", "G21 F100 G0 X0\nG43.1 Z1 G0 X1\nG49 G0 X2\nM2\n", "accepted"),
    ("g53-alone", "G21 F100\nG0 X1\nG53\nM2\n", "rejected"),
    ("g0-with-g92.3", "G21 F100\nG0 X1\nG0 G92.3\nM2\n", "accepted"),
    ("g10-with-g0", "G21 F100\nG0 X1\nG10 L2 P2 X5 G0\nM2\n", "rejected"),
    ("g4-with-g0", "G21 F100\nG0 X1\nG4 P1 G0 X2\nM2\n", "accepted"),
    ("ijk-alone-in-arc-mode", "G21 F100\nG0 X0 Y0 Z0\nG2 X0 Y0 I5\nI5\nJ5\nI-5 J0\nM2\n",
     "accepted"),
    ("g96-g97", "G21 F100 M3 S100\nG96 S100 D2000\nG1 X10\nG97 S1000\nG1 X0\nM2\n",
     "accepted"),
    # --- canned cycles ------------------------------------------------------------------
    ("g91-g99-l3", "G21 F100 G0 Z5\nG91 G99 G81 X2 Y1 Z-3 R-1 L3\nG90 G80\nM2\n", "accepted"),
    ("g91-g98-l2-modal", "G21 F100 G0 Z5\nG91 G98 G81 X2 Y1 Z-3 R2 L2\nX1 L2\nG90 G80\nM2\n",
     "accepted"),
    ("r-above-start", "G21 F100 G0 Z-2\nG98 G81 X1 Z-5 R2\nG99 G81 X2 Z-5 R2\nM2\n",
     "accepted"),
    ("g98-g99-switch", "G21 F100 G0 Z10\nG98 G81 X1 Z-5 R2\nX2\nG99 X3\nM2\n", "accepted"),
    ("g99-g98-switch", "G21 F100 G0 Z10\nG99 G81 X1 Z-1 R2\nG98 X2\nG91 G98 X1 L2\nM2\n",
     "accepted"),
    ("pecks-uneven-mm", "G21 F100 G0 Z10\nG83 X1 Z-3 R0 Q0.7\nG73 X2 Z-3 R0 Q0.7\n"
     "G83 X3 Z-3 R0.3 Q5\nG83 X4 Z-0.6 R0.3 Q0.3\nG73 X5 Z-0.9 R0.3 Q0.3\nM2\n", "accepted"),
    # peck counts depend on LinuxCNC's arithmetic in inches (0.3 - 0.3 - 0.3 > -0.6?)
    ("pecks-uneven-inch", "G20 F10 G0 Z1\nG83 X1 Z-0.6 R0.3 Q0.3\nG73 X2 Z-0.9 R0.3 Q0.3\n"
     "G83 X3 Z-0.7 R0.1 Q0.1\nG83 X4 Z-0.3 R0.3 Q0.2\nM2\n", "accepted"),
    # the remembered R and Z are numbers, not lengths: G20 reuses R2 as 2 inches
    ("cycle-units-switch", "G21 F100 G0 Z10\nG81 X1 Z-1 R2\nG20 X0.5\nM2\n", "accepted"),
    ("peck-units-switch", "G21 F100 G0 Z10\nG83 X1 Z-1 R2 Q0.5\nG20 X0.5\nM2\n", "accepted"),
    ("g82-g89-dwell", "G21 F100 G0 Z10\nG82 X1 Z-1 R1 P0.5\nX2\nG89 X3 Z-1 R1 P2\nX4\nM2\n",
     "accepted"),
    ("g82-without-r", "G21 F100 G0 Z10\nG82 X1 Z-1 R1 P0.5\nG82 X5 Z-1\nM2\n", "accepted"),
    ("g82-no-p", "G21 F100 G0 Z10\nG82 X1 Z-1 R1\nM2\n", "rejected"),
    ("g82-after-g81", "G21 F100 G0 Z10\nG81 X1 Z-1 R1\nG82 X2\nM2\n", "rejected"),
    ("g87-g88", "G21 F100 M3 G0 Z5\nG91 G87 X1 Y2 Z-7 R-4 I0.5 J0.25 K3 L2\nG90 G80\n"
     "G18 G87 X1 Y-3 Z2 R-1 I0.5 J-1 K0.2\nG19 G88 Y1 X-5 Z1 R-2 P1 L2\nG17 G80\n"
     "G98 G88 X1 Y1 Z-2 R1 P0.5\nG99 X2\nG80 G0 X0\nM2\n", "accepted"),
    ("g87-modal", "G21 F100 M3\nG87 X1 Y2 Z-2 R1 I0.5 J0.25 K-1\nX3\nM2\n", "accepted"),
    ("g87-no-j", "G21 F100 M3 G0 Z5\nG87 X1 Y2 Z-2 R1 I0.5 K1\nM2\n", "rejected"),
    ("g87-no-spindle", "G21 F100 G0 Z5\nG87 X1 Y2 Z-2 R1 I0.5 J1 K1\nM2\n", "rejected"),
    ("g88-no-p", "G21 F100 M4 G0 Z5\nG88 X1 Y2 Z-2 R1\nM2\n", "rejected"),
    # --- arcs ---------------------------------------------------------------------------
    ("r-near-180", "G21 F100 G0 X0 Y0 Z0\nG2 X10 Y0 R5\nG3 X0 Y0 R5\nG2 X10 Y0 R4.9995\n"
     "G2 X0 Y0 R-5.0001\nG3 X10 Y0 R-5\nG2 X0 Y0 R5.000001 Z-1\nM2\n", "accepted"),
    ("r-too-small-mm", "G21 F100 G0 X0 Y0 Z0\nG2 X10 Y0 R4.998\nM2\n", "rejected"),
    ("r-inch-tolerance", "G20 F10 G0 X0 Y0 Z0\nG2 X1 Y0 R0.49996\nM2\n", "accepted"),
    ("r-too-small-inch", "G20 F10 G0 X0 Y0 Z0\nG2 X1 Y0 R0.49996\nG2 X0 Y0 R0.4999\nM2\n",
     "rejected"),
    ("ijk-mismatch-inside-mm", "G21 F100 G0 X0 Y0 Z0\nG2 X20.0282 Y0 I10\nM2\n", "accepted"),
    ("ijk-mismatch-outside-mm", "G21 F100 G0 X0 Y0 Z0\nG2 X20.0284 Y0 I10\nM2\n",
     "rejected"),
    ("ijk-mismatch-inside-big", "G21 F100 G0 X0 Y0 Z0\nG2 X10002.82 Y0 I5000\nM2\n",
     "accepted"),
    ("ijk-mismatch-outside-big", "G21 F100 G0 X0 Y0 Z0\nG2 X10002.84 Y0 I5000\nM2\n",
     "rejected"),
    ("ijk-mismatch-small-relative", "G21 F100 G0 X0 Y0 Z0\nG2 X1 Y0 I0.5 J0.0001\n"
     "G2 X2.0005 Y0 I0.5\nM2\n", "accepted"),
    ("ijk-mismatch-inside-inch", "G20 F10 G0 X0 Y0 Z0\nG2 X2.0028 Y0 I1\nM2\n", "accepted"),
    ("ijk-mismatch-outside-inch", "G20 F10 G0 X0 Y0 Z0\nG2 X2.00285 Y0 I1\nM2\n",
     "rejected"),
    ("full-circles-ijk", "G21 F100 G0 X0 Y0 Z0\nG2 X0 Y0 I0.0013\nG2 X0 Y0 I5\n"
     "G3 X0 Y0 J-5 Z-3 P4\nG2 Z-6 I2\nM2\n", "accepted"),
    ("zero-radius-full", "G21 F100 G0 X0 Y0 Z0\nG2 X0 Y0 I0.001\nM2\n", "rejected"),
    ("zero-radius-half", "G21 F100 G0 X0 Y0 Z0\nG2 X0.002 Y0 I0.001\nM2\n", "rejected"),
    ("helix-p-g18-g19", "G21 F100 G0 X0 Y0 Z0\nG18 G2 X0 Z0 I5 Y-3 P3\nG3 X10 Z0 K0 I5 Y0 P2\n"
     "G19 G2 Y0 Z0 J5 X-3 P3\nG3 Y10 Z0 R5 X-6 P2\nG17 G0 X0 Y0\nG2 X10 Y0 R-7 P2 Z1\nM2\n",
     "accepted"),
    ("g90.1-g18-g19", "G21 F100 G0 X0 Y0 Z0\nG90.1 G18 G2 X10 Z0 I5 K0\n"
     "G19 G3 Y10 Z0 J5 K0 X3\nG17 G0 X0 Y0\nG2 X10 Y0 I5 J0\nG91.1 G2 X0 Y0 I-5\nM2\n",
     "accepted"),
    ("g90.1-missing-k", "G21 F100 G0 X0 Y0 Z0\nG90.1 G18 G2 X10 Z0 I5\nM2\n", "rejected"),
    ("g93-arcs", "G21 F100 G0 X0 Y0 Z0\nG93 G2 X10 Y0 I5 F2\nG3 X0 Y0 I-5 P3 Z-2 F0.5\n"
     "G1 X5 F10\nG0 X0\nG94 G2 X10 Y0 R5 F50\nM2\n", "accepted"),
    ("g93-arc-without-f", "G21 F100 G0 X0 Y0 Z0\nG93 G2 X10 Y0 I5 F2\nG2 X0 Y0 R5\nM2\n",
     "rejected"),
    ("r-full-circle", "G21 F100 G0 X0 Y0 Z0\nG2 X0 Y0 R5\nM2\n", "rejected"),
    ("r-helix-only", "G21 F100 G0 X0 Y0 Z0\nG2 Z-5 R5\nM2\n", "rejected"),
    ("p-not-integer", "G21 F100 G0 X0 Y0 Z0\nG2 X10 I5 P0.5\nM2\n", "rejected"),
    ("p-negative", "G21 F100 G0 X0 Y0 Z0\nG2 X10 I5 P-1\nM2\n", "rejected"),
    ("exponent", "G21 F100 G0 X0 Y0 Z0\nG2 X1E3 I500\nM2\n", "rejected"),
    # --- units and offsets --------------------------------------------------------------
    ("g92-units-g5x", "G21 F100 G0 X1 Y2 Z3\nG92 X0 Y0\nG20 G0 X1 Y1\nG92 X0\nG21 G1 X5\n"
     "G55 G0 X0 Y0\nG92.2\nG0 X1\nG92.3\nG56 G0 X1\nG92.1\nG0 X1\nM2\n", "accepted"),
    ("g52", "G20 F10 M3 G0 Z1\nG52 X1 Y0.5\nG0 X0 Y0\nG21 G0 X0\nG92.2\nG0 X0\nG92.3\n"
     "G0 X0\nG52 Z-1\nG0 Z0\nG91 G52 X2\nG90 G0 X0\nM2\n", "accepted"),
    ("g52-no-axes", "G21 F100\nG0 X0 Y0\nG52\nM2\n", "rejected"),
    ("g52-with-g0", "G21 F100\nG0 X0 Y0\nG0 G52 X1\nM2\n", "rejected"),
    ("g10-l2-l20", "G21 F100\nG10 L2 P0 X1 Y1\nG0 X0 Y0\nG10 L2 P5 X2 Z3\nG58 G0 X0 Y0 Z0\n"
     "G10 L20 P0 X10\nG0 X10\nG10 L20 P9 Y-1\nG59.3 G0 Y0\nG91 G10 L2 P1 X7\n"
     "G90 G54 G0 X0\nG91 G10 L20 P1 X1\nG90 G0 X1\nM2\n", "accepted"),
    ("g10-p10", "G21 F100\nG10 L2 P10 X1\nM2\n", "rejected"),
    ("g10-p-negative", "G21 F100\nG10 L2 P-1 X1\nM2\n", "rejected"),
    ("g53-g91", "G21 F100\nG91 G53 G0 X1\nM2\n", "rejected"),
    ("g28-g30-g91-g20", "G21 F100 G0 X5\nG91 G28 X1 Y0\nG91 G30 Z2\nG90 G20 G28 X1\n"
     "G30 Y0.5 Z0.1\nG91 G20 G28 Z0\nG21 G90 G0 X0\nG28.1\nG20 G91 G0 X1\nG30.1\nG28\nG30\n"
     "M2\n", "accepted"),
    # (X0 in the G20 block: rs274's standalone canon re-reads the active tool's X offset
    # unconverted on a units switch, an artifact of rs274 alone, see the review report)
    ("tool-lengths", "G21 F100 G0 X0 Y0 Z0\nT2 M6\nG43 H2 G0 Z5\nG1 Z0\nG43.1 Z-1 X0.5\n"
     "G0 Z1\nG49 G0 Z2\nG43 G1 Z3\nG20 G43 H1 G1 X0 Z1\nG49\nG21 G43.2 H3\nG43.2 H1\nG0 Z0\n"
     "M2\n", "accepted"),
    ("g43.2-h-and-axes", "G21 F100\nG0 X0 Y0 Z0\nG43.2 H1 G0 Z0\nM2\n", "rejected"),
    ("g43-unknown-tool", "G21 F100\nG43 H9\nM2\n", "rejected"),
    # --- lexical ------------------------------------------------------------------------
    ("spaces-signs-comments", "G21 F100\ng 1 x 1 0 y - 2 . 5\nG1 X.5 Y-.5 Z+1.\n"
     "G0 X2 ; G1 X9\nG0 X3 (a) (b) Y1\n(only) (comments)\n;G1 X1\nG0 X1\tY2\t(tab)\n"
     "G00000000001 X1\nG0.0 X2\nG01.0 X2\nG0 X12345678901234567890\n"
     "G0 X0.00000000000000000001\nM6 T1\nG43\nG0 X0 Z0\nM2\n", "accepted"),
    ("repeated-signs", "G21 F100\nG0 X--1\nG0 X+-1 Y-+2\nG0 X - - 1 Z---1\nG0 X--.5\nM2\n",
     "accepted"),
    ("comment-mid-word", "G21 F100\nG0 X1(c)0\nM2\n", "rejected"),
    ("nested-comment", "G21 F100\nG0 X1 (a (b) c)\nM2\n", "rejected"),
    ("two-dots", "G21 F100\nG0 X1.2.3\nM2\n", "rejected"),
    ("sign-only", "G21 F100\nG0 X-\nM2\n", "rejected"),
    ("dot-only", "G21 F100\nG0 X.\nM2\n", "rejected"),
    ("sign-then-comment", "G21 F100\nG0 X-(c)1\nM2\n", "rejected"),
    ("minus-after-number", "G21 F100\nG0 X1-2\nM2\n", "rejected"),
    ("percent-delimited", "%\nG21 F100\nG0 X1\n%\nG0 X5\n", "accepted"),
    ("percent-after-blank", "\n %\nG21 F100\nG0 X1\nM2\n%\n", "accepted"),
    # a vertical tab or a form feed ends a line (read_text strips C's isspace from its
    # end), and is a bad character anywhere else outside comments
    ("vertical-tab-inside", "G21 F100\nG0 X1\x0bY2\nM2\n", "rejected"),
    ("form-feed-inside", "G21 F100\nG0\x0cX1\nM2\n", "rejected"),
    ("vertical-tab-first", "G21 F100\n\x0bG0 X1\nM2\n", "rejected"),
    ("vertical-tab-in-expression", "G21 F100\n#1 = [1\x0b+ 2]\nG0 X#1\nM2\n", "rejected"),
    ("vertical-tab-before-comment", "G21 F100\nG0 X1\x0b(a)\nM2\n", "rejected"),
    ("trailing-vertical-tab-form-feed",
     "G21 F100\nG0 X1\x0b\nG0 X2\x0c \nG0 X3 (a)\x0b\n\x0c\n#1 = [1 + 2]\x0c\nG0 X#1\nM2\n",
     "accepted"),
    ("control-characters-in-comments", "G21 F100\nG0 X1 (a\x0bb\x0cc)\nM2\n", "accepted"),
    # LinuxCNC reads a line as a C string: a NUL byte ends it
    ("nul-ends-the-line", "G21 F100\nG0 X1\x00Y2\nG0 Z2\n\x00G0 X9\nM2\n", "accepted"),
    ("nul-in-a-comment", "G21 F100\nG0 X1 (a\x00b)\nM2\n", "rejected"),
    ("nul-in-an-expression", "G21 F100\n#1 = [1 +\x00 2]\nM2\n", "rejected"),
    ("trailing-form-feed-long-run",
     "G21 F100\n" + "".join(f"G1 X{i} Y1\x0c\n" for i in range(40)) + "M2\n", "accepted"),
    ("percent-with-text", "% comment\nG21 F100\nG0 X1\nM2\n", "rejected"),
    ("slash-first", "G21 F100\n / G0 X1\nG0 X2\nM2\n", "accepted"),
    ("slash-mid-line", "G21 F100\n/G0 X1\nG0 X2 /X3\nM2\n", "rejected"),
    ("after-m2-ignored", "G21 F100\nG0 X1\nM30\nG0 X9\n", "accepted"),
    ("m2-then-g1-same-block", "G21 F100\nG0 X1 M2 G1 X3\n", "rejected"),
    ("negative-f", "G21 F100\nG0 X1 F-1\nM2\n", "rejected"),
    ("negative-s", "G21 F100\nG0 X1 S-5\nM2\n", "rejected"),
    ("g1.5", "G21 F100\nG0 X1\nG1.5 X1\nM2\n", "rejected"),
    ("two-y", "G21 F100\nG0 X1 y2 Y3\nM2\n", "rejected"),
    ("two-f", "G21 F100\nG1 X1 F100 F200\nM2\n", "rejected"),
    ("m3-m5", "G21 F100\nM3 M5\nM2\n", "rejected"),
    # --- nesting: as deep as a line holds (the line length itself: test_line_length_*)
    ("unary-minus-240", "G21 F100\nG0 X[" + "-" * 240 + "1]\nM2\n", "accepted"),
    ("unary-minus-241", "G21 F100\nG0 X[" + "-" * 241 + "1]\nM2\n", "accepted"),
    ("indirection-240", "G21 F100\n#1=1\nG0 X" + "#" * 240 + "1\nM2\n", "accepted"),
    ("brackets-120", "G21 F100\nG0 X" + "[" * 120 + "1" + "]" * 120 + "\nM2\n", "accepted"),
]


@pytest.mark.parametrize(("program", "expected"), [(c[1], c[2]) for c in CASES],
                         ids=[c[0] for c in CASES])
def test_edge_case_matches_rs274(program: str, expected: str) -> None:
    require_rs274()
    outcome = check_against_rs274(program.encode(), feature_machine(), feature_tools(),
                                  "review.ngc")
    assert outcome == expected


#: A '%' line that is not the first non-blank line is a bad character for rs274 (the
#: harness cannot number a '%' line, so the line is checked here directly).
PERCENT_ERRORS = [
    ("G21 F100\n(c)\n%\nG0 X1\nM2\n", 3),
    ("G21 F100\nG0 X1\n%\nG0 X2\nM2\n", 3),
    # the first 41 lines are plain: the fast path runs them, and they are code all the same
    ("G1 X0 Y0 F100\n" + "".join(f"X{i} Y{i % 3}\n" for i in range(40)) + "%\nX1 Y1\nM2\n",
     42),
]


def test_percent_after_blank_lines_run_fast_opens_the_program() -> None:
    # 40 blank lines (plain: the fast path takes them) are not code: the '%' after them is
    # the program's first non-blank line, which opens it, as for rs274
    program = "\n" * 40 + "%\nG21 G1 F100 X1\nM2\n%\n"
    require_rs274()
    ref = rs274.run_rs274(program.encode(), feature_machine(), feature_tools())
    assert ref.error_line is None
    motions = interpret(program, feature_machine(), feature_tools(), name="edge.ngc").motions
    assert len(motions) == 1 and motions.line[0] == 42


@pytest.mark.parametrize(("program", "line"), PERCENT_ERRORS)
def test_percent_inside_program_is_an_error(program: str, line: int) -> None:
    require_rs274()
    ref = rs274.run_rs274(program.encode(), feature_machine(), feature_tools())
    assert ref.error_line is not None and "%" in ref.error_message
    with pytest.raises(GcodeError) as exc:
        interpret(program, feature_machine(), feature_tools(), name="edge.ngc")
    assert exc.value.diagnostics[0].line == line


@pytest.mark.parametrize("program", [c[1] for c in CASES], ids=[c[0] for c in CASES])
def test_edge_case_fast_and_general_paths_agree(program: str) -> None:
    """The vectorized path and the general one agree on every review case."""
    import numpy as np

    def outcome(fast: bool) -> object:
        try:
            return run(program, feature_machine(), feature_tools(), name="r.ngc", fast=fast)
        except GcodeError as exc:
            return [d.format() for d in exc.diagnostics]

    a, b = outcome(True), outcome(False)
    if isinstance(a, list) or isinstance(b, list):
        assert a == b
        return
    assert not isinstance(a, list) and not isinstance(b, list)
    for name in ("kind", "line", "plane", "direction", "turns"):
        np.testing.assert_array_equal(getattr(a.motions, name), getattr(b.motions, name))
    for name in ("start", "end", "center", "feed"):
        np.testing.assert_allclose(getattr(a.motions, name), getattr(b.motions, name),
                                   rtol=0, atol=1e-9)


#: (id, program, line, column of pkmcheck's error or None): rs274 reads at most 252 bytes
#: before a line feed, the CR of a CRLF included, and 253 in a last line without one
#: ("Command too long"). rs274 runs them as they are (numbered, they would be longer).
LONG_LINES = [
    ("lf-252", b"G21 F100\nG0 X1 (" + b"c" * 244 + b")\nM2\n", None),
    ("lf-253", b"G21 F100\nG0 X1 (" + b"c" * 245 + b")\nM2\n", (2, 253)),
    ("crlf-251", b"G21 F100\r\nG0 X1 (" + b"c" * 243 + b")\r\nM2\r\n", None),
    ("crlf-252", b"G21 F100\r\nG0 X1 (" + b"c" * 244 + b")\r\nM2\r\n", (2, 253)),
    ("last-253", b"G21 F100\nG0 X1\nM2 (" + b"c" * 248 + b")", None),
    ("last-254", b"G21 F100\nG0 X1\nM2 (" + b"c" * 249 + b")", (3, 254)),
    # a skipped line is read all the same
    ("skipped-253", b"G21 F100\no1 if [0]\nG0 X1 (" + b"c" * 245 + b")\no1 endif\nM2\n",
     (3, 253)),
    # in a run of plain lines (the vectorized path reads them), and a multi-byte comment:
    # the column counts characters
    ("plain-run-253", b"G21 G90 G1 F500\n" + b"".join(b"X%d Y%d\n" % (i, i) for i in range(40))
     + b"X1 Y1 (" + b"c" * 245 + b")\n" + b"X2 Y2\nM2\n", (42, 253)),
    ("utf8-253", b"G21 F100\nG0 X1 (\xc3\xa9" + b"c" * 243 + b")\nM2\n", (2, 252)),
]


@pytest.mark.parametrize(("program", "where"), [c[1:] for c in LONG_LINES],
                         ids=[c[0] for c in LONG_LINES])
def test_line_length_matches_rs274(program: bytes, where: tuple[int, int] | None) -> None:
    require_rs274()
    ref = rs274.run_rs274(program, feature_machine(), feature_tools(), numbered=False)
    refused = ref.error_line if ref.error_message == "Command too long" else None
    assert refused == (None if where is None else where[0])
    for fast in (True, False):
        if where is None:
            run(program, feature_machine(), feature_tools(), name="long.ngc", fast=fast)
            continue
        with pytest.raises(GcodeError) as exc:
            run(program, feature_machine(), feature_tools(), name="long.ngc", fast=fast)
        first = exc.value.diagnostics[0]
        assert (first.line, first.column) == where
        assert "Command too long" in first.message



def test_the_end_of_a_line_at_a_nul_byte_is_noticed() -> None:
    # what LinuxCNC does not read is not dropped silently: a notice names the line and
    # the column where it stops (the motions are rs274's: nul-ends-the-line above)
    program = interpret(b"G21 F100\nG0 X1\x00Y2\nG0 Z2\nM2\n", feature_machine())
    m = program.motions
    assert m.end[0, 1] == m.start[0, 1]  # Y2, after the NUL, is not read
    notes = [(n.line, n.message) for n in program.notices if "NUL" in n.message]
    assert notes == [(2, "a NUL byte ends the line for LinuxCNC: the rest of the line (from "
                         "column 6) is not read")]
