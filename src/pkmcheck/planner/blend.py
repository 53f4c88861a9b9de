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
(its speed estimate halved). A parabolic blend (:data:`PARABOLIC`) is timed by the
chain as a junction carried through (:mod:`pkmcheck.planner.arc_blends`).

Then the look-ahead (``tpRunOptimization``) sets every segment's final speed walking
back from the newest: ``v_f,i = min(√(v_f,i+1² + 2 a_i+1 L_i+1), vmax_i, vmax_i+1,
kink_i)`` at a tangent end, 0 at a stop, over at most ``ARC_BLEND_OPTIMIZATION_DEPTH``
segments (the newest, beyond, is taken as stopping half way along).
:func:`pkmcheck.planner.lookahead.final_speeds`
solves that recurrence for all segments at once: with ``W`` the running sum of
``2 a L``, ``v_f,i² = min_k (c_k + W_k) − W_i`` over the window, a sliding minimum.
:func:`pkmcheck.planner.chain.blended_lines` builds the chain (trimmed lines, blend
arcs, lines too short to keep taken into their arc) and times it; the program's last
move, if queued in G64, keeps the parabolic end condition (half its acceleration) and
was planned as if it stopped half way.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray
from pkmcheck.planner._rows import row_cross, row_dot, row_max, row_min, row_norm
from pkmcheck.planner.limits import ACC_RATIO_NORMAL

if TYPE_CHECKING:
    pass

__all__ = ["ARC", "PARABOLIC", "STOP", "TANGENT", "Blends", "line_blends"]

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
    total = (n2[:, 0] + 0.0 + n2[:, 1] + n2[:, 2])[:, None]  # n2.sum(axis=1), its bits
    out: FloatArray = np.sqrt(diag * diag + n2 * (total - n2))
    return out


def _inscribed(scale: FloatArray, bounds: FloatArray) -> FloatArray:
    """``calculateInscribedDiameter``: the least of ``bound_i / |e_i − n n_i|`` over the
    axes (``scale`` from :func:`_inscribed_scale`, ``(3,)`` bounds)."""
    out: FloatArray = row_min(bounds[None, :] / scale)
    return out


def _directions(start: FloatArray, end: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The moves' unit directions ``(N, 3)`` (zero for a move of no length) and lengths
    ``(N,)``, mm, from their ends ``(N, 3)``."""
    d = end - start
    length = row_norm(d)
    with np.errstate(divide="ignore", invalid="ignore"):
        u: FloatArray = np.where(length[:, None] > 0, d / length[:, None], 0.0)
    return u, length


def _half_angles(u1: FloatArray, u2: FloatArray) -> FloatArray:
    """``(J,)``: θ, half the angle between the directions of the moves ``u1`` and ``u2``
    ``(J, 3)`` seen from the corner (``acos(−u1·u2) / 2``, rad: π/2 straight on)."""
    theta: FloatArray = np.arccos(-np.clip(row_dot(u1, u2), -1.0, 1.0)) / 2.0
    return theta


def half_angles(start: FloatArray, end: FloatArray) -> tuple[FloatArray, FloatArray]:
    """θ of each junction of consecutive moves from ``start`` to ``end`` ``(N, 3)``, mm
    (:func:`line_blends`' ``theta``, rad), and ``tan θ``, each ``(N − 1,)``: what the
    compiled junctions read, numpy's arccos and tan being SVML's on AVX-512 machines
    (an ulp or so from the C library's)."""
    u, _ = _directions(start, end)
    theta = _half_angles(u[:-1], u[1:])
    with np.errstate(invalid="ignore"):
        tan_theta: FloatArray = np.tan(theta)
    return theta, tan_theta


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
    u, length = _directions(start, end)
    u1, u2 = u[:-1], u[1:]
    len1, len2 = length[:-1], length[1:]
    req1, req2 = requested[:-1], requested[1:]
    max1, max2 = maxvel[:-1], maxvel[1:]
    j = len1.size
    kink = float(np.clip(kink_ratio, 0.001, 0.7071))
    moving = (len1 > 0) & (len2 > 0)
    s = u1 + u2
    sharp = row_dot(s, s) < SHARP_CORNER_RAD**2
    # tpSetupTangent: the per-axis acceleration of turning at v in one period
    v_tan = np.minimum(np.minimum(req1 * max_feed_scale, max1),
                       np.minimum(req2 * max_feed_scale, max2))
    a_inst = v_tan / servo_period_s + acceleration[1:]
    acc_scale = row_max(np.abs(a_inst[:, None] * (u2 - u1)) / amax_ax[None, :])
    tangent = acc_scale < kink
    with np.errstate(divide="ignore", invalid="ignore"):
        kink_speed = np.where(tangent, v_tan, v_tan * kink / acc_scale)
    kink_reduce = np.where(tangent, acc_scale, kink)
    # the blend arc (blendInit3FromLineLine, blendParamKinematics, blendComputeParameters)
    theta = _half_angles(u1, u2)
    fits = (np.pi / 2.0 - theta >= ANGLE_EPSILON) & (theta >= ANGLE_EPSILON)
    cross = row_cross(u1, u2)
    cn = row_norm(cross)
    with np.errstate(divide="ignore", invalid="ignore"):
        binormal = np.where(cn[:, None] > 0, cross / cn[:, None], np.array([0.0, 0.0, 1.0]))
    scale = _inscribed_scale(binormal)
    a_max = _inscribed(scale, amax_ax)
    a_n = a_max * ACC_RATIO_NORMAL
    t1 = np.where(tolerance[:-1] > 0, tolerance[:-1], len1 * TOLERANCE_RATIO)
    t2 = np.where(tolerance[1:] > 0, tolerance[1:], len2 * TOLERANCE_RATIO)
    tol = np.minimum(np.minimum(t1, t2),
                     np.minimum(len1 * TOLERANCE_RATIO, len2 * TOLERANCE_RATIO))
    v_req = np.maximum(np.minimum(req1, max1), np.minimum(req2, max2))
    v_goal = np.maximum(np.minimum(req1 * max_feed_scale, max1),
                        np.minimum(req2 * max_feed_scale, max2))
    v_planar = _inscribed(scale, vmax_ax)
    phi = np.pi - 2.0 * theta
    phi_eff = np.minimum(phi, 0.49 * np.pi)
    v_max1 = np.minimum(max1, max2 / np.cos(phi_eff))
    v_max2 = np.minimum(max2, max1 / np.cos(phi_eff))
    base = v_max2[:, None] * u2 - v_max1[:, None] * u1
    base_len = row_norm(base)
    with np.errstate(divide="ignore", invalid="ignore"):
        v_alt = np.where(base_len > 0, v_max1 * v_max2 * np.sin(phi) / base_len, 0.0)
        v_goal = np.minimum(v_goal, np.maximum(v_alt, v_planar))
        # L1: the planner takes min(what is left of the line, half of it); what the
        # previous blend left is at least half (its d_plan is at most half the line)
        d_tol = np.cos(theta) * tol / (1.0 - np.sin(theta))
        d_geom = np.minimum(np.minimum(len1 * DIST_FRACTION, len2 * DIST_FRACTION), d_tol)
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
    from pkmcheck.planner.lookahead import parabolic_speeds

    _, _, net = parabolic_speeds(len1, len2, np.minimum(req1 * max_feed_scale, max1),
                                 np.minimum(req2 * max_feed_scale, max2),
                                 0.5 * acceleration[:-1], 0.5 * acceleration[1:], theta,
                                 tol1, finalized2=False)
    return net
