"""G-code (LinuxCNC RS274/NGC dialect) to motions."""

from pkmcheck.gcode.motions import ArcPlane, InterpretedProgram, MotionKind, Motions, Notice
from pkmcheck.gcode.program import interpret
from pkmcheck.gcode.tools import ToolEntry, ToolTable, parse_tool_table

__all__ = [
    "ArcPlane",
    "InterpretedProgram",
    "MotionKind",
    "Motions",
    "Notice",
    "ToolEntry",
    "ToolTable",
    "interpret",
    "parse_tool_table",
]
