"""A timed program as pieces of constant tangential acceleration on exact curves.

The planner's answer, whatever its model (exact stop, G64 blends, dwells), is a
:class:`Timeline`: the curves the tool runs on (the program's motions, then any curve
the planner adds between them, such as a blend arc) and, in time order, the
:class:`Pieces` it runs along them. On a piece the tool runs a stretch ``[d_0, d_1]``
(mm of path) of one curve with speed ``v(τ) = v_0 + a·τ`` and constant tangential
acceleration ``a`` for ``τ ∈ [0, T]``; ``d_1 − d_0 = v_0 T + a T²/2``. The pieces need
not touch in time: a dwell is the gap between two of them.

Everything downstream of the planner (the joints' rates and their bounds, the cycle
time, the time-stamped trajectory) reads a timeline, never a model's own arrays.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pkmcheck.arrays import FloatArray, IntArray

if TYPE_CHECKING:
    from pkmcheck.curves import Curves
    from pkmcheck.gcode.motions import Motions
    from pkmcheck.kinematics.machine import Dynamics
    from pkmcheck.planner.profile import Plan

__all__ = ["DWELL_CYCLES", "HOLD_CYCLES", "Pieces", "Timeline", "task_dwells",
           "timeline_of_plan", "with_dwells"]


@dataclass(frozen=True)
class Pieces:
    """K pieces of constant tangential acceleration, in time order.

    Attributes
    ----------
    curve : (K,) int
        The curve each piece runs on (a row of :attr:`Timeline.curves`).
    motion : (K,) int
        The program's motion each piece is reported on (its line, its per-motion peaks).
    d0, d1 : (K,)
        The stretch of the curve's path the piece runs, mm from the curve's start
        (``d0 ≤ d1``).
    t0 : (K,)
        When the piece starts, s from the program's start.
    duration : (K,)
        How long it lasts, s (≥ 0).
    v0 : (K,)
        The tangential speed at its start, mm/s.
    a : (K,)
        Its tangential acceleration, mm/s²; 0 for a ramp of at most :data:`INSTANT_S`
        (of no duration, or of some 10⁻¹⁴ s between two speeds the planner meant
        equal). Such a ramp is an instant between two pieces, where the acceleration
        jumps (the certified peaks leave it out): the machine never runs at its ``a``, and
        given it, the certified joint peaks took ``a`` times the joints' velocity
        factor for one (on a chain of tangent lines cruising at 10 mm/s, 2,141 mm/s²
        where the joints' true acceleration is 0.07 mm/s²).
    """

    curve: IntArray
    motion: IntArray
    d0: FloatArray
    d1: FloatArray
    t0: FloatArray
    duration: FloatArray
    v0: FloatArray
    a: FloatArray

    def __len__(self) -> int:
        return int(self.curve.shape[0])

    @property
    def v1(self) -> FloatArray:
        """``(K,)`` the tangential speed at each piece's end, mm/s."""
        out: FloatArray = self.v0 + self.a * self.duration
        return out


@dataclass(frozen=True)
class Timeline:
    """A timed program: the curves run and the pieces run along them.

    Attributes
    ----------
    curves
        The program's N motions' curves first (row ``i`` is motion ``i``), then any the
        planner adds (blend arcs), machine mm.
    pieces
        The pieces, in time order.
    motions : int
        N, the program's motions.
    duration : (N,)
        Each motion's time in motion, s: the durations of its pieces (a blend arc counts
        where its pieces are reported; a dwell is in no motion's, it is the gap before
        the motion it precedes).
    total : float
        The program's cycle time, s (motions and dwells).
    model : str
        The planner model that made it (``exact_stop``, ``blend``...).
    """

    curves: Curves
    pieces: Pieces
    motions: int
    duration: FloatArray
    total: float
    model: str

    def at(self, m: IntArray, distance: FloatArray
           ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """When motion ``m`` is ``distance`` (mm) along its own curve, and its speed
        (mm/s) and tangential acceleration (mm/s²) there, each ``(K,)``: its pieces on
        its own curve inverted (three per motion, in order, as both models make them;
        ``d − d_0 = v_0 τ + a τ²/2``). At a piece's end the acceleration is the next
        piece's (a motion's end: its last piece's). A point a blend arc cuts off (the
        tool leaves the line before it) takes the instant the tool leaves it."""
        p = self.pieces
        own = np.flatnonzero(p.curve < self.motions).reshape(-1, 3)[m]  # (K, 3) rows
        d = np.clip(distance, p.d0[own[:, 0]], p.d1[own[:, 2]])
        j = np.minimum((d >= p.d1[own[:, 0]]).astype(np.int64)
                       + (d >= p.d1[own[:, 1]]), 2)
        k = own[np.arange(own.shape[0]), j]
        a, v0, x = p.a[k], p.v0[k], d - p.d0[k]
        with np.errstate(divide="ignore", invalid="ignore"):
            tau = np.where(a != 0, (np.sqrt(np.maximum(v0 * v0 + 2.0 * a * x, 0.0)) - v0) / a,
                           np.where(v0 > 0, x / v0, 0.0))
        tau = np.clip(np.nan_to_num(tau), 0.0, p.duration[k])
        return p.t0[k] + tau, v0 + a * tau, a

    def speed_at(self, t: FloatArray) -> FloatArray:
        """The path speed (mm/s) at instants ``t`` (s from the program's start), ``(K,)``:
        the piece running then (0 in a dwell and after the last piece)."""
        p = self.pieces
        k = np.clip(np.searchsorted(p.t0, t, side="right") - 1, 0, max(len(p) - 1, 0))
        tau = t - p.t0[k]
        inside = (tau >= 0) & (tau <= p.duration[k])
        out: FloatArray = np.where(inside, p.v0[k] + p.a[k] * tau, 0.0)
        return out


#: A trapezoid's ramp that lasts at most this long, s, is an instant
#: (:attr:`Pieces.a`): the planner's speeds meant equal come out a few roundings apart
#: (on the corpus up to 10⁻⁷ of them), ramps of at most 10⁻¹¹ s between them; a
#: nanosecond is a millionth of LinuxCNC's 1 ms servo period, whose loop sees such a
#: ramp's speed change as a step of ``a · 10⁻⁹`` mm/s.
INSTANT_S = 1e-9


def timeline_of_plan(plan: Plan, curves: Curves) -> Timeline:
    """The exact-stop profile as a timeline: three pieces per motion (accelerate,
    cruise, decelerate; a piece of no duration is kept, so that motion ``i``'s pieces
    are rows ``3i … 3i + 2``).

    Parameters
    ----------
    plan
        The exact-stop profiles (:func:`pkmcheck.planner.plan`).
    curves
        The motions' curves, machine mm.
    """
    n = plan.length.size
    m = np.repeat(np.arange(n), 3)
    v, a, tr, tc = plan.peak, plan.acceleration, plan.ramp, plan.cruise
    d_ramp = 0.5 * v * tr
    d = np.stack([np.zeros(n), d_ramp, d_ramp + v * tc, 2.0 * d_ramp + v * tc], axis=1)
    # the last stretch ends at the curve's length (the trapezoid's rounding aside)
    d[:, 3] = np.where(v > 0, plan.length, 0.0)
    d[:, 2] = np.minimum(d[:, 2], d[:, 3])
    t = plan.start[:, None] + np.stack([np.zeros(n), tr, tr + tc], axis=1)
    pieces = Pieces(
        curve=m, motion=m.copy(),
        d0=d[:, :3].ravel(), d1=d[:, 1:].ravel(),
        t0=t.ravel(),
        duration=np.stack([tr, tc, tr], axis=1).ravel(),
        v0=np.stack([np.zeros(n), v, v], axis=1).ravel(),
        # a ramp of at most an instant (a motion that does not move) carries no
        # acceleration
        a=np.stack([ramp_a := np.where(tr <= INSTANT_S, 0.0, a), np.zeros(n), -ramp_a],
                   axis=1).ravel(),
    )
    return Timeline(curves=curves, pieces=pieces, motions=n, duration=plan.duration,
                    total=plan.total, model="exact_stop")


#: What a dwell, or a command the task waits for the motion before, costs beyond its
#: time, in task cycles (``[TASK]CYCLE_TIME``): the task sees the motion before it
#: stopped at its next cycle, times the delay from then and sees it over at a cycle,
#: and sends the next motion (emctaskmain.cc). Measured against LinuxCNC's controller
#: with 10 ms cycles: a 0.3 s dwell between two motions took 0.324 s from the one's
#: stop to the other's start (tests/linuxcnc/test_timed.py); M5 then M3 between two
#: rapids left 27 ms.
DWELL_CYCLES = 2.5

#: What a command the task only waits for the motion before costs (a hold: an S word, a
#: message, an immediate output, an offset), in task cycles: the task sees the motion
#: stopped at its next cycle, issues the command and sends the next motion, with no
#: delay to time. Measured against LinuxCNC's controller with 10 ms cycles
#: (tests/linuxcnc/test_naivecam_timed.py): four such holds between G64 corners took
#: 4.114-4.134 s where 2.5 cycles each gave 4.147 s, five offsets' 4.253-4.273 s where
#: they gave 4.305 s; 1.8 cycles gives 4.119 s and 4.263 s.
HOLD_CYCLES = 1.8


def task_dwells(motions: Motions, dynamics: Dynamics) -> tuple[FloatArray | None, float]:
    """The gaps the task leaves before each motion (``(N,)``, or ``None`` without any)
    and after the last, s: each dwell's time and :data:`DWELL_CYCLES` task cycles, or
    for a command the task only waits for the motion before (a dwell of 0 s)
    :data:`HOLD_CYCLES`."""
    extra = DWELL_CYCLES * dynamics.task_cycle_s
    gaps = None
    if motions.dwell is not None:
        held = np.where(motions.dwell == 0.0, HOLD_CYCLES * dynamics.task_cycle_s, extra)
        gaps = np.where(np.isnan(motions.dwell), 0.0, motions.dwell + held)
    final = motions.final_dwell + extra if motions.final_dwell > 0 else 0.0
    return gaps, final


def with_dwells(timeline: Timeline, gaps: FloatArray | None, final: float) -> Timeline:
    """``timeline`` (its pieces back to back) with gaps (:func:`task_dwells`): each piece
    later by the gaps before its motion (``gaps (N,)``, s), the total by every gap and
    ``final`` (s, after the last motion). A dwell stops the motion before it, so no piece
    of another motion (a blend arc) falls in a gap."""
    from dataclasses import replace

    if gaps is None and not final:
        return timeline
    waited = np.cumsum(gaps) if gaps is not None else np.zeros(timeline.motions)
    pieces = replace(timeline.pieces, t0=timeline.pieces.t0 + waited[timeline.pieces.motion])
    extra = float(waited[-1]) if waited.size else 0.0
    return replace(timeline, pieces=pieces, total=timeline.total + extra + final)
