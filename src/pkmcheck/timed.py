"""The report's ``timing``: the program timed by the planner model, and the joints'
velocities and accelerations checked against their ``[JOINT_n]`` limits (docs/timing.md).

The checks are those of the timed family, declared once in :data:`pkmcheck.checks.TIMED`
(kind, severity, unit, messages, and which of the planner model's peaks and of the
controller's limits each reads); they are warnings: LinuxCNC's planner, in world mode,
holds the Cartesian axes to their limits and lets the joints exceed theirs; whether the
drives follow is the machine's affair.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray
from pkmcheck.checks import TIMED

if TYPE_CHECKING:
    from pkmcheck.gcode.motions import Motions, PathMode
    from pkmcheck.kinematics.machine import Dynamics, MachineDescription
    from pkmcheck.planner.chunks import TimedWindow
    from pkmcheck.planner.joints import JointPeaks
    from pkmcheck.planner.naivecam import NaiveCamSegments, ProgramChains
    from pkmcheck.planner.timeline import Timeline
    from pkmcheck.report import Axis, TimedViolation, Timing

__all__ = ["LIMIT_SLACK", "PER_MOTION_MAX", "TIMING_WINDOW", "ChunkedTiming", "motion_lengths",
           "timed_violations", "timing_of"]

#: Up to this many motions the timing lists each motion's duration, peaks and feed; a
#: larger program's report keeps the totals and the violations only (10⁶ motions' columns
#: are 150 MB of JSON, more to write than the whole validation costs).
PER_MOTION_MAX = 100_000

_AXES: tuple[Axis, ...] = ("rho1", "rho2", "rho3")
#: Relative slack before a joint counts as over its limit: the bounds are computed in
#: double precision from the same formulas that set the planner's limits, so a joint
#: held exactly at its limit (a serial machine at its axis speed) is not reported.
LIMIT_SLACK = 1e-9
#: A program of more motions is timed in windows of about this many
#: (:mod:`pkmcheck.planner.chunks`): the planner model and the certified peaks hold about
#: 1.2 kB a motion, a window about 80 MB.
TIMING_WINDOW = 65_536
#: Up to this many accelerating pieces, the windows' durations are joined into one array
#: for their sum (64 MB more for a moment; faster than the block-wise pairwise sum, which
#: holds one double a block instead: 50 ms of Python for a 10⁶-line program's 3·10⁶).
_JOINED_SUM_MAX = 8 << 20


def timed_violations(motions: Motions, peaks: JointPeaks, dynamics: Dynamics,
                     cruise_mm_s: FloatArray) -> list[TimedViolation]:
    """The violations of one joint and kind over runs of consecutive motions.

    Parameters
    ----------
    motions
        The motions (for their lines).
    peaks
        The joints' certified peaks and over-limit windows
        (:func:`pkmcheck.planner.joints.certified_joint_peaks`): a motion is over a
        limit where its upper bound is (its window is set), its ``worst`` the attained
        peak, its ``max_feed`` from the upper bound (a feed that holds).
    dynamics
        The limits (``joint_max_velocity``, ``joint_max_acceleration``).
    cruise_mm_s : (N,)
        Each motion's highest path speed, mm/s.
    """
    index = np.arange(len(motions))
    return _violations(np.asarray(motions.line), index, peaks, dynamics, cruise_mm_s)


def _violations(line: IntArray, index: IntArray, peaks: JointPeaks, dynamics: Dynamics,
                cruise_mm_s: FloatArray) -> list[TimedViolation]:
    """:func:`timed_violations` of rows of motions: row ``r`` is the program's motion
    ``index[r]`` (``(R,)``, increasing), its line ``line[r]``; runs join rows of
    consecutive motions only."""
    from pkmcheck.report import TimedViolation

    bound = peaks.peaks if peaks.upper is None else peaks.upper
    # a row between motions that are not consecutive breaks every run
    apart = np.flatnonzero(np.diff(index) > 1) + 1
    broken = np.insert(np.ones(index.size, np.int8), apart, 0)
    row_of = np.cumsum(broken) - 1  # each broken row's row (runs never end on a break)
    found: list[tuple[int, int, int, int]] = []  # (first row, check, joint, last row)
    for k, check in enumerate(TIMED):
        assert check.timed is not None  # every check of the timed family says what it reads
        over = ~np.isnan(getattr(peaks, f"{check.timed.quantity}_over")[:, :, 0])
        for j in range(3):  # a few checks, three joints: runs found by whole-array passes
            flags = np.insert(over[:, j].astype(np.int8), apart, 0)
            edges = np.diff(np.concatenate([[0], flags, [0]]))
            starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
            found += [(int(row_of[a]), k, j, int(row_of[b]))
                      for a, b in zip(starts, ends, strict=True)]
    found.sort()
    out: list[TimedViolation] = []
    for first, k, j, last in found:
        check = TIMED[k]
        assert check.timed is not None
        values = getattr(peaks, check.timed.quantity)
        windows = getattr(peaks, f"{check.timed.quantity}_over")
        column = 3 * (check.timed.quantity == "acceleration") + j  # of peaks and bounds
        limit = float(check.timed.limit(dynamics)[j])
        w = first + int(np.argmax(values[first:last + 1, j]))
        worst = float(values[w, j])
        # a feed that holds: from the certified upper bound, never the attained value
        max_feed = (float(cruise_mm_s[w] * 60.0 * limit / bound[w, column])
                    if check.timed.hold_feed else None)
        if worst > limit:
            message = check.message.format(axis=_AXES[j], worst=f"{worst:.4g}",
                                           limit=f"{limit:.4g}", max_feed=f"{max_feed or 0.0:.0f}")
        else:  # within the bounds' precision of the limit: not proven under it
            message = (f"{_AXES[j]} {check.timed.quantity} reaches {worst:.4g} {check.unit}, "
                       f"up to {bound[w, column]:.4g}: not proven within its limit "
                       f"{limit:.4g} {check.unit}")
            if max_feed is not None:
                message += f" (the feed that holds: {max_feed:.0f} mm/min)"
        out.append(TimedViolation(
            kind=check.kind, line=int(line[first]),
            last_line=int(line[last]), motions=(int(index[first]), int(index[last])),
            axis=_AXES[j], worst=worst, worst_line=int(line[w]), limit=limit,
            t_start_s=float(windows[first, j, 0]), t_end_s=float(windows[last, j, 1]),
            max_feed=max_feed, message=message,
        ))
    return out


class _TimedParts:
    """The report's timing gathered from the timelines of consecutive runs of a
    program's motions (the whole program's, or its windows': :mod:`pkmcheck.planner.
    chunks`): each motion's certified peaks are its own pieces' (certified_joint_peaks
    answers each motion from its pieces alone), so a window's are the whole program's.

    Memory: the per-motion columns when the report lists them (at most
    :data:`PER_MOTION_MAX` motions), the rows of the motions over a limit (for the
    violations), one double per accelerating piece (for their time's sum, in numpy's
    order over the whole program)."""

    def __init__(self, machine: MachineDescription, dynamics: Dynamics, motions: int) -> None:
        from pkmcheck.planner.joints import UNDER_RTOL

        self.machine, self.dynamics = machine, dynamics
        self.per_motion = motions <= PER_MOTION_MAX
        self.limits_v = np.asarray(dynamics.joint_max_velocity)
        self.limits_a = np.asarray(dynamics.joint_max_acceleration)
        self.under_rtol = UNDER_RTOL if self.per_motion else None
        self.columns: list[tuple[IntArray, FloatArray, FloatArray, FloatArray,
                                 FloatArray]] = []
        #: the rows of the motions over a limit: index, peaks, upper, windows, cruise, line
        self.hot: dict[str, list[Any]] = {
            k: [] for k in ("index", "peaks", "upper", "windows", "cruise", "line")}
        self.accelerating: list[FloatArray] = []

    def segment_values(self, timeline: Timeline) -> tuple[FloatArray, JointPeaks, FloatArray]:
        """Each timed motion's (or segment's) highest path speed (mm/s), certified joint
        peaks and duration (s) on ``timeline``, each ``(n, ...)``; its accelerating
        pieces' time kept for the sum."""
        from pkmcheck.planner.joints import certified_joint_peaks

        pieces = timeline.pieces
        # each motion's highest path speed (the feed a joint's velocity limit is scaled by)
        cruise = np.zeros(timeline.motions)
        np.maximum.at(cruise, pieces.motion, np.maximum(pieces.v0, pieces.v1))
        # a joint held exactly at its limit (a serial machine at its axis speed) is not
        # over; the peaks of motions within their limits are known to UNDER_RTOL where
        # the report lists them, else only proven within the limits
        peaks = certified_joint_peaks(timeline, self.machine,
                                      self.limits_v * (1 + LIMIT_SLACK),
                                      self.limits_a * (1 + LIMIT_SLACK),
                                      under_rtol=self.under_rtol)
        self.accelerating.append(pieces.duration[pieces.a != 0])
        return cruise, peaks, timeline.duration

    def add(self, first: int, timeline: Timeline, line: IntArray) -> None:
        """The timeline of the program's motions ``first …`` (numbered from 0 in it) and
        their lines ``(n,)`` (the segments G64 Q merges motions in:
        :class:`_SegmentWindows`)."""
        cruise, peaks, duration = self.segment_values(timeline)
        self.add_motions(first, line, cruise, peaks, duration)

    def add_motions(self, first: int, line: IntArray, cruise: FloatArray, peaks: JointPeaks,
                    duration: FloatArray) -> None:
        """The program's motions ``first …``: their lines, highest path speeds (mm/s),
        certified joint peaks and durations (s), each ``(n, ...)``."""
        from pkmcheck.planner.joints import JointPeaks

        n = cruise.shape[0]
        if self.per_motion:
            scale = np.ones(n)
            with np.errstate(divide="ignore", invalid="ignore"):
                for j in range(3):  # three joints: the feed each one holds, the least
                    peak = peaks.velocity[:, j] if peaks.upper is None else peaks.upper[:, j]
                    np.minimum(scale, np.where(peak > 0, self.limits_v[j] / peak, np.inf),
                               out=scale)
            self.columns.append((line, duration, peaks.velocity,
                                 peaks.acceleration, cruise * 60.0 * scale))
        hot = np.flatnonzero(~np.isnan(peaks.windows).all(axis=1))
        self.add_hot(first + hot, JointPeaks(peaks.peaks[hot], peaks.windows[hot],
                                              None if peaks.upper is None
                                              else peaks.upper[hot]),
                      cruise[hot], line[hot])

    def add_hot(self, index: IntArray, peaks: JointPeaks, cruise: FloatArray,
                 line: IntArray) -> None:
        """The rows of the motions over a limit: the program's motions ``index``
        ``(K,)``, their peaks, highest path speeds (mm/s) and lines, each ``(K, ...)``."""
        upper = peaks.peaks if peaks.upper is None else peaks.upper
        for name, rows in (("index", index), ("peaks", peaks.peaks), ("upper", upper),
                           ("windows", peaks.windows), ("cruise", cruise), ("line", line)):
            self.hot[name].append(rows)

    def timing(self, model: str, total: float, constant_feed_s: float) -> Timing:
        """The report's ``timing`` (every motion added)."""
        from pkmcheck.planner.joints import JointPeaks
        from pkmcheck.report import Timing

        def cat(name: str, width: int = 0) -> Any:
            parts = self.hot[name]
            return np.concatenate(parts) if parts else np.zeros((0, width) if width else 0)

        peaks = JointPeaks(cat("peaks", 6), cat("windows", 12), cat("upper", 6))
        violations = _violations(cat("line").astype(np.int64), cat("index").astype(np.int64),
                                 peaks, self.dynamics, cat("cruise"))
        held = sum(a.size for a in self.accelerating)
        if not self.accelerating:
            accelerating = 0.0
        elif len(self.accelerating) == 1 or held <= _JOINED_SUM_MAX:
            # the one array numpy sums pairwise, the same bits as its windows' joined sums
            accelerating = float(np.concatenate(self.accelerating).sum())
        else:
            from pkmcheck.validate.stream import PairwiseSum

            summed = PairwiseSum(held)
            for part in self.accelerating:
                summed.add(part)
            accelerating = summed.total()
        per_motion = self.per_motion
        columns = [np.concatenate(c) for c in zip(*self.columns, strict=True)] \
            if per_motion and self.columns else None
        # built without validation: every column is a float64 or int64 array's list
        return Timing.model_construct(
            model="blend" if model == "blend" else "exact_stop",
            cycle_time_s=total,
            constant_feed_estimate_s=constant_feed_s,
            accelerating_s=accelerating,
            dynamics=self.dynamics,
            per_motion=per_motion,
            violations=violations,
            line=columns[0].tolist() if columns else ([] if per_motion else None),
            duration_s=columns[1].tolist() if columns else ([] if per_motion else None),
            peak_velocity={a: columns[2][:, j].tolist() if columns else []
                           for j, a in enumerate(_AXES)} if per_motion else None,
            peak_acceleration={a: columns[3][:, j].tolist() if columns else []
                               for j, a in enumerate(_AXES)} if per_motion else None,
            hold_feed=columns[4].tolist() if columns else ([] if per_motion else None),
        )


def motion_lengths(motions: Motions, window: int | None = None) -> FloatArray:
    """``(N,)``: the motions' lengths, mm, their curves built a window (``None``:
    :data:`TIMING_WINDOW`) at a time, only the lengths kept."""
    from pkmcheck.curves import curves_from_motions
    from pkmcheck.planner.chunks import motion_rows

    w = window or TIMING_WINDOW
    if len(motions) <= w:
        return curves_from_motions(motions).length
    out: FloatArray = np.concatenate([
        curves_from_motions(motion_rows(motions, at, at + w)).length
        for at in range(0, len(motions), w)])
    return out


def timing_of(motions: Motions, machine: MachineDescription, dynamics: Dynamics,
              constant_feed_s: float, *, window: int | None = None,
              chains: ProgramChains | None = None, length: FloatArray | None = None
              ) -> Timing:
    """The report's ``timing`` of a program's motions on a resolved machine: the planner
    LinuxCNC would use, junction by junction (:func:`pkmcheck.planner.model.
    plan_timeline`: exact stop if all is in G61.1, else the blend model), its dwells, and
    the joints' rates along its timeline's pieces.

    Parameters
    ----------
    motions
        The interpreted motions (machine coordinates).
    machine
        The resolved machine (table origin and joint limits set).
    dynamics
        The controller's limits.
    constant_feed_s
        The constant-feed estimate of the program's time, s (kept beside the planner's).
    window
        A program of more motions is timed in windows of about this many
        (:mod:`pkmcheck.planner.chunks`: the same report, to the byte, in the memory of
        a window); ``None``: :data:`TIMING_WINDOW`.
    chains
        The motions' chain points in ``dynamics``' start-up mode, where the check has
        them already (:func:`pkmcheck.planner.naivecam.program_chains`, shared with the
        chords' validation); ``None``: found where needed.
    length : (N,), optional
        The motions' lengths, mm (:func:`motion_lengths`), where the check has them.
    """
    from pkmcheck.curves import curves_from_motions
    from pkmcheck.planner.naivecam import merges, queued_timeline
    from pkmcheck.timing import effective_feeds

    n = len(motions)
    window = window or TIMING_WINDOW
    if n > window and merges(motions, dynamics):
        # the windows cut between the segments G64 Q merges the motions in
        in_windows = _queued_in_windows(motions, machine, dynamics, constant_feed_s, window,
                                        chains, length)
        if in_windows is not None:
            return in_windows
    if n > window:
        timed = ChunkedTiming(machine, dynamics, n, exact_stop=_exact_stop(motions, dynamics),
                              window=window)
        from pkmcheck.planner.chunks import motion_rows

        for at in range(0, n, window):
            timed.add(motion_rows(motions, at, at + window), last=at + window >= n)
        return timed.timing(constant_feed_s)
    curves = curves_from_motions(motions)
    feeds = effective_feeds(motions, machine.rapid_rate, curves.length)
    # in G64 Q the planner runs the segments the interpreter merges (planner/naivecam.py)
    timeline, queued = queued_timeline(motions, curves, dynamics, feeds, chains)
    parts = _TimedParts(machine, dynamics, n)
    if queued is None:
        parts.add(0, timeline, np.asarray(motions.line))
    else:  # the segments mapped back: the whole program one window of them
        _SegmentWindows(parts, queued, np.asarray(motions.line)).add(0, timeline)
    return parts.timing(timeline.model, timeline.total, constant_feed_s)


def _queued_in_windows(motions: Motions, machine: MachineDescription, dynamics: Dynamics,
                       constant_feed_s: float, window: int, chains: ProgramChains | None,
                       length: FloatArray | None) -> Timing | None:
    """:func:`timing_of` of a program G64 Q merges, timed in windows of about ``window``
    of the segments LinuxCNC queues (:mod:`pkmcheck.planner.chunks` on them, each window
    mapped back to the programmed motions as it is settled: :class:`_SegmentWindows`);
    ``None`` where no motion is merged (the motions' own windows then). Memory: the
    segments and their map (about 200 bytes a motion), and a window's planning."""
    from pkmcheck.planner.chunks import WindowPlanner, motion_rows
    from pkmcheck.planner.naivecam import queued_rows
    from pkmcheck.timing import effective_feeds

    n = len(motions)
    if length is None:
        length = motion_lengths(motions, window)
    # the chain points' requested speeds are these (their lengths count for G93 only)
    feeds = (chains.feed_mm_min if chains is not None
             else effective_feeds(motions, machine.rapid_rate, length))
    queued = queued_rows(motions, dynamics, feeds, chains)
    if queued is None:
        return None
    segments = queued.motions
    exact_stop = _exact_stop(segments, dynamics)
    parts = _TimedParts(machine, dynamics, n)
    # the map back to the motions made on the peaks' thread, while the first window is
    # planned
    known: FloatArray = length  # (the closure's, narrowed)
    mapped = _SegmentWindows(parts, lambda: queued.mapped(known), np.asarray(motions.line))
    planner = WindowPlanner(dynamics, machine.rapid_rate, exact_stop)
    rows = len(segments)
    # a window's peaks while the next is planned; the map first, while the first window
    # is planned (made by the first window's peaks, it held the planner up a window)
    with _InTurn(mapped.add_window, first=lambda: mapped.last_row) as peaks:
        for at in range(0, rows, window):
            for w in planner.plan(motion_rows(segments, at, at + window), window,
                                  last=at + window >= rows):
                # its timeline made on the peaks' thread (planner.chunks.TimedWindow)
                peaks.give(w)
    return parts.timing("exact_stop" if exact_stop else "blend", planner.total,
                        constant_feed_s)


class _InTurn:
    """``work(*args)`` for each :meth:`give`, in order, on a thread of its own: a settled
    window's timeline, its certified peaks and its mapping back to the motions (compiled
    passes and numpy's large operations, which let go of the GIL) while the planner
    settles the next; ``first()``, where given, runs on that thread before the first
    window's ``work``. At most one window waits, so the memory is about three windows';
    what ``work`` (or ``first``) raises is raised on leaving."""

    def __init__(self, work: Callable[..., None],
                 first: Callable[[], object] | None = None) -> None:
        import queue
        import threading

        self._work, self._first = work, first
        self._queue: queue.Queue[tuple[Any, ...] | None] = queue.Queue(maxsize=1)
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="pkmcheck-peaks", daemon=True)

    def __enter__(self) -> _InTurn:
        self._thread.start()
        return self

    def _run(self) -> None:
        from pkmcheck.process import yield_to_other_threads

        # the planner, on the caller's thread, ends last: it gets a core first
        yield_to_other_threads()
        if self._first is not None:
            try:
                self._first()
            except BaseException as exc:  # raised by __exit__, on the caller's thread
                self._error = exc
        while (args := self._queue.get()) is not None:
            if self._error is None:
                try:
                    self._work(*args)
                except BaseException as exc:  # raised by __exit__, on the caller's thread
                    self._error = exc

    def give(self, *args: Any) -> None:
        """The next window's arguments (waits while one is already waiting)."""
        if self._error is not None:
            raise self._error
        self._queue.put(args)

    def __exit__(self, *exc: object) -> None:
        self._queue.put(None)
        self._thread.join()
        if self._error is not None and exc[0] is None:
            raise self._error


class _SegmentWindows:
    """The timelines of consecutive windows of G64 Q's segments mapped back to the
    programmed motions (:class:`_TimedParts`): a window settles the motions whose every
    part runs in it or before; a motion whose halves run in two windows (an arc made two
    lines, its midpoint a window's last segment's end) takes the last segment of the
    window before, carried."""

    def __init__(self, parts: _TimedParts,
                 queued: NaiveCamSegments | Callable[[], NaiveCamSegments],
                 line: IntArray) -> None:
        self.parts, self.line = parts, line
        # the segments and their map, or what makes them (on the first window's add)
        self._queued = queued
        self._last_row: IntArray | None = None
        self.done = 0  # the programmed motions mapped so far
        self.carry: tuple[FloatArray, JointPeaks, FloatArray] | None = None

    @property
    def queued(self) -> NaiveCamSegments:
        """The segments and their map back to the motions."""
        if callable(self._queued):
            self._queued = self._queued()
        return self._queued

    @property
    def last_row(self) -> IntArray:
        """The segment each programmed motion's last part runs in."""
        if self._last_row is None:
            self._last_row = self.queued.last_rows()
        return self._last_row

    def add_window(self, window: TimedWindow) -> None:
        """:meth:`add` of a window of the segments."""
        self.add(window.first, window.timeline)

    def add(self, first: int, timeline: Timeline) -> None:
        """The timeline of the segments ``first …`` (the next ones)."""
        from pkmcheck.planner.joints import JointPeaks

        cruise, peaks, duration = self.parts.segment_values(timeline)
        base = first
        if self.carry is not None:  # the window before's last segment, in front
            c_cruise, c_peaks, c_duration = self.carry
            cruise = np.concatenate([c_cruise, cruise])
            duration = np.concatenate([c_duration, duration])
            peaks = JointPeaks(
                np.concatenate([c_peaks.peaks, peaks.peaks]),
                np.concatenate([c_peaks.windows, peaks.windows]),
                None if peaks.upper is None or c_peaks.upper is None
                else np.concatenate([c_peaks.upper, peaks.upper]))
            base -= 1
        end = first + timeline.motions
        settled = int(np.searchsorted(self.last_row, end, side="left"))
        m = np.arange(self.done, settled)
        if self.parts.per_motion:
            m_cruise, m_peaks, m_duration = self.queued.motion_values(m, base, cruise, peaks,
                                                                     duration)
            self.parts.add_motions(self.done, self.line[m], m_cruise, m_peaks, m_duration)
        else:  # the report keeps the motions over a limit only: of the segments over one
            over: BoolArray = ~np.all(np.isnan(peaks.windows), axis=1)
            m = m[self.queued.runs_in(m, over, base)]
            m_cruise, m_peaks, _ = self.queued.motion_values(m, base, cruise, peaks, duration)
            self.parts.add_hot(m, m_peaks, m_cruise, self.line[m])
        self.done = settled
        last = slice(cruise.size - 1, cruise.size)
        self.carry = (cruise[last], JointPeaks(peaks.peaks[last], peaks.windows[last],
                                               None if peaks.upper is None
                                               else peaks.upper[last]), duration[last])


def _exact_stop(motions: Motions, dynamics: Dynamics) -> bool:
    """Whether :func:`~pkmcheck.planner.model.plan_timeline` times ``motions`` in exact
    stop: every motion queued in G61.1, the start-up code's mode applied."""
    from pkmcheck.gcode.motions import PathControl
    from pkmcheck.planner.model import in_startup_mode

    mode = in_startup_mode(motions, dynamics).path_control()[0]
    return bool(np.all(mode == PathControl.EXACT_STOP))


class ChunkedTiming:
    """The report's ``timing`` of a program given in chunks of motions, in order
    (:meth:`add`), then :meth:`timing`: the planner run window by window
    (:class:`~pkmcheck.planner.chunks.WindowPlanner`), each window's peaks certified as
    it is settled.

    Parameters
    ----------
    machine, dynamics
        As :func:`timing_of`'s.
    motions
        The program's number of motions (whether the report lists them).
    exact_stop
        Whether the whole program is timed in exact stop (:func:`_exact_stop`).
    window
        About how many motions a window holds (``None``: :data:`TIMING_WINDOW`).
    """

    def __init__(self, machine: MachineDescription, dynamics: Dynamics, motions: int, *,
                 exact_stop: bool, window: int | None = None) -> None:
        from pkmcheck.planner.chunks import WindowPlanner

        self.window = window or TIMING_WINDOW
        self.planner = WindowPlanner(dynamics, machine.rapid_rate, exact_stop)
        self.parts = _TimedParts(machine, dynamics, motions)
        self.model = "exact_stop" if exact_stop else "blend"
        self.lines: list[IntArray] = []

    def add(self, motions: Motions, *, last: bool = False) -> None:
        """The next motions (``last``: the program's end; its ``final_dwell`` is the
        program's)."""
        self.lines.append(np.asarray(motions.line))
        held = np.concatenate(self.lines)
        used = 0
        for w in self.planner.plan(motions, self.window, last=last):
            n = w.motions
            self.parts.add(w.first, w.timeline, held[used:used + n])
            used += n
        self.lines = [held[used:]]

    def timing(self, constant_feed_s: float) -> Timing:
        """The report's ``timing`` (every motion added)."""
        return self.parts.timing(self.model, self.planner.total, constant_feed_s)


class PathModes:
    """The path control modes a program streamed in chunks queues its motions in (give
    it every chunk in order, :meth:`add`): whether :func:`~pkmcheck.planner.model.
    plan_timeline` times the whole program in exact stop, known before its motions are
    planned (:meth:`exact_stop`). Memory: the mode table's rows used."""

    def __init__(self) -> None:
        self.used: set[int] = set()
        self.table: tuple[PathMode, ...] = ()

    def add(self, motions: Motions) -> None:
        """One chunk (not kept)."""
        if not len(motions):
            return
        rows = [0] if motions.path is None else np.unique(motions.path).tolist()
        self.used.update(int(r) for r in rows)
        self.table = motions.path_modes  # a later chunk's table holds every earlier mode

    def _modes(self, dynamics: Dynamics) -> FloatArray:
        """``(K, 3)``: the modes used, ``(mode, P, Q)``, the start-up code's in place of
        the table's first row."""
        table = [list(map(float, m)) for m in self.table]
        if dynamics.startup_path is not None and table:
            table[0] = list(map(float, dynamics.startup_path))
        used: FloatArray = np.asarray(table, dtype=np.float64).reshape(-1, 3)[sorted(self.used)]
        return used

    def exact_stop(self, dynamics: Dynamics) -> bool:
        """Whether every motion is queued in G61.1 (the start-up code's mode in place of
        the table's first row, as :func:`_exact_stop` takes it)."""
        from pkmcheck.gcode.motions import PathControl

        modes = self._modes(dynamics)[:, 0]
        return bool(np.all(modes.astype(np.int8) == PathControl.EXACT_STOP))

    def merges(self, dynamics: Dynamics) -> bool:
        """Whether a motion may be queued in G64 with Q > 0, where LinuxCNC's canon
        merges moves (:func:`pkmcheck.planner.naivecam.merges`)."""
        from pkmcheck.gcode.motions import PathControl

        modes = self._modes(dynamics)
        return bool(np.any((modes[:, 0].astype(np.int8) == PathControl.CONTINUOUS)
                           & (modes[:, 2] > 0)))
