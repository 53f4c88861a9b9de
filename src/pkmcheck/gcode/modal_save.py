"""M70-M73: save, invalidate, restore and auto-restore the modal state, LinuxCNC's way.

LinuxCNC (``interp_convert.cc``: ``save_settings``, ``restore_settings``, ``gen_settings``,
``gen_m_codes``) keeps one saved context per call level. M70 saves the modes in force
(M73 too, and marks the context to be restored when the subroutine returns; at the top
level it only saves), M71 invalidates it, M72 restores it. A call starts with no context.

Restoring runs G-code, as LinuxCNC does: a block with G20 or G21 first when the units
differ, then one block with ``F`` when the feed's number differs (one decimal, in the
restored units) and the G codes of every group whose mode differs (plane, cutter
compensation, distance mode, feed mode, coordinate system, tool length G43/G49, retract
mode, arc centre mode, and G92.3 when the G92 offsets were applied and are not now),
then M3/M4/M5 when the spindle differs.
The motion mode is not restored. Modes pkmcheck does not model (path control, spindle
speed mode, coolant, overrides) change nothing that moves and are left out.
"""

from __future__ import annotations

from dataclasses import dataclass

from pkmcheck.gcode.state import State

__all__ = ["SavedModes", "restore_lines", "save"]

#: active_g_codes slots LinuxCNC restores, in its order (interp_write.cc write_g_codes)
_SLOTS = ("plane", "comp", "distance", "feed_mode", "system", "tool_length", "retract",
          "ijk", "g92")
_SYSTEMS = (540, 550, 560, 570, 580, 590, 591, 592, 593)


@dataclass
class SavedModes:
    """One call level's saved context (LinuxCNC's ``context`` saved codes)."""

    units: int  # G code x 10: 200 or 210
    feed: float  # F as LinuxCNC keeps it: program units per minute, or G93's number
    codes: tuple[int, ...]  # G code x 10 per slot of _SLOTS; -1 where nothing is restored
    spindle: int  # 3, 4 or 5
    valid: bool = True  # False after M71
    auto: bool = False  # M73 in a call: restore on return


def _codes(st: State) -> tuple[int, ...]:
    return ((170, 180, 190)[st.plane], st.cutter_comp_code if st.cutter_comp else 400,
            910 if st.incremental else 900, 930 if st.inverse_time else 940,
            _SYSTEMS[st.g5x_index], 430 if any(st.tool_offset) else 490,
            990 if st.r_plane_retract else 980, 901 if st.ijk_absolute else 911,
            923 if any(st.g92) else -1)


def _feed(st: State) -> float:
    """The feed as LinuxCNC keeps it: program units per minute, or G93's F number."""
    return st.feed if st.inverse_time else st.feed / st.scale


def save(st: State, auto: bool) -> SavedModes:
    """M70 (``auto=False``) or M73: the modes in force now."""
    return SavedModes(200 if st.scale != 1.0 else 210, _feed(st), _codes(st),
                      {1: 3, -1: 4}.get(st.spindle, 5), auto=auto)


def _g(code: int) -> str:
    return f"G{code // 10}.{code % 10}" if code % 10 else f"G{code // 10}"


def restore_lines(saved: SavedModes, st: State) -> list[str]:
    """The G-code lines that bring the state ``st`` back to ``saved``, to run one after
    the other, each as a block (the first may only change the units: the others are
    read in the restored units, as LinuxCNC runs them)."""
    lines = []
    if (200 if st.scale != 1.0 else 210) != saved.units:
        lines.append(_g(saved.units))
    words = []
    if _feed(st) != saved.feed:
        words.append(f"F{saved.feed:.1f}")
    for now, then in zip(_codes(st), saved.codes, strict=True):
        if then != now and then != -1:
            words.append(_g(then))
    if words:
        lines.append(" ".join(words))
    spindle = {1: 3, -1: 4}.get(st.spindle, 5)
    if spindle != saved.spindle:
        lines.append(f"M{saved.spindle}")
    return lines
