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

from pkmcheck.arrays import FloatArray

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
