"""Canned cycles G73, G81-G89 expanded into the motions LinuxCNC makes (``interp_cycles.cc``).

The arithmetic is LinuxCNC's, in program units (a peck count depends on it), and the
cycle's remembered R, Z, Q, I/J/K and initial level are kept as the numbers read:
LinuxCNC does not convert them when G20/G21 changes the units.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from pkmcheck.gcode.lexer import Word
from pkmcheck.gcode.motions import PLANE_AXES, MotionKind
from pkmcheck.gcode.rs274 import AXES, G83_RAPID_DELTA_MM, MAX_MOTIONS_PER_BLOCK, MM_PER_INCH
from pkmcheck.gcode.state import BlockError, Notices, State

__all__ = ["CYCLE_MOTIONS", "run_cycle"]

Point = tuple[float, float, float]
#: ``emit(kind, start, end)``: one straight motion in machine coordinates.
EmitLine = Callable[[int, Point, Point], None]
#: ``charge(motions, column)``: count motions against the program's bound before making them.
Charge = Callable[[int, int], None]

#: Most motions one repeat of a cycle makes without pecks (G87).
CYCLE_MOTIONS = 9


@dataclass
class _Cycle:
    """What one cycle block asks for, program units of the cycle plane (a, b, normal c)."""

    motion: int
    r_number: float  # R as given (or remembered)
    cc_number: float  # the normal-axis word as given (or remembered)
    r: float  # clearance level
    cc: float  # bottom
    old_cc: float  # initial level
    current_cc: float
    aa: float
    bb: float
    a_inc: float
    b_inc: float
    #: polar increments of each repeat in G91 (program units, radians): 0 without @, ^
    r_inc: float
    t_inc: float
    repeats: int
    dwell: float
    q: float
    ijk: list[float]
    polar_col: int = 0  # column of the polar word, for errors of its repeats
    exact_path: int = 0  # the index of G61 among the interpreter's path control modes


def _repeats(w: dict[str, Word]) -> int:
    if "l" not in w:
        return 1
    lv = w["l"].value
    if lv != int(lv) or lv < 0:
        raise BlockError(w["l"].column, "L (repeats) must be a whole number")
    if lv == 0:
        raise BlockError(w["l"].column, "cannot do zero repeats (L0) of a cycle")
    if lv > MAX_MOTIONS_PER_BLOCK:
        raise BlockError(w["l"].column, f"L{lv:g}: more than {MAX_MOTIONS_PER_BLOCK} "
                         "repeats in one block")
    return int(lv)


def _read(st: State, motion: int, col: int, w: dict[str, Word], sc: float) -> _Cycle:
    """The cycle's levels and words, with LinuxCNC's checks (``convert_cycle``)."""
    if st.feed == 0.0:
        raise BlockError(col, "canned cycle with zero feed rate: give F first")
    if st.inverse_time:
        raise BlockError(col, "canned cycles cannot be used in inverse time (G93)")
    if st.cutter_comp:
        raise BlockError(col, "Cannot use canned cycles with cutter compensation on")
    ia, ib, ic = PLANE_AXES[st.plane]
    la, lb, lc = AXES[ia], AXES[ib], AXES[ic]
    pname = ("XY", "XZ", "YZ")[st.plane]
    if "r" in w:
        r_number = w["r"].value
    elif st.motion == motion:
        r_number = st.cycle_r
    else:
        raise BlockError(col, "R clearance plane unspecified in the cycle")
    repeats = _repeats(w)
    if st.motion != motion and lc not in w:
        raise BlockError(col, f"{lc.upper()} value unspecified in {pname} plane canned cycle")
    cc_number = w[lc].value if lc in w else st.cycle_cc
    cur_u = [v / sc for v in st.pos]  # LinuxCNC's current_x..., program units
    current_cc = cur_u[ic]
    if st.cycle_il_flag:
        old_cc = st.cycle_il
    else:
        old_cc = st.cycle_il = current_cc
        st.cycle_il_flag = True
    polar = "@" in w or "^" in w  # in G17 only: a and b are X and Y
    r_inc = t_inc = 0.0
    if not st.incremental:
        a_inc = b_inc = 0.0
        r = r_number
        cc = cc_number
        if polar:
            radius = w["@"].value if "@" in w else math.hypot(cur_u[1], cur_u[0])
            theta = (math.radians(w["^"].value) if "^" in w
                     else math.atan2(cur_u[1], cur_u[0]))
            aa, bb = radius * math.cos(theta), radius * math.sin(theta)
        else:
            aa = w[la].value if la in w else cur_u[ia]
            bb = w[lb].value if lb in w else cur_u[ib]
    else:
        a_inc = w[la].value if la in w else 0.0
        b_inc = w[lb].value if lb in w else 0.0
        r_inc = w["@"].value if "@" in w else 0.0
        t_inc = math.radians(w["^"].value) if "^" in w else 0.0
        r = r_number + old_cc
        cc = r + cc_number
        aa = cur_u[ia]
        bb = cur_u[ib]
    if r < cc:
        raise BlockError(col, f"R less than {lc.upper()} in cycle in {pname} plane")
    c = _Cycle(motion, r_number, cc_number, r, cc, old_cc, current_cc, aa, bb, a_inc, b_inc,
               r_inc, t_inc, repeats, -1.0, -1.0, list(st.cycle_ijk))
    if c.r_inc or c.t_inc:
        c.polar_col = (w["@"] if "@" in w else w["^"]).column
    _read_words(st, c, col, w)
    return c


def _read_words(st: State, c: _Cycle, col: int, w: dict[str, Word]) -> None:
    """P (dwell), Q (peck), I/J/K (G87) and the spindle checks."""
    motion = c.motion
    if motion in (820, 860, 880, 890):
        if "p" in w:
            c.dwell = w["p"].value
        elif st.motion != motion or st.cycle_p < 0:
            raise BlockError(col, f"dwell time P word missing with G{motion // 10}")
        else:
            c.dwell = st.cycle_p
    if motion in (730, 830):
        if "q" in w:
            c.q = w["q"].value
        elif st.motion != motion or st.cycle_q < 0:
            raise BlockError(col, f"Q word missing with G{motion // 10}")
        else:
            c.q = st.cycle_q
        if c.q <= 0.0:
            raise BlockError(w["q"].column if "q" in w else col, "negative or zero Q value "
                             "used")
        pecks = (c.r - c.cc) / c.q
        if not pecks * c.repeats * 3 <= MAX_MOTIONS_PER_BLOCK:
            raise BlockError(w["q"].column if "q" in w else col, f"Q{c.q:g} makes more than "
                             f"{MAX_MOTIONS_PER_BLOCK} motions in one block")
    if motion == 870:
        # I, J, K: the offsets along the plane's axes are increments, the normal one
        # (the top of the back bore) absolute, or from the bottom in G91
        for letter in "ijk":
            if letter not in w and st.motion != 870:
                raise BlockError(col, f"{letter.upper()} word missing with G87")
        for k, letter in enumerate("ijk"):
            if letter in w:
                c.ijk[k] = w[letter].value
    if motion == 840 and st.spindle != 1:
        raise BlockError(col, "spindle not turning clockwise in G84 (give M3 first)")
    if motion in (860, 870, 880) and st.spindle == 0:
        raise BlockError(col, f"spindle not turning in G{motion // 10} (give M3 or M4 first)")


def _below(a: float, b: float) -> bool:
    """``a < b`` for levels LinuxCNC compares in program units: a level pkmcheck kept in
    mm and turned back into inches may be a few units in the last place off (1.5 in is
    38.1 mm, and 38.1 / 25.4 is 1.4999999999999998), and is then the same level."""
    return a < b and b - a > 4 * math.ulp(max(abs(a), abs(b)))


def _polar_step(aa: float, bb: float, c: _Cycle) -> tuple[float, float]:
    """One repeat's polar increments in G91 (LinuxCNC's CYCLE_MACRO): the radius, then
    the angle, of the hole before it."""
    for inc, is_radius in ((c.r_inc, True), (c.t_inc, False)):
        if not inc:
            continue
        if aa == 0.0 and bb == 0.0:
            raise BlockError(c.polar_col, "incremental (G91) polar motion from the origin: "
                             "its direction is not defined")
        radius, theta = math.hypot(bb, aa), math.atan2(bb, aa)
        if is_radius:
            radius += inc
        else:
            theta += inc
        aa, bb = radius * math.cos(theta), radius * math.sin(theta)
    return aa, bb


def _expand(st: State, c: _Cycle, sc: float, emit: EmitLine,
            dwell: Callable[[float], None]) -> float:
    """Emit the cycle's motions and its dwells at the bottom of each hole (G82, G86, G88,
    G89, as LinuxCNC's ``convert_cycle_g8x`` calls ``DWELL`` there); returns the clearance
    level the tool ends at."""
    ia, ib, ic = PLANE_AXES[st.plane]

    def pt(a: float, b: float, cz: float) -> Point:
        v = [0.0, 0.0, 0.0]
        v[ia] = a * sc
        v[ib] = b * sc
        v[ic] = cz * sc
        return st.to_machine(v)

    cur = [st.to_machine(st.pos)]

    def trav(a: float, b: float, cz: float) -> None:
        e = pt(a, b, cz)
        emit(MotionKind.RAPID, cur[0], e)
        cur[0] = e

    def feed(a: float, b: float, cz: float) -> None:
        e = pt(a, b, cz)
        emit(MotionKind.LINE, cur[0], e)
        cur[0] = e

    motion, r, cc, q, ijk = c.motion, c.r, c.cc, c.q, c.ijk
    current_cc = c.current_cc
    if _below(c.old_cc, r):
        trav(st.pos[ia] / sc, st.pos[ib] / sc, r)
        c.old_cc = r
        current_cc = r
    clear_cc = r if st.r_plane_retract else c.old_cc
    # the cycle's own motions run in G61 (convert_cycle_xy saves the path control mode
    # after that first rise to R, sets CANON_EXACT_PATH, and restores the mode after)
    saved_path, st.path = st.path, c.exact_path
    delta = G83_RAPID_DELTA_MM / MM_PER_INCH if sc != 1.0 else G83_RAPID_DELTA_MM
    aa, bb = c.aa, c.bb
    for repeat in range(c.repeats):
        aa += c.a_inc
        bb += c.b_inc
        if c.r_inc or c.t_inc:
            aa, bb = _polar_step(aa, bb, c)
        if repeat == 0 and _below(r, current_cc):
            trav(aa, bb, current_cc)
            trav(aa, bb, r)
        else:
            trav(aa, bb, clear_cc)
            if clear_cc > r:
                trav(aa, bb, r)
        if motion in (810, 820, 860):
            feed(aa, bb, cc)
            if motion != 810:
                dwell(c.dwell)
            trav(aa, bb, clear_cc)
        elif motion in (840, 890):
            feed(aa, bb, cc)
            if motion == 890:
                dwell(c.dwell)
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
            dwell(c.dwell)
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
    c.aa, c.bb = aa, bb
    st.path = saved_path
    return clear_cc


def run_cycle(st: State, notices: Notices, line: int, motion: int, col: int,
              w: dict[str, Word], sc: float, emit: EmitLine, charge: Charge,
              dwell: Callable[[float], None], exact_path: int) -> None:
    """Execute one canned-cycle block: check its words, emit its motions, keep its state.

    Parameters
    ----------
    st
        The modal state (updated: position, remembered R, Z, P, Q, I/J/K, motion mode).
    notices
        Where the dwell and G88 notices go.
    line
        The block's line, for notices.
    motion
        The cycle's G code times ten (730, 810 ... 890).
    col
        Column of the G word, for errors.
    w
        The block's words by letter (program units).
    sc
        mm per program unit.
    emit
        Called for each motion.
    charge
        Called once, before any motion, with the number of motions the block will make
        at most (repeats times pecks), so that a huge L is refused before it is expanded.
    dwell
        Called with each dwell's seconds, where the cycle dwells.
    exact_path
        The index of G61 (exact path) among the interpreter's path control modes.
    """
    c = _read(st, motion, col, w, sc)
    c.exact_path = exact_path
    pecks = int((c.r - c.cc) / c.q) + 1 if c.q > 0 else 0
    charge(c.repeats * (CYCLE_MOTIONS + 3 * pecks), w["l"].column if "l" in w else col)
    clear_cc = _expand(st, c, sc, emit, dwell)
    if motion in (820, 860, 880, 890):
        st.cycle_p = c.dwell
        notices.note("G4", line, "cycle dwell (P): a pause, not a motion")
    if motion == 880:
        notices.note("G88", line, "G88: the spindle is retracted by hand (M0 stop); that "
                     "move is not programmed and not checked, the path continues from the "
                     "clearance plane")
    if motion in (730, 830):
        st.cycle_q = c.q
    if motion == 870:
        st.cycle_ijk = c.ijk
    ia, ib, ic = PLANE_AXES[st.plane]
    newpos = [0.0, 0.0, 0.0]
    newpos[ia] = c.aa * sc
    newpos[ib] = c.bb * sc
    newpos[ic] = clear_cc * sc
    st.pos = newpos
    st.cycle_cc = c.cc_number
    st.cycle_r = c.r_number
    st.motion = motion
