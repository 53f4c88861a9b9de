"""The fit interprets a plain program once: the weights it derives without a probe are
the probe's, on every corpus program and the fit's own programs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pkmcheck.errors import GcodeError
from pkmcheck.fit.place import _PROBE, _plain_code, _probed_weights, _weights_of_plain
from pkmcheck.gcode import interpret
from pkmcheck.gcode.tools import parse_tool_table
from pkmcheck.kinematics import preset
from pkmcheck.pipeline import machine_for_request
from tests.support.references import corpus_files

PROGRAMS = Path(__file__).parent / "programs"
ISOTROPIC = preset("isotropic")
#: the corpus's tool numbers, each 10 mm long (the tools only move Z)
TOOLS = parse_tool_table("".join(f"T{t} P{t} Z10 D3\n" for t in range(1, 100)))


def _programs() -> list[Path]:
    return sorted(PROGRAMS.glob("*.ngc")) + corpus_files()


def test_plain_weights_are_the_probes() -> None:
    compared = 0
    for path in _programs():
        text = path.read_bytes()
        code = _plain_code(text)
        if code is None:
            continue
        base = ISOTROPIC.offset("G54")
        try:
            at_base = interpret(text, machine_for_request(ISOTROPIC, offset=base), TOOLS,
                                name=path.name)
        except GcodeError:
            continue  # a lathe program: no fit either

        if len(at_base.motions) == 0:
            continue
        plain = _weights_of_plain(code, at_base.motions)
        if plain is None:
            continue
        probe = (base[0] + _PROBE[0], base[1] + _PROBE[1], base[2])
        probed = interpret(text, machine_for_request(ISOTROPIC, offset=probe), TOOLS,
                           name=path.name)
        ws, we, wo, affine = _probed_weights(at_base, probed)
        assert affine, path.name
        for mine, theirs, what in zip(plain, (ws, we, wo), ("start", "end", "frame"),
                                      strict=True):
            np.testing.assert_array_equal(mine, theirs, err_msg=f"{path.name}: {what}")
        compared += 1
    # most CAM programs are plain: the fit's programs and at least 20 of the corpus
    assert compared >= 25, compared


@pytest.mark.parametrize(
    ("text", "plain"),
    [
        ("G21 G90\nG0 X1 Y2\nG1 X3 F100\nM2\n", True),
        ("(a comment with O, # and G53)\nG0 X1 Y2\nM2\n", True),
        ("G0 X1 Y2 ; G53 after a semicolon\nM2\n", True),
        ("G 5 3 G0 X1\nM2\n", False),
        ("G053 G0 X1\nM2\n", False),
        ("G0 X1 Y2\nG28\nM2\n", False),
        ("G30.1\nM2\n", False),
        ("G55 G0 X1 Y1\nM2\n", False),
        ("G59.3 G0 X1 Y1\nM2\n", False),
        ("G10 L2 P1 X0\nM2\n", False),
        ("G92 X0 Y0\nM2\n", False),
        ("G52 X0 Y0\nM2\n", False),
        ("G91 G0 X1\nM2\n", False),
        ("M70\nM2\n", False),
        ("#1 = 5\nG0 X#1\nM2\n", False),
        ("G0 X[1+2]\nM2\n", False),
        ("o100 sub\no100 endsub\nM2\n", False),
        ("/G0 X1 Y1\nM2\n", False),
        ("G0 X1 (unclosed\nM2\n", False),
    ],
)
def test_what_makes_a_program_plain(text: str, plain: bool) -> None:
    assert (_plain_code(text) is not None) is plain


def test_an_axis_moved_alone_first_takes_the_probe() -> None:
    text = "G21 G90\nG0 Z10\nG0 X5\nG0 Y7\nG1 X20 F100\nM2\n"
    program = interpret(text, ISOTROPIC)
    code = _plain_code(text)
    assert code is not None
    # the Z move ends at the initial position (fixed); the X move moves X only
    assert _weights_of_plain(code, program.motions) is None
    text = "G21 G90\nG0 Z10\nG0 X5 Y7\nG1 X20 F100\nM2\n"
    code = _plain_code(text)
    assert code is not None
    ws, we, wo = _weights_of_plain(code, interpret(text, ISOTROPIC).motions) or (None,) * 3
    assert ws is not None and we is not None and wo is not None
    assert ws.tolist() == [0.0, 0.0, 1.0] and we.tolist() == [0.0, 1.0, 1.0]
    assert wo.tolist() == [1.0, 1.0, 1.0]
