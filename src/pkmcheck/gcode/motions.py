"""The interpreter's output: every motion the controller executes, as a struct of arrays.

All coordinates are machine coordinates in mm, feeds in mm/min. Row ``i`` of every array
describes motion ``i``; ``line[i]`` maps it back to its 1-based source line.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, Int8Array, Int16Array, IntArray
from pkmcheck.errors import Diagnostic

__all__ = ["DEFAULT_PATH_MODES", "ArcPlane", "InterpretedProgram", "MotionKind", "Motions",
           "Notice", "PathControl", "PathMode", "concat_motions", "motion_rows"]


class MotionKind(IntEnum):
    """What kind of path a motion follows."""

    RAPID = 0  #: G0 (and rapids made by G28/G30, canned cycles): a straight line
    LINE = 1  #: G1 and feed moves of canned cycles: a straight line
    ARC = 2  #: G2/G3: an exact circle in the plane, possibly helical
    #: G5/G5.1: a cubic Bézier curve in XY at constant Z (G5.1's quadratic raised to the
    #: cubic of the same curve), control points ``start``, ``center``, ``control``, ``end``;
    #: a piece of a G5.2/G5.3 NURBS curve: a rational cubic, with ``Motions.weights``
    SPLINE = 3


class ArcPlane(IntEnum):
    """The arc plane; the value is also the index triple used by geometry code."""

    XY = 0  #: G17, helix along Z
    XZ = 1  #: G18, helix along Y (LinuxCNC: the arc is in ZX, see ``direction``)
    YZ = 2  #: G19, helix along X


#: For each :class:`ArcPlane`, the (first, second, normal) axis indices such that
#: ``direction == +1`` (G3, counter-clockwise) turns from ``first`` towards ``second``
#: looking from the positive ``normal`` axis. G17: (X, Y, Z); G18: (Z, X, Y); G19: (Y, Z, X),
#: as in RS274/NGC.
PLANE_AXES: tuple[tuple[int, int, int], ...] = ((0, 1, 2), (2, 0, 1), (1, 2, 0))


class PathControl(IntEnum):
    """The path control mode a motion was queued in; the values are LinuxCNC's
    ``CANON_MOTION_MODE`` (canon.hh)."""

    EXACT_STOP = 1  #: G61.1: the motion ends at rest
    EXACT_PATH = 2  #: G61: the motion ends at rest too (LinuxCNC's planner stops alike)
    CONTINUOUS = 3  #: G64: the planner blends into the next motion within P


#: A path control mode as LinuxCNC's canon keeps it: (:class:`PathControl`, the blend
#: tolerance P in mm (0: none but the planner's own), the naive CAM tolerance Q in mm).
PathMode = tuple[int, float, float]

#: The mode LinuxCNC's controller starts in before any G61/G64: ``INIT_CANON``
#: (emccanon.cc) sets G64 with P 0.001 inch (0.0254 mm on a mm machine) and Q 0.
DEFAULT_PATH_MODES: tuple[PathMode, ...] = ((int(PathControl.CONTINUOUS), 0.0254, 0.0),)


@dataclass(frozen=True, slots=True)
class Notice:
    """A remark about the program: something the interpreter read and did not act on, or
    what the validation assumed (the report lists both)."""

    line: int
    message: str


@dataclass(frozen=True, eq=False)
class Motions:
    """Every motion of a program, struct of arrays, machine coordinates (mm, mm/min).

    The arrays are read-only in use; a column that is one value for every motion (the
    usual ``turns``, ``inverse_time``, ``work_offset``) may be a broadcast view of it.

    Attributes
    ----------
    kind : (N,) int8
        :class:`MotionKind` values.
    start, end : (N, 3) float64
        Start and end points, mm. ``start[i + 1] == end[i]`` for consecutive motions.
    center : (N, 3) float64
        Arc centre (for arcs; NaN otherwise). Its normal-axis coordinate equals the
        start's normal coordinate. For splines, the first inner control point.
    plane : (N,) int8
        :class:`ArcPlane` (meaningful for arcs; 0 otherwise).
    direction : (N,) int8
        +1 counter-clockwise (G3), -1 clockwise (G2) in the plane's (first, second) axes
        of :data:`PLANE_AXES`; 0 for straight motions.
    turns : (N,) int64
        Full turns of an arc beyond the first partial turn (LinuxCNC's ``P - 1``); 0 otherwise.
    feed : (N,) float64
        Programmed feed, mm/min, for G94 moves; NaN for rapids and for G93 moves.
    inverse_time : (N,) float64
        For G93 moves, the programmed F (1/min: the move takes ``1/F`` minutes); NaN
        otherwise.
    work_offset : (N, 3) float64
        Total offset from program to machine coordinates in force during the motion
        (work coordinate system + G92 + tool length along Z), mm:
        ``machine = program + work_offset``. A G53 move carries the offset of the frame
        the program is in at that block, so its points can still be shown in program
        coordinates.
    line : (N,) int64
        1-based source line of the block that produced the motion.
    xy_rotation : (N,) float64 or None
        XY rotation of the coordinate system in force (G10 L2 ... R), degrees; ``None``
        when no motion is in a rotated system (the usual case). With a rotation,
        ``machine_xy = rot(xy_rotation) @ program_xy + work_offset_xy``.
    call_site : (N,) int64 or None
        Index into ``call_stacks`` of the subroutine calls that led to the motion; ``None``
        when every motion is made at the program's top level (the usual case).
    call_stacks : tuple of tuple of int
        For each call site, the 1-based lines of the ``call`` blocks in progress, outermost
        first; entry 0 is ``()`` (top level). See :meth:`called_from`.
    control : (N, 3) float64 or None
        For splines (:attr:`MotionKind.SPLINE`), the second inner control point, mm (NaN
        for other motions); ``None`` when the program has no spline (the usual case).
    weights : (N, 4) float64 or None
        For the rational splines (pieces of G5.2/G5.3 NURBS curves), the positive weights
        of the four control points (NaN rows for the other motions, whose splines are
        polynomial); ``None`` when no motion is a rational spline (the usual case).
    path : (N,) int16
        The path control mode the motion was queued in: an index into ``path_modes``
        (a broadcast view when the whole program runs in one mode).
    path_modes : tuple of PathMode
        The program's distinct path control modes, ``(mode, P mm, Q mm)``
        (:data:`PathMode`); entry 0 is the mode before the program sets one, the
        controller's start-up mode (:data:`DEFAULT_PATH_MODES`; a configuration's
        start-up code may set another), never a mode the program sets. See
        :meth:`path_control`.
    dwell : (N,) float64 or None
        Where LinuxCNC's task holds the motion queue before a motion: the seconds of the
        G4 dwells there (the task waits for the motion before to stop, then dwells), 0
        for a command it only waits for the motion before (M3, M4, M5, M6, M7, M8, M9,
        M52, M64, M65, M66, M68, an S word, a ``(MSG,)`` or ``(DEBUG,)`` message, an
        offset: G92 and its kin, G43/G49, another coordinate system, G10 L2/L20 on the
        one in force; a probe move, before and after it);
        NaN where the queue runs on. ``None`` when there is no such place before any
        motion.
    segment_flush : (N,) bool or None
        Where LinuxCNC's canon ends G64 Q's chain of merged moves before a motion
        (``flush_segments``, emccanon.cc) while the queue runs on: a G61, G61.1 or G64
        word, M48 to M51, M53, M62, M63, M67, a ``(LOG,)`` comment. ``None`` when there
        is none (the holds of ``dwell`` end the chain as well).
    final_dwell : float
        The dwells after the last motion, s.
    """

    kind: Int8Array
    start: FloatArray
    end: FloatArray
    center: FloatArray
    plane: Int8Array
    direction: Int8Array
    turns: IntArray
    feed: FloatArray
    inverse_time: FloatArray
    work_offset: FloatArray
    line: IntArray
    xy_rotation: FloatArray | None = None
    call_site: IntArray | None = None
    call_stacks: tuple[tuple[int, ...], ...] = ((),)
    control: FloatArray | None = None
    weights: FloatArray | None = None
    path: Int16Array | None = None
    path_modes: tuple[PathMode, ...] = DEFAULT_PATH_MODES
    dwell: FloatArray | None = None
    segment_flush: BoolArray | None = None
    final_dwell: float = 0.0

    def __len__(self) -> int:
        return int(self.kind.shape[0])

    def called_from(self, i: int) -> tuple[int, ...]:
        """Lines of the calls that led to motion ``i`` (outermost first; ``()`` at top level)."""
        if self.call_site is None:
            return ()
        return self.call_stacks[int(self.call_site[i])]

    def path_control(self) -> tuple[Int8Array, FloatArray, FloatArray]:
        """Each motion's path control: its :class:`PathControl` (int8), G64 P and Q, mm
        (float64), each ``(N,)``."""
        table = np.asarray(self.path_modes, dtype=np.float64).reshape(-1, 3)
        if self.path is None:
            row = np.broadcast_to(table[0], (len(self), 3))
        elif self.path.strides[0] == 0:  # one mode broadcast over every motion
            row = np.broadcast_to(table[int(self.path[0])] if len(self) else table[0],
                                  (len(self), 3))
        else:  # np.take: a few times faster than fancy indexing on 2-D arrays
            row = np.take(table, self.path, axis=0)
        return row[:, 0].astype(np.int8), row[:, 1].copy(), row[:, 2].copy()

    def first_spline(self) -> int | None:
        """The index of the first spline motion, ``None`` if there is none."""
        k = np.flatnonzero(self.kind == MotionKind.SPLINE)
        return int(k[0]) if k.size else None

    @staticmethod
    def empty() -> Motions:
        """No motion at all."""
        z3 = np.zeros((0, 3))
        return Motions(
            kind=np.zeros(0, np.int8),
            start=z3,
            end=z3.copy(),
            center=z3.copy(),
            plane=np.zeros(0, np.int8),
            direction=np.zeros(0, np.int8),
            turns=np.zeros(0, np.int64),
            feed=np.zeros(0),
            inverse_time=np.zeros(0),
            work_offset=z3.copy(),
            line=np.zeros(0, np.int64),
        )


@dataclass(frozen=True, eq=False)
class InterpretedProgram:
    """What the interpreter makes of a program: of one without errors, or, interpreted
    with ``partial``, of one with refused lines.

    Attributes
    ----------
    motions
        Every motion, in execution order.
    notices
        Words and blocks read but not acted on, and remarks (no M2/M30, ...), by line.
    lines
        Number of source lines.
    units
        Units the program *started* its motion in after its preamble (``"mm"`` or
        ``"inch"``): the units of the first motion, or of the last G20/G21 if no motion.
    refused
        The errors of the lines refused (``partial`` only; empty otherwise), in the
        order they were found, each with line, column and message.
    stopped_at
        The line the interpretation stopped at, a refused line whose effect is not known
        (its motions and the lines after it are not in ``motions``); 0 when it went to the
        end.
    """

    motions: Motions
    notices: tuple[Notice, ...] = field(default_factory=tuple)
    lines: int = 0
    units: str = "mm"
    refused: tuple[Diagnostic, ...] = field(default_factory=tuple)
    stopped_at: int = 0


def motion_rows(motions: Motions, idx: IntArray) -> Motions:
    """Motions ``idx`` (int, ``(K,)``) of ``motions`` (their curves need no other motion;
    the final dwell and call sites dropped)."""
    control = None if motions.control is None else motions.control[idx]
    rot = None if motions.xy_rotation is None else motions.xy_rotation[idx]
    return Motions(
        kind=motions.kind[idx],
        start=motions.start[idx],
        end=motions.end[idx],
        center=motions.center[idx],
        plane=motions.plane[idx],
        direction=motions.direction[idx],
        turns=motions.turns[idx],
        feed=motions.feed[idx],
        inverse_time=motions.inverse_time[idx],
        work_offset=motions.work_offset[idx],
        line=motions.line[idx],
        xy_rotation=rot,
        control=control,
        path=None if motions.path is None else motions.path[idx],
        path_modes=motions.path_modes,
        dwell=None if motions.dwell is None else motions.dwell[idx],
        segment_flush=None if motions.segment_flush is None else motions.segment_flush[idx],
    )


def concat_motions(parts: list[Motions]) -> Motions:
    """The motions of ``parts``, one after the other (call sites dropped)."""
    if not parts:
        return Motions.empty()

    def cat(name: str) -> FloatArray:
        out: FloatArray = np.concatenate([np.asarray(getattr(p, name)) for p in parts])
        return out

    control = None
    if any(p.control is not None for p in parts):
        control = np.concatenate([p.control if p.control is not None
                                  else np.full((len(p), 3), np.nan) for p in parts])
    rot = None
    if any(p.xy_rotation is not None for p in parts):
        rot = np.concatenate([p.xy_rotation if p.xy_rotation is not None
                              else np.zeros(len(p)) for p in parts])
    path = None
    if any(p.path is not None for p in parts):
        path = np.concatenate([p.path if p.path is not None
                               else np.zeros(len(p), np.int16) for p in parts])
    dwell = None
    if any(p.dwell is not None for p in parts):
        dwell = np.concatenate([p.dwell if p.dwell is not None else np.full(len(p), np.nan)
                                for p in parts])
    segment_flush = None
    if any(p.segment_flush is not None for p in parts):
        segment_flush = np.concatenate([p.segment_flush if p.segment_flush is not None
                                        else np.zeros(len(p), bool) for p in parts])
    return Motions(
        kind=cat("kind"),  # type: ignore[arg-type]
        start=cat("start"),
        end=cat("end"),
        center=cat("center"),
        plane=cat("plane"),  # type: ignore[arg-type]
        direction=cat("direction"),  # type: ignore[arg-type]
        turns=cat("turns"),  # type: ignore[arg-type]
        feed=cat("feed"),
        inverse_time=cat("inverse_time"),
        work_offset=cat("work_offset"),
        line=cat("line"),  # type: ignore[arg-type]
        xy_rotation=rot,
        control=control,
        # the parts are chunks of one run: the last one's table holds every mode
        path=path,
        path_modes=max((p.path_modes for p in parts), key=len),
        dwell=dwell,
        segment_flush=segment_flush,
        final_dwell=parts[-1].final_dwell,
    )
