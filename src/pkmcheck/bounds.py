"""The bounds that stop a program that does not end: constants only, so that the command
line can show them in ``--help`` without loading the interpreter (and numpy)."""

from __future__ import annotations

__all__ = ["DEFAULT_CHUNK_MOTIONS", "DEFAULT_MAX_LINES", "DEFAULT_MAX_MOTIONS"]

#: Default bound on the motions a program may make (an endless loop stops there).
DEFAULT_MAX_MOTIONS = 50_000_000
#: Default bound on the lines a program may execute, every pass through a loop counted.
DEFAULT_MAX_LINES = 20_000_000
#: Default chunk of ``pkmcheck validate``: a program of more motions is interpreted twice
#: and validated in chunks of about this many (the same report, memory bounded whatever
#: its length). Above the 1,000,000-line benchmark program's motions, which one pass
#: validates faster (its second interpretation would cost about 0.4 s).
DEFAULT_CHUNK_MOTIONS = 1_048_576
