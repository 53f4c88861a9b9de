"""The chords LinuxCNC runs where G64 Q merges moves, validated (pkmcheck.validate.chords):
a violation of the chord, not of the programmed moves, reported on the moves it covers."""

from __future__ import annotations

import math

import pytest

from pkmcheck.kinematics.machine import load_machine
from pkmcheck.pipeline import check_program
from pkmcheck.report import Report

#: Ten 1 mm moves along X with a 0.04 mm zigzag in Y at 600 mm/min: each runs X at
#: 600/√(1 + 0.04²) = 599.52 mm/min, the 10 mm chord LinuxCNC queues in Q0.05 at 600.
BODY = "".join(f"G1 X{k} Y{0.04 * (k % 2)}\n" for k in range(1, 11))


def check(q: str) -> Report:
    machine = load_machine("ppp").model_copy(update={"max_joint_speed": (599.8, 6e3, 6e3)})
    text = f"G21 G90 G17 G94 F600\nG61.1 G0 X0 Y0 Z0\nG64 P0.05 {q}\n{BODY}M2\n"
    return check_program(text, machine).report


def test_a_chord_over_a_joint_speed_is_reported_on_the_moves_it_covers() -> None:
    report = check("Q0.05")
    assert 600 / math.sqrt(1 + 0.04**2) < 599.8
    speeds = [v for v in report.violations if v.kind == "joint_speed"]
    assert [(v.line, v.motion, v.axis) for v in speeds] == [
        (4 + k, 1 + k, "rho1") for k in range(10)]
    assert all(v.worst == pytest.approx(600.0, rel=1e-9) for v in speeds)
    assert "lines 4-13, merged in G64 Q" in speeds[0].message
    assert speeds[0].s[0] == 0.0 and speeds[-1].s[1] == pytest.approx(1.0)
    events = [(e.kind, e.first_line, e.last_line) for e in report.events]
    assert events == [("joint_speed", 4, 13)]
    assert report.summary.warnings == 10


def test_without_merging_the_moves_hold() -> None:
    report = check("Q0")
    assert report.violations == []


@pytest.mark.parametrize("chunk", [1, 2, 3, 4, 5, 7, 9])
def test_in_chunks_the_chords_are_the_whole_programs(
    chunk: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Cut in chunks of 1 to 9 motions, the chains run across the cuts: each chain is
    carried into the next chunk and checked once, the report the whole program's."""
    import pkmcheck.validate.stream as stream

    machine = load_machine("isotropic").model_copy(update={"max_joint_speed": (599.8, 6e3, 6e3)})
    # the 2-PRR's ρ1 speed along X near the isotropic posture: the zigzag's 0.04 mm lean
    # changes it, the 10 mm chord holds it at the feed's
    text = f"G21 G90 G17 G94 F600\nG61.1 G0 X0 Y0 Z0\nG64 P0.05 Q0.05\n{BODY}G0 X5\nM2\n"
    whole = check_program(text, machine).report
    calls: list[int] = []
    real = stream.validate_in_chunks
    monkeypatch.setattr(stream, "validate_in_chunks",
                        lambda *a, **k: calls.append(1) or real(*a, **k))
    parts = check_program(text, machine, chunk=chunk).report
    assert calls == [1]  # the chunked path ran
    assert [v.kind for v in whole.violations if "merged in G64 Q" in v.message]
    assert parts.to_json() == whole.to_json()
