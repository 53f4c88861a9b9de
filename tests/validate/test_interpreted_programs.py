"""Interpreted programs (G55, G92, G10 L2 R rotation, helices with P, G18/G19, G93, a
carrier tool) against the brute-force oracle, and every reported point mapped back to
machine coordinates."""

from __future__ import annotations

import math

import numpy as np

from pkmcheck.gcode import interpret
from pkmcheck.validate import validate_program
from tests.support.bruteforce import (
    curve,
)
from tests.validate.checks import (
    SLACK_MM,
)
from tests.validate.test_bruteforce import compare, iso

# --- interpreted programs: offsets, G92, rotation, carrier tool -----------------------------


def test_interpreted_program_with_offsets_rotation_and_tool_carrier() -> None:
    """G55 with a G10 L2 R30 rotation, G92, helices with P, G18/G19 arcs, G93, a rapid
    leaving the joint limits; carrier tool and a table origin of our own. Every motion
    against brute force, and every reported point back to machine coordinates."""
    m = iso(
        carrier="tool",
        table_origin=(330.0, -20.0),
        work_offsets={"G54": (0.0, 0.0, 0.0), "G55": (12.5, -7.25, 3.0)},
        joint_limits=((-120.0, 100.0), (-150.0, 60.0)),
        max_joint_speed=(3000.0, 3000.0, 1000.0),
    )
    src = b"""G21 G90 G17
G10 L2 P2 X12.5 Y-7.25 Z3 R30
G55
G0 X0 Y0 Z0
G92 X5 Y5
G1 F800 X60 Y10 Z-2
G2 X60 Y-50 I0 J-30 P2 Z-5
G54
G91 G18 G3 X-40 Z0 I-20 K0
G19 G2 Y40 Z0 J20 K0
G90 G17 G55
G93 G1 X-40 Y-30 F2
G94 G0 X10 Y100
"""
    prog = interpret(src, m)
    motions = prog.motions
    assert motions.xy_rotation is not None
    report = validate_program(prog, m)
    assert report.violations
    for i in range(len(motions)):
        compare(report, motions, i, samples=100_000, slack_mm=SLACK_MM)
    for v in report.violations:
        th = math.radians(float(motions.xy_rotation[v.motion]))
        rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
        off = motions.work_offset[v.motion]
        for prog_pt, s in ((v.from_, v.s[0]), (v.to, v.s[1])):
            want = curve(motions, v.motion, np.array([s]))[0]
            got = np.array([*(rot @ np.asarray(prog_pt[:2])), prog_pt[2]]) + off
            np.testing.assert_allclose(got, want, atol=1e-9)
