"""Step 20 of a block: its motion.

G0 and G1 (and G53's moves in machine coordinates), G2/G3 arcs, G5/G5.1 splines, the
points of a G5.2 NURBS block (:mod:`~pkmcheck.gcode.interpreter.nurbs_block`), G38.x
probing, G33 and G33.1 spindle-synchronised moves, G80, and the canned cycles
(:mod:`pkmcheck.gcode.cycles`). Under cutter compensation straight moves and arcs go to
:mod:`pkmcheck.gcode.compensation`, which makes their motions.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pkmcheck.gcode.arcs import arc_centre_ijk, arc_centre_r
from pkmcheck.gcode.interpreter.ends import find_end
from pkmcheck.gcode.interpreter.nurbs_block import nurbs_point, refuse_curve_modes
from pkmcheck.gcode.lexer import Word
from pkmcheck.gcode.motions import PLANE_AXES, MotionKind, PathControl
from pkmcheck.gcode.rs274 import (
    AXES,
    MAX_TURNS,
    NAN,
    PROBE_G,
    RADIUS_TOL_INCH_AS_MM,
    RADIUS_TOL_MM,
)
from pkmcheck.gcode.state import BlockError

if TYPE_CHECKING:
    from pkmcheck.gcode.interpreter.base import InterpreterBase
    from pkmcheck.gcode.interpreter.parse import Parsed

__all__ = ["run_motion"]


def run_motion(it: InterpreterBase, motion: int, motion_word: tuple[int, Word] | None, p: Parsed,
               sc: float, g53: bool) -> None:
    """Step 20 of execute_block: the block's motion (G code x 10), handed to the code
    that makes it."""
    st = it.state
    w = p.words
    col = motion_word[1].column if motion_word else p.first_col
    if motion in (0, 10):
        it.cc.straight()
        if motion == 10:
            if st.inverse_time:
                if "f" not in w:
                    raise BlockError(col, "G1 in inverse time (G93) needs an F word in "
                                      "its block")
            elif st.feed == 0.0:
                raise BlockError(col, "G1 with zero feed rate: give F before the "
                                  "first feed move")
        start = st.to_machine(st.pos)
        if g53:
            if it.cc.comp is not None:
                raise BlockError(col, "Cannot use g53 with cutter radius comp")
            if st.incremental:
                raise BlockError(col, "G53 cannot be used in incremental mode (G91)")
            end_m = list(start)
            for i, a in enumerate(AXES):
                if a in w:
                    end_m[i] = w[a].value * sc
            end = (end_m[0], end_m[1], end_m[2])
            target = st.to_program(end)
        else:
            target = find_end(st, w, sc)
            end = st.to_machine(target)
        st.motion = motion
        kind = MotionKind.RAPID if motion == 0 else MotionKind.LINE
        if it.cc.comp is not None:
            it.cc.move(kind, it.line, col, target)
            return
        it.emit_line(kind, start, end)
        st.pos = target
    elif motion in (20, 30):
        _arc(it, motion, col, w, sc)
        st.motion = motion
    elif motion in (50, 51):
        _spline(it, motion, col, w, sc)
    elif motion == 52:
        nurbs_point(it, col, w, sc)
    elif motion in PROBE_G:
        _probe(it, motion, col, w, sc)
    elif motion in (330, 331):
        _synced(it, motion, col, w, sc)
    elif motion == 800:
        st.motion = -1
        st.cycle_il_flag = False
    else:
        from pkmcheck.gcode.cycles import run_cycle  # loaded by the first canned cycle

        exact_path = it.path_index((int(PathControl.EXACT_PATH), 0.0, 0.0), col)
        run_cycle(st, it.notices, it.line, motion, col, w, sc, it.emit_line,
                  it.charge, it.out.add_dwell, exact_path)


def _synced(it: InterpreterBase, motion: int, col: int, w: dict[str, Word], sc: float) -> None:
    """G33 and G33.1 (LinuxCNC convert_straight): straight moves whose feed follows the
    spindle, K (distance per revolution) times S. G33 goes to its end point; G33.1,
    rigid tapping, goes there and back to where it started, the spindle reversed and
    I times faster on the way out (I below 1 counts as 1)."""
    st = it.state
    name = "G33" if motion == 330 else "G33.1"
    if st.spindle == 0:
        raise BlockError(col, f"spindle not turning in {name} (give M3 or M4 first)")
    if st.cutter_comp:
        raise BlockError(col, f"{name} with cutter radius compensation on is not "
                         "supported")
    if st.speed == 0.0:
        raise BlockError(col, f"{name} with zero spindle speed: the move would not "
                         "advance (give S)")
    feed = w["k"].value * sc * st.speed
    if feed <= 0.0:
        raise BlockError(w["k"].column, f"{name} needs a positive K (distance per "
                         "revolution)")
    target = find_end(st, w, sc)
    start = st.to_machine(st.pos)
    end = st.to_machine(target)
    it.emit_line(MotionKind.LINE, start, end, feed=(feed, NAN))
    if motion == 331:
        scale = max(w["i"].value, 1.0) if "i" in w else 1.0
        it.emit_line(MotionKind.LINE, end, start, feed=(feed * scale, NAN))
    else:
        st.pos = target
    it.note(name, it.line, f"{name} spindle-synchronised move: checked at K times "
            "S, the speed the spindle is programmed to; the real feed follows the "
            "spindle's speed")
    st.motion = motion


def _probe(it: InterpreterBase, motion: int, col: int, w: dict[str, Word], sc: float) -> None:
    """G38.2-G38.5 (LinuxCNC convert_probe): a straight feed move towards the target
    that stops where the probe touches (G38.2, G38.3) or leaves contact (G38.4,
    G38.5). Where that is cannot be known: the whole path to the target is checked,
    the worst case, and what follows runs as if contact came at the target (its
    position in #5061-#5063, #5070 = 1)."""
    st = it.state
    name = f"G38.{motion - 380}"
    if st.cutter_comp:
        raise BlockError(col, f"{name}: cannot probe with cutter radius compensation on")
    if st.inverse_time:
        raise BlockError(col, f"{name}: probing in inverse time (G93) has no defined "
                         "speed: probe in G94")
    if st.feed == 0.0:
        raise BlockError(col, f"{name}: cannot probe with zero feed rate (give F)")
    target = find_end(st, w, sc)
    if motion in (382, 384) and target == st.pos:
        raise BlockError(col, f"{name}: the start point is the probe point (no move to "
                         "probe along)")
    # the task waits for the motion before a probe (EMC_TRAJ_PROBE: "prevent blending of
    # this", emcTaskCheckPreconditions), and the interpreter for the probe's end before
    # it reads on (convert_probe sets probe_flag, and execute_block returns
    # INTERP_EXECUTE_FINISH): the queue runs dry on both sides
    it.out.add_dwell(0.0)
    it.emit_line(MotionKind.LINE, st.to_machine(st.pos), st.to_machine(target))
    it.out.add_dwell(0.0)
    it.note(name, it.line, f"{name} probe move: its whole path to the target is "
            "checked; the real stop point depends on contact, and what follows is "
            "checked as if the probe stopped at its target (#5061-#5063 the target, "
            "#5070 = 1)")
    st.pos = target
    values = it.params.values
    values[5061:5064] = [v / st.scale for v in target]
    values[5070] = 1.0
    st.motion = motion


def _spline(it: InterpreterBase, motion: int, col: int, w: dict[str, Word], sc: float) -> None:
    """G5 (cubic) and G5.1 (quadratic) splines, as LinuxCNC's convert_spline builds
    them (interp_convert.cc): in XY only, Z not moved. G5's control points are the
    start, start + (I, J), end + (P, Q) and the end; without I and J the first is
    the start minus the previous G5's (P, Q) (LinuxCNC's cycle_i, cycle_j, which G87
    shares), so consecutive G5 blocks join tangentially. G5.1's are the start,
    start + (I, J) and the end. The motion mode is left as it was (LinuxCNC's
    convert_spline does not set it). The curve is kept exact: G5.1's quadratic
    becomes the cubic with the same points at every parameter (degree elevation)."""
    st = it.state
    name = "G5" if motion == 50 else "G5.1"
    refuse_curve_modes(st, col, name, "a spline", "splines")
    if st.feed == 0.0:
        raise BlockError(col, f"{name} with zero feed rate: give F before the first "
                         "feed move")
    if "z" in w:
        raise BlockError(w["z"].column, f"{name}: splines may not have motion in Z")
    has_i, has_j = "i" in w, "j" in w
    if motion == 51:
        if not (has_i and has_j):
            raise BlockError(col, "must specify both I and J with G5.1")
    else:
        if has_i != has_j:
            raise BlockError(w["i" if has_i else "j"].column, "G5: must specify both I "
                             "and J, or neither")
        if "p" not in w or "q" not in w:
            raise BlockError(col, "must specify both P and Q with G5")
    if has_i:
        di, dj = w["i"].value * sc, w["j"].value * sc
    else:  # the previous G5's end tangent, in the numbers it was given
        di, dj = st.cycle_ijk[0] * sc, st.cycle_ijk[1] * sc
    target = find_end(st, w, sc)
    s = st.pos
    z = s[2]
    a = (s[0] + di, s[1] + dj, z)
    if motion == 51:
        # the quadratic (s, a, e) is the cubic (s, s + 2/3 (a - s), e + 2/3 (a - e), e)
        p1 = (s[0] + 2.0 / 3.0 * di, s[1] + 2.0 / 3.0 * dj, z)
        p2 = (target[0] + 2.0 / 3.0 * (a[0] - target[0]),
              target[1] + 2.0 / 3.0 * (a[1] - target[1]), z)
    else:
        p1 = a
        pv, qv = w["p"].value, w["q"].value
        p2 = (target[0] + pv * sc, target[1] + qv * sc, z)
        st.cycle_ijk[0], st.cycle_ijk[1] = -pv, -qv
    it.emit_spline(st.to_machine(s), (st.to_machine(list(p1)), st.to_machine(list(p2))),
                   st.to_machine(target))
    st.pos = target


def _arc(it: InterpreterBase, motion: int, col: int, w: dict[str, Word], sc: float) -> None:
    """G2 and G3 (LinuxCNC convert_arc): the centre from I, J, K or R, checked against
    the end point; under compensation handed to it."""
    st = it.state
    it.cc.check_arc(col)
    if st.inverse_time:
        if "f" not in w:
            raise BlockError(col, "arc in inverse time (G93) needs an F word in its block")
    elif st.feed == 0.0:
        raise BlockError(col, "arc with zero feed rate: give F before the first feed "
                          "move")
    ia, ib, inn = PLANE_AXES[st.plane]
    letters = "ijk"
    la, lb = letters[ia], letters[ib]
    ln = letters[inn]
    pname = ("XY", "XZ", "YZ")[st.plane]
    if ln in w:
        raise BlockError(w[ln].column, f"{ln.upper()} word given for an arc in the "
                          f"{pname} plane")
    has_r = "r" in w
    has_ij = la in w or lb in w
    # polar words give an XY end point (they are refused outside G17)
    axes_in_plane = AXES[ia] in w or AXES[ib] in w or "@" in w or "^" in w
    if has_r and has_ij:
        raise BlockError(w["r"].column, "arc with both R and I/J/K: use one format")
    if not has_r and not has_ij:
        raise BlockError(col, f"arc without {la.upper()}{lb.upper()} centre or R radius")
    if has_r and not axes_in_plane:
        raise BlockError(col, f"R-format arc needs an end point ({AXES[ia].upper()} or "
                          f"{AXES[ib].upper()})")
    turns = 1
    if "p" in w:
        pv = w["p"].value
        if pv != int(pv):
            raise BlockError(w["p"].column, "P (turns) of an arc must be a whole number")
        if pv < 1:
            raise BlockError(w["p"].column, "P (turns) of an arc must be 1 or more")
        if pv > MAX_TURNS:
            raise BlockError(w["p"].column, f"P (turns) of an arc is too large (at most "
                              f"{MAX_TURNS})")
        turns = int(pv)
        it.charge(turns, w["p"].column)
        it.extra_turns += turns - 1
    target = find_end(st, w, sc)
    s = st.pos
    sa, sb = s[ia], s[ib]
    ea, eb = target[ia], target[ib]
    inch = st.scale != 1.0
    if has_r:
        ca, cb = arc_centre_r(motion, col, sa, sb, ea, eb, w["r"].value * sc,
                              RADIUS_TOL_INCH_AS_MM if inch else RADIUS_TOL_MM)
    else:
        ia_v = w[la].value * sc if la in w else 0.0
        ib_v = w[lb].value * sc if lb in w else 0.0
        if st.ijk_absolute:
            if la not in w or lb not in w:
                missing = la if la not in w else lb
                raise BlockError(col, f"{missing.upper()} word missing in absolute-centre "
                                 "arc (G90.1)")
            ca, cb = ia_v, ib_v
        else:
            ca, cb = sa + ia_v, sb + ib_v
        arc_centre_ijk(col, (sa, sb), (ca, cb), (ea, eb), (AXES[ia], AXES[ib]), st.scale)
    if st.rot[st.g5x_index] and st.plane != 0:
        raise BlockError(col, "arcs in G18/G19 in a rotated coordinate system are not "
                          "supported")
    if it.cc.comp is not None:
        it.cc.move(MotionKind.ARC, it.line, col, target, (ca, cb),
                   turns if motion == 30 else -turns)
        return
    center = list(s)
    center[ia] = ca
    center[ib] = cb
    start_m = st.to_machine(s)
    end_m = st.to_machine(target)
    center_m = st.to_machine(center)
    it.emit_arc(start_m, end_m, center_m, st.plane, 1 if motion == 30 else -1,
                turns - 1)
    st.pos = target
