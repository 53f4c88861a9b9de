"""Steps 2-18 of a block (LinuxCNC's ``execute_block``): feed to retract mode.

:func:`feed_tool_spindle` is feed mode, F, S, T, M6/M61, spindle (with M70-M73, the
modal state's save and restore: :func:`modal_context`), coolant, the overrides and I/O;
:func:`set_modes` dwell, plane, units, cutter compensation, tool length
(:func:`tool_length`), coordinate system, path control, distance modes and retract
mode.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pkmcheck.errors import Diagnostic
from pkmcheck.gcode.compensation.commands import forbid_with_comp
from pkmcheck.gcode.lexer import Word
from pkmcheck.gcode.rs274 import AXES, MM_PER_INCH
from pkmcheck.gcode.state import BlockError

if TYPE_CHECKING:
    from pkmcheck.gcode.interpreter.base import InterpreterBase
    from pkmcheck.gcode.interpreter.parse import Parsed
    from pkmcheck.gcode.modal_save import SavedModes

__all__ = ["feed_tool_spindle", "modal_context", "restore_modes", "set_modes", "tool_length"]


def feed_tool_spindle(it: InterpreterBase, p: Parsed) -> None:
    """Steps 2-9 of execute_block: feed mode, F, S, T, M6/M61, spindle, coolant, I/O."""
    st = it.state
    w = p.words
    g = p.g
    sc = st.scale
    # 2. feed mode
    fm = g.get(5)
    if fm is not None:
        # any G93/G94 sets the feed to 0 (LinuxCNC convert_feed_mode), so the next
        # feed move needs an F
        st.inverse_time = fm[0] == 930
        st.feed = 0.0
    # 3. F: read in the units in force before this block's G20/G21, as LinuxCNC's
    # SET_FEED_RATE precedes USE_LENGTH_UNITS (execute_block order).
    if "f" in w:
        f = w["f"].value
        if f < 0:
            raise BlockError(w["f"].column, "negative F word")
        st.feed = f if st.inverse_time else f * sc
    # 4. S
    if "s" in w:
        if w["s"].value < 0:
            raise BlockError(w["s"].column, "negative spindle speed (S)")
        st.speed = w["s"].value
        it.note("S", it.line, "S (spindle speed) read; speeds are not part of the "
                "motion model")
        # LinuxCNC's canon sends every S word to the task (SET_SPINDLE_SPEED, emccanon.cc),
        # which waits for the motion before it (emcTaskCheckPreconditions: the spindle
        # speed waits for motion and I/O): the queue runs dry there
        it.out.add_dwell(0.0)
    # 5. T
    if "t" in w:
        t = w["t"].value
        if t < 0 or t != int(t):
            raise BlockError(w["t"].column, "T must be a whole number >= 0")
        if it.tools is not None and int(t) != 0 and it.tools.get(int(t)) is None:
            # LinuxCNC (convert_tool_select): "Requested tool %d not found in the tool
            # table"; without a table pkmcheck does not check T at all
            raise BlockError(w["t"].column, f"tool {int(t)} is not in the tool table")
        st.selected_tool = int(t)
        it.note("T", it.line, "T (tool select) read; the tool is only used by "
                "G43 without H")
    # 6. M6 / M61
    mg6 = p.m.get(6)
    if mg6 or p.m.get(7) or p.m.get(8):
        # the task waits for the motion before a tool, spindle or coolant command
        # (emctaskmain.cc, emcTaskCheckPreconditions): the queue runs dry there
        it.out.add_dwell(0.0)
    if mg6:
        if mg6[0] == 6:
            st.tool = st.selected_tool
            it.note("M6", it.line, "M6 tool change: no motion is made for it (the "
                    "tool-change position is not modelled); lengths apply with G43")
        else:
            if "q" not in w:
                raise BlockError(mg6[1].column, "M61 needs a Q word (tool number)")
            st.tool = int(w["q"].value)
    # 7. spindle
    mg7 = p.m.get(7)
    if mg7:
        code = mg7[0]
        if code == 19:
            it.note("M19", it.line, "M19 spindle orient not modelled")
        elif code >= 70:
            modal_context(it, code, mg7[1].column)
        else:
            st.spindle = {3: 1, 4: -1, 5: 0}[code]
            it.note(f"M{code}", it.line, f"M{code} (spindle) read; not part of "
                    "the motion model")
    # 8. coolant
    mg8 = p.m.get(8)
    if mg8:
        it.note(f"M{mg8[0]}", it.line, f"M{mg8[0]} (coolant) read; not part of "
                "the motion model")
    mg9 = p.m.get(9)
    if mg9:
        it.note(f"M{mg9[0]}", it.line, f"M{mg9[0]} (override switch) read; not "
                "modelled")
        if mg9[0] == 52:
            # adaptive feed: the task waits for the motion before it (EMC_MOTION_ADAPTIVE,
            # emcTaskCheckPreconditions); the other switches do not wait
            it.out.add_dwell(0.0)
        else:
            # but each ends G64 Q's chain (ENABLE/DISABLE_FEED_OVERRIDE, _SPEED_OVERRIDE,
            # _FEED_HOLD: flush_segments, emccanon.cc)
            it.out.add_segment_flush()
    mg5 = p.m.get(5)
    if mg5:
        it.note(f"M{mg5[0]}", it.line, f"M{mg5[0]} (digital/analog I/O) read; not "
                "modelled")
        if mg5[0] in (64, 65, 66, 68):
            # the immediate outputs and the input wait: the task waits for the motion
            # before them (emccanon.cc SET_AUX_OUTPUT_BIT/VALUE, WAIT, "now" set;
            # emcTaskCheckPreconditions); M62, M63 and M67 go with the next motion
            it.out.add_dwell(0.0)
        elif mg5[0] in (62, 63, 67):
            # which is a segment of its own: SET_MOTION_OUTPUT_BIT/VALUE end G64 Q's
            # chain (flush_segments, emccanon.cc)
            it.out.add_segment_flush()


def set_modes(it: InterpreterBase, p: Parsed) -> None:
    """Steps 10-18 of execute_block: dwell, plane, units ... retract mode."""
    st = it.state
    w = p.words
    g = p.g
    group0 = g.get(0)
    g0code = group0[0] if group0 else None
    sc = st.scale
    # 10. dwell
    if g0code == 40:
        if "p" not in w:
            raise BlockError(group0[1].column if group0 else 1, "G4 needs a P word "
                              "(dwell seconds)")
        if w["p"].value < 0:
            raise BlockError(w["p"].column, "negative dwell time")
        it.note("G4", it.line, "G4 dwell: a pause, not a motion")
        # the task runs it after the motions before it stop (emctaskmain.cc: a delay
        # waits for motion): its time counts in the planner's timing, nothing to check
        it.out.add_dwell(w["p"].value)
    # 11. plane
    gp = g.get(2)
    if gp:
        st.plane = {170: 0, 180: 1, 190: 2}[gp[0]]
    # 12. units
    gu = g.get(6)
    if gu:
        st.scale = MM_PER_INCH if gu[0] == 200 else 1.0
        sc = st.scale
    # 13. cutter compensation
    gc = g.get(7)
    if gc:
        it.cc.set_mode(gc[0], gc[1], w, it.line)
    # 14. tool length
    gt = g.get(8)
    if gt:
        tool_length(it, gt, w, sc)
    # 15. coordinate system
    gcs = g.get(12)
    if gcs:
        forbid_with_comp(st, gcs[1].column, "Cannot change coordinate systems with "
                         "cutter radius compensation on")
        m = st.to_machine(st.pos)
        index = [540, 550, 560, 570, 580, 590, 591, 592, 593].index(gcs[0])
        if index != st.g5x_index:
            # parameters written while the system was in force take effect now
            it.params.reload_offsets()
            # another system: its offsets go to the task (convert_coordinate_system's
            # SET_G5X_OFFSET, SET_G92_OFFSET, SET_XY_ROTATION; the same system sends
            # nothing), which waits for the motion before them
            it.out.add_dwell(0.0)
        st.g5x_index = index
        st.pos = st.to_program(m)
    # 16. path control
    gpc = g.get(13)
    if gpc:
        it.note("G6x", it.line, "G61/G64 path control read; the path is checked as "
                "programmed (exact path), the timing blends as the planner does")
        path_control(it, gpc[0], w, sc, gpc[1].column)
    if g.get(14):
        it.note("G96", it.line, "G96/G97 spindle speed mode read; speeds are not "
                "part of the motion model")
    # 17. distance modes
    gd = g.get(3)
    if gd:
        st.incremental = gd[0] == 910
    gda = g.get(4)
    if gda:
        st.ijk_absolute = gda[0] == 901
    # 18. retract mode
    gr = g.get(10)
    if gr:
        st.r_plane_retract = gr[0] == 990


def path_control(it: InterpreterBase, code: int, w: dict[str, Word], sc: float, col: int
                 ) -> None:
    """G61, G61.1, G64 with P and Q (LinuxCNC's ``convert_control_mode``): the mode of the
    motions from now on. A negative or missing P is 0 (the planner's own limit only); a
    missing or negative Q is P's if P was given, else 0; both are read in the units in
    force after this block's G20/G21 (the canon converts them with ``FROM_PROG_LEN``).
    The path is still checked as programmed: blending is a matter of timing."""
    from pkmcheck.gcode.motions import PathControl

    # every G61, G61.1 and G64 word ends G64 Q's chain, the mode the same or not
    # (SET_MOTION_CONTROL_MODE: flush_segments, emccanon.cc)
    it.out.add_segment_flush()
    if code == 610:
        it.set_path_mode((int(PathControl.EXACT_PATH), 0.0, 0.0), col)
        return
    if code == 611:
        it.set_path_mode((int(PathControl.EXACT_STOP), 0.0, 0.0), col)
        return
    p = w["p"].value if "p" in w else -1.0
    q = w["q"].value if "q" in w else -1.0
    tolerance = max(p, 0.0) * sc
    naive = q * sc if q >= 0 else tolerance
    it.set_path_mode((int(PathControl.CONTINUOUS), tolerance, naive), col)


def tool_length(it: InterpreterBase, gt: tuple[int, Word], w: dict[str, Word], sc: float
                ) -> None:
    """G43, G43.1, G43.2, G49 (LinuxCNC convert_tool_length_offset): the tool length
    offset changes, the tool stays where it is in machine coordinates."""
    st = it.state
    code, word = gt
    m = st.to_machine(st.pos)
    # every G43/G49 sends the offset to the task (USE_TOOL_LENGTH_OFFSET), which waits for
    # the motion before it (emcTaskCheckPreconditions: EMC_TRAJ_SET_OFFSET)
    it.out.add_dwell(0.0)
    if code == 490:
        st.tool_offset = [0.0, 0.0, 0.0]
    elif code == 431:
        for i, a in enumerate(AXES):
            if a in w:
                st.tool_offset[i] = w[a].value * sc
    else:
        if code == 432 and "h" in w and any(a in w for a in AXES):
            raise BlockError(word.column, "G43.2: cannot have both H and axis words")
        number = st.tool
        if "h" in w:
            h = w["h"].value
            if h < 0 or h != int(h):
                raise BlockError(w["h"].column, "H must be a whole number >= 0")
            # H0 is the tool in the spindle (LinuxCNC convert_tool_length_offset)
            number = int(h) or st.tool
        col = w["h"].column if "h" in w else word.column
        entry = it.tool_entry(number, col, f"G{word.text}", "length")
        off: tuple[float, float, float] = entry.offset if entry else (0.0, 0.0, 0.0)
        if code == 430:
            st.tool_offset = list(off)
        else:  # G43.2 adds
            st.tool_offset = [a + b for a, b in zip(st.tool_offset, off, strict=True)]
    st.pos = st.to_program(m)


def modal_context(it: InterpreterBase, code: int, col: int) -> None:
    """M70 save, M71 invalidate, M72 restore, M73 save to restore on return, the
    context of the current call level (see :mod:`pkmcheck.gcode.modal_save`)."""
    from pkmcheck.gcode import modal_save  # loaded by the first M70-M73

    level = len(it.call_stacks[it.call_site])
    if code in (70, 73):
        it.contexts[level] = modal_save.save(it.state, code == 73 and level > 0)
        return
    saved = it.contexts.get(level)
    if code == 71:
        if saved is not None:
            saved.valid = False
        return
    if saved is None or not saved.valid:
        raise BlockError(col, "M72: no saved modal state to restore at this call level "
                         "(M70 or M73 first; M71 invalidates it)")
    restore_modes(it, saved, col)


def restore_modes(it: InterpreterBase, saved: SavedModes, col: int) -> None:
    """Run the blocks that bring the saved modes back, as LinuxCNC does."""
    from pkmcheck.gcode.lexer import lex_line
    from pkmcheck.gcode.modal_save import restore_lines

    for text in restore_lines(saved, it.state):
        diags: list[Diagnostic] = []
        block = lex_line(text, it.line, diags)
        assert block is not None, diags
        try:
            it.run_block(block)
        except BlockError as exc:
            raise BlockError(col, f"restoring the saved modal state ('{text}') "
                             f"failed: {exc.message}") from None
