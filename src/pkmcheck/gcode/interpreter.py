"""The general RS274/NGC interpreter: one block at a time, LinuxCNC's semantics.

Almost all lines of CAM output are plain modal moves; those go through the vectorized
path of :mod:`pkmcheck.gcode.fast` in runs. This module handles every other line; the
modal state both paths share is :class:`pkmcheck.gcode.state.State`.

The order in which a block's words take effect is LinuxCNC's ``execute_block``
(``src/emc/rs274ngc/interp_execute.cc``): feed mode, F, S, T, M6, spindle, coolant,
overrides, dwell, plane, units, cutter compensation, tool length, coordinate system,
path control, distance modes, retract mode, G10/G28/G30/G92 (group 0), motion, stop.

Every motion leaves through :meth:`Interpreter.emit_line` or :meth:`Interpreter.emit_arc`
(machine coordinates, the block's line): the one place where programmed moves become
motions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from pkmcheck.bounds import DEFAULT_MAX_MOTIONS
from pkmcheck.errors import Diagnostic
from pkmcheck.gcode.arcs import arc_centre_ijk, arc_centre_r
from pkmcheck.gcode.compensation.commands import RadiusComp, check_mode_changes, forbid_with_comp
from pkmcheck.gcode.expr import LangLine
from pkmcheck.gcode.lexer import Block, Word
from pkmcheck.gcode.motionbuf import MotionBuffer
from pkmcheck.gcode.motions import PLANE_AXES, MotionKind, Notice
from pkmcheck.gcode.nurbs_block import (
    NurbsPoint,
    nurbs_end,
    nurbs_left_open,
    nurbs_point,
    refuse_curve_modes,
)
from pkmcheck.gcode.params import Parameters
from pkmcheck.gcode.rs274 import (
    AXES,
    CYCLE_G,
    GROUP_OF_G,
    GROUP_OF_M,
    MAX_ERRORS,
    MAX_TURNS,
    MM_PER_INCH,
    NAN,
    PROBE_G,
    RADIUS_TOL_INCH_AS_MM,
    RADIUS_TOL_MM,
    UNSUPPORTED_G,
)
from pkmcheck.gcode.state import BlockError, EndOfProgramError, Notices, State
from pkmcheck.gcode.tools import ToolEntry, ToolTable
from pkmcheck.kinematics.setup import WORK_OFFSET_NAMES, MachineSetup

if TYPE_CHECKING:
    from pkmcheck.gcode.modal_save import SavedModes as ModesContext

__all__ = ["DEFAULT_MAX_MOTIONS", "Interpreter"]



@dataclass
class _Parsed:
    """A block sorted by word kind, values as read (program units)."""

    g: dict[int, tuple[int, Word]]  # group -> (code*10, word)
    m: dict[int, tuple[int, Word]]
    words: dict[str, Word]
    first_col: int


def _check_finite(st: State, p: _Parsed) -> None:
    """Every number the block left in the state is finite (a product or a sum of offsets
    may overflow even where each word fits a double)."""
    values = (*st.pos, *st.g92, *st.g5x[st.g5x_index], *st.tool_offset, st.feed,
              st.rot[st.g5x_index], *st.offset(), *st.to_machine(st.pos))
    total = sum(values)
    if total - total == 0.0:  # finite (an inf or NaN anywhere makes it NaN)
        return
    if all(math.isfinite(v) for v in values):
        return
    words = sorted((w for a, w in p.words.items() if a in "xyzijkrf"), key=lambda w: w.column)
    scaled = [w for w in words if not math.isfinite(w.value * st.scale)]
    col = (scaled or words)[0].column if words else p.first_col
    raise BlockError(col, "the block makes a coordinate, offset or feed that is not a "
                     "finite number (overflow: values must stay within about 1.8e308 mm)")


#: The words that give an end point: the axes and the polar radius and angle.
_AXIS_WORDS = (*AXES, "@", "^")
#: M codes that read a P word (LinuxCNC check_other_codes): the overrides and adaptive
#: feed M50-M53 (P0 off, otherwise on), the I/O M62-M66 (the pin), M19 (the direction).
_M_WITH_P = {9: frozenset((50, 51, 52, 53)), 5: frozenset((62, 63, 64, 65, 66)),
             7: frozenset((19,))}


def _m_takes_p(m: dict[int, tuple[int, Word]]) -> bool:
    """Whether an M code of the block uses the block's P word."""
    for group, codes in _M_WITH_P.items():
        code = m.get(group)
        if code is not None and code[0] in codes:
            return True
    return False


class Interpreter:
    """Runs a program over a line source; see :func:`interpret`."""

    def __init__(self, machine: MachineSetup, tools: ToolTable | None, name: str,
                 capacity: int = 1024) -> None:
        self.machine = machine
        self.tools = tools
        self.name = name
        g5x = [list(machine.offset(n)) for n in WORK_OFFSET_NAMES]
        self.state = State(
            pos=[0.0, 0.0, 0.0],
            g5x=[[float(v) for v in o] for o in g5x],
            rot=[0.0] * 9,
            stored={k: list(machine.stored_position(k)) for k in ("G28", "G30")},
        )
        ix, iy, iz = machine.initial_position
        self.state.pos = self.state.to_program((ix, iy, iz))
        self.out = MotionBuffer(capacity)
        self.notices = Notices()
        self.diags: list[Diagnostic] = []
        self.ended = False
        self.percent_mode = False
        self.seen_code = False
        self.line = 0
        self.params = Parameters(self.state, tools)
        #: lines of the language read so far, by (source key, line index)
        self.lang_cache: dict[tuple[str, int], LangLine] = {}
        self.block_cache: dict[tuple[str, int], Block] = {}
        #: call site of the motions made now (index into call_stacks)
        self.call_site = 0
        self.call_stacks: list[tuple[int, ...]] = [()]
        self._sites: dict[tuple[int, ...], int] = {(): 0}
        self.max_motions = DEFAULT_MAX_MOTIONS
        #: Set when :meth:`charge` refused motions: the bound, its value, and the index
        #: of its diagnostic (raised as :class:`~pkmcheck.errors.BudgetError`).
        self.budget_hit: tuple[str, int, int] | None = None
        #: what sets :attr:`max_motions`, for the message that refuses a program beyond it
        self.motions_setting = "the interpreter's default"
        #: keep the lines read (the program loops or calls: lines run again)
        self.keep_lines = False
        #: full turns of arcs beyond the first: they count against max_motions
        self.extra_turns = 0
        #: M70/M73 saved modal state, by call level
        self.contexts: dict[int, ModesContext] = {}
        self.cc = RadiusComp(self.state, tools, self.notices, self.emit_line, self.emit_arc,
                             lambda: self.call_site)
        #: the control points of the G5.2 block read so far (LinuxCNC keeps them until
        #: G5.3, or until a G5.2 in another motion mode starts again)
        self.nurbs: list[NurbsPoint] = []
        self.nurbs_order = 3

    # --- reporting -----------------------------------------------------------------------

    def note(self, key: str, line: int, message: str) -> None:
        """Record a notice; repeated notices of one kind are counted, not repeated."""
        self.notices.note(key, line, message)

    def error(self, line: int, column: int, message: str) -> None:
        """Record an error at ``line``, ``column`` (at most :data:`MAX_ERRORS`)."""
        if len(self.diags) < MAX_ERRORS:
            self.diags.append(Diagnostic(line, column, message, self.name))

    def notices_out(self) -> tuple[Notice, ...]:
        """The notices, by line."""
        return self.notices.out()

    # --- motions: the one place programmed moves become motions ----------------------------

    def _start(self, start_m: tuple[float, float, float]) -> tuple[float, float, float]:
        """Where a motion really starts: after G40 the tool is still at its compensated
        point, and the first motion after goes from there."""
        st = self.state
        if st.tool_at is None:
            return start_m
        at = st.tool_at
        st.tool_at = None
        return at

    def emit_line(self, kind: int, start_m: tuple[float, float, float],
                  end_m: tuple[float, float, float], *, line: int | None = None,
                  feed: tuple[float, float] | None = None, site: int | None = None) -> None:
        """A straight motion (rapid or feed) from ``start_m`` to ``end_m``, machine mm;
        ``line``, ``feed`` (mm/min, G93 F) and the call ``site`` default to the block's
        (compensation makes motions of earlier blocks)."""
        st = self.state
        if st.first_motion_units is None:
            st.first_motion_units = st.units_name()
        off = st.offset()
        if feed is None:
            rapid = kind == MotionKind.RAPID
            feed = (NAN if rapid or st.inverse_time else st.feed,
                    st.feed if (not rapid and st.inverse_time) else NAN)
            if st.tool_at is not None and not rapid and st.inverse_time:
                # the exit move after G40 runs at the rate of its programmed length
                feed = (max(0.1 * st.scale, math.dist(start_m, end_m) * st.feed), NAN)
        self.out.add((float(kind), *self._start(start_m), *end_m, NAN, NAN, NAN, 0.0, 0.0,
                      0.0, *feed, *off, float(self.line if line is None else line),
                      st.rot[st.g5x_index], float(self.call_site if site is None else site)))

    def emit_arc(self, start_m: tuple[float, float, float], end_m: tuple[float, float, float],
                 center_m: tuple[float, float, float], plane: int, direction: int,
                 turns: int, *, line: int | None = None,
                 feed: tuple[float, float] | None = None, site: int | None = None) -> None:
        """An arc (``direction`` +1 G3, -1 G2; ``turns`` beyond the first), machine mm."""
        st = self.state
        if st.first_motion_units is None:
            st.first_motion_units = st.units_name()
        off = st.offset()
        if feed is None:
            feed = (NAN if st.inverse_time else st.feed, st.feed if st.inverse_time else NAN)
        self.out.add((float(MotionKind.ARC), *self._start(start_m), *end_m, *center_m,
                      float(plane), float(direction), float(turns), *feed, *off,
                      float(self.line if line is None else line), st.rot[st.g5x_index],
                      float(self.call_site if site is None else site)))

    def emit_spline(self, start_m: tuple[float, float, float],
                    controls: tuple[tuple[float, float, float], tuple[float, float, float]],
                    end_m: tuple[float, float, float], *, line: int | None = None,
                    weights: tuple[float, float, float, float] | None = None) -> None:
        """A cubic Bézier curve from ``start_m`` to ``end_m`` with inner control points
        ``controls``, machine mm (a G5, or a G5.1 raised to a cubic), at the block's feed;
        with ``weights``, the rational cubic of a NURBS piece (``line`` the line of its
        last control point)."""
        st = self.state
        if st.first_motion_units is None:
            st.first_motion_units = st.units_name()
        off = st.offset()
        self.out.add_spline((float(MotionKind.SPLINE), *self._start(start_m), *end_m,
                             *controls[0], 0.0, 0.0, 0.0, st.feed, NAN, *off,
                             float(self.line if line is None else line),
                             st.rot[st.g5x_index], float(self.call_site)),
                            controls[1], weights)

    def finish(self) -> None:
        """The end of the file (or a closing '%'): compensation lets its motions go."""
        nurbs_left_open(self)
        try:
            self.cc.flush(1, self.line)
        except BlockError as exc:
            self.error(self.line, exc.column, exc.message)
        self.cc.program_end()

    def _modal_context(self, code: int, col: int) -> None:
        """M70 save, M71 invalidate, M72 restore, M73 save to restore on return, the
        context of the current call level (see :mod:`pkmcheck.gcode.modal_save`)."""
        from pkmcheck.gcode import modal_save  # loaded by the first M70-M73

        level = len(self.call_stacks[self.call_site])
        if code in (70, 73):
            self.contexts[level] = modal_save.save(self.state, code == 73 and level > 0)
            return
        saved = self.contexts.get(level)
        if code == 71:
            if saved is not None:
                saved.valid = False
            return
        if saved is None or not saved.valid:
            raise BlockError(col, "M72: no saved modal state to restore at this call level "
                             "(M70 or M73 first; M71 invalidates it)")
        self._restore_modes(saved, col)

    def _restore_modes(self, saved: ModesContext, col: int) -> None:
        """Run the blocks that bring the saved modes back, as LinuxCNC does."""
        from pkmcheck.gcode.lexer import lex_line
        from pkmcheck.gcode.modal_save import restore_lines

        for text in restore_lines(saved, self.state):
            diags: list[Diagnostic] = []
            block = lex_line(text, self.line, diags)
            assert block is not None, diags
            try:
                self.run_block(block)
            except BlockError as exc:
                raise BlockError(col, f"restoring the saved modal state ('{text}') "
                                 f"failed: {exc.message}") from None

    def set_call_lines(self, lines: tuple[int, ...]) -> None:
        """The calls in progress changed: motions from now on carry ``lines``.

        A call starts with no saved modal state; a return restores the one its M73 saved
        (LinuxCNC leave_context)."""
        before = len(self.call_stacks[self.call_site])
        if self.contexts:
            if len(lines) > before:
                self.contexts.pop(len(lines), None)
            elif len(lines) < before:
                saved = self.contexts.pop(before, None)
                if saved is not None and saved.auto and saved.valid:
                    self._set_site(lines)
                    self._restore_modes(saved, 1)
                    return
        self._set_site(lines)

    def _set_site(self, lines: tuple[int, ...]) -> None:
        site = self._sites.get(lines)
        if site is None:
            site = self._sites[lines] = len(self.call_stacks)
            self.call_stacks.append(lines)
        self.call_site = site

    def charge(self, motions: int, col: int) -> None:
        """Count ``motions`` more against :attr:`max_motions` before making them."""
        if self.out.count + self.extra_turns + motions > self.max_motions:
            self.budget_hit = ("max_motions", self.max_motions, len(self.diags))
            raise BlockError(col, f"the program makes more than {self.max_motions:,} "
                             f"motions (the bound on motions, set by {self.motions_setting}: "
                             "raise it for a program this long; else an endless loop?)")

    # --- parsing -------------------------------------------------------------------------

    def parse(self, block: Block) -> _Parsed:
        g: dict[int, tuple[int, Word]] = {}
        m: dict[int, tuple[int, Word]] = {}
        words: dict[str, Word] = {}
        for w in block.words:
            if w.letter == "g":
                if not abs(w.value) < 10_000:
                    raise BlockError(w.column, f"G{w.text} is not a G code")
                code = round(w.value * 10)
                if abs(w.value * 10 - code) > 1e-4 or code < 0:
                    raise BlockError(w.column, f"G{w.text} is not a G code")
                if code in UNSUPPORTED_G:
                    raise BlockError(w.column, UNSUPPORTED_G[code])
                group = GROUP_OF_G.get(code)
                if group is None:
                    raise BlockError(w.column, f"unknown G code G{w.text}")
                if group == 1 and group in g and 800 in (code, g[group][0]):
                    # LinuxCNC's read_g lets G80 share a block with another motion code
                    # (Fanuc-style "G00 G80"): the other one is the block's motion
                    if code == 800:
                        continue
                    g[group] = (code, w)
                    continue
                if group in g:
                    raise BlockError(w.column, "two G codes from the same modal group "
                                      f"(G{g[group][1].text} and G{w.text})")
                g[group] = (code, w)
            elif w.letter == "m":
                if w.value != int(w.value) or w.value < 0:
                    raise BlockError(w.column, f"M{w.text} is not an M code")
                code = int(w.value)
                if 100 <= code <= 199:
                    raise BlockError(w.column, f"user M code M{code} is not supported")
                mgroup = GROUP_OF_M.get(code)
                if mgroup is None:
                    raise BlockError(w.column, f"unknown M code M{w.text}")
                if mgroup in m:
                    raise BlockError(w.column, "two M codes from the same modal group "
                                      f"(M{m[mgroup][1].text} and M{w.text})")
                m[mgroup] = (code, w)
            else:
                if w.letter in words and w.letter not in "@^":
                    # LinuxCNC's read_atsign/read_carat keep the last of a repeated one
                    raise BlockError(w.column, f"{w.letter.upper()} word given twice in one "
                                      "block")
                if w.letter in "abcuvw":
                    raise BlockError(w.column, f"no {w.letter.upper()} axis on this "
                                      "machine (it has X, Y and Z)")
                words[w.letter] = w
        if "@" in words or "^" in words:
            self._check_polar(words)
        return _Parsed(g, m, words, block.words[0].column if block.words else 1)

    def _check_polar(self, words: dict[str, Word]) -> None:
        """LinuxCNC's enhance_block: polar coordinates replace X and Y, in G17 only (the
        plane in force before the block)."""
        polar = words["@"] if "@" in words else words["^"]
        if self.state.plane != 0:
            raise BlockError(polar.column, "polar coordinates (@ radius, ^ angle) can only "
                             "be used in the G17 plane")
        for a in "xy":
            if a in words:
                raise BlockError(words[a].column, "polar coordinates (@, ^) and an "
                                 f"{a.upper()} word in one block: give one or the other")

    # --- the block -------------------------------------------------------------------------

    def run_block(self, block: Block) -> None:
        """Execute one block (LinuxCNC's ``execute_block`` order)."""
        st = self.state
        p = self.parse(block)
        motion = self._motion_to_be(p)
        self._check_unused_words(p, motion)
        check_mode_changes(st, p.g, p.m, p.words)
        self._feed_tool_spindle(p)
        self._modes(p)
        g = p.g
        group0 = g.get(0)
        g0code = group0[0] if group0 else None
        sc = st.scale
        # 19. group 0
        if g0code is not None and g0code not in (40, 530):
            self._group0(g0code, group0[1] if group0 else None, p.words, sc)
        # 20. motion
        motion_word = g.get(1)
        if motion_word and motion_word[0] not in CYCLE_G:
            st.cycle_il_flag = False
        if motion >= 0:
            self._motion(motion, motion_word, p, sc, g0code == 530)
        # 21. stop
        mg4 = p.m.get(4)
        if mg4:
            code = mg4[0]
            self.cc.flush(mg4[1].column, self.line)
            if code in (2, 30):
                self._program_end()
                raise EndOfProgramError
            self.note(f"M{code}", self.line, f"M{code} program pause read; the path "
                      "continues")
        _check_finite(st, p)
        st.version += 1

    def _motion_to_be(self, p: _Parsed) -> int:
        """LinuxCNC's enhance_block: which motion the block makes (G code x 10), -1 none."""
        st = self.state
        w = p.words
        g = p.g
        motion_word = g.get(1)
        group0 = g.get(0)
        g0code = group0[0] if group0 else None
        polar = "@" in w or "^" in w
        axis_given = polar or any(a in w for a in AXES)
        g53 = g0code == 530
        g431 = 8 in g and g[8][0] == 431
        # LinuxCNC's enhance_block: which motion the block makes (motion_to_be), -1 none
        covets = g0code in (100, 280, 300, 520, 920)  # group 0 codes that take the axes
        motion = -1
        if motion_word:
            mcol = motion_word[1].column
            if motion_word[0] == 800:
                if axis_given and not covets:
                    raise BlockError(w[next(a for a in _AXIS_WORDS if a in w)].column,
                                      "axis words with G80: cancel the cycle in a block of "
                                      "its own")
            else:
                if covets:
                    raise BlockError(mcol, "two G codes that both use axis values (group 0 "
                                      "and motion) in one block")
                if not axis_given and motion_word[0] not in (0, 10, 20, 30, 52):
                    raise BlockError(mcol, f"G{motion_word[1].text} without any axis word "
                                      "(all axes missing with motion code)")
            motion = motion_word[0]
            if g0code == 53 and motion not in (52, 800):
                raise BlockError(mcol, "Between G5.2 and G5.3 codes, only additional G5.2 "
                                 "codes are allowed.")
        elif covets:
            pass
        elif axis_given:
            if st.motion < 0 and not g431:
                raise BlockError(w[next(a for a in _AXIS_WORDS if a in w)].column,
                                  "axis words without a motion mode (G0, G1, ...) to use them")
            if not g431:
                motion = st.motion
        elif any(k in w for k in "ijk") and st.motion in (20, 30):
            motion = st.motion  # a block like "I1" in arc mode is an arc
        if polar:
            pw = w["@"] if "@" in w else w["^"]
            if covets or motion < 0:
                raise BlockError(pw.column, "polar coordinates (@, ^) can only be used for "
                                 "motion")
            if g53:
                raise BlockError(pw.column, "polar coordinates (@, ^) cannot be used with "
                                 "G53")
        if g53 and motion not in (0, 10):
            raise BlockError(group0[1].column if group0 else 1, "G53 needs G0 or G1")
        return motion

    def _feed_tool_spindle(self, p: _Parsed) -> None:
        """Steps 2-9 of execute_block: feed mode, F, S, T, M6/M61, spindle, coolant, I/O."""
        st = self.state
        w = p.words
        g = p.g
        sc = st.scale
        # 2. feed mode
        fm = g.get(5)
        if fm is not None:
            # any G93/G94 sets the feed to 0 (LinuxCNC convert_feed_mode), so the next
            # feed move needs an F
            st.inverse_time = fm[0] == 930
            st.feed = 0.0
        # 3. F: read in the units in force before this block's G20/G21, as LinuxCNC's
        # SET_FEED_RATE precedes USE_LENGTH_UNITS (execute_block order).
        if "f" in w:
            f = w["f"].value
            if f < 0:
                raise BlockError(w["f"].column, "negative F word")
            st.feed = f if st.inverse_time else f * sc
        # 4. S
        if "s" in w:
            if w["s"].value < 0:
                raise BlockError(w["s"].column, "negative spindle speed (S)")
            st.speed = w["s"].value
            self.note("S", self.line, "S (spindle speed) read; speeds are not part of the "
                      "motion model")
        # 5. T
        if "t" in w:
            t = w["t"].value
            if t < 0 or t != int(t):
                raise BlockError(w["t"].column, "T must be a whole number >= 0")
            if self.tools is not None and int(t) != 0 and self.tools.get(int(t)) is None:
                # LinuxCNC (convert_tool_select): "Requested tool %d not found in the tool
                # table"; without a table pkmcheck does not check T at all
                raise BlockError(w["t"].column, f"tool {int(t)} is not in the tool table")
            st.selected_tool = int(t)
            self.note("T", self.line, "T (tool select) read; the tool is only used by "
                      "G43 without H")
        # 6. M6 / M61
        mg6 = p.m.get(6)
        if mg6:
            if mg6[0] == 6:
                st.tool = st.selected_tool
                self.note("M6", self.line, "M6 tool change: no motion is made for it (the "
                          "tool-change position is not modelled); lengths apply with G43")
            else:
                if "q" not in w:
                    raise BlockError(mg6[1].column, "M61 needs a Q word (tool number)")
                st.tool = int(w["q"].value)
        # 7. spindle
        mg7 = p.m.get(7)
        if mg7:
            code = mg7[0]
            if code == 19:
                self.note("M19", self.line, "M19 spindle orient not modelled")
            elif code >= 70:
                self._modal_context(code, mg7[1].column)
            else:
                st.spindle = {3: 1, 4: -1, 5: 0}[code]
                self.note(f"M{code}", self.line, f"M{code} (spindle) read; not part of "
                          "the motion model")
        # 8. coolant
        mg8 = p.m.get(8)
        if mg8:
            self.note(f"M{mg8[0]}", self.line, f"M{mg8[0]} (coolant) read; not part of "
                      "the motion model")
        mg9 = p.m.get(9)
        if mg9:
            self.note(f"M{mg9[0]}", self.line, f"M{mg9[0]} (override switch) read; not "
                      "modelled")
        mg5 = p.m.get(5)
        if mg5:
            self.note(f"M{mg5[0]}", self.line, f"M{mg5[0]} (digital/analog I/O) read; not "
                      "modelled")

    def _modes(self, p: _Parsed) -> None:
        """Steps 10-18 of execute_block: dwell, plane, units ... retract mode."""
        st = self.state
        w = p.words
        g = p.g
        group0 = g.get(0)
        g0code = group0[0] if group0 else None
        sc = st.scale
        # 10. dwell
        if g0code == 40:
            if "p" not in w:
                raise BlockError(group0[1].column if group0 else 1, "G4 needs a P word "
                                  "(dwell seconds)")
            if w["p"].value < 0:
                raise BlockError(w["p"].column, "negative dwell time")
            self.note("G4", self.line, "G4 dwell: a pause, not a motion")
        # 11. plane
        gp = g.get(2)
        if gp:
            st.plane = {170: 0, 180: 1, 190: 2}[gp[0]]
        # 12. units
        gu = g.get(6)
        if gu:
            st.scale = MM_PER_INCH if gu[0] == 200 else 1.0
            sc = st.scale
        # 13. cutter compensation
        gc = g.get(7)
        if gc:
            self.cc.set_mode(gc[0], gc[1], w, self.line)
        # 14. tool length
        gt = g.get(8)
        if gt:
            self._tool_length(gt, w, sc)
        # 15. coordinate system
        gcs = g.get(12)
        if gcs:
            forbid_with_comp(st, gcs[1].column, "Cannot change coordinate systems with "
                             "cutter radius compensation on")
            m = st.to_machine(st.pos)
            index = [540, 550, 560, 570, 580, 590, 591, 592, 593].index(gcs[0])
            if index != st.g5x_index:
                # parameters written while the system was in force take effect now
                self.params.reload_offsets()
            st.g5x_index = index
            st.pos = st.to_program(m)
        # 16. path control
        gpc = g.get(13)
        if gpc:
            self.note("G6x", self.line, "G61/G64 path control read; the path is checked as "
                      "programmed (exact path)")
        if g.get(14):
            self.note("G96", self.line, "G96/G97 spindle speed mode read; speeds are not "
                      "part of the motion model")
        # 17. distance modes
        gd = g.get(3)
        if gd:
            st.incremental = gd[0] == 910
        gda = g.get(4)
        if gda:
            st.ijk_absolute = gda[0] == 901
        # 18. retract mode
        gr = g.get(10)
        if gr:
            st.r_plane_retract = gr[0] == 990

    def _check_unused_words(self, p: _Parsed, motion: int) -> None:
        """LinuxCNC's check_other_codes: a word no code of the block uses is an error."""
        w = p.words
        g0 = p.g.get(0)
        g0code = g0[0] if g0 else None
        arc = motion in (20, 30)
        spline = motion in (50, 51)
        cycle = motion in CYCLE_G
        synced = motion in (330, 331)
        for letter in "ijk":
            if letter in w and not (arc or motion == 870 or (synced and letter == "k")
                                    or (spline and letter != "k")
                                    or (motion == 331 and letter == "i")):
                raise BlockError(w[letter].column, f"{letter.upper()} word with no G2 or G3 "
                                  "to use it")
        if synced:
            name = "G33" if motion == 330 else "G33.1"
            if "k" not in w:
                raise BlockError(p.first_col, f"{name} needs a K word (the distance per "
                                 "spindle revolution)")
            if "f" in w:
                raise BlockError(w["f"].column, f"F word with {name}: its feed is K times "
                                 "the spindle speed")
        m19 = p.m.get(7) is not None and p.m[7][0] == 19
        m66 = p.m.get(5) is not None and p.m[5][0] == 66
        if "r" in w and not (arc or cycle or g0code == 100 or m19):
            raise BlockError(w["r"].column, "R word with no G code that uses it")
        if "p" in w and not (arc or motion in (50, 52, 820, 860, 880, 890)
                             or g0code in (40, 100)
                             or (p.g.get(13) and p.g[13][0] == 640)
                             or _m_takes_p(p.m)):
            raise BlockError(w["p"].column, "P word with no G code that uses it")
        if "p" in w and m19:
            # LinuxCNC's check_other_codes: M19's P is the direction of the orient
            pv = w["p"].value
            if abs(pv - round(pv)) > 0.001 or not 0 <= round(pv) <= 2:
                raise BlockError(w["p"].column, "P of M19 must be 0, 1 or 2")
        if "q" in w and not (motion in (50, 730, 830) or (p.m.get(6) and p.m[6][0] == 61)
                             or (p.g.get(13) and p.g[13][0] == 640) or m19 or m66):
            raise BlockError(w["q"].column, "Q word with no G code that uses it")
        if "l" in w and not (cycle or g0code == 100 or m66 or motion == 52):
            raise BlockError(w["l"].column, "L word with no canned cycle or G10 to use it")
        if "h" in w and not (p.g.get(8) and p.g[8][0] in (430, 432)):
            raise BlockError(w["h"].column, "H word with no G43 to use it")
        if "d" in w and not (p.g.get(7) and p.g[7][0] in (410, 411, 420, 421)) and not (
                p.g.get(14) and p.g[14][0] == 960):
            raise BlockError(w["d"].column, "D word with no G41 or G42 to use it")

    def tool_entry(self, number: int, col: int, code: str, what: str) -> ToolEntry | None:
        """Tool ``number`` of the table; ``None`` for tool 0 or when no table was given
        (a notice says the tool is checked with zero ``what``); an error when the table
        does not have it."""
        if number == 0:
            return None
        if self.tools is None:
            self.note(f"no-tool-{number}", self.line, f"{code} uses tool {number}, but no "
                      f"tool table was given: checked with zero tool {what}")
            return None
        entry = self.tools.get(number)
        if entry is None:
            raise BlockError(col, f"{code} uses tool {number}, which is not in the tool "
                             "table")
        return entry

    def _tool_length(self, gt: tuple[int, Word], w: dict[str, Word], sc: float) -> None:
        st = self.state
        code, word = gt
        m = st.to_machine(st.pos)
        if code == 490:
            st.tool_offset = [0.0, 0.0, 0.0]
        elif code == 431:
            for i, a in enumerate(AXES):
                if a in w:
                    st.tool_offset[i] = w[a].value * sc
        else:
            if code == 432 and "h" in w and any(a in w for a in AXES):
                raise BlockError(word.column, "G43.2: cannot have both H and axis words")
            number = st.tool
            if "h" in w:
                h = w["h"].value
                if h < 0 or h != int(h):
                    raise BlockError(w["h"].column, "H must be a whole number >= 0")
                # H0 is the tool in the spindle (LinuxCNC convert_tool_length_offset)
                number = int(h) or st.tool
            col = w["h"].column if "h" in w else word.column
            entry = self.tool_entry(number, col, f"G{word.text}", "length")
            off: tuple[float, float, float] = entry.offset if entry else (0.0, 0.0, 0.0)
            if code == 430:
                st.tool_offset = list(off)
            else:  # G43.2 adds
                st.tool_offset = [a + b for a, b in zip(st.tool_offset, off, strict=True)]
        st.pos = st.to_program(m)

    def _group0(self, code: int, word: Word | None, w: dict[str, Word], sc: float) -> None:
        st = self.state
        col = word.column if word else 1
        if code == 100:
            self._g10(col, w, sc)
        elif code in (280, 300):
            self._home(code, w, sc)
        elif code in (281, 301):
            key = "G28" if code == 281 else "G30"
            st.stored[key] = list(st.to_machine(st.pos))
        elif code == 920:
            if not any(a in w for a in AXES):
                raise BlockError(col, "G92 needs at least one axis word")
            for i, a in enumerate(AXES):
                if a in w:
                    v = w[a].value * sc
                    st.g92[i] = st.pos[i] + st.g92[i] - v
                    st.pos[i] = v
            st.g92_saved = list(st.g92)
        elif code == 53:
            nurbs_end(self, col)
        elif code == 520:
            # G52 (LinuxCNC 2.9): the given values become the G92-style offsets, in G90
            # and G91 alike; the current point keeps its machine position
            if not any(a in w for a in AXES):
                raise BlockError(col, "G52 needs at least one axis word")
            for i, a in enumerate(AXES):
                if a in w:
                    v = w[a].value * sc
                    st.pos[i] = st.pos[i] + st.g92[i] - v
                    st.g92[i] = v
            st.g92_saved = list(st.g92)
        elif code in (921, 922):
            m = st.to_machine(st.pos)
            st.g92 = [0.0, 0.0, 0.0]
            if code == 921:
                st.g92_saved = [0.0, 0.0, 0.0]
            st.pos = st.to_program(m)
        elif code == 923:
            m = st.to_machine(st.pos)
            st.g92 = list(st.g92_saved)
            st.pos = st.to_program(m)

    def _g10(self, col: int, w: dict[str, Word], sc: float) -> None:
        st = self.state
        if "l" not in w:
            raise BlockError(col, "G10 needs an L word (L2 or L20)")
        lval = w["l"].value
        if lval not in (2.0, 20.0):
            raise BlockError(w["l"].column, f"G10 L{w['l'].text} is not supported "
                              "(only L2 and L20)")
        if "p" not in w:
            raise BlockError(col, "G10 L2/L20 needs a P word (coordinate system 0-9)")
        pv = w["p"].value
        if pv != int(pv) or not 0 <= pv <= 9:
            raise BlockError(w["p"].column, "G10 P must be a coordinate system number 0 to 9")
        index = st.g5x_index if int(pv) == 0 else int(pv) - 1
        self.params.forget_pending(index)
        m = st.to_machine(st.pos)
        if lval == 2.0:
            for i, a in enumerate(AXES):
                if a in w:
                    st.g5x[index][i] = w[a].value * sc
            if "r" in w:
                st.rot[index] = w["r"].value
        else:
            # L20: the current point gets the given coordinates in system `index`
            saved = st.g5x_index
            st.g5x_index = index
            for i, a in enumerate(AXES):
                if a in w:
                    prog = st.to_program(m)
                    st.g5x[index][i] += prog[i] - w[a].value * sc
            if "r" in w:
                st.rot[index] = w["r"].value
            st.g5x_index = saved
        st.pos = st.to_program(m)

    def _target(self, w: dict[str, Word], sc: float) -> list[float]:
        st = self.state
        t = list(st.pos)
        for i, a in enumerate(AXES):
            if a in w:
                v = w[a].value * sc
                t[i] = st.pos[i] + v if st.incremental else v
        if "@" in w or "^" in w:
            t[0], t[1] = self._polar(t[0], t[1], w, sc)
        return t

    def _polar(self, x: float, y: float, w: dict[str, Word], sc: float
               ) -> tuple[float, float]:
        """The XY end point of polar words (LinuxCNC find_ends): in G90 the radius and
        angle around the program origin, a missing one taken from the current point; in
        G91 the radius and angle added to the current point's."""
        radius = w.get("@")
        angle = w.get("^")
        if not self.state.incremental:
            if radius is not None and angle is not None:
                r, theta = radius.value * sc, math.radians(angle.value)
            elif radius is not None:
                if x == 0.0 and y == 0.0:
                    raise BlockError(radius.column, "polar radius (@) without an angle (^) "
                                     "at the origin: give the angle")
                r, theta = radius.value * sc, math.atan2(y, x)
            else:
                assert angle is not None
                r, theta = math.hypot(y, x), math.radians(angle.value)
            return r * math.cos(theta), r * math.sin(theta)
        for word in (radius, angle):
            if word is None:
                continue
            if x == 0.0 and y == 0.0:
                raise BlockError(word.column, "incremental (G91) polar motion from the "
                                 "origin: its direction is not defined")
            r, theta = math.hypot(y, x), math.atan2(y, x)
            if word is radius:
                r += word.value * sc
            else:
                theta += math.radians(word.value)
            x, y = r * math.cos(theta), r * math.sin(theta)
        return x, y

    def _home(self, code: int, w: dict[str, Word], sc: float) -> None:
        """G28/G30: via the given point to the stored position (interp_convert.cc,
        convert_home): both traverses are made, the first one possibly of length 0."""
        st = self.state
        if st.cutter_comp:
            raise BlockError(1, "Cannot use g28 or g30 with cutter radius comp")
        start = st.to_machine(st.pos)
        inter = self._target(w, sc)
        inter_m = st.to_machine(inter)
        self.emit_line(MotionKind.RAPID, start, inter_m)
        stored = st.stored["G28" if code == 280 else "G30"]
        any_axis = any(a in w for a in AXES)
        home = tuple(stored[i] if (not any_axis or a in w) else inter_m[i]
                     for i, a in enumerate(AXES))
        home_m = (home[0], home[1], home[2])
        self.emit_line(MotionKind.RAPID, inter_m, home_m)
        st.pos = st.to_program(home_m)

    def _program_end(self) -> None:
        """M2/M30 (interp_convert.cc convert_stop): G54, no G92 (kept in its parameters),
        G17, G90, G94, G40, M5, M9, motion mode G1."""
        st = self.state
        m = st.to_machine(st.pos)
        st.g5x_index = 0
        st.g92 = [0.0, 0.0, 0.0]
        st.plane = 0
        st.incremental = False
        st.inverse_time = False
        self.cc.program_end()
        nurbs_left_open(self)
        st.spindle = 0
        st.motion = 10
        self.params.reload_offsets()
        st.pos = st.to_program(m)

    # --- motion --------------------------------------------------------------------------

    def _motion(self, motion: int, motion_word: tuple[int, Word] | None, p: _Parsed, sc: float,
                g53: bool) -> None:
        st = self.state
        w = p.words
        col = motion_word[1].column if motion_word else p.first_col
        if motion in (0, 10):
            self.cc.straight()
            if motion == 10:
                if st.inverse_time:
                    if "f" not in w:
                        raise BlockError(col, "G1 in inverse time (G93) needs an F word in "
                                          "its block")
                elif st.feed == 0.0:
                    raise BlockError(col, "G1 with zero feed rate: give F before the "
                                      "first feed move")
            start = st.to_machine(st.pos)
            if g53:
                if self.cc.comp is not None:
                    raise BlockError(col, "Cannot use g53 with cutter radius comp")
                if st.incremental:
                    raise BlockError(col, "G53 cannot be used in incremental mode (G91)")
                end_m = list(start)
                for i, a in enumerate(AXES):
                    if a in w:
                        end_m[i] = w[a].value * sc
                end = (end_m[0], end_m[1], end_m[2])
                target = st.to_program(end)
            else:
                target = self._target(w, sc)
                end = st.to_machine(target)
            st.motion = motion
            kind = MotionKind.RAPID if motion == 0 else MotionKind.LINE
            if self.cc.comp is not None:
                self.cc.move(kind, self.line, col, target)
                return
            self.emit_line(kind, start, end)
            st.pos = target
        elif motion in (20, 30):
            self._arc(motion, col, w, sc)
            st.motion = motion
        elif motion in (50, 51):
            self._spline(motion, col, w, sc)
        elif motion == 52:
            nurbs_point(self, col, w, sc)
        elif motion in PROBE_G:
            self._probe(motion, col, w, sc)
        elif motion in (330, 331):
            self._synced(motion, col, w, sc)
        elif motion == 800:
            st.motion = -1
            st.cycle_il_flag = False
        else:
            from pkmcheck.gcode.cycles import run_cycle  # loaded by the first canned cycle

            run_cycle(st, self.notices, self.line, motion, col, w, sc, self.emit_line,
                      self.charge)

    def _synced(self, motion: int, col: int, w: dict[str, Word], sc: float) -> None:
        """G33 and G33.1 (LinuxCNC convert_straight): straight moves whose feed follows the
        spindle, K (distance per revolution) times S. G33 goes to its end point; G33.1,
        rigid tapping, goes there and back to where it started, the spindle reversed and
        I times faster on the way out (I below 1 counts as 1)."""
        st = self.state
        name = "G33" if motion == 330 else "G33.1"
        if st.spindle == 0:
            raise BlockError(col, f"spindle not turning in {name} (give M3 or M4 first)")
        if st.cutter_comp:
            raise BlockError(col, f"{name} with cutter radius compensation on is not "
                             "supported")
        if st.speed == 0.0:
            raise BlockError(col, f"{name} with zero spindle speed: the move would not "
                             "advance (give S)")
        feed = w["k"].value * sc * st.speed
        if feed <= 0.0:
            raise BlockError(w["k"].column, f"{name} needs a positive K (distance per "
                             "revolution)")
        target = self._target(w, sc)
        start = st.to_machine(st.pos)
        end = st.to_machine(target)
        self.emit_line(MotionKind.LINE, start, end, feed=(feed, NAN))
        if motion == 331:
            scale = max(w["i"].value, 1.0) if "i" in w else 1.0
            self.emit_line(MotionKind.LINE, end, start, feed=(feed * scale, NAN))
        else:
            st.pos = target
        self.note(name, self.line, f"{name} spindle-synchronised move: checked at K times "
                  "S, the speed the spindle is programmed to; the real feed follows the "
                  "spindle's speed")
        st.motion = motion

    def _probe(self, motion: int, col: int, w: dict[str, Word], sc: float) -> None:
        """G38.2-G38.5 (LinuxCNC convert_probe): a straight feed move towards the target
        that stops where the probe touches (G38.2, G38.3) or leaves contact (G38.4,
        G38.5). Where that is cannot be known: the whole path to the target is checked,
        the worst case, and what follows runs as if contact came at the target (its
        position in #5061-#5063, #5070 = 1)."""
        st = self.state
        name = f"G38.{motion - 380}"
        if st.cutter_comp:
            raise BlockError(col, f"{name}: cannot probe with cutter radius compensation on")
        if st.inverse_time:
            raise BlockError(col, f"{name}: probing in inverse time (G93) has no defined "
                             "speed: probe in G94")
        if st.feed == 0.0:
            raise BlockError(col, f"{name}: cannot probe with zero feed rate (give F)")
        target = self._target(w, sc)
        if motion in (382, 384) and target == st.pos:
            raise BlockError(col, f"{name}: the start point is the probe point (no move to "
                             "probe along)")
        self.emit_line(MotionKind.LINE, st.to_machine(st.pos), st.to_machine(target))
        self.note(name, self.line, f"{name} probe move: its whole path to the target is "
                  "checked; the real stop point depends on contact, and what follows is "
                  "checked as if the probe stopped at its target (#5061-#5063 the target, "
                  "#5070 = 1)")
        st.pos = target
        values = self.params.values
        values[5061:5064] = [v / st.scale for v in target]
        values[5070] = 1.0
        st.motion = motion

    def _spline(self, motion: int, col: int, w: dict[str, Word], sc: float) -> None:
        """G5 (cubic) and G5.1 (quadratic) splines, as LinuxCNC's convert_spline builds
        them (interp_convert.cc): in XY only, Z not moved. G5's control points are the
        start, start + (I, J), end + (P, Q) and the end; without I and J the first is
        the start minus the previous G5's (P, Q) (LinuxCNC's cycle_i, cycle_j, which G87
        shares), so consecutive G5 blocks join tangentially. G5.1's are the start,
        start + (I, J) and the end. The motion mode is left as it was (LinuxCNC's
        convert_spline does not set it). The curve is kept exact: G5.1's quadratic
        becomes the cubic with the same points at every parameter (degree elevation)."""
        st = self.state
        name = "G5" if motion == 50 else "G5.1"
        refuse_curve_modes(st, col, name, "a spline", "splines")
        if st.feed == 0.0:
            raise BlockError(col, f"{name} with zero feed rate: give F before the first "
                             "feed move")
        if "z" in w:
            raise BlockError(w["z"].column, f"{name}: splines may not have motion in Z")
        has_i, has_j = "i" in w, "j" in w
        if motion == 51:
            if not (has_i and has_j):
                raise BlockError(col, "must specify both I and J with G5.1")
        else:
            if has_i != has_j:
                raise BlockError(w["i" if has_i else "j"].column, "G5: must specify both I "
                                 "and J, or neither")
            if "p" not in w or "q" not in w:
                raise BlockError(col, "must specify both P and Q with G5")
        if has_i:
            di, dj = w["i"].value * sc, w["j"].value * sc
        else:  # the previous G5's end tangent, in the numbers it was given
            di, dj = st.cycle_ijk[0] * sc, st.cycle_ijk[1] * sc
        target = self._target(w, sc)
        s = st.pos
        z = s[2]
        a = (s[0] + di, s[1] + dj, z)
        if motion == 51:
            # the quadratic (s, a, e) is the cubic (s, s + 2/3 (a - s), e + 2/3 (a - e), e)
            p1 = (s[0] + 2.0 / 3.0 * di, s[1] + 2.0 / 3.0 * dj, z)
            p2 = (target[0] + 2.0 / 3.0 * (a[0] - target[0]),
                  target[1] + 2.0 / 3.0 * (a[1] - target[1]), z)
        else:
            p1 = a
            pv, qv = w["p"].value, w["q"].value
            p2 = (target[0] + pv * sc, target[1] + qv * sc, z)
            st.cycle_ijk[0], st.cycle_ijk[1] = -pv, -qv
        self.emit_spline(st.to_machine(s), (st.to_machine(list(p1)), st.to_machine(list(p2))),
                         st.to_machine(target))
        st.pos = target

    def _arc(self, motion: int, col: int, w: dict[str, Word], sc: float) -> None:
        st = self.state
        self.cc.check_arc(col)
        if st.inverse_time:
            if "f" not in w:
                raise BlockError(col, "arc in inverse time (G93) needs an F word in its block")
        elif st.feed == 0.0:
            raise BlockError(col, "arc with zero feed rate: give F before the first feed "
                              "move")
        ia, ib, inn = PLANE_AXES[st.plane]
        letters = "ijk"
        la, lb = letters[ia], letters[ib]
        ln = letters[inn]
        pname = ("XY", "XZ", "YZ")[st.plane]
        if ln in w:
            raise BlockError(w[ln].column, f"{ln.upper()} word given for an arc in the "
                              f"{pname} plane")
        has_r = "r" in w
        has_ij = la in w or lb in w
        # polar words give an XY end point (they are refused outside G17)
        axes_in_plane = AXES[ia] in w or AXES[ib] in w or "@" in w or "^" in w
        if has_r and has_ij:
            raise BlockError(w["r"].column, "arc with both R and I/J/K: use one format")
        if not has_r and not has_ij:
            raise BlockError(col, f"arc without {la.upper()}{lb.upper()} centre or R radius")
        if has_r and not axes_in_plane:
            raise BlockError(col, f"R-format arc needs an end point ({AXES[ia].upper()} or "
                              f"{AXES[ib].upper()})")
        turns = 1
        if "p" in w:
            pv = w["p"].value
            if pv != int(pv):
                raise BlockError(w["p"].column, "P (turns) of an arc must be a whole number")
            if pv < 1:
                raise BlockError(w["p"].column, "P (turns) of an arc must be 1 or more")
            if pv > MAX_TURNS:
                raise BlockError(w["p"].column, f"P (turns) of an arc is too large (at most "
                                  f"{MAX_TURNS})")
            turns = int(pv)
            self.charge(turns, w["p"].column)
            self.extra_turns += turns - 1
        target = self._target(w, sc)
        s = st.pos
        sa, sb = s[ia], s[ib]
        ea, eb = target[ia], target[ib]
        inch = st.scale != 1.0
        if has_r:
            ca, cb = arc_centre_r(motion, col, sa, sb, ea, eb, w["r"].value * sc,
                                  RADIUS_TOL_INCH_AS_MM if inch else RADIUS_TOL_MM)
        else:
            ia_v = w[la].value * sc if la in w else 0.0
            ib_v = w[lb].value * sc if lb in w else 0.0
            if st.ijk_absolute:
                if la not in w or lb not in w:
                    missing = la if la not in w else lb
                    raise BlockError(col, f"{missing.upper()} word missing in absolute-centre "
                                     "arc (G90.1)")
                ca, cb = ia_v, ib_v
            else:
                ca, cb = sa + ia_v, sb + ib_v
            arc_centre_ijk(col, (sa, sb), (ca, cb), (ea, eb), (AXES[ia], AXES[ib]), st.scale)
        if st.rot[st.g5x_index] and st.plane != 0:
            raise BlockError(col, "arcs in G18/G19 in a rotated coordinate system are not "
                              "supported")
        if self.cc.comp is not None:
            self.cc.move(MotionKind.ARC, self.line, col, target, (ca, cb),
                         turns if motion == 30 else -turns)
            return
        center = list(s)
        center[ia] = ca
        center[ib] = cb
        start_m = st.to_machine(s)
        end_m = st.to_machine(target)
        center_m = st.to_machine(center)
        self.emit_arc(start_m, end_m, center_m, st.plane, 1 if motion == 30 else -1,
                      turns - 1)
        st.pos = target
