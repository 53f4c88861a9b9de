"""The end point of a block's axis words, as LinuxCNC's ``find_ends`` computes it."""

from __future__ import annotations

import math

from pkmcheck.gcode.lexer import Word
from pkmcheck.gcode.rs274 import AXES
from pkmcheck.gcode.state import BlockError, State

__all__ = ["find_end"]


def find_end(st: State, w: dict[str, Word], sc: float) -> list[float]:
    """Where the block's axis words take the current point, program coordinates (mm):
    X, Y, Z absolute (G90) or added (G91), then the polar words."""
    t = list(st.pos)
    for i, a in enumerate(AXES):
        if a in w:
            v = w[a].value * sc
            t[i] = st.pos[i] + v if st.incremental else v
    if "@" in w or "^" in w:
        t[0], t[1] = _polar(st, t[0], t[1], w, sc)
    return t


def _polar(st: State, x: float, y: float, w: dict[str, Word], sc: float
           ) -> tuple[float, float]:
    """The XY end point of polar words (LinuxCNC find_ends): in G90 the radius and
    angle around the program origin, a missing one taken from the current point; in
    G91 the radius and angle added to the current point's."""
    radius = w.get("@")
    angle = w.get("^")
    if not st.incremental:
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
