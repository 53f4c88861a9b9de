"""A program timed in windows of motions, to the bit the timeline of the whole program
(docs/timing.md, "Memory").

The planner's dependence across motions is bounded except for three running sums: the
look-ahead (:func:`pkmcheck.planner.lookahead.final_speeds`) and its forward pass read
the cumulative sum of ``2 a L`` over every segment before, and the start times the
cumulative sums of the segments' durations and of the dwells' gaps. A window is cut
after a motion that ends at rest with nothing carried into the next (its junction a
stop that gives up none of the next motion's acceleration: ``kink_reduce`` 0), so that

- the look-ahead of every segment up to the cut is settled inside the window: the cut's
  segment has no end speed to carry (``cap`` 0), so its key bounds every later key of
  the look-ahead's window minima (keys only grow along the chain) and nothing after it
  can lower a minimum before it;
- the junctions, the queue's ends (the next motion that moves, the task's holds), the
  rapid/feed switches of the motions up to the cut are those of the whole program: the
  window runs on past the cut to the next motion that moves;
- the next window starts at rest, as the whole program does there, with the same
  junction (a stop with no share of the acceleration given up).

The running sums carry across windows exactly: numpy's cumulative sums add in order,
so a window's sums started from the carried value are the whole program's bits. The
look-ahead's sum is carried by a lead segment the window is planned behind: of length
``P`` (the sum so far) at acceleration ``1/2``, ``2 · ½ · P = P`` exactly, stopping at
its end, its junction a stop like the cut's. A window is the whole program's when the
program has no such cut (it then grows until one comes or the program ends).

In exact stop (every motion in G61.1) every motion starts and ends at rest: the windows
are cut anywhere, and only the start times and the dwells carry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray

if TYPE_CHECKING:
    from pkmcheck.curves import Curves
    from pkmcheck.gcode.motions import Motions
    from pkmcheck.kinematics.machine import Dynamics
    from pkmcheck.planner.limits import SegmentLimits
    from pkmcheck.planner.timeline import Timeline

__all__ = ["LOOK_PAST", "TimedWindow", "WindowPlanner", "joined", "motion_rows"]

#: Motions a window is planned past its cut, at least: the junction after the cut and the
#: next motion that moves (further when zero-length motions come between).
LOOK_PAST = 8


class TimedWindow:
    """The timeline of the motions ``first … first + motions − 1`` of a program, its
    pieces' times from the program's start, as the whole program's timeline has them.

    The planner settles a window (its speeds, its times, what it carries into the next)
    before its timeline's curves and pieces are made: those are made where
    :attr:`timeline` is first read, which may be another thread's (the timing reads
    them on the thread that certifies the joints' peaks, while the planner settles the
    next window).

    Parameters
    ----------
    first
        The program's index of the window's first motion.
    motions
        How many motions the window settles (its timeline's ``motions``).
    timeline
        The window's timeline (its motions numbered from 0; its ``total`` not the
        program's), or what makes it (called once).
    """

    __slots__ = ("_make", "_timeline", "first", "motions")

    def __init__(self, first: int, motions: int,
                 timeline: Timeline | Callable[[], Timeline]) -> None:
        self.first, self.motions = first, motions
        self._timeline: Timeline | None = None
        self._make: Callable[[], Timeline] | None = None
        if callable(timeline):
            self._make = timeline
        else:
            self._timeline = timeline

    @property
    def timeline(self) -> Timeline:
        """The window's timeline (made on the first read, what made it then let go)."""
        if self._timeline is None:
            assert self._make is not None
            self._timeline, self._make = self._make(), None
        return self._timeline


@dataclass
class WindowPlanner:
    """The planner model of a whole program (:func:`pkmcheck.planner.model.
    plan_timeline`) run window by window: give it the program's motions in order
    (:meth:`plan`), each call answering the windows it could settle.

    Parameters
    ----------
    dynamics
        The controller's limits.
    rapid_rate
        The machine's rapid rate, mm/min (:func:`pkmcheck.timing.effective_feeds`).
    exact_stop
        Whether the whole program is in exact stop (every motion queued in G61.1, the
        start-up mode applied): :func:`~pkmcheck.planner.model.plan_timeline`'s choice
        of model, which is the whole program's.
    """

    dynamics: Dynamics
    rapid_rate: float
    exact_stop: bool
    #: the look-ahead's Σ 2aL, the gaps' and the durations' sums so far (segments)
    _lead: float = 0.0
    _gaps: float = 0.0
    _durations: float = 0.0
    _first: int = 0  # the program's index of the first motion not yet planned
    _last_time: float = 0.0  # the last piece's end (its segment's start + duration)
    _any: bool = False
    _final_dwell: float = 0.0
    _size: int = 0  # motions a window is planned on (doubled while no cut comes)
    _pending: list[Motions] = field(default_factory=list)

    def plan(self, motions: Motions, window: int, *, last: bool) -> list[TimedWindow]:
        """The windows settled once ``motions`` (the next ones, in order) are added: cut
        after about ``window`` motions each; with ``last`` (the program's end reached)
        every motion is settled."""
        if len(motions):
            self._pending.append(motions)
        if last:
            self._final_dwell = motions.final_dwell
        out: list[TimedWindow] = []
        look = 0 if self.exact_stop else LOOK_PAST
        self._size = max(self._size, window + look)
        while self._pending:
            held = sum(len(p) for p in self._pending)
            if held < self._size and not last:
                break
            buffered = joined(self._pending)
            n = len(buffered)
            take = min(n, self._size)
            part = buffered if take == n else motion_rows(buffered, 0, take)
            settled = self._window(part, min(self._size - look, take),
                                   last=last and take == n)
            if settled is None:
                # no cut: a window twice as long (once as many motions are held), so that
                # a program without cuts is planned a bounded number of times over
                self._pending = [buffered]
                self._size *= 2
                continue
            out.append(settled)
            kept = settled.motions
            self._first += kept
            self._pending = [] if kept == n else [motion_rows(buffered, kept, n)]
            self._size = window + look
        return out

    @property
    def total(self) -> float:
        """The program's cycle time once every motion is planned, s (the whole
        timeline's ``total``, to the bit)."""
        if self.exact_stop:
            # Plan.total, then with_dwells' gaps and final dwell
            return self._last_time + self._gaps + self._final_dwell_gap()
        if not self._any:
            return self._final_dwell_gap()
        return self._last_time + self._final_dwell_gap()

    def _final_dwell_gap(self) -> float:
        from pkmcheck.planner.timeline import DWELL_CYCLES

        extra = DWELL_CYCLES * self.dynamics.task_cycle_s
        return self._final_dwell + extra if self._final_dwell > 0 else 0.0

    def _window(self, motions: Motions, window: int, *, last: bool) -> TimedWindow | None:
        """The timeline of ``motions``' first motions up to the last cut at most
        ``window`` in (all of them with ``last``), or ``None`` without a cut."""
        from pkmcheck.curves import curves_from_motions
        from pkmcheck.timing import effective_feeds

        if self.dynamics.startup_path is not None:
            motions = replace(motions, path_modes=(self.dynamics.startup_path,
                                                   *motions.path_modes[1:]))
        curves = curves_from_motions(motions)
        feeds = effective_feeds(motions, self.rapid_rate, curves.length)
        if self.exact_stop:
            return self._exact_stop(motions, curves, feeds)
        return self._blended(motions, curves, feeds, window, last=last)

    def _gap_sums(self, gaps: FloatArray) -> FloatArray:
        """The whole program's ``cumsum`` of the gaps at ``gaps`` (the next ones)."""
        run = np.cumsum(np.concatenate([[self._gaps], gaps]))[1:]
        if run.size:
            self._gaps = float(run[-1])
        out: FloatArray = run
        return out

    def _starts(self, durations: FloatArray) -> FloatArray:
        """The whole program's ``[0, cumsum(durations)[:-1]]`` at ``durations``."""
        run = np.cumsum(np.concatenate([[self._durations], durations]))
        self._durations = float(run[-1])
        out: FloatArray = run[:-1]
        return out

    def _exact_stop(self, motions: Motions, curves: Curves, feeds: FloatArray
                    ) -> TimedWindow:
        from pkmcheck.planner.profile import plan
        from pkmcheck.planner.timeline import task_dwells, timeline_of_plan

        profile = plan(motions, curves, self.dynamics, feeds)
        profile = replace(profile, start=self._starts(profile.duration))
        timeline = timeline_of_plan(profile, curves)
        gaps, _ = task_dwells(motions, self.dynamics)
        waited = self._gap_sums(gaps if gaps is not None else np.zeros(len(motions)))
        pieces = replace(timeline.pieces, t0=timeline.pieces.t0 + waited[timeline.pieces.motion])
        if len(motions):
            self._last_time = float(profile.start[-1] + profile.duration[-1])
        first = self._first
        return TimedWindow(first, timeline.motions, replace(timeline, pieces=pieces))

    def _blended(self, motions: Motions, curves: Curves, feeds: FloatArray, window: int,
                 *, last: bool) -> TimedWindow | None:
        from pkmcheck.gcode.motions import MotionKind, PathControl
        from pkmcheck.planner.blend import STOP
        from pkmcheck.planner.chain import BlendedChain, _queue_ends, blend_chain
        from pkmcheck.planner.limits import segment_limits
        from pkmcheck.planner.timeline import task_dwells

        # the arrays blended_motions hands blend_chain, behind the lead segment
        n = len(motions)
        lim = segment_limits(motions, curves, self.dynamics, feeds)
        mode, p, _ = motions.path_control()
        g64 = mode == PathControl.CONTINUOUS
        g61 = mode == PathControl.EXACT_PATH
        moving = curves.length > 0
        ends = _queue_ends(moving, None if motions.dwell is None else ~np.isnan(motions.dwell))
        rapid = np.asarray(motions.kind == MotionKind.RAPID)
        switch = np.concatenate([rapid[:-1] != rapid[1:], [False]])
        straight = rapid | (motions.kind == MotionKind.LINE)
        gaps, final = task_dwells(motions, self.dynamics)
        gap = np.zeros(n) if gaps is None else gaps
        no = np.zeros(1, bool)
        chain = blend_chain(
            _behind_lead(curves, self._lead), _lead_flag(np.asarray(straight), True),
            _lead_flag(np.asarray(~straight), False), _lead(lim.requested, 1.0),
            _lead(lim.maxvel, 1.0), _lead(lim.acceleration, 0.5), _lead(p, 0.0),
            np.concatenate([no, g64 & ~ends & ~switch]), np.concatenate([no, g64 & ends]),
            self.dynamics, dwell=_lead(gap, 0.0), final_dwell=final,
            max_feed_scale=self.dynamics.max_feed_override,
            exact_path=np.concatenate([no, g61 & ~ends & ~switch]),
            limits=_limits_behind_lead(lim), unfinalized=np.concatenate([no, ends]))
        # the last motion settled: the program's last, or the last cut within `window`:
        # a motion that moves and stops at its end giving up nothing of the next one's
        # acceleration, a motion that moves after it in the window
        if last:
            cut = n - 1
        else:
            junction = chain.blends  # junction i + 1 follows motion i (0: the lead's)
            stops = np.concatenate([(junction.kind[1:] == STOP)
                                    & (junction.kink_reduce[1:] == 0.0), [False]])
            later = np.flatnonzero(moving)
            if not later.size:
                return None
            ok = stops & moving & (np.arange(n) < later[-1])
            ok[window:] = False
            at = np.flatnonzero(ok)
            if not at.size:
                return None
            cut = int(at[-1])
        # the segments of the motions up to the cut (the lead's, segment 0, left out)
        end = int(np.searchsorted(chain.owner, cut + 2, side="left"))
        w = 2.0 * chain.acceleration[:end] * chain.length[:end]
        self._lead = float(np.cumsum(w)[-1])
        seg = slice(1, end)
        line = chain.curve[seg] <= n  # the motions' own curves (row 0 the lead's)
        seg_gap = np.where(line, _lead(gap, 0.0)[np.minimum(chain.curve[seg], n)], 0.0)
        start = self._gap_sums(seg_gap) + self._starts(chain.duration[seg])
        self._any = self._any or end > 1
        if end > 1:
            self._last_time = float(start[-1] + chain.duration[end - 1])

        def timeline() -> Timeline:
            """The kept segments' timeline (what the window carries is settled above)."""
            kept_curves, curve = _kept_curves(chain.curves, chain.curve[seg], cut + 1)
            kept = BlendedChain(chain.blends, kept_curves, curve, chain.owner[seg] - 1,
                                chain.offset[seg], chain.length[seg],
                                chain.acceleration[seg], chain.target[seg],
                                chain.v_start[seg], chain.v_end[seg], chain.peak[seg],
                                chain.duration[seg], start, cut + 1)
            return kept.timeline("blend")

        return TimedWindow(self._first, cut + 1, timeline)


def _lead(x: FloatArray, value: float) -> FloatArray:
    """``x (N,)`` behind the lead segment's ``value``."""
    out: FloatArray = np.concatenate([[value], x])
    return out


def _lead_flag(x: BoolArray, value: bool) -> BoolArray:
    """``x (N,) bool`` behind the lead segment's ``value``."""
    out: BoolArray = np.concatenate([[value], x]).astype(bool)
    return out


def _behind_lead(curves: Curves, lead: float) -> Curves:
    """``curves`` behind the lead segment: a straight line of length ``lead`` (mm) along
    X from the origin (``lead`` is the carried sum; the line only carries it)."""
    # the lead's own values; the spline columns' (c1, c2, weights) a copy of the first
    # motion's row, which the lead, no spline, never reads
    first: dict[str, Any] = {"base": 0.0, "lin": 0.0, "ea": 0.0, "eb": 0.0, "r0": 0.0,
                             "dr": 0.0, "phi0": 0.0, "sweep": 0.0, "length": lead,
                             "is_arc": False, "spline": False}

    def behind(name: str, column: np.ndarray[Any, Any]) -> Any:
        """``column`` behind the lead's row (a copy of the column, no gather)."""
        out = np.empty((len(column) + 1, *column.shape[1:]), dtype=column.dtype)
        out[0] = first[name] if name in first else (column[0] if len(column) else np.nan)
        out[1:] = column
        return out

    out = curves.with_columns(behind)
    out.lin[0, 0] = lead
    return out


def _limits_behind_lead(lim: SegmentLimits) -> SegmentLimits:
    """``lim`` behind the lead segment's (a straight move: its arc columns 0)."""
    def opt(x: FloatArray | None) -> FloatArray | None:
        return None if x is None else _lead(x, 0.0)

    return replace(lim, velocity=_lead(lim.velocity, 1.0),
                   acceleration=_lead(lim.acceleration, 0.5),
                   requested=_lead(lim.requested, 1.0), arc=_lead_flag(lim.arc, False),
                   maxvel=_lead(lim.maxvel, 1.0), overall=opt(lim.overall),
                   arc_maxvel=opt(lim.arc_maxvel), arc_radius=opt(lim.arc_radius))


def _kept_curves(curves: Curves, curve: IntArray, motions: int) -> tuple[Curves, IntArray]:
    """The curves of the kept segments (their ``curve`` rows of the window's ``curves``,
    the lead's row 0 and the motions' rows 1 … first): the ``motions`` motions' own
    curves, then the blend arcs among them, and the segments' rows in those."""

    arcs = curve[curve > motions]
    if np.any(arcs[1:] <= arcs[:-1]):  # the blend arcs' rows come in order, each once
        arcs = np.unique(arcs)
    rows = np.concatenate([np.arange(1, motions + 1), arcs])
    where = np.zeros(len(curves), dtype=np.int64)
    where[rows] = np.arange(rows.size)
    out: IntArray = where[curve]

    # ``rows``' rows: the motions' a slice, the blend arcs' taken (no gather of them all)
    return curves.with_columns(lambda _name, column: np.concatenate(
        [column[1:motions + 1], np.take(column, arcs, axis=0)])), out


#: What a motion's row of an optional column holds where a part of the program has no
#: such column (:class:`~pkmcheck.gcode.motions.Motions`' own conventions).
_ABSENT: dict[str, float] = {"xy_rotation": 0.0, "control": np.nan, "weights": np.nan,
                             "path": 0, "dwell": np.nan, "segment_flush": False}


def motion_rows(motions: Motions, start: int, stop: int) -> Motions:
    """Motions ``start … stop − 1`` of ``motions`` (views of its columns, no copy; the
    call sites dropped: the timing does not read them)."""
    from dataclasses import fields

    n = len(motions)
    cut: dict[str, Any] = {
        f.name: getattr(motions, f.name)[start:stop] for f in fields(motions)
        if isinstance(getattr(motions, f.name), np.ndarray)
        and getattr(motions, f.name).shape[:1] == (n,) and f.name != "call_site"}
    return replace(motions, call_site=None, call_stacks=((),), **cut)


def joined(parts: list[Motions]) -> Motions:
    """The motions of ``parts`` (consecutive chunks of one program), one after the other
    (call sites dropped; the last part's mode table and final dwell, which hold the
    earlier ones')."""
    from dataclasses import fields

    if len(parts) == 1:
        return parts[0]
    last = parts[-1]
    out: dict[str, Any] = {}
    for f in fields(last):
        values = [getattr(p, f.name) for p in parts]
        if f.name in _ABSENT:
            given = [v for v in values if v is not None]
            if not given:
                continue
            shape, dtype = given[0].shape[1:], given[0].dtype
            out[f.name] = np.concatenate([
                v if v is not None else np.full((len(p), *shape), _ABSENT[f.name], dtype)
                for p, v in zip(parts, values, strict=True)])
        elif isinstance(values[-1], np.ndarray) and f.name != "call_site":
            out[f.name] = np.concatenate(values)
    return replace(last, call_site=None, call_stacks=((),), **out)
