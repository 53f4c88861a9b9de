"""Few F words: the allowed feeds of the motions turned into the F words of as few lines
as possible (docs/optimize.md).

An F word (G94) sets the feed of its line and of every following motion until the next
one, so consecutive motions share a feed when they can: a slowed motion is put on the
largest rung of a geometric ladder (10^(k/80), 2.9 % apart: ISO 3's R80 series) at or
below its allowed feed, so that neighbours slowed alike fall on the same rung; a motion
that would lose no time at the feed already in force (a short move that never reaches
its feed, a move programmed no faster) keeps it, with no F word of its own; then each
run of motions sharing a rung gets the least of its allowed feeds, three digits down,
instead of the rung. In G93 (inverse time) every motion line carries its F, scaled as
the motion's speed is.

Everything here is whole-array over *groups*: the consecutive feed motions one
execution of a line makes (a canned cycle, an arc split by compensation), which run at
its one F.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray

if TYPE_CHECKING:
    from pkmcheck.gcode.motions import Motions
    from pkmcheck.optimize.feeds import FeedPlan

__all__ = ["LADDER", "FeedWords", "feed_words", "floor_digits", "preferred_below"]

#: The feeds a slowed motion is put on, in [1, 10): the 80 steps of 10^(k/80) (the
#: geometric ladder of ISO 3's R80 series, here each to two decimals), 2.9 % apart: a
#: slowed motion loses at most that, and neighbours slowed alike share one F.
LADDER = np.round(10.0 ** (np.arange(80) / 80.0), 2)
#: Passes of the chain rule "keep the feed in force if it costs nothing": each pass
#: carries a feed one group further along a run of groups that all take it.
_CARRY_PASSES = 64
#: Relative tolerance of feed comparisons (the feeds are computed in double precision).
_RTOL = 1e-9


def preferred_below(value: FloatArray) -> FloatArray:
    """``(N,)``: the largest rung of :data:`LADDER` (times a power of ten) at or below each positive
    ``value``."""
    v = np.asarray(value, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        # a value that rounding puts a hair below a rung is that rung
        up = v * (1 + _RTOL)
        decade = np.floor(np.log10(up))
        k = np.searchsorted(LADDER, up / 10.0**decade, side="right") - 1
        out: FloatArray = LADDER[np.clip(k, 0, LADDER.size - 1)] * 10.0**decade
    return np.where(v > 0, out, 0.0)


@dataclass(frozen=True)
class FeedWords:
    """The F words to write, and the feeds they give.

    Attributes
    ----------
    line : (K,)
        The lines to change (1-based, ascending, each once).
    value : (K,)
        Each one's new F value, program units (mm/min, in/min, or 1/min in G93).
    feed : (N,)
        Each motion's feed after the change, mm/min along its path (rapids unchanged).
    """

    line: IntArray
    value: FloatArray
    feed: FloatArray


def _groups(motions: Motions, feedable: BoolArray, programmed: FloatArray
            ) -> tuple[IntArray, IntArray]:
    """The feed motions' indices and each one's group number: consecutive feed motions
    of one line, at one programmed feed, from one call site, share a group (a rapid
    between them does not split it; two runs of a line in a loop at one feed run at its
    one F either way)."""
    idx = np.flatnonzero(feedable)
    line = motions.line[idx]
    g93 = np.isfinite(motions.inverse_time[idx])
    new = np.ones(idx.size, dtype=bool)
    # a G93 line's motions each take the F of the line as its own time: one per group
    new[1:] = (line[1:] != line[:-1]) | g93[1:] | (programmed[idx][1:] != programmed[idx][:-1])
    if motions.call_site is not None:
        site = motions.call_site[idx]
        new[1:] |= site[1:] != site[:-1]
    return idx, np.cumsum(new) - 1


def floor_digits(value: FloatArray, digits: int = 3) -> FloatArray:
    """``(N,)``: each positive ``value`` rounded down to ``digits`` significant digits."""
    v = np.asarray(value, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = 10.0 ** (digits - 1 - np.floor(np.log10(v * (1 + _RTOL))))
        out: FloatArray = np.floor(v * scale * (1 + _RTOL)) / scale
    return np.where(v > 0, out, 0.0)


def _refined(value: FloatArray, carried: BoolArray, hi: FloatArray, word0: FloatArray,
             inverse: BoolArray) -> FloatArray:
    """The groups' values with each run of slowed G94 groups that share one (each
    carrying the one before) raised from its rung to the least of the run's allowed
    feeds, three digits down: the same F words, less time lost than to the rung."""
    if not value.size:
        return value
    joined = carried & (value == np.concatenate([[np.nan], value[:-1]]))
    starts = np.flatnonzero(~joined)
    run = np.cumsum(~joined) - 1
    rung = value[starts]
    refined = np.maximum(floor_digits(np.minimum.reduceat(hi, starts)), rung)
    slowed = (rung < word0[starts] * (1 - _RTOL)) & ~inverse[starts]
    out: FloatArray = np.where(slowed[run], refined[run], value)
    return out


def feed_words(motions: Motions, plan: FeedPlan, has_f: BoolArray, mm_per_unit: float
               ) -> FeedWords:
    """The F words that run every motion at or below its allowed feed, on few lines.

    Parameters
    ----------
    motions
        The interpreted motions.
    plan
        Their allowed feeds (:func:`pkmcheck.optimize.feeds.plan_feeds`).
    has_f : (L + 1,) bool
        Whether source line ``l`` holds an F word (index 0 unused).
    mm_per_unit
        1 for a program in mm, 25.4 in inches (its F words' units).
    """
    idx, group = _groups(motions, plan.feedable, plan.programmed)
    n_groups = int(group[-1]) + 1 if group.size else 0
    first = np.flatnonzero(np.diff(group, prepend=-1)) if group.size else group
    f0 = plan.programmed[idx]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio_hi = np.minimum.reduceat(plan.allowed[idx] / f0, first) if n_groups else f0
        ratio_lo = np.maximum.reduceat(plan.lossless[idx] / f0, first) if n_groups else f0
    line = motions.line[idx[first]]
    inverse = np.isfinite(motions.inverse_time[idx[first]])
    # each group's programmed F (program units; G94 feed of its first motion, G93 F)
    word0 = np.where(inverse, motions.inverse_time[idx[first]],
                     motions.feed[idx[first]] / mm_per_unit)
    hi, lo = word0 * ratio_hi, word0 * np.minimum(ratio_lo, ratio_hi)
    slowed = ratio_hi < 1.0 - _RTOL
    # a slowed group's own F: a rung of the ladder (G94) or its F scaled (G93, 4 digits, down)
    digits = 10.0 ** (3 - np.floor(np.log10(np.where(hi > 0, hi, 1.0))))
    own = np.where(slowed, np.where(inverse, np.floor(hi * digits) / digits,
                                    preferred_below(hi)), word0)
    # without an edit of its line, a group runs at the feed before it when nothing set
    # another between them (same programmed feed, no F word on its line, both G94)
    carried = np.zeros(n_groups, dtype=bool)
    carried[1:] = ((word0[1:] == word0[:-1]) & ~has_f[line[1:]] & ~inverse[1:]
                   & ~inverse[:-1])
    value = own.copy()
    for _ in range(_CARRY_PASSES):  # whole-array passes along runs of groups
        before = np.concatenate([[np.nan], value[:-1]])
        free = np.where(carried, before, word0)
        keep = (free >= lo * (1 - _RTOL)) & (free <= hi * (1 + _RTOL))
        new = np.where(keep, free, own)
        if np.array_equal(new, value, equal_nan=True):
            break
        value = new
    value = _refined(value, carried, hi, word0, inverse)
    before = np.concatenate([[np.nan], value[:-1]])
    free = np.where(carried, before, word0)
    change = value != free
    # a line run more than once (a loop, a subroutine) gets the least of its values
    lines, where = np.unique(line[change], return_inverse=True)
    values = np.full(lines.size, np.inf)
    np.minimum.at(values, where, value[change])
    feed = plan.programmed.copy()
    feed[idx] = f0 * (value / word0)[group]
    return FeedWords(lines, values, feed)
