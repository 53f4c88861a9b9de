"""No jumps in the motion list: each motion starts where the previous one ended.

Held on the corpus, every program under ``programs/`` and the samples, on both paths of
the interpreter (the suite's ``conftest`` also holds every program any test interprets
to it); and by hand where compensation let the tool stay behind after G40.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from pkmcheck.errors import GcodeError
from pkmcheck.gcode import interpret, parse_tool_table
from pkmcheck.gcode.program import run
from pkmcheck.kinematics.machine import load_machine
from tests.support.chain import assert_chained, has_manual_retract
from tests.support.rs274 import (
    PROGRAMS,
    corpus_files,
    corpus_tools,
    feature_machine,
    feature_tools,
)

SAMPLES = Path(__file__).parents[2] / "samples"
ISO = load_machine("isotropic")


def _cases() -> list[Path]:
    return sorted(PROGRAMS.rglob("*.ngc")) + sorted(SAMPLES.glob("*.ngc"))


def test_enough_programs() -> None:
    assert len(_cases()) >= 80


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "general"])
def test_programs_and_corpus_have_no_jumps(fast: bool) -> None:
    comp_tools = parse_tool_table((PROGRAMS / "compensation" / "tools.tbl").read_text())
    checked = 0
    # The general path on the corpus gives the fast path's motions to 1e-9 mm
    # (test_differential's test_fast_and_general_paths_agree_on_corpus): its no-jump
    # check there would repeat the fast one at six times its cost.
    for path in _cases() + (corpus_files() if fast else []):
        if path.parent == SAMPLES:
            machine, tools = ISO, None
        elif path.is_relative_to(PROGRAMS / "compensation"):
            machine, tools = feature_machine(), comp_tools
        elif path.is_relative_to(PROGRAMS):
            machine, tools = feature_machine(), feature_tools()
        else:
            machine, tools = ISO, corpus_tools()
        try:
            out = run(path.read_bytes(), machine, tools, name=path.name, fast=fast)
        except GcodeError:
            continue  # refused programs have no motions (their errors are tested elsewhere)
        assert_chained(out.motions, path.name, manual_retract=has_manual_retract(out))
        checked += len(out.motions)
    assert checked > (100_000 if fast else 1_000), checked


def test_exit_move_after_g40_and_a_tool_change_starts_where_the_tool_is() -> None:
    # the last compensated move is let go by G40; the tool stays at its end (Z 40 + T3's
    # 32.33) through the tool change, G43 only moves the program's origin
    tools = parse_tool_table("T1 P1 Z12.98 D6\nT3 P3 Z32.33 D4\n")
    program = ("G21\nT3 M6\nG43\nG0 X-10 Y0 Z30\nG41\nG1 X10 Y0 F100\nG1 X20\nG0 Z40\n"
               "G40\nT1 M6\nG43\nG0 X50 Y50\nM2\n")
    m = interpret(program, ISO, tools).motions
    assert_chained(m)
    np.testing.assert_allclose(m.start[-1], [20.0, 2.0, 72.33], atol=1e-12)
    np.testing.assert_allclose(m.end[-1], [50.0, 50.0, 72.33], atol=1e-12)


def test_only_g88_may_leave_the_tool_at_the_bottom_of_its_hole() -> None:
    program = "G21 F100 M3 G0 Z5\nG88 X1 Y2 Z-2 R1 P0.5 L2\nG80 G0 X0\nM2\n"
    out = interpret(program, ISO)
    assert has_manual_retract(out)
    m = out.motions
    with pytest.raises(AssertionError, match="starts at"):
        assert_chained(m)
    assert_chained(m, manual_retract=True)
    # a jump after a rapid, or along two axes, is still one
    start = m.start.copy()
    start[-1, 0] += 1.0
    with pytest.raises(AssertionError, match="starts at"):
        assert_chained(dataclasses.replace(m, start=start), manual_retract=True)


def test_a_jump_is_reported_with_its_lines() -> None:
    m = interpret("G21\nG0 X1\nG0 X2\nG0 X3\nM2\n", ISO).motions
    start = m.start.copy()
    start[2, 2] += 1e-6
    with pytest.raises(AssertionError, match=r"motion 2 \(line 4\) starts at .* \(line 3\) ended"):
        assert_chained(dataclasses.replace(m, start=start), "t.ngc")
