"""The block interpreter's state: what a program's run changes, and the one place
motions are made.

:class:`InterpreterBase` holds the modal state, the motions made so far, notices and
errors, call sites and the bound on motions. Every motion leaves through
:meth:`InterpreterBase.emit_line`, :meth:`InterpreterBase.emit_arc` or
:meth:`InterpreterBase.emit_spline` (machine coordinates, the block's line): the one place
where programmed moves become motions. The steps of a block
(:mod:`~pkmcheck.gcode.interpreter.modes`, :mod:`~pkmcheck.gcode.interpreter.group0`,
:mod:`~pkmcheck.gcode.interpreter.moves`,
:mod:`~pkmcheck.gcode.interpreter.nurbs_block`) take this state;
:class:`~pkmcheck.gcode.interpreter.core.Interpreter` adds the block's order on top of it,
so that the steps never import the module that calls them.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING

from pkmcheck.bounds import DEFAULT_MAX_MOTIONS
from pkmcheck.errors import Diagnostic
from pkmcheck.gcode.compensation.commands import RadiusComp
from pkmcheck.gcode.expr import LangLine
from pkmcheck.gcode.lexer import Block
from pkmcheck.gcode.motionbuf import MotionBuffer
from pkmcheck.gcode.motions import DEFAULT_PATH_MODES, MotionKind, Notice, PathMode
from pkmcheck.gcode.params import Parameters
from pkmcheck.gcode.rs274 import MAX_ERRORS, NAN
from pkmcheck.gcode.state import BlockError, Notices, State
from pkmcheck.gcode.tools import ToolEntry, ToolTable
from pkmcheck.kinematics.interpreter_view import WORK_OFFSET_NAMES, MachineSetup

if TYPE_CHECKING:
    from pkmcheck.gcode.modal_save import SavedModes as ModesContext

__all__ = ["MAX_PATH_MODES", "InterpreterBase", "NurbsPoint"]

#: Distinct path control modes a program may set (``Motions.path`` is an int16 index).
MAX_PATH_MODES = 32_767


@dataclass(frozen=True, slots=True)
class NurbsPoint:
    """One control point as LinuxCNC keeps it: program coordinates in the program's units
    at its line (not mm), its weight, and where it was written."""

    x: float
    y: float
    weight: float
    line: int
    column: int


class InterpreterBase(ABC):
    """A program run's state and its motions; :class:`~pkmcheck.gcode.interpreter.core.
    Interpreter` runs the blocks (:meth:`run_block`, abstract here)."""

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
        #: the program's path control modes (``state.path`` indexes them)
        self.path_modes: list[PathMode] = list(DEFAULT_PATH_MODES)
        #: the modes the program sets, by value: never entry 0 (the start-up mode, which
        #: the timing may replace by a configuration's start-up code)
        self._path_ids: dict[PathMode, int] = {}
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
                      st.rot[st.g5x_index], float(self.call_site if site is None else site),
                      float(st.path)))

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
                      float(self.call_site if site is None else site), float(st.path)))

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
                             st.rot[st.g5x_index], float(self.call_site), float(st.path)),
                            controls[1], weights)

    def path_index(self, mode: PathMode, col: int) -> int:
        """The index of path control mode ``mode`` (:data:`~pkmcheck.gcode.motions.
        PathMode`) in the program's table, added if new."""
        k = self._path_ids.get(mode)
        if k is None:
            if len(self.path_modes) >= MAX_PATH_MODES:
                raise BlockError(col, f"more than {MAX_PATH_MODES} different G64 P/Q "
                                 "tolerances in one program")
            k = self._path_ids[mode] = len(self.path_modes)
            self.path_modes.append(mode)
        return k

    def set_path_mode(self, mode: PathMode, col: int) -> None:
        """Put path control mode ``mode`` in force for the motions made from now on."""
        self.state.path = self.path_index(mode, col)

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

    # --- the block -------------------------------------------------------------------------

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

    @abstractmethod
    def run_block(self, block: Block) -> None:
        """Execute one block (:meth:`pkmcheck.gcode.interpreter.core.Interpreter.run_block`:
        a replay of saved modes runs blocks too)."""
