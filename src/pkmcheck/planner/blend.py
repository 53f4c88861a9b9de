"""G64 blending between consecutive straight moves, as LinuxCNC 2.9's planner does it
(semantics of ``tp.c``, ``blendmath.c`` and ``tc.c`` at tag v2.9.0-pre1; our own code).

At each junction of two straight moves in blending mode the planner
(``tpHandleBlendArc``) first asks whether the corner is a **sharp reversal** (the
directions anti-parallel within 2°: an exact stop), then whether it is **near tangent**
(``tpSetupTangent``): the acceleration needed to turn the velocity ``v`` from ``u_1`` to
``u_2`` in one servo period ``T``, ``a_inst = v / T + a_2`` times ``u_2 − u_1``, scaled per
axis by the axis limits; its largest component ``k`` below the kink ratio (0.1,
``[TRAJ]ARC_BLEND_KINK_RATIO``) makes the junction tangent: the speed carries through at
up to ``v`` and both moves give up the share ``k`` of their acceleration. Otherwise it
builds a **circular blend arc** (``blendComputeParameters``), with ``θ`` half the angle
between ``−u_1`` and ``u_2``:

- the tolerance ``T_b = min(P_1, P_2, L_1/4, L_2/4)`` (``P = 0``: no limit but the
  quarters of the lengths);
- the arc may run ``d_tol = cos θ · T_b / (1 − sin θ)`` along each line, and at most half
  of each line: ``d_geom = min(L_1/2, L_2/2, d_tol)``, radius ``R_geom = tan θ · d_geom``;
- its speed ``v_plan = min(√(a_n R_geom), v_goal)``, ``a_n = √3/2 · a_max`` and
  ``a_max`` the axes' acceleration limits' inscribed circle in the corner's plane;
  ``v_goal`` the faster move's feed times the largest feed override, capped by the
  plane's velocity limit (or the "altitude" of the two moves' limits);
- the radius it then takes, ``R_plan = max(v_plan² / a_n, R_blend)`` with ``R_blend`` the
  arc an equivalent parabolic blend at ``a_max / 2`` would sweep, at most ``R_geom``;
  it trims ``d_plan = R_plan / tan θ`` from each line and runs ``R_plan (π − 2θ)`` at up
  to ``v_plan`` with the tangential acceleration ``a_max / 2``.

Between the candidates, ``tpChooseBestBlend`` keeps the fastest: the arc (``v_plan``),
the tangent carry-through at its reduced speed ``v k_max / k``, or a parabolic blend
(its speed estimate halved). A parabolic blend is not modelled here (:data:`PARABOLIC`:
the junction is timed as a stop).

Then the look-ahead (``tpRunOptimization``) sets every segment's final speed walking
back from the newest: ``v_f,i = min(√(v_f,i+1² + 2 a_i+1 L_i+1), vmax_i, vmax_i+1,
kink_i)`` at a tangent end, 0 at a stop, over at most ``ARC_BLEND_OPTIMIZATION_DEPTH``
segments (the newest, beyond, is taken as stopping half way along). :func:`final_speeds`
solves that recurrence for all segments at once: with ``W`` the running sum of
``2 a L``, ``v_f,i² = min_k (c_k + W_k) − W_i`` over the window, a sliding minimum.
:func:`blended_lines` builds the chain (trimmed lines, blend arcs, lines too short to
keep taken into their arc) and times it; the program's last move, if queued in G64,
keeps the parabolic end condition (half its acceleration) and was planned as if it
stopped half way.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray
from pkmcheck.planner.limits import ACC_RATIO_NORMAL, ACC_RATIO_TANGENTIAL

if TYPE_CHECKING:
    from pkmcheck.curves import Curves
    from pkmcheck.gcode.motions import Motions
    from pkmcheck.kinematics.machine import Dynamics
    from pkmcheck.planner.timeline import Timeline

__all__ = ["ARC", "PARABOLIC", "STOP", "TANGENT", "BlendedChain", "Blends", "blend_chain",
           "blended_lines", "blended_motions", "final_speeds", "line_blends",
           "trapezoid_times"]

#: Junction kinds.
STOP, TANGENT, ARC, PARABOLIC = 0, 1, 2, 3

#: ``SHARP_CORNER_DEG`` of ``tpSetupTangent``: directions anti-parallel within 2° stop.
SHARP_CORNER_RAD = np.pi * 2.0 / 180.0
#: ``TP_ANGLE_EPSILON`` (tp_types.h): below it the corner is too flat or too sharp to fit.
ANGLE_EPSILON = 1e-6
#: ``TP_MIN_ARC_LENGTH`` (tp_types.h), mm.
MIN_ARC_LENGTH = 1e-6
#: ``tcFindBlendTolerance``'s share of each length a blend may stray from the corner.
TOLERANCE_RATIO = 0.25
#: ``BLEND_DIST_FRACTION`` (tc_types.h): a blend consumes at most half of each line.
DIST_FRACTION = 0.5
#: ``[TRAJ]ARC_BLEND_KINK_RATIO``'s default (initraj.cc), clamped by the planner to
#: [0.001, 0.7071].
KINK_RATIO = 0.1
#: ``TP_MIN_SEGMENT_CYCLES``: a segment's speed is held to its length per 1.02 periods.
MIN_SEGMENT_CYCLES = 1.02


@dataclass(frozen=True)
class Blends:
    """The junctions between consecutive straight moves, ``J = N − 1`` of them.

    Attributes
    ----------
    kind : (J,) int
        :data:`STOP`, :data:`TANGENT`, :data:`ARC` or :data:`PARABOLIC`.
    theta : (J,)
        Half the angle between ``−u_1`` and ``u_2``, rad (π/2: straight on).
    radius, trim, arc_length : (J,)
        The blend arc's radius, the length it takes from each line and its own length,
        mm (0 where there is no arc).
    speed : (J,)
        The blend arc's velocity limit ``v_plan``, mm/s (0 where there is none).
    target : (J,)
        The blend arc's speed at 100 % feed, ``min(v_req, v_plan)``, mm/s.
    acceleration : (J,)
        ``a_max``: the axes' acceleration in the corner's plane, mm/s²; the arc runs at
        half of it tangentially.
    kink_speed : (J,)
        At a tangent junction, the speed it carries through at most, mm/s (``inf``
        elsewhere).
    kink_reduce : (J,)
        At a tangent junction, the share of the two moves' acceleration given up.
    """

    kind: IntArray
    theta: FloatArray
    radius: FloatArray
    trim: FloatArray
    arc_length: FloatArray
    speed: FloatArray
    target: FloatArray
    acceleration: FloatArray
    kink_speed: FloatArray
    kink_reduce: FloatArray


def _inscribed_scale(normal: FloatArray) -> FloatArray:
    """``|e_i − n n_i|`` of each axis ``i`` for ``(J, 3)`` unit normals, ``(J, 3)``, each
    projection at least 1e-12 on its own axis as the planner clamps it
    (``calculateInscribedDiameter`` divides each axis's bound by it)."""
    # row i of I − n nᵀ: its diagonal term 1 − n_i² (clamped), the others −n_i n_j, whose
    # squares sum to n_i² Σ_{j≠i} n_j²: the (J, 3, 3) projector is never formed
    n2 = normal * normal
    diag = np.maximum(np.abs(1.0 - n2), 1e-12)
    out: FloatArray = np.sqrt(diag * diag + n2 * (n2.sum(axis=1, keepdims=True) - n2))
    return out


def _inscribed(scale: FloatArray, bounds: FloatArray) -> FloatArray:
    """``calculateInscribedDiameter``: the least of ``bound_i / |e_i − n n_i|`` over the
    axes (``scale`` from :func:`_inscribed_scale`, ``(3,)`` bounds)."""
    out: FloatArray = (bounds[None, :] / scale).min(axis=1)
    return out


def line_blends(start: FloatArray, end: FloatArray, requested: FloatArray,
                maxvel: FloatArray, acceleration: FloatArray, tolerance: FloatArray,
                blending: BoolArray, axis_max_velocity: FloatArray,
                axis_max_acceleration: FloatArray, servo_period_s: float, *,
                max_feed_scale: float = 1.0, kink_ratio: float = KINK_RATIO) -> Blends:
    """How the planner joins each pair of consecutive straight moves.

    Parameters
    ----------
    start, end : (N, 3)
        The moves' end points, machine mm.
    requested : (N,)
        Each move's programmed feed, mm/s (``reqvel``).
    maxvel : (N,)
        Each move's velocity limit from the axes and ``[TRAJ]MAX_LINEAR_VELOCITY``, mm/s.
    acceleration : (N,)
        Each move's acceleration limit, mm/s².
    tolerance : (N,)
        Each move's G64 P, mm (0: none).
    blending : (J,) bool
        The junctions in blending mode (G64; the others stop).
    axis_max_velocity, axis_max_acceleration : (3,)
        The ``[AXIS_*]`` limits, mm/s and mm/s².
    servo_period_s
        The planner's period, s.
    max_feed_scale
        ``[DISPLAY]MAX_FEED_OVERRIDE``: the arc is sized for the fastest feed allowed.
    kink_ratio
        ``[TRAJ]ARC_BLEND_KINK_RATIO``.
    """
    vmax_ax = np.asarray(axis_max_velocity, dtype=np.float64)
    amax_ax = np.asarray(axis_max_acceleration, dtype=np.float64)
    d = end - start
    length = np.sqrt((d * d).sum(axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(length[:, None] > 0, d / length[:, None], 0.0)
    u1, u2 = u[:-1], u[1:]
    len1, len2 = length[:-1], length[1:]
    req1, req2 = requested[:-1], requested[1:]
    max1, max2 = maxvel[:-1], maxvel[1:]
    j = len1.size
    kink = float(np.clip(kink_ratio, 0.001, 0.7071))
    moving = (len1 > 0) & (len2 > 0)
    s = u1 + u2
    sharp = (s * s).sum(axis=1) < SHARP_CORNER_RAD**2
    # tpSetupTangent: the per-axis acceleration of turning at v in one period
    v_tan = np.minimum(np.minimum(req1 * max_feed_scale, max1),
                       np.minimum(req2 * max_feed_scale, max2))
    a_inst = v_tan / servo_period_s + acceleration[1:]
    acc_scale = (np.abs(a_inst[:, None] * (u2 - u1)) / amax_ax[None, :]).max(axis=1)
    tangent = acc_scale < kink
    with np.errstate(divide="ignore", invalid="ignore"):
        kink_speed = np.where(tangent, v_tan, v_tan * kink / acc_scale)
    kink_reduce = np.where(tangent, acc_scale, kink)
    # the blend arc (blendInit3FromLineLine, blendParamKinematics, blendComputeParameters)
    dot = np.clip((u1 * u2).sum(axis=1), -1.0, 1.0)
    theta = np.arccos(-dot) / 2.0
    fits = (np.pi / 2.0 - theta >= ANGLE_EPSILON) & (theta >= ANGLE_EPSILON)
    cross = np.cross(u1, u2)
    cn = np.sqrt((cross * cross).sum(axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        binormal = np.where(cn[:, None] > 0, cross / cn[:, None], np.array([0.0, 0.0, 1.0]))
    scale = _inscribed_scale(binormal)
    a_max = _inscribed(scale, amax_ax)
    a_n = a_max * ACC_RATIO_NORMAL
    t1 = np.where(tolerance[:-1] > 0, tolerance[:-1], len1 * TOLERANCE_RATIO)
    t2 = np.where(tolerance[1:] > 0, tolerance[1:], len2 * TOLERANCE_RATIO)
    tol = np.minimum.reduce([t1, t2, len1 * TOLERANCE_RATIO, len2 * TOLERANCE_RATIO])
    v_req = np.maximum(np.minimum(req1, max1), np.minimum(req2, max2))
    v_goal = np.maximum(np.minimum(req1 * max_feed_scale, max1),
                        np.minimum(req2 * max_feed_scale, max2))
    v_planar = _inscribed(scale, vmax_ax)
    phi = np.pi - 2.0 * theta
    phi_eff = np.minimum(phi, 0.49 * np.pi)
    v_max1 = np.minimum(max1, max2 / np.cos(phi_eff))
    v_max2 = np.minimum(max2, max1 / np.cos(phi_eff))
    base = v_max2[:, None] * u2 - v_max1[:, None] * u1
    base_len = np.sqrt((base * base).sum(axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        v_alt = np.where(base_len > 0, v_max1 * v_max2 * np.sin(phi) / base_len, 0.0)
        v_goal = np.minimum(v_goal, np.maximum(v_alt, v_planar))
        # L1: the planner takes min(what is left of the line, half of it); what the
        # previous blend left is at least half (its d_plan is at most half the line)
        d_tol = np.cos(theta) * tol / (1.0 - np.sin(theta))
        d_geom = np.minimum.reduce([len1 * DIST_FRACTION, len2 * DIST_FRACTION, d_tol])
        r_geom = np.tan(theta) * d_geom
        v_plan = np.minimum(np.sqrt(a_n * r_geom), v_goal)
        a_par = 0.5 * a_max
        t_blend = np.minimum(np.sqrt(2.0 * a_par * d_geom), v_plan) / a_par
        r_blend = np.minimum(t_blend * v_plan / phi, r_geom)
        r_plan = np.maximum(v_plan**2 / a_n, r_blend)
        d_plan = r_plan / np.tan(theta)
        s_arc = r_plan * phi
    arc_ok = fits & (r_plan >= 1e-12) & (s_arc >= MIN_ARC_LENGTH)
    # tpChooseBestBlend: parabolic (halved), tangent, arc; the first of equals wins
    perf_par = _parabolic_speed(len1, len2, req1, req2, max1, max2, acceleration, theta,
                                tolerance[:-1], max_feed_scale) / 2.0
    perf_tan = kink_speed
    perf_arc = np.where(arc_ok, v_plan, 0.0)
    best = np.argmax(np.stack([perf_par, perf_tan, perf_arc]), axis=0)
    kind = np.full(j, STOP, dtype=np.int64)
    candidate = blending & moving & ~sharp
    kind[candidate & tangent] = TANGENT
    chosen = candidate & ~tangent
    kind[chosen & (best == 0)] = PARABOLIC
    kind[chosen & (best == 1)] = TANGENT
    kind[chosen & (best == 2)] = ARC
    arc = kind == ARC
    zero = np.zeros(j)
    return Blends(
        kind=kind, theta=theta,
        radius=np.where(arc, r_plan, zero), trim=np.where(arc, d_plan, zero),
        arc_length=np.where(arc, s_arc, zero), speed=np.where(arc, v_plan, zero),
        target=np.where(arc, np.minimum(v_req, v_plan), zero),
        acceleration=a_max,
        kink_speed=np.where(kind == TANGENT, kink_speed, np.inf),
        kink_reduce=np.where(kind == TANGENT, kink_reduce, 0.0),
    )


def _parabolic_speed(len1: FloatArray, len2: FloatArray, req1: FloatArray,
                     req2: FloatArray, max1: FloatArray, max2: FloatArray,
                     acceleration: FloatArray, theta: FloatArray, tol1: FloatArray,
                     max_feed_scale: float) -> FloatArray:
    """``estimateParabolicBlendPerformance``: the tangential speed through a parabolic
    blend, both moves at half their acceleration (G64 marks both parabolic), the next
    move's triangle over half its length (it is not finalized yet)."""
    a1, a2 = 0.5 * acceleration[:-1], 0.5 * acceleration[1:]
    reach1 = np.minimum(np.sqrt(a1 * len1), np.minimum(req1 * max_feed_scale, max1))
    reach2 = np.minimum(np.sqrt(a2 * len2 / 2.0), np.minimum(req2 * max_feed_scale, max2))
    with np.errstate(divide="ignore", invalid="ignore"):
        t_reach = np.minimum(len1 / reach1, len2 / reach2)
        t_blend = np.minimum(t_reach, np.maximum(reach1 / a1, reach2 / a2))
        v1 = np.minimum(reach1, t_blend * a1)
        v2 = np.minimum(reach2, t_blend * a2)
        # the blend's acceleration directions meet at the angle θ of the lines
        cos_t = np.cos(theta)
        tol_v = 2.0 * np.sqrt(a1 * tol1 / cos_t)
        limit = (tol1 > 0) & (cos_t > np.cos(np.pi / 2.0 - 1e-3))
        v1 = np.where(limit, np.minimum(v1, tol_v), v1)
        v2 = np.where(limit, np.minimum(v2, tol_v), v2)
        out: FloatArray = np.nan_to_num(np.sin(theta) * (v1 + v2) / 2.0)
    return out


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
    cap = np.where(tan, np.minimum.reduce([maxvel, nxt_max, kink_speed]), 0.0) ** 2
    # v_f,i² = min over k in [i, i+depth] of (cap_k + W_k) − W_i, W_k = Σ_{i<m≤k} w_m;
    # beyond the window the planner has a segment it treats as stopping
    big_w = np.concatenate([[0.0], np.cumsum(w)])  # big_w[k] = Σ_{m<k} w_m
    key = cap + big_w[1:]  # cap_k + Σ_{m≤k} w_m
    reach = max(int(depth), 1)
    best = key.copy()
    for shift in range(1, min(reach + 1, m)):  # the window: `depth` whole-array passes
        np.minimum(best[:-shift], key[shift:], out=best[:-shift])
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
    final = np.minimum.reduce([planned, target, nxt_target])
    # forward: e_i² = min(final_i², e_{i−1}² + w_i), e_{−1} = 0; unrolled,
    # e_i² = V_i + min(0, min_{k≤i}(final_k² − V_k)) with V the inclusive sum of w
    big_v = np.cumsum(w)
    reached = np.sqrt(np.maximum(
        big_v + np.minimum(0.0, np.minimum.accumulate(final**2 - big_v)), 0.0))
    return planned, np.minimum(reached, final)


def trapezoid_times(length: FloatArray, acceleration: FloatArray, target: FloatArray,
                    v_start: FloatArray, v_end: FloatArray
                    ) -> tuple[FloatArray, FloatArray]:
    """Each segment's duration (s) and peak speed (mm/s) when it enters at ``v_start``,
    leaves at ``v_end`` and runs at most ``target`` at its acceleration, all ``(M,)``:
    the peak ``min(target, √(a L + (v_0² + v_1²)/2))``, the ramps ``(peak − v)/a`` and
    the cruise the rest of the length at the peak."""
    with np.errstate(divide="ignore", invalid="ignore"):
        peak = np.minimum(target, np.sqrt(acceleration * length
                                          + 0.5 * (v_start**2 + v_end**2)))
        peak = np.maximum(peak, np.maximum(v_start, v_end))
        up, down = (peak - v_start) / acceleration, (peak - v_end) / acceleration
        ramps = (2.0 * peak**2 - v_start**2 - v_end**2) / (2.0 * acceleration)
        cruise = np.where(peak > 0, np.maximum(length - ramps, 0.0) / peak, 0.0)
        time = np.where(length > 0, up + down + cruise, 0.0)
    out: FloatArray = np.nan_to_num(time)
    return out, peak


@dataclass(frozen=True)
class BlendedChain:
    """A program (or a chain of moves) as the planner runs it: each motion, trimmed by
    its blend arcs, the arcs between them, every segment's entry and exit speed.

    Attributes
    ----------
    blends
        The ``N − 1`` junctions (:func:`line_blends`, those involving an arc or a spline
        decided by :func:`_curved_junctions`).
    curves
        The ``N`` motions' curves, then the blend arcs', machine mm.
    curve : (M,)
        The curve each of the ``M`` segments runs on (motion ``i``'s own, or its blend
        arc's row).
    owner : (M,)
        The motion each segment is reported on: a blend arc on the motion before it, as
        the planner tags it with that motion's line.
    offset : (M,)
        Where on its curve the segment starts, mm (a trimmed line starts past the blend
        arc before it).
    length, acceleration, target, v_start, v_end, peak, duration, start : (M,)
        Each segment's length (mm), tangential acceleration (mm/s²), speed at 100 %
        feed, entry, exit and highest speed (mm/s), duration and start time (s, dwells
        included).
    motions : int
        N.
    final_dwell : float
        The dwells after the last motion, s.
    """

    blends: Blends
    curves: Curves
    curve: IntArray
    owner: IntArray
    offset: FloatArray
    length: FloatArray
    acceleration: FloatArray
    target: FloatArray
    v_start: FloatArray
    v_end: FloatArray
    peak: FloatArray
    duration: FloatArray
    start: FloatArray
    motions: int
    final_dwell: float = 0.0

    @property
    def total(self) -> float:
        """The chain's time, s: motions and dwells."""
        if not self.duration.size:
            return self.final_dwell
        return float(self.start[-1] + self.duration[-1]) + self.final_dwell

    def motion_durations(self) -> FloatArray:
        """Each motion's time in motion, its blend arc after it included, s ``(N,)``."""
        out: FloatArray = np.bincount(self.owner, weights=self.duration,
                                      minlength=self.motions).astype(np.float64)
        return out

    def timeline(self, model: str = "blend") -> Timeline:
        """The chain as a :class:`~pkmcheck.planner.timeline.Timeline`: three pieces per
        segment (from its entry speed up to its peak, the cruise, down to its exit
        speed; a piece of no duration kept, so that segment ``k``'s pieces are rows
        ``3k … 3k + 2``)."""
        from pkmcheck.planner.timeline import Pieces, Timeline

        a, v, v0, v1 = self.acceleration, self.peak, self.v_start, self.v_end
        with np.errstate(divide="ignore", invalid="ignore"):
            up = np.where(a > 0, (v - v0) / a, 0.0)
            down = np.where(a > 0, (v - v1) / a, 0.0)
        cruise = np.maximum(self.duration - up - down, 0.0)
        d_up = 0.5 * (v + v0) * up
        base = self.offset
        d = np.stack([base, base + d_up, base + d_up + v * cruise,
                      base + self.length], axis=1)
        d[:, 1:3] = np.minimum(d[:, 1:3], d[:, 3:4])  # the trapezoid's rounding aside
        t = self.start[:, None] + np.stack([np.zeros_like(up), up, up + cruise], axis=1)
        pieces = Pieces(
            curve=np.repeat(self.curve, 3), motion=np.repeat(self.owner, 3),
            d0=d[:, :3].ravel(), d1=d[:, 1:].ravel(), t0=t.ravel(),
            duration=np.stack([up, cruise, down], axis=1).ravel(),
            v0=np.stack([v0, v, v], axis=1).ravel(),
            a=np.stack([a, np.zeros_like(a), -a], axis=1).ravel(),
        )
        return Timeline(curves=self.curves, pieces=pieces, motions=self.motions,
                        duration=self.motion_durations(), total=self.total, model=model)


def _unit(x: FloatArray) -> FloatArray:
    """Rows of ``x (K, 3)`` scaled to unit length (zero rows stay zero)."""
    n = np.sqrt((x * x).sum(axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        out: FloatArray = np.where(n[:, None] > 0, x / n[:, None], 0.0)
    return out


def _curved_junctions(b: Blends, curves: Curves, k: IntArray, requested: FloatArray,
                      maxvel: FloatArray, acceleration: FloatArray, blending: BoolArray,
                      axis_max_acceleration: FloatArray, servo_period_s: float,
                      max_feed_scale: float) -> None:
    """Junctions ``k`` (between motions ``k`` and ``k + 1``) that involve an arc or a
    spline, decided in place in ``b``'s arrays: ``tpSetupTangent`` applies to any two
    segments (the end tangent of the first, the start tangent of the second; its kink
    acceleration doubled when either is circular, ``/ BLEND_ACC_RATIO_TANGENTIAL``): a
    sharp reversal stops, a kink under the ratio carries the speed through. LinuxCNC
    2.9 would otherwise blend them with a line–arc, arc–line or arc–arc blend arc
    (blendmath.c), which this model does not build: such a junction stops here."""
    if not k.size:
        return
    one, zero = np.ones(k.size), np.zeros(k.size)
    u1 = _unit(curves.derivatives(k, one))
    u2 = _unit(curves.derivatives(k + 1, zero))
    s = u1 + u2
    sharp = (s * s).sum(axis=1) < SHARP_CORNER_RAD**2
    v_tan = np.minimum(np.minimum(requested[k] * max_feed_scale, maxvel[k]),
                       np.minimum(requested[k + 1] * max_feed_scale, maxvel[k + 1]))
    a_inst = v_tan / servo_period_s + acceleration[k + 1]
    acc_scale = (np.abs(a_inst[:, None] * (u2 - u1)) / axis_max_acceleration[None, :]
                 ).max(axis=1) / ACC_RATIO_TANGENTIAL
    moving = (curves.length[k] > 0) & (curves.length[k + 1] > 0)
    tangent = blending[k] & moving & ~sharp & (acc_scale < KINK_RATIO)
    b.kind[k] = np.where(tangent, TANGENT, STOP)
    for name in ("radius", "trim", "arc_length", "speed", "target"):
        getattr(b, name)[k] = 0.0
    b.kink_speed[k] = np.where(tangent, v_tan, np.inf)
    b.kink_reduce[k] = np.where(tangent, acc_scale, 0.0)


def _appended(curves: Curves, extra: Curves) -> Curves:
    """``curves`` then ``extra``, row after row (the optional spline columns padded)."""
    from pkmcheck.curves import Curves

    n, m = len(curves), len(extra)

    def opt(a: FloatArray | None, b: FloatArray | None, width: int) -> FloatArray | None:
        if a is None and b is None:
            return None
        pad = (lambda k: np.full((k, width), np.nan)) if width else (lambda k: np.zeros(k))
        out: FloatArray = np.concatenate([a if a is not None else pad(n),
                                          b if b is not None else pad(m)])
        return out

    spline = None
    if curves.spline is not None or extra.spline is not None:
        spline = np.concatenate([curves.spline if curves.spline is not None
                                 else np.zeros(n, bool),
                                 extra.spline if extra.spline is not None
                                 else np.zeros(m, bool)])
    def cat(name: str) -> FloatArray:
        out: FloatArray = np.concatenate([getattr(curves, name), getattr(extra, name)])
        return out

    return Curves(cat("base"), cat("lin"), cat("ea"), cat("eb"), cat("r0"), cat("dr"),
                  cat("phi0"), cat("sweep"), cat("length"), cat("is_arc").astype(bool),
                  c1=opt(curves.c1, extra.c1, 3), c2=opt(curves.c2, extra.c2, 3),
                  spline=spline, weights=opt(curves.weights, extra.weights, 4))


def _blend_arcs(b: Blends, start: FloatArray, end: FloatArray, k: IntArray) -> Curves:
    """The blend arcs of junctions ``k`` as arc curves: centre on the bisector at
    ``R / sin θ`` from the corner, from the tangent point on the first line, sweeping
    ``π − 2θ`` (its lines' chords ``start``, ``end`` ``(N, 3)``)."""
    from pkmcheck.curves import Curves

    u = _unit(end - start)
    corner = end[k]
    u1, u2 = u[k], u[k + 1]
    bis = _unit(u2 - u1)
    radius, theta = b.radius[k], b.theta[k]
    centre = corner + bis * (radius / np.sin(theta))[:, None]
    e_a = _unit(corner - u1 * b.trim[k][:, None] - centre)
    z = np.zeros(k.size)
    return Curves(centre, np.zeros((k.size, 3)), e_a, u1.copy(), radius.copy(), z, z.copy(),
                  np.pi - 2.0 * theta, b.arc_length[k].copy(), np.ones(k.size, bool))


def blend_chain(curves: Curves, straight: BoolArray, circular: BoolArray,
                requested: FloatArray, maxvel: FloatArray, acceleration: FloatArray,
                tolerance: FloatArray, blending: BoolArray, drained: BoolArray,
                dynamics: Dynamics, *, dwell: FloatArray | None = None,
                final_dwell: float = 0.0, max_feed_scale: float = 1.0) -> BlendedChain:
    """Plan ``N`` consecutive motions as LinuxCNC 2.9 does, each junction by the mode of
    the motion before it.

    Parameters
    ----------
    curves
        The motions' exact curves, machine mm.
    straight, circular : (N,) bool
        The straight motions (feeds and rapids: blend arcs between two of them), and
        those the planner runs as circles (arcs; splines, which it runs as biarcs).
    requested, maxvel, acceleration : (N,)
        Each motion's feed and velocity limit (mm/s) and tangential acceleration limit
        (mm/s²) (:func:`pkmcheck.planner.limits.segment_limits`).
    tolerance : (N,)
        Each motion's G64 P, mm (0: none).
    blending : (N,) bool
        The motions queued in G64 and followed in the queue by the next: each blends
        into the next (the others stop at their end).
    drained : (N,) bool
        The motions queued in G64 with nothing after them in the queue when they run
        (the program's last; the last before a dwell, which waits for the motion to
        stop): each keeps the planner's parabolic end condition and with it half its
        acceleration (``tcGetOverallMaxAccel``), and the look-ahead's last pass took it
        as stopping half way.
    dynamics
        The controller's limits (axes, servo period, ``arc_blend_*``).
    dwell : (N,), optional
        The gaps the dwells leave before each motion, s (:func:`pkmcheck.planner.
        timeline.task_dwells`).
    final_dwell
        The gap after the last motion, s.
    max_feed_scale
        ``[DISPLAY]MAX_FEED_OVERRIDE``.
    """
    period = dynamics.servo_period_s
    n = len(curves)
    amax_ax = np.asarray(dynamics.axis_max_acceleration, dtype=np.float64)
    blend_on = blending[:-1] & dynamics.arc_blend_enable
    start = curves.base
    end = curves.base + curves.lin  # the chords (a straight motion's own line)
    b = line_blends(start, end, requested, maxvel, acceleration, tolerance, blend_on,
                    np.asarray(dynamics.axis_max_velocity), amax_ax, period,
                    max_feed_scale=max_feed_scale)
    curved = np.flatnonzero(~(straight[:-1] & straight[1:]))
    _curved_junctions(b, curves, curved, requested, maxvel, acceleration, blend_on, amax_ax,
                      period, max_feed_scale)
    arc = b.kind == ARC
    trim_in = np.concatenate([[0.0], b.trim])
    trim_out = np.concatenate([b.trim, [0.0]])
    before = np.concatenate([[0], np.cumsum(arc)])  # arcs before each motion
    line_at = np.arange(n) + before
    k = np.flatnonzero(arc)
    arc_at = k + 1 + before[k]
    m = n + k.size
    all_curves = _appended(curves, _blend_arcs(b, start, end, k))
    curve = np.zeros(m, dtype=np.int64)
    curve[line_at], curve[arc_at] = np.arange(n), n + np.arange(k.size)
    owner = np.zeros(m, dtype=np.int64)
    owner[line_at], owner[arc_at] = np.arange(n), k
    offset = np.zeros(m)
    offset[line_at] = np.minimum(trim_in, curves.length)
    length = np.zeros(m)
    length[line_at] = np.maximum(curves.length - trim_in - trim_out, 0.0)
    length[arc_at] = b.arc_length[k]
    # each segment's limits: a tangent junction's kink takes its share of both motions'
    # acceleration; the arc runs at half the plane's; every velocity is held to the
    # segment's length per 1.02 periods (tpComputeOptimalVelocity)
    reduce = np.maximum(np.concatenate([[0.0], b.kink_reduce]),
                        np.concatenate([b.kink_reduce, [0.0]]))
    acc = np.zeros(m)
    acc[line_at] = acceleration * (1.0 - reduce) * np.where(drained, 0.5, 1.0)
    acc[arc_at] = b.acceleration[k] * ACC_RATIO_TANGENTIAL
    vmax = np.zeros(m)
    vmax[line_at] = np.minimum(maxvel, dynamics.max_linear_velocity)
    vmax[arc_at] = b.speed[k]
    # blendCheckConsume: a line left shorter than ARC_BLEND_GAP_CYCLES periods at the
    # arc's speed is taken into the arc (a straight lead-in of it): it runs at the
    # arc's limits, not held to its own length per period
    left = length[line_at[k]]
    with np.errstate(divide="ignore", invalid="ignore"):
        consumed = left / b.speed[k] < dynamics.arc_blend_gap_cycles * period
    eaten = line_at[k[consumed]]
    vmax = np.minimum(vmax, length / (period * MIN_SEGMENT_CYCLES))
    vmax[eaten] = b.speed[k[consumed]]
    acc[eaten] = acc[arc_at[consumed]]
    target = np.zeros(m)
    target[line_at] = np.minimum(requested, vmax[line_at])
    target[arc_at] = np.minimum(b.target[k], vmax[arc_at])
    target[eaten] = target[arc_at[consumed]]
    tangent = np.ones(m, dtype=bool)
    tangent[line_at] = np.concatenate([(b.kind == TANGENT) | arc, [False]])
    kink = np.full(m, np.inf)
    kink[line_at[:-1]] = b.kink_speed
    # a drained motion was never finalized: the look-ahead's last pass took it as
    # stopping half way, from its triangle speed √(a L) (findVPeak), so the segment
    # before it ends at most there
    last = line_at[np.flatnonzero(drained)]
    last = last[last > 0]
    kink[last - 1] = np.minimum(kink[last - 1], np.sqrt(acc[last] * length[last]))
    _, reached = final_speeds(length, acc, vmax, target, tangent, kink,
                              dynamics.arc_blend_optimization_depth)
    v_start = np.concatenate([[0.0], reached[:-1]])
    duration, peak = trapezoid_times(length, acc, target, v_start, reached)
    gap = np.zeros(m)
    if dwell is not None:
        gap[line_at] = dwell
    begin = np.cumsum(gap) + np.concatenate([[0.0], np.cumsum(duration)[:-1]])
    return BlendedChain(b, all_curves, curve, owner, offset, length, acc, target, v_start,
                        reached, peak, duration, begin, n, final_dwell)


def _straight_curves(start: FloatArray, end: FloatArray) -> Curves:
    """Straight moves from ``start`` to ``end`` ``(N, 3)`` as curves."""
    from pkmcheck.curves import Curves

    d = end - start
    n = start.shape[0]
    z = np.zeros(n)
    return Curves(start.copy(), d, np.zeros((n, 3)), np.zeros((n, 3)), z, z.copy(),
                  z.copy(), z.copy(), np.sqrt((d * d).sum(axis=1)), np.zeros(n, bool))


def blended_lines(start: FloatArray, end: FloatArray, requested: FloatArray,
                  maxvel: FloatArray, acceleration: FloatArray, tolerance: FloatArray,
                  blending: BoolArray, dynamics: Dynamics, *, max_feed_scale: float = 1.0
                  ) -> BlendedChain:
    """:func:`blend_chain` of ``N`` straight moves, the last one drained if queued in G64.

    Parameters
    ----------
    start, end : (N, 3)
        The moves, machine mm.
    requested, maxvel, acceleration : (N,)
        Each move's feed and velocity limit (mm/s) and acceleration limit (mm/s²).
    tolerance : (N,)
        Each move's G64 P, mm (0: none).
    blending : (N,) bool
        The moves queued in G64 (the last one's end is the program's).
    dynamics
        The controller's limits.
    max_feed_scale
        ``[DISPLAY]MAX_FEED_OVERRIDE``.
    """
    n = start.shape[0]
    drained = np.zeros(n, bool)
    if n:
        drained[-1] = bool(blending[-1])
    flat = np.ones(n, bool)
    return blend_chain(_straight_curves(start, end), flat, ~flat, requested, maxvel,
                       acceleration, tolerance, blending, drained, dynamics,
                       max_feed_scale=max_feed_scale)


def blended_motions(motions: Motions, curves: Curves, dynamics: Dynamics,
                    feed_mm_min: FloatArray) -> BlendedChain:
    """:func:`blend_chain` of a program's motions in the path control modes they were
    queued in (:meth:`~pkmcheck.gcode.motions.Motions.path_control`) with their dwells:
    G61 and G61.1 stop at their end, G64 blends with its P unless the task holds the
    queue after it (a dwell, a spindle, coolant or tool command: the task waits for the
    motion to stop first).

    Parameters
    ----------
    motions, curves
        The motions and their exact curves, machine mm.
    dynamics
        The controller's limits (``max_feed_override`` sizes the blend arcs).
    feed_mm_min : (N,)
        Each motion's programmed speed, mm/min (:func:`pkmcheck.timing.effective_feeds`).
    """
    from pkmcheck.gcode.motions import MotionKind, PathControl
    from pkmcheck.planner.limits import segment_limits
    from pkmcheck.planner.timeline import task_dwells

    n = len(motions)
    lim = segment_limits(motions, curves, dynamics, feed_mm_min)
    mode, p, _ = motions.path_control()
    g64 = mode == PathControl.CONTINUOUS
    dwell = motions.dwell
    # the queue runs dry after the last motion and where the task holds it (a dwell,
    # a spindle, coolant or tool command)
    ends = np.ones(n, bool)
    ends[:-1] = False if dwell is None else ~np.isnan(dwell[1:])
    straight = (motions.kind == MotionKind.RAPID) | (motions.kind == MotionKind.LINE)
    gaps, final = task_dwells(motions, dynamics)
    return blend_chain(curves, np.asarray(straight), np.asarray(~straight), lim.requested,
                       lim.maxvel, lim.acceleration, p, g64 & ~ends, g64 & ends, dynamics,
                       dwell=gaps, final_dwell=final, max_feed_scale=dynamics.max_feed_override)
