"""Junctions that are not two straight moves blended in G64: the tangent check on any two
segments, what it leaves behind in exact path (G61), and the parabolic blend of a
junction with an arc (semantics of LinuxCNC 2.9's ``tp.c`` and ``tc.c`` at tag
v2.9.0-pre1; our own code).

**The tangent check** (``tpSetupTangent``) runs on every junction the planner queues
unless the motion before it is in exact stop (G61.1): on the end tangent ``u_1`` of the
one and the start tangent ``u_2`` of the other, the acceleration that turns the slower
move's top speed ``v`` in one servo period ``T``, ``(v / T + a_2)(u_2 − u_1)``, scaled per
axis by the axes' limits; its largest component ``k`` (doubled when either segment is
circular, ``/ BLEND_ACC_RATIO_TANGENTIAL``) decides:

- directions anti-parallel within 2°: a stop;
- ``k`` below the kink ratio (``[TRAJ]ARC_BLEND_KINK_RATIO``, 0.1): a tangent junction,
  the speed carried through at up to ``v``, both segments giving up the share ``k`` of
  their acceleration (``tcSetKinkProperties``, ``tcGetOverallMaxAccel``);
- otherwise the planner records the kink anyway, at the reduced speed ``v · ratio / k``
  and **the share ``ratio`` of both segments' acceleration**, and goes on to build a
  blend (``tpHandleBlendArc``). In G64 the blend it picks clears the record (an arc or
  a parabolic blend, ``tcRemoveKinkProperties``) or keeps it (tangent). In exact path
  (G61: canon's ``CANON_EXACT_PATH`` is the planner's ``TC_TERM_COND_EXACT``) no blend
  is allowed (``tpChooseBestBlend`` returns at once) and nothing clears the record: the
  junction stops and **both moves run at 90 % of their acceleration**. So a G61 corner
  that is near tangent runs through, and one that is not costs its two moves a tenth of
  their acceleration, which is what LinuxCNC was measured doing (1800 of 2000 mm/s² on
  two G61 moves after a helix).

**A blend arc at a junction with an arc** (``blendInit3FromLineArc``, ``...ArcLine``,
``...ArcArc``) is built when the corner and the circles lie in one plane
(:func:`coplanar`; a helix's is not, and the planner falls back to ``tpChooseBestBlend``
without it). The model sizes it by the line–line rule of :mod:`pkmcheck.planner.blend`
on the corner's two tangent lines, as long as the two motions
(:func:`tangent_blend_arcs`): the circle's own curvature, which blendmath.c fits the arc
to (``blendFindPoints3`` and its post-processing), is left out; each motion is trimmed
along its own curve. Measured against the controller: within 1 ms of its cycle time on
line–arc, arc–line and arc–arc junctions at P0.01 to P1.

**An arc's split** of its acceleration between its tangent and its normal
(``pmCircleActualMaxVel``) is made when the planner finalizes the arc (the next segment
queued, its junction decided), on ``tcGetOverallMaxAccel`` then: after the kinks'
reductions and a parabolic blend's halving. So a G61 helix whose corner after it costs
it a tenth of its acceleration is cut to the share 1/2 of 1800 mm/s² where alone it
keeps 0.59 of 2000 (:func:`split_arcs`). An arc the planner never finalizes (the last
in the queue) keeps the share 1/2 it starts with and canon's velocity limit.

**The parabolic blend** (``TC_TERM_COND_PARABOLIC``, chosen by ``tpChooseBestBlend`` when
its estimate beats the tangent's and the blend arc's) halves both segments' acceleration
(``tcGetOverallMaxAccel``: the first's end condition, the second's ``blend_prev``). The
first plans to stop at its end; once its speed falls below its blend speed ``v_1``
(``tpComputeBlendVelocity``) the second starts beside it, its target speed raised in
step with the first's fall (``tpUpdateBlend``), up to ``v_2``, so that the path speed
(the sum of the two) runs from ``v_1`` to ``v_2`` over the blend. The model times that
superposition as a junction the speed carries through at ``min(v_1, v_2)``, both
segments at half their acceleration: with ``v_1 = v_2`` and equal accelerations it is
the same time and the same path length (each covers ``v²/2a`` in ``v/a``), and the
tool's path cuts the corner by at most the tolerance where the model's runs to it
(:func:`pkmcheck.planner.lookahead.parabolic_speeds`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray
from pkmcheck.planner._rows import row_cross, row_dot, row_max, row_norm
from pkmcheck.planner.blend import SHARP_CORNER_RAD, Blends, line_blends
from pkmcheck.planner.limits import ACC_RATIO_TANGENTIAL, SegmentLimits, circle_split
from pkmcheck.planner.lookahead import parabolic_speeds

if TYPE_CHECKING:
    from pkmcheck.curves import Curves

__all__ = ["Kinks", "coplanar", "parabolic_junction_speeds", "split_arcs",
           "tangent_blend_arcs", "tangent_kinks"]

@dataclass(frozen=True)
class Kinks:
    """The tangent check of ``J`` junctions.

    Attributes
    ----------
    sharp : (J,) bool
        Directions anti-parallel within 2°: an exact stop, nothing recorded.
    tangent : (J,) bool
        The kink is under the ratio: the speed carries through.
    speed : (J,)
        The speed the junction carries at most (``v``, or ``v · ratio / k`` above the
        ratio), mm/s.
    reduce : (J,)
        The share of both segments' acceleration given up (``k``, or the ratio above
        it; 0 at a sharp corner).
    """

    sharp: BoolArray
    tangent: BoolArray
    speed: FloatArray
    reduce: FloatArray


def tangent_kinks(u1: FloatArray, u2: FloatArray, v_max: FloatArray, a_next: FloatArray,
                  circular: BoolArray, axis_max_acceleration: FloatArray,
                  servo_period_s: float, kink_ratio: float) -> Kinks:
    """``tpSetupTangent`` for ``J`` junctions at once.

    Parameters
    ----------
    u1, u2 : (J, 3)
        The unit tangent at the end of the first segment and at the start of the second.
    v_max : (J,)
        The slower of the two segments' top speeds (feed × the largest override, at most
        the segment's limit), mm/s.
    a_next : (J,)
        The second segment's acceleration limit, mm/s² (what it may add within the
        period the junction falls in).
    circular : (J,) bool
        Either segment is an arc (its kink counts double).
    axis_max_acceleration : (3,)
        The ``[AXIS_*]`` acceleration limits, mm/s².
    servo_period_s
        The planner's period, s.
    kink_ratio
        ``[TRAJ]ARC_BLEND_KINK_RATIO``, clamped as the planner clamps it.
    """
    ratio = float(np.clip(kink_ratio, 0.001, 0.7071))
    s = u1 + u2
    sharp = row_dot(s, s) < SHARP_CORNER_RAD**2
    a_inst = v_max / servo_period_s + a_next
    k = row_max(np.abs(a_inst[:, None] * (u2 - u1)) / axis_max_acceleration[None, :])
    k = np.where(circular, k / ACC_RATIO_TANGENTIAL, k)
    tangent = ~sharp & (k < ratio)
    with np.errstate(divide="ignore", invalid="ignore"):
        speed = np.where(tangent, v_max, v_max * ratio / k)
    reduce = np.where(sharp, 0.0, np.minimum(k, ratio))
    return Kinks(sharp, tangent, speed, reduce)


def split_arcs(limits: SegmentLimits, acceleration: FloatArray, maxvel: FloatArray,
               factor: FloatArray, unfinalized: BoolArray | None,
               max_linear_velocity: float) -> tuple[FloatArray, FloatArray]:
    """The motions' tangential accelerations and velocity limits with each arc split as
    the planner finalizes it.

    Parameters
    ----------
    limits
        The motions' limits (their arcs' overall acceleration, canon's velocity limit and
        planner radius).
    acceleration, maxvel : (N,)
        Each motion's tangential acceleration (mm/s², after its junctions) and velocity
        limit (mm/s); the arcs' rows are replaced.
    factor : (N,)
        What the junctions leave of each motion's acceleration (``1 − kink``, halved by
        a parabolic blend or a drained end).
    unfinalized : (N,) bool or None
        The motions the planner never finalizes.
    max_linear_velocity
        ``[TRAJ]MAX_LINEAR_VELOCITY``, mm/s.
    """
    acc, vmax = acceleration.copy(), maxvel.copy()
    if limits.overall is None or limits.arc_maxvel is None or limits.arc_radius is None:
        return acc, vmax
    c = np.flatnonzero(limits.arc)
    overall = limits.overall[c] * factor[c]
    share, cap = circle_split(overall, limits.arc_maxvel[c], limits.arc_radius[c])
    if unfinalized is not None:
        never = unfinalized[c]
        share = np.where(never, ACC_RATIO_TANGENTIAL, share)
        cap = np.where(never, limits.arc_maxvel[c], cap)
    acc[c] = overall * share
    vmax[c] = np.minimum(cap, max_linear_velocity)
    return acc, vmax


def parabolic_junction_speeds(curves: Curves, k: IntArray, len1: FloatArray,
                              len2: FloatArray, target1: FloatArray, target2: FloatArray,
                              acc1: FloatArray, acc2: FloatArray, tolerance: FloatArray
                              ) -> FloatArray:
    """The speed a parabolic blend at junctions ``k`` (between curves ``k`` and
    ``k + 1``) is timed to carry through, ``min(v_1, v_2)`` of :func:`parabolic_speeds`
    at 100 % feed, mm/s ``(J,)``; the segments' lengths (mm), targets (mm/s) and
    (halved) accelerations (mm/s²) as they run, ``(J,)`` each."""
    one, zero = np.ones(k.size), np.zeros(k.size)
    u1 = curves.derivatives(k, one)
    u2 = curves.derivatives(k + 1, zero)
    n1 = row_norm(u1)
    n2 = row_norm(u2)
    with np.errstate(divide="ignore", invalid="ignore"):
        dot = np.clip(row_dot(u1, u2) / (n1 * n2), -1.0, 1.0)
    theta = np.arccos(-np.nan_to_num(dot)) / 2.0
    v1, v2, _ = parabolic_speeds(len1, len2, target1, target2, acc1, acc2, theta,
                                 tolerance)
    out: FloatArray = np.minimum(v1, v2)
    return out


def _unit_rows(x: FloatArray) -> FloatArray:
    """Rows of ``x (K, 3)`` scaled to unit length (zero rows stay zero)."""
    n = row_norm(x)[:, None]
    out: FloatArray = np.divide(x, n, out=np.zeros_like(x), where=n > 0)
    return out


def end_tangents(curves: Curves, k: IntArray) -> tuple[FloatArray, FloatArray]:
    """The unit tangents at junctions ``k``: curve ``k``'s at its end and curve
    ``k + 1``'s at its start, ``(K, 3)`` each (a zero derivative gives a zero row)."""
    one, zero = np.ones(k.size), np.zeros(k.size)
    return (_unit_rows(curves.derivatives(k, one)),
            _unit_rows(curves.derivatives(k + 1, zero)))


def coplanar(curves: Curves, k: IntArray,
             tangents: tuple[FloatArray, FloatArray] | None = None) -> BoolArray:
    """Whether junctions ``k`` (between curves ``k`` and ``k + 1``) lie in one plane with
    the arcs on either side (``pmUnitCartsColinear`` of the corner's binormal and each
    circle's normal): no helix, no spline, ``(K,)``. ``tangents``: the junctions'
    :func:`end_tangents`, where the caller has them."""
    u1, u2 = end_tangents(curves, k) if tangents is None else tangents
    binormal = _unit_rows(row_cross(u1, u2))
    ok = np.ones(k.size, bool)
    for m in (k, k + 1):
        if curves.spline is not None:
            ok &= ~curves.spline[m]
        normal = _unit_rows(row_cross(curves.ea[m], curves.eb[m]))
        rise = row_norm(curves.lin[m])
        across = row_norm(row_cross(normal, binormal))
        ok &= ~curves.is_arc[m] | ((rise < 1e-9) & (across < 1e-6))
    return ok


def tangent_blend_arcs(curves: Curves, k: IntArray, requested: FloatArray,
                       maxvel: FloatArray, acceleration: FloatArray,
                       tolerance: FloatArray, axis_max_velocity: FloatArray,
                       axis_max_acceleration: FloatArray, servo_period_s: float,
                       max_feed_scale: float,
                       tangents: tuple[FloatArray, FloatArray] | None = None) -> Blends:
    """The blends of junctions ``k`` as :func:`~pkmcheck.planner.blend.line_blends`
    decides them between the corner's two tangent lines, each as long as its motion:
    ``(K,)`` records (:data:`~pkmcheck.planner.blend.ARC` where the blend arc wins).

    Parameters
    ----------
    curves
        The motions' curves, machine mm.
    k : (K,)
        The junctions (between motions ``k`` and ``k + 1``).
    requested, maxvel, acceleration, tolerance : (N,)
        The motions' feeds and velocity limits (mm/s), tangential accelerations
        (mm/s²) and G64 P (mm).
    axis_max_velocity, axis_max_acceleration : (3,)
        The ``[AXIS_*]`` limits, mm/s and mm/s².
    servo_period_s
        The planner's period, s.
    max_feed_scale
        ``[DISPLAY]MAX_FEED_OVERRIDE``.
    tangents : ((K, 3), (K, 3)), optional
        The junctions' :func:`end_tangents`, where the caller has them.
    """
    corner = curves.points(k, np.ones(k.size))
    u1, u2 = end_tangents(curves, k) if tangents is None else tangents
    len1, len2 = curves.length[k][:, None], curves.length[k + 1][:, None]
    # the pairs of tangent lines, one after the other; only each pair's own junction
    start = np.stack([corner - u1 * len1, corner], axis=1).reshape(-1, 3)
    end = np.stack([corner, corner + u2 * len2], axis=1).reshape(-1, 3)

    def both(x: FloatArray) -> FloatArray:
        out: FloatArray = np.stack([x[k], x[k + 1]], axis=1).ravel()
        return out

    on = np.zeros(max(2 * k.size - 1, 0), bool)
    on[::2] = True
    pairs = line_blends(start, end, both(requested), both(maxvel), both(acceleration),
                        both(tolerance), on, axis_max_velocity, axis_max_acceleration,
                        servo_period_s, max_feed_scale=max_feed_scale)
    return Blends(*(getattr(pairs, f)[::2] for f in Blends.__dataclass_fields__))
