"""The modal state shared by the general interpreter and the fast path, and its notices.

Internally every length is mm; positions are kept in program coordinates (as LinuxCNC
keeps ``current_x``) and turned into machine coordinates per motion:
``machine = R(rotation) (program + G92) + G5x + tool offset`` (``emccanon.cc``,
``rotate_and_offset_pos``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pkmcheck.gcode.motions import Notice

__all__ = ["BlockError", "EndOfProgramError", "Notices", "State"]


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
    speed: float = 0.0  # S, revolutions per minute (the feed of G33 and G33.1 follows it)
    tool: int = 0
    selected_tool: int = 0
    cutter_comp: bool = False  # G41/G42 in force (with any radius, zero included)
    #: 410 tool left, 420 right (after a negative radius swapped them), 400 off: #<_ccomp>
    cutter_comp_code: int = 400
    #: while compensation has moved the tool: its point (LinuxCNC's current_x...), program
    #: coordinates, mm; ``pos`` is then the programmed point
    comp_current: list[float] | None = None
    #: machine coordinates of the tool when it is not at ``pos``: after G40 the programmed
    #: point is current again, but the tool stays at its compensated point until it moves.
    #: Kept in machine coordinates: a tool length, G92 or coordinate system change before
    #: that motion moves the program's origin, not the tool
    tool_at: tuple[float, float, float] | None = None
    stored: dict[str, list[float]] = field(default_factory=dict)
    #: the path control mode in force (G61, G61.1, G64 P Q): an index into the
    #: interpreter's table of the program's modes (0: the controller's start-up mode)
    path: int = 0
    version: int = 0  # bumped whenever offsets/units/modes the fast path reads change
    #: units of the first motion (``"mm"``/``"inch"``), ``None`` before any
    first_motion_units: str | None = None

    def units_name(self) -> str:
        """``"inch"`` in G20, ``"mm"`` in G21."""
        return "inch" if self.scale != 1.0 else "mm"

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


class BlockError(Exception):
    """A problem with the block being executed (column, message)."""

    def __init__(self, column: int, message: str) -> None:
        super().__init__(message)
        self.column = column
        self.message = message


class EndOfProgramError(Exception):
    """M2 or M30 was executed."""


#: Kinds of notice for words the motion model leaves out (spindle, coolant, overrides,
#: I/O, dwells), each with the words a reader knows it by. They change no motion and no
#: verdict: :meth:`Notices.out` says them in one line, after the notices that matter.
OUTSIDE_MODEL: dict[str, str] = {
    "S": "S (spindle speed)",
    "G96": "G96/G97 (spindle speed mode)",
    "M19": "M19 (spindle orient)",
    "G4": "dwells",
    **{f"M{c}": f"M{c} (spindle)" for c in (3, 4, 5)},
    **{f"M{c}": f"M{c} (coolant)" for c in (7, 8, 9)},
    **{f"M{c}": f"M{c} (override switch)" for c in range(48, 54)},
    **{f"M{c}": f"M{c} (I/O)" for c in range(62, 69)},
}

#: Kinds whose notice says what the answer assumed (a tool without a table, a part of the
#: file not read, a mode taken as another): listed first.
_ANSWER_KEYS = ("no-tool-", "radius-T", "G41", "NUL", "after-end", "(", "/", "G6x", "G88")


class Notices:
    """Notices by kind: the first line of each kind, and how many blocks had it."""

    def __init__(self) -> None:
        self.first: dict[str, list[int]] = {}
        self.text: dict[str, str] = {}

    def note(self, key: str, line: int, message: str, count: int = 1) -> None:
        """Record ``count`` blocks of kind ``key`` (the first at ``line``)."""
        entry = self.first.get(key)
        if entry is None:
            self.first[key] = [line, count]
            self.text[key] = message
        else:
            entry[1] += count

    def out(self) -> tuple[Notice, ...]:
        """The notices: first those that say what the answer assumed, then the others,
        each group by line, repeated kinds saying how many blocks had them; last one line
        for every word outside the motion model (:data:`OUTSIDE_MODEL`), at the first of
        their lines."""
        answer: list[Notice] = []
        other: list[Notice] = []
        outside: list[tuple[int, str]] = []
        for key, (line, count) in self.first.items():
            if key in OUTSIDE_MODEL:
                where = f"line {line}" + (f" and {count - 1} more" if count > 1 else "")
                outside.append((line, f"{OUTSIDE_MODEL[key]} {where}"))
                continue
            msg = self.text[key]
            if count > 1:
                msg = f"{msg} ({count} blocks, the first here)"
            (answer if key.startswith(_ANSWER_KEYS) else other).append(Notice(line, msg))
        answer.sort(key=lambda n: n.line)
        other.sort(key=lambda n: n.line)
        if outside:
            outside.sort()
            words = ", ".join(text for _, text in outside)
            other.append(Notice(outside[0][0], "read but not part of the motion model, "
                                f"nothing to check: {words}"))
        return (*answer, *other)
