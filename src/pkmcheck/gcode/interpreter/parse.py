"""A block's words sorted by modal group and checked, before any of them takes effect.

:func:`parse_block` reads the G and M codes into their modal groups and the other words
by letter (LinuxCNC's ``read_items``); :func:`motion_to_be` is which motion the block
makes and :func:`check_unused_words` the words no code of the block uses (LinuxCNC's
``enhance_block`` and ``check_other_codes``); :func:`check_finite`, after the block, that
nothing it computed overflowed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pkmcheck.gcode.lexer import Block, Word
from pkmcheck.gcode.rs274 import AXES, CYCLE_G, GROUP_OF_G, GROUP_OF_M, UNSUPPORTED_G
from pkmcheck.gcode.state import BlockError, State

__all__ = ["Parsed", "check_finite", "check_unused_words", "motion_to_be", "parse_block"]


@dataclass
class Parsed:
    """A block sorted by word kind, values as read (program units)."""

    g: dict[int, tuple[int, Word]]  # group -> (code*10, word)
    m: dict[int, tuple[int, Word]]
    words: dict[str, Word]
    first_col: int


def check_finite(st: State, p: Parsed) -> None:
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


def parse_block(st: State, block: Block) -> Parsed:
    """The words of ``block`` sorted by kind and checked as LinuxCNC reads them
    (``read_g``, ``read_m`` and the other ``read_*``; ``enhance_block`` for polar words)."""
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
        _check_polar(st, words)
    return Parsed(g, m, words, block.words[0].column if block.words else 1)


def _check_polar(st: State, words: dict[str, Word]) -> None:
    """LinuxCNC's enhance_block: polar coordinates replace X and Y, in G17 only (the
    plane in force before the block)."""
    polar = words["@"] if "@" in words else words["^"]
    if st.plane != 0:
        raise BlockError(polar.column, "polar coordinates (@ radius, ^ angle) can only "
                         "be used in the G17 plane")
    for a in "xy":
        if a in words:
            raise BlockError(words[a].column, "polar coordinates (@, ^) and an "
                             f"{a.upper()} word in one block: give one or the other")


def motion_to_be(st: State, p: Parsed) -> int:
    """LinuxCNC's enhance_block: which motion the block makes (G code x 10), -1 none."""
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


def check_unused_words(p: Parsed, motion: int) -> None:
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
    io = p.m[5][0] if p.m.get(5) is not None else None
    m66 = io == 66
    analog_out = io in (67, 68)
    if "e" in w and not (synced or io in (66, 67, 68)
                         or (p.m.get(9) is not None and p.m[9][0] == 51)):
        raise BlockError(w["e"].column, "E word with no M66, M67 or M68 to use it")
    if analog_out and ("e" not in w or round(w["e"].value) < 0):
        # convert_m: the analog output's index (E) and its value (Q)
        raise BlockError(p.m[5][1].column, f"M{io} needs an E word (the analog output, "
                         "0 or more)")
    if m66:
        # convert_m's checks of an input wait: a digital (P) or an analog (E) input
        if ("p" in w) == ("e" in w):
            raise BlockError(p.m[5][1].column, "M66 needs a P word (a digital input) or "
                             "an E word (an analog input), not both")
        if "e" in w and "l" in w and round(w["l"].value) != 0:
            raise BlockError(w["l"].column, "M66 waits on an analog input (E) only "
                             "immediately (L0)")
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
                         or (p.g.get(13) and p.g[13][0] == 640) or m19 or m66
                         or analog_out):
        raise BlockError(w["q"].column, "Q word with no G code that uses it")
    if "l" in w and not (cycle or g0code == 100 or m66 or motion == 52):
        raise BlockError(w["l"].column, "L word with no canned cycle or G10 to use it")
    if "h" in w and not (p.g.get(8) and p.g[8][0] in (430, 432)):
        raise BlockError(w["h"].column, "H word with no G43 to use it")
    if "d" in w and not (p.g.get(7) and p.g[7][0] in (410, 411, 420, 421)) and not (
            p.g.get(14) and p.g[14][0] == 960):
        raise BlockError(w["d"].column, "D word with no G41 or G42 to use it")
