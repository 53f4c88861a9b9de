"""The general RS274/NGC interpreter: one block at a time, LinuxCNC's semantics.

Almost all lines of CAM output are plain modal moves; those go through the vectorized
path of :mod:`pkmcheck.gcode.fast` in runs. This module handles every other line and
owns the modal state both paths share.

The order in which a block's words take effect is LinuxCNC's ``execute_block``
(``src/emc/rs274ngc/interp_execute.cc``): feed mode, F, S, T, M6, spindle, coolant,
overrides, dwell, plane, units, cutter compensation, tool length, coordinate system,
path control, distance modes, retract mode, G10/G28/G30/G92 (group 0), motion, stop.

Internally every length is mm; positions are kept in program coordinates (as LinuxCNC
keeps ``current_x``) and turned into machine coordinates per motion:
``machine = R(rotation) (program + G92) + G5x + tool offset`` (``emccanon.cc``,
``rotate_and_offset_pos``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from pkmcheck.errors import Diagnostic, GcodeError
from pkmcheck.gcode.compensation import Compensated, Compensator, Programmed, Side, find_turn
from pkmcheck.gcode.lexer import Block, Word, active_comment, lex_line
from pkmcheck.gcode.motionbuf import MotionBuffer
from pkmcheck.gcode.motions import PLANE_AXES, InterpretedProgram, MotionKind, Notice
from pkmcheck.gcode.tools import ToolTable
from pkmcheck.kinematics.machine import WORK_OFFSET_NAMES, MachineDescription

__all__ = ["MAX_ERRORS", "interpret"]

MAX_ERRORS = 100
MM_PER_INCH = 25.4
NAN = math.nan

#: interp_internal.hh: CENTER_ARC_RADIUS_TOLERANCE_{MM,INCH} = 2 * 0.01 * sqrt(2) mm /
#: 2 * 0.001 * sqrt(2) in, the allowed difference of start and end radius.
ARC_TOL_MM = 2 * 0.01 * math.sqrt(2)
ARC_TOL_INCH_AS_MM = 2 * 0.001 * math.sqrt(2) * MM_PER_INCH
#: interp_internal.hh: SPIRAL_RELATIVE_TOLERANCE.
ARC_REL_TOL = 0.001
#: interp_internal.hh: RADIUS_TOLERANCE_INCH = 0.00005, RADIUS_TOLERANCE_MM = 0.00127:
#: smaller radii are "zero-radius arcs"; also the slack of R-format arcs.
RADIUS_TOL_MM = 0.00005 * MM_PER_INCH
RADIUS_TOL_INCH_AS_MM = 0.00005 * MM_PER_INCH
#: interp_internal.hh: TINY, for arc_data_r.
TINY = 1e-12
#: interp_internal.hh: G83_RAPID_DELTA = 0.010 in; G73/G83 back off this much.
G83_RAPID_DELTA_MM = 0.010 * MM_PER_INCH
#: No single block may make more motions than this (canned cycles with huge L or tiny Q).
MAX_MOTIONS_PER_BLOCK = 100_000
#: Largest P (turns) accepted for an arc: LinuxCNC rounds P to a C int.
MAX_TURNS = 2**31 - 1

# G codes, as round(10 * value).
MOTION_G = {0, 10, 20, 30, 730, 800, 810, 820, 830, 840, 850, 860, 870, 880, 890}
CYCLE_G = {730, 810, 820, 830, 840, 850, 860, 870, 880, 890}
GROUP_OF_G: dict[int, int] = {}
for _g in (0, 10, 20, 30, 330, 331, 382, 383, 384, 385, 730, 760, 800, 810, 820, 830, 840,
           850, 860, 870, 880, 890, 50, 51, 52, 53, 740):
    GROUP_OF_G[_g] = 1
for _g in (40, 100, 280, 281, 300, 301, 520, 530, 920, 921, 922, 923):
    GROUP_OF_G[_g] = 0
for _g in (170, 180, 190, 171, 181, 191):
    GROUP_OF_G[_g] = 2
for _g in (900, 910):
    GROUP_OF_G[_g] = 3
for _g in (901, 911):
    GROUP_OF_G[_g] = 4
for _g in (930, 940, 950):
    GROUP_OF_G[_g] = 5
for _g in (200, 210):
    GROUP_OF_G[_g] = 6
for _g in (400, 410, 411, 420, 421):
    GROUP_OF_G[_g] = 7
for _g in (430, 431, 432, 490):
    GROUP_OF_G[_g] = 8
for _g in (980, 990):
    GROUP_OF_G[_g] = 10
for _g in (540, 550, 560, 570, 580, 590, 591, 592, 593):
    GROUP_OF_G[_g] = 12
for _g in (610, 611, 640):
    GROUP_OF_G[_g] = 13
for _g in (960, 970):
    GROUP_OF_G[_g] = 14
for _g in (70, 80):
    GROUP_OF_G[_g] = 15
for _g in (150, 160):
    GROUP_OF_G[_g] = 16

UNSUPPORTED_G: dict[int, str] = {
    50: "G5 cubic splines are not supported",
    51: "G5.1 quadratic splines are not supported",
    52: "G5.2 NURBS blocks are not supported",
    53: "G5.3 NURBS blocks are not supported",
    70: "G7 lathe diameter mode is not supported",
    80: "G8 lathe radius mode is not supported",
    150: "G15 polar coordinates are not supported",
    160: "G16 polar coordinates are not supported",
    171: "G17.1 UV plane is not supported (the machine has X, Y, Z only)",
    181: "G18.1 WU plane is not supported (the machine has X, Y, Z only)",
    191: "G19.1 VW plane is not supported (the machine has X, Y, Z only)",
    330: "G33 spindle-synchronized motion (threading) is not supported",
    331: "G33.1 rigid tapping is not supported",
    382: "G38.2 probing is not supported",
    383: "G38.3 probing is not supported",
    384: "G38.4 probing is not supported",
    385: "G38.5 probing is not supported",
    740: "G74 left-hand tapping cycle is not supported",
    760: "G76 threading cycle is not supported",
    950: "G95 feed per revolution is not supported",
}

# M codes: LinuxCNC's modal groups (interp_array.cc, _ems).
GROUP_OF_M: dict[int, int] = {0: 4, 1: 4, 2: 4, 30: 4, 60: 4, 6: 6, 61: 6, 3: 7, 4: 7, 5: 7,
                              19: 7, 7: 8, 8: 8, 9: 8, 48: 9, 49: 9, 50: 9, 51: 9, 52: 9,
                              53: 9, 62: 5, 63: 5, 64: 5, 65: 5, 66: 5, 67: 5, 68: 5}

AXES = "xyz"
#: What the M codes of group 5 do, for "Cannot ... with cutter radius compensation on".
IO_WHAT = {62: "set motion output", 63: "set motion digital output",
           64: "set auxiliary digital output", 65: "set auxiliary digital output",
           66: "wait for digital input", 67: "set motion analog output",
           68: "set auxiliary analog output"}
FloatArray = npt.NDArray[np.float64]


def _fmt(v: float) -> str:
    return f"{v:.4f}"


@dataclass
class State:
    """The interpreter's modal state. Lengths mm, positions in program coordinates."""

    pos: list[float]
    g5x: list[list[float]]
    rot: list[float]
    g5x_index: int = 0  # 0..8 for G54..G59.3
    g92: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    g92_saved: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    tool_offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    scale: float = 1.0  # mm per program unit: 1 (G21) or 25.4 (G20)
    motion: int = -1  # G code *10 of the motion mode; -1 before any (LinuxCNC: none)
    incremental: bool = False
    ijk_absolute: bool = False
    plane: int = 0
    inverse_time: bool = False
    feed: float = 0.0  # mm/min in G94; the F number in G93
    r_plane_retract: bool = True  # G99; rs274 starts in G99 (retract_mode = R_PLANE)
    cycle_r: float = 0.0
    cycle_cc: float = 0.0
    cycle_p: float = -1.0
    cycle_q: float = -1.0
    cycle_il: float = 0.0
    cycle_il_flag: bool = False
    cycle_ijk: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    spindle: int = 0  # 0 stopped, 1 cw, -1 ccw
    tool: int = 0
    selected_tool: int = 0
    cutter_comp: bool = False  # G41/G42 in force (with any radius, zero included)
    #: program coordinates of the tool when it is not at ``pos``: after G40 the programmed
    #: point is current again, but the tool stays at its compensated point until it moves
    tool_at: list[float] | None = None
    stored: dict[str, list[float]] = field(default_factory=dict)
    version: int = 0  # bumped whenever offsets/units/modes the fast path reads change

    def offset(self) -> tuple[float, float, float]:
        """Translation part of program -> machine, mm (``R g92 + g5x + tool``)."""
        o = self.g5x[self.g5x_index]
        t = self.tool_offset
        gx, gy, gz = self.g92
        r = self.rot[self.g5x_index]
        if r:
            c, s = math.cos(math.radians(r)), math.sin(math.radians(r))
            gx, gy = c * gx - s * gy, s * gx + c * gy
        return (gx + o[0] + t[0], gy + o[1] + t[1], gz + o[2] + t[2])

    def to_machine(self, p: list[float] | tuple[float, float, float]) -> tuple[float, float, float]:
        """Machine coordinates of program point ``p``."""
        o = self.g5x[self.g5x_index]
        t = self.tool_offset
        x = p[0] + self.g92[0]
        y = p[1] + self.g92[1]
        z = p[2] + self.g92[2]
        r = self.rot[self.g5x_index]
        if r:
            c, s = math.cos(math.radians(r)), math.sin(math.radians(r))
            x, y = c * x - s * y, s * x + c * y
        return (x + o[0] + t[0], y + o[1] + t[1], z + o[2] + t[2])

    def to_program(self, m: tuple[float, float, float] | list[float]) -> list[float]:
        """Program coordinates of machine point ``m`` (inverse of :meth:`to_machine`)."""
        o = self.g5x[self.g5x_index]
        t = self.tool_offset
        x = m[0] - o[0] - t[0]
        y = m[1] - o[1] - t[1]
        z = m[2] - o[2] - t[2]
        r = self.rot[self.g5x_index]
        if r:
            c, s = math.cos(math.radians(r)), math.sin(math.radians(r))
            x, y = c * x + s * y, -s * x + c * y
        return [x - self.g92[0], y - self.g92[1], z - self.g92[2]]


class _BlockError(Exception):
    """A problem with the block being executed (column, message)."""

    def __init__(self, column: int, message: str) -> None:
        super().__init__(message)
        self.column = column
        self.message = message


class _EndOfProgramError(Exception):
    pass


@dataclass
class _Parsed:
    """A block sorted by word kind, values as read (program units)."""

    g: dict[int, tuple[int, Word]]  # group -> (code*10, word)
    m: dict[int, tuple[int, Word]]
    words: dict[str, Word]
    first_col: int


class Interpreter:
    """Runs a program over a line source; see :func:`interpret`."""

    def __init__(self, machine: MachineDescription, tools: ToolTable | None, name: str,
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
        self.diags: list[Diagnostic] = []
        self.notices: dict[str, list[int]] = {}
        self.notice_text: dict[str, str] = {}
        self.ended = False
        self.percent_mode = False
        self.seen_code = False
        self.line = 0
        self.first_motion_units: str | None = None
        #: cutter radius compensation with a radius, from G41/G42 to G40
        self.comp: Compensator[tuple[int, float, float]] | None = None
        #: just after G40: the next motion must be straight (LinuxCNC arc_not_allowed)
        self.arc_not_allowed = False

    # --- reporting -----------------------------------------------------------------------

    def note(self, key: str, line: int, message: str) -> None:
        """Record a notice; repeated notices of one kind are counted, not repeated."""
        entry = self.notices.get(key)
        if entry is None:
            self.notices[key] = [line, 1]
            self.notice_text[key] = message
        else:
            entry[1] += 1

    def error(self, line: int, column: int, message: str) -> None:
        if len(self.diags) < MAX_ERRORS:
            self.diags.append(Diagnostic(line, column, message, self.name))

    def notices_out(self) -> tuple[Notice, ...]:
        out = []
        for key, (line, count) in self.notices.items():
            msg = self.notice_text[key]
            if count > 1:
                msg = f"{msg} ({count} blocks, the first here)"
            out.append(Notice(line, msg))
        out.sort(key=lambda n: n.line)
        return tuple(out)

    # --- motions -------------------------------------------------------------------------

    def _units_name(self) -> str:
        return "inch" if self.state.scale != 1.0 else "mm"

    def _start(self, start_m: tuple[float, float, float]) -> tuple[float, float, float]:
        """Where a motion really starts: after G40 the tool is still at its compensated
        point, and the first motion after goes from there."""
        st = self.state
        if st.tool_at is None:
            return start_m
        at = st.to_machine(st.tool_at)
        st.tool_at = None
        return at

    def emit_line(self, kind: int, start_m: tuple[float, float, float],
                  end_m: tuple[float, float, float], *, line: int | None = None,
                  feed: tuple[float, float] | None = None) -> None:
        """One straight motion, machine mm; ``line``/``feed`` (mm/min, G93 F) default to
        the block's."""
        st = self.state
        if self.first_motion_units is None:
            self.first_motion_units = self._units_name()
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
                      st.rot[st.g5x_index]))

    def emit_arc(self, start_m: tuple[float, float, float], end_m: tuple[float, float, float],
                 center_m: tuple[float, float, float], plane: int, direction: int,
                 turns: int, *, line: int | None = None,
                 feed: tuple[float, float] | None = None) -> None:
        """One arc, machine mm (see :class:`~pkmcheck.gcode.motions.Motions`)."""
        st = self.state
        if self.first_motion_units is None:
            self.first_motion_units = self._units_name()
        off = st.offset()
        if feed is None:
            feed = (NAN if st.inverse_time else st.feed, st.feed if st.inverse_time else NAN)
        self.out.add((float(MotionKind.ARC), *self._start(start_m), *end_m, *center_m,
                      float(plane), float(direction), float(turns), *feed, *off,
                      float(self.line if line is None else line), st.rot[st.g5x_index]))

    # --- parsing -------------------------------------------------------------------------

    def parse(self, block: Block) -> _Parsed:
        g: dict[int, tuple[int, Word]] = {}
        m: dict[int, tuple[int, Word]] = {}
        words: dict[str, Word] = {}
        for w in block.words:
            if w.letter == "g":
                code = round(w.value * 10)
                if abs(w.value * 10 - code) > 1e-4 or code < 0:
                    raise _BlockError(w.column, f"G{w.text} is not a G code")
                if code in UNSUPPORTED_G:
                    raise _BlockError(w.column, UNSUPPORTED_G[code])
                group = GROUP_OF_G.get(code)
                if group is None:
                    raise _BlockError(w.column, f"unknown G code G{w.text}")
                if group == 1 and group in g and 800 in (code, g[group][0]):
                    # LinuxCNC's read_g lets G80 share a block with another motion code
                    # (Fanuc-style "G00 G80"): the other one is the block's motion
                    if code == 800:
                        continue
                    g[group] = (code, w)
                    continue
                if group in g:
                    raise _BlockError(w.column, "two G codes from the same modal group "
                                      f"(G{g[group][1].text} and G{w.text})")
                g[group] = (code, w)
            elif w.letter == "m":
                if w.value != int(w.value) or w.value < 0:
                    raise _BlockError(w.column, f"M{w.text} is not an M code")
                code = int(w.value)
                if 100 <= code <= 199:
                    raise _BlockError(w.column, f"user M code M{code} is not supported")
                if 70 <= code <= 73:
                    raise _BlockError(w.column, f"M{code} modal state save/restore is not "
                                      "supported")
                mgroup = GROUP_OF_M.get(code)
                if mgroup is None:
                    raise _BlockError(w.column, f"unknown M code M{w.text}")
                if mgroup in m:
                    raise _BlockError(w.column, "two M codes from the same modal group "
                                      f"(M{m[mgroup][1].text} and M{w.text})")
                m[mgroup] = (code, w)
            else:
                if w.letter in words:
                    raise _BlockError(w.column, f"{w.letter.upper()} word given twice in one "
                                      "block")
                if w.letter in "abcuvw":
                    raise _BlockError(w.column, f"{w.letter.upper()} axis words are not "
                                      "supported: the machine has X, Y and Z only")
                words[w.letter] = w
        return _Parsed(g, m, words, block.words[0].column if block.words else 1)

    # --- the block -------------------------------------------------------------------------

    def run_block(self, block: Block) -> None:
        st = self.state
        p = self.parse(block)
        w = p.words
        g = p.g
        sc = st.scale
        motion_word = g.get(1)
        group0 = g.get(0)
        g0code = group0[0] if group0 else None
        axis_given = any(a in w for a in AXES)
        g53 = g0code == 530
        g431 = 8 in g and g[8][0] == 431
        # LinuxCNC's enhance_block: which motion the block makes (motion_to_be), -1 none
        covets = g0code in (100, 280, 300, 520, 920)  # group 0 codes that take the axes
        motion = -1
        if motion_word:
            mcol = motion_word[1].column
            if motion_word[0] == 800:
                if axis_given and not covets:
                    raise _BlockError(w[next(a for a in AXES if a in w)].column,
                                      "axis words with G80: cancel the cycle in a block of "
                                      "its own")
            else:
                if covets:
                    raise _BlockError(mcol, "two G codes that both use axis values (group 0 "
                                      "and motion) in one block")
                if not axis_given and motion_word[0] not in (0, 10, 20, 30):
                    raise _BlockError(mcol, f"G{motion_word[1].text} without any axis word "
                                      "(all axes missing with motion code)")
            motion = motion_word[0]
        elif covets:
            pass
        elif axis_given:
            if st.motion < 0 and not g431:
                raise _BlockError(w[next(a for a in AXES if a in w)].column,
                                  "axis words without a motion mode (G0, G1, ...) to use them")
            if not g431:
                motion = st.motion
        elif any(k in w for k in "ijk") and st.motion in (20, 30):
            motion = st.motion  # a block like "I1" in arc mode is an arc
        if g53 and motion not in (0, 10):
            raise _BlockError(group0[1].column if group0 else 1, "G53 needs G0 or G1")
        self._check_unused_words(p, motion)

        # 2. feed mode
        fm = g.get(5)
        if fm is not None:
            inv = fm[0] == 930
            if inv != st.inverse_time:
                st.feed = 0.0
            st.inverse_time = inv
        # 3. F: read in the units in force before this block's G20/G21, as LinuxCNC's
        # SET_FEED_RATE precedes USE_LENGTH_UNITS (execute_block order).
        if "f" in w:
            f = w["f"].value
            if f < 0:
                raise _BlockError(w["f"].column, "negative F word")
            st.feed = f if st.inverse_time else f * sc
        # 4. S
        if "s" in w:
            if w["s"].value < 0:
                raise _BlockError(w["s"].column, "negative spindle speed (S)")
            self.note("S", self.line, "S (spindle speed) read; speeds are not part of the "
                      "motion model")
        # 5. T
        if "t" in w:
            t = w["t"].value
            if t < 0 or t != int(t):
                raise _BlockError(w["t"].column, "T must be a whole number >= 0")
            if self.tools is not None and int(t) != 0 and self.tools.get(int(t)) is None:
                # LinuxCNC (convert_tool_select): "Requested tool %d not found in the tool
                # table"; without a table pkmcheck does not check T at all
                raise _BlockError(w["t"].column, f"tool {int(t)} is not in the tool table")
            st.selected_tool = int(t)
            self.note("T", self.line, "T (tool select) read; the tool is only used by "
                      "G43 without H")
        # 6. M6 / M61
        mg6 = p.m.get(6)
        if mg6:
            if mg6[0] == 6:
                self._no_comp(mg6[1].column, "Cannot change tools with cutter radius "
                              "compensation on")
                st.tool = st.selected_tool
                self.note("M6", self.line, "M6 tool change: no motion is made for it (the "
                          "tool-change position is not modelled); lengths apply with G43")
            else:
                if "q" not in w:
                    raise _BlockError(mg6[1].column, "M61 needs a Q word (tool number)")
                st.tool = int(w["q"].value)
        # 7. spindle
        mg7 = p.m.get(7)
        if mg7:
            code = mg7[0]
            if code == 19:
                self.note("M19", self.line, "M19 spindle orient not modelled")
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
            if mg9[0] == 49 or (mg9[0] != 48 and "p" in w and w["p"].value == 0):
                self._no_comp(mg9[1].column, "Cannot disable overrides with cutter radius "
                              "compensation on")
            self._no_comp(mg9[1].column, "Cannot enable overrides with cutter radius "
                          "compensation on")
            self.note(f"M{mg9[0]}", self.line, f"M{mg9[0]} (override switch) read; not "
                      "modelled")
        mg5 = p.m.get(5)
        if mg5:
            self._no_comp(mg5[1].column, f"Cannot {IO_WHAT[mg5[0]]} with cutter radius "
                          "compensation on")
            self.note(f"M{mg5[0]}", self.line, f"M{mg5[0]} (digital/analog I/O) read; not "
                      "modelled")
        # 10. dwell
        if g0code == 40:
            if "p" not in w:
                raise _BlockError(group0[1].column if group0 else 1, "G4 needs a P word "
                                  "(dwell seconds)")
            if w["p"].value < 0:
                raise _BlockError(w["p"].column, "negative dwell time")
            self.note("G4", self.line, "G4 dwell: a pause, not a motion")
        # 11. plane
        gp = g.get(2)
        if gp:
            if st.cutter_comp and gp[0] != (170, 180, 190)[st.plane]:
                raise _BlockError(gp[1].column, "Cannot change planes with cutter radius "
                                  "compensation on")
            st.plane = {170: 0, 180: 1, 190: 2}[gp[0]]
        # 12. units
        gu = g.get(6)
        if gu:
            st.scale = MM_PER_INCH if gu[0] == 200 else 1.0
            sc = st.scale
        # 13. cutter compensation
        gc = g.get(7)
        if gc:
            self._cutter_comp(gc, w)
        # 14. tool length
        gt = g.get(8)
        if gt:
            self._no_comp(gt[1].column, "Cannot change tool offset with cutter radius "
                          "compensation on")
            self._tool_length(gt, w, sc)
        # 15. coordinate system
        gcs = g.get(12)
        if gcs:
            if st.cutter_comp:
                raise _BlockError(gcs[1].column, "Cannot change coordinate systems with "
                                  "cutter radius compensation on")
            m = st.to_machine(st.pos)
            st.g5x_index = [540, 550, 560, 570, 580, 590, 591, 592, 593].index(gcs[0])
            st.pos = st.to_program(m)
        # 16. path control
        gpc = g.get(13)
        if gpc:
            self._no_comp(gpc[1].column, "Cannot change control mode with cutter radius "
                          "compensation on")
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
            self._no_comp(gr[1].column, "Cannot change retract mode with cutter radius "
                          "compensation on")
            st.r_plane_retract = gr[0] == 990
        # 19. group 0
        if g0code is not None and g0code not in (40, 530):
            self._group0(g0code, group0[1] if group0 else None, w, sc)
        # 20. motion
        if motion_word and motion_word[0] not in CYCLE_G:
            st.cycle_il_flag = False
        if motion >= 0:
            self._motion(motion, motion_word, p, sc, g53)
        # 21. stop
        mg4 = p.m.get(4)
        if mg4:
            code = mg4[0]
            self._comp_flush(mg4[1].column)
            if code in (2, 30):
                self._program_end()
                raise _EndOfProgramError
            self.note(f"M{code}", self.line, f"M{code} program pause read; the path "
                      "continues")
        st.version += 1

    def _check_unused_words(self, p: _Parsed, motion: int) -> None:
        """LinuxCNC's check_other_codes: a word no code of the block uses is an error."""
        w = p.words
        g0 = p.g.get(0)
        g0code = g0[0] if g0 else None
        arc = motion in (20, 30)
        cycle = motion in CYCLE_G
        for letter in "ijk":
            if letter in w and not (arc or motion == 870):
                raise _BlockError(w[letter].column, f"{letter.upper()} word with no G2 or G3 "
                                  "to use it")
        if "r" in w and not (arc or cycle or g0code == 100):
            raise _BlockError(w["r"].column, "R word with no G code that uses it")
        if "p" in w and not (arc or motion in (820, 860, 880, 890) or g0code in (40, 100)
                             or (p.g.get(13) and p.g[13][0] == 640)):
            raise _BlockError(w["p"].column, "P word with no G code that uses it")
        if "q" in w and not (motion in (730, 830) or (p.m.get(6) and p.m[6][0] == 61)
                             or (p.g.get(13) and p.g[13][0] == 640)):
            raise _BlockError(w["q"].column, "Q word with no G code that uses it")
        if "l" in w and not (cycle or g0code == 100):
            raise _BlockError(w["l"].column, "L word with no canned cycle or G10 to use it")
        if "h" in w and not (p.g.get(8) and p.g[8][0] in (430, 432)):
            raise _BlockError(w["h"].column, "H word with no G43 to use it")
        if "d" in w and not (p.g.get(7) and p.g[7][0] in (410, 411, 420, 421)) and not (
                p.g.get(14) and p.g[14][0] == 960):
            raise _BlockError(w["d"].column, "D word with no G41 or G42 to use it")

    def _cutter_comp(self, gc: tuple[int, Word], w: dict[str, Word]) -> None:
        """G40, G41/G42 (D: a tool), G41.1/G42.1 (D: the diameter), as LinuxCNC's
        convert_cutter_compensation_on/off."""
        st = self.state
        code, word = gc
        if code == 400:
            self._comp_off(word.column)
            return
        if st.cutter_comp:
            raise _BlockError(word.column, "Cannot turn cutter radius comp on when on")
        if st.plane == 2:
            raise _BlockError(word.column, "Cutter radius compensation allowed only in XY, "
                              "XZ planes")
        name = f"G{word.text}"
        if code in (411, 421):
            if "d" not in w:
                raise _BlockError(word.column, f"{name} with no D word")
            radius = w["d"].value * st.scale / 2
        else:
            number = st.tool  # no D, or D0: the tool in the spindle (tool_table[0])
            if "d" in w:
                d = w["d"].value
                # interp_convert.cc is_near_int: (int)(d + .5) within .0001 of d (so a
                # negative D is "not a whole number" there too)
                near = math.trunc(d + 0.5)
                if abs(near - d) >= 0.0001:
                    raise _BlockError(w["d"].column, f"{name} requires D word to be a whole "
                                      "number")
                number = near or st.tool
            radius = self._tool_radius(number, w["d"].column if "d" in w else word.column)
        side = Side.LEFT if code in (410, 411) else Side.RIGHT
        if radius < 0:
            # a negative radius (a worn tool under a nominal one) runs on the other side
            radius = -radius
            side = Side.RIGHT if side == Side.LEFT else Side.LEFT
        st.cutter_comp = True
        if radius == 0.0:
            self.note("G41", self.line, "cutter compensation with zero radius: no effect")
            return
        ia, ib, ic = PLANE_AXES[st.plane]
        pos = st.pos
        at = st.tool_at
        self.comp = Compensator(side, radius, (pos[ia], pos[ib], pos[ic]),
                                (at[ia], at[ib], at[ic]) if at is not None else None,
                                inch=st.scale != 1.0)
        st.tool_at = None

    def _no_comp(self, column: int, message: str) -> None:
        """LinuxCNC refuses many mode changes while G41/G42 is in force (any radius)."""
        if self.state.cutter_comp:
            raise _BlockError(column, message)

    def _tool_radius(self, number: int, column: int) -> float:
        """Radius of tool ``number`` (0: none in the spindle), mm."""
        if number == 0:
            return 0.0
        entry = self.tools.get(number) if self.tools is not None else None
        if entry is None:
            if self.tools is not None:
                raise _BlockError(column, f"Requested tool {number} not found in the tool "
                                  "table")
            self.note(f"radius-T{number}", self.line, f"cutter compensation uses tool "
                      f"{number}, but no tool table was given: checked with radius 0")
            return 0.0
        return entry.diameter / 2

    def _comp_off(self, column: int) -> None:
        """G40: the held-back motions go as they are; the programmed point is current again
        (LinuxCNC convert_cutter_compensation_off)."""
        st = self.state
        comp = self.comp
        if comp is not None:
            if not comp.first:
                self._comp_flush(column)
                self.arc_not_allowed = True
            if not comp.first or comp.start is not None:
                ia, ib, ic = PLANE_AXES[st.plane]
                at = [0.0, 0.0, 0.0]
                at[ia], at[ib], at[ic] = comp.tool
                st.tool_at = at
            self.comp = None
        st.cutter_comp = False

    def _comp_flush(self, column: int) -> None:
        """Let the motions compensation holds back go (G40, M0/M1/M2/M30, end of file)."""
        comp = self.comp
        if comp is None:
            return
        comp.inch = self.state.scale != 1.0
        try:
            done = comp.flush(self.line, column)
        except GcodeError as exc:
            raise _BlockError(column, exc.diagnostics[0].message) from None
        self._emit_compensated(done)

    def _comp_move(self, kind: MotionKind, col: int, target: list[float],
                   center: tuple[float, float] = (NAN, NAN), turn: int = 0) -> None:
        """Hand one programmed motion (program coordinates, mm) to the compensator."""
        st = self.state
        comp = self.comp
        assert comp is not None
        ia, ib, ic = PLANE_AXES[st.plane]
        end = (target[ia], target[ib], target[ic])
        feed = NAN if kind == MotionKind.RAPID else st.feed
        if st.inverse_time and kind != MotionKind.RAPID:
            # G93: LinuxCNC sets the rate from the programmed length (inverse_time_rate_*);
            # the compensated motions run at that rate, whatever their own length
            s = st.pos
            if kind == MotionKind.ARC:
                sa, sb = s[ia], s[ib]
                radius = math.hypot(center[0] - sa, center[1] - sb)
                sweep = find_turn(sa, sb, center[0], center[1], turn, end[0], end[1])
                length = math.hypot(radius * sweep, end[2] - s[ic])
            else:
                length = math.dist(s, target)
            feed = max(0.1 * st.scale, length * st.feed)
        comp.inch = st.scale != 1.0
        move = Programmed(kind, end, self.line, col, (self.line, feed, NAN), center, turn)
        try:
            done = comp.move(move)
        except GcodeError as exc:
            raise _BlockError(col, exc.diagnostics[0].message) from None
        self._emit_compensated(done)
        st.pos = target

    def _emit_compensated(self, done: list[Compensated[tuple[int, float, float]]]) -> None:
        st = self.state
        ia, ib, ic = PLANE_AXES[st.plane]
        for c in done:
            start = [0.0, 0.0, 0.0]
            end = [0.0, 0.0, 0.0]
            start[ia], start[ib], start[ic] = c.start
            end[ia], end[ib], end[ic] = c.end
            line, feed, inv = c.payload
            if c.kind == MotionKind.ARC:
                center = list(start)
                center[ia], center[ib] = c.center
                self.emit_arc(st.to_machine(start), st.to_machine(end), st.to_machine(center),
                              st.plane, 1 if c.turn > 0 else -1, abs(c.turn) - 1,
                              line=line, feed=(feed, inv))
            else:
                self.emit_line(c.kind, st.to_machine(start), st.to_machine(end), line=line,
                               feed=(feed, inv))

    def finish(self) -> None:
        """The end of the file (or a closing '%'): compensation lets its motions go."""
        if self.comp is not None:
            try:
                self._comp_flush(1)
            except _BlockError as exc:
                self.error(self.line, exc.column, exc.message)
            self.comp = None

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
                raise _BlockError(word.column, "G43.2: cannot have both H and axis words")
            if "h" in w:
                h = w["h"].value
                if h < 0 or h != int(h):
                    raise _BlockError(w["h"].column, "H must be a whole number >= 0")
                number = int(h)
            else:
                number = st.tool
            if number == 0:
                off: tuple[float, float, float] = (0.0, 0.0, 0.0)
            else:
                entry = self.tools.get(number) if self.tools else None
                if entry is None:
                    col = w["h"].column if "h" in w else word.column
                    what = "no tool table was given" if self.tools is None else \
                        "it is not in the tool table"
                    raise _BlockError(col, f"G{word.text} uses tool {number}, but {what}")
                off = entry.offset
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
            self._no_comp(col, "Cannot set reference point with cutter compensation in "
                          "effect")
            key = "G28" if code == 281 else "G30"
            st.stored[key] = list(st.to_machine(st.pos))
        elif code in (520, 920, 921, 922, 923) and st.cutter_comp:
            raise _BlockError(col, "Cannot change axis offsets with cutter radius comp")
        elif code == 920:
            if not any(a in w for a in AXES):
                raise _BlockError(col, "G92 needs at least one axis word")
            for i, a in enumerate(AXES):
                if a in w:
                    v = w[a].value * sc
                    st.g92[i] = st.pos[i] + st.g92[i] - v
                    st.pos[i] = v
            st.g92_saved = list(st.g92)
        elif code == 520:
            # G52 (LinuxCNC 2.9): the given values become the G92-style offsets, in G90
            # and G91 alike; the current point keeps its machine position
            if not any(a in w for a in AXES):
                raise _BlockError(col, "G52 needs at least one axis word")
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
            raise _BlockError(col, "G10 needs an L word (L2 or L20)")
        lval = w["l"].value
        if lval not in (2.0, 20.0):
            raise _BlockError(w["l"].column, f"G10 L{w['l'].text} is not supported "
                              "(only L2 and L20)")
        if "p" not in w:
            raise _BlockError(col, "G10 L2/L20 needs a P word (coordinate system 0-9)")
        pv = w["p"].value
        if pv != int(pv) or not 0 <= pv <= 9:
            raise _BlockError(w["p"].column, "G10 P must be a coordinate system number 0 to 9")
        index = st.g5x_index if int(pv) == 0 else int(pv) - 1
        if index == st.g5x_index:
            self._no_comp(col, "Cannot change the active coordinate system with cutter "
                          "radius compensation on")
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
        return t

    def _home(self, code: int, w: dict[str, Word], sc: float) -> None:
        """G28/G30: via the given point to the stored position (interp_convert.cc,
        convert_home): both traverses are made, the first one possibly of length 0."""
        st = self.state
        if st.cutter_comp:
            raise _BlockError(1, "Cannot use g28 or g30 with cutter radius comp")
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
        st.cutter_comp = False
        self.comp = None
        st.spindle = 0
        st.motion = 10
        st.pos = st.to_program(m)

    # --- motion --------------------------------------------------------------------------

    def _motion(self, motion: int, motion_word: tuple[int, Word] | None, p: _Parsed, sc: float,
                g53: bool) -> None:
        st = self.state
        w = p.words
        col = motion_word[1].column if motion_word else p.first_col
        if motion in (0, 10):
            self.arc_not_allowed = False
            if motion == 10:
                if st.inverse_time:
                    if "f" not in w:
                        raise _BlockError(col, "G1 in inverse time (G93) needs an F word in "
                                          "its block")
                elif st.feed == 0.0:
                    raise _BlockError(col, "G1 with zero feed rate: give F before the "
                                      "first feed move")
            start = st.to_machine(st.pos)
            if g53:
                if self.comp is not None:
                    raise _BlockError(col, "Cannot use g53 with cutter radius comp")
                if st.incremental:
                    raise _BlockError(col, "G53 cannot be used in incremental mode (G91)")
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
            if self.comp is not None:
                self._comp_move(kind, col, target)
                return
            self.emit_line(kind, start, end)
            st.pos = target
        elif motion in (20, 30):
            self._arc(motion, col, w, sc)
            st.motion = motion
        elif motion == 800:
            st.motion = -1
            st.cycle_il_flag = False
        else:
            self._cycle(motion, col, p, sc)

    def _arc(self, motion: int, col: int, w: dict[str, Word], sc: float) -> None:
        st = self.state
        if self.arc_not_allowed:
            raise _BlockError(col, "The move just after exiting cutter compensation mode must "
                              "be straight, not an arc")
        if st.inverse_time:
            if "f" not in w:
                raise _BlockError(col, "arc in inverse time (G93) needs an F word in its block")
        elif st.feed == 0.0:
            raise _BlockError(col, "arc with zero feed rate: give F before the first feed "
                              "move")
        ia, ib, inn = PLANE_AXES[st.plane]
        letters = "ijk"
        la, lb = letters[ia], letters[ib]
        ln = letters[inn]
        pname = ("XY", "XZ", "YZ")[st.plane]
        if ln in w:
            raise _BlockError(w[ln].column, f"{ln.upper()} word given for an arc in the "
                              f"{pname} plane")
        has_r = "r" in w
        has_ij = la in w or lb in w
        axes_in_plane = AXES[ia] in w or AXES[ib] in w
        if has_r and has_ij:
            raise _BlockError(w["r"].column, "arc with both R and I/J/K: use one format")
        if not has_r and not has_ij:
            raise _BlockError(col, f"arc without {la.upper()}{lb.upper()} centre or R radius")
        if has_r and not axes_in_plane:
            raise _BlockError(col, f"R-format arc needs an end point ({AXES[ia].upper()} or "
                              f"{AXES[ib].upper()})")
        turns = 1
        if "p" in w:
            pv = w["p"].value
            if pv != int(pv):
                raise _BlockError(w["p"].column, "P (turns) of an arc must be a whole number")
            if pv < 1:
                raise _BlockError(w["p"].column, "P (turns) of an arc must be 1 or more")
            if pv > MAX_TURNS:
                raise _BlockError(w["p"].column, f"P (turns) of an arc is too large (at most "
                                  f"{MAX_TURNS})")
            turns = int(pv)
        target = self._target(w, sc)
        s = st.pos
        sa, sb = s[ia], s[ib]
        ea, eb = target[ia], target[ib]
        inch = st.scale != 1.0
        unit = st.scale
        if has_r:
            radius = w["r"].value * sc
            ca, cb = self._arc_r(motion, col, sa, sb, ea, eb, radius,
                                 RADIUS_TOL_INCH_AS_MM if inch else RADIUS_TOL_MM)
        else:
            ia_v = w[la].value * sc if la in w else 0.0
            ib_v = w[lb].value * sc if lb in w else 0.0
            if st.ijk_absolute:
                if la not in w or lb not in w:
                    missing = la if la not in w else lb
                    raise _BlockError(col, f"{missing.upper()} word missing in absolute-centre "
                                      "arc (G90.1)")
                ca, cb = ia_v, ib_v
            else:
                ca, cb = sa + ia_v, sb + ib_v
            r1 = math.hypot(ca - sa, cb - sb)
            r2 = math.hypot(ca - ea, cb - eb)
            an, bn = AXES[ia].upper(), AXES[ib].upper()

            def where() -> str:
                return (f"start=({an}{_fmt(sa / unit)}, {bn}{_fmt(sb / unit)}) centre=("
                        f"{an}{_fmt(ca / unit)}, {bn}{_fmt(cb / unit)}) end=({an}"
                        f"{_fmt(ea / unit)}, {bn}{_fmt(eb / unit)}) r1={_fmt(r1 / unit)} "
                        f"r2={_fmt(r2 / unit)}")

            rtol = RADIUS_TOL_INCH_AS_MM if inch else RADIUS_TOL_MM
            if not (r1 >= rtol and r2 >= rtol):
                raise _BlockError(col, f"zero-radius arc: {where()}")
            abs_err = abs(r1 - r2)
            rel_err = abs_err / max(r1, r2)
            tol = ARC_TOL_INCH_AS_MM if inch else ARC_TOL_MM
            # rs274 (LinuxCNC 2.9 interp_arc.cc, arc_data_ijk) rejects a spiral whose end
            # radius is off by more than 100 tolerances, or by more than one tolerance
            # and 0.1 %.
            if abs_err > 100 * tol or (rel_err > ARC_REL_TOL and abs_err > tol) or not (
                    math.isfinite(abs_err)):
                raise _BlockError(col, f"radius to end of arc differs from radius to start: "
                                  f"{where()} abs_err={abs_err / unit:.4g} "
                                  f"rel_err={rel_err * 100:.4f}%")
        if self.comp is not None:
            self._comp_move(MotionKind.ARC, col, target, (ca, cb),
                            turns if motion == 30 else -turns)
            return
        center = list(s)
        center[ia] = ca
        center[ib] = cb
        start_m = st.to_machine(s)
        end_m = st.to_machine(target)
        center_m = st.to_machine(center)
        if st.rot[st.g5x_index] and st.plane != 0:
            raise _BlockError(col, "arcs in G18/G19 in a rotated coordinate system are not "
                              "supported")
        self.emit_arc(start_m, end_m, center_m, st.plane, 1 if motion == 30 else -1,
                      turns - 1)
        st.pos = target

    @staticmethod
    def _arc_r(motion: int, col: int, sa: float, sb: float, ea: float, eb: float,
               radius: float, tolerance: float) -> tuple[float, float]:
        """Centre of an R-format arc, exactly as interp_arc.cc arc_data_r computes it."""
        if ea == sa and eb == sb:
            raise _BlockError(col, "R-format arc whose end is its start: a full circle needs "
                              "the I/J/K format")
        abs_radius = abs(radius)
        mid_a = (ea + sa) / 2.0
        mid_b = (eb + sb) / 2.0
        half = math.hypot(mid_a - ea, mid_b - eb)
        if not half - abs_radius <= tolerance:
            raise _BlockError(col, f"arc radius R{abs_radius:.4f} too small to reach the end "
                              "point")
        if abs_radius == 0.0 or half / abs_radius > 1 - TINY:
            half = abs_radius
        if (motion == 20 and radius > 0) or (motion == 30 and radius < 0):
            theta = math.atan2(eb - sb, ea - sa) - math.pi / 2
        else:
            theta = math.atan2(eb - sb, ea - sa) + math.pi / 2
        turn2 = math.asin(half / abs_radius) if abs_radius else 0.0
        offset = abs_radius * math.cos(turn2)
        return mid_a + offset * math.cos(theta), mid_b + offset * math.sin(theta)

    # --- canned cycles -----------------------------------------------------------------------

    def _cycle(self, motion: int, col: int, p: _Parsed, sc: float) -> None:
        """G73, G81-G89 as LinuxCNC 2.9 makes them (interp_cycles.cc).

        The arithmetic is LinuxCNC's, in program units (a peck count depends on it), and
        the cycle's remembered R, Z, Q, I/J/K and initial level are kept as the numbers
        read: LinuxCNC does not convert them when G20/G21 changes the units.
        """
        st = self.state
        w = p.words
        if st.feed == 0.0:
            raise _BlockError(col, "canned cycle with zero feed rate: give F first")
        if st.inverse_time:
            raise _BlockError(col, "canned cycles cannot be used in inverse time (G93)")
        if st.cutter_comp:
            raise _BlockError(col, "Cannot use canned cycles with cutter compensation on")
        ia, ib, ic = PLANE_AXES[st.plane]
        la, lb, lc = AXES[ia], AXES[ib], AXES[ic]
        pname = ("XY", "XZ", "YZ")[st.plane]
        if "r" in w:
            r_number = w["r"].value
        elif st.motion == motion:
            r_number = st.cycle_r
        else:
            raise _BlockError(col, "R clearance plane unspecified in the cycle")
        repeats = 1
        if "l" in w:
            lv = w["l"].value
            if lv != int(lv) or lv < 0:
                raise _BlockError(w["l"].column, "L (repeats) must be a whole number")
            if lv == 0:
                raise _BlockError(w["l"].column, "cannot do zero repeats (L0) of a cycle")
            if lv > MAX_MOTIONS_PER_BLOCK:
                raise _BlockError(w["l"].column, f"L{lv:g}: more than "
                                  f"{MAX_MOTIONS_PER_BLOCK} repeats in one block")
            repeats = int(lv)
        if st.motion != motion and lc not in w:
            raise _BlockError(col, f"{lc.upper()} value unspecified in {pname} plane canned "
                              "cycle")
        cc_number = w[lc].value if lc in w else st.cycle_cc
        # program-unit positions (LinuxCNC's current_x...)
        cur_u = [v / sc for v in st.pos]
        current_cc = cur_u[ic]
        if st.cycle_il_flag:
            old_cc = st.cycle_il
        else:
            old_cc = st.cycle_il = current_cc
            st.cycle_il_flag = True
        if not st.incremental:
            a_inc = b_inc = 0.0
            r = r_number
            cc = cc_number
            aa = w[la].value if la in w else cur_u[ia]
            bb = w[lb].value if lb in w else cur_u[ib]
        else:
            a_inc = w[la].value if la in w else 0.0
            b_inc = w[lb].value if lb in w else 0.0
            r = r_number + old_cc
            cc = r + cc_number
            aa = cur_u[ia]
            bb = cur_u[ib]
        if r < cc:
            raise _BlockError(col, f"R less than {lc.upper()} in cycle in {pname} plane")
        dwell = -1.0
        q = -1.0
        if motion in (820, 860, 880, 890):
            if "p" in w:
                dwell = w["p"].value
            elif st.motion != motion or st.cycle_p < 0:
                raise _BlockError(col, f"dwell time P word missing with G{motion // 10}")
            else:
                dwell = st.cycle_p
        if motion in (730, 830):
            if "q" in w:
                q = w["q"].value
            elif st.motion != motion or st.cycle_q < 0:
                raise _BlockError(col, f"Q word missing with G{motion // 10}")
            else:
                q = st.cycle_q
            if q <= 0.0:
                raise _BlockError(w["q"].column if "q" in w else col, "negative or zero Q "
                                  "value used")
            pecks = (r - cc) / q
            if not pecks * repeats * 3 <= MAX_MOTIONS_PER_BLOCK:
                raise _BlockError(w["q"].column if "q" in w else col,
                                  f"Q{q:g} makes more than {MAX_MOTIONS_PER_BLOCK} "
                                  "motions in one block")
        ijk = list(st.cycle_ijk)
        if motion == 870:
            # I, J, K: the offsets along the plane's axes are increments, the normal one
            # (the top of the back bore) absolute, or from the bottom in G91
            letters = "ijk"
            for letter in letters:
                if letter not in w and st.motion != 870:
                    raise _BlockError(col, f"{letter.upper()} word missing with G87")
            for k, letter in enumerate(letters):
                if letter in w:
                    ijk[k] = w[letter].value
        if motion == 840 and st.spindle != 1:
            raise _BlockError(col, "spindle not turning clockwise in G84 (give M3 first)")
        if motion in (860, 870, 880) and st.spindle == 0:
            raise _BlockError(col, f"spindle not turning in G{motion // 10} (give M3 or M4 "
                              "first)")

        def pt(a: float, b: float, c: float) -> tuple[float, float, float]:
            v = [0.0, 0.0, 0.0]
            v[ia] = a * sc
            v[ib] = b * sc
            v[ic] = c * sc
            return st.to_machine(v)

        cur = [st.to_machine(st.pos)]

        def trav(a: float, b: float, c: float) -> None:
            e = pt(a, b, c)
            self.emit_line(MotionKind.RAPID, cur[0], e)
            cur[0] = e

        def feed(a: float, b: float, c: float) -> None:
            e = pt(a, b, c)
            self.emit_line(MotionKind.LINE, cur[0], e)
            cur[0] = e

        if old_cc < r:
            trav(cur_u[ia], cur_u[ib], r)
            old_cc = r
            current_cc = old_cc
        clear_cc = r if st.r_plane_retract else old_cc
        delta = G83_RAPID_DELTA_MM / MM_PER_INCH if sc != 1.0 else G83_RAPID_DELTA_MM
        for repeat in range(repeats):
            aa += a_inc
            bb += b_inc
            if repeat == 0 and current_cc > r:
                trav(aa, bb, current_cc)
                trav(aa, bb, r)
            else:
                trav(aa, bb, clear_cc)
                if clear_cc > r:
                    trav(aa, bb, r)
            if motion in (810, 820, 860):
                feed(aa, bb, cc)
                trav(aa, bb, clear_cc)
            elif motion in (840, 890):
                feed(aa, bb, cc)
                feed(aa, bb, clear_cc)
            elif motion == 850:
                feed(aa, bb, cc)
                feed(aa, bb, r)
                trav(aa, bb, clear_cc)
            elif motion == 870:
                oa = aa + ijk[ia]
                ob = bb + ijk[ib]
                middle = cc + ijk[ic] if st.incremental else ijk[ic]
                trav(oa, ob, r)
                trav(oa, ob, cc)
                trav(aa, bb, cc)
                feed(aa, bb, middle)
                feed(aa, bb, cc)
                trav(oa, ob, cc)
                trav(oa, ob, clear_cc)
                trav(aa, bb, clear_cc)
            elif motion == 880:
                feed(aa, bb, cc)
                # the operator retracts the spindle by hand; the interpreter carries on
                # from the clearance plane
                cur[0] = pt(aa, bb, clear_cc)
            else:  # G73 chip break, G83 peck
                depth = r - q
                while depth > cc:
                    feed(aa, bb, depth)
                    if motion == 830:
                        trav(aa, bb, r)
                    trav(aa, bb, depth + delta)
                    depth -= q
                feed(aa, bb, cc)
                trav(aa, bb, clear_cc)
        if motion in (820, 860, 880, 890):
            st.cycle_p = dwell
            self.note("G4", self.line, "cycle dwell (P): a pause, not a motion")
        if motion == 880:
            self.note("G88", self.line, "G88: the spindle is retracted by hand (M0 stop); "
                      "that move is not programmed and not checked, the path continues "
                      "from the clearance plane")
        if motion in (730, 830):
            st.cycle_q = q
        if motion == 870:
            st.cycle_ijk = ijk
        newpos = [0.0, 0.0, 0.0]
        newpos[ia] = aa * sc
        newpos[ib] = bb * sc
        newpos[ic] = clear_cc * sc
        st.pos = newpos
        st.cycle_cc = cc_number
        st.cycle_r = r_number
        st.motion = motion

    # --- driver --------------------------------------------------------------------------

    def run_text_line(self, text: str, lineno: int) -> None:
        """Lex and execute one line; errors are recorded, never raised."""
        self.line = lineno
        before = len(self.diags)
        block = lex_line(text, lineno, self.diags)
        if block is None:
            for d in self.diags[before:]:
                object.__setattr__(d, "source", self.name)
            del self.diags[MAX_ERRORS:]
            return
        if block.percent:
            if not self.seen_code:
                self.percent_mode = True
                self.seen_code = True
                return
            if self.percent_mode:
                self.ended = True
                return
            # LinuxCNC: '%' opens a program only as its first non-blank line
            self.error(lineno, text.index("%") + 1, "bad character '%': a '%' line may only "
                       "open the program (as its first line) and close it")
            return
        for col, comment in block.comments:
            kind = active_comment(comment)
            if kind is not None:
                self.note(f"({kind}", lineno, f"({kind},...) comment: LinuxCNC would act on "
                          "it (message, debug output); pkmcheck does not")
            del col
        if block.empty:
            if block.comments:
                self.seen_code = True
            return
        self.seen_code = True
        if block.block_delete:
            self.note("/", lineno, "block delete '/': the block is run (the switch is off, "
                      "as in rs274)")
        try:
            self.run_block(block)
        except _BlockError as exc:
            self.error(lineno, exc.column, exc.message)
        except _EndOfProgramError:
            self.ended = True


def interpret(source: str | bytes, machine: MachineDescription, tools: ToolTable | None = None,
              *, name: str = "<program>") -> InterpretedProgram:
    """Turn a G-code program into the motions a LinuxCNC controller would execute.

    Parameters
    ----------
    source
        The program text (``bytes`` are read as UTF-8; anything may come in).
    machine
        Work offsets (G54-G59.3), stored positions (G28/G30) and the initial position,
        machine coordinates, mm.
    tools
        Tool table for G43 H / M6 (lengths mm), or ``None``.
    name
        File name for diagnostics.

    Returns
    -------
    InterpretedProgram
        Motions ``(N,)``/``(N, 3)`` in machine coordinates, mm and mm/min; notices.

    Raises
    ------
    GcodeError
        With every error found (at most 100), each with line, column and message.
    """
    from pkmcheck.gcode.driver import run

    return run(source, machine, tools, name=name)


__all__ += ["Interpreter", "State"]
