"""The feeds that keep every joint within its limits under LinuxCNC's planner (the
numeric core of ``pkmcheck optimize``, docs/optimize.md).

Per motion, with the planner's trapezoid (:mod:`pkmcheck.planner`), a joint's velocity
peak is ``|g·T| v`` (``g`` the row of ``J⁻¹``, ``T`` the tangent, ``v`` the cruise speed):
linear in the feed. Its acceleration peak is ``|v² TᵀHT + a g·T|`` on the ramps and
``v² |TᵀHT + ...|`` while cruising: the ``v²`` terms scale with the square of the feed,
but the ramp's tangential acceleration ``a`` is the axes' limit (``[AXIS_*]``) whatever
the feed. So:

- a rapid runs at the axes' limits, not at a feed: a rapid over a joint's limit cannot
  be slowed by any F word;
- a feed move whose joint is over its acceleration limit when it crawls (every feed
  divided by :data:`CRAWL`: the ``v²`` terms gone, the ramp's ``a g·T`` left) cannot be
  made to hold either, nor one whose ramps take the joint to its limit already (the
  feed that would hold is below a crawl);
- every other violation is fixed by a lower feed: each violating motion's feed is scaled
  by ``limit / peak`` (velocity) or ``√((limit − A) / (peak − A))`` (acceleration, ``A``
  the crawling peak, what the feed does not change), less :data:`MARGIN`, and the
  motions still over re-timed, a few whole-array passes until no joint is over.

Only :func:`_timed` asks the planner model for anything (the integrator's seam: a model
with blends is reached by re-pointing it). The motions over a limit are timed as a
program of their own (:func:`subset`), which in exact stop, where a motion's profile
and peaks are its own, gives the same figures for a fraction of the cost; with blends
the passes would be estimates, and :func:`pkmcheck.optimize.optimize` would have to time
the whole result.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray

if TYPE_CHECKING:
    from pkmcheck.gcode.motions import Motions
    from pkmcheck.kinematics.machine import Dynamics, MachineDescription

__all__ = ["CRAWL", "MARGIN", "FeedPlan", "Timed", "over", "plan_feeds", "slow_down", "subset",
           "use", "with_rows"]

#: What a violating motion's feed is scaled by beyond ``limit / peak``: the peaks are
#: evaluated at a few instants per piece (docs/timing.md: missed by at most 0.9 % on an
#: arc), and LinuxCNC's own peaks were within 1.6 % (velocity) and 3.3 % (acceleration)
#: of the model's in the measurements there; 2 % keeps the fixed feeds that far below.
MARGIN = 0.98
#: The factor a feed is divided by to find what no feed fixes (the ramps' ``a g·T``):
#: 1000 leaves ``v²`` terms a millionth of themselves.
CRAWL = 1000.0
#: Passes of slowing and re-timing (each pass fixes the velocity peaks exactly up to the
#: margin; the acceleration's estimate converges in two or three).
PASSES = 12
#: Relative slack before a joint counts as over its limit, as the report's timing has it
#: (a joint held exactly at its limit by the planner is not over).
_SLACK = 1e-9


@dataclass(frozen=True)
class Timed:
    """What the planner model says of a program run at given feeds.

    Attributes
    ----------
    velocity, acceleration : (N, 3)
        Each motion's largest ``|ρ̇|`` (mm/s) and ``|ρ̈|`` (mm/s²) of ρ_1, ρ_2, ρ_3.
    duration : (N,)
        Each motion's time, s.
    speed : (N,)
        Each motion's highest path speed, mm/s (its cruise, or where a short move turns).
    """

    velocity: FloatArray
    acceleration: FloatArray
    duration: FloatArray
    speed: FloatArray

    @property
    def total(self) -> float:
        """The cycle time, s."""
        return float(self.duration.sum())


def _timed(motions: Motions, machine: MachineDescription, dynamics: Dynamics,
           feeds: FloatArray) -> Timed:
    """The planner model's joint peaks and durations of ``motions`` run at ``feeds``.

    The one place this module asks the planner (exact stop: :func:`pkmcheck.planner.plan`,
    and the certified upper bounds of
    :func:`pkmcheck.planner.joints.certified_joint_peaks`, so that a feed found to hold
    holds between the evaluated instants too).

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
    """
    from pkmcheck.curves import curves_from_motions
    from pkmcheck.planner import plan
    from pkmcheck.planner.joints import certified_joint_peaks
    from pkmcheck.planner.timeline import timeline_of_plan

    curves = curves_from_motions(motions)
    profile = plan(motions, curves, dynamics, feeds)
    peaks = certified_joint_peaks(timeline_of_plan(profile, curves), machine,
                                  np.asarray(dynamics.joint_max_velocity),
                                  np.asarray(dynamics.joint_max_acceleration))
    bounds = peaks.upper if peaks.upper is not None else peaks.peaks
    return Timed(bounds[:, :3], bounds[:, 3:], profile.duration, profile.peak)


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
        Motions over a joint's limit at any feed: rapids, and moves whose ramps alone
        take a joint to its acceleration limit or beyond.
    before, after
        The program timed at ``programmed`` and at ``allowed``.
    crawl
        The motions over an acceleration limit at their feeds timed with every feed
        divided by :data:`CRAWL` (zeros in the other rows).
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
    """``(N,)``: the motions with a joint over a limit (beyond :data:`_SLACK`)."""
    uv, ua = use(timed, dynamics)
    out: BoolArray = np.asarray((uv > 1 + _SLACK).any(axis=1) | (ua > 1 + _SLACK).any(axis=1))
    return out


def slow_down(timed: Timed, crawl: Timed, dynamics: Dynamics) -> FloatArray:
    """``(N,)``: the factor each motion's path speed must be multiplied by for its joints
    to hold (1 where they do; :data:`MARGIN` below the estimate elsewhere): velocity
    peaks scale linearly with the speed, the acceleration's beyond what it keeps at a
    crawl quadratically."""
    lim_v = np.asarray(dynamics.joint_max_velocity)
    lim_a = np.asarray(dynamics.joint_max_acceleration)
    with np.errstate(divide="ignore", invalid="ignore"):
        sv = np.where(timed.velocity > lim_v, lim_v / timed.velocity, 1.0)
        fixed = np.minimum(crawl.acceleration, timed.acceleration)
        room = np.maximum(lim_a - fixed, 0.0)
        sa = np.where(timed.acceleration > lim_a,
                      np.sqrt(room / np.maximum(timed.acceleration - fixed, 1e-300)), 1.0)
    factor = np.minimum(sv, sa).min(axis=1)
    out: FloatArray = np.where(factor < 1.0, factor * MARGIN, 1.0)
    return out


def subset(motions: Motions, idx: IntArray) -> Motions:
    """The motions ``idx`` as a program of their own (every per-motion column taken)."""
    from dataclasses import fields, replace

    cut = {f.name: getattr(motions, f.name)[idx] for f in fields(motions)
           if isinstance(getattr(motions, f.name), np.ndarray)}
    return replace(motions, **cut)


def _rows(timed: Timed, idx: IntArray) -> Timed:
    return Timed(timed.velocity[idx], timed.acceleration[idx], timed.duration[idx],
                 timed.speed[idx])


def with_rows(timed: Timed, idx: IntArray, part: Timed) -> Timed:
    """``timed`` with rows ``idx`` replaced by ``part``'s."""
    out = Timed(timed.velocity.copy(), timed.acceleration.copy(), timed.duration.copy(),
                timed.speed.copy())
    out.velocity[idx], out.acceleration[idx] = part.velocity, part.acceleration
    out.duration[idx], out.speed[idx] = part.duration, part.speed
    return out


def plan_feeds(motions: Motions, machine: MachineDescription, dynamics: Dynamics
               ) -> FeedPlan:
    """The highest feed of every motion that keeps its joints within their limits.

    The whole program is timed once; the motions over a limit are then timed as a
    program of their own, crawling and at each pass's feeds (in exact stop a motion's
    profile and peaks are its own: the same figures, for the few motions that need
    them); :func:`pkmcheck.optimize.optimize` times the whole result again.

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
    hot = np.flatnonzero(over(before, dynamics))
    stuck = np.zeros(len(motions), dtype=bool)
    stuck[hot] = ~feedable[hot]  # a rapid runs at the axes' limits, not at a feed
    hot = hot[feedable[hot]]
    zero = np.zeros((len(motions), 3))
    crawl = Timed(zero, zero.copy(), np.zeros(len(motions)), np.zeros(len(motions)))
    feeds = programmed.copy()
    timed = before
    if hot.size:
        part = subset(motions, hot)
        # crawling: the motions over an acceleration limit (elsewhere what a crawl keeps
        # is taken as 0, the acceleration all the feed's)
        fast = np.flatnonzero((use(before, dynamics)[1][hot] > 1 + _SLACK).any(axis=1))
        crawling = _rows(crawl, hot)
        if fast.size:
            crawling = with_rows(crawling, fast, _timed(
                subset(part, fast), machine, dynamics, programmed[hot[fast]] / CRAWL))
        crawl = with_rows(crawl, hot, crawling)
        stuck_hot = over(crawling, dynamics)
        sub_feeds = programmed[hot].copy()
        sub = _rows(before, hot)
        for _ in range(PASSES):  # a few passes, each re-timing the motions still over
            factor = slow_down(sub, crawling, dynamics)
            # a ramp at its joint's limit already: the feed that holds tends to 0
            stuck_hot |= factor * CRAWL < 1.0
            todo = np.flatnonzero(~stuck_hot & (factor < 1.0))
            if not todo.size:
                break
            # from the speed the motion runs at: a feed above its segment's limit
            # changes nothing until it is below it
            run = np.minimum(sub_feeds[todo], sub.speed[todo] * 60.0)
            sub_feeds[todo] = run * factor[todo]
            sub = with_rows(sub, todo, _timed(subset(part, todo), machine, dynamics,
                                                 sub_feeds[todo]))
        stuck_hot |= over(sub, dynamics)  # not brought under in PASSES passes
        stuck[hot] = stuck_hot
        feeds[hot] = sub_feeds
        timed = with_rows(before, hot, sub)
    lossless = np.minimum(feeds, timed.speed * 60.0)
    return FeedPlan(programmed, feedable, feeds, lossless, stuck, before, timed, crawl)
