"""The segments LinuxCNC queues in G64 Q: the interpreter's merging of nearly collinear
feed moves ("naive CAM" tolerance), before the planner sees them.

LinuxCNC 2.9's canon (``emccanon.cc``, tag v2.9.0-pre1) does not queue a feed line when
it is read: ``STRAIGHT_FEED`` hands its end to ``see_segment``, which chains it onto the
points read before while ``linkable`` holds, and ``flush_segments`` queues one straight
move from the chain's start (the end of the move queued last) to its last point:

- ``linkable`` holds in G64 with Q > 0 only, for at most 101 chained points, for a point
  other than the chain's start, when every chained point lies within Q of the segment
  from the chain's start to the new point (the projection clamped to the segment);
- anything else the canon is asked to do flushes the chain first: a rapid, an arc it
  keeps, a spline, a probe, a change of feed (``SET_FEED_RATE`` with another rate), of
  path mode (``SET_MOTION_CONTROL_MODE``, which G61/G64 always sends), of offsets (G54…,
  G92, G43: ``send_g5x_msg``, ``send_g92_msg``, ``USE_TOOL_LENGTH_OFFSET``), a dwell and
  the M-codes the task waits at (spindle, coolant, tool change);
- ``ARC_FEED`` of an arc in the XY plane in G64 whose chord deviates from it by less than
  Q (``chord_deviation``: ``r (1 − cos(θ/2))`` of the included angle modulo a turn)
  hands two points to ``see_segment`` instead: the arc's midpoint and its end;
- the merged move runs at ``min(F, the straight-move limit of its own displacement)``
  (``flush_segments``, ``getStraightVelocity``/``getStraightAcceleration``), the limits
  the planner model gives any line (:mod:`pkmcheck.planner.limits`).

What pkmcheck's interpreter records of the flushes is what decides a chain here: each
motion's kind, feed, path mode, offsets, the holds before it (``Motions.dwell``: ``S``
words, messages, M64–M66, M68, offsets, probes) and the flushes the queue runs on
through (``Motions.segment_flush``: every G61/G61.1/G64 word, M48–M51, M53, M62, M63,
M67, ``(LOG,…)``).

The scan is sequential (a chain's start is the last one's end): it runs in C
(``_naivecam.c``), or in numpy with the same operations where that is not built.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray
from pkmcheck.planner.model import in_startup_mode

if TYPE_CHECKING:
    from pkmcheck.curves import Curves
    from pkmcheck.gcode.motions import Motions, PathMode
    from pkmcheck.kinematics.machine import Dynamics
    from pkmcheck.planner.joints import JointPeaks
    from pkmcheck.planner.timeline import Timeline

__all__ = ["MAX_CHAINED", "ChainPoints", "NaiveCamSegments", "ProgramChains", "QueuedRows",
           "as_lines",
           "chain_points", "chain_segments", "merges", "naive_cam_segments",
           "program_chains", "queued_rows", "queued_segments", "queued_timeline"]

#: ``linkable`` refuses a point once more than this many are chained (a chain holds at
#: most 101 points).
MAX_CHAINED = 100


def _compiled() -> Any:
    """The compiled scan and map (``_naivecam.c``), built at install time where a C
    compiler and Python's headers are; ``None`` elsewhere."""
    try:
        from pkmcheck.planner import _naivecam  # type: ignore[attr-defined]
    except ImportError:
        return None
    return _naivecam


_kernel = _compiled()
#: The compiled scan, or None (the tests set it to None to run numpy's alone).
compiled_chain_segments = None if _kernel is None else _kernel.chain_segments
#: The compiled map of the segments back to the motions (:meth:`QueuedRows.mapped`), or
#: None (the tests set it to None to run numpy's alone).
compiled_mapped_parts = None if _kernel is None else _kernel.mapped_parts


def merges(motions: Motions, dynamics: Dynamics) -> bool:
    """Whether a motion of ``motions`` is queued in G64 with Q > 0 (the start-up code's
    mode applied), where LinuxCNC's canon may merge it with its neighbours."""
    from pkmcheck.gcode.motions import PathControl

    mode, _, q = in_startup_mode(motions, dynamics).path_control()
    return bool(np.any((mode == PathControl.CONTINUOUS) & (q > 0)))


def _linkable(points: FloatArray, first: int, last: int, start: FloatArray,
              new: FloatArray, tol: float) -> bool:
    """``linkable``'s geometry: every chained point ``points[first..last]`` within ``tol``
    of the segment from ``start`` to ``new``, operation for operation as ``_naivecam.c``."""
    m = new - start
    if m[0] == 0.0 and m[1] == 0.0 and m[2] == 0.0:
        return False
    mm = m[0] * m[0] + m[1] * m[1] + m[2] * m[2]
    p = points[first:last + 1]
    r = p - start
    t = np.clip((m[0] * r[:, 0] + m[1] * r[:, 1] + m[2] * r[:, 2]) / mm, 0.0, 1.0)
    e = p - (start + t[:, None] * m)
    dist = np.sqrt(e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1] + e[:, 2] * e[:, 2])
    return bool(np.all(dist <= tol))


def chain_segments(points: FloatArray, origin: FloatArray, fresh: np.ndarray,
                   q: FloatArray) -> IntArray:
    """The segment each chain point ends in: ``see_segment``'s greedy scan.

    Parameters
    ----------
    points : (M, 3)
        The chain points in program order, mm.
    origin : (M, 3)
        Where the move to each point starts, mm (a chain starts at its first point's).
    fresh : (M,) bool
        Where the chain is flushed before the point whatever its geometry.
    q : (M,)
        The naive CAM tolerance in force at each point, mm.

    Returns
    -------
    (M,) int64
        Segment indices from 0, non-decreasing.
    """
    n = q.shape[0]
    segment = np.zeros(n, dtype=np.int64)
    points = np.ascontiguousarray(points, dtype=np.float64)
    origin = np.ascontiguousarray(origin, dtype=np.float64)
    q = np.ascontiguousarray(q, dtype=np.float64)
    fresh = np.ascontiguousarray(fresh, dtype=np.uint8)
    if compiled_chain_segments is not None:
        compiled_chain_segments(points, origin, fresh, q, segment)
        return segment
    # within a run between forced flushes the scan is sequential; the runs are found
    # at once and only their points after the first are visited
    current, first = -1, 0
    for j in range(n):
        if (j == 0 or fresh[j] or j - first > MAX_CHAINED
                or not _linkable(points, first, j - 1, origin[first], points[j], float(q[j]))):
            current += 1
            first = j
        segment[j] = current
    return segment


def _arc_chords(s: FloatArray, e: FloatArray, c: FloatArray, direction: np.ndarray
                ) -> tuple[FloatArray, FloatArray]:
    """``chord_deviation`` of XY arcs from ``s`` to ``e`` about ``c`` (each ``(K, 3)``,
    mm; ``direction`` +1 counter-clockwise), mm, and the midpoints ``(K, 3)`` they would
    be split at (Z halfway, as ``ARC_FEED``)."""
    with np.errstate(invalid="ignore"):
        th1 = np.arctan2(s[:, 1] - c[:, 1], s[:, 0] - c[:, 0])
        th2 = np.arctan2(e[:, 1] - c[:, 1], e[:, 0] - c[:, 0])
        r = np.hypot(s[:, 1] - c[:, 1], s[:, 0] - c[:, 0])
        cw = direction < 0
        for _ in range(2):  # the second pass: atan2's -π and π (chord_deviation)
            dth = th2 - th1
            th2 = np.where(cw & (dth >= -1e-5), th2 - 2 * np.pi, th2)
            th2 = np.where(~cw & (dth <= 1e-5), th2 + 2 * np.pi, th2)
        included = np.abs(th2 - th1)
        mid = (th2 + th1) / 2
        midpoint = np.column_stack([c[:, 0] + r * np.cos(mid), c[:, 1] + r * np.sin(mid),
                                    (s[:, 2] + e[:, 2]) / 2])
        deviation = r * (1 - np.cos(included / 2))
    return deviation, midpoint


@dataclass(frozen=True)
class NaiveCamSegments:
    """The segments LinuxCNC queues, and how they map back to the programmed motions.

    A merged segment (or a half of an arc made a line) is a straight motion of its own;
    every other motion is kept as it is. Each programmed motion is cut in *parts*, one
    per chain point (a line: one, an arc made lines: two halves) or one for a motion
    kept: a segment's time is spread over its parts by their share of its programmed
    length, its peaks and over-limit windows count for every motion it covers.

    Attributes
    ----------
    motions
        The queued segments, in order (``R`` rows): a merged one is a line from the
        chain's start to its last point, on its first motion's line, offsets and mode.
    feed_mm_min : (R,)
        Each segment's requested speed, mm/min (its chain's feed).
    part_motion, part_row : (P,) int64
        Each part's programmed motion and the segment it runs in.
    part_share : (P,)
        Each part's share of its segment's programmed length (a segment's shares sum
        to 1).
    part_before : (P,)
        The share of its segment's programmed length before each part.
    part_offset, part_length : (P,)
        Each part's start along its motion's curve and its length, mm (an arc's second
        half starts at half its length).
    first_part : (N,) int64
        Each programmed motion's first part (an arc made lines has a second after it).
    programmed : int
        How many motions were programmed (``N``).
    """

    motions: Motions
    feed_mm_min: FloatArray
    part_motion: IntArray
    part_row: IntArray
    part_share: FloatArray
    part_before: FloatArray
    part_offset: FloatArray
    part_length: FloatArray
    first_part: IntArray
    programmed: int

    def durations(self, segment_s: FloatArray) -> FloatArray:
        """``(N,)``: each programmed motion's time, s, from its segments' ``(R,)``."""
        out = np.bincount(self.part_motion, segment_s[self.part_row] * self.part_share,
                          minlength=self.programmed)
        return out.astype(np.float64)

    def _second_parts(self) -> IntArray:
        """The parts that are a motion's second (an arc made lines' second half: right
        after its first, the chain points being in program order)."""
        p = self.part_motion
        return np.flatnonzero(p[1:] == p[:-1]) + 1

    def largest(self, per_segment: FloatArray) -> FloatArray:
        """``(N, ...)``: per programmed motion the largest of its segments' values
        ``(R, ...)`` (NaN where one is NaN)."""
        # a motion has one part or two (whole-array passes, not an unbuffered ufunc.at;
        # rows taken by np.take, a few times faster than fancy indexing on 2-D arrays)
        out: FloatArray = np.take(per_segment, self._first_rows(), axis=0)
        second = self._second_parts()
        m = self.part_motion[second]
        out[m] = np.maximum(out[m], np.take(per_segment, self.part_row[second], axis=0))
        return out

    def _first_rows(self) -> IntArray:
        """``(N,)``: the segment each programmed motion's first part runs in."""
        rows: IntArray = np.take(self.part_row, self.first_part)
        return rows

    def _parts_of(self, m: IntArray) -> tuple[IntArray, IntArray, BoolArray]:
        """Motions ``m``' ``(K,)`` first part, their second (the first again where a
        motion has one part) and whether they have two, each ``(K,)``."""
        first = self.first_part[m]
        nxt = np.minimum(first + 1, self.part_motion.size - 1)
        two: BoolArray = (first + 1 < self.part_motion.size) & (self.part_motion[nxt] == m)
        second: IntArray = np.where(two, nxt, first)
        return first, second, two

    def _rows_of(self, m: IntArray) -> tuple[IntArray, IntArray]:
        """The segments motions ``m`` ``(K,)`` run in: their first part's, and their
        second's (the first's again where a motion has one part), each ``(K,)``."""
        first, second, _ = self._parts_of(m)
        return self.part_row[first], self.part_row[second]

    def runs_in(self, m: IntArray, rows: BoolArray, base: int) -> BoolArray:
        """``(K,)``: which motions ``m`` run in a segment flagged in ``rows`` (those of the
        segments ``base …``, ``(R',)`` bool), in part or whole."""
        a, b = self._rows_of(m)
        out: BoolArray = rows[a - base] | rows[b - base]
        return out

    def last_rows(self) -> IntArray:
        """``(N,)``: the segment each programmed motion's last part runs in
        (non-decreasing: the segments are in program order)."""
        return self._rows_of(np.arange(self.programmed))[1]

    def motion_values(self, m: IntArray, base: int, cruise: FloatArray, peaks: JointPeaks,
                      segment_s: FloatArray) -> tuple[FloatArray, JointPeaks, FloatArray]:
        """Motions ``m``' ``(K,)`` highest path speed, peaks and duration from those of
        the segments ``base …`` they run in (``(R', ...)``, a window of the segments):
        :meth:`largest` and :meth:`durations` for those motions, the same bits; each
        peak the largest of the segments the motion runs in, each over-limit window from
        the first instant of theirs to the last."""
        first, second, two = self._parts_of(m)
        a, b = self.part_row[first] - base, self.part_row[second] - base
        # durations' bincount adds a motion's parts in order onto 0: x1, then x1 + x2
        share = self.part_share
        duration = segment_s[a] * share[first]
        duration = np.where(two, duration + segment_s[b] * share[second], duration)
        return np.maximum(cruise[a], cruise[b]), _peaks_of_rows(peaks, a, b), duration

    def along(self, m: IntArray, distance: FloatArray, segment_length: FloatArray
              ) -> tuple[IntArray, FloatArray]:
        """Where the tool is when motion ``m`` is ``distance`` (mm) along its own curve:
        the segment it runs in and the distance along that, by the share of the
        segment's programmed length, each ``(K,)``.

        Parameters
        ----------
        m, distance : (K,)
            Programmed motions and distances along them, mm.
        segment_length : (R,)
            The segments' lengths, mm.
        """
        first = self.first_part[m]
        later = first + 1 < self.part_motion.size
        nxt = np.minimum(first + 1, self.part_motion.size - 1)
        part = first + (later & (self.part_motion[nxt] == m)
                        & (distance > self.part_offset[nxt]))
        with np.errstate(divide="ignore", invalid="ignore"):
            into = np.where(self.part_length[part] > 0,
                            (distance - self.part_offset[part]) / self.part_length[part], 0.0)
        row = self.part_row[part]
        fraction = self.part_before[part] + self.part_share[part] * np.clip(into, 0.0, 1.0)
        return row, fraction * segment_length[row]


def _peaks_of_rows(peaks: JointPeaks, a: IntArray, b: IntArray) -> JointPeaks:
    """The peaks, bounds and over-limit windows of motions running in the segments
    ``a`` and ``b`` ``(K,)`` (the same row twice for a motion in one): the largest of
    both rows, a window from the first instant of theirs to the last."""
    from pkmcheck.planner.joints import JointPeaks

    w = peaks.windows
    windows = np.empty((a.size, w.shape[1]))
    windows[:, 0::2] = np.fmin(w[a, 0::2], w[b, 0::2])
    windows[:, 1::2] = np.fmax(w[a, 1::2], w[b, 1::2])

    def largest(x: FloatArray) -> FloatArray:
        out: FloatArray = np.maximum(x[a], x[b])
        return out

    return JointPeaks(largest(peaks.peaks), windows,
                      None if peaks.upper is None else largest(peaks.upper))


@dataclass(frozen=True)
class ChainPoints:
    """The chain points of a program in G64 Q and the segment each ends in.

    Attributes
    ----------
    owner : (M,) int64
        Each point's programmed motion (a line: one point, its end; an arc made lines:
        two, its midpoint then its end).
    second : (M,) bool
        The point is an arc's end after its midpoint.
    halved : (M,) bool
        The point is one of an arc's two.
    points, origin : (M, 3)
        Each point, and where the move to it starts, mm.
    segment : (M,) int64
        The segment each point ends in, from 0, non-decreasing.
    chained : (N,) bool
        The motions that are chain points (the others are queued as they are).
    """

    owner: IntArray
    second: np.ndarray
    halved: np.ndarray
    points: FloatArray
    origin: FloatArray
    segment: IntArray
    chained: np.ndarray


def chain_points(motions: Motions, feed_mm_min: FloatArray, *, merged_only: bool = True
                 ) -> ChainPoints | None:
    """The chain points of ``motions`` and the segments LinuxCNC's canon queues them in
    (module docstring); ``None`` where it queues the motions as they are (no G64 with
    Q > 0, or, if ``merged_only``, nothing merged and no arc made lines).

    Parameters
    ----------
    motions
        The motions, in the modes they run in (:func:`~.model.in_startup_mode`), machine mm.
    feed_mm_min : (N,)
        Their requested speeds, mm/min (:func:`pkmcheck.timing.effective_feeds`).
    merged_only
        ``False``: the chain points even where every one is a segment of its own (a
        chunk of a program ending in a chain that the next chunk may extend).
    """
    from pkmcheck.gcode.motions import ArcPlane, MotionKind, PathControl

    n = len(motions)
    mode, _, q = motions.path_control()
    links = (mode == PathControl.CONTINUOUS) & (q > 0)
    if not links.any():
        return None
    kind = motions.kind
    # the arcs ARC_FEED may make lines: in the XY plane, in G64 with Q > 0
    flat = np.flatnonzero((kind == MotionKind.ARC) & (motions.plane == ArcPlane.XY) & links)
    deviation, flat_midpoint = _arc_chords(motions.start[flat], motions.end[flat],
                                           motions.center[flat], motions.direction[flat])
    as_lines = np.zeros(n, dtype=bool)
    as_lines[flat] = deviation < q[flat]
    chained = (kind == MotionKind.LINE) | as_lines
    counts = chained.astype(np.int64) + as_lines
    owner = np.repeat(np.arange(n), counts)
    if owner.size == 0:
        return None
    # an arc made lines: its midpoint then its end; a line: its end
    second = np.zeros(owner.size, dtype=bool)
    second[1:] = owner[1:] == owner[:-1]
    halved = np.take(as_lines, owner)
    # (np.take: a few times faster than fancy indexing on rows of 2-D arrays)
    points = np.take(motions.end, owner, axis=0)
    origin = np.take(motions.start, owner, axis=0)
    if as_lines.any():
        # the midpoints of the arcs made lines, looked up among the flat arcs' (sorted):
        # no (N, 3) array of them written row by row over the whole program
        def midpoint(m: IntArray) -> FloatArray:
            out: FloatArray = flat_midpoint[np.searchsorted(flat, m)]
            return out

        points[halved & ~second] = midpoint(owner[halved & ~second])
        origin[second] = midpoint(owner[second])
    # what flushes the chain before a motion, whatever its geometry
    flush = ~links | np.concatenate([[True], ~chained[:-1]])
    flush[1:] |= feed_mm_min[1:] != feed_mm_min[:-1]
    # (a column broadcast from one row, the usual offsets and feed mode, never changes)
    if motions.work_offset.strides[0] != 0:
        flush[1:] |= np.any(motions.work_offset[1:] != motions.work_offset[:-1], axis=1)
    if motions.inverse_time.strides[0] != 0:
        inverse = np.isfinite(motions.inverse_time)
        flush[1:] |= inverse[1:] != inverse[:-1]
    if motions.path is not None:
        flush[1:] |= motions.path[1:] != motions.path[:-1]
    if motions.dwell is not None:
        flush |= ~np.isnan(motions.dwell)
    if motions.segment_flush is not None:  # flush_segments with no hold
        flush |= motions.segment_flush
    fresh = np.take(flush, owner) & ~second
    segment = chain_segments(points, origin, fresh, np.take(q, owner))
    chains = ChainPoints(owner, second, halved, points, origin, segment, chained)
    return _merging(chains) if merged_only else chains


def _merging(chains: ChainPoints | None) -> ChainPoints | None:
    """``chains``, or ``None`` where every point is a segment of its own and no arc is
    made lines: the canon queues the motions as they are."""
    if chains is None or (not chains.halved.any()
                          and int(chains.segment[-1]) + 1 == chains.segment.size):
        return None
    return chains


@dataclass(frozen=True)
class ProgramChains:
    """A program's motions in the modes they run in, their requested speeds and their
    chain points (:func:`program_chains`): computed once per check, read by the chords'
    validation (:mod:`pkmcheck.validate.chords`) and by the timing
    (:func:`queued_timeline`).

    Attributes
    ----------
    motions
        The motions, the start-up code's mode applied (:func:`~.model.in_startup_mode`).
    feed_mm_min : (N,)
        Their requested speeds, mm/min (:func:`pkmcheck.timing.effective_feeds`).
    chains
        Their chain points, merged or not (``chain_points(..., merged_only=False)``);
        ``None`` where no motion is queued in G64 with Q > 0.
    """

    motions: Motions
    feed_mm_min: FloatArray
    chains: ChainPoints | None


def program_chains(motions: Motions, rapid_rate: float, startup_path: PathMode | None
                   ) -> ProgramChains:
    """The chain points of ``motions`` in the start-up mode ``startup_path`` (``None``:
    the interpreter's), at the requested speeds with rapids at ``rapid_rate`` (mm/min).

    Parameters
    ----------
    motions
        The programmed motions, machine mm.
    rapid_rate
        The rapids' speed, mm/min.
    startup_path
        The controller's start-up mode ``(mode, P, Q)``.
    """
    from pkmcheck.curves import curves_from_motions
    from pkmcheck.timing import effective_feeds

    if startup_path is not None:
        motions = replace(motions, path_modes=(startup_path, *motions.path_modes[1:]))
    # the lengths count for G93's feeds only
    length = (curves_from_motions(motions).length
              if np.isfinite(motions.inverse_time).any() else np.zeros(len(motions)))
    feeds = effective_feeds(motions, rapid_rate, length)
    return ProgramChains(motions, feeds, chain_points(motions, feeds, merged_only=False))


def naive_cam_segments(motions: Motions, length: FloatArray, feed_mm_min: FloatArray
                       ) -> NaiveCamSegments | None:
    """The segments LinuxCNC's canon queues for ``motions`` in G64 Q (module docstring);
    ``None`` where it queues the motions as they are (:func:`chain_points`).

    Parameters
    ----------
    motions
        The motions, in the modes they run in (:func:`~.model.in_startup_mode`), machine mm.
    length : (N,)
        Their lengths, mm.
    feed_mm_min : (N,)
        Their requested speeds, mm/min (:func:`pkmcheck.timing.effective_feeds`).
    """
    chains = chain_points(motions, feed_mm_min)
    return None if chains is None else _segments(motions, length, feed_mm_min, chains)


def as_lines(motions: Motions, source: IntArray, start: FloatArray, end: FloatArray,
             feed_mm_min: FloatArray) -> Motions:
    """Straight feed moves from ``start`` to ``end`` (each ``(K, 3)``, mm) at
    ``feed_mm_min`` ``(K,)``, each in the context (line, offsets, mode, call site) of
    motion ``source`` of ``motions``; no dwell before any."""
    from pkmcheck.gcode.motions import MotionKind

    k = source.size

    def nan_rows(column: np.ndarray | None) -> np.ndarray | None:
        return None if column is None else np.full((k, *column.shape[1:]), np.nan)

    return replace(
        motions, kind=np.full(k, int(MotionKind.LINE), dtype=np.int8), start=start, end=end,
        center=np.full((k, 3), np.nan), plane=np.zeros(k, dtype=np.int8),
        direction=np.zeros(k, dtype=np.int8), turns=np.zeros(k, dtype=np.int64),
        feed=feed_mm_min, inverse_time=np.full(k, np.nan),
        work_offset=motions.work_offset[source], line=motions.line[source],
        xy_rotation=None if motions.xy_rotation is None else motions.xy_rotation[source],
        call_site=None if motions.call_site is None else motions.call_site[source],
        control=nan_rows(motions.control), weights=nan_rows(motions.weights),
        path=None if motions.path is None else motions.path[source], dwell=None,
        segment_flush=None,
        final_dwell=0.0)


@dataclass(frozen=True)
class QueuedRows:
    """The segments LinuxCNC queues, before their map back to the programmed motions
    (:meth:`mapped` makes it): what the planner reads (:func:`queued_rows`).

    Attributes
    ----------
    motions
        The queued segments, in order (``R`` rows), as :class:`NaiveCamSegments` has
        them.
    feed_mm_min : (R,)
        Each segment's requested speed, mm/min.
    chains
        The chain points they come from.
    kept : (K,) int64
        The programmed motions queued as they are.
    head : (S,) int64
        Each merged segment's first chain point.
    row_of_segment, row_of_kept : (S,), (K,) int64
        The rows of the merged segments and of the kept motions.
    programmed : int
        How many motions were programmed (``N``).
    """

    motions: Motions
    feed_mm_min: FloatArray
    chains: ChainPoints
    kept: IntArray
    head: IntArray
    row_of_segment: IntArray
    row_of_kept: IntArray
    programmed: int

    def mapped(self, length: FloatArray) -> NaiveCamSegments:
        """The segments with their map back to the programmed motions, whose lengths
        (mm) are ``length`` ``(N,)``: in one compiled pass where it is built (the same
        operations, the same bits; 10⁶ motions in about a fifth of numpy's time),
        numpy's otherwise."""
        if compiled_mapped_parts is not None:
            return self._mapped_compiled(compiled_mapped_parts, length)
        c, kept, n = self.chains, self.kept, self.programmed
        owner, second, halved, segment = c.owner, c.second, c.halved, c.segment
        row_of_segment, row_of_kept = self.row_of_segment, self.row_of_kept
        n_rows = row_of_segment.size + kept.size
        # the parts: every chain point, then every kept motion
        part_motion = np.concatenate([owner, kept])
        part_row = np.concatenate([np.take(row_of_segment, segment), row_of_kept])
        owner_length = np.take(length, owner)
        part_length = np.concatenate([np.where(halved, owner_length / 2, owner_length),
                                      length[kept]])
        part_offset = np.concatenate([np.where(second, owner_length / 2, 0.0),
                                      np.zeros(kept.size)])
        total = np.bincount(part_row, part_length, minlength=n_rows)
        parts = np.bincount(part_row, minlength=n_rows)
        with np.errstate(divide="ignore", invalid="ignore"):
            part_total = np.take(total, part_row)
            share = np.where(part_total > 0, part_length / part_total,
                             1.0 / np.take(parts, part_row))
        # the chain points' shares before them in their segment
        chain_share = share[:owner.size]
        cumulative = np.cumsum(chain_share) - chain_share
        before = np.concatenate([cumulative - np.take(np.take(cumulative, self.head), segment),
                                 np.zeros(kept.size)])
        first_part = np.empty(n, dtype=np.int64)
        first_part[owner[~second]] = np.flatnonzero(~second)
        first_part[kept] = owner.size + np.arange(kept.size)
        return NaiveCamSegments(self.motions, self.feed_mm_min, part_motion, part_row, share,
                                before, part_offset, part_length, first_part, n)

    def _mapped_compiled(self, kernel: Any, length: FloatArray) -> NaiveCamSegments:
        """:meth:`mapped` by ``_naivecam.c``'s ``mapped_parts``."""
        c, kept = self.chains, self.kept
        i64 = np.int64
        m, n_rows = c.owner.size, self.row_of_segment.size + kept.size
        p = m + kept.size
        part_motion, part_row = np.empty(p, i64), np.empty(p, i64)
        share, before, offset, part_length = (np.empty(p) for _ in range(4))
        first_part = np.empty(self.programmed, i64)

        def ints(a: IntArray) -> IntArray:
            return np.ascontiguousarray(a, dtype=i64)

        kernel(ints(c.owner), np.ascontiguousarray(c.second, np.uint8),
               np.ascontiguousarray(c.halved, np.uint8), ints(c.segment), ints(kept),
               ints(self.row_of_segment), ints(self.row_of_kept), ints(self.head),
               np.ascontiguousarray(length, np.float64), part_motion, part_row, share,
               before, offset, part_length, first_part, np.empty(n_rows),
               np.empty(n_rows, i64))
        return NaiveCamSegments(self.motions, self.feed_mm_min, part_motion, part_row, share,
                                before, offset, part_length, first_part, self.programmed)


def _segments(motions: Motions, length: FloatArray, feed_mm_min: FloatArray,
              chains: ChainPoints) -> NaiveCamSegments:
    """The queued segments' motions and the parts' map (:class:`NaiveCamSegments`)."""
    return _queued_rows(motions, feed_mm_min, chains).mapped(length)


def _queued_rows(motions: Motions, feed_mm_min: FloatArray, chains: ChainPoints
                 ) -> QueuedRows:
    """The queued segments' motions (:class:`QueuedRows`)."""
    from pkmcheck.gcode.motions import MotionKind

    owner, second, segment = chains.owner, chains.second, chains.segment
    points, origin, chained = chains.points, chains.origin, chains.chained
    n = len(motions)
    kept = np.flatnonzero(~chained)
    n_seg = int(segment[-1]) + 1
    opens = np.empty(segment.size, dtype=bool)
    opens[0] = True
    np.not_equal(segment[1:], segment[:-1], out=opens[1:])
    head = np.flatnonzero(opens)
    tail = np.empty_like(head)
    tail[:-1] = head[1:] - 1
    tail[-1] = segment.size - 1
    # rows in program order, a kept motion at its index, a segment at its first point's:
    # both are in program order already (and no kept motion is a segment's first), so
    # the rows are a merge of the two
    head_motion = np.take(owner, head)
    # (the kept motions before a segment's first: those up to it, it being a chain point)
    row_of_segment = np.arange(n_seg) + np.take(np.cumsum(~chained), head_motion)
    row_of_kept = np.arange(kept.size) + np.searchsorted(head_motion, kept)
    n_rows = n_seg + kept.size
    source = np.empty(n_rows, dtype=np.int64)
    source[row_of_segment] = head_motion
    source[row_of_kept] = kept
    # each row's place among the segments' values then the kept motions'
    pick = np.empty(n_rows, dtype=np.int64)
    pick[row_of_segment] = np.arange(n_seg)
    pick[row_of_kept] = n_seg + np.arange(kept.size)

    def taken(column: np.ndarray) -> np.ndarray:
        """``column``'s rows of the queued motions (a column broadcast from one row
        stays so)."""
        if column.strides[0] == 0:
            return np.broadcast_to(column[0], (n_rows, *column.shape[1:]))
        out: np.ndarray = np.take(column, source, axis=0)
        return out

    def rows(column: np.ndarray, segment_value: float) -> np.ndarray:
        """``column``'s rows, ``segment_value`` on a segment's."""
        value = np.full(column.shape[1:], segment_value, dtype=column.dtype)
        if column.strides[0] == 0 and value.tobytes() == column[0].tobytes():
            return np.broadcast_to(column[0], (n_rows, *column.shape[1:]))
        out = np.empty((n_rows, *column.shape[1:]), dtype=column.dtype)
        out[...] = value  # a segment's rows are most rows: filled, then the kept taken
        out[row_of_kept] = column[kept]
        return out

    def placed(column: np.ndarray, segment_values: np.ndarray) -> np.ndarray:
        """``column``'s rows, ``segment_values`` on the segments' rows, in order (one
        np.take: a few times faster than fancy indexing on 2-D arrays)."""
        out: np.ndarray = np.take(np.concatenate([segment_values, column[kept]]), pick, axis=0)
        return out

    feeds = np.take(feed_mm_min, source)
    dwell = None
    if motions.dwell is not None:
        dwell = motions.dwell[source]
        dwell[row_of_segment[second[head]]] = np.nan
    queued = replace(
        motions,
        kind=rows(motions.kind, int(MotionKind.LINE)),
        start=placed(motions.start, np.take(origin, head, axis=0)),
        end=placed(motions.end, np.take(points, tail, axis=0)),
        center=rows(motions.center, np.nan),
        plane=rows(motions.plane, 0), direction=rows(motions.direction, 0),
        turns=rows(motions.turns, 0),
        feed=placed(motions.feed, np.take(feed_mm_min, head_motion)),
        inverse_time=rows(motions.inverse_time, np.nan),
        work_offset=taken(motions.work_offset), line=taken(motions.line),
        xy_rotation=None if motions.xy_rotation is None else taken(motions.xy_rotation),
        call_site=None if motions.call_site is None else taken(motions.call_site),
        control=None if motions.control is None else rows(motions.control, np.nan),
        weights=None if motions.weights is None else rows(motions.weights, np.nan),
        path=None if motions.path is None else taken(motions.path),
        dwell=dwell,
        segment_flush=None,  # the segments are the chains' ends: the planner reads none
    )
    return QueuedRows(queued, feeds, chains, kept, head, row_of_segment, row_of_kept, n)


def queued_segments(motions: Motions, length: FloatArray, dynamics: Dynamics,
                    feed_mm_min: FloatArray, chains: ProgramChains | None = None
                    ) -> NaiveCamSegments | None:
    """The segments LinuxCNC queues for ``motions`` in ``dynamics``' start-up mode
    (:func:`naive_cam_segments`); ``None`` where it queues the motions as they are.

    Parameters
    ----------
    motions
        The programmed motions, machine mm.
    length : (N,)
        Their lengths, mm.
    dynamics
        The controller's limits (and its start-up mode).
    feed_mm_min : (N,)
        Each motion's requested speed, mm/min.
    chains
        The motions' chain points in that mode, where the check has them already
        (:func:`program_chains`); ``None``: found here.
    """
    rows = queued_rows(motions, dynamics, feed_mm_min, chains)
    return None if rows is None else rows.mapped(length)


def queued_rows(motions: Motions, dynamics: Dynamics, feed_mm_min: FloatArray,
                chains: ProgramChains | None = None) -> QueuedRows | None:
    """:func:`queued_segments`' segments before their map back to the motions (made by
    :meth:`QueuedRows.mapped`: a timing in windows makes it beside the planner); the
    same parameters, the lengths aside."""
    run_in = in_startup_mode(motions, dynamics)
    points = chain_points(run_in, feed_mm_min) if chains is None else _merging(chains.chains)
    return None if points is None else _queued_rows(run_in, feed_mm_min, points)


def queued_timeline(motions: Motions, curves: Curves, dynamics: Dynamics,
                    feed_mm_min: FloatArray, chains: ProgramChains | None = None
                    ) -> tuple[Timeline, NaiveCamSegments | None]:
    """The program timed as LinuxCNC runs it (:func:`pkmcheck.planner.model.
    plan_timeline`) on the segments its interpreter queues: the motions themselves, or
    where G64 Q merges them, the merged segments (and the map back to the motions).

    Parameters
    ----------
    motions, curves
        The programmed motions and their curves, machine mm.
    dynamics
        The controller's limits (and its start-up mode).
    feed_mm_min : (N,)
        Each motion's requested speed, mm/min.
    chains
        The motions' chain points in ``dynamics``' start-up mode, where the check has
        them already (:func:`program_chains`); ``None``: found here.
    """
    from pkmcheck.curves import curves_from_motions
    from pkmcheck.planner.model import plan_timeline

    queued = queued_segments(motions, curves.length, dynamics, feed_mm_min, chains)
    if queued is None:
        return plan_timeline(motions, curves, dynamics, feed_mm_min), None
    return plan_timeline(queued.motions, curves_from_motions(queued.motions), dynamics,
                         queued.feed_mm_min), queued
