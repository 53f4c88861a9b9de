"""The feeds that keep every joint within its limits under LinuxCNC's planner (the
numeric core of ``pkmcheck optimize``, docs/optimize.md).

The program is timed whole, by the planner the report uses
(:func:`pkmcheck.planner.model.plan_timeline`: exact stop in G61/G61.1, the blend model
in G64, its blend arcs, the look-ahead's carried speeds, the tangent carry-through), and
its joints' peaks certified as the report certifies them. On a piece of a motion (a
stretch of its trapezoid, or of its blend arc), a joint's velocity is ``|g·T| v`` (``g``
the row of ``J⁻¹``, ``T`` the tangent, ``v`` the path speed): linear in the feed. Its
acceleration is ``v² TᵀHT + a g·T``: the ``v²`` terms scale with the square of the feed,
but the tangential acceleration ``a`` is the axes' limit (``[AXIS_*]``) whatever the
feed, and a G64 blend arc's radius is sized for its speed (``v²/a_n``), its normal
acceleration the same at any feed below the corner's own limit. So:

- a rapid runs at the axes' limits, not at a feed: a rapid over a joint's limit cannot
  be slowed by any F word;
- a feed move whose joint is over its acceleration limit when it crawls (every feed
  divided by :data:`CRAWL`: the ``v²`` terms of the lines gone, the ramps' ``a g·T`` and
  the blend arcs' normal acceleration left) cannot be made to hold either, nor one whose
  ramps take the joint to its limit already (the feed that would hold is below a crawl);
- every other violation is fixed by a lower feed: each violating motion's feed is scaled
  by ``limit / peak`` (velocity) or ``√((limit − A) / (peak − A))`` (acceleration, ``A``
  the crawling peak, what the feed does not change), less :data:`MARGIN`, and the whole
  program planned again, a few whole-array passes until no joint is over. A motion whose
  worst joint use is on its blend arc (by the rates evaluated on the arc and on the
  motion's own curve) has the factor applied to the arc's speed, which is the faster of
  its two motions' feeds: that caps the next motion too.

Only :func:`_timed` asks the planner model for anything. It plans the whole program at
every call (in G64 a motion's speeds depend on its neighbours, up to the look-ahead's
depth and on to the nearest stop), and certifies the joints' peaks of the motions whose
pieces changed only: a motion's certified peaks are a function of its own pieces and
curves (:func:`pkmcheck.planner.joints.certified_joint_peaks` decides each motion on its
own), so the others keep the figures they had, and the result is the report's
(:func:`pkmcheck.timed.timing_of`) for the whole program.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray

if TYPE_CHECKING:
    from pkmcheck.gcode.motions import Motions
    from pkmcheck.kinematics.machine import Dynamics, MachineDescription
    from pkmcheck.planner.naivecam import NaiveCamSegments
    from pkmcheck.planner.timeline import Timeline

__all__ = ["CRAWL", "MARGIN", "FeedPlan", "Timed", "changed_motions", "crawled", "lowered",
           "over", "plan_feeds", "use"]

#: What a violating motion's feed is scaled by beyond ``limit / peak``: the peaks are
#: evaluated at a few instants per piece (docs/timing.md: missed by at most 0.9 % on an
#: arc), and LinuxCNC's own peaks were within 1.6 % (velocity) and 3.3 % (acceleration)
#: of the model's in the measurements there; 2 % keeps the fixed feeds that far below.
MARGIN = 0.98
#: The factor a feed is divided by to find what no feed fixes (the ramps' ``a g·T``):
#: 1000 leaves ``v²`` terms a millionth of themselves.
CRAWL = 1000.0
#: Passes of slowing and re-timing (each pass fixes the velocity peaks exactly up to the
#: margin; the acceleration's estimate converges in two or three; in G64 a slowed motion
#: changes its neighbours' entry and exit speeds, which a pass or two more settles).
PASSES = 12


@dataclass(frozen=True)
class Timed:
    """What the planner model says of a program run at given feeds.

    Attributes
    ----------
    velocity, acceleration : (N, 3)
        Each motion's certified upper bound of ``|ρ̇|`` (mm/s) and ``|ρ̈|`` (mm/s²) of
        ρ_1, ρ_2, ρ_3, over its pieces and its blend arc after it (as the report counts
        them).
    attained : (N, 6)
        The attained peaks the report lists (velocities, then accelerations).
    duration : (N,)
        Each motion's time in motion, s (its blend arc's included).
    speed : (N,)
        Each motion's highest path speed on its own curve, mm/s (its cruise, or where a
        short move turns).
    total : float
        The cycle time, s (motions and dwells).
    timeline
        The planner's timeline (what :func:`changed_motions` compares), or ``None``.
    feeds : (N,), optional
        The feeds it was timed at, mm/min.
    queued
        Where G64 Q merges moves, the segments the timeline is of and their map back to
        the motions (:mod:`pkmcheck.planner.naivecam`; nothing reused, every segment
        certified); ``None`` where the timeline's rows are the motions.
    """

    velocity: FloatArray
    acceleration: FloatArray
    attained: FloatArray
    duration: FloatArray
    speed: FloatArray
    total: float
    timeline: Timeline | None = None
    feeds: FloatArray | None = None
    queued: NaiveCamSegments | None = None


def _limits(dynamics: Dynamics) -> FloatArray:
    """``(6,)``: the limits the report certifies against (velocities, accelerations),
    with its relative slack (a joint held exactly at its limit is not over)."""
    from pkmcheck.timed import LIMIT_SLACK

    lim = np.concatenate([np.asarray(dynamics.joint_max_velocity, dtype=np.float64),
                          np.asarray(dynamics.joint_max_acceleration, dtype=np.float64)])
    out: FloatArray = lim * (1 + LIMIT_SLACK)
    return out


def _pieces_of(timeline: Timeline, keep: BoolArray, unit: IntArray, units: int
               ) -> Timeline:
    """The timeline of the pieces ``keep`` alone, each reported on ``unit`` (a row of
    ``units``), in that order (the certification gathers per row)."""
    from pkmcheck.planner.timeline import Pieces, Timeline

    p = timeline.pieces
    k = np.flatnonzero(keep)
    k = k[np.argsort(unit[k], kind="stable")]
    pieces = Pieces(curve=p.curve[k], motion=unit[k], d0=p.d0[k], d1=p.d1[k], t0=p.t0[k],
                    duration=p.duration[k], v0=p.v0[k], a=p.a[k])
    return Timeline(curves=timeline.curves, pieces=pieces, motions=units,
                    duration=np.zeros(units), total=timeline.total, model=timeline.model)


def _certified(timeline: Timeline, machine: MachineDescription, dynamics: Dynamics,
               todo: BoolArray, *, report: bool = True) -> tuple[FloatArray, FloatArray]:
    """Upper bounds and attained peaks ``(N, 6)`` of the motions ``todo`` (zeros in the
    other rows), as the report computes them (its limits, its precision)."""
    from pkmcheck.planner.joints import UNDER_RTOL, certified_joint_peaks
    from pkmcheck.timed import PER_MOTION_MAX

    n = timeline.motions
    p = timeline.pieces
    sub = _pieces_of(timeline, todo[p.motion], p.motion, n)
    lim = _limits(dynamics)
    under = UNDER_RTOL if report and n <= PER_MOTION_MAX else None
    peaks = certified_joint_peaks(sub, machine, lim[:3], lim[3:], under_rtol=under)
    upper = peaks.upper if peaks.upper is not None else peaks.peaks
    return upper, peaks.peaks


def changed_motions(old: Timeline, new: Timeline) -> BoolArray:
    """``(N,)``: the motions whose pieces differ between two timelines of the same motions
    (their number, a stretch, duration, speed or acceleration, or the blend arc they run
    on); when each runs does not count (a motion's peaks do not depend on it)."""
    n = new.motions
    po, pn = old.pieces, new.pieces
    if old.motions != n or np.any(np.diff(po.motion) < 0) or np.any(np.diff(pn.motion) < 0):
        return np.ones(n, dtype=bool)  # (both models put the pieces in motion order)
    co = np.bincount(po.motion, minlength=n)
    cn = np.bincount(pn.motion, minlength=n)
    if np.array_equal(co, cn):  # the usual case: the same pieces' count everywhere
        rep = po.motion
        io = jn = np.arange(rep.size)
    else:
        so, sn = np.cumsum(co) - co, np.cumsum(cn) - cn
        m = np.flatnonzero(co == cn)
        count = cn[m]
        rep = np.repeat(m, count)
        local = np.arange(rep.size) - np.repeat(np.cumsum(count) - count, count)
        io, jn = so[rep] + local, sn[rep] + local
    ca, cb = po.curve[io], pn.curve[jn]
    same = ((po.d0[io] == pn.d0[jn]) & (po.d1[io] == pn.d1[jn])
            & (po.duration[io] == pn.duration[jn]) & (po.v0[io] == pn.v0[jn])
            & (po.a[io] == pn.a[jn]) & ((ca < n) == (cb < n)) & ((ca >= n) | (ca == cb)))
    # a blend arc is a curve the planner added: the same only if its geometry is
    arc = np.flatnonzero(same & (ca >= n))
    if arc.size:
        a, b = old.curves, new.curves
        geo = np.ones(arc.size, dtype=bool)
        for name in ("base", "lin", "ea", "eb", "r0", "dr", "phi0", "sweep", "length"):
            x, y = getattr(a, name)[ca[arc]], getattr(b, name)[cb[arc]]
            geo &= (x == y).reshape(arc.size, -1).all(axis=1)
        same[arc] = geo
    out: BoolArray = co != cn
    out |= np.bincount(rep[~same], minlength=n) > 0
    return out


def _timed(motions: Motions, machine: MachineDescription, dynamics: Dynamics,
           feeds: FloatArray, *, reuse: Timed | None = None, only: BoolArray | None = None
           ) -> Timed:
    """The planner model's joint peaks and durations of ``motions`` run at ``feeds``.

    The one place this module asks the planner: the whole program planned by the model
    the report uses (:func:`pkmcheck.planner.model.plan_timeline`), its joints' peaks
    certified as the report certifies them
    (:func:`pkmcheck.planner.joints.certified_joint_peaks`, with the report's limits and
    precision), so that a feed found to hold holds between the evaluated instants too and
    the report finds no joint over.

    Parameters
    ----------
    motions
        The interpreted motions, machine mm.
    machine
        The resolved machine (table origin and joint limits set).
    dynamics
        The controller's limits.
    feeds : (N,)
        Each motion's speed along its path, mm/min (rapids: the rapid rate, which the
        planner replaces by the axes' limit).
    reuse
        The same motions timed before (with their timeline): the motions whose pieces
        are unchanged keep its peaks, the others are certified again.
    only
        ``(N,)``: certify these motions only (zeros in the other rows), where ``reuse``
        is not given.
    """
    from pkmcheck.curves import curves_from_motions
    from pkmcheck.planner.naivecam import queued_timeline

    curves = curves_from_motions(motions)
    timeline, queued = queued_timeline(motions, curves, dynamics, feeds)
    n = timeline.motions  # the segments LinuxCNC queues (G64 Q merges moves)
    reused = reuse is not None and reuse.timeline is not None and reuse.queued is None
    if reuse is not None and reused and queued is None:
        assert reuse.timeline is not None
        todo = changed_motions(reuse.timeline, timeline)
    else:
        todo = (np.ones(n, dtype=bool) if only is None or queued is not None else only)
    upper, attained = _certified(timeline, machine, dynamics, todo)
    if reuse is not None and reused and queued is None:
        keep = ~todo
        upper[keep] = np.concatenate([reuse.velocity, reuse.acceleration], axis=1)[keep]
        attained[keep] = reuse.attained[keep]
    p = timeline.pieces
    own = p.curve < n
    speed = np.zeros(n)
    np.maximum.at(speed, p.motion[own], np.maximum(p.v0[own], p.v1[own]))
    if queued is not None:  # each programmed motion: the segments it runs in
        return Timed(queued.largest(upper[:, :3]), queued.largest(upper[:, 3:]),
                     queued.largest(attained), queued.durations(timeline.duration),
                     queued.largest(speed), timeline.total, timeline, feeds, queued)
    return Timed(upper[:, :3], upper[:, 3:], attained, timeline.duration, speed,
                 timeline.total, timeline, feeds)


@dataclass(frozen=True)
class FeedPlan:
    """The highest feeds that hold, and what no feed fixes.

    Attributes
    ----------
    programmed : (N,)
        Each motion's programmed speed along its path, mm/min
        (:func:`pkmcheck.timing.effective_feeds`).
    feedable : (N,) bool
        Feed moves (G1, G2/G3, splines with a feed) of some length: an F word sets their
        speed.
    allowed : (N,)
        The highest feed that keeps every joint of the motion within its limits, mm/min
        (``≤ programmed``; ``programmed`` where the motion holds already or where nothing
        holds).
    lossless : (N,)
        The feed below which the motion takes longer (``allowed``, or the speed a short
        move turns at before it reaches it), mm/min.
    stuck : (N,) bool
        Motions over a joint's limit at any feed: rapids, and moves whose ramps (or blend
        arcs) alone take a joint to its acceleration limit or beyond.
    before, after
        The program timed at ``programmed`` and at ``allowed``.
    crawl
        The program planned with every feed divided by :data:`CRAWL`, its peaks
        certified on the motions over a limit at their feeds (zeros in the other rows).
    """

    programmed: FloatArray
    feedable: BoolArray
    allowed: FloatArray
    lossless: FloatArray
    stuck: BoolArray
    before: Timed
    after: Timed
    crawl: Timed


def use(timed: Timed, dynamics: Dynamics) -> tuple[FloatArray, FloatArray]:
    """Each motion's joint use: peak over limit, ``(N, 3)`` for velocity and for
    acceleration (1 is a joint at its limit)."""
    return (timed.velocity / np.asarray(dynamics.joint_max_velocity),
            timed.acceleration / np.asarray(dynamics.joint_max_acceleration))


def over(timed: Timed, dynamics: Dynamics) -> BoolArray:
    """``(N,)``: the motions with a joint over a limit, as the report decides it (the
    certified upper bound over the limit and its slack)."""
    lim = _limits(dynamics)
    out: BoolArray = np.asarray((timed.velocity > lim[:3]).any(axis=1)
                                | (timed.acceleration > lim[3:]).any(axis=1))
    return out


def _factor(upper: FloatArray, crawl: FloatArray, dynamics: Dynamics) -> FloatArray:
    """``(K,)``: the factor a path speed must be multiplied by for the joints whose upper
    bounds are ``upper (K, 6)`` to hold (1 where they do; :data:`MARGIN` below the
    estimate elsewhere): velocity peaks scale linearly with the speed, the acceleration's
    beyond what it keeps crawling (``crawl (K, 6)``) quadratically."""
    lim_v = np.asarray(dynamics.joint_max_velocity)
    lim_a = np.asarray(dynamics.joint_max_acceleration)
    vel, acc = upper[:, :3], upper[:, 3:]
    lim = _limits(dynamics)
    with np.errstate(divide="ignore", invalid="ignore"):
        sv = np.where(vel > lim[:3], lim_v / vel, 1.0)
        fixed = np.minimum(crawl[:, 3:], acc)
        room = np.maximum(lim_a - fixed, 0.0)
        sa = np.where(acc > lim[3:], np.sqrt(room / np.maximum(acc - fixed, 1e-300)), 1.0)
    factor = np.minimum(sv, sa).min(axis=1)
    out: FloatArray = np.where(factor < 1.0, factor * MARGIN, 1.0)
    return out


#: Instants per piece at which :func:`_parts` evaluates the joints' rates (its ends and
#: middle; five, its quarters too, chose the same parts on the benchmark programs and the
#: 100,000-line walk, at 5/3 the cost): which part of a motion is over needs an estimate
#: only, the decision that a motion holds is the certified one.
_SAMPLES = 3


def _parts(timed: Timed, idx: IntArray, machine: MachineDescription
           ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """For motions ``idx``: their joints' ``|ρ̇|``, ``|ρ̈|`` ``(K, 6)`` evaluated on their
    own curves and on their blend arcs (zeros without one), and the arcs' highest
    speed (mm/s)."""
    from pkmcheck.planner.rates import rates_at

    assert timed.timeline is not None
    tl = timed.timeline
    n, p = tl.motions, tl.pieces
    row = np.full(n, -1)
    row[idx] = np.arange(idx.size)
    k = np.flatnonzero(row[p.motion] >= 0)
    kk = np.repeat(k, _SAMPLES)
    tau = (p.duration[k][:, None] * np.linspace(0.0, 1.0, _SAMPLES)).ravel()
    c = p.curve[kk]
    length = tl.curves.length[c]
    d = np.clip(p.d0[kk] + p.v0[kk] * tau + 0.5 * p.a[kk] * tau * tau, p.d0[kk], p.d1[kk])
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(length > 0, np.clip(d / length, 0.0, 1.0), 0.0)
    vel, acc = rates_at(tl.curves, machine, c, s, np.maximum(p.v0[kk] + p.a[kk] * tau, 0.0),
                        p.a[kk], length)
    values = np.abs(np.concatenate([vel, acc], axis=1)).reshape(k.size, _SAMPLES, 6)
    values = np.nan_to_num(values.max(axis=1), nan=np.inf)
    arc = p.curve[k] >= n
    out = np.zeros((2, idx.size, 6))
    np.maximum.at(out, (arc.astype(np.int64), row[p.motion[k]]), values)
    speed = np.zeros(idx.size)
    np.maximum.at(speed, row[p.motion[k[arc]]], np.maximum(p.v0[k[arc]], p.v1[k[arc]]))
    return out[0], out[1], speed


def lowered(motions: Motions, machine: MachineDescription, dynamics: Dynamics,
            timed: Timed, crawl: Timed, feeds: FloatArray, bad: BoolArray,
            feedable: BoolArray) -> tuple[FloatArray, BoolArray]:
    """The feeds ``(N,)`` that bring the motions ``bad`` under their limits by the
    estimate, and the motions no feed brings under (``(N,)`` bool).

    Each motion's factor (:func:`_factor`) is that of its worst joint use. Where that
    is on the motion's own curve, the motion is slowed by it from the speed it runs at
    (a feed above what its segment reaches changes nothing until it is below it). Where
    it is on its blend arc (by the rates evaluated on both, :func:`_parts`), the arc's
    speed times the factor caps both the motion and the next one (the arc runs at the
    faster of their two feeds); a blend arc into a rapid cannot be slowed. A motion
    whose factor puts it below a crawl cannot hold at any feed.

    Parameters
    ----------
    motions, machine, dynamics
        As :func:`_timed`'s.
    timed, crawl
        The program timed at ``feeds``, and crawling (:class:`FeedPlan`'s ``crawl``).
    feeds : (N,)
        The feeds it was timed at, mm/min.
    bad : (N,) bool
        The motions to bring under (feed moves over a limit).
    feedable : (N,) bool
        The feed moves.
    """
    out = feeds.copy()
    stuck = np.zeros(len(motions), dtype=bool)
    idx = np.flatnonzero(bad)
    if not idx.size:
        return out, stuck
    upper = np.concatenate([timed.velocity, timed.acceleration], axis=1)[idx]
    crawl_u = np.concatenate([crawl.velocity, crawl.acceleration], axis=1)[idx]
    factor = _factor(upper, crawl_u, dynamics)
    stuck[idx] = factor * CRAWL < 1.0  # a ramp (or a blend arc) at its limit already
    on_arc = np.zeros(idx.size, dtype=bool)
    arc_v = np.zeros(idx.size)
    tl = timed.timeline
    if tl is not None and timed.queued is None:  # (a merged timeline's rows are segments)
        has_arc = np.zeros(len(motions), dtype=bool)
        has_arc[tl.pieces.motion[tl.pieces.curve >= tl.motions]] = True
        split = np.flatnonzero(has_arc[idx])
        if split.size:  # which part is over: the motion's own curve or its blend arc
            own, arc, arc_v[split] = _parts(timed, idx[split], machine)
            worst = np.argmax(upper[split] / _limits(dynamics), axis=1)
            rows = np.arange(split.size)
            on_arc[split] = arc[rows, worst] > own[rows, worst]
    run = np.minimum(feeds[idx], timed.speed[idx] * 60.0)
    mine = ~on_arc
    out[idx[mine]] = np.minimum(out[idx[mine]], run[mine] * factor[mine])
    a = np.flatnonzero(on_arc)
    if a.size:
        cap = arc_v[a] * 60.0 * factor[a]
        out[idx[a]] = np.minimum(out[idx[a]], cap)
        nxt = idx[a] + 1
        ok = nxt < len(motions)
        ok[ok] &= feedable[nxt[ok]]
        np.minimum.at(out, nxt[ok], cap[ok])
        stuck[idx[a[~ok]]] = True
    return out, stuck


def plan_feeds(motions: Motions, machine: MachineDescription, dynamics: Dynamics
               ) -> FeedPlan:
    """The highest feed of every motion that keeps its joints within their limits.

    The whole program is timed once; then, a few passes, the motions over a limit are
    slowed (:func:`lowered`) and the whole program planned again, the motions whose
    pieces changed certified again (:func:`_timed`'s ``reuse``).

    Parameters
    ----------
    motions
        The interpreted motions, machine mm.
    machine
        The resolved machine.
    dynamics
        The controller's limits (joints' ``[JOINT_n]``, the planner's ``[TRAJ]`` and
        ``[AXIS_*]``).
    """
    from pkmcheck.curves import curves_from_motions
    from pkmcheck.gcode.motions import MotionKind
    from pkmcheck.timing import effective_feeds

    length = curves_from_motions(motions).length
    programmed = effective_feeds(motions, machine.rapid_rate, length)
    # (a block that moves nothing, G1 F3000 alone, makes a motion of no length)
    feedable = np.asarray(motions.kind != MotionKind.RAPID) & (programmed > 0) & (length > 0)
    before = _timed(motions, machine, dynamics, programmed)
    hot = over(before, dynamics)
    stuck = hot & ~feedable  # a rapid runs at the axes' limits, not at a feed
    # crawling: what the feed does not change, on the motions over a limit
    done = hot & feedable
    crawl = _timed(motions, machine, dynamics, programmed / CRAWL, only=done)
    feeds = programmed.copy()
    timed = before
    for _ in range(PASSES):  # a few passes, each planning the whole program again
        bad = over(timed, dynamics) & feedable & ~stuck
        if not bad.any():
            break
        if (bad & ~done).any():  # over now, within its limits at its feeds
            crawl = crawled(machine, dynamics, crawl, bad & ~done)
            done |= bad
        new, no = lowered(motions, machine, dynamics, timed, crawl, feeds, bad, feedable)
        stuck |= no
        if np.array_equal(new, feeds):
            break
        feeds = new
        timed = _timed(motions, machine, dynamics, feeds, reuse=timed)
    stuck |= over(timed, dynamics)  # not brought under in PASSES passes
    lossless = np.minimum(feeds, timed.speed * 60.0)
    return FeedPlan(programmed, feedable, feeds, lossless, stuck, before, timed, crawl)


def crawled(machine: MachineDescription, dynamics: Dynamics, crawl: Timed,
             need: BoolArray) -> Timed:
    """``crawl`` (the program planned crawling, :class:`FeedPlan`'s) with the motions
    ``need (N,)`` certified too."""
    assert crawl.timeline is not None
    if crawl.queued is not None:
        return crawl  # every segment is certified where G64 Q merges moves
    upper, attained = _certified(crawl.timeline, machine, dynamics, need)
    vel, acc, att = crawl.velocity.copy(), crawl.acceleration.copy(), crawl.attained.copy()
    vel[need], acc[need], att[need] = upper[need, :3], upper[need, 3:], attained[need]
    return replace(crawl, velocity=vel, acceleration=acc, attained=att)
