"""G64 Q's merging of nearly collinear moves (pkmcheck.planner.naivecam) against
LinuxCNC's real controller (tests/support/lcnc.py, as tests/linuxcnc/test_timed.py).

A CAM-like program of 120 short moves (0.5 mm chords of a radius-150 mm curve, a few
µm of wobble) at 50 mm/s in G64 P0.05, with Q0.01 (the interpreter queues one segment
for several moves) and with Q0 (every move queued): the cycle time within 1 % + 10 ms
and, per source line LinuxCNC reports (a merged segment's last line, ``flush_segments``),
the joints' velocity peaks (the report's certified ones) and acceleration peaks (the
model's trajectory sampled every servo period, as LinuxCNC's) within 5 %.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest

from pkmcheck.pipeline import check_program
from tests.linuxcnc.test_timed import (
    AXES,
    FLOOR_A,
    MIXED_FLOOR_V,
    PERIOD,
    configs,
    line_peaks,
    model_joints,
    per_line_peaks,
)
from tests.support.lcnc import FloatArray, run_program

if TYPE_CHECKING:
    from pkmcheck.arrays import IntArray
    from pkmcheck.kinematics.machine import MachineDescription
    from pkmcheck.planner.timeline import Timeline

__all__ = ["configs"]  # the fixture, shared with test_timed

pytestmark = pytest.mark.slow

RADIUS, CHORD, FEED = 150.0, 0.2, 9000.0


def cam_program(q: float) -> str:
    x = np.arange(-30.0, 30.0 + CHORD / 2, CHORD)
    wobble = 0.002 * np.where(np.arange(x.size) % 3 == 0, 1.0, -1.0)
    y = x * x / (2 * RADIUS) + wobble
    moves = "\n".join(f"G1 X{a:.4f} Y{b:.4f}" for a, b in zip(x[1:], y[1:], strict=True))
    return (f"G21 G90 G17 G94 G61.1\nG0 X{x[0]:.4f} Y{y[0]:.4f} Z0\n"
            f"G64 P0.05 Q{q:g}\nF{FEED:g}\n{moves}\nG61.1 G0 X0 Y0 Z5\nM2\n")


def sampled_as_linuxcnc(timeline: Timeline, machine: MachineDescription,
                        last_line: IntArray) -> dict[int, tuple[FloatArray, FloatArray]]:
    """The model's joints sampled every servo period (:func:`model_joints`), per source
    line as LinuxCNC's ``motion.program-line`` names them: a segment by its last line,
    a blend arc by the segment after it."""
    joints, _ = model_joints(timeline, machine, last_line)
    p = timeline.pieces
    t = np.arange(joints.shape[0]) * PERIOD
    k = np.clip(np.searchsorted(p.t0, t, side="right") - 1, 0, len(p) - 1)
    after = np.minimum(p.motion[k] + (p.curve[k] >= timeline.motions), last_line.size - 1)
    return per_line_peaks(joints, last_line[after])


@pytest.mark.parametrize("q", [0.01, 0.0])
def test_merged_cam_moves_match_linuxcnc(q: float, configs: Callable[..., Path],
                                         tmp_path: Path) -> None:
    from pkmcheck.curves import curves_from_motions
    from pkmcheck.planner.naivecam import queued_timeline
    from pkmcheck.timing import effective_feeds

    config = configs("isotropic")
    text = cam_program(q)
    program = tmp_path / "cam.ngc"
    program.write_text(text)
    checked = check_program(text, "isotropic", ini=(config / "pkmcheck.ini").read_text())
    report, motions = checked.report, checked.program.motions
    timing = report.timing
    assert report.ok and timing is not None
    curves = curves_from_motions(motions)
    feeds = effective_feeds(motions, report.machine.rapid_rate, curves.length)
    timeline, queued = queued_timeline(motions, curves, timing.dynamics, feeds)
    if q > 0:
        assert queued is not None
        segments = len(queued.motions)
        assert segments < len(motions) // 5  # several moves per segment
        # LinuxCNC names a merged segment by its last line
        last_line = np.zeros(segments, dtype=np.int64)
        np.maximum.at(last_line, queued.part_row, motions.line[queued.part_motion])
    else:
        assert queued is None
        last_line = motions.line
    run = run_program(config, program, tmp_path / "run")
    assert run.result["errors"] == [] and run.result["finished"], run.output[-3000:]
    moving = np.flatnonzero(np.abs(np.diff(run.world, axis=0)).max(axis=1) > 0)
    cycle = (moving[-1] - moving[0] + 1) * PERIOD
    print(f"Q{q:g}: LinuxCNC {cycle:.3f} s, pkmcheck {timing.cycle_time_s:.3f} s, "
          f"{len(timeline.duration)} segments for {len(motions)} motions")
    assert timing.cycle_time_s == pytest.approx(cycle, rel=0.01, abs=0.010)
    if q == 0:
        return  # 1.3 ms moves: a line's samples are its neighbours' (LINE_GUARD)
    lcnc = line_peaks(run, int(last_line[0]))
    sampled = sampled_as_linuxcnc(timeline, report.machine, last_line)
    held = sorted(set(lcnc) & set(sampled) & set(last_line[1:-1].tolist()))
    assert len(held) >= 10
    worst = [0.0, 0.0]
    bad = []
    for ln in held:
        for j, axis in enumerate(AXES[:2]):
            for i, floor in enumerate((MIXED_FLOOR_V, FLOOR_A)):
                theirs, ours = lcnc[ln][i][j], sampled[ln][i][j]
                if ours > floor:
                    worst[i] = max(worst[i], abs(theirs / ours - 1))
                if theirs != pytest.approx(ours, rel=0.05, abs=floor):
                    bad.append((ln, axis, i, float(theirs), float(ours)))
    print(f"Q{q:g}: {len(held)} lines, velocity peaks within {worst[0]:.2%}, "
          f"acceleration peaks within {worst[1]:.2%}")
    assert bad == [], bad


#: G64 corners with, between the moves, an S word, a message, immediate outputs (M64,
#: M65: the task waits for the motion before each) and a motion-synchronised one (M62:
#: no wait)
HOLDS = """\
G21 G90 G17 G94 G61.1
G0 X0 Y0 Z0
G64 P0.05
G1 X60 Y0 F6000
S1000 G1 X60 Y60
(MSG, half way)
G1 X0 Y60
M64 P0
G1 X0 Y0
M62 P1
G1 X30 Y-30
M65 P0
G1 X60 Y0
G61.1 G0 X0 Y0 Z5
M2
"""


#: G64 corners with, between the moves, what changes the offsets: G92 (here of no
#: effect), G43.1 and G49, another coordinate system, G10 L2 on the one in force
OFFSETS = """\
G21 G90 G17 G94 G61.1
G0 X0 Y0 Z0
G64 P0.05
G1 X60 Y0 F6000
G92 X60 Y0
G1 X60 Y60
G43.1 Z0
G1 X0 Y60
G49
G1 X0 Y0
G55
G1 X30 Y-30
G10 L2 P0 X0 Y0 Z0
G1 X60 Y0
G54 G92.1
G61.1 G0 X0 Y0 Z5
M2
"""


@pytest.mark.parametrize(("name", "text", "plain", "messages"), [
    ("commands", HOLDS, ("(MSG", "M6", "S1000 "), ["half way"]),
    ("offsets", OFFSETS, ("G92", "G43", "G49", "G55", "G10", "G54"), []),
])
def test_the_queue_holds_where_linuxcnc_s_task_waits(
        name: str, text: str, plain: tuple[str, ...], messages: list[str],
        configs: Callable[..., Path], tmp_path: Path) -> None:
    """Where the task waits for the motion before a command (an S word, a message, an
    immediate output, an offset) the queue runs dry and the machine stops: the cycle
    time within 1 % + 10 ms, and longer by more than that than the same program without
    them."""
    config = configs("isotropic")
    ini = (config / "pkmcheck.ini").read_text()
    program = tmp_path / f"{name}.ngc"
    program.write_text(text)
    timing = check_program(text, "isotropic", ini=ini).report.timing
    kept = []
    for line in text.splitlines(keepends=True):
        for word in plain:
            if line.startswith(word):
                line = "" if not word.endswith(" ") else line.replace(word, "")
        kept.append(line)
    blended = check_program("".join(kept), "isotropic", ini=ini).report.timing
    assert timing is not None and blended is not None
    # in real time: under libfaketime a hold's wait, the task's cycles on its clock,
    # stretches with the host's load ten times over (45 ms more over five holds, seen
    # with three test processes on two cores)
    run = run_program(config, program, tmp_path / "run", speed=1)
    # the harness hears a message among the operator's texts
    assert run.result["errors"] == messages and run.result["finished"], run.output[-3000:]
    moving = np.flatnonzero(np.abs(np.diff(run.world, axis=0)).max(axis=1) > 0)
    cycle = (moving[-1] - moving[0] + 1) * PERIOD
    print(f"{name}: LinuxCNC {cycle:.3f} s, pkmcheck {timing.cycle_time_s:.3f} s, "
          f"without the holds {blended.cycle_time_s:.3f} s")
    assert timing.cycle_time_s == pytest.approx(cycle, rel=0.01, abs=0.010)
    assert timing.cycle_time_s - blended.cycle_time_s > 0.01 * cycle + 0.010


#: What ends G64 Q's chain without a hold (flush_segments in emccanon.cc): the
#: interpreter queues the moves before it as a segment of their own, and the queue runs
#: on. Placed after every ninth move of the CAM program, then (the outputs synchronised
#: with motion) after every 31st, inside the chains: there LinuxCNC's cycle takes some
#: 43 ms longer per output (1.385 s against 0.999 s), which is not modelled, so only the
#: segments are compared.
FLUSHES = ("(LOG,a chain ends here)", "G64 P0.05 Q0.01", "M48", "M50 P1", "M53 P1", "M51 P1",
           "(LOG,another)", "G64 P0.05 Q0.01", "M49", "M53 P0", "M48")
OUTPUTS = ("M62 P0", "M63 P0", "M67 E0 Q1") * 3


def flushed_program(commands: tuple[str, ...], every: int) -> tuple[str, list[int]]:
    """:func:`cam_program` at Q0.01 with ``commands`` between its moves, one after every
    ``every``-th, and the lines of the moves each comes after."""
    out: list[str] = []
    before: list[int] = []
    moves = 0
    for line in cam_program(0.01).splitlines():
        out.append(line)
        if line.startswith("G1 X") and moves < every * len(commands):
            moves += 1
            if moves % every == 0:
                before.append(len(out))
                out.append(commands[moves // every - 1])
    return "\n".join(out) + "\n", before


@pytest.mark.parametrize(("commands", "every"), [(FLUSHES, 9), (OUTPUTS, 31)])
def test_a_chain_ends_where_linuxcnc_s_canon_flushes_it(
        commands: tuple[str, ...], every: int, configs: Callable[..., Path],
        tmp_path: Path) -> None:
    """G64 words, M48, M50, M51, M53, M62, M63, M67 and (LOG,) end the chain of merged
    moves (the queue running on, no hold): LinuxCNC's controller names the move before
    each as a segment's last line, as pkmcheck's segments end there, and (the outputs
    aside) the cycle time is within 1 % + 10 ms."""
    from dataclasses import replace

    from pkmcheck.curves import curves_from_motions
    from pkmcheck.planner.naivecam import queued_segments
    from pkmcheck.timed import timing_of
    from pkmcheck.timing import effective_feeds

    config = configs("isotropic")
    text, before = flushed_program(commands, every)
    program = tmp_path / "flushed.ngc"
    program.write_text(text)
    checked = check_program(text, "isotropic", ini=(config / "pkmcheck.ini").read_text())
    timing, motions = checked.report.timing, checked.program.motions
    machine = checked.report.machine
    assert timing is not None and motions.segment_flush is not None
    curves = curves_from_motions(motions)
    feeds = effective_feeds(motions, machine.rapid_rate, curves.length)
    queued = queued_segments(motions, curves.length, timing.dynamics, feeds)
    unflushed = replace(motions, segment_flush=None)
    merged = queued_segments(unflushed, curves.length, timing.dynamics, feeds)
    assert queued is not None and merged is not None
    last_line = np.zeros(len(queued.motions), dtype=np.int64)
    np.maximum.at(last_line, queued.part_row, motions.line[queued.part_motion])
    # pkmcheck's segments end at each move before a flush, as they did not without it
    assert set(before) <= set(last_line.tolist())
    assert len(queued.motions) > len(merged.motions)
    run = run_program(config, program, tmp_path / "run")
    assert run.result["errors"] == [] and run.result["finished"], run.output[-3000:]
    # LinuxCNC names a merged segment by its last line (motion.program-line, sampled
    # every servo period): the lines it shows are pkmcheck's segments' ends
    named = set(np.unique(run.line).tolist()) - {0}
    assert named == set(last_line.tolist()), sorted(named ^ set(last_line.tolist()))
    moving = np.flatnonzero(np.abs(np.diff(run.world, axis=0)).max(axis=1) > 0)
    cycle = (moving[-1] - moving[0] + 1) * PERIOD
    without = timing_of(unflushed, machine, timing.dynamics, 0.0).cycle_time_s
    print(f"flushed every {every}: LinuxCNC {cycle:.3f} s, pkmcheck "
          f"{timing.cycle_time_s:.3f} s ({without:.3f} s without the flushes), "
          f"{len(queued.motions)} segments ({len(merged.motions)} without)")
    if commands is FLUSHES:
        assert timing.cycle_time_s == pytest.approx(cycle, rel=0.01, abs=0.010)
