"""Exact-stop trapezoidal profiles of every motion, vectorised over motions.

Each motion starts and ends at rest (G61, exact stop: LinuxCNC's ``TC_TERM_COND_STOP``)
and runs the planner's trapezoid: it accelerates at its tangential limit ``a`` to its
velocity ``v``, cruises, and decelerates at ``a`` to stop at its end; a segment too short
to reach ``v`` turns at ``√(a·L)``. Three pieces per motion, each with a constant
tangential acceleration ``+a``, ``0``, ``−a``.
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
    from pkmcheck.planner.limits import SegmentLimits

__all__ = ["Plan", "plan"]


@dataclass(frozen=True)
class Plan:
    """Every motion's speed profile.

    Attributes
    ----------
    length : (N,)
        Path length, mm.
    peak : (N,)
        The highest tangential speed reached, mm/s.
    acceleration : (N,)
        The tangential acceleration of the ramps, mm/s².
    ramp : (N,)
        Duration of each ramp (accelerating, and again decelerating), s.
    cruise : (N,)
        Duration at ``peak``, s.
    start : (N,)
        When the motion begins, s from the program's start.
    limits
        The segment limits the profile obeys.
    """

    length: FloatArray
    peak: FloatArray
    acceleration: FloatArray
    ramp: FloatArray
    cruise: FloatArray
    start: FloatArray
    limits: SegmentLimits

    @property
    def duration(self) -> FloatArray:
        """Every motion's duration, s, ``(N,)``."""
        out: FloatArray = 2.0 * self.ramp + self.cruise
        return out

    def at(self, m: IntArray, distance: FloatArray
           ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """When motion ``m`` is ``distance`` (mm) along its path, and its speed (mm/s)
        and tangential acceleration (mm/s²) there, each ``(K,)``: the trapezoid inverted
        (``t = √(2d/a)`` on the ramp up, ``d/v`` plus the ramp while cruising, the
        duration minus ``√(2(L − d)/a)`` on the ramp down). At a piece's end the
        acceleration is the next piece's (a motion's end, at rest: its deceleration)."""
        a, v = self.acceleration[m], self.peak[m]
        tr, tc, length = self.ramp[m], self.cruise[m], self.length[m]
        d = np.clip(distance, 0.0, length)
        d_ramp = 0.5 * v * tr
        with np.errstate(divide="ignore", invalid="ignore"):
            up = np.sqrt(2.0 * d / a)
            flat = tr + (d - d_ramp) / v
            down = 2.0 * tr + tc - np.sqrt(2.0 * np.maximum(length - d, 0.0) / a)
        rising, falling = d < d_ramp, d >= d_ramp + v * tc
        t = np.where(rising, up, np.where(falling, down, flat))
        t = np.where(v > 0, t, 0.0)
        speed = np.where(rising, a * t, np.where(falling, a * (2.0 * tr + tc - t), v))
        acc = np.where(rising, a, np.where(falling, -a, 0.0))
        return self.start[m] + t, np.where(v > 0, speed, 0.0), np.where(v > 0, acc, 0.0)

    @property
    def total(self) -> float:
        """The whole program's time in motion, s."""
        return float(self.start[-1] + self.duration[-1]) if self.start.size else 0.0


def plan(motions: Motions, curves: Curves, dynamics: Dynamics, feed_mm_min: FloatArray
         ) -> Plan:
    """The exact-stop profile of every motion.

    Parameters
    ----------
    motions, curves
        The motions and their exact curves (machine mm).
    dynamics
        The controller's limits.
    feed_mm_min : (N,)
        Each motion's programmed speed along its path, mm/min
        (:func:`pkmcheck.timing.effective_feeds`).
    """
    from pkmcheck.planner.limits import segment_limits

    lim = segment_limits(motions, curves, dynamics, feed_mm_min)
    length = curves.length
    v, a = lim.velocity, lim.acceleration
    moving = (v > 0) & (a > 0) & (length > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        peak = np.where(moving, np.minimum(v, np.sqrt(a * length)), 0.0)
        ramp = np.where(moving, peak / a, 0.0)
        cruise = np.where(moving, np.maximum(length - peak * ramp, 0.0) / peak, 0.0)
    duration = 2.0 * ramp + cruise
    start = np.concatenate([[0.0], np.cumsum(duration)[:-1]]) if duration.size else duration
    return Plan(length, peak, a, ramp, cruise, start, lim)
