"""The planner's look-ahead over a chain of segments and the trapezoid each one runs
(semantics of LinuxCNC 2.9's ``tpRunOptimization`` and ``tc.c``; our own code).

The junction geometry that decides each segment's limits is in
:mod:`pkmcheck.planner.blend`; the chain that strings segments and blend arcs together is
in :mod:`pkmcheck.planner.chain`.
"""

from __future__ import annotations

import math

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray

__all__ = ["final_speeds", "parabolic_speeds", "trapezoid_times"]

#: ``TP_MIN_ARC_ANGLE`` (tp_types.h), rad: below it from straight on, no tolerance limit.
MIN_ARC_ANGLE = 1e-3


def final_speeds(length: FloatArray, acceleration: FloatArray, maxvel: FloatArray,
                 target: FloatArray, tangent: BoolArray, kink_speed: FloatArray,
                 depth: int) -> tuple[FloatArray, FloatArray]:
    """The look-ahead's speeds at the ends of a chain of segments, and the speeds the
    runtime reaches there.

    Parameters
    ----------
    length, acceleration : (M,)
        Each segment's length (mm) and tangential acceleration (mm/s²).
    maxvel : (M,)
        Each segment's velocity limit (mm/s), as the look-ahead bounds it.
    target : (M,)
        Each segment's speed at 100 % feed, mm/s.
    tangent : (M,) bool
        The segments whose end runs on into the next (the last one's is ignored).
    kink_speed : (M,)
        The speed a tangent end carries at most, mm/s (``inf``: no limit).
    depth
        ``ARC_BLEND_OPTIMIZATION_DEPTH``: how many segments back the look-ahead walks.

    Returns
    -------
    planned : (M,)
        ``v_f``: each segment's final speed as the look-ahead plans it, mm/s.
    reached : (M,)
        Each segment's end speed under the runtime: at most ``v_f`` and the two
        segments' targets, and what the segment can reach from the previous end at its
        acceleration, mm/s.
    """
    m = length.size
    if m == 0:
        return np.zeros(0), np.zeros(0)
    tan = tangent.copy()
    tan[-1] = False
    w = 2.0 * acceleration * length  # (M,): v² gained over each segment
    nxt_max = np.concatenate([maxvel[1:], [0.0]])
    cap = np.where(tan, np.minimum(np.minimum(maxvel, nxt_max), kink_speed), 0.0) ** 2
    # v_f,i² = min over k in [i, i+depth] of (cap_k + W_k) − W_i, W_k = Σ_{i<m≤k} w_m;
    # beyond the window the planner has a segment it treats as stopping
    big_w = np.concatenate([[0.0], np.cumsum(w)])  # big_w[k] = Σ_{m<k} w_m
    key = cap + big_w[1:]  # cap_k + Σ_{m≤k} w_m
    reach = max(int(depth), 1)
    best = _window_minima(key, reach + 1)
    # segment i's final speed is settled when segment i + depth + 1 is the newest: that
    # one is taken as stopping half way along (tpCalculateOptimizationInitialVel)
    edge = np.arange(m) + reach + 1
    inside = edge < m
    stop_edge = np.full(m, np.inf)
    stop_edge[inside] = big_w[edge[inside]] + 0.5 * w[edge[inside]]
    best = np.minimum(best, stop_edge)
    planned = np.sqrt(np.maximum(best - big_w[1:], 0.0))
    planned = np.where(tan, np.minimum(planned, np.sqrt(cap)), 0.0)
    nxt_target = np.concatenate([target[1:], [0.0]])
    final = np.minimum(np.minimum(planned, target), nxt_target)
    # forward: e_i² = min(final_i², e_{i−1}² + w_i), e_{−1} = 0; unrolled,
    # e_i² = V_i + min(0, min_{k≤i}(final_k² − V_k)) with V the inclusive sum of w
    big_v = np.cumsum(w)
    reached = np.sqrt(np.maximum(
        big_v + np.minimum(0.0, np.minimum.accumulate(final**2 - big_v)), 0.0))
    reached = np.minimum(reached, final)
    _carry_overshoots(reached, final, w, tan)
    return planned, reached


#: A segment entered faster than it can slow down to its end speed carries the excess
#: into the next one when ``v_in² − 2aL`` exceeds ``v_end²`` by more than this fraction
#: of ``v_in²`` (below it, the rounding of the look-ahead's sums, not an overshoot).
OVERSHOOT_RTOL = 1e-9


def _carry_overshoots(reached: FloatArray, final: FloatArray, w: FloatArray,
                      tangent: BoolArray) -> None:
    """The end speeds of segments that cannot slow down to their runtime end speed, in
    place in ``reached (M,)``.

    The runtime ends a tangent segment at the least of the look-ahead's ``v_f`` and the
    two segments' targets (``tpGetRealFinalVel``), but the look-ahead bounds ``v_f`` by
    the next segment's velocity limit, not its target. Where the next target is lower
    (a feed drop at a blend arc) a short segment may be entered faster than it can slow
    to it: the runtime then brakes at the segment's acceleration all along
    (``tpCalculateTrapezoidalAccel`` saturates the acceleration) and leaves at
    ``√(v_in² − 2aL)`` (``tpCheckEndCondition`` solves the end at that acceleration),
    and the next segment goes on braking from there. Measured on LinuxCNC 2.9's
    controller (a 0.11 mm blend arc from 33.9 to 21.2 mm/s at 1000 mm/s², G64 P0.001):
    the path speed never exceeds the segment's acceleration, and the motions after it
    run 11 ms earlier than a model that ends the arc at 21.2 mm/s.

    The same operations in the same order as ``_chain.c``'s ``final_speeds`` (the same
    bits): the forward pass's speeds are kept up to the first overshoot, then the
    recurrence ``e_i² = max(min(f_i², e_{i−1}² + w_i), e_{i−1}² − w_i)`` runs until it
    meets them again."""
    prev = np.concatenate([[0.0], reached[:-1]])
    lo = prev * prev - w
    over = np.flatnonzero(tangent & (lo > reached * reached + OVERSHOOT_RTOL * (prev * prev)))
    done = -1  # the segments up to here are settled
    for first in over.tolist():
        if first <= done:
            continue
        reached[first] = math.sqrt(lo[first])
        i = first + 1
        while i < reached.size:
            e2 = float(reached[i - 1]) * float(reached[i - 1])
            wi = float(w[i])
            fi = float(final[i])
            cand = min(fi * fi, e2 + wi)
            low = e2 - wi
            v = math.sqrt(low if tangent[i] and low > cand + OVERSHOOT_RTOL * e2 else cand)
            if v <= reached[i]:
                break
            reached[i] = v
            i += 1
        done = i


def _window_minima(key: FloatArray, w: int) -> FloatArray:
    """``min(key[i : i + w])`` for every ``i`` of ``key (M,)`` (the window cut at the
    end), in a few whole-array passes whatever ``w`` (van Herk and Gil–Werman): in
    blocks of ``w`` keys, the window from ``i`` is the block's minimum from ``i`` on and
    the next block's up to ``i + w − 1``. A minimum does not depend on the order it is
    taken in: these are the bits of the ``w − 1`` shifted minima it replaces."""
    m = key.size
    blocks = -(-m // w) + 1  # one more, of +inf, for the last windows
    padded = np.full(blocks * w, np.inf)
    padded[:m] = key
    # block b in column b, so that the running minima go down whole rows
    cols = np.ascontiguousarray(padded.reshape(blocks, w).T)
    head = np.minimum.accumulate(cols, axis=0).T.reshape(-1)
    tail = np.minimum.accumulate(cols[::-1], axis=0)[::-1].T.reshape(-1)
    out: FloatArray = np.minimum(tail[:m], head[w - 1:w - 1 + m])
    return out


def trapezoid_times(length: FloatArray, acceleration: FloatArray, target: FloatArray,
                    v_start: FloatArray, v_end: FloatArray
                    ) -> tuple[FloatArray, FloatArray]:
    """Each segment's duration (s) and peak speed (mm/s) when it enters at ``v_start``,
    leaves at ``v_end`` and runs at most ``target`` at its acceleration, all ``(M,)``:
    the peak ``min(target, √(a L + (v_0² + v_1²)/2))``, the ramps ``|peak − v|/a`` and
    the cruise the rest of the length at the peak. A segment entered above its target
    (an overshoot carried in, :func:`final_speeds`) brakes to its peak first, as the
    runtime does (its acceleration saturated)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        peak = np.minimum(target, np.sqrt(acceleration * length
                                          + 0.5 * (v_start**2 + v_end**2)))
        # entered above its target (an overshoot carried in, final_speeds), the segment
        # first brakes down to it
        peak = np.maximum(peak, np.maximum(np.minimum(v_start, target), v_end))
        up, down = np.abs(peak - v_start) / acceleration, (peak - v_end) / acceleration
        ramps = np.where(v_start <= peak, 2.0 * peak**2 - v_start**2 - v_end**2,
                         v_start**2 - v_end**2) / (2.0 * acceleration)
        cruise = np.where(peak > 0, np.maximum(length - ramps, 0.0) / peak, 0.0)
        time = np.where(length > 0, up + down + cruise, 0.0)
    out: FloatArray = np.nan_to_num(time)
    return out, peak


def parabolic_speeds(len1: FloatArray, len2: FloatArray, target1: FloatArray,
                     target2: FloatArray, acc1: FloatArray, acc2: FloatArray,
                     theta: FloatArray, tolerance: FloatArray, *,
                     finalized2: bool = True) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``tpComputeBlendVelocity`` for ``J`` parabolic junctions at once.

    Parameters
    ----------
    len1, len2 : (J,)
        The two segments' lengths, mm.
    target1, target2 : (J,)
        Their target speeds, mm/s (the planner's estimate takes the largest feed
        override, the runtime the feed at 100 %).
    acc1, acc2 : (J,)
        Their tangential accelerations in the blend (halved), mm/s².
    theta : (J,)
        Half the angle between ``−a_1`` and ``a_2``, the end acceleration direction of
        the first and the start one of the second (``findIntersectionAngle``), rad.
    tolerance : (J,)
        The first segment's G64 P, mm (0: none).
    finalized2
        Whether the second segment's length is final (the planner's estimate, made
        when the second is queued, takes half of it: its own blend may take the rest).

    Returns
    -------
    v1, v2 : (J,)
        Each segment's speed when the blend starts and ends, mm/s.
    v_net : (J,)
        ``sin θ · (v_1 + v_2) / 2``, the estimate ``tpChooseBestBlend`` halves, mm/s.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        reach1 = np.minimum(np.sqrt(acc1 * len1), target1)
        reach2 = np.minimum(np.sqrt(acc2 * (len2 if finalized2 else len2 / 2.0)), target2)
        # the longest blend that still reaches its speed half way along each segment
        t_reach = np.minimum(len1 / reach1, len2 / reach2)
        t_blend = np.minimum(t_reach, np.maximum(reach1 / acc1, reach2 / acc2))
        v1 = np.minimum(reach1, t_blend * acc1)
        v2 = np.minimum(reach2, t_blend * acc2)
        # the tolerance: decelerating at a_1, the first passes 2T/cos θ from its end
        cos_t = np.cos(theta)
        tol_v = 2.0 * np.sqrt(acc1 * tolerance / cos_t)
        limit = (tolerance > 0) & (cos_t > np.cos(np.pi / 2.0 - MIN_ARC_ANGLE))
        v1 = np.nan_to_num(np.where(limit, np.minimum(v1, tol_v), v1))
        v2 = np.nan_to_num(np.where(limit, np.minimum(v2, tol_v), v2))
    net: FloatArray = np.sin(theta) * (v1 + v2) / 2.0
    return v1, v2, net
