"""The motion list has no jumps: every motion starts where the one before it ended.

The machine cannot teleport, and the validation checks each motion from its own start:
a motion that starts elsewhere than the previous end leaves the stretch between them
unchecked. :func:`chained_run` wraps the interpreter's entry point so that every program
the test suite interprets (``tests/conftest.py`` installs it) is held to this. The one
exception is LinuxCNC's own: G88 waits at the bottom of its hole for a retract by hand.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from pkmcheck.gcode.motions import InterpretedProgram, MotionKind, Motions

__all__ = ["ATOL", "RTOL", "assert_chained", "chained_run", "has_manual_retract"]

#: How far (mm) a motion's start may be from the previous end: rounding, not a jump.
ATOL = 1e-9
#: ... plus this fraction of the coordinate (a few units in the last place of a double).
RTOL = 1e-14


def assert_chained(m: Motions, name: str = "<program>", *, manual_retract: bool = False
                   ) -> None:
    """Fail unless ``m.start[i]`` is ``m.end[i - 1]`` for every motion after the first.

    To rounding only (:data:`ATOL` mm plus :data:`RTOL` of the coordinate): an offset
    change between two motions turns the current point into program coordinates and back,
    as LinuxCNC does, which may move its last bits; anything larger is a jump.

    ``manual_retract``: the program has a G88 cycle, which stops at the bottom of the
    hole for the operator to retract the spindle by hand (a move no program makes, said
    by a notice): a jump is allowed after a feed move, along one axis only."""
    if len(m) < 2:
        return
    prev = m.end[:-1]
    off = np.abs(m.start[1:] - prev) > ATOL + RTOL * np.abs(prev)
    off |= np.isnan(m.start[1:])
    if manual_retract:
        by_hand = (m.kind[:-1] == MotionKind.LINE) & (off.sum(axis=1) == 1)
        off &= ~by_hand[:, None]
    jump = np.flatnonzero(np.any(off, axis=1))
    if jump.size:
        i = int(jump[0]) + 1
        raise AssertionError(
            f"{name}: motion {i} (line {int(m.line[i])}) starts at {m.start[i].tolist()}, "
            f"the motion before it (line {int(m.line[i - 1])}) ended at "
            f"{m.end[i - 1].tolist()} ({jump.size} jumps in {len(m)} motions)")


def has_manual_retract(out: InterpretedProgram) -> bool:
    """Whether the program ran a G88 cycle (its notice says the retract is by hand)."""
    return any(n.message.startswith("G88:") for n in out.notices)


def chained_run(run: Callable[..., InterpretedProgram]) -> Callable[..., InterpretedProgram]:
    """``run`` (``pkmcheck.gcode.program.run``) checking its motions with
    :func:`assert_chained`."""

    def checked(*args: Any, **kwargs: Any) -> InterpretedProgram:
        out = run(*args, **kwargs)
        assert_chained(out.motions, str(kwargs.get("name", "<program>")),
                       manual_retract=has_manual_retract(out))
        return out

    return checked
