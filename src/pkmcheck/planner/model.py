"""Which planner model times a program: the one LinuxCNC would use, junction by junction.

Above both models (:mod:`pkmcheck.planner.profile`, exact stop; :mod:`pkmcheck.planner.
blend`, G64) and the :class:`~pkmcheck.planner.timeline.Timeline` they hand over.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from pkmcheck.arrays import FloatArray
from pkmcheck.planner.timeline import Timeline, task_dwells, timeline_of_plan, with_dwells

if TYPE_CHECKING:
    from pkmcheck.curves import Curves
    from pkmcheck.gcode.motions import Motions
    from pkmcheck.kinematics.machine import Dynamics

__all__ = ["in_startup_mode", "plan_timeline"]


def in_startup_mode(motions: Motions, dynamics: Dynamics) -> Motions:
    """``motions`` with the motions before the program's own G61/G64 in the start-up
    code's mode (``dynamics.startup_path``; unchanged without one)."""
    if dynamics.startup_path is None:
        return motions
    return replace(motions, path_modes=(dynamics.startup_path, *motions.path_modes[1:]))


def plan_timeline(motions: Motions, curves: Curves, dynamics: Dynamics,
                  feed_mm_min: FloatArray) -> Timeline:
    """The program timed by the planner LinuxCNC would use, junction by junction: the
    exact-stop profile (:func:`pkmcheck.planner.plan`, model ``exact_stop``) when every
    motion is queued in G61.1, the blend model (:func:`pkmcheck.planner.chain.
    blended_motions`, model ``blend``: G61.1 motions stop at their end, G61 ones too
    unless near tangent, G64 ones blend into the next) otherwise; the dwells as gaps.

    Parameters
    ----------
    motions, curves
        The motions and their exact curves, machine mm.
    dynamics
        The controller's limits.
    feed_mm_min : (N,)
        Each motion's programmed speed, mm/min (:func:`pkmcheck.timing.effective_feeds`).
    """
    from pkmcheck.gcode.motions import PathControl
    from pkmcheck.planner.chain import blended_motions
    from pkmcheck.planner.profile import plan

    # the motions before the program's own G61/G64 run in the start-up code's mode
    motions = in_startup_mode(motions, dynamics)

    # exact path (G61) is not exact stop: the planner's tangent check still runs there
    if bool(np.all(motions.path_control()[0] == PathControl.EXACT_STOP)):
        return with_dwells(timeline_of_plan(plan(motions, curves, dynamics, feed_mm_min),
                                            curves), *task_dwells(motions, dynamics))
    return blended_motions(motions, curves, dynamics, feed_mm_min).timeline("blend")
