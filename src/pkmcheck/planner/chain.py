"""A program's motions as LinuxCNC 2.9's planner runs them: each motion trimmed by its
blend arcs, the arcs between them, and every segment's entry, peak and exit speed
(semantics of ``tp.c`` at tag v2.9.0-pre1; our own code).

The junctions are decided by :mod:`pkmcheck.planner.blend`, the speeds by the look-ahead
of :mod:`pkmcheck.planner.lookahead`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray
from pkmcheck.planner import chain_kernel
from pkmcheck.planner._rows import row_dot, row_norm
from pkmcheck.planner.arc_blends import (
    Kinks,
    coplanar,
    end_tangents,
    parabolic_junction_speeds,
    split_arcs,
    tangent_blend_arcs,
    tangent_kinks,
)
from pkmcheck.planner.blend import (
    ARC,
    KINK_RATIO,
    MIN_SEGMENT_CYCLES,
    PARABOLIC,
    STOP,
    TANGENT,
    Blends,
    line_blends,
)
from pkmcheck.planner.limits import ACC_RATIO_TANGENTIAL
from pkmcheck.planner.lookahead import (
    OVERSHOOT_RTOL,
    final_speeds,
    parabolic_speeds,
    trapezoid_times,
)

if TYPE_CHECKING:
    from pkmcheck.curves import Curves
    from pkmcheck.gcode.motions import Motions
    from pkmcheck.kinematics.machine import Dynamics
    from pkmcheck.planner.limits import SegmentLimits
    from pkmcheck.planner.timeline import Pieces, Timeline

__all__ = ["BlendedChain", "blend_chain", "blended_lines", "blended_motions"]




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
        from pkmcheck.planner.timeline import Timeline

        pieces = (self._pieces() if chain_kernel.compiled_chain is None
                  else _compiled_pieces(chain_kernel.compiled_chain, self))
        return Timeline(curves=self.curves, pieces=pieces, motions=self.motions,
                        duration=self.motion_durations(), total=self.total, model=model)

    def _pieces(self) -> Pieces:
        """:meth:`timeline`'s pieces in numpy."""
        from pkmcheck.planner.timeline import INSTANT_S, Pieces

        a, v, v0, v1 = self.acceleration, self.peak, self.v_start, self.v_end
        m = a.size
        # each column of the pieces' (M, 3) rows written in place, its values those of
        # the stacks it replaces (no (M, 4) table, no copies of its slices)
        up, down = np.zeros(m), np.zeros(m)
        with np.errstate(divide="ignore", invalid="ignore"):
            moving = a > 0
            # above its target on entry (an overshoot carried in) a segment brakes to
            # its peak (lookahead.trapezoid_times)
            np.divide(np.abs(v - v0), a, out=up, where=moving)
            np.divide(v - v1, a, out=down, where=moving)
        duration = np.empty((m, 3))
        duration[:, 0], duration[:, 2] = up, down
        cruise = duration[:, 1]
        np.subtract(self.duration, up, out=cruise)
        cruise -= down
        np.maximum(cruise, 0.0, out=cruise)
        base = self.offset
        end = base + self.length
        d0, d1 = np.empty((m, 3)), np.empty((m, 3))
        d0[:, 0] = base
        np.add(base, 0.5 * (v + v0) * up, out=d0[:, 1])
        np.add(d0[:, 1], v * cruise, out=d0[:, 2])
        # the trapezoid's rounding aside, the inner ends within the segment
        np.minimum(d0[:, 1:], end[:, None], out=d0[:, 1:])
        d1[:, :2], d1[:, 2] = d0[:, 1:], end
        t = np.empty((m, 3))
        t[:, 0] = self.start + 0.0
        np.add(self.start, up, out=t[:, 1])
        np.add(self.start, up + cruise, out=t[:, 2])
        speed, acc = np.empty((m, 3)), np.empty((m, 3))
        speed[:, 0], speed[:, 1], speed[:, 2] = v0, v, v
        # a ramp of at most an instant carries no acceleration (Pieces)
        acc[:, 0], acc[:, 1] = np.where(up <= INSTANT_S, 0.0, np.where(v0 > v, -a, a)), 0.0
        acc[:, 2] = np.where(down <= INSTANT_S, 0.0, -a)
        return Pieces(
            curve=np.repeat(self.curve, 3), motion=np.repeat(self.owner, 3),
            d0=d0.reshape(-1), d1=d1.reshape(-1), t0=t.reshape(-1),
            duration=duration.reshape(-1), v0=speed.reshape(-1), a=acc.reshape(-1),
        )


def _compiled_pieces(kernel: Any, chain: BlendedChain) -> Pieces:
    """:meth:`BlendedChain.timeline`'s pieces by ``_chain.c``'s ``pieces``."""
    from pkmcheck.planner.timeline import INSTANT_S, Pieces

    k = 3 * chain.acceleration.size
    out = Pieces(curve=np.empty(k, np.int64), motion=np.empty(k, np.int64),
                 d0=np.empty(k), d1=np.empty(k), t0=np.empty(k), duration=np.empty(k),
                 v0=np.empty(k), a=np.empty(k))
    kernel.pieces(*(np.ascontiguousarray(x, dtype=t) for x, t in (
        (chain.curve, np.int64), (chain.owner, np.int64), (chain.offset, np.float64),
        (chain.length, np.float64), (chain.acceleration, np.float64),
        (chain.peak, np.float64), (chain.v_start, np.float64), (chain.v_end, np.float64),
        (chain.duration, np.float64), (chain.start, np.float64))),
        out.curve, out.motion, out.d0, out.d1, out.t0, out.duration, out.v0, out.a,
        INSTANT_S)
    return out


def _unit(x: FloatArray) -> FloatArray:
    """Rows of ``x (K, 3)`` scaled to unit length (zero rows stay zero)."""
    n = row_norm(x)
    with np.errstate(divide="ignore", invalid="ignore"):
        out: FloatArray = np.where(n[:, None] > 0, x / n[:, None], 0.0)
    return out


def _junction_kinks(curves: Curves, k: IntArray, requested: FloatArray,
                    maxvel: FloatArray, acceleration: FloatArray, circular: BoolArray,
                    axis_max_acceleration: FloatArray, servo_period_s: float,
                    max_feed_scale: float,
                    tangents: tuple[FloatArray, FloatArray] | None = None) -> Kinks:
    """:func:`~pkmcheck.planner.arc_blends.tangent_kinks` of junctions ``k`` (between
    motions ``k`` and ``k + 1``) on the curves' own end and start tangents
    (``tangents``, :func:`~pkmcheck.planner.arc_blends.end_tangents`, where the caller
    has them)."""
    u1, u2 = end_tangents(curves, k) if tangents is None else tangents
    v_tan = np.minimum(np.minimum(requested[k] * max_feed_scale, maxvel[k]),
                       np.minimum(requested[k + 1] * max_feed_scale, maxvel[k + 1]))
    return tangent_kinks(u1, u2, v_tan, acceleration[k + 1], circular,
                         axis_max_acceleration, servo_period_s, KINK_RATIO)


def _curved_junctions(b: Blends, curves: Curves, k: IntArray, requested: FloatArray,
                      maxvel: FloatArray, acceleration: FloatArray, tolerance: FloatArray,
                      blending: BoolArray, axis_max_velocity: FloatArray,
                      axis_max_acceleration: FloatArray, servo_period_s: float,
                      max_feed_scale: float) -> None:
    """Junctions ``k`` (between motions ``k`` and ``k + 1``) that involve an arc or a
    spline, decided in place in ``b``'s arrays: ``tpSetupTangent`` applies to any two
    segments (the end tangent of the first, the start tangent of the second; its kink
    acceleration doubled when either is circular, ``/ BLEND_ACC_RATIO_TANGENTIAL``): a
    sharp reversal stops, a kink under the ratio carries the speed through. Otherwise
    LinuxCNC 2.9 builds a line–arc, arc–line or arc–arc blend arc (blendmath.c) where
    the junction lies in one plane, here sized between the two tangent lines
    (:func:`~pkmcheck.planner.arc_blends.tangent_blend_arcs`), and else falls back to
    ``tpChooseBestBlend`` without it (a helix's): the faster of the parabolic blend (its
    estimate halved) and the tangent carry-through at its reduced speed."""
    if not k.size:
        return
    # the tangents at the junctions, found once for the kinks, the angles and the plane
    tangents = end_tangents(curves, k)
    kinks = _junction_kinks(curves, k, requested, maxvel, acceleration,
                            np.ones(k.size, bool), axis_max_acceleration, servo_period_s,
                            max_feed_scale, tangents)
    moving = (curves.length[k] > 0) & (curves.length[k + 1] > 0)
    candidate = blending[k] & moving & ~kinks.sharp
    dot = np.clip(row_dot(*tangents), -1.0, 1.0)
    _, _, net = parabolic_speeds(
        curves.length[k], curves.length[k + 1],
        np.minimum(requested[k] * max_feed_scale, maxvel[k]),
        np.minimum(requested[k + 1] * max_feed_scale, maxvel[k + 1]),
        0.5 * acceleration[k], 0.5 * acceleration[k + 1], np.arccos(-dot) / 2.0,
        tolerance[k], finalized2=False)
    parabolic = candidate & ~kinks.tangent & (net / 2.0 >= kinks.speed)
    tangent = candidate & ~parabolic
    b.kind[k] = np.where(tangent, TANGENT, np.where(parabolic, PARABOLIC, STOP))
    for name in ("radius", "trim", "arc_length", "speed", "target"):
        getattr(b, name)[k] = 0.0
    b.kink_speed[k] = np.where(tangent, kinks.speed, np.inf)
    b.kink_reduce[k] = np.where(tangent, kinks.reduce, 0.0)
    # a junction in one plane gets its blend arc, sized as between the two tangents
    flat = candidate & ~kinks.tangent & coplanar(curves, k, tangents)
    if flat.any():
        j = k[flat]
        tb = tangent_blend_arcs(curves, j, requested, maxvel, acceleration, tolerance,
                                axis_max_velocity, axis_max_acceleration, servo_period_s,
                                max_feed_scale, (tangents[0][flat], tangents[1][flat]))
        arc = tb.kind == ARC
        at = j[arc]
        for name in ("kind", "theta", "radius", "trim", "arc_length", "speed", "target",
                     "acceleration", "kink_speed", "kink_reduce"):
            getattr(b, name)[at] = getattr(tb, name)[arc]


def _exact_path_junctions(b: Blends, curves: Curves, k: IntArray, circular: BoolArray,
                          requested: FloatArray, maxvel: FloatArray,
                          acceleration: FloatArray, axis_max_acceleration: FloatArray,
                          servo_period_s: float, max_feed_scale: float) -> None:
    """Junctions ``k`` after a motion in exact path (G61) with the next one queued,
    decided in place in ``b``'s arrays (:mod:`pkmcheck.planner.arc_blends`): a kink under
    the ratio carries the speed through; any other corner stops, both motions keeping the
    kink's record, the ratio's share of their acceleration given up."""
    if not k.size:
        return
    kinks = _junction_kinks(curves, k, requested, maxvel, acceleration,
                            circular[k] | circular[k + 1], axis_max_acceleration,
                            servo_period_s, max_feed_scale)
    moving = (curves.length[k] > 0) & (curves.length[k + 1] > 0)
    tangent = moving & kinks.tangent
    b.kind[k] = np.where(tangent, TANGENT, STOP)
    for name in ("radius", "trim", "arc_length", "speed", "target"):
        getattr(b, name)[k] = 0.0
    b.kink_speed[k] = np.where(tangent, kinks.speed, np.inf)
    b.kink_reduce[k] = np.where(moving, kinks.reduce, 0.0)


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


def _blend_arcs(b: Blends, corner: FloatArray, u1: FloatArray, u2: FloatArray,
                k: IntArray) -> Curves:
    """The blend arcs of junctions ``k`` as arc curves: centre on the bisector at
    ``R / sin θ`` from the corner, from the tangent point on the first line, sweeping
    ``π − 2θ`` (the junctions' corners ``(K, 3)`` and unit tangents in and out
    ``(K, 3)``: a straight move's own direction, an arc's at its end)."""
    from pkmcheck.curves import Curves

    bis = _unit(u2 - u1)
    radius, theta = b.radius[k], b.theta[k]
    centre = corner + bis * (radius / np.sin(theta))[:, None]
    e_a = _unit(corner - u1 * b.trim[k][:, None] - centre)
    z = np.zeros(k.size)
    return Curves(centre, np.zeros((k.size, 3)), e_a, u1.copy(), radius.copy(), z, z.copy(),
                  np.pi - 2.0 * theta, b.arc_length[k].copy(), np.ones(k.size, bool))


def _with_blend_arcs(curves: Curves, b: Blends, k: IntArray) -> Curves:
    """``curves`` then the blend arcs of junctions ``k`` (:func:`_blend_arcs`), by
    ``_chain.c`` where it is built: straight to the rows of the whole, the corners and
    tangents of junctions that involve an arc or a spline taken from the curves."""
    from pkmcheck.curves import Curves

    ones = np.ones(k.size)
    if chain_kernel.compiled_chain is None:
        return _appended(curves, _blend_arcs(
            b, curves.points(k, ones), _unit(curves.derivatives(k, ones)),
            _unit(curves.derivatives(k + 1, np.zeros(k.size))), k))
    n, count = len(curves), k.size
    plain = ~curves.is_arc
    if curves.spline is not None:
        plain &= ~curves.spline
    general = ~(plain[k] & plain[k + 1])
    corner, u_in, u_out = np.zeros((count, 3)), np.zeros((count, 3)), np.zeros((count, 3))
    g = np.flatnonzero(general)
    if g.size:
        kg = k[g]
        corner[g] = curves.points(kg, ones[g])
        u_in[g] = _unit(curves.derivatives(kg, ones[g]))
        u_out[g] = _unit(curves.derivatives(kg + 1, np.zeros(g.size)))
    optional = (curves.c1, curves.c2, curves.spline, curves.weights)
    whole = n + count if all(x is None for x in optional) else count
    at = whole - count  # the arcs' first row: after the motions', or alone
    rows = {name: np.empty((whole, 3)) for name in ("base", "lin", "ea", "eb")}
    column = {name: np.empty(whole) for name in ("r0", "dr", "phi0", "sweep", "length")}
    chain_kernel.compiled_chain.blend_arcs(
        np.ascontiguousarray(k, dtype=np.int64), general, _float64(curves.base),
        _float64(curves.lin), corner, u_in, u_out, b.radius, b.theta, b.trim,
        b.arc_length, rows["base"][at:], rows["ea"][at:], rows["eb"][at:],
        column["r0"][at:], column["sweep"][at:], column["length"][at:])
    rows["lin"][at:] = 0.0
    column["dr"][at:] = 0.0
    column["phi0"][at:] = 0.0
    is_arc = np.ones(whole, bool)
    if at:
        for name, out in (*rows.items(), *column.items()):
            out[:at] = getattr(curves, name)
        is_arc[:at] = curves.is_arc
    arcs = Curves(rows["base"], rows["lin"], rows["ea"], rows["eb"], column["r0"],
                  column["dr"], column["phi0"], column["sweep"], column["length"], is_arc)
    return arcs if at else _appended(curves, arcs)


@dataclass(frozen=True)
class _Segments:
    """The chain's ``M`` segments (its motions' trimmed lines and the blend arcs between
    them) before the look-ahead: ``line_at (N,)``, the segment of each motion's line;
    the others ``(M,)``, as :class:`BlendedChain` names them, ``vmax`` the velocity limit
    the look-ahead bounds, ``tangent`` the segments whose end runs on into the next and
    ``kink`` the speed such an end carries at most (mm/s, ``inf``: no limit)."""

    line_at: IntArray
    curve: IntArray
    owner: IntArray
    offset: FloatArray
    length: FloatArray
    acc: FloatArray
    vmax: FloatArray
    target: FloatArray
    tangent: BoolArray
    kink: FloatArray


def _segments(b: Blends, k: IntArray, curve_length: FloatArray, line_acc: FloatArray,
              line_vmax: FloatArray, requested: FloatArray, gap_s: float,
              min_segment_s: float) -> _Segments:
    """The segments of :func:`blend_chain` from its junctions ``b`` (the blend arcs at
    junctions ``k``), the motions' curve lengths (mm), their lines' acceleration and
    velocity limits (mm/s², mm/s) and requested feeds (mm/s) ``(N,)``, the time under
    which a line left before a blend arc is taken into it (``ARC_BLEND_GAP_CYCLES``
    periods, s) and the time per segment length a velocity is held to (s)."""
    n = curve_length.size
    arc = b.kind == ARC
    trim_in = np.concatenate([[0.0], b.trim])
    trim_out = np.concatenate([b.trim, [0.0]])
    before = np.concatenate([[0], np.cumsum(arc)])  # arcs before each motion
    line_at = np.arange(n) + before
    arc_at = k + 1 + before[k]
    m = n + k.size
    curve = np.zeros(m, dtype=np.int64)
    curve[line_at], curve[arc_at] = np.arange(n), n + np.arange(k.size)
    owner = np.zeros(m, dtype=np.int64)
    owner[line_at], owner[arc_at] = np.arange(n), k
    offset = np.zeros(m)
    offset[line_at] = np.minimum(trim_in, curve_length)
    length = np.zeros(m)
    length[line_at] = np.maximum(curve_length - trim_in - trim_out, 0.0)
    length[arc_at] = b.arc_length[k]
    acc = np.zeros(m)
    acc[line_at] = line_acc
    acc[arc_at] = b.acceleration[k] * ACC_RATIO_TANGENTIAL
    vmax = np.zeros(m)
    vmax[line_at] = line_vmax
    vmax[arc_at] = b.speed[k]
    # blendCheckConsume: a line left shorter than ARC_BLEND_GAP_CYCLES periods at the
    # arc's speed is taken into the arc (a straight lead-in of it): it runs at the
    # arc's limits, not held to its own length per period
    left = length[line_at[k]]
    with np.errstate(divide="ignore", invalid="ignore"):
        consumed = left / b.speed[k] < gap_s
    eaten = line_at[k[consumed]]
    vmax = np.minimum(vmax, length / min_segment_s)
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
    return _Segments(line_at, curve, owner, offset, length, acc, vmax, target, tangent,
                     kink)


def _compiled_segments(b: Blends, k: IntArray, curve_length: FloatArray,
                       line_acc: FloatArray, line_vmax: FloatArray, requested: FloatArray,
                       gap_s: float, min_segment_s: float) -> _Segments:
    """:func:`_segments` by ``_chain.c`` (the same bits)."""
    n = curve_length.size
    m = n + k.size
    out = _Segments(np.empty(n, np.int64), np.empty(m, np.int64), np.empty(m, np.int64),
                    np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m),
                    np.empty(m, np.bool_), np.empty(m))
    params = np.array([ACC_RATIO_TANGENTIAL, gap_s, min_segment_s], dtype=np.float64)
    chain_kernel.compiled_chain.segments(
        np.ascontiguousarray(b.kind, dtype=np.int64), _float64(b.trim),
        _float64(b.arc_length), _float64(b.speed), _float64(b.target),
        _float64(b.acceleration), _float64(b.kink_speed), _float64(curve_length),
        _float64(line_acc), _float64(line_vmax), _float64(requested), params,
        out.line_at, out.curve, out.owner, out.offset, out.length, out.acc, out.vmax,
        out.target, out.tangent, out.kink)
    return out


def blend_chain(curves: Curves, straight: BoolArray, circular: BoolArray,
                requested: FloatArray, maxvel: FloatArray, acceleration: FloatArray,
                tolerance: FloatArray, blending: BoolArray, drained: BoolArray,
                dynamics: Dynamics, *, dwell: FloatArray | None = None,
                final_dwell: float = 0.0, max_feed_scale: float = 1.0,
                exact_path: BoolArray | None = None, limits: SegmentLimits | None = None,
                unfinalized: BoolArray | None = None) -> BlendedChain:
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
    exact_path : (N,) bool, optional
        The motions queued in exact path (G61) and followed in the queue by the next:
        the planner's tangent check still runs at their end
        (:mod:`pkmcheck.planner.arc_blends`).
    limits : optional
        The motions' :func:`~pkmcheck.planner.limits.segment_limits`: with them an arc's
        acceleration is split between its tangent and its normal as the planner splits it
        when it finalizes the arc, on its acceleration after its junctions' reductions
        (:func:`~pkmcheck.planner.arc_blends.split_arcs`).
    unfinalized : (N,) bool, optional
        With ``limits``: the motions the planner never finalizes (the last in the queue
        when it runs dry), whose arcs keep the share ``1/2`` and canon's velocity limit.
    """
    period = dynamics.servo_period_s
    n = len(curves)
    amax_ax = np.asarray(dynamics.axis_max_acceleration, dtype=np.float64)
    blend_on = blending[:-1] & dynamics.arc_blend_enable
    start = curves.base
    end = curves.base + curves.lin  # the chords (a straight motion's own line)
    b = (line_blends if chain_kernel.compiled_chain is None else _compiled_line_blends)(
        start, end, requested, maxvel, acceleration, tolerance, blend_on,
        np.asarray(dynamics.axis_max_velocity, dtype=np.float64), amax_ax, period,
        max_feed_scale=max_feed_scale)
    curved = np.flatnonzero(~(straight[:-1] & straight[1:]))
    _curved_junctions(b, curves, curved, requested, maxvel, acceleration, tolerance,
                      blend_on, np.asarray(dynamics.axis_max_velocity, dtype=np.float64),
                      amax_ax, period, max_feed_scale)
    if exact_path is not None and dynamics.arc_blend_enable:
        _exact_path_junctions(b, curves, np.flatnonzero(exact_path[:-1]), circular,
                              requested, maxvel, acceleration, amax_ax, period,
                              max_feed_scale)
    arc = b.kind == ARC
    k = np.flatnonzero(arc)
    all_curves = _with_blend_arcs(curves, b, k)
    # each segment's limits: a tangent junction's kink takes its share of both motions'
    # acceleration; the arc runs at half the plane's; every velocity is held to the
    # segment's length per 1.02 periods (tpComputeOptimalVelocity)
    reduce = np.maximum(np.concatenate([[0.0], b.kink_reduce]),
                        np.concatenate([b.kink_reduce, [0.0]]))
    # a parabolic blend halves both its segments' acceleration, as a drained end does
    par = b.kind == PARABOLIC
    halved = drained | np.concatenate([[False], par]) | np.concatenate([par, [False]])
    line_acc = acceleration * (1.0 - reduce) * np.where(halved, 0.5, 1.0)
    line_vmax = np.minimum(maxvel, dynamics.max_linear_velocity)
    if limits is not None:
        line_acc, line_vmax = split_arcs(limits, line_acc, line_vmax,
                                         (1.0 - reduce) * np.where(halved, 0.5, 1.0),
                                         unfinalized, dynamics.max_linear_velocity)
    seg = (_segments if chain_kernel.compiled_chain is None else _compiled_segments)(
        b, k, curves.length, line_acc, line_vmax, requested,
        dynamics.arc_blend_gap_cycles * period, period * MIN_SEGMENT_CYCLES)
    line_at, curve, owner, offset, length = (seg.line_at, seg.curve, seg.owner, seg.offset,
                                             seg.length)
    acc, vmax, target, tangent, kink = seg.acc, seg.vmax, seg.target, seg.tangent, seg.kink
    m = length.size
    # a parabolic blend: timed as the speed carried through at the lower of its two
    # blend speeds (pkmcheck.planner.arc_blends)
    jp = np.flatnonzero(par)
    if jp.size:
        tangent[line_at[jp]] = True
        kink[line_at[jp]] = parabolic_junction_speeds(
            all_curves, jp, length[line_at[jp]], length[line_at[jp + 1]],
            target[line_at[jp]], target[line_at[jp + 1]], acc[line_at[jp]],
            acc[line_at[jp + 1]], tolerance[jp])
    # a drained motion was never finalized: the look-ahead's last pass took it as
    # stopping half way, from its triangle speed √(a L) (findVPeak), so the segment
    # before it ends at most there
    last = line_at[np.flatnonzero(drained)]
    last = last[last > 0]
    kink[last - 1] = np.minimum(kink[last - 1], np.sqrt(acc[last] * length[last]))
    gap = np.zeros(m)
    if dwell is not None:
        gap[line_at] = dwell
    if chain_kernel.compiled_chain is None:
        _, reached = final_speeds(length, acc, vmax, target, tangent, kink,
                                  dynamics.arc_blend_optimization_depth)
        v_start = np.concatenate([[0.0], reached[:-1]])
        duration, peak = trapezoid_times(length, acc, target, v_start, reached)
        begin = np.cumsum(gap) + np.concatenate([[0.0], np.cumsum(duration)[:-1]])
    else:
        reached, v_start, duration, peak, begin = _compiled_speeds(
            chain_kernel.compiled_chain, length, acc, vmax, target, tangent, kink, gap,
            dynamics.arc_blend_optimization_depth)
    return BlendedChain(b, all_curves, curve, owner, offset, length, acc, target, v_start,
                        reached, peak, duration, begin, n, final_dwell)


def _float64(x: Any) -> FloatArray:
    """``x`` as a contiguous float64 array (no copy when it is one)."""
    out: FloatArray = np.ascontiguousarray(x, dtype=np.float64)
    return out


def _compiled_line_blends(start: FloatArray, end: FloatArray, requested: FloatArray,
                          maxvel: FloatArray, acceleration: FloatArray,
                          tolerance: FloatArray, blending: BoolArray,
                          axis_max_velocity: FloatArray, axis_max_acceleration: FloatArray,
                          servo_period_s: float, *, max_feed_scale: float = 1.0,
                          kink_ratio: float = KINK_RATIO) -> Blends:
    """:func:`~pkmcheck.planner.blend.line_blends` by ``_chain.c`` (the same
    parameters, the same bits)."""
    from pkmcheck.planner import blend
    from pkmcheck.planner.limits import ACC_RATIO_NORMAL
    from pkmcheck.planner.lookahead import MIN_ARC_ANGLE

    j = max(start.shape[0] - 1, 0)
    params = np.array([
        servo_period_s, max_feed_scale, float(np.clip(kink_ratio, 0.001, 0.7071)),
        blend.SHARP_CORNER_RAD**2, blend.ANGLE_EPSILON, blend.MIN_ARC_LENGTH,
        blend.TOLERANCE_RATIO, blend.DIST_FRACTION, ACC_RATIO_NORMAL,
        np.cos(np.pi / 2.0 - MIN_ARC_ANGLE), np.pi / 2.0, 0.49 * np.pi], dtype=np.float64)
    start, end = _float64(start), _float64(end)
    # θ and tan θ by numpy (the kernel reads them: numpy's bits on every machine)
    theta, tan_theta = blend.half_angles(start, end)
    b = Blends(kind=np.empty(j, np.int64), theta=theta, radius=np.empty(j),
               trim=np.empty(j), arc_length=np.empty(j), speed=np.empty(j),
               target=np.empty(j), acceleration=np.empty(j), kink_speed=np.empty(j),
               kink_reduce=np.empty(j))
    chain_kernel.compiled_chain.line_blends(
        start, end, _float64(requested), _float64(maxvel),
        _float64(acceleration), _float64(tolerance),
        np.ascontiguousarray(blending, dtype=np.bool_), _float64(axis_max_velocity),
        _float64(axis_max_acceleration), params, tan_theta, b.kind, b.theta, b.radius, b.trim,
        b.arc_length, b.speed, b.target, b.acceleration, b.kink_speed, b.kink_reduce)
    return b


def _compiled_speeds(kernel: Any, length: FloatArray, acceleration: FloatArray,
                     maxvel: FloatArray, target: FloatArray, tangent: BoolArray,
                     kink_speed: FloatArray, gap: FloatArray, depth: int
                     ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """:func:`~pkmcheck.planner.lookahead.final_speeds`' reached speeds, then
    :func:`~pkmcheck.planner.lookahead.trapezoid_times` and the start times, by
    ``_chain.c`` (the same bits): ``reached, v_start, duration, peak, start``, each
    ``(M,)``."""
    m = length.size
    reached, v_start, duration, peak, start = (np.empty(m) for _ in range(5))
    length, acceleration, target = _float64(length), _float64(acceleration), _float64(target)
    kernel.final_speeds(length, acceleration, _float64(maxvel), target,
                        np.ascontiguousarray(tangent, dtype=np.bool_), _float64(kink_speed),
                        reached, int(depth), OVERSHOOT_RTOL)
    kernel.segment_times(length, acceleration, target, reached, _float64(gap), v_start,
                         duration, peak, start)
    return reached, v_start, duration, peak, start


def _straight_curves(start: FloatArray, end: FloatArray) -> Curves:
    """Straight moves from ``start`` to ``end`` ``(N, 3)`` as curves."""
    from pkmcheck.curves import Curves

    d = end - start
    n = start.shape[0]
    z = np.zeros(n)
    return Curves(start.copy(), d, np.zeros((n, 3)), np.zeros((n, 3)), z, z.copy(),
                  z.copy(), z.copy(), row_norm(d), np.zeros(n, bool))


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

    lim = segment_limits(motions, curves, dynamics, feed_mm_min)
    mode, p, _ = motions.path_control()
    g64 = mode == PathControl.CONTINUOUS
    g61 = mode == PathControl.EXACT_PATH
    dwell = motions.dwell
    # the queue runs dry after the last motion and where the task holds it (a dwell,
    # a spindle, coolant or tool command)
    # (a zero-length motion is not queued: the one before it may be the last)
    ends = _queue_ends(curves.length > 0, None if dwell is None else ~np.isnan(dwell))
    rapid = np.asarray(motions.kind == MotionKind.RAPID)
    # handleModeChange: no blend between a rapid and a feed, the first stops
    switch = np.concatenate([rapid[:-1] != rapid[1:], [False]])
    straight = rapid | (motions.kind == MotionKind.LINE)
    gaps, final = task_dwells(motions, dynamics)
    return blend_chain(curves, np.asarray(straight), np.asarray(~straight), lim.requested,
                       lim.maxvel, lim.acceleration, p, g64 & ~ends & ~switch, g64 & ends,
                       dynamics, dwell=gaps, final_dwell=final,
                       max_feed_scale=dynamics.max_feed_override,
                       exact_path=g61 & ~ends & ~switch, limits=lim, unfinalized=ends)


def _queue_ends(moving: BoolArray, held: BoolArray | None) -> BoolArray:
    """The motions after which the planner's queue runs dry ``(N,)``: the last that
    moves before a hold (``held[i]``: the task holds the queue before motion ``i``) or
    the program's end, the zero-length motions between (which LinuxCNC does not queue)
    skipped."""
    n = moving.size
    idx = np.arange(n)
    # the next motion that moves after each one (n: none)
    nxt = np.where(moving, idx, n)
    after = np.concatenate([np.minimum.accumulate(nxt[::-1])[::-1][1:], [n]])
    holds = np.zeros(n + 1, np.int64)
    if held is not None:
        holds[1:n] = np.cumsum(held[1:].astype(np.int64))
    holds[n] = holds[n - 1] + 1 if n else 0
    out: BoolArray = holds[after] > holds[idx]
    return out
