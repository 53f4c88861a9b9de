"""``pkmcheck motions``: JSON lines, --summary, positioned errors with status 2."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from pkmcheck.cli.main import main


def test_motions_json_lines(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    prog = tmp_path / "p.nc"
    prog.write_text("G21 F100\nG0 X10\nG3 X0 Y10 I-10 J0\nM2\n")
    assert main(["motions", str(prog)]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert rows[0] == {"kind": "rapid", "line": 2, "start": [0.0, 0.0, 0.0],
                       "end": [10.0, 0.0, 0.0], "feed": None}
    assert rows[1] == {"kind": "arc", "line": 3, "start": [10.0, 0.0, 0.0],
                       "end": [0.0, 10.0, 0.0], "feed": 100.0, "plane": "XY",
                       "center": [0.0, 0.0, 0.0], "direction": "ccw", "turns": 0}


def test_nurbs_pieces_listed_with_weights(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    """The quarter circle (10, 0), (10, 10), (0, 10), weights 1, w = √2/2, 1 (order 3): one
    piece, the quadratic raised to a cubic in homogeneous coordinates: inner points
    (P0 + 2w Q)/3 and (2w Q + P2)/3 of weight (1 + 2w)/3, projected; the end weights 1
    are the largest."""
    prog = tmp_path / "p.nc"
    w = math.sqrt(0.5)
    prog.write_text(f"G21 F100\nG0 X10\nG5.2 X10 Y10 P{w!r}\nX0 Y10 P1\nG5.3\nM2\n")
    assert main(["motions", str(prog)]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r["kind"] for r in rows] == ["rapid", "spline"]
    piece = rows[1]
    assert piece["line"] == 4 and piece["end"] == [0.0, 10.0, 0.0]
    inner = (1 + 2 * w) / 3
    y1 = 2 * w * 10 / 3 / inner
    assert piece["controls"] == [[10.0, round(y1, 6), 0.0], [round(y1, 6), 10.0, 0.0]]
    assert piece["weights"] == [1.0, round(inner, 12), round(inner, 12), 1.0]


def test_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    prog = tmp_path / "p.nc"
    prog.write_text("G21 F100\nG0 X10\nG3 X10 Y0 I-10 J0\nG1 Y5\nM2\n")
    assert main(["motions", str(prog), "--summary"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["lines"] == 5 and s["motions"] == 3
    assert s["extent"] == {"min": [0.0, 0.0, 0.0], "max": [10.0, 5.0, 0.0]}
    assert s["length_mm"] == pytest.approx(10 + 20 * 3.141592653589793 + 5, abs=1e-6)


def test_errors_and_status(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    prog = tmp_path / "part.nc"
    prog.write_text("G21\n" * 11 + "G1 X[1/0]\nG1 X#0\n")
    assert main(["motions", str(prog)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == [f"{prog}:12:7: error: attempt to divide by zero",
                   f"{prog}:13:5: error: parameter number 0 out of range (1 to 5601)"]


def test_tools_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    prog = tmp_path / "p.nc"
    prog.write_text("G21\nG43 H1\nG0 Z0\nM2\n")
    tools = tmp_path / "t.tbl"
    tools.write_text("T1 P1 Z20\n")
    assert main(["motions", str(prog), "--tools", str(tools)]) == 0
    row = json.loads(capsys.readouterr().out.splitlines()[0])
    assert row["end"] == [0.0, 0.0, 20.0]
    tools.write_text("T1 P1 Z20 K\n")
    assert main(["motions", str(prog), "--tools", str(tools)]) == 2
    assert f"{tools}:1:" in capsys.readouterr().err


def test_summary_length_is_the_validation_length() -> None:
    # a full circle of radius 10 (2π·10) plus a helix of a half turn of radius 5 rising 3
    # (hypot(π·5, 3)) plus the 10 mm line to the circle's start
    from pkmcheck.cli.motions import summary
    from pkmcheck.gcode import interpret
    from pkmcheck.kinematics import preset

    text = b"G21 G90 G17\nG0 X0 Y0 Z0\nG1 X10 F100\nG2 X10 Y0 I-10 J0\nG3 X0 Y0 Z3 I-5 J0\nM2\n"
    program = interpret(text, preset("isotropic"))
    m = program.motions
    rapid = math.dist(m.start[0], m.end[0])  # from the machine's initial position
    expected = rapid + 10.0 + 2 * math.pi * 10.0 + math.hypot(math.pi * 5.0, 3.0)
    assert summary(program)["length_mm"] == pytest.approx(expected, abs=1e-6)


def test_path_length_is_the_curves_sum_bit_for_bit() -> None:
    # straight motions in blocks, arcs (with full turns, in the three planes) from their
    # curves: the very sum the validation's curves give
    from pkmcheck.cli.motions import path_length
    from pkmcheck.curves import curves_from_motions
    from pkmcheck.gcode import interpret
    from pkmcheck.kinematics import preset

    lines = ["G21 G90 G17 F300", "G0 X1 Y1 Z0"]
    for k in range(70000):
        x, y = 1 + (k % 97) * 0.37, 1 + (k % 89) * 0.29
        if k % 1000 == 500:
            lines.append(f"G{2 + k % 2} X{x:.4f} Y{y:.4f} R{20 + k % 7} P{1 + k % 3}")
        elif k % 1000 == 750:
            lines.append(f"G18 G2 X{x:.4f} Z1 R30\nG19 G3 Y{y:.4f} Z0 R25\nG17")
        else:
            lines.append(f"G1 X{x:.4f} Y{y:.4f} Z{(k % 5) * 0.1:.1f}")
    program = interpret("\n".join(lines + ["M2"]), preset("isotropic"))
    m = program.motions
    assert int((m.kind == 2).sum()) == 70 + 140
    assert path_length(m) == float(curves_from_motions(m).length.sum())
