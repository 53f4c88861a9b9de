"""The entry point: a whole program, fast path for runs of plain lines, interpreter for the rest."""

from __future__ import annotations

from pkmcheck.errors import Diagnostic, GcodeError
from pkmcheck.gcode.fast import MIN_CHUNK, Source, run_fast
from pkmcheck.gcode.interpreter import Interpreter
from pkmcheck.gcode.motions import InterpretedProgram
from pkmcheck.gcode.rs274 import MAX_ERRORS
from pkmcheck.gcode.tools import ToolTable
from pkmcheck.kinematics.machine import MachineDescription

__all__ = ["interpret", "run"]

#: Plain lines that must follow for the fast path to be tried.
LOOKAHEAD = 24


def _as_bytes(source: str | bytes) -> bytes:
    if isinstance(source, bytes):
        return source
    if isinstance(source, (bytearray, memoryview)):
        return bytes(source)
    # lone surrogates (from bytes decoded with surrogateescape, or arbitrary str) survive
    return source.encode("utf-8", errors="surrogatepass")


def run(source: str | bytes, machine: MachineDescription, tools: ToolTable | None, *,
        name: str = "<program>", fast: bool = True) -> InterpretedProgram:
    """See :func:`interpret`; ``fast=False`` uses the general path only."""
    try:
        data = _as_bytes(source)
    except Exception:  # pragma: no cover - str.encode with surrogatepass does not fail
        raise GcodeError([Diagnostic(1, 1, "the program is not text", name)]) from None
    src = Source.from_bytes(data)
    interp = Interpreter(machine, tools, name, capacity=src.nlines + 16)
    n = src.nlines
    i = 0
    chunk = MIN_CHUNK
    # The fast path pays a fixed cost per call (about a hundred numpy calls): it is only
    # tried where a run of plain lines starts (the next LOOKAHEAD lines have only bytes it
    # reads), and after a call that made no progress it rests for a growing number of
    # lines (a file whose lines are all plain-looking but not plain, e.g. blanks inside
    # words, runs on the general path at its own speed).
    known_bad = -1  # a line known not to be a candidate, at or after i
    rest_until = 0
    rest = 1
    while i < n and not interp.ended:
        if fast and i >= rest_until and i != known_bad:
            end = min(n, i + LOOKAHEAD)
            j = i
            while j < end and src.candidate(j):
                j += 1
            if j == end:
                nxt, chunk = run_fast(src, i, interp.state, interp.out, interp.notices,
                                       chunk)
                if nxt > i:
                    i = nxt
                    rest = 1
                    continue
                rest_until = i + rest
                rest = min(rest * 2, 4096)
            else:
                known_bad = j
                if j > i:
                    rest_until = j  # a short run: the general path is cheaper
        interp.run_text_line(src.text(i), i + 1)
        i += 1
        if len(interp.diags) >= MAX_ERRORS:
            break
    interp.finish()
    if interp.diags:
        raise GcodeError(interp.diags[:MAX_ERRORS])
    if interp.ended and i < n:
        after = next((k for k in range(i, n) if src.text(k).strip()), None)
        if after is not None:
            interp.note("after-end", after + 1, "lines after the end of the program (M2, M30 "
                        "or '%') are not read")
    if not interp.ended:
        interp.note("no-end", max(n, 1), "the program has no M2 or M30: accepted (rs274 "
                    "rejects a file that ends without one)")
    motions = interp.out.build()
    units = interp.state.first_motion_units or interp.state.units_name()
    return InterpretedProgram(motions=motions, notices=interp.notices_out(), lines=n,
                              units=units)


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
    return run(source, machine, tools, name=name)
