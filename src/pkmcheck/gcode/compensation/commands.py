"""The interpreter's room for cutter radius compensation: G40, G41/G42, G41.1/G42.1.

It reads the block's words as LinuxCNC's ``convert_cutter_compensation_on/off`` do (the
radius from the tool table or from D, a negative radius swapping the side), keeps one
:class:`~pkmcheck.gcode.compensation.compensator.Compensator` from G41/G42 to G40, hands it every
programmed motion of the plane, and emits what it lets go through the interpreter's
``emit_line``/``emit_arc`` with the line, feed and call site of the block that made each
motion.

While compensation has a radius the interpreter's ``pos`` is the *programmed* point
(LinuxCNC's ``program_x``: incremental moves and missing axes are read from it); the tool
is at the compensator's point. After G40 the programmed point is current again while the
tool stays where compensation left it: :attr:`State.tool_at` says so until the next
motion, which starts there (the exit move).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from pkmcheck.errors import GcodeError
from pkmcheck.gcode.lexer import Word
from pkmcheck.gcode.motions import PLANE_AXES, MotionKind
from pkmcheck.gcode.rs274 import NAN
from pkmcheck.gcode.state import BlockError, Notices, State
from pkmcheck.gcode.tools import ToolTable

if TYPE_CHECKING:
    from pkmcheck.gcode.compensation.compensator import Compensated, Compensator

__all__ = ["RadiusComp", "check_mode_changes", "forbid_with_comp"]

Point = tuple[float, float, float]
#: what each compensated motion carries back: (line, feed mm/min, G93 F, call site)
Tag = tuple[int, float, float, int]
#: ``emit_line(kind, start, end, line=, feed=, site=)`` of the interpreter
EmitLine = Callable[..., None]
#: ``emit_arc(start, end, centre, plane, direction, turns, line=, feed=, site=)``
EmitArc = Callable[..., None]
#: What the M codes of group 5 do, for LinuxCNC's "Cannot ... with cutter radius
#: compensation on" (interp_convert.cc convert_m).
IO_WHAT = {62: "set motion output", 63: "set motion digital output",
           64: "set auxiliary digital output", 65: "set auxiliary digital output",
           66: "wait for digital input", 67: "set motion analog output",
           68: "set auxiliary analog output"}


_OUT_OF_RANGE = ("cutter compensation cannot offset this move: its coordinates are out of "
                 "range (expected finite numbers of a sensible size)")


def forbid_with_comp(st: State, column: int, message: str) -> None:
    """LinuxCNC refuses many mode changes while G41/G42 is in force, any radius."""
    if st.cutter_comp:
        raise BlockError(column, message)


Codes = dict[int, tuple[int, Word]]
_ON = " with cutter radius compensation on"
#: group 0 codes refused while compensation is on, and what LinuxCNC says
_GROUP0 = {281: "Cannot set reference point with cutter compensation in effect",
           301: "Cannot set reference point with cutter compensation in effect",
           **dict.fromkeys((520, 920, 921, 922, 923),
                           "Cannot change axis offsets with cutter radius comp")}


def check_mode_changes(st: State, g: Codes, m: Codes, w: dict[str, Word]) -> None:
    """The block changes nothing LinuxCNC keeps fixed while G41/G42 is in force (any
    radius): tools, overrides, I/O, plane, tool offset, path control, retract mode, axis
    offsets, stored positions, the active coordinate system (interp_convert.cc, the
    CHKS on cutter_comp_side). Raises :class:`BlockError` at the code's word.

    Codes read before the block's G40/G41/G42 (execute_block order) see the mode in force
    before the block, the others the mode it sets.
    """
    gc = g.get(7)
    before = st.cutter_comp
    if not before and gc is None:
        return  # almost every block: nothing to check
    after = before if gc is None else gc[0] != 400
    if before:
        mg6 = m.get(6)
        if mg6 and mg6[0] == 6:
            raise BlockError(mg6[1].column, "Cannot change tools" + _ON)
        mg9 = m.get(9)
        if mg9:
            enable = mg9[0] == 48 or (mg9[0] != 49 and not ("p" in w and w["p"].value == 0))
            raise BlockError(mg9[1].column,
                             f"Cannot {'en' if enable else 'dis'}able overrides" + _ON)
        mg5 = m.get(5)
        if mg5:
            raise BlockError(mg5[1].column, f"Cannot {IO_WHAT[mg5[0]]}" + _ON)
        gp = g.get(2)
        if gp and gp[0] != (170, 180, 190)[st.plane]:
            raise BlockError(gp[1].column, "Cannot change planes" + _ON)
    if not after:
        return
    for group, what in ((8, "tool offset"), (13, "control mode"), (10, "retract mode")):
        code = g.get(group)
        if code:
            raise BlockError(code[1].column, f"Cannot change {what}" + _ON)
    g0 = g.get(0)
    if g0 and g0[0] in _GROUP0:
        raise BlockError(g0[1].column, _GROUP0[g0[0]])
    if g0 and g0[0] == 100 and "p" in w and (int(w["p"].value) - 1 == st.g5x_index
                                             or w["p"].value == 0):
        raise BlockError(g0[1].column, "Cannot change the active coordinate system" + _ON)


def _plane(st: State, p: list[float] | Point) -> Point:
    ia, ib, ic = PLANE_AXES[st.plane]
    return (p[ia], p[ib], p[ic])


def _program(st: State, q: Point) -> list[float]:
    ia, ib, ic = PLANE_AXES[st.plane]
    out = [0.0, 0.0, 0.0]
    out[ia], out[ib], out[ic] = q
    return out


@dataclass
class RadiusComp:
    """G40/G41/G42 state of one interpreter run (see the module docstring)."""

    state: State
    tools: ToolTable | None
    notices: Notices
    emit_line: EmitLine
    emit_arc: EmitArc
    #: the interpreter's call site now (which subroutine calls led to the block)
    call_site: Callable[[], int]
    #: compensation with a radius, from G41/G42 to G40
    comp: Compensator[Tag] | None = field(default=None, init=False)
    #: just after G40 (with a radius): the next motion must be straight
    arc_not_allowed: bool = field(default=False, init=False)

    # --- G40 / G41 / G42 -------------------------------------------------------------------

    def set_mode(self, code: int, word: Word, w: dict[str, Word], line: int) -> None:
        """Execute the block's G40, G41, G42, G41.1 or G42.1 (``code`` is G x 10)."""
        st = self.state
        if code == 400:
            self.off(word.column, line)
            return
        if st.cutter_comp:
            raise BlockError(word.column, "Cannot turn cutter radius comp on when on")
        # the compensator's module is loaded by the first program that turns it on
        from pkmcheck.gcode.compensation.compensator import Compensator, Side

        if st.plane == 2:
            raise BlockError(word.column, "Cutter radius compensation allowed only in XY, "
                             "XZ planes")
        name = f"G{word.text}"
        known: float | None  # None: no tool table to take it from (noticed)
        if code in (411, 421):
            if "d" not in w:
                raise BlockError(word.column, f"{name} with no D word")
            known = w["d"].value * st.scale / 2
        else:
            number = st.tool  # no D, or D0: the tool in the spindle (tool_table[0])
            if "d" in w:
                d = w["d"].value
                # interp_convert.cc is_near_int: (int)(d + .5) within .0001 of d (so a
                # negative D, or one beyond a C int, is "not a whole number" there too)
                near = math.trunc(d + 0.5) if -2**31 <= d + 0.5 < 2**31 else -2**31
                if not abs(near - d) < 0.0001:
                    raise BlockError(w["d"].column, f"{name} requires D word to be a whole "
                                     "number (a tool number)")
                number = near or st.tool
            known = self._tool_radius(number, w["d"].column if "d" in w else word.column,
                                      line)
        radius = 0.0 if known is None else known
        side = Side.LEFT if code in (410, 411) else Side.RIGHT
        if radius < 0:
            # a negative radius (a worn tool under a nominal one) runs on the other side
            radius = -radius
            side = Side.RIGHT if side == Side.LEFT else Side.LEFT
        st.cutter_comp = True
        st.cutter_comp_code = 410 if side == Side.LEFT else 420
        if radius == 0.0:
            if known is not None:
                self.notices.note("G41", line, "cutter compensation with zero radius: no "
                                  "effect")
            return
        at = st.tool_at
        self.comp = Compensator(side, radius, _plane(st, st.pos),
                                _plane(st, st.to_program(at)) if at is not None else None,
                                inch=st.scale != 1.0)
        st.tool_at = None

    def _tool_radius(self, number: int, column: int, line: int) -> float | None:
        """Radius of tool ``number`` (0: none in the spindle), mm; ``None`` when there
        is no tool table (noticed)."""
        if number == 0:
            return 0.0
        entry = self.tools.get(number) if self.tools is not None else None
        if entry is None:
            if self.tools is not None:
                raise BlockError(column, f"Requested tool {number} not found in the tool "
                                 "table")
            self.notices.note(f"radius-T{number}", line, f"cutter compensation uses tool "
                              f"{number}, but no tool table was given: checked with radius 0")
            return None
        return entry.diameter / 2

    def off(self, column: int, line: int) -> None:
        """G40 (convert_cutter_compensation_off): held-back motions go as they are, the
        programmed point is current again, the next motion must be straight."""
        st = self.state
        comp = self.comp
        if comp is not None:
            if not comp.first:
                self.flush(column, line)
                self.arc_not_allowed = True
            if not comp.first or comp.start is not None:
                st.tool_at = st.to_machine(_program(st, comp.tool))
            self.comp = None
        st.cutter_comp = False
        st.cutter_comp_code = 400
        st.comp_current = None

    def program_end(self) -> None:
        """M2/M30 after :meth:`flush`: compensation is off."""
        self.comp = None
        self.state.cutter_comp = False
        self.state.cutter_comp_code = 400
        self.state.comp_current = None

    # --- motions ---------------------------------------------------------------------------

    def straight(self) -> None:
        """A G0/G1 is being made (with or without compensation)."""
        self.arc_not_allowed = False

    def check_arc(self, column: int) -> None:
        """An arc is about to be made: not as the move just after G40."""
        if self.arc_not_allowed:
            raise BlockError(column, "The move just after exiting cutter compensation mode "
                             "must be straight, not an arc")

    def move(self, kind: MotionKind, line: int, column: int, target: list[float],
             center: tuple[float, float] = (NAN, NAN), turn: int = 0) -> None:
        """Hand one programmed motion (program coordinates, mm; arcs: the programmed
        centre in the plane and the signed turn count) to the compensator."""
        from pkmcheck.gcode.compensation.compensator import Programmed, find_turn

        st = self.state
        comp = self.comp
        assert comp is not None
        end = _plane(st, target)
        feed = NAN if kind == MotionKind.RAPID else st.feed
        if st.inverse_time and kind != MotionKind.RAPID:
            # G93: LinuxCNC sets the rate from the programmed length (inverse_time_rate_*);
            # the compensated motions run at that rate, whatever their own length
            sa, sb, sn = _plane(st, st.pos)
            if kind == MotionKind.ARC:
                radius = math.hypot(center[0] - sa, center[1] - sb)
                sweep = find_turn(sa, sb, center[0], center[1], turn, end[0], end[1])
                length = math.hypot(radius * sweep, end[2] - sn)
            else:
                length = math.dist(st.pos, target)
            feed = max(0.1 * st.scale, length * st.feed)
        comp.inch = st.scale != 1.0
        try:
            done = comp.move(Programmed(kind, end, line, column,
                                        (line, feed, NAN, self.call_site()), center, turn))
        except GcodeError as exc:
            raise self._failed(column, exc.diagnostics[0].message) from None
        except (ValueError, OverflowError, ZeroDivisionError):
            raise self._failed(column, _OUT_OF_RANGE) from None
        self._emit(done)
        st.pos = target
        st.comp_current = _program(st, comp.current)

    def flush(self, column: int, line: int) -> None:
        """G40, M0/M1/M60, M2/M30: the held-back motions go (LinuxCNC convert_stop)."""
        comp = self.comp
        if comp is None:
            return
        comp.inch = self.state.scale != 1.0
        try:
            done = comp.flush(line, column)
        except GcodeError as exc:
            raise self._failed(column, exc.diagnostics[0].message) from None
        except (ValueError, OverflowError, ZeroDivisionError):
            raise self._failed(column, _OUT_OF_RANGE) from None
        self._emit(done)

    def _failed(self, column: int, message: str) -> BlockError:
        """The block's error. The compensator is dropped: the motion it holds back is the
        one in error, and handing it on later (at M2, say) would report the error again on
        a line without it; what follows runs uncompensated (LinuxCNC stops at the first)."""
        self.comp = None
        return BlockError(column, message)

    def _emit(self, done: list[Compensated[Tag]]) -> None:
        st = self.state
        ia, ib, _ = PLANE_AXES[st.plane]
        for c in done:
            start = _program(st, c.start)
            line, feed, inv, site = c.payload
            end_m = st.to_machine(_program(st, c.end))
            if c.kind == MotionKind.ARC:
                center = list(start)
                center[ia], center[ib] = c.center
                self.emit_arc(st.to_machine(start), end_m, st.to_machine(center), st.plane,
                              1 if c.turn > 0 else -1, abs(c.turn) - 1, line=line,
                              feed=(feed, inv), site=site)
            else:
                self.emit_line(c.kind, st.to_machine(start), end_m, line=line,
                               feed=(feed, inv), site=site)
