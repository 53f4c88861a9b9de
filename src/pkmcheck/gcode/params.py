"""Numbered, named and predefined parameters, read and written as LinuxCNC 2.9 does.

Numbered parameters ``#1``-``#5601`` default to 0. The predefined ones that mirror the
interpreter's state (LinuxCNC's ``_required_parameters``) are read from and written to
:class:`~pkmcheck.gcode.state.State`, in machine units (mm, as the machine description):
G28/G30 positions ``#5161-#5163``/``#5181-#5183``, G92 offsets ``#5211-#5213``, the
coordinate system ``#5220``, G54-G59.3 ``#5221-#5389`` (X, Y, Z at ``5221 + 20 k``,
rotation at ``5230 + 20 k``), tool ``#5400``, tool offsets ``#5401-#5403`` and diameter
``#5410``, current position ``#5420-#5422`` (program units). Writing the offsets of the
coordinate system in force does not move it until it is selected again or the program
ends (as in LinuxCNC, which reloads the offsets only then).

Named parameters: ``#<name>`` is local to the subroutine call that set it, ``#<_name>``
global; reading one never set is an error; the read-only ``#<_x>``, ``#<_metric>`` ...
report the state.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from pkmcheck.gcode.state import BlockError, State
from pkmcheck.gcode.tools import ToolTable

__all__ = ["MAX_PARAMETER", "Parameters", "UnknownInDefinitionError", "integer_value"]

#: Highest numbered parameter (LinuxCNC 2.9: RS274NGC_MAX_PARAMETERS = 5602).
MAX_PARAMETER = 5601
#: Read-only numbered parameters (interp_array.cc, readonly_parameters).
READONLY = frozenset((*range(5021, 5030), *range(5400, 5414), *range(5420, 5429)))
#: Parameters whose writes LinuxCNC's standalone interpreter ignores (tool changer faults).
IGNORED_WRITES = frozenset((5600, 5601))


class UnknownInDefinitionError(BlockError):
    """A named parameter not defined, read in a subroutine being defined: LinuxCNC makes
    no error of it and leaves the expression's value unset (whatever its memory held)."""


def integer_value(v: float, col: int, what: str = "parameter number") -> int:
    """LinuxCNC's read_integer_value: within 0.0001 of an integer, else an error."""
    if not math.isfinite(v) or abs(v) > 2**31:
        raise BlockError(col, f"{what} {v:g} is out of range")
    i = math.floor(v)
    if v - i > 0.9999:
        return math.ceil(v)
    if v - i > 0.0001:
        raise BlockError(col, f"{what} must be an integer, not {v:g}")
    return i


class Parameters:
    """The parameter store the compiled expressions read (see :mod:`pkmcheck.gcode.expr`).

    Parameters
    ----------
    st
        The modal state the predefined parameters mirror (kept, not copied).
    tools
        The tool table, for ``#5410`` (tool diameter).
    """

    def __init__(self, st: State, tools: ToolTable | None) -> None:
        self.values = [0.0] * (MAX_PARAMETER + 1)
        # (DEBUG,) comments shown, as LinuxCNC's interpreter starts (rs274ngc_pre.cc init)
        self.values[5599] = 1.0
        self.st = st
        self.tools = tools
        self.globals: dict[str, float] = {}
        self.local: dict[str, float] = {}
        self.call_level = 0
        self.line = 0
        #: writes to the offsets of the system in force, applied when it is reloaded
        self.pending: dict[int, float] = {}
        #: the value of the last ``endsub``/``return`` read, and whether it had one
        #: (``#<_value>``, ``#<_value_returned>``: LinuxCNC's return_value, 0 at start)
        self.return_value = 0.0
        self.value_returned = False
        #: a subroutine is being defined (not called): LinuxCNC reads a named parameter
        #: not yet defined without an error there, since the definition runs nothing
        self.defining_sub = False
        self.readonly_named: dict[str, Callable[[], float]] = self._named_state()

    # --- numbered -----------------------------------------------------------------------------

    def num(self, index: float, col: int) -> float:
        """``#index``."""
        i = int(index)
        if i != index:
            i = integer_value(index, col)
        if 0 < i < 5161:
            return self.values[i]
        if not 0 < i <= MAX_PARAMETER:
            raise BlockError(col, f"parameter number {i} out of range (1 to {MAX_PARAMETER})")
        return self._live(i, col)

    def _live(self, i: int, col: int) -> float:
        st = self.st
        if i in self.pending:
            return self.pending[i]
        if 5161 <= i <= 5163:
            return st.stored["G28"][i - 5161]
        if 5181 <= i <= 5183:
            return st.stored["G30"][i - 5181]
        if 5211 <= i <= 5213:
            return st.g92_saved[i - 5211]
        if i == 5220:
            return float(st.g5x_index + 1)
        if 5221 <= i <= 5389:
            k, a = divmod(i - 5221, 20)
            if a < 3:
                return st.g5x[k][a]
            if a == 9:
                return st.rot[k]
        if i == 5400:
            return float(st.tool)
        if 5401 <= i <= 5403:
            return st.tool_offset[i - 5401]
        if i == 5410:
            entry = self.tools.get(st.tool) if self.tools is not None and st.tool else None
            return entry.diameter if entry is not None else 0.0
        if 5420 <= i <= 5422:
            if st.cutter_comp:
                raise BlockError(col, "cannot read the current position (#5420-#5428) with "
                                 "cutter radius compensation on")
            return st.pos[i - 5420] / st.scale
        return self.values[i]

    def check_writable(self, index: float, col: int) -> int:
        """The number of a parameter the line may set (read time checks)."""
        i = integer_value(index, col)
        if not 0 < i <= MAX_PARAMETER:
            raise BlockError(col, f"parameter number {i} out of range (1 to {MAX_PARAMETER})")
        if i in READONLY:
            raise BlockError(col, f"parameter #{i} is read-only")
        return i

    def set_num(self, i: int, v: float) -> None:
        """``#i = v`` (``i`` checked by :meth:`check_writable`)."""
        st = self.st
        if i < 5161:
            self.values[i] = v
        elif i in IGNORED_WRITES:
            return
        elif 5161 <= i <= 5163:
            st.stored["G28"][i - 5161] = v
        elif 5181 <= i <= 5183:
            st.stored["G30"][i - 5181] = v
        elif 5211 <= i <= 5213:
            st.g92_saved[i - 5211] = v
        elif 5221 <= i <= 5389 and (i - 5221) % 20 in (0, 1, 2, 9):
            k, a = divmod(i - 5221, 20)
            if k == st.g5x_index:
                self.pending[i] = v
            elif a == 9:
                st.rot[k] = v
            else:
                st.g5x[k][a] = v
        else:
            self.values[i] = v

    def reload_offsets(self) -> None:
        """Apply the pending writes to the offsets of a system (on selection, at the end)."""
        st = self.st
        for i, v in self.pending.items():
            k, a = divmod(i - 5221, 20)
            if a == 9:
                st.rot[k] = v
            else:
                st.g5x[k][a] = v
        self.pending.clear()

    def forget_pending(self, k: int) -> None:
        """G10 L2/L20 set system ``k`` now: earlier writes to its parameters are overridden."""
        for i in [i for i in self.pending if (i - 5221) // 20 == k]:
            del self.pending[i]

    # --- named --------------------------------------------------------------------------------

    def named(self, name: str, col: int) -> float:
        """``#<name>``."""
        if name[0] == "_":
            v = self.globals.get(name)
            if v is not None:
                return v
            if name == "_value":
                return self._returned(col)  # the one read-only value that can be unknown
            fn = self.readonly_named.get(name)
            if fn is not None:
                return fn()
        else:
            v = self.local.get(name)
            if v is not None:
                return v
        if self.defining_sub:
            raise UnknownInDefinitionError(col, f"named parameter #<{name}> not defined")
        raise BlockError(col, f"named parameter #<{name}> not defined")

    def _returned(self, col: int) -> float:
        """``#<_value>``: known unless an endsub read in a definition had an unknown one."""
        v = self.return_value
        if v != v:
            raise BlockError(col, "#<_value> is not known here: the last 'endsub' or "
                             "'return' read was in a subroutine definition and its value "
                             "reads a named parameter not defined there (LinuxCNC leaves "
                             "it unset)")
        return v

    def exists(self, name: str) -> float:
        """``EXISTS[#<name>]``."""
        if name[0] == "_":
            return 1.0 if name in self.globals or name in self.readonly_named else 0.0
        return 1.0 if name in self.local else 0.0

    def set_named(self, name: str, v: float, col: int) -> None:
        """``#<name> = v``."""
        if name[0] == "_":
            if name in self.readonly_named:
                raise BlockError(col, f"named parameter #<{name}> is read-only")
            self.globals[name] = v
        else:
            self.local[name] = v

    def _named_state(self) -> dict[str, Callable[[], float]]:
        st = self.st

        def flag(b: bool) -> float:
            return 1.0 if b else 0.0

        def prog(a: int) -> Callable[[], float]:
            # LinuxCNC's current point: under cutter compensation, the tool's
            return lambda: (st.comp_current or st.pos)[a] / st.scale

        def absolute(a: int) -> Callable[[], float]:
            return lambda: st.to_machine(st.comp_current or st.pos)[a] / st.scale

        table: dict[str, Callable[[], float]] = {
            "_line": lambda: float(self.line),
            "_motion_mode": lambda: float(max(st.motion, 800) if st.motion < 0 else st.motion),
            "_plane": lambda: (170.0, 180.0, 190.0)[st.plane],
            "_ccomp": lambda: float(st.cutter_comp_code),
            "_metric": lambda: flag(st.scale == 1.0),
            "_imperial": lambda: flag(st.scale != 1.0),
            "_absolute": lambda: flag(not st.incremental),
            "_incremental": lambda: flag(st.incremental),
            "_inverse_time": lambda: flag(st.inverse_time),
            "_units_per_minute": lambda: flag(not st.inverse_time),
            "_units_per_rev": lambda: 0.0,
            "_coord_system": lambda: (540.0, 550.0, 560.0, 570.0, 580.0, 590.0, 591.0, 592.0,
                                      593.0)[st.g5x_index],
            "_tool_offset": lambda: flag(any(st.tool_offset)),
            "_retract_r_plane": lambda: flag(st.r_plane_retract),
            "_retract_old_z": lambda: flag(not st.r_plane_retract),
            "_ijk_absolute_mode": lambda: flag(st.ijk_absolute),
            "_spindle_on": lambda: flag(st.spindle != 0),
            "_spindle_cw": lambda: flag(st.spindle == 1),
            "_feed": lambda: st.feed if st.inverse_time else st.feed / st.scale,
            "_rpm": lambda: 0.0,
            "_current_tool": lambda: float(st.tool),
            "_selected_tool": lambda: float(st.selected_tool),
            "_call_level": lambda: float(self.call_level),
            "_value": lambda: self.return_value,
            "_value_returned": lambda: flag(self.value_returned),
            "_x": prog(0), "_y": prog(1), "_z": prog(2),
            "_abs_x": absolute(0), "_abs_y": absolute(1), "_abs_z": absolute(2),
        }
        for name in ("_a", "_b", "_c", "_u", "_v", "_w", "_abs_a", "_abs_b", "_abs_c",
                     "_abs_u", "_abs_v", "_abs_w"):
            table[name] = lambda: 0.0
        return table
