"""The interpreter's merging of nearly collinear feed moves in G64 Q (pkmcheck.planner.
naivecam, LinuxCNC's ``see_segment``/``linkable``/``flush_segments``): merges derived by
hand, what breaks a chain, the compiled scan against numpy's, and the timing of a merged
program in closed form."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from pkmcheck.curves import curves_from_motions
from pkmcheck.gcode.motions import MotionKind, Motions
from pkmcheck.pipeline import check_program
from pkmcheck.planner import naivecam
from pkmcheck.planner.joints import JointPeaks
from pkmcheck.planner.naivecam import NaiveCamSegments, chain_segments, naive_cam_segments
from pkmcheck.timing import effective_feeds

LINE, ARC, RAPID = int(MotionKind.LINE), int(MotionKind.ARC), int(MotionKind.RAPID)


def motions_of(body: str) -> Motions:
    text = f"G21 G90 G17 G94 F600\nG0 X0 Y0 Z0\n{body}M2\n"
    return check_program(text, "isotropic").program.motions


def merged(body: str) -> tuple[Motions, NaiveCamSegments | None]:
    motions = motions_of(body)
    length = curves_from_motions(motions).length
    return motions, naive_cam_segments(motions, length, effective_feeds(motions, 1e4, length))


def covered(queued: NaiveCamSegments) -> list[list[int]]:
    """The programmed motions each queued segment covers, in order."""
    rows: list[list[int]] = [[] for _ in range(len(queued.motions))]
    for motion, row in zip(queued.part_motion.tolist(), queued.part_row.tolist(), strict=True):
        if motion not in rows[row]:
            rows[row].append(motion)
    return [sorted(r) for r in rows]


def test_points_within_q_merge_and_a_point_over_q_starts_a_new_chain() -> None:
    """From (0, 0): (1, 0.005) lies 0.005 from the chord to (2, 0), within Q 0.01: merged;
    with (3, 0.02) next, (2, 0) lies 0.0133 from the chord (0, 0)-(3, 0.02): over Q, the
    chain is flushed and (3, 0.02) starts the next one from (2, 0)."""
    motions, queued = merged("G64 P0.05 Q0.01\nG1 X1 Y0.005\nG1 X2 Y0\nG1 X3 Y0.02\n")
    assert queued is not None
    assert covered(queued) == [[0], [1, 2], [3]]
    assert queued.motions.kind.tolist() == [RAPID, LINE, LINE]
    np.testing.assert_array_equal(queued.motions.start[1], motions.start[1])
    np.testing.assert_array_equal(queued.motions.end[1], motions.end[2])
    np.testing.assert_array_equal(queued.motions.end[2], motions.end[3])
    assert queued.motions.line.tolist() == motions.line[[0, 1, 3]].tolist()
    # the merged segment's time spread by programmed length: √(1 + 0.005²) and √(1 + 0.005²)
    assert queued.durations(np.array([1.0, 2.0, 3.0])) == pytest.approx([1.0, 1.0, 1.0, 3.0])
    # Q defaults to P: at 0.05 the third point links too (0.0017 and 0.0133 from the chord)
    _, loose = merged("G64 P0.05\nG1 X1 Y0.005\nG1 X2 Y0\nG1 X3 Y0.02\n")
    assert loose is not None and covered(loose) == [[0], [1, 2, 3]]


def test_q0_and_g61_queue_every_line() -> None:
    body = "G1 X1 Y0.005\nG1 X2 Y0\nG1 X3 Y0\n"
    assert merged(f"G64 P0.05 Q0\n{body}")[1] is None
    assert merged(f"G61\n{body}")[1] is None
    # exactly collinear points still need Q > 0 (``linkable``: no tolerance, no link)
    assert merged("G64 P0.05 Q0\nG1 X1\nG1 X2\nG1 X3\n")[1] is None


@pytest.mark.parametrize(("between", "chains"), [
    ("G2 X4 Y0 I1 J0\n", [[0], [1, 2], [3], [4, 5]]),  # an arc the canon keeps
    ("G0 X4 Y0\n", [[0], [1, 2], [3], [4, 5]]),  # a rapid
    ("G1 X3 F900\n", [[0], [1, 2], [3, 4, 5]]),  # a feed change: the chain after at F900
    ("G4 P0.1\nG1 X3\n", [[0], [1, 2], [3, 4, 5]]),  # a dwell
    ("G64 P0.02 Q0.01\nG1 X3\n", [[0], [1, 2], [3, 4, 5]]),  # a mode change
    ("G1 X0 Y0\n", [[0], [1, 2], [3], [4, 5]]),  # back to the chain's start: no link
])
def test_what_breaks_a_chain(between: str, chains: list[list[int]]) -> None:
    """Two collinear lines, then what comes between, then two more (Q 0.01)."""
    _, queued = merged(f"G64 P0.05 Q0.01\nG1 X1 Y0\nG1 X2 Y0\n{between}G1 X5 Y0\nG1 X6 Y0\n")
    assert queued is not None
    assert covered(queued) == chains


def test_a_flat_arc_becomes_two_lines_that_chain() -> None:
    """G2 from (0, 0) to (2, 0) about (1, −20): r = √401, half-angle asin(1/√401), its
    chord 0.0250 from the arc, under Q 0.05: ``ARC_FEED`` sends the midpoint (1, 0.0250)
    and the end; both link with the line to (3, 0) after (0.025 and 0 from the chord)."""
    motions, queued = merged("G64 P0.05 Q0.05\nG2 X2 Y0 I1 J-20\nG1 X3 Y0\n")
    assert queued is not None
    assert covered(queued) == [[0], [1, 2]]
    assert queued.motions.kind.tolist() == [RAPID, LINE]
    np.testing.assert_array_equal(queued.motions.end[1], motions.end[2])
    r = math.sqrt(401.0)
    arc = 2 * r * math.asin(1 / r)
    # the arc's two halves and the line share the segment's time by programmed length
    assert queued.durations(np.array([0.0, 1.0]))[1:] == pytest.approx(
        [arc / (arc + 1), 1 / (arc + 1)])
    # at Q 0.02 the chord (0.0250 from it) is too far: the arc is queued as an arc
    _, kept = merged("G64 P0.05 Q0.02\nG2 X2 Y0 I1 J-20\nG1 X3 Y0\nG1 X4 Y0\n")
    assert kept is not None and covered(kept) == [[0], [1], [2, 3]]
    assert kept.motions.kind.tolist() == [RAPID, ARC, LINE]


def test_a_chain_holds_at_most_101_points() -> None:
    body = "".join(f"G1 X{k * 0.1:.1f}\n" for k in range(1, 151))
    _, queued = merged(f"G64 P0.05 Q0.01\n{body}")
    assert queued is not None
    assert [len(c) for c in covered(queued)] == [1, 101, 49]


def test_the_compiled_scan_gives_numpys_segments(monkeypatch: pytest.MonkeyPatch) -> None:
    """Random walks of short nearly collinear steps, Q about a step's sideways wander."""
    rng = np.random.default_rng(5)
    steps = np.column_stack([np.full(3000, 0.5), rng.normal(0, 0.01, (3000, 2))])
    steps[rng.integers(0, 3000, 40)] *= -1  # reversals: chains end there
    ends = np.cumsum(steps, axis=0)
    origin = np.vstack([[0.0, 0.0, 0.0], ends[:-1]])
    fresh = rng.random(3000) < 0.01
    q = np.where(rng.random(3000) < 0.5, 0.01, 0.02)
    if naivecam.compiled_chain_segments is None:
        pytest.fail("the compiled scan is not built")
    compiled = chain_segments(ends, origin, fresh, q)
    monkeypatch.setattr(naivecam, "compiled_chain_segments", None)
    fallback = chain_segments(ends, origin, fresh, q)
    np.testing.assert_array_equal(compiled, fallback)
    sizes = np.bincount(compiled)
    assert sizes.max() > 5 and (sizes == 1).any()  # both merges and single points


def test_the_compiled_map_is_numpys_to_the_bit(monkeypatch: pytest.MonkeyPatch) -> None:
    """The map of the queued segments back to the motions (``QueuedRows.mapped``),
    compiled and numpy's, on 600 random moves: nearly collinear lines that merge, flat
    arcs the interpreter halves into lines (their sagitta under Q), round ones kept,
    dwells that flush a chain; every column the same bits."""
    rng = np.random.default_rng(11)
    body, x = ["G64 P0.05 Q0.02\n"], 0.0
    for _ in range(600):
        x += 1.0
        y = 0.005 * rng.standard_normal()
        roll = rng.random()
        if roll < 0.15:  # a flat arc: radius 200 mm over a 1 mm chord
            body.append(f"G2 X{x:.4f} Y{y:.4f} R200\n")
        elif roll < 0.2:  # a round one: radius 0.6 mm over the same chord
            body.append(f"G3 X{x:.4f} Y{y:.4f} R0.6\n")
        else:
            body.append(f"G1 X{x:.4f} Y{y:.4f}\n")
        if rng.random() < 0.02:
            body.append("G4 P0.1\n")
    motions = motions_of("".join(body))
    length = curves_from_motions(motions).length
    feeds = effective_feeds(motions, 1e4, length)
    chains = naivecam.program_chains(motions, 1e4, None)
    if naivecam.compiled_mapped_parts is None:
        pytest.fail("the compiled map is not built")
    from pkmcheck.dynamics import default_dynamics
    from pkmcheck.kinematics.machine import load_machine

    queued = naivecam.queued_rows(motions, default_dynamics(load_machine("isotropic")),
                                  feeds, chains)
    assert queued is not None
    compiled = queued.mapped(length)
    monkeypatch.setattr(naivecam, "compiled_mapped_parts", None)
    fallback = queued.mapped(length)
    for column in ("part_motion", "part_row", "part_share", "part_before", "part_offset",
                   "part_length", "first_part"):
        got, want = getattr(compiled, column), getattr(fallback, column)
        assert got.dtype == want.dtype and got.shape == want.shape
        assert np.array_equal(got.view(np.int64), want.view(np.int64)), column
    # merged segments, halved arcs and kept motions all there
    assert np.bincount(compiled.part_row).max() > 3
    assert queued.chains.halved.any() and queued.kept.size > 0


def test_a_merged_program_is_timed_as_one_line() -> None:
    """Ten 1 mm moves along X at 10 mm/s with a 0.004 mm wobble in Y (Q 0.01): LinuxCNC
    queues one 10 mm line, in G64 at half the 2000 mm/s² (the rest kept for a blend):
    up over 0.05 mm in 10 ms, cruise, down likewise; each move a tenth of it. In Q0 the
    moves are queued one by one (the first and last with their own ramps): another
    time."""
    body = "".join(f"G1 X{k} Y{0.004 * (k % 2)}\n" for k in range(1, 11))
    text = f"G21 G90 G17 G94 F600 G61.1\nG0 X0 Y0 Z0\nG64 P0.05 Q0.01\n{body}M2\n"
    timing = check_program(text, "isotropic", ini="[JOINT_0]\nMAX_VELOCITY = 100\n"
                           ).report.timing
    assert timing is not None
    rapid = timing.duration_s[0]
    assert timing.cycle_time_s - rapid == pytest.approx((10 - 0.1) / 10 + 0.02, rel=1e-6)
    assert timing.duration_s[1:] == pytest.approx([0.101] * 10, rel=1e-6)
    # each move carries the merged line's peaks
    assert len(set(timing.peak_velocity["rho1"][1:])) == 1
    q0 = check_program(text.replace("Q0.01", "Q0"), "isotropic",
                       ini="[JOINT_0]\nMAX_VELOCITY = 100\n").report.timing
    assert q0 is not None and abs(q0.cycle_time_s - timing.cycle_time_s) > 1e-3


def test_a_violation_on_a_merged_segment_names_its_lines() -> None:
    """On ``ppp`` (ρ = P), joint 1 held to 5 mm/s: the merged 10 mm line at 10 mm/s is
    over it, reported on the chain's first to last line."""
    body = "".join(f"G1 X{k} Y{0.004 * (k % 2)}\n" for k in range(1, 11))
    text = f"G21 G90 G17 G94 F600 G61.1\nG0 X0 Y0 Z0\nG64 P0.05 Q0.01\n{body}M2\n"
    report = check_program(text, "ppp", ini="[JOINT_0]\nMAX_VELOCITY = 5\n").report
    assert report.timing is not None
    over = [v for v in report.timing.violations if v.kind == "joint_velocity" and v.line > 2]
    assert [(v.line, v.last_line, v.axis) for v in over] == [(4, 13, "rho1")]
    assert over[0].worst == pytest.approx(10.0, rel=1e-3)


def test_the_trajectory_is_timed_along_the_merged_line() -> None:
    """The ten moves of the merged 10 mm line above: a point's instant is where the
    tool is along the line, its share of the line's length: up over 0.05 mm in 10 ms,
    then 10 mm/s, so the move to X = k ends at 0.01 + (k − 0.05)/10 s, the last at
    1.01 s (its own share of the time, 0.101 s, is the report's duration)."""
    body = "".join(f"G1 X{k} Y{0.004 * (k % 2)}\n" for k in range(1, 11))
    text = f"G21 G90 G17 G94 F600 G61.1\nG0 X0 Y0 Z0\nG64 P0.05 Q0.01\n{body}M2\n"
    checked = check_program(text, "isotropic", ini="[JOINT_0]\nMAX_VELOCITY = 100\n",
                            trajectory=True)
    timing, traj = checked.report.timing, checked.trajectory
    assert timing is not None and traj is not None
    rapid = timing.duration_s[0]
    ends = [float(traj.t_s[np.flatnonzero(traj.line == 4 + k)[-1]]) for k in range(10)]
    # the line's length 10 and the programmed length (10 × √(1 + 0.004²)) differ by 8e-6
    assert ends == pytest.approx([rapid + 0.01 + (k - 0.05) / 10 for k in range(1, 10)]
                                 + [rapid + 1.01], abs=1e-6)
    assert np.all(np.diff(traj.t_s) >= 0)


def test_queued_rows_keep_program_order_and_broadcast_columns() -> None:
    """Merged lines, an arc kept (its chord √5 − 2 = 0.236 from it, over Q 0.02) and a
    dwell that flushes the chain: the rows are in program order, a segment on its first
    motion's dwell, and the columns broadcast from one row stay broadcast."""
    motions, queued = merged("G64 P0.05 Q0.02\nG1 X1\nG1 X2\nG2 X4 Y0 I1 J-2\nG1 X5\n"
                             "G4 P0.5\nG1 X6\nG1 X7\n")
    assert queued is not None
    assert covered(queued) == [[0], [1, 2], [3], [4], [5, 6]]
    q = queued.motions
    assert q.kind.tolist() == [RAPID, LINE, ARC, LINE, LINE]
    assert q.start[:, 0].tolist() == [0.0, 0.0, 2.0, 4.0, 5.0]
    assert q.end[:, 0].tolist() == [0.0, 2.0, 4.0, 5.0, 7.0]
    np.testing.assert_array_equal(q.center[2], motions.center[3])
    assert np.isnan(q.center[[0, 1, 3, 4]]).all()
    assert q.line.tolist() == [int(motions.line[k]) for k in (0, 1, 3, 4, 5)]
    assert q.dwell is not None and q.dwell[4] == 0.5 and np.isnan(q.dwell[:4]).all()
    for column in (q.work_offset, q.inverse_time, q.turns):
        assert column.strides[0] == 0 and column.shape[0] == 5


def test_shared_chain_points_time_as_found_alone() -> None:
    """The chain points found once (program_chains, as the pipeline shares them with
    the chords' check) time the program as queued_timeline finding them itself."""
    from pkmcheck.dynamics import default_dynamics
    from pkmcheck.kinematics.machine import load_machine

    motions = motions_of("G64 P0.05 Q0.05\n" + "".join(
        f"G1 X{k} Y{0.01 * (k % 2)}\n" for k in range(1, 8)) + "G2 X9 Y0 I1 J-20\nG1 X10\n")
    dynamics = default_dynamics(load_machine("isotropic"))
    curves = curves_from_motions(motions)
    feeds = effective_feeds(motions, 1e4, curves.length)
    chains = naivecam.program_chains(motions, 1e4, dynamics.startup_path)
    alone, queued_alone = naivecam.queued_timeline(motions, curves, dynamics, feeds)
    shared, queued_shared = naivecam.queued_timeline(motions, curves, dynamics, feeds, chains)
    assert queued_alone is not None and queued_shared is not None
    assert covered(queued_shared) == covered(queued_alone) == [[0], [1, 2, 3, 4, 5, 6, 7, 8, 9]]
    assert shared.total == alone.total > 0
    np.testing.assert_array_equal(shared.duration, alone.duration)


def test_a_long_programs_violations_are_mapped_from_the_hot_segments_alone(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A report that does not list every motion maps back only the motions of the
    segments over a limit; its violations are those of the whole mapping: merged wobbly
    lines, flat arcs made two lines (an arc's halves in two segments), fast and slow
    stretches, a joint held to 12 mm/s."""
    from pkmcheck import timed

    rng = np.random.default_rng(3)
    body = ["G64 P0.05 Q0.02"]
    x = 0.0
    for k in range(300):
        feed = 600 if (k // 40) % 2 else 1500
        x += 1.0
        if k % 7 == 3:  # a flat arc (sagitta 0.0125, under Q): two lines, chained
            body.append(f"G2 X{x:.4f} Y0 I0.5 J-10 F{feed}")
        else:
            body.append(f"G1 X{x:.4f} Y{rng.normal(0, 0.004):.4f} F{feed}")
    text = "G21 G90 G17 G94 G0 X0 Y0 Z0\n" + "\n".join(body) + "\nM2\n"
    ini = "[JOINT_0]\nMAX_VELOCITY = 12\n"
    listed = check_program(text, "ppp", ini=ini).report.timing
    monkeypatch.setattr(timed, "PER_MOTION_MAX", 10)
    hot = check_program(text, "ppp", ini=ini).report.timing
    assert listed is not None and hot is not None
    assert listed.per_motion and not hot.per_motion
    assert len(listed.violations) > 3  # the fast stretches, each a run across segments
    assert [v.model_dump() for v in hot.violations] == [
        v.model_dump() for v in listed.violations]
    assert hot.cycle_time_s == listed.cycle_time_s


def _flat_arcs_among_wobbly_lines(rng: np.random.Generator
                                  ) -> tuple[Motions, NaiveCamSegments]:
    """300 moves in G64 Q0.02: lines a few µm off X, every seventh a flat arc (made two
    lines; once, its halves end in two segments), merged."""
    body, x = ["G64 P0.05 Q0.02"], 0.0
    for k in range(300):
        x += 1.0
        body.append(f"G2 X{x:.4f} Y0 I0.5 J-10" if k % 7 == 3
                    else f"G1 X{x:.4f} Y{rng.normal(0, 0.004):.4f}")
    motions, queued = merged("\n".join(body) + "\n")
    assert queued is not None
    return motions, queued


def test_the_selected_motions_map_as_the_whole_mapping_does() -> None:
    """``motion_values`` of some motions are the rows of the whole mapping (``largest``,
    :func:`whole_joint_peaks`, ``durations``), random values on the segments, an arc's halves in
    two segments among them; ``runs_in`` flags the motions of the segments flagged."""
    from pkmcheck.planner.joints import JointPeaks

    rng = np.random.default_rng(3)
    motions, queued = _flat_arcs_among_wobbly_lines(rng)
    rows_of = covered(queued)
    straddling = [m for m in range(len(motions))
                  if sum(m in r for r in rows_of) == 2]
    assert straddling  # an arc's midpoint ends one segment, its end is in the next
    r = len(queued.motions)
    windows = rng.uniform(0, 10, (r, 12))
    windows[rng.random((r, 12)) < 0.5] = np.nan
    peaks = JointPeaks(rng.random((r, 6)), windows, rng.random((r, 6)))
    cruise, segment_s = rng.random(r), rng.random(r)
    whole = whole_joint_peaks(queued, peaks)
    m = np.array(sorted({*straddling, 0, 5, len(motions) - 1}))
    some_cruise, some, some_s = queued.motion_values(m, 0, cruise, peaks, segment_s)
    assert some.upper is not None and whole.upper is not None
    for a, b in ((some.peaks, whole.peaks[m]), (some.windows, whole.windows[m]),
                 (some.upper, whole.upper[m]), (some_cruise, queued.largest(cruise)[m]),
                 (some_s, queued.durations(segment_s)[m])):
        np.testing.assert_array_equal(a, b)
    hot = rng.random(r) < 0.2
    every = np.arange(len(motions))
    assert every[queued.runs_in(every, hot, 0)].tolist() == [
        k for k in range(len(motions)) if any(hot[i] for i, c in enumerate(rows_of) if k in c)]


def whole_joint_peaks(queued: NaiveCamSegments, peaks: JointPeaks) -> JointPeaks:
    """The segments' joint peaks, bounds and over-limit windows per programmed motion,
    over the whole program at once (the reference for the windows' ``motion_values``):
    the largest of the segments it runs in; a window from the first instant of theirs to
    the last."""
    w = peaks.windows
    windows = np.take(w, queued._first_rows(), axis=0)
    second = queued._second_parts()
    mm, later = queued.part_motion[second], np.take(w, queued.part_row[second], axis=0)
    windows[mm, 0::2] = np.fmin(windows[mm, 0::2], later[:, 0::2])
    windows[mm, 1::2] = np.fmax(windows[mm, 1::2], later[:, 1::2])
    return JointPeaks(queued.largest(peaks.peaks), windows,
                      None if peaks.upper is None else queued.largest(peaks.upper))


def test_windows_of_segments_map_back_as_the_whole_mapping(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The timing's windows of G64 Q's segments, each mapped back as it is settled,
    give the whole mapping's rows, cut anywhere: right after an arc's first half too
    (its second half in the next window: the window before's last segment carried)."""
    from pkmcheck import timed
    from pkmcheck.dynamics import default_dynamics
    from pkmcheck.kinematics.machine import load_machine
    from pkmcheck.planner.joints import JointPeaks

    rng = np.random.default_rng(3)
    motions, queued = _flat_arcs_among_wobbly_lines(rng)
    r = len(queued.motions)
    first, second, _ = queued._parts_of(np.arange(len(motions)))
    split = queued.part_row[first] != queued.part_row[second]
    assert split.any()
    straddle_row = int(queued.part_row[first][split][0])  # an arc's first half ends here
    windows = rng.uniform(0, 10, (r, 12))
    windows[rng.random((r, 12)) < 0.7] = np.nan
    values = (rng.random(r), JointPeaks(rng.random((r, 6)), windows, rng.random((r, 6))),
              rng.random(r))
    machine = load_machine("isotropic")
    for listed in (True, False):
        monkeypatch.setattr(timed, "PER_MOTION_MAX", 10**6 if listed else 1)
        whole = timed._TimedParts(machine, default_dynamics(machine), len(motions))
        cruise, peaks, duration = values
        whole.add_motions(0, motions.line, queued.largest(cruise), whole_joint_peaks(queued, peaks),
                          queued.durations(duration))
        parts = timed._TimedParts(machine, default_dynamics(machine), len(motions))
        mapped = timed._SegmentWindows(parts, queued, np.asarray(motions.line))
        cuts = [0, 1, straddle_row + 1, straddle_row + 2, r // 2, r]
        for a, b in itertools.pairwise(cuts):
            window = (cruise[a:b], JointPeaks(peaks.peaks[a:b], peaks.windows[a:b],
                                              peaks.upper[a:b]), duration[a:b])
            monkeypatch.setattr(parts, "segment_values", lambda _t, w=window: w)
            mapped.add(a, type("Window", (), {"motions": b - a})())  # type: ignore[arg-type]
        assert mapped.done == len(motions)
        for name in whole.hot:
            np.testing.assert_array_equal(np.concatenate(parts.hot[name]),
                                          np.concatenate(whole.hot[name]))
        if listed:
            for a, b in zip(zip(*parts.columns, strict=True), whole.columns[0], strict=True):
                np.testing.assert_array_equal(np.concatenate(a), b)
