"""Step 19 of a block: the codes of modal group 0, and the end of the program.

G10 L2/L20 (coordinate systems' offsets and rotation), G28/G30 (the moves to a stored
position) and G28.1/G30.1, G92, G92.1-G92.3 and G52 (the G92-style offsets), G5.3 (the
end of a NURBS block, :mod:`~pkmcheck.gcode.interpreter.nurbs_block`); :func:`program_end`
is what M2/M30 reset.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pkmcheck.gcode.interpreter.ends import find_end
from pkmcheck.gcode.interpreter.nurbs_block import nurbs_end, nurbs_left_open
from pkmcheck.gcode.lexer import Word
from pkmcheck.gcode.motions import MotionKind
from pkmcheck.gcode.rs274 import AXES
from pkmcheck.gcode.state import BlockError

if TYPE_CHECKING:
    from pkmcheck.gcode.interpreter.base import InterpreterBase

__all__ = ["program_end", "run_group0"]


def run_group0(it: InterpreterBase, code: int, word: Word | None, w: dict[str, Word],
               sc: float) -> None:
    """Step 19 of execute_block: the codes of group 0 but G4 and G53 (G10, G28/G30,
    G28.1/G30.1, G92 and its kin, G52, G5.3)."""
    st = it.state
    col = word.column if word else 1
    if code in (920, 520, 921, 922, 923):
        # every G92-style change sends the offsets to the task (SET_G92_OFFSET,
        # emccanon.cc send_g92_msg), which waits for the motion before it
        # (emcTaskCheckPreconditions: EMC_TRAJ_SET_G92): the queue runs dry there
        it.out.add_dwell(0.0)
    if code == 100:
        _g10(it, col, w, sc)
    elif code in (280, 300):
        _home(it, code, w, sc)
    elif code in (281, 301):
        key = "G28" if code == 281 else "G30"
        st.stored[key] = list(st.to_machine(st.pos))
    elif code == 920:
        if not any(a in w for a in AXES):
            raise BlockError(col, "G92 needs at least one axis word")
        for i, a in enumerate(AXES):
            if a in w:
                v = w[a].value * sc
                st.g92[i] = st.pos[i] + st.g92[i] - v
                st.pos[i] = v
        st.g92_saved = list(st.g92)
    elif code == 53:
        nurbs_end(it, col)
    elif code == 520:
        # G52 (LinuxCNC 2.9): the given values become the G92-style offsets, in G90
        # and G91 alike; the current point keeps its machine position
        if not any(a in w for a in AXES):
            raise BlockError(col, "G52 needs at least one axis word")
        for i, a in enumerate(AXES):
            if a in w:
                v = w[a].value * sc
                st.pos[i] = st.pos[i] + st.g92[i] - v
                st.g92[i] = v
        st.g92_saved = list(st.g92)
    elif code in (921, 922):
        m = st.to_machine(st.pos)
        st.g92 = [0.0, 0.0, 0.0]
        if code == 921:
            st.g92_saved = [0.0, 0.0, 0.0]
        st.pos = st.to_program(m)
    elif code == 923:
        m = st.to_machine(st.pos)
        st.g92 = list(st.g92_saved)
        st.pos = st.to_program(m)


def _g10(it: InterpreterBase, col: int, w: dict[str, Word], sc: float) -> None:
    """G10 L2 and L20 (LinuxCNC convert_setup): a coordinate system's offsets and
    rotation, the current point kept in machine coordinates."""
    st = it.state
    if "l" not in w:
        raise BlockError(col, "G10 needs an L word (L2 or L20)")
    lval = w["l"].value
    if lval not in (2.0, 20.0):
        raise BlockError(w["l"].column, f"G10 L{w['l'].text} is not supported "
                          "(only L2 and L20)")
    if "p" not in w:
        raise BlockError(col, "G10 L2/L20 needs a P word (coordinate system 0-9)")
    pv = w["p"].value
    if pv != int(pv) or not 0 <= pv <= 9:
        raise BlockError(w["p"].column, "G10 P must be a coordinate system number 0 to 9")
    index = st.g5x_index if int(pv) == 0 else int(pv) - 1
    if index == st.g5x_index:
        # the system in force: its offsets and rotation go to the task (convert_setup's
        # SET_G5X_OFFSET and SET_XY_ROTATION), which waits for the motion before them
        it.out.add_dwell(0.0)
    it.params.forget_pending(index)
    m = st.to_machine(st.pos)
    if lval == 2.0:
        for i, a in enumerate(AXES):
            if a in w:
                st.g5x[index][i] = w[a].value * sc
        if "r" in w:
            st.rot[index] = w["r"].value
    else:
        # L20: the current point gets the given coordinates in system `index`
        saved = st.g5x_index
        st.g5x_index = index
        for i, a in enumerate(AXES):
            if a in w:
                prog = st.to_program(m)
                st.g5x[index][i] += prog[i] - w[a].value * sc
        if "r" in w:
            st.rot[index] = w["r"].value
        st.g5x_index = saved
    st.pos = st.to_program(m)


def _home(it: InterpreterBase, code: int, w: dict[str, Word], sc: float) -> None:
    """G28/G30: via the given point to the stored position (interp_convert.cc,
    convert_home): both traverses are made, the first one possibly of length 0."""
    st = it.state
    if st.cutter_comp:
        raise BlockError(1, "Cannot use g28 or g30 with cutter radius comp")
    start = st.to_machine(st.pos)
    inter = find_end(st, w, sc)
    inter_m = st.to_machine(inter)
    it.emit_line(MotionKind.RAPID, start, inter_m)
    stored = st.stored["G28" if code == 280 else "G30"]
    any_axis = any(a in w for a in AXES)
    home = tuple(stored[i] if (not any_axis or a in w) else inter_m[i]
                 for i, a in enumerate(AXES))
    home_m = (home[0], home[1], home[2])
    it.emit_line(MotionKind.RAPID, inter_m, home_m)
    st.pos = st.to_program(home_m)


def program_end(it: InterpreterBase) -> None:
    """M2/M30 (interp_convert.cc convert_stop): G54, no G92 (kept in its parameters),
    G17, G90, G94, G40, M5, M9, motion mode G1."""
    st = it.state
    m = st.to_machine(st.pos)
    st.g5x_index = 0
    st.g92 = [0.0, 0.0, 0.0]
    st.plane = 0
    st.incremental = False
    st.inverse_time = False
    it.cc.program_end()
    nurbs_left_open(it)
    st.spindle = 0
    st.motion = 10
    it.params.reload_offsets()
    st.pos = st.to_program(m)
