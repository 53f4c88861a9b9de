"""Cutter radius compensation (G41/G42, G41.1/G42.1, G40) exactly as LinuxCNC computes it.

LinuxCNC compensates in its interpreter with one move of look-ahead
(``src/emc/rs274ngc/interp_convert.cc``: ``convert_straight_comp1/comp2``,
``convert_arc_comp1/comp2``; ``interp_queue.cc``: the queue of canonical moves and
``move_endpoint_and_flush``). The compensated motion of a block is held back until the
next block says where it has to end:

* the **entry move** (the first move after G41/G42) ends one tool radius to the side of
  its programmed end, perpendicular to the line from the tool to that end;
* at a **convex corner** an arc of the tool radius around the programmed corner is
  inserted (a straight traverse for G0); it carries the line of the block after the
  corner;
* at a **concave corner** the held-back motion is cut back to where the two offset paths
  intersect;
* **arcs** keep their centre and grow or shrink by the tool radius;
* G40, M0/M1/M2/M30 and the end of the program let the held-back motions go unchanged.

Everything here is in the coordinates of the compensation plane: ``(first, second,
normal)`` of :data:`pkmcheck.gcode.motions.PLANE_AXES` (X, Y, Z for G17), in mm, in
program coordinates. Arcs turn counter-clockwise in (first, second) for ``turn > 0``;
``abs(turn)`` is LinuxCNC's turn count (P). The module has no I/O and no global state: the
interpreter makes one :class:`Compensator` per G41/G42 and hands it every programmed
motion until G40.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Generic, TypeVar

from pkmcheck.errors import Diagnostic, GcodeError
from pkmcheck.gcode.motions import MotionKind

__all__ = ["Compensated", "Compensator", "Programmed", "Side", "find_turn"]

#: interp_internal.hh TOLERANCE_CONCAVE_CORNER: corners turning less than this (radians)
#: are taken as tangent (no arc inserted, no intersection).
CONCAVE_CORNER_TOLERANCE = 0.05
#: interp_internal.hh TOLERANCE_EQUAL in LinuxCNC 2.9.0 (the rs274 this is checked against):
#: the entry arc is refused when the cosine of its construction angle is smaller.
EQUAL_TOLERANCE = 0.0001
#: interp_queue.cc move_endpoint_and_flush: an arc cut back in a concave corner may sweep
#: this much more than programmed, in radians per program unit (.0254 for mm, .001 for
#: inch programs) before it is a gouge.
SWEEP_SLACK_MM = 0.0254
SWEEP_SLACK_INCH = 0.001

#: Motions along the normal only wait, without bound in LinuxCNC, for the next motion in
#: the plane; pkmcheck refuses to hold back more than this many (an endless loop of
#: plunges would otherwise fill the memory).
MAX_HELD_BACK = 1_000_000

HALF_PI = math.pi / 2
TWO_PI = 2 * math.pi
NAN = math.nan

Point = tuple[float, float, float]
P = TypeVar("P")


class Side(IntEnum):
    """Which side of the programmed path the tool runs on, looking along the motion."""

    LEFT = 1  #: G41 / G41.1
    RIGHT = 2  #: G42 / G42.1


@dataclass(frozen=True, slots=True)
class Programmed(Generic[P]):
    """One programmed motion handed to the compensator.

    Attributes
    ----------
    kind
        :class:`~pkmcheck.gcode.motions.MotionKind`: rapid, line or arc.
    end
        Programmed end point ``(first, second, normal)``, mm.
    line, column
        Where the block is, for errors.
    payload
        What the caller needs back with every motion this block makes (line number,
        feed...); the compensator does not look at it.
    center
        Arcs: programmed centre ``(first, second)``, mm (computed from the programmed
        start, as LinuxCNC's ``arc_data_ijk``/``arc_data_r`` do).
    turn
        Arcs: ``+P`` counter-clockwise (G3), ``-P`` clockwise (G2).
    """

    kind: MotionKind
    end: Point
    line: int
    column: int
    payload: P
    center: tuple[float, float] = (NAN, NAN)
    turn: int = 0


@dataclass(frozen=True, slots=True)
class Compensated(Generic[P]):
    """One motion of the compensated path (what the tool centre does).

    Attributes
    ----------
    kind
        Rapid, line or arc.
    start, end
        ``(first, second, normal)``, mm; ``start`` is the previous motion's ``end``.
    center
        Arcs: ``(first, second)`` of the centre; NaN for straight motions.
    turn
        Arcs: signed turn count as in :class:`Programmed`; 0 for straight motions.
    payload
        The payload of the programmed motion whose block made this motion (an arc
        inserted at a corner belongs to the block after the corner, as in LinuxCNC).
    """

    kind: MotionKind
    start: Point
    end: Point
    center: tuple[float, float]
    turn: int
    payload: P


@dataclass(slots=True)
class _Queued(Generic[P]):
    """A motion held back (LinuxCNC's queued_canon); its end may still move."""

    kind: MotionKind
    end: list[float]
    payload: P
    #: straight motions: the direction they were made in (to see one reversed by cutting)
    direction: tuple[float, float] = (0.0, 0.0)
    center: tuple[float, float] = (NAN, NAN)
    turn: int = 0
    #: arcs: the sweep they were made with (0: may be cut back freely)
    sweep: float = 0.0


def find_turn(x1: float, y1: float, cx: float, cy: float, turn: int, x2: float,
              y2: float) -> float:
    """Signed angle (radians, counter-clockwise positive) an arc sweeps from ``(x1, y1)`` to
    ``(x2, y2)`` around ``(cx, cy)`` making ``turn`` turns (interp_find.cc ``find_turn``)."""
    if turn == 0:
        return 0.0
    alpha = math.atan2(y1 - cy, x1 - cx)
    beta = math.atan2(y2 - cy, x2 - cx)
    if turn > 0:
        if beta <= alpha:
            beta += TWO_PI
        return beta - alpha + (turn - 1) * TWO_PI
    if alpha <= beta:
        alpha += TWO_PI
    return beta - alpha + (turn + 1) * TWO_PI


def _fail(line: int, column: int, message: str) -> GcodeError:
    return GcodeError([Diagnostic(line, column, message)])


@dataclass
class Compensator(Generic[P]):
    """The compensation of one G41/G42 ... G40 stretch.

    Parameters
    ----------
    side
        Tool left (G41) or right (G42) of the path; a negative radius has already been
        turned into the other side, as LinuxCNC does.
    radius
        Tool radius, mm, > 0.
    position
        Where the interpreter thinks the tool is when compensation starts (LinuxCNC's
        current point), plane coordinates, mm.
    start
        Where the tool physically is, if not at ``position`` (just after a G40 that was
        not followed by a move); the first motion starts there.
    inch
        Whether the program is in G20: one tolerance is in program units.

    Notes
    -----
    :meth:`move` and :meth:`flush` raise :class:`~pkmcheck.errors.GcodeError` with one
    diagnostic at the block's line and column and LinuxCNC's message when the tool cannot
    follow the path (entry move too short, tool not smaller than an arc it is inside, a
    corner it cannot reach without gouging).
    """

    side: Side
    radius: float
    position: Point
    start: Point | None = None
    inch: bool = False
    #: no motion yet since compensation was turned on (LinuxCNC cutter_comp_firstmove)
    first: bool = field(default=True, init=False)
    #: compensated tool position (LinuxCNC current_x/y/z)
    current: Point = field(init=False)
    #: programmed position (LinuxCNC program_x/y/z)
    programmed: Point = field(init=False)
    _queue: list[_Queued[P]] = field(default_factory=list, init=False)
    #: the motion last at the head of the queue: LinuxCNC reads qc().front() of an empty
    #: queue in two places and gets this one back (std::vector keeps it after clear())
    _head: _Queued[P] | None = field(default=None, init=False)
    _endpoint: tuple[float, float] = field(default=(0.0, 0.0), init=False)
    _endpoint_valid: bool = field(default=False, init=False)
    _chain: Point = field(init=False)

    def __post_init__(self) -> None:
        self.current = self.position
        self.programmed = self.position
        self._chain = self.start if self.start is not None else self.position

    # --- public ------------------------------------------------------------------------

    @property
    def tool(self) -> Point:
        """Where the last motion handed out ends (the tool's physical position)."""
        return self._chain

    def move(self, m: Programmed[P]) -> list[Compensated[P]]:
        """Take one programmed motion; returns the motions that are now final.

        Parameters
        ----------
        m
            The next programmed motion of the plane (lines, rapids, arcs; a move along
            the normal only is held back with the motion before it).

        Returns
        -------
        list of Compensated
            Zero or more motions, in order, each starting where the previous one ended;
            the motion made for ``m`` itself is held back until the next call.
        """
        if len(self._queue) >= MAX_HELD_BACK:
            raise _fail(m.line, m.column, f"cutter compensation would hold back more than "
                        f"{MAX_HELD_BACK:,} motions along the tool axis waiting for a motion "
                        "in the plane (an endless loop of plunges?)")
        if m.kind == MotionKind.ARC:
            return self._arc_first(m) if self.first else self._arc_next(m)
        return self._straight_first(m) if self.first else self._straight_next(m)

    def flush(self, line: int, column: int) -> list[Compensated[P]]:
        """G40, M0/M1/M2/M30 or the end of the program: the held-back motions, unchanged.

        (``convert_cutter_compensation_off``/``convert_stop``:
        ``move_endpoint_and_flush`` to the current point, which still checks for gouges.)
        """
        out = self._move_endpoint_and_flush(self.current[0], self.current[1], line, column)
        out += self._dequeue()
        return out

    # --- the queue (interp_queue.cc) -----------------------------------------------------

    def _enqueue(self, q: _Queued[P]) -> None:
        if not self._queue:
            self._head = q
        self._queue.append(q)

    def _front(self) -> _Queued[P] | None:
        return self._queue[0] if self._queue else self._head

    def _set_endpoint(self, a: float, b: float) -> None:
        self._endpoint = (a, b)
        self._endpoint_valid = True

    def _dequeue(self) -> list[Compensated[P]]:
        self._endpoint_valid = False
        out: list[Compensated[P]] = []
        for q in self._queue:
            end = (q.end[0], q.end[1], q.end[2])
            out.append(Compensated(q.kind, self._chain, end, q.center, q.turn, q.payload))
            self._chain = end
        self._queue.clear()
        return out

    def _move_endpoint_and_flush(self, a: float, b: float, line: int,
                                 column: int) -> list[Compensated[P]]:
        """Move the end of every held-back motion to ``(a, b)``, then let them go.

        A straight motion that would now run against its original direction, or an arc
        that would sweep further than programmed, means the tool cannot reach the corner
        without gouging (only checked when the start of the first one is known).
        """
        if not self._queue:
            return []
        ex, ey = self._endpoint
        slack = SWEEP_SLACK_INCH if self.inch else SWEEP_SLACK_MM
        for q in self._queue:
            if q.kind == MotionKind.ARC:
                swept = find_turn(ex, ey, q.center[0], q.center[1], q.turn, a, b)
                if (q.sweep != 0.0 and self._endpoint_valid
                        and abs(swept) > abs(q.sweep) + slack):
                    raise _fail(line, column, "Arc move in concave corner cannot be reached "
                                "by the tool without gouging")
            else:
                dot = q.direction[0] * (a - ex) + q.direction[1] * (b - ey)
                if self._endpoint_valid and dot < 0:
                    what = "traverse" if q.kind == MotionKind.RAPID else "feed"
                    raise _fail(line, column, f"Straight {what} in concave corner cannot be "
                                "reached by the tool without gouging")
            q.end[0] = a
            q.end[1] = b
        out = self._dequeue()
        self._set_endpoint(a, b)
        return out

    def _inside(self, turn: int) -> bool:
        """TOOL_INSIDE_ARC: the tool is on the centre's side of an arc turning ``turn``."""
        return (self.side == Side.LEFT and turn > 0) or (self.side == Side.RIGHT and turn < 0)

    # --- the first move (entry) ------------------------------------------------------------

    def _straight_first(self, m: Programmed[P]) -> list[Compensated[P]]:
        """convert_straight_comp1: end one radius beside the programmed end, perpendicular
        to the line from the tool to it."""
        cx, cy, _ = self.current
        px, py, pz = m.end
        r = self.radius
        if math.hypot(px - cx, py - cy) <= r:
            raise _fail(m.line, m.column, "Length of cutter compensation entry move is not "
                        "greater than the tool radius")
        alpha = math.atan2(py - cy, px - cx) + (HALF_PI if self.side == Side.LEFT
                                                else -HALF_PI)
        end = (px + r * math.cos(alpha), py + r * math.sin(alpha), pz)
        self._set_endpoint(cx, cy)
        self._enqueue(_Queued(m.kind, list(end), m.payload,
                              direction=(math.cos(alpha), math.sin(alpha))))
        self.first = False
        self.current = end
        self.programmed = m.end
        return []

    def _arc_first(self, m: Programmed[P]) -> list[Compensated[P]]:
        """convert_arc_comp1: an arc from the tool, tangent to the tool circle's offset of
        the programmed arc at its end."""
        cx, cy, _ = self.current
        ex, ey, ez = m.end
        ccx, ccy = m.center
        r = self.radius
        if math.hypot(ex - cx, ey - cy) <= r:
            raise _fail(m.line, m.column, "Radius of cutter compensation entry arc is not "
                        "greater than the tool radius")
        inside = self._inside(m.turn)
        if inside and math.hypot(ccx - cx, ccy - cy) <= r:
            raise _fail(m.line, m.column, "Tool radius not less than arc radius with comp")
        if inside:
            gamma = math.atan2(ccy - ey, ccx - ex)
        else:
            gamma = math.atan2(ey - ccy, ex - ccx)
        ex += r * math.cos(gamma)
        ey += r * math.sin(gamma)
        # the compensated arc runs from the tool to the moved end; its centre is on the
        # line from the moved end to the programmed centre, as far from both ends
        half = math.hypot(cy - ey, cx - ex) / 2.0
        toward_center = math.atan2(ccy - ey, ccx - ex)
        corner = math.atan2(cy - ey, cx - ex) - toward_center
        if abs(math.cos(corner)) < EQUAL_TOLERANCE:
            raise _fail(m.line, m.column, "Tool radius not less than arc radius with comp")
        dist = half / math.cos(corner)
        ncx = ex + dist * math.cos(toward_center)
        ncy = ey + dist * math.sin(toward_center)
        end = (ex, ey, ez)
        self._enqueue(_Queued(MotionKind.ARC, list(end), m.payload, center=(ncx, ncy),
                              turn=m.turn, sweep=find_turn(cx, cy, ncx, ncy, m.turn, ex, ey)))
        self.first = False
        self.programmed = m.end
        self.current = end
        return []

    # --- the following moves ---------------------------------------------------------------

    def _straight_next(self, m: Programmed[P]) -> list[Compensated[P]]:
        """convert_straight_comp2."""
        cx, cy, cz = self.current
        opx, opy, _ = self.programmed
        px, py, pz = m.end
        out: list[Compensated[P]] = []
        if px == opx and py == opy:
            # no motion in the plane (a plunge): held back with the motion before it
            self._enqueue(_Queued(m.kind, [cx, cy, pz], m.payload))
            self.current = (cx, cy, pz)
            self.programmed = m.end
            return out
        r = self.radius
        theta = math.atan2(cy - opy, cx - opx)  # from the corner to the tool
        alpha = math.atan2(py - opy, px - opx)  # the new direction
        if self.side == Side.LEFT:
            if theta < alpha:
                theta += TWO_PI
            beta = theta - alpha - HALF_PI
            gamma = HALF_PI
        else:
            if alpha < theta:
                alpha += TWO_PI
            beta = alpha - theta - HALF_PI
            gamma = -HALF_PI
        nx, ny = r * math.cos(alpha + gamma), r * math.sin(alpha + gamma)
        end = (px + nx, py + ny, pz)
        mid_x, mid_y = opx + nx, opy + ny
        small = CONCAVE_CORNER_TOLERANCE
        head = self._queue[0] if self._queue else None
        concave = beta < -small or beta > math.pi + small
        if not concave and beta > math.pi - small and head is not None \
                and head.kind == MotionKind.ARC and (
                    (self.side == Side.RIGHT and head.turn > 0)
                    or (self.side == Side.LEFT and head.turn < 0)):
            # an "h": tangent from an arc the tool is outside of, turning back; LinuxCNC
            # keeps the tool on the outside (a concave corner), not looping around
            concave = True
        if not concave and beta > small:
            # convex: round the corner (G0 cannot make an arc: a traverse to the arc's end)
            out += self._move_endpoint_and_flush(cx, cy, m.line, m.column)
            if m.kind == MotionKind.LINE:
                self._enqueue(_Queued(MotionKind.ARC, [mid_x, mid_y, cz], m.payload,
                                      center=(opx, opy),
                                      turn=-1 if self.side == Side.LEFT else 1))
            else:
                self._enqueue(_Queued(MotionKind.RAPID, [mid_x, mid_y, cz], m.payload))
            out += self._dequeue()
            self._set_endpoint(mid_x, mid_y)
        elif concave:
            front = self._front()
            if front is None or front.kind != MotionKind.ARC:
                # line -> line: back along the held-back line to the intersection
                halfcorner = (beta + math.pi) / 2.0
                if halfcorner == 0.0:
                    raise _fail(m.line, m.column, "Zero degree inside corner is invalid for "
                                "cutter compensation")
                retreat = r / math.tan(halfcorner)
                mid_x = cx + retreat * math.cos(theta + gamma)
                mid_y = cy + retreat * math.sin(theta + gamma)
            else:
                mid_x, mid_y = self._arc_line_corner(front, px, py, m)
            out += self._move_endpoint_and_flush(mid_x, mid_y, m.line, m.column)
        else:
            # straight on (collinear, or tangent from an arc)
            out += self._dequeue()
            self._set_endpoint(cx, cy)
        self._enqueue(_Queued(m.kind, list(end), m.payload, direction=(px - opx, py - opy)))
        self.current = end
        self.programmed = m.end
        return out

    def _arc_line_corner(self, prev: _Queued[P], px: float, py: float,
                         m: Programmed[P]) -> tuple[float, float]:
        """Arc -> line concave corner: where the line's offset meets the held-back
        (compensated) arc."""
        r = self.radius
        opx, opy, _ = self.programmed
        pcx, pcy = prev.center
        oldrad = math.hypot(pcy - prev.end[1], pcx - prev.end[0])
        base_dir = math.atan2(py - opy, px - opx)
        theta = base_dir + HALF_PI if prev.turn > 0 else base_dir - HALF_PI
        phi = math.atan2(pcy - opy, pcx - opx)
        inside = self._inside(prev.turn)
        oldrad_uncomp = oldrad + r if inside else oldrad - r
        # distance from the old arc's centre to the new line, perpendicular to it
        d = oldrad_uncomp * math.cos(theta - phi)
        ratio = (d - r if inside else d + r) / oldrad
        if ratio > 1.0 or ratio < -1.0:
            raise _fail(m.line, m.column, "Arc to straight motion makes a corner the "
                        "compensated tool can't fit in without gouging")
        if inside == (prev.turn > 0):
            angle = -math.acos(ratio) + theta + math.pi
        else:
            angle = math.acos(ratio) + theta + math.pi
        return pcx + oldrad * math.cos(angle), pcy + oldrad * math.sin(angle)

    def _arc_next(self, m: Programmed[P]) -> list[Compensated[P]]:
        """convert_arc_comp2: the arc keeps its centre, its radius changes by the tool's."""
        opx, opy, _ = self.programmed
        cx, cy, cz = self.current
        ex, ey, ez = m.end
        ccx, ccy = m.center
        turn = m.turn
        r = self.radius
        left = self.side == Side.LEFT
        arc_radius = math.hypot(ccx - ex, ccy - ey)
        theta = math.atan2(cy - opy, cx - opx)
        theta = theta - HALF_PI if left else theta + HALF_PI
        delta = math.atan2(ccy - opy, ccx - opx)
        alpha = delta - HALF_PI if turn > 0 else delta + HALF_PI
        beta = theta - alpha if left else alpha - theta
        if beta > 1.5 * math.pi:
            beta -= TWO_PI
        elif beta < -HALF_PI:
            beta += TWO_PI
        inside = self._inside(turn)
        if inside:
            gamma = math.atan2(ccy - ey, ccx - ex)
            if arc_radius <= r:
                raise _fail(m.line, m.column, "Tool radius not less than arc radius with comp")
        else:
            gamma = math.atan2(ey - ccy, ex - ccx)
            delta += math.pi
        new_end = (ex + r * math.cos(gamma), ey + r * math.sin(gamma), ez)
        sweep = find_turn(opx, opy, ccx, ccy, turn, ex, ey)
        small = CONCAVE_CORNER_TOLERANCE
        out: list[Compensated[P]] = []
        if beta < -small or beta > math.pi + small or (
                abs(beta - math.pi) < small and not inside):
            # concave (the last case: tangent, turning back onto the outside of an arc)
            front = self._front()
            if front is None or front.kind != MotionKind.ARC:
                mid = self._line_arc_corner(beta, theta, arc_radius, inside, m)
            else:
                mid = self._arc_arc_corner(front, arc_radius, inside, m)
            out += self._move_endpoint_and_flush(mid[0], mid[1], m.line, m.column)
        elif beta > small:
            # convex: round the corner first
            mid_x = opx + r * math.cos(delta)
            mid_y = opy + r * math.sin(delta)
            out += self._dequeue()
            self._enqueue(_Queued(MotionKind.ARC, [mid_x, mid_y, cz], m.payload,
                                  center=(opx, opy), turn=-1 if left else 1))
            out += self._dequeue()
            self._set_endpoint(mid_x, mid_y)
        else:
            out += self._dequeue()
            self._set_endpoint(cx, cy)
        self._enqueue(_Queued(MotionKind.ARC, list(new_end), m.payload, center=(ccx, ccy),
                              turn=turn, sweep=sweep))
        self.programmed = m.end
        self.current = new_end
        return out

    def _line_arc_corner(self, beta: float, theta: float, arc_radius: float, inside: bool,
                         m: Programmed[P]) -> tuple[float, float]:
        """Line -> arc concave corner: where the held-back line's offset meets the arc's."""
        r = self.radius
        ccx, ccy = m.center
        along = arc_radius * math.sin(beta - HALF_PI)
        if inside:
            dist = arc_radius - r
            ratio = (along + r) / dist
        else:
            dist = arc_radius + r
            ratio = (along - r) / dist
        if ratio > 1.0 or ratio < -1.0:
            raise _fail(m.line, m.column, "Arc move in concave corner cannot be reached by the "
                        "tool without gouging")
        if inside:
            angle = theta + math.asin(ratio) if m.turn > 0 else theta - math.asin(ratio)
        elif m.turn > 0:
            angle = theta + math.pi - math.asin(ratio)
        else:
            angle = theta + math.pi + math.asin(ratio)
        return ccx + dist * math.cos(angle), ccy + dist * math.sin(angle)

    def _arc_arc_corner(self, prev: _Queued[P], arc_radius: float, inside: bool,
                        m: Programmed[P]) -> tuple[float, float]:
        """Arc -> arc concave corner: where the two compensated circles meet."""
        ccx, ccy = m.center
        pcx, pcy = prev.center
        oldrad = math.hypot(pcy - prev.end[1], pcx - prev.end[0])
        newrad = arc_radius - self.radius if inside else arc_radius + self.radius
        centers = math.hypot(pcy - ccy, pcx - ccx)
        if oldrad == 0 or centers == 0:
            raise _fail(m.line, m.column, "Arc to arc motion is invalid because the arcs have "
                        "the same center")
        cos_pullback = (oldrad ** 2 + centers ** 2 - newrad ** 2) / (2 * oldrad * centers)
        if cos_pullback > 1.0 or cos_pullback < -1.0:
            raise _fail(m.line, m.column, "Arc to arc motion makes a corner the compensated "
                        "tool can't fit in without gouging")
        pullback = math.acos(cos_pullback)
        cc_dir = math.atan2(ccy - pcy, ccx - pcx)
        if self._inside(prev.turn) == (m.turn > 0):
            direction = cc_dir + pullback
        else:
            direction = cc_dir - pullback
        return pcx + oldrad * math.cos(direction), pcy + oldrad * math.sin(direction)
