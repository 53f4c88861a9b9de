"""Per-segment limits as LinuxCNC 2.9 computes them (semantics of ``emccanon.cc``,
``tc.c`` and ``blendmath.c`` at tag v2.9.0-pre1; our own code).

Straight moves (``STRAIGHT_FEED``, ``STRAIGHT_TRAVERSE``): with ``d_i`` the move's
displacement on axis ``i`` and ``d = |d|``, the segment's velocity limit is
``d / maxᵢ(|d_i| / V_i)`` and its acceleration ``d / maxᵢ(|d_i| / A_i)`` (``V_i``, ``A_i``
the ``[AXIS_*]`` limits); a feed move requests ``min(F, that)``, a rapid the limit itself.

Arcs (``ARC_FEED``): in the arc's plane the velocity is held to ``√(a_n r_eff)`` with
``a_n = √3/2 · min(A_plane)`` and ``r_eff = √(ṙ² + r_min²)`` (``ṙ`` the radius change
per radian of a spiral), and to ``min(V_plane)``; the helix and other axes by the straight
rule on the chord. The planner then splits the acceleration (``tcUpdateCircleAccRatio``):
with ``a_n = v_max² / r_eff``, a share ``√(1 − (a_n / a)²)`` of ``a`` is tangential, and
``v_max`` is cut to ``√(√3/2 · a · r_eff)`` where that share would fall below 1/2.

Every segment is also held to ``[TRAJ]MAX_LINEAR_VELOCITY`` (the planner's ``vLimit``)
and to its length per servo period (``tcClampVelocityByLength``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray
from pkmcheck.planner._rows import row_max, row_norm

if TYPE_CHECKING:
    from pkmcheck.curves import Curves
    from pkmcheck.gcode.motions import Motions
    from pkmcheck.kinematics.machine import Dynamics

__all__ = ["SegmentLimits", "circle_split", "segment_limits", "straight_limits"]

#: ``BLEND_ACC_RATIO_TANGENTIAL`` of blendmath.h: the least tangential share of an arc's
#: acceleration; the normal share is then √(1 − 0.5²) = √3/2.
ACC_RATIO_TANGENTIAL = 0.5
ACC_RATIO_NORMAL = float(np.sqrt(1.0 - ACC_RATIO_TANGENTIAL**2))


@dataclass(frozen=True)
class SegmentLimits:
    """What the planner runs each motion at.

    Attributes
    ----------
    velocity : (N,)
        The speed the segment cruises at if it is long enough, mm/s (the requested feed
        capped by every limit).
    acceleration : (N,)
        The tangential acceleration (and deceleration), mm/s².
    requested : (N,)
        The feed the program asks, mm/s (rapids: the segment's axis limit).
    arc : (N,) bool
        Circular motions (the normal acceleration ``v²/r`` adds to the tangential).
    maxvel : (N,)
        The segment's velocity limit whatever the feed, mm/s (the axes', an arc's normal
        acceleration's and ``[TRAJ]MAX_LINEAR_VELOCITY``: the planner's ``maxvel``).
    overall : (N,), optional
        The acceleration before an arc's split (canon's ``acc``; a straight motion's own),
        mm/s².
    arc_maxvel, arc_radius : (N,), optional
        An arc's velocity limit from canon (before :func:`circle_split`), mm/s, and the
        radius the planner splits its acceleration on, mm (0 for the others).
    """

    velocity: FloatArray
    acceleration: FloatArray
    requested: FloatArray
    arc: BoolArray
    maxvel: FloatArray
    overall: FloatArray | None = None
    arc_maxvel: FloatArray | None = None
    arc_radius: FloatArray | None = None


def _straight(d: FloatArray, dtot: FloatArray, limit: FloatArray) -> FloatArray:
    """``dtot / maxᵢ(|d_i| / limit_i)``, row-wise; 0 where nothing moves (by
    ``_chain.c`` where it is built, the same bits)."""
    from pkmcheck.planner import chain_kernel

    if chain_kernel.compiled_chain is not None:
        fast: FloatArray = np.empty(dtot.shape[0])
        chain_kernel.compiled_chain.straight_limits(
            np.ascontiguousarray(d, dtype=np.float64),
            np.ascontiguousarray(dtot, dtype=np.float64),
            np.ascontiguousarray(limit, dtype=np.float64), fast)
        return fast
    with np.errstate(divide="ignore", invalid="ignore"):
        t = row_max(np.abs(d) / limit[None, :])
        out: FloatArray = np.where(t > 0, dtot / t, 0.0)
    return out


def straight_limits(motions: Motions, dynamics: Dynamics, feed_mm_min: FloatArray
                    ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Straight motions' requested feed and velocity limit (mm/s) and acceleration
    limit (mm/s²), each ``(N,)``, by the axes' rule (a rapid requests its limit); the
    velocity limit is also held to ``[TRAJ]MAX_LINEAR_VELOCITY``."""
    d = motions.end - motions.start
    return _straight_limits(motions, dynamics, feed_mm_min, d, row_norm(d))


def _straight_limits(motions: Motions, dynamics: Dynamics, feed_mm_min: FloatArray,
                     d: FloatArray, chord: FloatArray
                     ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`straight_limits` on the motions' displacements ``d (N, 3)`` and chords
    ``(N,)``, mm, which its caller has at hand."""
    from pkmcheck.gcode.motions import MotionKind

    v_line = _straight(d, chord, np.asarray(dynamics.axis_max_velocity, dtype=np.float64))
    a_line = _straight(d, chord, np.asarray(dynamics.axis_max_acceleration, dtype=np.float64))
    rapid = np.asarray(motions.kind == MotionKind.RAPID)
    requested = np.where(rapid, v_line, feed_mm_min / 60.0)
    return requested, np.minimum(v_line, dynamics.max_linear_velocity), a_line


def segment_limits(motions: Motions, curves: Curves, dynamics: Dynamics,
                   feed_mm_min: FloatArray) -> SegmentLimits:
    """Every motion's velocity and acceleration under LinuxCNC's planner.

    Parameters
    ----------
    motions
        The motions (machine coordinates, mm).
    curves
        Their exact curves (:func:`pkmcheck.curves.curves_from_motions`).
    dynamics
        The controller's limits.
    feed_mm_min : (N,)
        The speed each motion is programmed at, mm/min
        (:func:`pkmcheck.timing.effective_feeds`; rapids are replaced by the axis limit).
    """
    from pkmcheck.gcode.motions import PLANE_AXES, MotionKind

    vmax = np.asarray(dynamics.axis_max_velocity, dtype=np.float64)
    amax = np.asarray(dynamics.axis_max_acceleration, dtype=np.float64)
    d = motions.end - motions.start
    chord = row_norm(d)
    # every motion by the straight rule first (the arcs' rows are replaced below)
    requested, v_line, a_line = _straight_limits(motions, dynamics, feed_mm_min, d, chord)
    arc = np.asarray(motions.kind == MotionKind.ARC)
    vel_cap = v_line.copy()
    acc = a_line.copy()
    ratio = np.ones_like(chord)
    radius, canon_v = np.zeros_like(chord), np.zeros_like(chord)
    k = np.flatnonzero(arc)
    if k.size:
        planes = np.asarray(PLANE_AXES)[motions.plane[k]]  # (K, 3): first, second, normal
        v_plane = np.minimum(vmax[planes[:, 0]], vmax[planes[:, 1]])
        a_plane = np.minimum(amax[planes[:, 0]], amax[planes[:, 1]])
        sweep = np.abs(curves.sweep[k])
        r0, r1 = curves.r0[k], curves.r0[k] + curves.dr[k]
        r_min = np.minimum(r0, r1)
        with np.errstate(divide="ignore", invalid="ignore"):
            dr_rad = np.where(sweep > 0, (r1 - r0) / sweep, 0.0)
        r_eff = np.sqrt(dr_rad**2 + r_min**2)
        v_radial = np.sqrt(ACC_RATIO_NORMAL * a_plane * r_eff)
        v_planar = np.minimum(v_radial, v_plane)
        spiral_len = np.hypot(r_min * sweep, r1 - r0)
        rise = np.sqrt((curves.lin[k] ** 2).sum(axis=1))
        total = np.hypot(spiral_len, rise)
        dk = d[k]
        with np.errstate(divide="ignore", invalid="ignore"):
            t_v = np.maximum((np.abs(dk) / vmax).max(axis=1), spiral_len / v_planar)
            t_a = np.maximum((np.abs(dk) / amax).max(axis=1), spiral_len / a_plane)
            v_arc = np.where(t_v > 0, total / t_v, 0.0)
            a_arc = np.where(t_a > 0, total / t_a, 0.0)
            # the planner's split of a_arc between the tangent and the normal
            # (pmCircleActualMaxVel), on its own effective radius
            # (pmCircleEffectiveMinRadius, not canon's): the spiral's, plus the square
            # of the whole rise over it, so that a helix's tangent keeps more
            r_tp = _planner_radius(r0, curves.dr[k], sweep, rise)
        radius[k], canon_v[k] = r_tp, v_arc
        share, v_arc = circle_split(a_arc, v_arc, r_tp)
        vel_cap[k] = v_arc
        acc[k] = a_arc
        ratio[k] = share
        requested[k] = feed_mm_min[k] / 60.0
    period = dynamics.servo_period_s
    velocity = np.minimum(np.maximum(requested, 0.0), vel_cap)
    np.minimum(velocity, dynamics.max_linear_velocity, out=velocity)
    np.minimum(velocity, curves.length / period, out=velocity)
    maxvel = np.minimum(vel_cap, dynamics.max_linear_velocity)
    return SegmentLimits(velocity, acc * ratio, requested, arc, maxvel, overall=acc,
                         arc_maxvel=canon_v, arc_radius=radius)


def circle_split(overall: FloatArray, maxvel: FloatArray, radius: FloatArray
                 ) -> tuple[FloatArray, FloatArray]:
    """``pmCircleActualMaxVel``: an arc's tangential share of its acceleration and its
    velocity limit, ``(K,)`` each, from its overall acceleration (mm/s², as
    ``tcGetOverallMaxAccel`` gives it when the planner finalizes the arc), canon's
    velocity limit (mm/s) and the planner's radius (mm, :func:`_planner_radius`). Up to
    ``√3/2`` of the acceleration may go to the normal ``v²/r``; a faster limit is cut to
    that (the share then ``1/2``), a slower one leaves the tangent ``√(1 − (a_n/a)²)``."""
    with np.errstate(divide="ignore", invalid="ignore"):
        a_n = maxvel**2 / np.maximum(radius, 1e-300)
        cut = a_n > ACC_RATIO_NORMAL * overall
        v_cap = np.where(cut, np.sqrt(ACC_RATIO_NORMAL * overall * radius), maxvel)
        share = np.where(
            cut, ACC_RATIO_TANGENTIAL,
            np.sqrt(np.maximum(1.0 - (a_n / np.where(overall > 0, overall, 1.0)) ** 2, 0.0)),
        )
    out: tuple[FloatArray, FloatArray] = (share, v_cap)
    return out


def _planner_radius(r0: FloatArray, spiral: FloatArray, sweep: FloatArray,
                    rise: FloatArray) -> FloatArray:
    """``pmCircleEffectiveMinRadius`` (blendmath.c): the radius the planner splits an
    arc's acceleration on, mm ``(K,)``, from its start radius ``r0``, its radius change
    ``spiral`` (mm), its sweep (rad, turns included) and its whole rise (mm). With
    ``ρ' = spiral / sweep``, the spiral's ``(ρ'² + r0²)^{3/2} / (r0² + 2ρ'²)``, then
    ``rise² / r + r`` (the planner takes the whole rise, not the rise per radian: a
    helix of radius 15 mm rising 4 mm gets 16.07 mm)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        dr = np.where(sweep > 0, spiral / sweep, 0.0)
        inner = dr * dr + r0 * r0
        r_spiral = np.sqrt(inner**3) / (inner + dr * dr)
        out: FloatArray = np.where(r_spiral > 0, rise * rise / r_spiral + r_spiral, 0.0)
    return out
