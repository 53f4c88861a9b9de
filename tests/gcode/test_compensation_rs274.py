"""Cutter radius compensation against LinuxCNC's own interpreter (``rs274``).

Every program of ``programs/compensation/`` and every error program below runs through
rs274 and through pkmcheck: the same motions (kinds, end points, arc centres, feeds, to
the rounding of rs274's listing: ``tests.support.rs274.check_against_rs274``), or the
same first error line.

Line numbers: a motion carries the line of the block that made it, as LinuxCNC's
canonical calls do (a corner arc: the block after the corner). rs274's listing prints
instead the block being read when a held-back motion is let go, one or more blocks later;
so the listing's line is never earlier than ours, and equal wherever nothing was held
back. The exact lines are checked by hand in ``test_compensation.py``.

A random convex polygon, offset outside or inside, closes the file (hypothesis, fixed
seed). rs274 missing: the tests fail when ``CI=true`` (never skipped in CI), skip locally.
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

from pkmcheck.errors import GcodeError
from pkmcheck.gcode import interpret, parse_tool_table
from pkmcheck.gcode.tools import ToolTable
from pkmcheck.kinematics.machine import MachineDescription, load_machine
from tests.support import rs274
from tests.support.rs274 import check_against_rs274, require_rs274

HERE = Path(__file__).parent
PROGRAMS = HERE / "programs" / "compensation"
CORPUS = (Path(__file__).parents[2] / ".." / "shared" / "gcode-corpus").resolve()


@cache
def machine() -> MachineDescription:
    return load_machine(HERE / "programs" / "machine.json")


@cache
def tools() -> ToolTable:
    return parse_tool_table((PROGRAMS / "tools.tbl").read_text())


def compare(data: bytes, table: ToolTable | None = None,
            where: MachineDescription | None = None) -> str:
    """Run both; "accepted" (same motions) or "rejected" (same line), else the test fails."""
    return check_against_rs274(data, where or machine(), tools() if table is None else table,
                               "comp.ngc", held_back=True)


FILES = sorted(PROGRAMS.glob("*.ngc"))


def test_enough_programs() -> None:
    assert len(FILES) >= 15


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_program_matches_rs274(path: Path) -> None:
    require_rs274()
    assert compare(path.read_bytes()) == "accepted"


def test_helical_thread_milling_with_a_tool_table() -> None:
    """The corpus program with G42 D08, tool 8 a 1/8 in cutter (3.175 mm)."""
    require_rs274()
    data = (CORPUS / "cncjs__helical-thread-milling.gcode").read_bytes()
    assert compare(data, tools(), load_machine("isotropic")) == "accepted"
    m = interpret(data, load_machine("isotropic"), tools()).motions
    plain = interpret(data, load_machine("isotropic"), parse_tool_table("T8 P8 D0\n")).motions
    # G42 on counter-clockwise arcs: the helix runs one tool radius outside the programmed
    # one, after an arc of the tool radius around the corner at the end of the entry line
    assert m.kind.tolist() == [1, 1] + [2] * 11
    assert m.line.tolist() == [4, 6, 7] + list(range(7, 17))
    assert len(m) == len(plain) + 1
    np.testing.assert_allclose(np.hypot(*(m.end[2] - m.center[2])[:2]), 3.175 / 2, atol=1e-9)
    r_prog = np.hypot(*(plain.end[2:] - plain.center[2:]).T[:2])
    r_comp = np.hypot(*(m.end[3:] - m.center[3:]).T[:2])
    np.testing.assert_allclose(r_comp - r_prog, 3.175 / 2, atol=1e-9)
    np.testing.assert_allclose(m.center[3:, :2], plain.center[2:, :2], atol=1e-9)
    # no tool table: radius 0 (the programmed path) and a notice naming the tool
    bare = interpret(data, load_machine("isotropic"))
    np.testing.assert_allclose(bare.motions.end, plain.end, atol=1e-12)
    assert any("tool 8" in n.message and n.line == 5 for n in bare.notices)


# (program, what rs274 says): each rejected on rs274's line, with LinuxCNC's message
ERRORS: list[tuple[bytes, str]] = [
    (b"G21 F100 T1 M6\nG0 X0 Y0\nG41 D1\nG1 X2 Y0\nM2\n",
     "Length of cutter compensation entry move is not greater than the tool radius"),
    (b"G21 F100\nG0 X0 Y0\nG41.1 D6\nG1 X3 Y0\nM2\n",
     "Length of cutter compensation entry move is not greater than the tool radius"),
    (b"G21 F100 T1 M6\nG0 X0 Y0\nG41 D1\nG1 Z-1\nM2\n",
     "Length of cutter compensation entry move is not greater than the tool radius"),
    (b"G21 F100 T1 M6\nG0 X0 Y0\nG41 D1\nG3 X2 Y2 R5\nM2\n",
     "Radius of cutter compensation entry arc is not greater than the tool radius"),
    (b"G21 F100 T2 M6\nG0 X0 Y0\nG41 D2\nG3 X6 Y0 R4.5\nM2\n",
     "Tool radius not less than arc radius with comp"),
    (b"G21 F100 T2 M6\nG0 X0 Y-20\nG41 D2\nG1 X0 Y0\nG3 X8 Y0 R4\nM2\n",
     "Tool radius not less than arc radius with comp"),
    # a 2 mm step between two concave corners, 10 mm tool: the cut-back line reverses
    (b"G21 F100 T2 M6\nG0 X0 Y-20\nG41 D2\nG1 X0 Y0\nG1 X20 Y0\nG1 X20 Y2\nG1 X0 Y2\nM2\n",
     "Straight feed in concave corner cannot be reached by the tool without gouging"),
    (b"G21 F100 T2 M6\nG0 X0 Y-20\nG41 D2\nG0 X0 Y0\nG0 X20 Y0\nG0 X20 Y2\nG0 X0 Y2\nM2\n",
     "Straight traverse in concave corner cannot be reached by the tool without gouging"),
    (b"G21 F100 T3 M6\nG0 X-30 Y-30\nG41 D3\nG1 X0 Y0\nG3 X-2.7931 Y0.8419 I-0.8 J2.4\n"
     b"G2 X19.8231 Y-12.8362 I14.9 J-0.9\nG2 X23.616 Y-29.2672 I-8.0 J-10.5\nM2\n",
     "Arc to arc motion makes a corner the compensated tool can't fit in without gouging"),
    (b"G21 F100 T3 M6\nG0 X-30 Y-30\nG41 D3\nG1 X0 Y0\nG1 X-6.3 Y-9.9\n"
     b"G3 X-20.5695 Y-21.1825 I-4.4 J-9.1\nG1 X-13.1 Y11.7\nM2\n",
     "Arc to straight motion makes a corner the compensated tool can't fit in without gouging"),
    (b"G21 F100 T1 M6\nG0 X-30 Y-30\nG42 D1\nG1 X0 Y0\nG1 X-6.6 Y-2.6\n"
     b"G2 X5.8524 Y2.28 I7.3 J-0.3\nG2 X20.4416 Y-17.5424 I5.0 J-11.6\nM2\n",
     "Arc move in concave corner cannot be reached by the tool without gouging"),
    (b"G21 F100 T1 M6\nG0 X10 Y-10\nG41 D1\nG1 X10 Y0\nG3 X0 Y10 I-10 J0\n"
     b"G2 X10 Y0 I0 J-10\nM2\n",
     "Arc to arc motion is invalid because the arcs have the same center"),
    (b"G21 F100 T1 M6\nG0 X0 Y0\nG41 D1\nG42 D1\nM2\n",
     "Cannot turn cutter radius comp on when on"),
    (b"G21 F100 T1 M6\nG0 X0 Y0\nG19 G41 D1\nM2\n",
     "Cutter radius compensation allowed only in XY, XZ planes"),
    (b"G21 F100\nG0 X0 Y0\nG41.1\nM2\n", "G41.1 with no D word"),
    (b"G21 F100\nG0 X0 Y0\nG42 D1.5\nM2\n", "G42 requires D word to be a whole number"),
    (b"G21 F100\nG0 X0 Y0\nG42 D77\nM2\n", "Requested tool 77 not found in the tool table"),
    (b"G21 F100 T1 M6\nG0 X-10 Y0\nG41 D1\nG1 X0 Y0\nG40\nG2 X10 Y0 R5\nM2\n",
     "The move just after exiting cutter compensation mode must be straight, not an arc"),
    (b"G21 F100 T1 M6\nG0 X-10 Y0\nG41 D1\nG1 X0 Y0\nG53 G1 X10\nM2\n",
     "Cannot use g53 with cutter radius comp"),
    (b"G21 F100 T1 M6\nG0 X-10 Y0\nG41 D1\nG18\nM2\n",
     "Cannot change planes with cutter radius compensation on"),
    (b"G21 F100 T1 M6\nG0 X-10 Y0\nG41 D1\nG92 X0\nM2\n",
     "Cannot change axis offsets with cutter radius comp"),
    (b"G21 F100 T1 M6\nG0 X-10 Y0\nG41 D0\nG43 H1\nM2\n",
     "Cannot change tool offset with cutter radius compensation on"),
    (b"G21 F100 T1 M6\nG0 X-10 Y0\nG41 D1\nT2 M6\nM2\n",
     "Cannot change tools with cutter radius compensation on"),
    (b"G21 F100 T1 M6\nG0 X-10 Y0\nG41 D1\nG64 P0.1\nM2\n",
     "Cannot change control mode with cutter radius compensation on"),
    (b"G21 F100 T1 M6\nG0 X-10 Y0\nG41 D1\nG98\nM2\n",
     "Cannot change retract mode with cutter radius compensation on"),
    (b"G21 F100 T1 M6\nG0 X-10 Y0\nG41 D1\nG10 L2 P1 X3\nM2\n",
     "Cannot change the active coordinate system with cutter radius compensation on"),
    (b"G21 F100 T1 M6\nG0 X-10 Y0\nG41 D1\nG28.1\nM2\n",
     "Cannot set reference point with cutter compensation in effect"),
    (b"G21 F100 T1 M6\nG0 X-10 Y0\nG41 D1\nG28 X0\nM2\n",
     "Cannot use g28 or g30 with cutter radius comp"),
    (b"G21 F100 T1 M6\nG0 X-10 Y0\nG41 D1\nG81 X0 Y0 Z-1 R1\nM2\n",
     "Cannot use canned cycles with cutter compensation on"),
    (b"G21 F100 T1 M6\nG0 X-10 Y0\nG41 D1\nM49\nM2\n",
     "Cannot disable overrides with cutter radius compensation on"),
    (b"G21 F100 T1 M6\nG0 X-10 Y0\nG41 D1\nM48\nM2\n",
     "Cannot enable overrides with cutter radius compensation on"),
    (b"G21 F100 T1 M6\nG0 X-10 Y0\nG41 D1\nG1 X0 Y0\nG55\nM2\n",
     "Cannot change coordinate systems with cutter radius compensation on"),
]


@pytest.mark.parametrize(("program", "message"), ERRORS, ids=lambda v: repr(v)[:60])
def test_error_on_rs274_line(program: bytes, message: str) -> None:
    require_rs274()
    assert compare(program) == "rejected"
    ref = rs274.run_rs274(program, machine(), tools())
    assert message.lower() in ref.error_message.lower(), ref.error_message
    with pytest.raises(GcodeError) as exc:
        interpret(program, machine(), tools())
    assert message.lower() in exc.value.diagnostics[0].message.lower()


# --- random convex polygons ---------------------------------------------------------------


def polygon_program(corners: list[tuple[float, float]], side: str, tool: int,
                    rounded: bool) -> bytes:
    """A closed convex polygon (counter-clockwise corners), entered from outside."""
    cx = sum(x for x, _ in corners) / len(corners)
    cy = sum(y for _, y in corners) / len(corners)
    x0, y0 = corners[0]
    # the entry starts far enough out along the ray from the centroid through corner 0
    dx, dy = x0 - cx, y0 - cy
    k = 1 + 30 / max(math.hypot(dx, dy), 1e-9)
    out = [f"G21 G17 G90 G94 F500 T{tool} M6",
           f"G0 X{cx + dx * k:.4f} Y{cy + dy * k:.4f} Z1",
           f"{side} D{tool}",
           f"G1 X{x0:.4f} Y{y0:.4f} Z-1"]
    px, py = x0, y0
    for i, (x, y) in enumerate(corners[1:] + corners[:1]):
        if rounded and i % 2 == 1:
            # an outward bulge: a counter-clockwise arc whose radius is its chord
            out.append(f"G3 X{x:.4f} Y{y:.4f} R{math.hypot(x - px, y - py):.4f}")
        else:
            out.append(f"G1 X{x:.4f} Y{y:.4f}")
        px, py = x, y
    out += ["G40", f"G0 X{cx + dx * k:.4f} Y{cy + dy * k:.4f}", "M2", ""]
    return "\n".join(out).encode()


@st.composite
def convex_polygons(draw: st.DrawFn) -> list[tuple[float, float]]:
    n = draw(st.integers(3, 9))
    angles = sorted(draw(st.lists(st.floats(0, 2 * math.pi - 1e-3), min_size=n, max_size=n,
                                  unique=True)))
    # distinct, well separated directions make a proper convex polygon on an ellipse
    gaps = np.diff(np.array(angles + [angles[0] + 2 * math.pi]))
    if gaps.min() < 0.15 or gaps.max() > math.pi - 0.15:
        return draw(st.nothing())
    a = draw(st.floats(15, 60))
    b = draw(st.floats(15, 60))
    cx = draw(st.floats(-50, 50))
    cy = draw(st.floats(-50, 50))
    return [(round(cx + a * math.cos(t), 4), round(cy + b * math.sin(t), 4)) for t in angles]


@seed(20261215)
@settings(max_examples=200, deadline=None, derandomize=False,
          suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(corners=convex_polygons(), side=st.sampled_from(["G41", "G42"]),
       tool=st.sampled_from([1, 2, 3, 8]), rounded=st.booleans())
def test_random_convex_polygons_match_rs274(corners: list[tuple[float, float]], side: str,
                                            tool: int, rounded: bool) -> None:
    """G42 on a counter-clockwise polygon runs outside (arcs at the corners), G41 inside
    (intersections); either may be refused by both for a corner too tight."""
    require_rs274()
    compare(polygon_program(corners, side, tool, rounded))


@st.composite
def mixed_paths(draw: st.DrawFn) -> bytes:
    """Three random lines, traverses, plunges, centre- or radius-format arcs after an
    entry move, either side, any of the tools: convex and concave corners of every pair,
    and the errors of tight ones."""
    side = draw(st.sampled_from(["G41", "G42"]))
    tool = draw(st.sampled_from([1, 2, 3]))
    coord = st.integers(-200, 200).map(lambda v: v / 10)
    out = [f"G21 G90 G94 F100 T{tool} M6", "G0 X-30 Y-30", f"{side} D{tool}", "G1 X0 Y0"]
    x = y = 0.0
    for _ in range(3):
        kind = draw(st.sampled_from(["G1", "G2", "G3", "G0", "Z", "R"]))
        if kind in ("G1", "G0"):
            x, y = draw(coord), draw(coord)
            out.append(f"{kind} X{x} Y{y}")
        elif kind == "Z":
            out.append(f"G1 Z{draw(coord)}")  # held back with the motion before it
        elif kind == "R":
            nx, ny = draw(coord), draw(coord)
            chord = math.hypot(nx - x, ny - y)
            if chord == 0:
                continue
            r = chord / 2 * draw(st.floats(1.0, 3.0)) * draw(st.sampled_from([1, -1]))
            x, y = nx, ny
            out.append(f"{draw(st.sampled_from(['G2', 'G3']))} X{x} Y{y} R{r:.4f}")
        else:
            i, j = draw(coord), draw(coord)
            if math.hypot(i, j) < 0.5:
                i += 1.0
            a = draw(st.floats(0, 2 * math.pi))
            r = math.hypot(i, j)
            x, y = round(x + i + r * math.cos(a), 4), round(y + j + r * math.sin(a), 4)
            out.append(f"{kind} X{x} Y{y} I{i} J{j}")
    out += ["G40", "G1 X40 Y40", "M2", ""]
    return "\n".join(out).encode()


@seed(42)
@settings(max_examples=100, deadline=None, derandomize=False,
          suppress_health_check=[HealthCheck.too_slow])
@given(program=mixed_paths())
def test_random_line_arc_paths_match_rs274(program: bytes) -> None:
    require_rs274()
    compare(program)
