"""How long each motion takes and how fast it runs along its path, written once.

Rapids run at the machine's ``rapid_rate``; G94 moves at their feed (mm/min); G93
(inverse time) moves take ``1/F`` minutes whatever their length. A move without a usable
feed takes no time and runs at speed 0 (it then gets no speed check), as LinuxCNC's
interpreter would refuse to run it anyway.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from pkmcheck.arrays import FloatArray

if TYPE_CHECKING:
    from pkmcheck.gcode.motions import Motions

__all__ = ["effective_feeds", "motion_durations"]


def _rapid(motions: Motions) -> np.ndarray:
    from pkmcheck.gcode.motions import MotionKind

    return np.asarray(motions.kind == MotionKind.RAPID)


def motion_durations(motions: Motions, length: FloatArray, rapid_rate: float) -> FloatArray:
    """Duration of every motion, minutes, ``(N,)``.

    Parameters
    ----------
    motions
        The motions.
    length : (N,)
        Their path lengths, mm (:attr:`pkmcheck.curves.Curves.length`).
    rapid_rate
        The machine's rapid rate, mm/min.
    """
    inv = motions.inverse_time
    feed = motions.feed
    with np.errstate(divide="ignore", invalid="ignore"):
        g94 = np.where(np.isfinite(feed) & (feed > 0), length / feed, 0.0)
        g93 = np.where(np.isfinite(inv) & (inv > 0), 1.0 / inv, g94)
    out: FloatArray = np.where(_rapid(motions), length / rapid_rate, g93)
    return out


def effective_feeds(motions: Motions, rapid_rate: float, length: FloatArray) -> FloatArray:
    """The speed each motion is run at along its path, mm/min, ``(N,)``.

    Rapids at ``rapid_rate``; G93 moves at ``length × F`` (the move takes ``1/F`` min);
    G94 moves at their feed. 0 where no feed is known (such moves get no speed check and
    no duration).
    """
    feed = np.where(np.isfinite(motions.feed), motions.feed, 0.0)
    inv = motions.inverse_time
    g93 = np.isfinite(inv)
    feed = np.where(g93, length * np.where(g93, inv, 0.0), feed)
    feed = np.where(_rapid(motions), rapid_rate, feed)
    out: FloatArray = np.maximum(feed, 0.0)
    return out
