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
    from pkmcheck.planner.profile import Plan

__all__ = ["Pieces", "Timeline", "timeline_of_plan"]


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
        Its tangential acceleration, mm/s².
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
        Each motion's time, s: from the end of the previous motion's last piece to the end
        of its own (a blend arc counts where its pieces are reported; a dwell before a
        motion counts in the motion it precedes only if the model says so, see its
        module).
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
        a=np.stack([a, np.zeros(n), -a], axis=1).ravel(),
    )
    return Timeline(curves=curves, pieces=pieces, motions=n, duration=plan.duration,
                    total=plan.total, model="exact_stop")
