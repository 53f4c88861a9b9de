"""A program timed in windows of motions gets the timing of the whole program, to the
byte (pkmcheck.planner.chunks, pkmcheck.timed.ChunkedTiming).

The windows are made tiny (1 to 7 motions) so that every cut the planner may take is
taken: at the stops of G64 corners, the rapid/feed switches, the dwells, in exact stop
between any two motions; the G61 corners, which keep a share of the next motion's
acceleration, are never cut.
"""

from __future__ import annotations

import os
import sys
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pkmcheck.process as process
import pkmcheck.timed as timed
from pkmcheck.optimize import _interpreted
from pkmcheck.pipeline import check_program
from pkmcheck.planner.chunks import TimedWindow, WindowPlanner, joined, motion_rows
from pkmcheck.planner.naivecam import QueuedRows, merges
from pkmcheck.request import CheckRequest
from pkmcheck.timed import timing_of

CORPUS = Path(__file__).resolve().parents[3] / "shared" / "gcode-corpus"
#: G64 Q0 at start-up: the corpus programs' motions before a G61/G64 of their own are not
#: merged (the windows cut between the programmed motions)
INI = "[TRAJ]\nMAX_LINEAR_VELOCITY = 100\n[RS274NGC]\nRS274NGC_STARTUP_CODE = G64 P0.001 Q0\n"
#: slow joints: violations over runs of motions that cross the windows' cuts
SLOW = "[JOINT_0]\nMAX_VELOCITY = 20\nMAX_ACCELERATION = 300\n" \
       "[JOINT_1]\nMAX_VELOCITY = 20\nMAX_ACCELERATION = 300\n"
#: more motions than any program here: the whole program in one piece
WHOLE = 10**9


def _walk(mode: str, seed: int, n: int = 60) -> str:
    """A random walk of G1 moves in ``mode`` with arcs, a dwell, a rapid and a few
    short and zero-length moves among them."""
    rng = np.random.default_rng(seed)
    lines = [f"G1 X{x:.3f} Y{y:.3f}" for x, y in rng.uniform(-40.0, 40.0, (n, 2))]
    lines[10:10] = ["G1 X0 Y0", "G2 X10 Y0 I5 J0", "G3 X20 Y0 I5 J0 F1500"]
    lines[20:20] = ["G4 P0.2"]
    lines[25:25] = ["G0 X10 Y10", "G1 X30 Y0 F3000", "G1 X40 Y0.001", "G1 X41 Y0.0015",
                    "G1 X41 Y0.0015"]
    return f"G21 G90 {mode}\nG0 X0 Y0 Z5\nG1 Z-1 F3000\n" + "\n".join(lines) + "\nM2\n"


def _timings(text: str, machine: str, ini: str, windows: tuple[int, ...], *,
             merged: bool = False) -> tuple[str, list[str]]:
    program, resolved, dynamics = _interpreted(CheckRequest(program=text, machine=machine,
                                                            ini=ini))
    motions = program.motions
    # windows of the motions, or (G64 Q) of the segments they are merged in
    assert merges(motions, dynamics) == merged

    def json(window: int) -> str:
        return timing_of(motions, resolved, dynamics, 1.5, window=window).model_dump_json()

    return json(WHOLE), [json(w) for w in windows]


@pytest.mark.parametrize("mode", ["G64", "G64 P0.05 Q0", "G61", "G61.1"])
def test_generated_programs_timed_in_windows_of_1_and_7_motions(mode: str) -> None:
    whole, parts = _timings(_walk(mode, 3, 40), "isotropic", INI, (1, 7))
    assert all(p == whole for p in parts)
    assert ('"model":"exact_stop"' in whole) == (mode == "G61.1")


def test_violations_across_the_cuts_are_the_whole_programs() -> None:
    """Joints slower than the feeds: runs of consecutive motions over a limit, on both
    sides of many cuts, joined into one violation each as in the whole program."""
    whole, parts = _timings(_walk("G64", 5, 40), "isotropic", SLOW, (2, 5))
    assert all(p == whole for p in parts)
    report = check_program(_walk("G64", 5), "isotropic", ini=SLOW).report
    assert report.timing is not None
    runs = [v.motions for v in report.timing.violations]
    assert any(last > first for first, last in runs)


@pytest.mark.parametrize(("name", "machine", "windows"), [
    ("bcnc__sample.gcode", "isotropic", (7,)),
    ("linuxcnc__arcspiral.ngc", "biglide", (97,)),
    ("mattvenn-cad__polarplotterbd.ngc", "isotropic", (3,)),
])
def test_corpus_programs_timed_in_windows(name: str, machine: str,
                                          windows: tuple[int, ...]) -> None:
    whole, parts = _timings((CORPUS / name).read_text(), machine, INI, windows)
    assert all(p == whole for p in parts)


def test_the_windows_cut_where_the_program_stops() -> None:
    """The windows of a G64 walk, at most 3 motions each: each starts and ends at rest
    (the cut after a motion that stops), and together they are the first motions."""
    program, _, dynamics = _interpreted(CheckRequest(program=_walk("G64", 3, 40), ini=INI))
    planner = WindowPlanner(dynamics, 3000.0, exact_stop=False)
    settled = planner.plan(motion_rows(program.motions, 0, 20), 3, last=False)
    assert settled and [w.first for w in settled] == list(
        np.cumsum([0] + [w.timeline.motions for w in settled[:-1]]))
    for w in settled:
        pieces = w.timeline.pieces
        assert 1 <= w.timeline.motions == w.motions <= 3
        assert pieces.v0[0] == 0.0 and abs(pieces.v1[-1]) < 1e-9


def test_chunks_of_a_stream_join_to_the_program() -> None:
    program, _, _ = _interpreted(CheckRequest(program=_walk("G64", 3), ini=INI))
    motions = program.motions
    parts = [motion_rows(motions, a, a + 7) for a in range(0, len(motions), 7)]
    back = joined(parts)
    for name in ("kind", "start", "end", "center", "feed", "line", "path", "dwell"):
        assert np.array_equal(getattr(back, name), getattr(motions, name), equal_nan=True)


@pytest.mark.parametrize("mode", ["G64", "G61.1", "G64 P0.05"])
def test_a_timed_check_in_chunks_is_the_whole_programs(
        mode: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """The pipeline's chunks (7 motions) validated and timed as they come, in windows of
    5: the report of the whole program, to the byte (in G64 P0.05, Q taken from P, the
    moves G64 Q merges: validated in chunks, timed whole)."""
    text = _walk(mode, 4, 30)
    whole = check_program(text, "isotropic", ini=SLOW, partial=True).report.to_json()
    monkeypatch.setattr(timed, "TIMING_WINDOW", 5)
    parts = check_program(text, "isotropic", ini=SLOW, partial=True, chunk=7).report.to_json()
    assert parts == whole


def _wobble(seed: int, n: int = 80) -> str:
    """G64 Q merging: nearly collinear lines (a wobble of a few µm), flat arcs made two
    lines (an arc's halves may end in two segments), sharp corners, holds (where the
    windows are cut), a dwell, a rapid, changes of feed."""
    rng = np.random.default_rng(seed)
    body, x, y = [], 0.0, 0.0
    for k in range(n):
        if k % 23 == 11:
            y += 5.0  # a sharp corner: the chain breaks, a blend arc
            body.append(f"G1 Y{y:.4f}")
        elif k % 9 == 5:
            body.append("M64 P0")  # a hold: the planner stops, a window may be cut
        elif k == 40:
            body += ["G4 P0.1", "G0 X0 Y0", "G1 X0.5 F900"]
            x = 0.5
        else:
            x += 1.0
            body.append(f"G2 X{x:.4f} Y{y:.4f} I0.5 J-10" if k % 7 == 3
                        else f"G1 X{x:.4f} Y{y + rng.normal(0, 0.004):.4f}"
                        + (" F1500" if k % 19 == 0 else ""))
    return "G21 G90 G17 G64 P0.05 Q0.02\nG0 X0 Y0 Z0\nG1 F1200\n" + "\n".join(body) + "\nM2\n"


@pytest.mark.parametrize("listed", [True, False])
def test_a_merged_program_is_timed_in_windows_of_its_segments(
        listed: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    """G64 Q: the windows cut between the segments LinuxCNC queues, each mapped back to
    the motions as it is settled (an arc's halves across a cut carried): the whole
    program's timing, to the byte, with the per-motion columns and (a long program's
    report) without them, joints slow enough for violations across the cuts."""
    if not listed:
        monkeypatch.setattr(timed, "PER_MOTION_MAX", 10)
    whole, parts = _timings(_wobble(2), "ppp", SLOW, (1, 2, 3, 7, 40), merged=True)
    assert all(p == whole for p in parts)
    assert ('"per_motion":true' in whole) == listed
    assert '"joint_velocity"' in whole


def test_a_corpus_program_merged_at_start_up_is_timed_in_windows() -> None:
    """The generated configuration's start-up mode, G64 P0.001 Q0.001, merges what a CAM
    program's lines allow: in windows of its segments, the whole program's timing."""
    ini = "[TRAJ]\nMAX_LINEAR_VELOCITY = 100\n"
    whole, parts = _timings((CORPUS / "bcnc__sample.gcode").read_text(), "isotropic", ini,
                            (5, 64), merged=True)
    assert all(p == whole for p in parts)


def test_the_accelerating_time_summed_block_by_block_is_the_joined_sum(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Past the bound on joining the windows' accelerating pieces, their time is summed
    block by block as numpy sums the whole array: the same report."""
    whole, parts = _timings(_walk("G64", 3, 40), "isotropic", INI, (3,))
    monkeypatch.setattr(timed, "_JOINED_SUM_MAX", 0)
    _, blocks = _timings(_walk("G64", 3, 40), "isotropic", INI, (3,))
    assert parts == blocks == [whole]


def test_a_failure_in_a_window_s_peaks_is_the_timing_s(monkeypatch: pytest.MonkeyPatch) -> None:
    """A window's peaks run on their own thread while the next window is planned: what
    they raise is raised by the timing, and the windows are mapped in their order."""
    program, resolved, dynamics = _interpreted(CheckRequest(program=_wobble(2),
                                                            machine="ppp", ini=SLOW))
    seen: list[int] = []
    add = timed._SegmentWindows.add

    def failing(self: timed._SegmentWindows, first: int, timeline: object) -> None:
        seen.append(first)
        if len(seen) == 3:
            raise MemoryError("the third window")
        add(self, first, timeline)  # type: ignore[arg-type]

    monkeypatch.setattr(timed._SegmentWindows, "add", failing)
    with pytest.raises(MemoryError, match="the third window"):
        timing_of(program.motions, resolved, dynamics, 1.5, window=2)
    assert seen[:3] == sorted(seen[:3]) and len(seen) == 3


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="a thread's own nice value")
def test_the_validation_and_the_peaks_run_behind_the_planner(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A timed check's validation and its windows' peaks run on threads scheduled after
    the planner's (nice +10 over it: the planner ends last), the windows' timelines made
    on the peaks' thread; the caller's thread keeps its priority; the report is the one
    of the same check untimed in windows."""
    lowered: dict[str, tuple[int, int]] = {}
    real = process.yield_to_other_threads

    def spy() -> bool:
        tid = threading.get_native_id()
        before = os.getpriority(os.PRIO_PROCESS, tid)
        assert real()
        lowered[threading.current_thread().name] = (before, os.getpriority(os.PRIO_PROCESS,
                                                                           tid))
        return True

    made_on: set[str] = set()
    order: list[tuple[str, str]] = []  # what the threads made, in turn
    timeline = TimedWindow.timeline.fget
    assert timeline is not None

    def made(self: TimedWindow) -> object:
        if self._timeline is None:
            made_on.add(threading.current_thread().name)
            order.append(("timeline", threading.current_thread().name))
        return timeline(self)

    mapped = QueuedRows.mapped

    def mapping(self: QueuedRows, length: Any) -> object:
        order.append(("map", threading.current_thread().name))
        return mapped(self, length)

    whole = check_program(_wobble(2), "ppp", ini=SLOW).report.to_json()
    monkeypatch.setattr(process, "yield_to_other_threads", spy)
    monkeypatch.setattr(TimedWindow, "timeline", property(made))
    monkeypatch.setattr(QueuedRows, "mapped", mapping)
    monkeypatch.setattr(timed, "TIMING_WINDOW", 4)
    mine = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
    report = check_program(_wobble(2), "ppp", ini=SLOW).report.to_json()
    assert report == whole
    assert set(lowered) == {"pkmcheck-validation", "pkmcheck-peaks"}
    assert all(after == min(before + process.BACKGROUND_NICE, 19)
               for before, after in lowered.values())
    assert made_on == {"pkmcheck-peaks"}
    # the segments' map is made once, on the peaks' thread, before the first window's
    # timeline: not by the first window, while the planner waits to hand it the second
    assert order[0] == ("map", "pkmcheck-peaks")
    assert [what for what, _ in order].count("map") == 1 and len(order) > 2
    assert os.getpriority(os.PRIO_PROCESS, threading.get_native_id()) == mine
