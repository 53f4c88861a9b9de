"""LinuxCNC tool tables (``T1 P1 Z1.5 D6.0 ;comment``).

The format is LinuxCNC's (``src/emc/rs274ngc/tool_parse.cc``, ``loadToolTable``): one
tool per line, words in any order, ``T`` tool number, ``P`` pocket, ``X Y Z A B C U V W``
offsets, ``D`` diameter, ``I J Q`` lathe data, ``;`` starts the comment. Blank lines and
lines that are only a comment are skipped.

Units: LinuxCNC reads the tool table in the machine's units (``[TRAJ]LINEAR_UNITS``);
a pkmcheck machine is in mm, so **a pkmcheck tool table is in mm**, whatever the units of
the program (G20 does not change how the table is read). ``rs274`` standalone has no
machine configuration and reads its table in inches; the differential tests write a
converted copy for it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING

from pkmcheck.errors import Diagnostic, ToolTableError

if TYPE_CHECKING:
    from pkmcheck.kinematics.interpreter_view import MachineSetup

__all__ = ["ToolEntry", "ToolTable", "machine_tool_table", "parse_tool_table"]

_OFFSET_LETTERS = "xyzabcuvw"
_OTHER_LETTERS = "dijq"


@dataclass(frozen=True, slots=True)
class ToolEntry:
    """One tool.

    Attributes
    ----------
    number
        Tool number (``T``).
    pocket
        Pocket (``P``); equal to ``number`` when the line has no ``P``.
    offset
        Tool offsets along X, Y, Z, mm (G43 applies all three).
    diameter
        ``D``, mm (0 when absent).
    comment
        Text after ``;``.
    line
        1-based line of the table.
    """

    number: int
    pocket: int
    offset: tuple[float, float, float]
    diameter: float = 0.0
    comment: str = ""
    line: int = 0


def _empty() -> Mapping[int, ToolEntry]:
    return MappingProxyType({})


@dataclass(frozen=True, slots=True)
class ToolTable:
    """A tool table: tools by number, lengths in mm."""

    tools: Mapping[int, ToolEntry] = field(default_factory=_empty)
    source: str = "<tools>"

    def get(self, number: int) -> ToolEntry | None:
        """Tool ``number``, or ``None``."""
        return self.tools.get(number)

    def __len__(self) -> int:
        return len(self.tools)


def _read_number(text: str, start: int) -> tuple[float | None, int]:
    i = start
    n = len(text)
    while i < n and text[i] in " \t":
        i += 1
    j = i
    if j < n and text[j] in "+-":
        j += 1
    digits = False
    dot = False
    while j < n and (text[j].isdigit() or (text[j] == "." and not dot)):
        digits = digits or text[j].isdigit()
        dot = dot or text[j] == "."
        j += 1
    # exponents are accepted as C's strtod does
    if digits and j < n and text[j] in "eE":
        k = j + 1
        if k < n and text[k] in "+-":
            k += 1
        if k < n and text[k].isdigit():
            while k < n and text[k].isdigit():
                k += 1
            j = k
    if not digits:
        return None, i
    try:
        value = float(text[i:j])
    except ValueError:
        return None, i
    return value, j


def parse_tool_table(text: str, *, name: str = "<tools>") -> ToolTable:
    """Read a LinuxCNC tool table; lengths are mm (see the module docstring).

    Parameters
    ----------
    text
        The table.
    name
        Its name in messages (as ``interpret``'s ``name``).

    Returns
    -------
    ToolTable

    Raises
    ------
    ToolTableError
        Every unreadable line (letter, number, duplicate tool), with line and column.
    """
    diags: list[Diagnostic] = []
    tools: dict[int, ToolEntry] = {}
    for lineno, raw in enumerate(text.replace("\r\n", "\n").split("\n"), start=1):
        body, _, comment = raw.partition(";")
        if not body.strip():
            continue
        values: dict[str, float] = {}
        i = 0
        n = len(body)
        bad = False
        while i < n:
            c = body[i]
            if c in " \t\r":
                i += 1
                continue
            low = c.lower()
            if low not in "tp" + _OFFSET_LETTERS + _OTHER_LETTERS:
                diags.append(Diagnostic(lineno, i + 1, f"unexpected {c!r} in a tool table line; "
                                        "expected T, P, X..W, D, I, J or Q", name))
                bad = True
                break
            value, end = _read_number(body, i + 1)
            if value is None or not math.isfinite(value):
                diags.append(Diagnostic(lineno, i + 1, f"{c.upper()} needs a finite number",
                                        name))
                bad = True
                break
            if low in values:
                diags.append(Diagnostic(lineno, i + 1, f"{c.upper()} given twice on one line",
                                        name))
                bad = True
                break
            values[low] = value
            i = end
        if bad:
            continue
        if "t" not in values:
            diags.append(Diagnostic(lineno, 1, "tool table line without a T (tool number)",
                                    name))
            continue
        t = values["t"]
        if t != int(t) or t < 0:
            diags.append(Diagnostic(lineno, 1, f"tool number must be a whole number >= 0, "
                                    f"got {t:g}", name))
            continue
        number = int(t)
        if number in tools:
            diags.append(Diagnostic(lineno, 1, f"tool {number} is already defined on line "
                                    f"{tools[number].line}", name))
            continue
        pocket = int(values.get("p", number))
        tools[number] = ToolEntry(
            number=number,
            pocket=pocket,
            offset=(values.get("x", 0.0), values.get("y", 0.0), values.get("z", 0.0)),
            diameter=values.get("d", 0.0),
            comment=comment.strip(),
            line=lineno,
        )
        if len(diags) >= 100:
            break
    if diags:
        raise ToolTableError(diags[:100])
    return ToolTable(MappingProxyType(tools), name)


def machine_tool_table(machine: MachineSetup) -> ToolTable | None:
    """The tool table a machine description carries (its ``tools``), or ``None``."""
    if not machine.tools:
        return None
    entries = {t.number: ToolEntry(t.number, t.number if t.pocket is None else t.pocket,
                                   (float(t.offset[0]), float(t.offset[1]),
                                    float(t.offset[2])), float(t.diameter))
               for t in machine.tools}
    return ToolTable(MappingProxyType(entries), f"{machine.name} (machine tools)")
